//! [`GpuRenderer`]: one frame of any mode on the GPU, returning the same
//! [`mipfit_render::render::Frame`] as the CPU renderer.
//!
//! Shared with the CPU crate, not re-implemented: every per-frame decision is the CPU crate's
//! [`mipfit_render::plan::FramePlan`] (level selection, the distant-level switch, texture-space
//! culling, the reference's sub-sample offsets), and the lobe chains are those of
//! [`mipfit_render::render::Material`]. The GPU does the per-texel and per-pixel work.
//!
//! `encode_frame` is a dispatcher: it plans the frame, uploads what the plan needs (the scene's
//! mesh, lights and chain when their content changed; the view uniforms; targets of the
//! frame's size) and hands each timed section to the pass that encodes it — `feedback`
//! (`feedback.rs`, only for the feedback rule, followed by the one mid-frame read-back),
//! `tsl-lighting` (`tsl_lighting.rs`), `gutter` (`gutter.rs`), `mipgen` (`mipgen.rs`), `screen`
//! (`screen.rs`: the lobe chain or the lit chain) or `reference` (`reference.rs`). The frame
//! is submitted once, waited for with a timeout inside error scopes, and read back: the target
//! (radiance, coverage, λ), the TSL counters and the timestamps.

use crate::context::{ErrorScopes, Gpu};
use crate::error::GpuError;
use crate::feedback::FeedbackPass;
use crate::gutter::GutterPass;
use crate::lit::LitTexture;
use crate::mipgen::MipgenPass;
use crate::reference::{sample_views, ReferencePass};
use crate::resources::{
    chain_fingerprint, light_data, mesh_fingerprint, ChainTextures, MeshBuffers,
};
use crate::screen::{Samplers, ScreenInput, ScreenPass};
use crate::targets::Targets;
use crate::timing::{read_times, Recorder, Timer};
use crate::tsl_lighting::{TslDraw, TslFrame, TslLightingPass};
use crate::uniforms::ViewUniforms;
use crate::view::{MeshDraw, ViewBuffer};
use mipfit_core::Brdf;
use mipfit_render::camera::Camera;
use mipfit_render::image::Image;
use mipfit_render::level::LevelRule;
use mipfit_render::plan::{DirectChain, Feedback, FramePlan, Planning, NEAR};
use mipfit_render::raster::Projected;
use mipfit_render::render::{
    screen_feedback, screen_visibility, Frame, FrameStats, Material, Mode, RenderError,
    RenderOptions, Scene,
};
use std::time::{Duration, Instant};

/// What a recorded frame needs for its read-back.
struct Submitted {
    sub: wgpu::SubmissionIndex,
    names: Vec<String>,
    cpu_ms: Vec<f64>,
    stats: FrameStats,
    /// `Some(spp)` for `reference`.
    spp: Option<u32>,
    /// Texels of the lit level for `tsl` / `tsl-full`.
    lit_texels: Option<u64>,
    readback: bool,
    width: u32,
    height: u32,
}

/// The passes that shade, compiled for one lobe model (`shaders.rs`): built for the default
/// model at start-up, rebuilt when a scene of another model arrives.
struct Shading {
    brdf: Brdf,
    tsl: TslLightingPass,
    screen: ScreenPass,
    /// `None` without `FLOAT32_BLENDABLE`.
    reference: Option<ReferencePass>,
    feedback: FeedbackPass,
}

impl Shading {
    fn new(gpu: &Gpu, brdf: Brdf) -> Shading {
        let tsl = TslLightingPass::new(gpu, brdf);
        let screen = ScreenPass::new(gpu, brdf);
        let reference = ReferencePass::new(gpu, &screen.view, brdf);
        let feedback = FeedbackPass::new(gpu, &screen.view, brdf);
        Shading {
            brdf,
            tsl,
            screen,
            reference,
            feedback,
        }
    }
}

/// The mesh and the lights on the GPU, uploaded when their content changed.
#[derive(Default)]
struct SceneBuffers {
    mesh: Option<MeshBuffers>,
    /// The light buffer and its capacity in bytes.
    lights: Option<(wgpu::Buffer, u64)>,
}

