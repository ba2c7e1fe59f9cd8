//! [`GpuRenderer`]: one frame of any mode on the GPU, returning the same
//! [`mipfit_render::render::Frame`] as the CPU renderer.
//!
//! Shared with the CPU crate, not re-implemented: level selection
//! ([`mipfit_render::level::select_level`]), the distant-level switch (`tsl` past `D` renders as
//! `screen-fitted`), texture-space culling ([`mipfit_render::tsl::culled`]), the reference's
//! sub-sample offsets ([`mipfit_render::render::stratified_pattern`]) and the lobe chains of
//! [`mipfit_render::render::Material`]. The GPU does the per-texel and per-pixel work.
//!
//! A frame is recorded as timed sections (`tsl-lighting`, `gutter`, `mipgen`, `screen`,
//! `reference`), submitted once, waited for with a timeout inside error scopes, and read back:
//! the target (radiance, coverage, λ), the TSL counters and the timestamps.

use crate::context::{ErrorScopes, Gpu};
use crate::error::GpuError;
use crate::feedback::{decode_ordered, FeedbackPass};
use crate::gutter::GutterPass;
use crate::lit::LitTexture;
use crate::mipgen::MipgenPass;
use crate::projection::{clip_from_world, view_z_row};
use crate::reference::ReferencePass;
use crate::resources::{
    chain_fingerprint, index_buffer, light_data, mesh_fingerprint, ChainTextures, MeshBuffers,
};
use crate::screen::{sampler, ScreenPass, DEPTH_FORMAT, SCREEN_FORMAT};
use crate::timing::{read_times, Recorder, Timer};
use crate::tsl_lighting::{uv_offsets, TslDraw, TslLightingPass};
use crate::uniforms::{TslUniforms, ViewUniforms};
use mipfit_render::camera::Camera;
use mipfit_render::image::Image;
use mipfit_render::level::LevelRule;
use mipfit_render::plan::{DirectChain, Feedback, FramePlan, Planning, NEAR};
use mipfit_render::raster::Projected;
use mipfit_render::render::{
    screen_feedback, screen_visibility, Frame, FrameStats, Mode, RenderError, RenderOptions, Scene,
};
use mipfit_render::texture::Filter;
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// Most integer UV offsets (instances) of the lighting pass.
const MAX_UV_INSTANCES: u32 = 4096;

/// The screen target and its read-back buffer, kept across frames of the same size.
pub(crate) struct Targets {
    pub width: u32,
    pub height: u32,
    pub color: wgpu::Texture,
    pub color_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    /// One reference sub-sample (created with the targets; `SCREEN_FORMAT`).
    sample_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    padded_row: u32,
}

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

/// The GPU renderer: a device, its pipelines, and the scene data uploaded so far.
pub struct GpuRenderer {
    pub(crate) gpu: Gpu,
    timer: Timer,
    tsl: TslLightingPass,
    gutter: GutterPass,
    mipgen: MipgenPass,
    screen: ScreenPass,
    reference: Option<ReferencePass>,
    feedback: FeedbackPass,
    mesh: Option<MeshBuffers>,
    fitted: Option<ChainTextures>,
    linear: Option<ChainTextures>,
    lit: Option<LitTexture>,
    pub(crate) targets: Option<Targets>,
    view_buf: Option<(wgpu::Buffer, u64)>,
    view_stride: u64,
    lights: Option<(wgpu::Buffer, u64)>,
    counters: wgpu::Buffer,
    counters_read: wgpu::Buffer,
    samplers: HashMap<(u16, u32), wgpu::Sampler>,
    last_times: Vec<(String, f64)>,
}

