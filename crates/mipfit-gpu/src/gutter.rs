//! The gutter of the lit texture (`mipfit_render::tsl` step 3): every texel no triangle covered
//! takes the value of a nearest covered texel, so that filtering never reads an unlit texel at
//! any level. A jump flood (`shaders/gutter.wgsl`) on the CPU's metric (4-neighbourhood
//! distance on the torus), in `⌈log2 max(w, h)⌉ + 1` dispatches: a fixed count, no read-back.
//!
//! Based on: Rong & Tan 2006, "Jump flooding in GPU with applications to Voronoi diagram and
//! distance transform" (JFA+1 variant).
//!
//! Why not the CPU's algorithm: the CPU fills by a breadth-first search from all covered texels
//! in scan order, which is sequential. Iterated one-texel dilation gives the same distances but
//! needs as many dispatches as the widest gap (hundreds when culling leaves half the texture
//! empty) and a read-back to know when to stop. The jump flood fills every texel in a fixed
//! number of steps; it picks a seed at the least distance it has seen (ties to the lower texel
//! index), so gutter texels can take a different (equally near, or rarely slightly farther)
//! covered texel than the CPU's. Covered texels and their values are untouched.

use crate::context::Gpu;
use crate::error::GpuError;
use crate::resources::{
    bind_group, buffer_entry, pipeline_layout, shader_module, storage_texture_entry, texture,
    texture_entry,
};
use crate::shaders::Shader;
use crate::timing::Slot;
use crate::uniforms::JfaUniforms;
use wgpu::BufferBindingType as B;
use wgpu::ShaderStages as S;

/// Side of the square workgroups of `gutter.wgsl` (16 × 16: llvmpipe pays per workgroup).
const WORKGROUP: u32 = 16;

/// Most jump-flood dispatches (init, steps, resolve) a texture up to 2^30 texels wide needs.
const MAX_DISPATCHES: u64 = 40;

/// The gutter pipelines and their buffers.
pub struct GutterPass {
    group0: wgpu::BindGroupLayout,
    lit_in: wgpu::BindGroupLayout,
    lit_out: wgpu::BindGroupLayout,
    init: wgpu::ComputePipeline,
    step: wgpu::ComputePipeline,
    resolve: wgpu::ComputePipeline,
    uniform: wgpu::Buffer,
    stride: u64,
    /// Seeds (two, ping-pong) and values, sized for `capacity` texels.
    buffers: Option<(u64, [wgpu::Buffer; 3])>,
}

