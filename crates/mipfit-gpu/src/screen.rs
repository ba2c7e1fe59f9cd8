//! The screen passes (`mipfit_render::render`): `screen-linear` and `screen-fitted` sample the
//! lobe chain with hardware trilinear or anisotropic filtering and shade once per pixel;
//! `tsl` and `tsl-full` sample the lit chain (`shaders/screen.wgsl`, with `view.wgsl` and
//! `brdf.wgsl`).
//!
//! Targets: `Rgba32Float` colour (r radiance, g coverage, b the shader's λ) and `Depth32Float`
//! with reversed depth (`near / z`, test `Greater`: the CPU's larger-`1/z`-wins rule). The
//! sampler is REPEAT on both axes, linear min/mag/mip filters, `anisotropy_clamp` N for
//! anisotropic filtering (at most 16, what wgpu allows), and `lod_min_clamp = m` for the lit
//! chain of `tsl` (its levels below `m` are not written).
//!
//! Known difference from the CPU sampler (`mipfit_render::texture`): the hardware computes the
//! LOD from finite differences over 2×2 pixel quads (the CPU uses analytic derivatives at the
//! pixel centre), may approximate ρ as Vulkan allows, and implements anisotropic filtering its
//! own way (the CPU takes ⌈η⌉ trilinear probes along the major axis).

use crate::context::Gpu;
use crate::resources::{
    bind_group, buffer_entry, pipeline_layout, shading_module, texture, texture_entry,
    vertex_layout, ChainTextures, ANISO_BINDING, APPEARANCE_BINDING,
};
use crate::shaders::Shader;
use crate::timing::Slot;
use crate::view::MeshDraw;
use mipfit_core::Brdf;
use std::collections::HashMap;
use wgpu::ShaderStages as S;

/// Format of the screen target.
pub const SCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Format of the screen depth buffer.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Pipelines and layouts of the screen passes (the reference shares `view` and the vertex
/// stage).
pub struct ScreenPass {
    /// Group 0 of screen and reference: `ViewUniforms` (dynamic offset) and the lights.
    pub view: wgpu::BindGroupLayout,
    /// Group 1 of `fs_direct`: lobe textures and sampler.
    pub lobes: wgpu::BindGroupLayout,
    /// Group 1 of `fs_tsl`: lit texture and sampler.
    pub lit: wgpu::BindGroupLayout,
    pub direct: wgpu::RenderPipeline,
    pub tsl: wgpu::RenderPipeline,
}

/// What a screen pass samples.
#[derive(Clone, Copy)]
pub enum ScreenInput<'a> {
    /// `screen-linear`, `screen-fitted`: a lobe chain, shaded per pixel (`fs_direct`).
    Lobes(&'a ChainTextures),
    /// `tsl`, `tsl-full`: the lit texture, every level (`fs_tsl`).
    Lit(&'a wgpu::TextureView),
}

/// The depth state of the screen passes (reversed depth, nearer wins, ties to the earlier
/// triangle).
pub fn depth_state() -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(true),
        depth_compare: Some(wgpu::CompareFunction::Greater),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// A mesh pipeline with the screen vertex stage of `module`, fragment entry `fs`, one
/// `SCREEN_FORMAT` target with blend `blend`.
pub fn mesh_pipeline(
    gpu: &Gpu,
    label: &str,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    fs: &str,
    blend: Option<wgpu::BlendState>,
) -> wgpu::RenderPipeline {
    gpu.device
        .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(layout),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex_layout())],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(depth_state()),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some(fs),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: SCREEN_FORMAT,
                    blend,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
}

impl ScreenPass {
    /// The pipelines for lobe model `brdf`.
    pub fn new(gpu: &Gpu, brdf: Brdf) -> ScreenPass {
        let device = &gpu.device;
        let view = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view"),
            entries: &[
                buffer_entry(
                    0,
                    wgpu::BufferBindingType::Uniform,
                    true,
                    S::VERTEX_FRAGMENT,
                ),
                buffer_entry(
                    1,
                    wgpu::BufferBindingType::Storage { read_only: true },
                    false,
                    S::FRAGMENT,
                ),
            ],
        });
        let sampler_entry = wgpu::BindGroupLayoutEntry {
            binding: 3,
            visibility: S::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        };
        let lobes = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("screen lobes"),
            entries: &[
                texture_entry(0, true, S::FRAGMENT),
                texture_entry(1, true, S::FRAGMENT),
                texture_entry(APPEARANCE_BINDING, true, S::FRAGMENT),
                texture_entry(ANISO_BINDING, true, S::FRAGMENT),
                sampler_entry,
            ],
        });
        let lit = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("screen lit"),
            entries: &[texture_entry(2, true, S::FRAGMENT), sampler_entry],
        });
        let module = shading_module(gpu, Shader::Screen, brdf);
        let direct = mesh_pipeline(
            gpu,
            "screen direct",
            &module,
            &pipeline_layout(gpu, "screen direct", &[&view, &lobes]),
            "fs_direct",
            None,
        );
        let tsl = mesh_pipeline(
            gpu,
            "screen tsl",
            &module,
            &pipeline_layout(gpu, "screen tsl", &[&view, &lit]),
            "fs_tsl",
            None,
        );
        ScreenPass {
            view,
            lobes,
            lit,
            direct,
            tsl,
        }
    }

    /// Encodes the screen pass (one render pass: the whole section) into the target of
    /// `draw`, cleared first: the mesh with group 0 at view entry 0, sampling `input` with
    /// `sampler`.
    pub fn encode(
        &self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        slot: Slot<'_>,
        draw: &MeshDraw<'_>,
        input: ScreenInput<'_>,
        sampler: &wgpu::Sampler,
    ) {
        let samp = (3, wgpu::BindingResource::Sampler(sampler));
        let (pipeline, group) = match input {
            ScreenInput::Lobes(chain) => {
                let [a, p, appearance, aniso] = chain.bindings();
                let group = bind_group(
                    gpu,
                    "screen lobes",
                    &self.lobes,
                    &[a, p, appearance, aniso, samp],
                );
                (&self.direct, group)
            }
            ScreenInput::Lit(lit) => {
                let group = bind_group(gpu, "screen lit", &self.lit, &[(2, texture(lit)), samp]);
                (&self.tsl, group)
            }
        };
        let mut pass = draw.targets.begin(enc, true, slot.render(true, true));
        draw.draw(&mut pass, pipeline, 0, Some(&group));
    }
}

/// The screen samplers, one per `(anisotropy, lod_min)`, created on first use.
#[derive(Default)]
pub struct Samplers(HashMap<(u16, u32), wgpu::Sampler>);

impl Samplers {
    /// The sampler of [`sampler`]`(gpu, aniso, lod_min)`.
    pub fn get(&mut self, gpu: &Gpu, aniso: u16, lod_min: u32) -> &wgpu::Sampler {
        self.0
            .entry((aniso, lod_min))
            .or_insert_with(|| sampler(gpu, aniso, lod_min))
    }
}

/// The sampler of the screen passes: REPEAT, linear filters, `aniso` (1 = trilinear, ≤ 16),
/// LOD clamped to `[lod_min, 32]`.
pub fn sampler(gpu: &Gpu, aniso: u16, lod_min: u32) -> wgpu::Sampler {
    gpu.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("screen sampler"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        address_mode_w: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        lod_min_clamp: lod_min as f32,
        lod_max_clamp: 32.0,
        compare: None,
        anisotropy_clamp: aniso.clamp(1, 16),
        border_color: None,
    })
}