impl SceneBuffers {
    /// Uploads the mesh when its content changed and writes the lights.
    fn upload(&mut self, gpu: &Gpu, scene: &Scene) -> Result<(), GpuError> {
        let fingerprint = mesh_fingerprint(&scene.mesh);
        if self.mesh.as_ref().map(|m| m.fingerprint) != Some(fingerprint) {
            self.mesh = Some(MeshBuffers::upload(gpu, &scene.mesh, fingerprint)?);
        }
        let lights = light_data(&scene.lights);
        let bytes = (lights.len() * 16) as u64;
        if !matches!(&self.lights, Some((_, cap)) if *cap >= bytes) {
            gpu.check_storage_size("the light buffer", bytes)?;
            self.lights = Some((
                gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("lights"),
                    size: bytes,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                bytes,
            ));
        }
        let (buffer, _) = self.lights.as_ref().expect("just created");
        gpu.queue
            .write_buffer(buffer, 0, bytemuck::cast_slice(&lights));
        Ok(())
    }

    /// The mesh and light buffers ([`SceneBuffers::upload`] first).
    fn get(&self) -> (&MeshBuffers, &wgpu::Buffer) {
        let mesh = self.mesh.as_ref().expect("uploaded");
        let (lights, _) = self.lights.as_ref().expect("uploaded");
        (mesh, lights)
    }
}

/// The material's two chains on the GPU (each with the material's appearance), each uploaded
/// when a frame reads it and its content changed.
#[derive(Default)]
struct Chains {
    fitted: Option<ChainTextures>,
    linear: Option<ChainTextures>,
}

impl Chains {
    /// The chain `which` of `material`, uploaded when its content changed (queue writes,
    /// ordered before the next submission).
    fn upload(
        &mut self,
        gpu: &Gpu,
        material: &Material,
        which: DirectChain,
    ) -> Result<&ChainTextures, GpuError> {
        let (chain, slot) = match which {
            DirectChain::Linear => (&material.linear, &mut self.linear),
            DirectChain::Fitted => (&material.fitted, &mut self.fitted),
        };
        let appearance = material.appearance.as_ref();
        let fingerprint = chain_fingerprint(chain, appearance);
        if slot.as_ref().map(|c| c.fingerprint) != Some(fingerprint) {
            *slot = Some(ChainTextures::upload(gpu, chain, appearance, fingerprint)?);
        }
        Ok(slot.as_ref().expect("uploaded above"))
    }
}

/// The screen target of the last frame, for drawing it elsewhere without a read-back (see
/// [`GpuRenderer::render_to_target`]).
pub struct FrameTarget<'a> {
    /// The colour target, `Rgba32Float`, `width × height`, usable as a sampled texture
    /// (`texture_2d<f32>`, not filterable): r = radiance (times [`FrameTarget::radiance_scale`]'s
    /// inverse), g = coverage, b = the λ of the statistics.
    pub view: &'a wgpu::TextureView,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// What r is multiplied by to give linear radiance: 1, or `1/spp` after a `reference` frame
    /// (whose target holds the sum over its sub-samples).
    pub radiance_scale: f32,
}

/// The GPU renderer: a device, its pipelines, and the scene data uploaded so far.
pub struct GpuRenderer {
    gpu: Gpu,
    timer: Timer,
    shading: Shading,
    gutter: GutterPass,
    mipgen: MipgenPass,
    buffers: SceneBuffers,
    chains: Chains,
    lit: Option<LitTexture>,
    targets: Option<Targets>,
    views: ViewBuffer,
    counters: wgpu::Buffer,
    counters_read: wgpu::Buffer,
    samplers: Samplers,
    last_times: Vec<(String, f64)>,
    /// [`FrameTarget::radiance_scale`] of the last frame.
    target_scale: f32,
}

