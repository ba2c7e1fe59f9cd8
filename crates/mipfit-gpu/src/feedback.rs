//! The feedback level rule on the GPU (`mipfit_render::level::LevelRule::Feedback`, beyond the
//! patent): a visibility pre-pass writes the unclamped λ of every covered pixel centre
//! (`screen.wgsl` `fs_feedback`, the CPU's `texture::lod` formula on the shader's UV
//! derivatives), a compute pass reduces it to its minimum (`shaders/feedback.wgsl`), and the
//! host reads 4 bytes back and takes `m = mipfit_render::level::level_from_lambda(min λ)`.
//!
//! This is the one mid-frame synchronization of the renderer (the lit texture's level must be
//! known before the lighting pass is recorded). Known difference: the GPU's derivatives are
//! finite differences over 2×2 pixel quads, the CPU's analytic, so where `min λ` sits within a
//! few thousandths of an integer the two can pick levels one apart.

use crate::context::Gpu;
use crate::error::GpuError;
use crate::resources::{
    bind_group, buffer_entry, pipeline_layout, shader_module, shading_module, texture,
    texture_entry,
};
use crate::screen::mesh_pipeline;
use crate::shaders::Shader;
use crate::timing::Slot;
use crate::view::MeshDraw;
use mipfit_core::Brdf;
use wgpu::ShaderStages as S;

/// The feedback pipelines and the result buffers.
pub struct FeedbackPass {
    pipeline: wgpu::RenderPipeline,
    reduce_layout: wgpu::BindGroupLayout,
    reduce: wgpu::ComputePipeline,
    result: wgpu::Buffer,
    result_read: wgpu::Buffer,
}

impl FeedbackPass {
    /// The pipelines with group 0 `view`; the pre-pass is an entry point of the screen module,
    /// compiled for lobe model `brdf` (it shades nothing).
    pub fn new(gpu: &Gpu, view: &wgpu::BindGroupLayout, brdf: Brdf) -> FeedbackPass {
        let device = &gpu.device;
        let module = shading_module(gpu, Shader::Screen, brdf);
        let pipeline = mesh_pipeline(
            gpu,
            "feedback",
            &module,
            &pipeline_layout(gpu, "feedback", &[view]),
            "fs_feedback",
            None,
        );
        let reduce_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("feedback reduce"),
            entries: &[
                texture_entry(0, false, S::COMPUTE),
                buffer_entry(
                    1,
                    wgpu::BufferBindingType::Storage { read_only: false },
                    false,
                    S::COMPUTE,
                ),
            ],
        });
        let reduce_module = shader_module(gpu, Shader::Feedback);
        let reduce = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("feedback reduce"),
            layout: Some(&pipeline_layout(gpu, "feedback reduce", &[&reduce_layout])),
            module: &reduce_module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let result = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("feedback result"),
            size: 4,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let result_read = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("feedback read-back"),
            size: 4,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        FeedbackPass {
            pipeline,
            reduce_layout,
            reduce,
            result,
            result_read,
        }
    }

    /// Encodes the feedback section: the pre-pass (the mesh with group 0 at view entry 0, into
    /// the colour target of `draw`, cleared), the reduction of its λ to the minimum and the copy
    /// of the result to the read-back buffer ([`FeedbackPass::read_lambda_min`]).
    pub fn encode(
        &self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        slot: Slot<'_>,
        draw: &MeshDraw<'_>,
    ) {
        let targets = draw.targets;
        {
            let mut pass = targets.begin(enc, true, slot.render(true, false));
            draw.draw(&mut pass, &self.pipeline, 0, None);
        }
        gpu.queue
            .write_buffer(&self.result, 0, &u32::MAX.to_le_bytes());
        let group = bind_group(
            gpu,
            "feedback reduce",
            &self.reduce_layout,
            &[
                (0, texture(&targets.color_view)),
                (1, self.result.as_entire_binding()),
            ],
        );
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("feedback reduce"),
                timestamp_writes: slot.compute_part(false, true),
            });
            pass.set_pipeline(&self.reduce);
            pass.set_bind_group(0, &group, &[]);
            pass.dispatch_workgroups(targets.width.div_ceil(8), targets.height.div_ceil(8), 1);
        }
        enc.copy_buffer_to_buffer(&self.result, 0, &self.result_read, 0, 4);
    }

    /// The smallest λ of the pre-pass (`+∞` when no pixel is covered), read back once
    /// `submission` (which holds [`FeedbackPass::encode`]) has finished.
    pub fn read_lambda_min(
        &self,
        gpu: &Gpu,
        submission: wgpu::SubmissionIndex,
    ) -> Result<f32, GpuError> {
        let bytes = gpu.read_buffer(&self.result_read, 4, submission)?;
        Ok(decode_ordered(u32::from_le_bytes([
            bytes[0], bytes[1], bytes[2], bytes[3],
        ])))
    }
}

/// Decodes the order-preserving u32 of `feedback.wgsl` (`u32::MAX` = nothing covered = +∞).
pub fn decode_ordered(u: u32) -> f32 {
    if u == u32::MAX {
        return f32::INFINITY;
    }
    let bits = if u & 0x8000_0000 != 0 {
        u & 0x7fff_ffff
    } else {
        !u
    };
    f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::decode_ordered;

    fn ordered(x: f32) -> u32 {
        let b = x.to_bits();
        if b & 0x8000_0000 != 0 {
            !b
        } else {
            b | 0x8000_0000
        }
    }

    #[test]
    fn ordering_round_trips_and_is_monotonic() {
        let xs = [
            f32::NEG_INFINITY,
            -3.5,
            -1.0e-20,
            -0.0,
            0.0,
            1.0e-20,
            0.75,
            2.0,
            1.0e30,
        ];
        for w in xs.windows(2) {
            assert!(ordered(w[0]) <= ordered(w[1]), "{} {}", w[0], w[1]);
        }
        for x in xs {
            assert_eq!(decode_ordered(ordered(x)).to_bits(), x.to_bits());
        }
    }
}
