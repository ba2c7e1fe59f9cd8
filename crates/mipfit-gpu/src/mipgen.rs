//! Box-filtered MIP levels of the lit texture (US 7,973,799 B2 FIG. 5 step 34;
//! `mipfit_render::texture::MipChain::box_filtered`), one compute dispatch per level
//! (`shaders/mipgen.wgsl`).
//!
//! The weights are those of the CPU, `mipfit_core::chain::axis_weights` (exact fractional
//! coverage of level-0 footprints; two taps of ½ per axis — the 2×2 mean — for power-of-two
//! sizes), computed once per texture size and uploaded as a tap table. The GPU accumulates in
//! f32 where the CPU uses f64.

use crate::context::Gpu;
use crate::error::GpuError;
use crate::resources::{
    bind_group, buffer_entry, pipeline_layout, shader_module, storage_texture_entry, texture,
    texture_entry,
};
use crate::shaders::Shader;
use crate::uniforms::{MipUniforms, Tap};
use mipfit_core::chain::axis_weights;
use mipfit_core::level_size;
use wgpu::util::DeviceExt;
use wgpu::ShaderStages as S;

/// The mip-generation pipeline.
pub struct MipgenPass {
    pub layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

/// The tap table and bind group that build level `L + 1` from level `L`.
pub struct MipStep {
    pub coarse: (u32, u32),
    pub bind_group: wgpu::BindGroup,
}

impl MipgenPass {
    pub fn new(gpu: &Gpu) -> MipgenPass {
        let layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("mipgen"),
                entries: &[
                    buffer_entry(0, wgpu::BufferBindingType::Uniform, false, S::COMPUTE),
                    buffer_entry(
                        1,
                        wgpu::BufferBindingType::Storage { read_only: true },
                        false,
                        S::COMPUTE,
                    ),
                    buffer_entry(
                        2,
                        wgpu::BufferBindingType::Storage { read_only: true },
                        false,
                        S::COMPUTE,
                    ),
                    texture_entry(3, false, S::COMPUTE),
                    storage_texture_entry(4),
                ],
            });
        let module = shader_module(gpu, Shader::Mipgen);
        let pl = pipeline_layout(gpu, "mipgen", &[&layout]);
        let pipeline = gpu
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("mipgen"),
                layout: Some(&pl),
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            });
        MipgenPass { layout, pipeline }
    }

    /// The steps of a texture of level-0 size `w0 × h0` whose level views are `views` (one per
    /// level): step `L` reads `views[L]` and writes `views[L + 1]`.
    pub fn steps(
        &self,
        gpu: &Gpu,
        w0: u32,
        h0: u32,
        views: &[wgpu::TextureView],
    ) -> Result<Vec<MipStep>, GpuError> {
        let mut steps = Vec::new();
        for l in 0..views.len().saturating_sub(1) {
            let l = l as u32;
            let (fw, fh) = (level_size(w0, l), level_size(h0, l));
            let (cw, ch) = (level_size(w0, l + 1), level_size(h0, l + 1));
            let mut ranges: Vec<[u32; 2]> = Vec::with_capacity((cw + ch) as usize);
            let mut taps: Vec<Tap> = Vec::new();
            for axis in [axis_weights(w0, fw, cw), axis_weights(h0, fh, ch)] {
                for cell in axis {
                    ranges.push([taps.len() as u32, cell.len() as u32]);
                    taps.extend(cell.iter().map(|&(i, w)| Tap {
                        index: i,
                        weight: w as f32,
                    }));
                }
            }
            gpu.check_storage_size("the mip tap table", (taps.len() * 8) as u64)?;
            let uniform = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("mip uniforms"),
                    contents: bytemuck::bytes_of(&MipUniforms {
                        coarse_size: [cw, ch],
                        _pad: [0; 2],
                    }),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
            let rb = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("mip ranges"),
                    contents: bytemuck::cast_slice(&ranges),
                    usage: wgpu::BufferUsages::STORAGE,
                });
            let tb = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("mip taps"),
                    contents: bytemuck::cast_slice(&taps),
                    usage: wgpu::BufferUsages::STORAGE,
                });
            let bind_group = bind_group(
                gpu,
                "mipgen",
                &self.layout,
                &[
                    (0, uniform.as_entire_binding()),
                    (1, rb.as_entire_binding()),
                    (2, tb.as_entire_binding()),
                    (3, texture(&views[l as usize])),
                    (4, texture(&views[l as usize + 1])),
                ],
            );
            steps.push(MipStep {
                coarse: (cw, ch),
                bind_group,
            });
        }
        Ok(steps)
    }

    /// Encodes levels `m + 1 …` (one compute pass, one dispatch per level; wgpu orders them).
    pub fn encode(
        &self,
        enc: &mut wgpu::CommandEncoder,
        slot: crate::timing::Slot<'_>,
        steps: &[MipStep],
        m: u32,
    ) {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("mipgen"),
            timestamp_writes: slot.compute(),
        });
        pass.set_pipeline(&self.pipeline);
        for step in steps.iter().skip(m as usize) {
            pass.set_bind_group(0, &step.bind_group, &[]);
            pass.dispatch_workgroups(step.coarse.0.div_ceil(8), step.coarse.1.div_ceil(8), 1);
        }
    }
}
