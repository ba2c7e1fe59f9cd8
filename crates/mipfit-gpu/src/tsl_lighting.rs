//! The texture-space lighting pass (US 7,973,799 B2 FIG. 3 block 12, FIG. 5 step 33): the mesh
//! rasterized with its UVs as positions into the lit texture's level `m`, each texel shading its
//! own point-sampled lobe of level `m` (`shaders/tsl_lighting.wgsl`).
//!
//! Mirrors `mipfit_render::tsl` steps 1–2: texel centres, integer UV offsets as instances for
//! coordinates outside `[0, 1)` (REPEAT), a depth test on view depth so the point nearer the
//! camera wins where UVs overlap (ties to the earlier triangle), triangles culled on the CPU by
//! `mipfit_render::tsl::culled`. Known difference: the GPU's rasterizer decides texels exactly
//! on an edge by its own tie rule and float vertex positions, so a few edge texels can differ
//! from the CPU's (counted in `texels_shaded`).

use crate::context::Gpu;
use crate::resources::{
    buffer_entry, pipeline_layout, shader_module, texture_entry, vertex_layout, ChainTextures,
};
use crate::shaders::Shader;
use crate::timing::Slot;
use crate::uniforms::TslUniforms;
use wgpu::ShaderStages as S;

/// Format of the lit texture.
pub const LIT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// What the lighting pass clears the lit texture to: "no triangle covers this texel".
pub const UNCOVERED: f64 = -1.0;

/// Pipeline and layouts of the lighting pass.
pub struct TslLightingPass {
    group0: wgpu::BindGroupLayout,
    lobes: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
    uniform: wgpu::Buffer,
}

/// What one lighting pass draws.
pub struct TslDraw<'a> {
    pub uniforms: TslUniforms,
    /// Level `m` of the lit texture (render target).
    pub target: &'a wgpu::TextureView,
    /// Depth texture of level `m`'s size.
    pub depth: &'a wgpu::TextureView,
    pub vertices: &'a wgpu::Buffer,
    pub indices: &'a wgpu::Buffer,
    pub index_count: u32,
    /// `instances_x × instances_y` integer UV offsets.
    pub instances: u32,
    pub lights: &'a wgpu::Buffer,
    pub counters: &'a wgpu::Buffer,
    pub lobes: &'a ChainTextures,
}

impl TslLightingPass {
    pub fn new(gpu: &Gpu) -> TslLightingPass {
        let device = &gpu.device;
        let group0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tsl group 0"),
            entries: &[
                buffer_entry(
                    0,
                    wgpu::BufferBindingType::Uniform,
                    false,
                    S::VERTEX_FRAGMENT,
                ),
                buffer_entry(
                    1,
                    wgpu::BufferBindingType::Storage { read_only: true },
                    false,
                    S::FRAGMENT,
                ),
                buffer_entry(
                    2,
                    wgpu::BufferBindingType::Storage { read_only: false },
                    false,
                    S::FRAGMENT,
                ),
            ],
        });
        let lobes = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tsl lobes"),
            entries: &[
                texture_entry(0, true, S::FRAGMENT),
                texture_entry(1, true, S::FRAGMENT),
            ],
        });
        let module = shader_module(gpu, Shader::TslLighting);
        let layout = pipeline_layout(gpu, "tsl lighting", &[&group0, &lobes]);
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("tsl lighting"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(vertex_layout())],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: LIT_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tsl uniforms"),
            size: std::mem::size_of::<TslUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        TslLightingPass {
            group0,
            lobes,
            pipeline,
            uniform,
        }
    }

    /// Encodes the lighting pass (one render pass: the whole section).
    pub fn encode(
        &self,
        gpu: &Gpu,
        enc: &mut wgpu::CommandEncoder,
        slot: Slot<'_>,
        d: &TslDraw<'_>,
    ) {
        gpu.queue
            .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&d.uniforms));
        let g0 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tsl group 0"),
            layout: &self.group0,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: d.lights.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: d.counters.as_entire_binding(),
                },
            ],
        });
        let g1 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tsl lobes"),
            layout: &self.lobes,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&d.lobes.a),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&d.lobes.p),
                },
            ],
        });
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("tsl lighting"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: d.target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: UNCOVERED,
                        g: 0.0,
                        b: 0.0,
                        a: 0.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: d.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: slot.render(true, true),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if d.index_count > 0 && d.instances > 0 {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &g0, &[]);
            pass.set_bind_group(1, &g1, &[]);
            pass.set_vertex_buffer(0, d.vertices.slice(..));
            pass.set_index_buffer(d.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..d.index_count, 0, 0..d.instances);
        }
    }
}

/// The integer UV offsets that bring every part of `[u_min, u_max] × [v_min, v_max]` into
/// `[0, 1)²`: `(origin, count_x, count_y)` with offsets `origin + (i, j)`, `i < count_x`,
/// `j < count_y` (a triangle with `u ∈ [0.9, 1.1]` is drawn at offsets 0 and −1).
pub fn uv_offsets(bounds: [f32; 4]) -> ([i32; 2], u32, u32) {
    let axis = |lo: f32, hi: f32| -> (i32, u32) {
        if !(lo.is_finite() && hi.is_finite()) || lo > hi {
            return (0, 1);
        }
        // Offset o overlaps [0, 1) iff lo + o < 1 and hi + o > 0.
        let first = (-hi).floor() as i32 + 1;
        let last = (1.0 - lo).ceil() as i32 - 1;
        (first, (last - first + 1).max(1) as u32)
    };
    let (ox, nx) = axis(bounds[0], bounds[1]);
    let (oy, ny) = axis(bounds[2], bounds[3]);
    ([ox, oy], nx, ny)
}

#[cfg(test)]
mod tests {
    use super::uv_offsets;

    #[test]
    fn offsets_cover_the_repeat() {
        assert_eq!(uv_offsets([0.0, 1.0, 0.0, 1.0]), ([0, 0], 1, 1));
        assert_eq!(uv_offsets([0.0, 1.999, 0.0, 1.0]), ([-1, 0], 2, 1));
        assert_eq!(uv_offsets([-0.5, 0.5, 0.25, 0.75]), ([0, 0], 2, 1));
    }
}
