//! The screen target of a frame, kept across frames of the same size: the `Rgba32Float`
//! colour (r radiance, g coverage, b the shader's λ; for `reference` the sums over the
//! sub-samples: r Σ radiance, g sub-samples that saw the mesh, b BRDF taps), the reversed-depth
//! `Depth32Float` buffer, the reference's sub-sample target, and the read-back buffer (rows
//! padded to `COPY_BYTES_PER_ROW_ALIGNMENT`).

use crate::context::Gpu;
use crate::error::GpuError;
use crate::resources::texture_2d;
use crate::screen::{DEPTH_FORMAT, SCREEN_FORMAT};

/// The screen target and its read-back buffer.
pub struct Targets {
    pub width: u32,
    pub height: u32,
    pub color: wgpu::Texture,
    pub color_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    /// One reference sub-sample (`SCREEN_FORMAT`).
    pub sample_view: wgpu::TextureView,
    pub readback: wgpu::Buffer,
    /// Bytes per row of [`Targets::readback`].
    pub padded_row: u32,
}

impl Targets {
    /// The targets of a `width × height` image.
    ///
    /// # Errors
    /// [`GpuError::TooLarge`] when the read-back buffer exceeds `max_buffer_size`.
    pub fn new(gpu: &Gpu, width: u32, height: u32) -> Result<Targets, GpuError> {
        let color = texture_2d(
            gpu,
            "screen target",
            width,
            height,
            SCREEN_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth = texture_2d(
            gpu,
            "screen depth",
            width,
            height,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        let sample = texture_2d(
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
    pub fn begin<'e>(
        &self,
        enc: &'e mut wgpu::CommandEncoder,
        clear: bool,
        timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) -> wgpu::RenderPass<'e> {
        self.pass(enc, &self.color_view, clear, true, timestamps)
    }

    /// A render pass on `color` (cleared to 0 when `clear`, else loaded), with the depth buffer
    /// (cleared) when `depth`.
    pub fn pass<'e>(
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

    /// Copies the colour target into [`Targets::readback`].
    pub fn copy_to_readback(&self, enc: &mut wgpu::CommandEncoder) {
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
