//! The reference (eq. 1 by supersampling; `mipfit_render::render` `reference`): for each offset
//! of `mipfit_render::render::stratified_pattern`, a render pass with the projection jittered so
//! that each pixel centre lands on that sub-sample, every fragment shading the four bilinear
//! taps of the level-0 lobes (`shaders/reference.wgsl`) into a sub-sample target with the
//! ordinary depth test, then a full-screen pass (`shaders/accumulate.wgsl`) adding the visible
//! result into an `Rgba32Float` accumulator; divided by `spp` on read-back.
//!
//! Why one pass per sub-sample rather than MSAA: hardware sample positions are fixed patterns
//! of at most 8 or 16 samples, the CPU's are the R2-jittered stratified grid with any square
//! `spp` (64 by default); a pass per sub-sample puts every sample exactly where the CPU puts it
//! and gives it its own depth test, as the CPU's per-sample visibility.
//!
//! Why a separate accumulate pass: blending the shading pass straight into the accumulator
//! would add every fragment that passes the depth test when it arrives — surfaces behind the
//! visible one included, whenever they are drawn first. Additive f32 blending needs
//! `FLOAT32_BLENDABLE`.

use crate::context::Gpu;
use crate::resources::{pipeline_layout, shader_module, texture_entry};
use crate::screen::{mesh_pipeline, SCREEN_FORMAT};
use crate::shaders::Shader;
use wgpu::ShaderStages as S;

/// The reference pipelines.
pub struct ReferencePass {
    pub lobes: wgpu::BindGroupLayout,
    pub pipeline: wgpu::RenderPipeline,
    pub accumulate_layout: wgpu::BindGroupLayout,
    pub accumulate: wgpu::RenderPipeline,
}

/// Additive blending of every channel.
const ADD: wgpu::BlendState = wgpu::BlendState {
    color: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    },
    alpha: wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::One,
        dst_factor: wgpu::BlendFactor::One,
        operation: wgpu::BlendOperation::Add,
    },
};

impl ReferencePass {
    /// `None` without `FLOAT32_BLENDABLE`.
    pub fn new(gpu: &Gpu, view: &wgpu::BindGroupLayout) -> Option<ReferencePass> {
        if !gpu.features.contains(wgpu::Features::FLOAT32_BLENDABLE) {
            return None;
        }
        let device = &gpu.device;
        let lobes = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("reference lobes"),
            entries: &[
                texture_entry(0, true, S::FRAGMENT),
                texture_entry(1, true, S::FRAGMENT),
            ],
        });
        let module = shader_module(gpu, Shader::Reference);
        let pipeline = mesh_pipeline(
            gpu,
            "reference",
            &module,
            &pipeline_layout(gpu, "reference", &[view, &lobes]),
            "fs_main",
            None,
        );
        let accumulate_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("accumulate"),
            entries: &[texture_entry(0, false, S::FRAGMENT)],
        });
        let acc_module = shader_module(gpu, Shader::Accumulate);
        let accumulate = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("accumulate"),
            layout: Some(&pipeline_layout(gpu, "accumulate", &[&accumulate_layout])),
            vertex: wgpu::VertexState {
                module: &acc_module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &acc_module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: SCREEN_FORMAT,
                    blend: Some(ADD),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        Some(ReferencePass {
            lobes,
            pipeline,
            accumulate_layout,
            accumulate,
        })
    }
}
