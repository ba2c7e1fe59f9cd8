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
use crate::resources::{
    bind_group, pipeline_layout, shader_module, shading_module, texture, texture_entry,
    ChainTextures, ANISO_BINDING, APPEARANCE_BINDING,
};
use crate::screen::{mesh_pipeline, SCREEN_FORMAT};
use crate::shaders::Shader;
use crate::timing::Slot;
use crate::uniforms::ViewUniforms;
use crate::view::MeshDraw;
use mipfit_core::Brdf;
use mipfit_render::camera::Camera;
use wgpu::ShaderStages as S;

/// The reference pipelines.
pub struct ReferencePass {
    lobes: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
    accumulate_layout: wgpu::BindGroupLayout,
    accumulate: wgpu::RenderPipeline,
}

/// The camera of sub-sample offset `o` (within the pixel, `[0, 1)²`): `cam` with its principal
/// point moved so that every pixel centre lands on that offset.
pub fn jittered(cam: &Camera, o: [f32; 2]) -> Camera {
    let mut jittered = *cam;
    jittered.pan = [cam.pan[0] + 0.5 - o[0], cam.pan[1] + 0.5 - o[1]];
    jittered
}

/// The view uniforms of every sub-sample: `view(jittered camera)` for each offset of `pattern`,
/// in order (entry `s` of the view buffer is sub-sample `s`).
pub fn sample_views(
    cam: &Camera,
    pattern: &[[f32; 2]],
    view: impl Fn(&Camera) -> ViewUniforms,
) -> Vec<ViewUniforms> {
    pattern.iter().map(|&o| view(&jittered(cam, o))).collect()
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
    /// The pipelines for lobe model `brdf` with group 0 `view`; `None` without
    /// `FLOAT32_BLENDABLE`.
    pub fn new(gpu: &Gpu, view: &wgpu::BindGroupLayout, brdf: Brdf) -> Option<ReferencePass> {
        if !gpu.features.contains(wgpu::Features::FLOAT32_BLENDABLE) {
            return None;
        }
        let device = &gpu.device;
        let lobes = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("reference lobes"),
            entries: &[
                texture_entry(0, true, S::FRAGMENT),
                texture_entry(1, true, S::FRAGMENT),
                texture_entry(APPEARANCE_BINDING, true, S::FRAGMENT),
                texture_entry(ANISO_BINDING, true, S::FRAGMENT),
            ],
        });
        let module = shading_module(gpu, Shader::Reference, brdf);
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

    /// Encodes the reference (the whole section): for each of `samples` sub-samples, the
    /// shading pass of the level-0 lobes of `fitted` into the sub-sample target (group 0 at
    /// view entry `s`, written by the caller from [`sample_views`]), then the accumulate pass
    /// adding it into the colour target (cleared by the first).
    pub fn encode(
        &self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        slot: Slot<'_>,
        draw: &MeshDraw<'_>,
        fitted: &ChainTextures,
        samples: usize,
    ) {
        let targets = draw.targets;
        let lobes = bind_group(gpu, "reference lobes", &self.lobes, &fitted.bindings());
        let sample_view = &targets.sample_view;
        let acc_group = bind_group(
            gpu,
            "accumulate",
            &self.accumulate_layout,
            &[(0, texture(sample_view))],
        );
        for s in 0..samples {
            {
                let mut pass =
                    targets.pass(enc, sample_view, true, true, slot.render(s == 0, false));
                draw.draw(&mut pass, &self.pipeline, s, Some(&lobes));
            }
            let mut pass = targets.pass(
                enc,
                &targets.color_view,
                s == 0,
                false,
                slot.render(false, s + 1 == samples),
            );
            pass.set_pipeline(&self.accumulate);
            pass.set_bind_group(0, &acc_group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}