impl GpuRenderer {
    /// Opens the first suitable adapter (Vulkan preferred, GL only if it can filter 32-bit
    /// float textures) and builds every pipeline (the shading ones for Blinn-Phong, the default
    /// lobe model; [`GpuRenderer::render`] rebuilds them for a scene of another model).
    ///
    /// # Errors
    /// [`GpuError::NoAdapter`] when no adapter qualifies; [`GpuError::Device`],
    /// [`GpuError::Validation`] when the device or a pipeline cannot be created.
    pub fn new() -> Result<GpuRenderer, GpuError> {
        let gpu = Gpu::new()?;
        let scopes = ErrorScopes::push(&gpu.device);
        let timer = Timer::new(&gpu);
        let shading = Shading::new(&gpu, Brdf::default());
        let gutter = GutterPass::new(&gpu);
        let mipgen = MipgenPass::new(&gpu);
        let counters = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tsl counters"),
            size: 8,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let counters_read = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tsl counters read-back"),
            size: 8,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        scopes.pop()?;
        gpu.check_lost()?;
        let views = ViewBuffer::new(&gpu);
        Ok(GpuRenderer {
            gpu,
            timer,
            shading,
            gutter,
            mipgen,
            buffers: SceneBuffers::default(),
            chains: Chains::default(),
            lit: None,
            targets: None,
            views,
            counters,
            counters_read,
            samplers: Samplers::default(),
            last_times: Vec::new(),
            target_scale: 1.0,
        })
    }

    /// The adapter: `"name (backend, device type, driver)"`.
    pub fn adapter_info(&self) -> String {
        self.gpu.adapter_info()
    }

    /// Whether [`GpuRenderer::last_pass_times`] comes from GPU timestamps (else CPU timings of
    /// submit + wait per pass).
    pub fn has_timestamps(&self) -> bool {
        self.timer.has_timestamps()
    }

    /// How long a frame may take before [`GpuError::Timeout`] (default 120 s).
    pub fn set_timeout(&mut self, timeout: Duration) {
        self.gpu.timeout = timeout;
    }

    /// The device limits (e.g. `max_texture_dimension_2d`).
    pub fn limits(&self) -> wgpu::Limits {
        self.gpu.limits.clone()
    }

    /// The wgpu instance the device was opened from (to create a surface for it).
    pub fn instance(&self) -> &wgpu::Instance {
        &self.gpu.instance
    }

    /// The adapter of the device (surface capabilities and configuration).
    pub fn adapter(&self) -> &wgpu::Adapter {
        &self.gpu.adapter
    }

    /// The device: work recorded on it by the caller (a present pass) may read
    /// [`GpuRenderer::target`].
    pub fn device(&self) -> &wgpu::Device {
        &self.gpu.device
    }

    /// The device's queue (submissions are ordered after the renderer's own).
    pub fn queue(&self) -> &wgpu::Queue {
        &self.gpu.queue
    }

    /// Milliseconds of each pass of the last frame, in order: `feedback` (feedback rule only),
    /// `tsl-lighting`, `gutter`, `mipgen`, `screen` (`tsl` modes), `screen` (direct modes) or
    /// `reference` (all of its per-sub-sample passes). GPU timestamps when the adapter has
    /// `TIMESTAMP_QUERY` ([`GpuRenderer::has_timestamps`]), else CPU time from submit to
    /// completion of each pass.
    pub fn last_pass_times(&self) -> Vec<(String, f64)> {
        self.last_times.clone()
    }

    /// Renders one frame: the same [`Frame`] as [`mipfit_render::render::render`] (linear
    /// radiance, `covered`, [`FrameStats`] with the same meaning). The frame also stays in the
    /// kept target ([`GpuRenderer::target`]).
    ///
    /// Stats computed differently: `finest_level_read` / `lambda_read_min` are the minimum over
    /// covered pixels of the λ the shader derives from its own UV derivatives with the CPU's
    /// formula (the hardware's LOD cannot be read); `texels_shaded` counts the texels the GPU
    /// rasterizer covered (edge texels can differ from the CPU's).
    ///
    /// # Errors
    /// [`GpuError::Render`] for the CPU renderer's conditions (empty image, camera inside,
    /// bad `spp`); [`GpuError::TooLarge`] above a device limit; [`GpuError::Unsupported`] for
    /// `reference` without `FLOAT32_BLENDABLE`; validation, out-of-memory, device-lost and
    /// timeout errors of the GPU.
    pub fn render(
        &mut self,
        scene: &Scene,
        cam: &Camera,
        opts: &RenderOptions,
    ) -> Result<Frame, GpuError> {
        let (frame, _) = self.frame(scene, cam, opts, true)?;
        Ok(frame.expect("read back was requested"))
    }

