//! Group 0 of the mesh passes on screen (`view.wgsl`, `brdf.wgsl`): the frame's
//! [`ViewUniforms`] — one, or one per reference sub-sample at a dynamic offset — and the lights;
//! and the one draw call every such pass makes ([`MeshDraw`]).

use crate::context::Gpu;
use crate::resources::{bind_group, MeshBuffers};
use crate::targets::Targets;
use crate::uniforms::ViewUniforms;

/// The view uniform buffer, grown to the most entries a frame has needed.
pub struct ViewBuffer {
    /// The buffer and its capacity in entries.
    buffer: Option<(wgpu::Buffer, u64)>,
    /// Bytes from one entry to the next (`min_uniform_buffer_offset_alignment`).
    stride: u64,
}

impl ViewBuffer {
    /// An empty buffer (allocated by [`ViewBuffer::reserve`]).
    pub fn new(gpu: &Gpu) -> ViewBuffer {
        let align = gpu.limits.min_uniform_buffer_offset_alignment as u64;
        ViewBuffer {
            buffer: None,
            stride: (std::mem::size_of::<ViewUniforms>() as u64).div_ceil(align) * align,
        }
    }

    /// Makes room for `entries` uniforms.
    pub fn reserve(&mut self, gpu: &Gpu, entries: u64) {
        if !matches!(&self.buffer, Some((_, cap)) if *cap >= entries) {
            self.buffer = Some((
                gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("view uniforms"),
                    size: self.stride * entries,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                entries,
            ));
        }
    }

    fn buffer(&self) -> &wgpu::Buffer {
        &self.buffer.as_ref().expect("reserved before use").0
    }

    /// Writes `views[i]` at entry `i` (a queue write: ordered before the next submission).
    pub fn write(&self, gpu: &Gpu, views: &[ViewUniforms]) {
        let size = std::mem::size_of::<ViewUniforms>();
        let stride = self.stride as usize;
        let mut data = vec![0u8; stride * views.len().saturating_sub(1) + size];
        for (i, u) in views.iter().enumerate() {
            data[i * stride..i * stride + size].copy_from_slice(bytemuck::bytes_of(u));
        }
        gpu.queue.write_buffer(self.buffer(), 0, &data);
    }

    /// Group 0 (`layout`: `ScreenPass::view`): entry 0 of this buffer at a dynamic offset, and
    /// `lights`.
    pub fn bind_group(
        &self,
        gpu: &Gpu,
        layout: &wgpu::BindGroupLayout,
        lights: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        let view = wgpu::BufferBinding {
            buffer: self.buffer(),
            offset: 0,
            size: wgpu::BufferSize::new(std::mem::size_of::<ViewUniforms>() as u64),
        };
        bind_group(
            gpu,
            "view",
            layout,
            &[
                (0, wgpu::BindingResource::Buffer(view)),
                (1, lights.as_entire_binding()),
            ],
        )
    }

    /// Bytes between entries.
    pub fn stride(&self) -> u64 {
        self.stride
    }
}

/// What every mesh pass on screen binds: the frame's targets, the mesh and group 0.
pub struct MeshDraw<'a> {
    pub targets: &'a Targets,
    pub mesh: &'a MeshBuffers,
    /// Group 0 ([`ViewBuffer::bind_group`]).
    pub view: &'a wgpu::BindGroup,
    /// [`ViewBuffer::stride`].
    pub stride: u64,
}

impl MeshDraw<'_> {
    /// Draws every triangle of the mesh with `pipeline`, group 0 at view entry `entry`, and
    /// `group1` as group 1 when given.
    pub fn draw(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipeline: &wgpu::RenderPipeline,
        entry: usize,
        group1: Option<&wgpu::BindGroup>,
    ) {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, self.view, &[(entry as u64 * self.stride) as u32]);
        if let Some(g) = group1 {
            pass.set_bind_group(1, g, &[]);
        }
        pass.set_vertex_buffer(0, self.mesh.vertices.slice(..));
        pass.set_index_buffer(self.mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.mesh.index_count, 0, 0..1);
    }
}
