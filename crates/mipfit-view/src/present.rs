//! The present pass: the renderer's linear `Rgba32Float` screen target
//! ([`mipfit_gpu::GpuRenderer::target`]) copied to the swapchain image by a full-screen
//! triangle (`shaders/display.wgsl` after mipfit-gpu's [`mipfit_gpu::shaders::FULLSCREEN`]).
//! The swapchain format is sRGB where the surface offers one, so that the hardware encodes
//! sRGB as the PNG output does.

use bytemuck::{Pod, Zeroable};
use mipfit_gpu::shaders::{assemble, FULLSCREEN};
use mipfit_gpu::wgpu;
use mipfit_gpu::{FrameTarget, GpuRenderer};

/// `display.wgsl`.
const DISPLAY: (&str, &str) = ("display.wgsl", include_str!("shaders/display.wgsl"));

/// The WGSL of the present pass.
pub fn source() -> String {
    assemble(&[FULLSCREEN, DISPLAY])
}

/// `DisplayUniforms` of `display.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct DisplayUniforms {
    /// Multiplies the target's r channel: [`FrameTarget::radiance_scale`].
    pub scale: f32,
    pub _pad0: f32,
    pub _pad1: f32,
    pub _pad2: f32,
}

/// The present pipeline for one swapchain format.
pub struct Present {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
    uniform: wgpu::Buffer,
}

impl Present {
    /// The pipeline writing `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Present {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("display"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: fragment,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: fragment,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("display.wgsl"),
            source: wgpu::ShaderSource::Wgsl(source().into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("display"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("display"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("display uniforms"),
            size: std::mem::size_of::<DisplayUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Present {
            layout,
            pipeline,
            uniform,
        }
    }

    /// Draws `target` (the renderer's last frame) into `surface` and submits it.
    pub fn draw(
        &self,
        renderer: &GpuRenderer,
        target: &FrameTarget<'_>,
        surface: &wgpu::TextureView,
    ) {
        let (device, queue) = (renderer.device(), renderer.queue());
        queue.write_buffer(
            &self.uniform,
            0,
            bytemuck::bytes_of(&DisplayUniforms {
                scale: target.radiance_scale,
                ..Default::default()
            }),
        );
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("display"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(target.view),
                },
            ],
        });
        let mut enc = device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("display"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: surface,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &group, &[]);
            pass.draw(0..3, 0..1);
        }
        queue.submit([enc.finish()]);
    }
}

#[cfg(test)]
mod tests {
    use super::{source, DisplayUniforms};
    use std::mem::{offset_of, size_of};

    /// The present pass validates with naga, and `DisplayUniforms` has the WGSL's layout.
    #[test]
    fn display_wgsl_validates_and_matches_its_uniforms() {
        let src = source();
        let module = naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("display.wgsl: {}", e.emit_to_string(&src)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("display.wgsl: {}", e.emit_to_string(&src)));
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("DisplayUniforms"))
            .expect("struct DisplayUniforms")
            .1;
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("DisplayUniforms is not a struct");
        };
        let wgsl: Vec<(String, usize)> = members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
            .collect();
        let rust = vec![
            ("scale".to_string(), offset_of!(DisplayUniforms, scale)),
            ("_pad0".to_string(), offset_of!(DisplayUniforms, _pad0)),
            ("_pad1".to_string(), offset_of!(DisplayUniforms, _pad1)),
            ("_pad2".to_string(), offset_of!(DisplayUniforms, _pad2)),
        ];
        assert_eq!(rust, wgsl);
        assert_eq!(size_of::<DisplayUniforms>(), *span as usize);
    }
}