    /// Renders one frame into the kept target without reading the image back (the TSL
    /// counters and pass times are read): what a viewer presents with
    /// [`GpuRenderer::target`]. The statistics are [`GpuRenderer::render`]'s except those that
    /// come from the image (`pixels_covered`, `screen_shades`, `finest_level_read`,
    /// `lambda_read_min`), which stay at the plan's values.
    ///
    /// # Errors
    /// As [`GpuRenderer::render`].
    pub fn render_to_target(
        &mut self,
        scene: &Scene,
        cam: &Camera,
        opts: &RenderOptions,
    ) -> Result<FrameStats, GpuError> {
        let (_, stats) = self.frame(scene, cam, opts, false)?;
        Ok(stats)
    }

    /// The target of the last frame ([`GpuRenderer::render`] or
    /// [`GpuRenderer::render_to_target`]); `None` before the first. Work the caller submits on
    /// [`GpuRenderer::queue`] after that call reads the finished frame.
    pub fn target(&self) -> Option<FrameTarget<'_>> {
        self.targets.as_ref().map(|t| FrameTarget {
            view: &t.color_view,
            width: t.width,
            height: t.height,
            radiance_scale: self.target_scale,
        })
    }

    /// Renders into the kept target; reads it back into a [`Frame`] only when `readback`.
    fn frame(
        &mut self,
        scene: &Scene,
        cam: &Camera,
        opts: &RenderOptions,
        readback: bool,
    ) -> Result<(Option<Frame>, FrameStats), GpuError> {
        let start = Instant::now();
        self.gpu.check_lost()?;
        let scopes = ErrorScopes::push(&self.gpu.device);
        let submitted = self.encode_frame(scene, cam, opts, readback);
        scopes.pop()?;
        let submitted = submitted?;
        let (frame, mut stats) = self.finish_frame(submitted)?;
        stats.seconds = start.elapsed().as_secs_f64();
        Ok((
            frame.map(|mut f| {
                f.stats = stats.clone();
                f
            }),
            stats,
        ))
    }

    /// Plans the frame, uploads what the plan needs, and records each section with its pass
    /// (module doc); submits it.
    fn encode_frame(
        &mut self,
        scene: &Scene,
        cam: &Camera,
        opts: &RenderOptions,
        readback: bool,
    ) -> Result<Submitted, GpuError> {
        // Every decision is the CPU crate's plan; the feedback rule's LODs come from a GPU
        // pre-pass below.
        let planning = FramePlan::begin(scene, cam, opts)?;
        let so_far = match &planning {
            Planning::Ready(p) => p,
            Planning::NeedsFeedback(p) => p.so_far(),
        };
        let (depth, views_needed) = (so_far.depth, so_far.pattern.len().max(1) as u64);
        self.gpu
            .check_texture_size("the image", cam.width, cam.height)?;
        // The shading pipelines of the scene's lobe model.
        if self.shading.brdf != scene.material.brdf {
            self.shading = Shading::new(&self.gpu, scene.material.brdf);
        }
        if opts.mode == Mode::Reference && self.shading.reference.is_none() {
            return Err(GpuError::Unsupported(
                "FLOAT32_BLENDABLE (additive f32 blending), which the reference mode needs".into(),
            ));
        }

        // Uploads: scene data when its content changed, buffers and targets for this frame.
        let gpu = &self.gpu;
        self.buffers.upload(gpu, scene)?;
        self.views.reserve(gpu, views_needed);
        if !matches!(&self.targets, Some(t) if t.width == cam.width && t.height == cam.height) {
            self.targets = Some(Targets::new(gpu, cam.width, cam.height)?);
        }
        let near = (0.5 * depth.near as f64).max(0.5 * NEAR as f64);
        let view =
            |cam: &Camera, lod_min: u32| ViewUniforms::new(scene, cam, near, lod_min, opts.filter);

        // Recording.
        let Shading {
            tsl,
            screen,
            reference,
            feedback,
            ..
        } = &self.shading;
        let views = &self.views;
        let mut rec = Recorder::new(gpu, &self.timer);
        let counters = &self.counters;
        rec.untimed(|enc| enc.clear_buffer(counters, 0, None));
        let (mesh, lights) = self.buffers.get();
        let targets = self.targets.as_ref().expect("created above");
        let view_group = views.bind_group(gpu, &screen.view, lights);
        let draw = MeshDraw {
            targets,
            mesh,
            view: &view_group,
            stride: views.stride(),
        };
        let plan = match planning {
            Planning::Ready(plan) => plan,
            Planning::NeedsFeedback(pending)
                if pending.so_far().level_rule == LevelRule::TexelFeedback =>
            {
                // The texels the screen reads, from the CPU crate's visibility pass, so that both
                // renderers light the same texels.
                let projected =
                    Projected::new(&scene.mesh, cam).map_err(|_| RenderError::CameraInside)?;
                let visibility = screen_visibility(scene, &projected);
                let feedback = screen_feedback(scene, &visibility, pending.so_far());
                pending.finish(feedback, scene, cam)
            }
            Planning::NeedsFeedback(pending) => {
                // The pre-pass, then the one mid-frame read-back (feedback.rs).
                views.write(gpu, &[view(cam, 0)]);
                rec.section("feedback", |enc, slot| {
                    feedback.encode(gpu, enc, slot, &draw)
                })?;
                let lambda_min = feedback.read_lambda_min(gpu, rec.submit_so_far())?;
                pending.finish(Feedback::MinLod(lambda_min), scene, cam)
            }
        };
        let stats = plan.stats();
        // The chain this frame reads: the direct pass's, else the fitted chain.
        let which = plan.direct_chain().unwrap_or(DirectChain::Fitted);
        let chain = self.chains.upload(gpu, &scene.material, which)?;
        let aniso = opts.filter.max_aniso() as u16;
        let mut spp = None;
        let mut lit_texels = None;
        match plan.shaded_as {
            Mode::ScreenLinear | Mode::ScreenFitted => {
                views.write(gpu, &[view(cam, 0)]);
                let sampler = self.samplers.get(gpu, aniso, 0);
                rec.section("screen", |enc, slot| {
                    screen.encode(gpu, enc, slot, &draw, ScreenInput::Lobes(chain), sampler)
                })?;
            }
            Mode::Tsl | Mode::TslFull => {
                let lit_plan = plan.lit.as_ref().expect("the plan lights tsl and tsl-full");
                if lit_plan.reads.is_some() {
                    return Err(GpuError::Unsupported(
                        "the per-texel level rule (texel-feedback) on the GPU yet; use --level-rule bound or feedback"
                            .into(),
                    ));
                }
                let m = lit_plan.level;
                let lit =
                    LitTexture::for_material(&mut self.lit, gpu, &self.mipgen, &scene.material)?;
                let depth_view = lit.depth(gpu, m).clone();
                let lit = &*lit;
                let (wm, hm) = lit.level_size(m);
                lit_texels = Some(wm as u64 * hm as u64);
                let target = &lit.level_views[m as usize];
                let frame = TslFrame {
                    scene,
                    cam,
                    depth,
                    mesh,
                    lights,
                    counters,
                };
                let lighting = TslDraw::new(gpu, frame, lit_plan, target, &depth_view, chain)?;
                rec.section("tsl-lighting", |enc, slot| {
                    tsl.encode(gpu, enc, slot, &lighting)
                })?;
                let gutter = &mut self.gutter;
                let mut gutter_result = Ok(());
                rec.section("gutter", |enc, slot| {
                    gutter_result = gutter.encode(gpu, enc, slot, target, (wm, hm), counters);
                })?;
                gutter_result?;
                let mipgen = &self.mipgen;
                rec.section("mipgen", |enc, slot| {
                    mipgen.encode(enc, slot, &lit.steps, m)
                })?;
                views.write(gpu, &[view(cam, m)]);
                let sampler = self.samplers.get(gpu, aniso, m);
                rec.section("screen", |enc, slot| {
                    screen.encode(gpu, enc, slot, &draw, ScreenInput::Lit(&lit.full), sampler)
                })?;
            }
            Mode::Reference => {
                let reference = reference.as_ref().expect("checked above");
                views.write(gpu, &sample_views(cam, &plan.pattern, |c| view(c, 0)));
                let n = plan.pattern.len();
                spp = Some(n as u32);
                rec.section("reference", |enc, slot| {
                    reference.encode(gpu, enc, slot, &draw, chain, n)
                })?;
            }
        }
        let counters_read = &self.counters_read;
        rec.untimed(|enc| {
            if readback {
                targets.copy_to_readback(enc);
            }
            enc.copy_buffer_to_buffer(counters, 0, counters_read, 0, 8);
        });
        let (sub, names, cpu_ms) = rec.submit();
        self.target_scale = spp.map_or(1.0, |n| 1.0 / n.max(1) as f32);
        Ok(Submitted {
            sub,
            names,
            cpu_ms,
            stats,
            spp,
            lit_texels,
            readback,
            width: cam.width,
            height: cam.height,
        })
    }

    fn finish_frame(&mut self, s: Submitted) -> Result<(Option<Frame>, FrameStats), GpuError> {
        let gpu = &self.gpu;
        self.last_times = read_times(gpu, &self.timer, s.sub.clone(), s.names, s.cpu_ms)?;
        let mut stats = s.stats;
        if let Some(texels) = s.lit_texels {
            let bytes = gpu.read_buffer(&self.counters_read, 8, s.sub.clone())?;
            let c: &[u32] = bytemuck::cast_slice(&bytes);
            let (fragments, covered) = (c[0] as u64, c[1] as u64);
            stats.texels_shaded = covered;
            stats.gutter_texels = if covered > 0 { texels - covered } else { 0 };
            stats.overlapping_texels = fragments.saturating_sub(covered);
        }
        if !s.readback {
            gpu.wait(s.sub)?;
            return Ok((None, stats));
        }
        let targets = self.targets.as_ref().expect("rendered into");
        let data = gpu.read_buffer(&targets.readback, targets.readback.size(), s.sub)?;
        let (w, h) = (s.width as usize, s.height as usize);
        let row = targets.padded_row as usize;
        let mut pixels = Vec::with_capacity(w * h);
        let mut covered = Vec::with_capacity(w * h);
        let mut lambda_min: Option<f32> = None;
        let mut count = 0u64;
        let mut shades = 0u64;
        for y in 0..h {
            let line: &[f32] = bytemuck::cast_slice(&data[y * row..y * row + w * 16]);
            for px in line.chunks_exact(4) {
                let (v, g, b) = (px[0], px[1], px[2]);
                match s.spp {
                    Some(spp) => {
                        pixels.push(v / spp as f32);
                        covered.push(g >= spp as f32 - 0.5);
                        if g > 0.5 {
                            count += 1;
                        }
                        shades += b.round() as u64;
                    }
                    None => {
                        pixels.push(v);
                        let c = g > 0.5;
                        covered.push(c);
                        if c {
                            count += 1;
                            lambda_min = Some(lambda_min.map_or(b, |l| l.min(b)));
                        }
                    }
                }
            }
        }
        stats.pixels_covered = count;
        match s.spp {
            Some(_) => stats.screen_shades = shades,
            None => {
                stats.lambda_read_min = lambda_min;
                stats.finest_level_read = lambda_min.map(|l| l.floor().max(0.0) as u32);
                stats.screen_shades = if stats.lit_level.is_some() { 0 } else { count };
            }
        }
        let image = Image {
            width: s.width,
            height: s.height,
            pixels: pixels.into_iter().map(|v| [v, v, v]).collect(),
        };
        Ok((
            Some(Frame {
                image,
                covered,
                stats: stats.clone(),
            }),
            stats,
        ))
    }
}