impl GpuRenderer {
    /// Opens the first suitable adapter (Vulkan preferred, GL only if it can filter 32-bit
    /// float textures) and builds every pipeline.
    ///
    /// # Errors
    /// [`GpuError::NoAdapter`] when no adapter qualifies; [`GpuError::Device`],
    /// [`GpuError::Validation`] when the device or a pipeline cannot be created.
    pub fn new() -> Result<GpuRenderer, GpuError> {
        let gpu = Gpu::new()?;
        let scopes = ErrorScopes::push(&gpu.device);
        let timer = Timer::new(&gpu);
        let tsl = TslLightingPass::new(&gpu);
        let gutter = GutterPass::new(&gpu);
        let mipgen = MipgenPass::new(&gpu);
        let screen = ScreenPass::new(&gpu);
        let reference = ReferencePass::new(&gpu, &screen.view);
        let feedback = FeedbackPass::new(&gpu, &screen.view);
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
        let align = gpu.limits.min_uniform_buffer_offset_alignment as u64;
        let view_stride = (std::mem::size_of::<ViewUniforms>() as u64).div_ceil(align) * align;
        Ok(GpuRenderer {
            gpu,
            timer,
            tsl,
            gutter,
            mipgen,
            screen,
            reference,
            feedback,
            mesh: None,
            fitted: None,
            linear: None,
            lit: None,
            targets: None,
            view_buf: None,
            view_stride,
            lights: None,
            counters,
            counters_read,
            samplers: HashMap::new(),
            last_times: Vec::new(),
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

    /// Milliseconds of each pass of the last frame, in order: `tsl-lighting`, `gutter`,
    /// `mipgen`, `screen` (`tsl` modes), `screen` (direct modes) or `reference` (all of its
    /// per-sub-sample passes). GPU timestamps when the adapter has `TIMESTAMP_QUERY`
    /// ([`GpuRenderer::has_timestamps`]), else CPU time from submit to completion of each pass.
    pub fn last_pass_times(&self) -> Vec<(String, f64)> {
        self.last_times.clone()
    }

    /// Renders one frame: the same [`Frame`] as [`mipfit_render::render::render`] (linear
    /// radiance, `covered`, [`FrameStats`] with the same meaning).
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
        let (frame, _) = self.render_frame(scene, cam, opts, true)?;
        Ok(frame.expect("read back was requested"))
    }

    /// Renders into the kept target; reads it back into a [`Frame`] only when `readback`.
    pub(crate) fn render_frame(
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

    fn view_uniforms(
        &self,
        scene: &Scene,
        cam: &Camera,
        near: f64,
        lod_min: u32,
        filter: Filter,
    ) -> ViewUniforms {
        let (w0, h0) = scene.material.size();
        ViewUniforms {
            clip_from_world: clip_from_world(cam, near),
            eye: cam.eye.to_array(),
            kd: scene.surface.kd,
            ks: scene.surface.ks,
            light_count: scene.lights.len() as u32,
            size0: [w0 as f32, h0 as f32],
            lod_min: lod_min as f32,
            lod_max: scene.material.level_count().saturating_sub(1) as f32,
            max_aniso: match filter {
                Filter::Trilinear => 1.0,
                Filter::Anisotropic(n) => n.clamp(1, 16) as f32,
            },
            _pad: 0.0,
        }
    }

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
        let gpu = &self.gpu;
        gpu.check_texture_size("the image", cam.width, cam.height)?;
        let mesh = &scene.mesh;
        if opts.mode == Mode::Reference && self.reference.is_none() {
            return Err(GpuError::Unsupported(
                "FLOAT32_BLENDABLE (additive f32 blending), which the reference mode needs".into(),
            ));
        }
        // Scene data: uploaded when its content changed.
        let mfp = mesh_fingerprint(mesh);
        if self.mesh.as_ref().map(|m| m.fingerprint) != Some(mfp) {
            self.mesh = Some(MeshBuffers::upload(gpu, mesh, mfp)?);
        }
        let lights = light_data(&scene.lights);
        let lights_bytes = (lights.len() * 16) as u64;
        if !matches!(&self.lights, Some((_, cap)) if *cap >= lights_bytes) {
            gpu.check_storage_size("the light buffer", lights_bytes)?;
            self.lights = Some((
                gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("lights"),
                    size: lights_bytes,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                lights_bytes,
            ));
        }
        let lights_buf = &self.lights.as_ref().expect("just created").0;
        gpu.queue
            .write_buffer(lights_buf, 0, bytemuck::cast_slice(&lights));
        if !matches!(&self.view_buf, Some((_, cap)) if *cap >= views_needed) {
            self.view_buf = Some((
                gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("view uniforms"),
                    size: self.view_stride * views_needed,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                views_needed,
            ));
        }
        if !matches!(&self.targets, Some(t) if t.width == cam.width && t.height == cam.height) {
            self.targets = Some(Targets::new(gpu, cam.width, cam.height)?);
        }
        let near = (0.5 * depth.near as f64).max(0.5 * NEAR as f64);

        let mut rec = Recorder::new(gpu, &self.timer);
        let counters = &self.counters;
        rec.untimed(|enc| enc.clear_buffer(counters, 0, None));
        let mesh_buf = self.mesh.as_ref().expect("uploaded above");
        let targets = self.targets.as_ref().expect("created above");
        let (view_buf, _) = self.view_buf.as_ref().expect("created above");
        let view_size = wgpu::BufferSize::new(std::mem::size_of::<ViewUniforms>() as u64);
        let g0 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("view"),
            layout: &self.screen.view,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: view_buf,
                        offset: 0,
                        size: view_size,
                    }),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: lights_buf.as_entire_binding(),
                },
            ],
        });
        let aniso = opts.filter.max_aniso() as u16;
        let material = &scene.material;
        let levels = material.level_count();
        let plan = match planning {
            Planning::Ready(plan) => plan,
            Planning::NeedsFeedback(pending)
                if pending.so_far().level_rule == LevelRule::TexelFeedback =>
            {
                // The texels the screen reads, from the CPU crate's visibility pass, so that both
                // renderers light the same texels.
                let projected = Projected::new(mesh, cam).map_err(|_| RenderError::CameraInside)?;
                let visibility = screen_visibility(scene, &projected);
                let feedback = screen_feedback(scene, &visibility, pending.so_far());
                pending.finish(feedback, scene, cam)
            }
            Planning::NeedsFeedback(pending) => {
                // The pre-pass, then the one mid-frame read-back (feedback.rs).
                let u = self.view_uniforms(scene, cam, near, 0, opts.filter);
                gpu.queue.write_buffer(view_buf, 0, bytemuck::bytes_of(&u));
                let feedback = &self.feedback;
                rec.section("feedback", |enc, slot| {
                    {
                        let mut pass = targets.begin(enc, true, slot.render(true, false));
                        pass.set_pipeline(&feedback.pipeline);
                        pass.set_bind_group(0, &g0, &[0]);
                        pass.set_vertex_buffer(0, mesh_buf.vertices.slice(..));
                        pass.set_index_buffer(
                            mesh_buf.indices.slice(..),
                            wgpu::IndexFormat::Uint32,
                        );
                        pass.draw_indexed(0..mesh_buf.index_count, 0, 0..1);
                    }
                    feedback.encode_reduce(
                        gpu,
                        enc,
                        slot,
                        &targets.color_view,
                        (cam.width, cam.height),
                    );
                })?;
                let sub = rec.submit_so_far();
                let bytes = gpu.read_buffer(&feedback.result_read, 4, sub)?;
                let lambda_min =
                    decode_ordered(u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]));
                pending.finish(Feedback::MinLod(lambda_min), scene, cam)
            }
        };
        let shaded_as = plan.shaded_as;
        let stats = plan.stats();

        // The chain this mode reads (uploaded when its content changed). The uploads are queue
        // writes, ordered before the next submission.
        let use_linear = plan.direct_chain() == Some(DirectChain::Linear);
        {
            let chain = if use_linear {
                &material.linear
            } else {
                &material.fitted
            };
            let slot = if use_linear {
                &mut self.linear
            } else {
                &mut self.fitted
            };
            let fp = chain_fingerprint(chain);
            if slot.as_ref().map(|c| c.fingerprint) != Some(fp) {
                *slot = Some(ChainTextures::upload(gpu, chain, fp)?);
            }
        }
        let mut spp = None;
        let mut lit_texels = None;
        match shaded_as {
            Mode::ScreenLinear | Mode::ScreenFitted => {
                let chain = if use_linear {
                    &self.linear
                } else {
                    &self.fitted
                };
                let chain = chain.as_ref().expect("uploaded above");
                let u = self.view_uniforms(scene, cam, near, 0, opts.filter);
                gpu.queue.write_buffer(view_buf, 0, bytemuck::bytes_of(&u));
                let samp = self
                    .samplers
                    .entry((aniso, 0))
                    .or_insert_with(|| sampler(gpu, aniso, 0));
                let g1 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("screen lobes"),
                    layout: &self.screen.lobes,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&chain.a),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&chain.p),
                        },
                        wgpu::BindGroupEntry {
                            binding: 3,
                            resource: wgpu::BindingResource::Sampler(samp),
                        },
                    ],
                });
                let pipeline = &self.screen.direct;
                rec.section("screen", |enc, slot| {
                    let mut pass = targets.begin(enc, true, slot.render(true, true));
                    pass.set_pipeline(pipeline);
                    pass.set_bind_group(0, &g0, &[0]);
                    pass.set_bind_group(1, &g1, &[]);
                    pass.set_vertex_buffer(0, mesh_buf.vertices.slice(..));
                    pass.set_index_buffer(mesh_buf.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh_buf.index_count, 0, 0..1);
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
                let fitted = self.fitted.as_ref().expect("uploaded above");
                let (w0, h0) = material.size();
                if !matches!(&self.lit, Some(l) if l.width0 == w0 && l.height0 == h0 && l.levels == levels)
                {
                    self.lit = Some(LitTexture::new(gpu, &self.mipgen, w0, h0, levels)?);
                }
                let lit = self.lit.as_mut().expect("created above");
                let (wm, hm) = lit.level_size(m);
                lit_texels = Some(wm as u64 * hm as u64);
                // The plan's triangles (culled on the CPU, in mesh order).
                let culled_indices;
                let (indices, index_count) = if lit_plan.triangles.len() < mesh.triangles.len() {
                    let kept: Vec<u32> = lit_plan
                        .triangles
                        .iter()
                        .flat_map(|&t| mesh.triangles[t as usize])
                        .collect();
                    culled_indices = index_buffer(gpu, "tsl indices", &kept);
                    (&culled_indices, kept.len() as u32)
                } else {
                    (&mesh_buf.indices, mesh_buf.index_count)
                };
                let (origin, nx, ny) = uv_offsets(mesh_buf.uv_bounds);
                if nx.saturating_mul(ny) > MAX_UV_INSTANCES {
                    return Err(GpuError::TooLarge {
                        what: format!("the texture coordinates' range ({nx}×{ny} repeats)"),
                        size: nx as u64 * ny as u64,
                        limit_name: "MAX_UV_INSTANCES",
                        limit: MAX_UV_INSTANCES as u64,
                    });
                }
                let range = ((depth.far - depth.near) as f64).max(1e-12);
                let scale = 0.98 / range;
                let tu = TslUniforms {
                    view_z: view_z_row(cam),
                    eye: cam.eye.to_array(),
                    kd: scene.surface.kd,
                    ks: scene.surface.ks,
                    light_count: scene.lights.len() as u32,
                    level: m,
                    instances_x: nx,
                    offset_origin: origin,
                    depth_near: (depth.near as f64 - 0.01 / scale) as f32,
                    depth_scale: scale as f32,
                };
                let depth = lit.depth(gpu, m).clone();
                let lit = self.lit.as_ref().expect("created above");
                let target = &lit.level_views[m as usize];
                let draw = TslDraw {
                    uniforms: tu,
                    target,
                    depth: &depth,
                    vertices: &mesh_buf.vertices,
                    indices,
                    index_count,
                    instances: nx * ny,
                    lights: lights_buf,
                    counters,
                    lobes: fitted,
                };
                let tsl = &self.tsl;
                rec.section("tsl-lighting", |enc, slot| {
                    tsl.encode(gpu, enc, slot, &draw)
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
                let u = self.view_uniforms(scene, cam, near, m, opts.filter);
                gpu.queue.write_buffer(view_buf, 0, bytemuck::bytes_of(&u));
                let samp = self
                    .samplers
                    .entry((aniso, m))
                    .or_insert_with(|| sampler(gpu, aniso, m));
                let g1 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("screen lit"),
                    layout: &self.screen.lit,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::TextureView(&lit.full),
                        },
                        wgpu::BindGroupEntry {
                            binding: 3,
                            resource: wgpu::BindingResource::Sampler(samp),
                        },
                    ],
                });
                let pipeline = &self.screen.tsl;
                rec.section("screen", |enc, slot| {
                    let mut pass = targets.begin(enc, true, slot.render(true, true));
                    pass.set_pipeline(pipeline);
                    pass.set_bind_group(0, &g0, &[0]);
                    pass.set_bind_group(1, &g1, &[]);
                    pass.set_vertex_buffer(0, mesh_buf.vertices.slice(..));
                    pass.set_index_buffer(mesh_buf.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh_buf.index_count, 0, 0..1);
                })?;
            }
            Mode::Reference => {
                let reference = self.reference.as_ref().expect("checked above");
                let fitted = self.fitted.as_ref().expect("uploaded above");
                let pattern = &plan.pattern;
                let mut data = vec![0u8; (self.view_stride * pattern.len() as u64) as usize];
                for (s, o) in pattern.iter().enumerate() {
                    let mut jittered = *cam;
                    jittered.pan = [cam.pan[0] + 0.5 - o[0], cam.pan[1] + 0.5 - o[1]];
                    let u = self.view_uniforms(scene, &jittered, near, 0, opts.filter);
                    let at = s * self.view_stride as usize;
                    data[at..at + std::mem::size_of::<ViewUniforms>()]
                        .copy_from_slice(bytemuck::bytes_of(&u));
                }
                gpu.queue.write_buffer(view_buf, 0, &data);
                let g1 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("reference lobes"),
                    layout: &reference.lobes,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&fitted.a),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&fitted.p),
                        },
                    ],
                });
                let n = pattern.len();
                let stride = self.view_stride;
                spp = Some(n as u32);
                let sample_view = targets.sample_view();
                let acc_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("accumulate"),
                    layout: &reference.accumulate_layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(sample_view),
                    }],
                });
                rec.section("reference", |enc, slot| {
                    for s in 0..n {
                        {
                            let mut pass = targets.pass(
                                enc,
                                sample_view,
                                true,
                                true,
                                slot.render(s == 0, false),
                            );
                            pass.set_pipeline(&reference.pipeline);
                            pass.set_bind_group(0, &g0, &[(s as u64 * stride) as u32]);
                            pass.set_bind_group(1, &g1, &[]);
                            pass.set_vertex_buffer(0, mesh_buf.vertices.slice(..));
                            pass.set_index_buffer(
                                mesh_buf.indices.slice(..),
                                wgpu::IndexFormat::Uint32,
                            );
                            pass.draw_indexed(0..mesh_buf.index_count, 0, 0..1);
                        }
                        let mut pass = targets.pass(
                            enc,
                            &targets.color_view,
                            s == 0,
                            false,
                            slot.render(false, s + 1 == n),
                        );
                        pass.set_pipeline(&reference.accumulate);
                        pass.set_bind_group(0, &acc_group, &[]);
                        pass.draw(0..3, 0..1);
                    }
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

impl Targets {
    fn new(gpu: &Gpu, width: u32, height: u32) -> Result<Targets, GpuError> {
        let color = crate::resources::texture_2d(
            gpu,
            "screen target",
            width,
            height,
            SCREEN_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth = crate::resources::texture_2d(
            gpu,
            "screen depth",
            width,
            height,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let sample = crate::resources::texture_2d(
            gpu,
            "reference sub-sample",
            width,
            height,
            SCREEN_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let padded_row = (width * 16).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let size = padded_row as u64 * height as u64;
        if size > gpu.limits.max_buffer_size {
            return Err(GpuError::TooLarge {
                what: format!("the read-back of a {width}×{height} image"),
                size,
                limit_name: "max_buffer_size",
                limit: gpu.limits.max_buffer_size,
            });
        }
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("screen read-back"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Targets {
            width,
            height,
            color_view: color.create_view(&Default::default()),
            color,
            depth_view: depth.create_view(&Default::default()),
            sample_view: sample.create_view(&Default::default()),
            readback,
            padded_row,
        })
    }

    /// A render pass on the target: colour cleared when `clear` (else loaded), depth cleared.
    fn begin<'e>(
        &self,
        enc: &'e mut wgpu::CommandEncoder,
        clear: bool,
        timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) -> wgpu::RenderPass<'e> {
        self.pass(enc, &self.color_view, clear, true, timestamps)
    }

    /// The reference's sub-sample target.
    fn sample_view(&self) -> &wgpu::TextureView {
        &self.sample_view
    }

    /// A render pass on `color` (cleared to 0 when `clear`, else loaded), with the depth buffer
    /// (cleared) when `depth`.
    fn pass<'e>(
        &self,
        enc: &'e mut wgpu::CommandEncoder,
        color: &wgpu::TextureView,
        clear: bool,
        depth: bool,
        timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) -> wgpu::RenderPass<'e> {
        enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("screen"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: if clear {
                        wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
                    } else {
                        wgpu::LoadOp::Load
                    },
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: depth.then_some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: timestamps,
            occlusion_query_set: None,
            multiview_mask: None,
        })
    }

    fn copy_to_readback(&self, enc: &mut wgpu::CommandEncoder) {
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
    }
}
