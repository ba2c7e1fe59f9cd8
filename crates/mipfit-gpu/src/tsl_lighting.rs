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
use crate::error::GpuError;
use crate::projection::view_z_row;
use crate::resources::{
    bind_group, buffer_entry, index_buffer, pipeline_layout, shading_module, texture_entry,
    vertex_layout, ChainTextures, MeshBuffers, ANISO_BINDING, APPEARANCE_BINDING,
};
use crate::shaders::Shader;
use crate::timing::Slot;
use crate::uniforms::{appearance_flags, TslUniforms};
use mipfit_core::Brdf;
use mipfit_render::camera::Camera;
use mipfit_render::plan::{DepthRange, LitPlan};
use mipfit_render::render::Scene;
use wgpu::ShaderStages as S;

/// Format of the lit texture.
pub const LIT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// What the lighting pass clears the lit texture to: "no triangle covers this texel".
pub const UNCOVERED: f64 = -1.0;

/// Most integer UV offsets (instances) of the lighting pass.
const MAX_UV_INSTANCES: u32 = 4096;

/// Pipeline and layouts of the lighting pass.
pub struct TslLightingPass {
    group0: wgpu::BindGroupLayout,
    lobes: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
    uniform: wgpu::Buffer,
}

/// What one lighting pass draws ([`TslDraw::new`]).
pub struct TslDraw<'a> {
    pub uniforms: TslUniforms,
    /// Level `m` of the lit texture (render target).
    pub target: &'a wgpu::TextureView,
    /// Depth texture of level `m`'s size.
    pub depth: &'a wgpu::TextureView,
    pub mesh: &'a MeshBuffers,
    /// The plan's triangles when culling dropped some (`None`: the mesh's own index buffer).
    pub culled: Option<wgpu::Buffer>,
    pub index_count: u32,
    /// `instances_x × instances_y` integer UV offsets.
    pub instances: u32,
    pub lights: &'a wgpu::Buffer,
    pub counters: &'a wgpu::Buffer,
    pub lobes: &'a ChainTextures,
}

/// The frame a lighting pass belongs to: the scene and its buffers, the camera, and the plan's
/// view-depth range.
#[derive(Clone, Copy)]
pub struct TslFrame<'a> {
    pub scene: &'a Scene,
    pub cam: &'a Camera,
    pub depth: DepthRange,
    pub mesh: &'a MeshBuffers,
    pub lights: &'a wgpu::Buffer,
    /// The TSL counters (fragments, covered texels), cleared at the start of the frame.
    pub counters: &'a wgpu::Buffer,
}

impl<'a> TslDraw<'a> {
    /// The lighting pass of `lit` (the plan's level `m` and triangles) into `target` (level
    /// `m` of the lit texture) with depth buffer `depth`, shading `lobes`: the plan's triangles
    /// (an index buffer of the kept ones when culling dropped any, in mesh order), the integer
    /// UV offsets that cover the mesh's UV range, and the uniforms (view depth mapped affinely
    /// into `[0, 1]` over the plan's depth range, with a margin).
    ///
    /// # Errors
    /// [`GpuError::TooLarge`] when the UV range needs more than 4096 offsets.
    pub fn new(
        gpu: &Gpu,
        frame: TslFrame<'a>,
        lit: &LitPlan,
        target: &'a wgpu::TextureView,
        depth: &'a wgpu::TextureView,
        lobes: &'a ChainTextures,
    ) -> Result<TslDraw<'a>, GpuError> {
        let TslFrame {
            scene,
            cam,
            depth: range,
            mesh,
            lights,
            counters,
        } = frame;
        let triangles = &scene.mesh.triangles;
        let (culled, index_count) = if lit.triangles.len() < triangles.len() {
            let kept: Vec<u32> = lit
                .triangles
                .iter()
                .flat_map(|&t| triangles[t as usize])
                .collect();
            let count = kept.len() as u32;
            (Some(index_buffer(gpu, "tsl indices", &kept)), count)
        } else {
            (None, mesh.index_count)
        };
        let (origin, nx, ny) = uv_offsets(mesh.uv_bounds);
        if nx.saturating_mul(ny) > MAX_UV_INSTANCES {
            return Err(GpuError::TooLarge {
                what: format!("the texture coordinates' range ({nx}×{ny} repeats)"),
                size: nx as u64 * ny as u64,
                limit_name: "MAX_UV_INSTANCES",
                limit: MAX_UV_INSTANCES as u64,
            });
        }
        let (appearance, kd_from_base) = appearance_flags(scene);
        let extent = ((range.far - range.near) as f64).max(1e-12);
        let scale = 0.98 / extent;
        let uniforms = TslUniforms {
            view_z: view_z_row(cam),
            eye: cam.eye.to_array(),
            kd: scene.surface.kd,
            ks: scene.surface.ks,
            light_count: scene.lights.len() as u32,
            level: lit.level,
            instances_x: nx,
            offset_origin: origin,
            depth_near: (range.near as f64 - 0.01 / scale) as f32,
            depth_scale: scale as f32,
            f0: scene.surface.f0,
            appearance,
            kd_from_base,
            ..TslUniforms::default()
        };
        Ok(TslDraw {
            uniforms,
            target,
            depth,
            mesh,
            culled,
            index_count,
            instances: nx * ny,
            lights,
            counters,
            lobes,
        })
    }
}

impl TslLightingPass {
    /// The pipeline for lobe model `brdf`.
    pub fn new(gpu: &Gpu, brdf: Brdf) -> TslLightingPass {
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
                texture_entry(APPEARANCE_BINDING, true, S::FRAGMENT),
                texture_entry(ANISO_BINDING, true, S::FRAGMENT),
            ],
        });
        let module = shading_module(gpu, Shader::TslLighting, brdf);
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
        let g0 = bind_group(
            gpu,
            "tsl group 0",
            &self.group0,
            &[
                (0, self.uniform.as_entire_binding()),
                (1, d.lights.as_entire_binding()),
                (2, d.counters.as_entire_binding()),
            ],
        );
        let g1 = bind_group(gpu, "tsl lobes", &self.lobes, &d.lobes.bindings());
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
            let indices = d.culled.as_ref().unwrap_or(&d.mesh.indices);
            pass.set_vertex_buffer(0, d.mesh.vertices.slice(..));
            pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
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