impl GutterPass {
    pub fn new(gpu: &Gpu) -> GutterPass {
        let device = &gpu.device;
        let group0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gutter group 0"),
            entries: &[
                buffer_entry(0, B::Uniform, true, S::COMPUTE),
                buffer_entry(1, B::Storage { read_only: true }, false, S::COMPUTE),
                buffer_entry(2, B::Storage { read_only: false }, false, S::COMPUTE),
                buffer_entry(3, B::Storage { read_only: false }, false, S::COMPUTE),
                buffer_entry(4, B::Storage { read_only: false }, false, S::COMPUTE),
            ],
        });
        let lit_in = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gutter lit in"),
            entries: &[texture_entry(0, false, S::COMPUTE)],
        });
        let lit_out = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("gutter lit out"),
            entries: &[storage_texture_entry(1)],
        });
        let module = shader_module(gpu, Shader::Gutter);
        let make = |entry: &str, layouts: &[&wgpu::BindGroupLayout]| {
            let pl = pipeline_layout(gpu, entry, layouts);
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pl),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let init = make("jfa_init", &[&group0, &lit_in]);
        let step = make("jfa_step", &[&group0]);
        let resolve = make("jfa_resolve", &[&group0, &lit_out]);
        let align = gpu.limits.min_uniform_buffer_offset_alignment as u64;
        let stride = (std::mem::size_of::<JfaUniforms>() as u64).div_ceil(align) * align;
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("jfa uniforms"),
            size: stride * MAX_DISPATCHES,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        GutterPass {
            group0,
            lit_in,
            lit_out,
            init,
            step,
            resolve,
            uniform,
            stride,
            buffers: None,
        }
    }

    /// The jump-flood step sizes for a `w × h` texture: `2^⌈log2 n⌉⁻¹ … 2, 1, 1`.
    pub fn step_sizes(w: u32, h: u32) -> Vec<u32> {
        let n = w.max(h);
        if n <= 1 {
            return Vec::new();
        }
        let mut k = n.next_power_of_two() / 2;
        let mut out = Vec::new();
        while k >= 1 {
            out.push(k);
            k /= 2;
        }
        out.push(1);
        out
    }

    /// Encodes the gutter fill of `level` (`w × h`) as one compute pass.
    pub fn encode(
        &mut self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        slot: Slot<'_>,
        level: &wgpu::TextureView,
        (w, h): (u32, u32),
        counters: &wgpu::Buffer,
    ) -> Result<(), GpuError> {
        let texels = w as u64 * h as u64;
        if w > 0xffff || h > 0xffff {
            return Err(GpuError::TooLarge {
                what: format!("the lit level ({w}×{h}) for the gutter's packed coordinates"),
                size: w.max(h) as u64,
                limit_name: "65535 (16-bit packed seed coordinates)",
                limit: 0xffff,
            });
        }
        gpu.check_storage_size("the gutter's seed buffer", texels * 4)?;
        if !matches!(&self.buffers, Some((cap, _)) if *cap >= texels) {
            let make = |label| {
                gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: texels * 4,
                    usage: wgpu::BufferUsages::STORAGE,
                    mapped_at_creation: false,
                })
            };
            self.buffers = Some((
                texels,
                [make("jfa seeds 0"), make("jfa seeds 1"), make("jfa values")],
            ));
        }
        let bufs = &self.buffers.as_ref().expect("just created").1;
        let steps = Self::step_sizes(w, h);
        let mut data = vec![0u8; (self.stride * (steps.len() as u64 + 2)) as usize];
        for (i, k) in std::iter::once(0)
            .chain(steps.iter().copied())
            .chain(std::iter::once(0))
            .enumerate()
        {
            let u = JfaUniforms {
                size: [w, h],
                step: [k % w, k % h],
            };
            let at = i * self.stride as usize;
            data[at..at + std::mem::size_of::<JfaUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(&u));
        }
        gpu.queue.write_buffer(&self.uniform, 0, &data);
        let uniform_binding = wgpu::BufferBinding {
            buffer: &self.uniform,
            offset: 0,
            size: wgpu::BufferSize::new(std::mem::size_of::<JfaUniforms>() as u64),
        };
        // pp[j]: seeds_in = seeds j, seeds_out = seeds 1 − j.
        let pp: Vec<wgpu::BindGroup> = (0..2)
            .map(|j| {
                bind_group(
                    gpu,
                    "jfa ping-pong",
                    &self.group0,
                    &[
                        (0, wgpu::BindingResource::Buffer(uniform_binding.clone())),
                        (1, bufs[j].as_entire_binding()),
                        (2, bufs[1 - j].as_entire_binding()),
                        (3, bufs[2].as_entire_binding()),
                        (4, counters.as_entire_binding()),
                    ],
                )
            })
            .collect();
        let lit_in = bind_group(gpu, "gutter lit in", &self.lit_in, &[(0, texture(level))]);
        let lit_out = bind_group(gpu, "gutter lit out", &self.lit_out, &[(1, texture(level))]);
        let groups = (w.div_ceil(WORKGROUP), h.div_ceil(WORKGROUP));
        let off = |i: usize| (i as u64 * self.stride) as u32;
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("gutter"),
            timestamp_writes: slot.compute(),
        });
        // Init writes seeds 0 (through pp[1]).
        pass.set_pipeline(&self.init);
        pass.set_bind_group(0, &pp[1], &[off(0)]);
        pass.set_bind_group(1, &lit_in, &[]);
        pass.dispatch_workgroups(groups.0, groups.1, 1);
        let mut cur = 0usize;
        pass.set_pipeline(&self.step);
        for i in 0..steps.len() {
            pass.set_bind_group(0, &pp[cur], &[off(i + 1)]);
            pass.dispatch_workgroups(groups.0, groups.1, 1);
            cur = 1 - cur;
        }
        pass.set_pipeline(&self.resolve);
        pass.set_bind_group(0, &pp[cur], &[off(steps.len() + 1)]);
        pass.set_bind_group(1, &lit_out, &[]);
        pass.dispatch_workgroups(groups.0, groups.1, 1);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::GutterPass;

    #[test]
    fn step_sizes_reach_every_offset() {
        assert_eq!(GutterPass::step_sizes(1, 1), Vec::<u32>::new());
        assert_eq!(GutterPass::step_sizes(2, 1), vec![1, 1]);
        assert_eq!(
            GutterPass::step_sizes(128, 64),
            vec![64, 32, 16, 8, 4, 2, 1, 1]
        );
        assert_eq!(
            GutterPass::step_sizes(100, 3),
            vec![64, 32, 16, 8, 4, 2, 1, 1]
        );
    }
}
