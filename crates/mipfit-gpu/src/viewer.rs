//! The interactive viewer: the GPU renderer in a window (winit 0.30, X11).
//!
//! Controls: drag with the left button to orbit around the object's centre, the wheel to zoom;
//! keys `1`–`5` switch modes (reference, screen-linear, screen-fitted, tsl, tsl-full), `A`
//! toggles anisotropic filtering (16), `Esc` quits. The title shows the mode, `m`, `D` and the
//! per-pass GPU milliseconds of the last frame.
//!
//! Each frame renders into the renderer's linear `Rgba32Float` target and a present pass
//! (`shaders/display.wgsl`) copies it to the sRGB swapchain (the swapchain encodes sRGB, as the
//! PNG output does). `ViewerOptions::frames` exits after that many frames and
//! `ViewerOptions::screenshot` writes the last one as PNG (read back from the linear target,
//! encoded like `mipfit render`'s output).

use crate::error::GpuError;
use crate::renderer::GpuRenderer;
use crate::resources::{buffer_entry, pipeline_layout, shader_module, texture_entry};
use crate::shaders::Shader;
use crate::uniforms::DisplayUniforms;
use mipfit_render::camera::{Camera, DEFAULT_FOV_Y_DEG};
use mipfit_render::render::{Mode, RenderOptions, Scene};
use mipfit_render::texture::Filter;
use std::path::PathBuf;
use std::sync::Arc;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

/// How to run the viewer.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewerOptions {
    /// Exit after this many frames (`None`: run until closed).
    pub frames: Option<u32>,
    /// Write the last frame as PNG (sRGB, as `mipfit render`).
    pub screenshot: Option<PathBuf>,
    /// Window width in pixels (default 800).
    pub width: u32,
    /// Window height in pixels (default 600).
    pub height: u32,
    /// Initial camera distance in bounding-sphere radii (default 3).
    pub distance: f32,
    /// Initial mode, filter, `spp` (default `tsl`, trilinear, 16).
    pub render: RenderOptions,
}

impl Default for ViewerOptions {
    fn default() -> Self {
        ViewerOptions {
            frames: None,
            screenshot: None,
            width: 800,
            height: 600,
            distance: 3.0,
            render: RenderOptions {
                spp: 16,
                ..RenderOptions::default()
            },
        }
    }
}

/// Opens a window and runs the viewer until it is closed (or after `opts.frames` frames).
///
/// # Errors
/// [`GpuError::Window`] when no window can be opened (no display) or the surface fails; the
/// renderer's errors; [`GpuError::Io`] when the screenshot cannot be written.
pub fn run_viewer(scene: Scene, opts: ViewerOptions) -> Result<(), GpuError> {
    let mut builder = EventLoop::builder();
    // Allow a viewer outside the main thread (test harnesses, a CLI that renders elsewhere).
    #[cfg(all(unix, not(target_vendor = "apple"), not(target_os = "android")))]
    winit::platform::x11::EventLoopBuilderExtX11::with_any_thread(&mut builder, true);
    let event_loop = builder
        .build()
        .map_err(|e| GpuError::Window(format!("cannot open the event loop: {e}")))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let renderer = GpuRenderer::new()?;
    let (centre, radius) = scene.mesh.bounding_sphere();
    let mut app = App {
        render: opts.render,
        distance: opts.distance,
        renderer,
        scene,
        centre: glam::Vec3::from(centre),
        radius: radius.max(1e-6),
        opts,
        state: None,
        yaw: 0.0,
        pitch: 0.0,
        drag: None,
        frame: 0,
        error: None,
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| GpuError::Window(format!("event loop: {e}")))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The window and what presents into it.
struct WindowState {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
    uniform: wgpu::Buffer,
}

struct App {
    renderer: GpuRenderer,
    scene: Scene,
    opts: ViewerOptions,
    render: RenderOptions,
    centre: glam::Vec3,
    radius: f32,
    distance: f32,
    yaw: f32,
    pitch: f32,
    drag: Option<(f64, f64)>,
    state: Option<WindowState>,
    frame: u32,
    error: Option<GpuError>,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: GpuError) {
        self.error = Some(e);
        event_loop.exit();
    }

    fn camera(&self, width: u32, height: u32) -> Camera {
        let dir = glam::Vec3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        );
        Camera {
            eye: self.centre + dir * self.distance * self.radius,
            target: self.centre,
            up: glam::Vec3::Y,
            fov_y_deg: DEFAULT_FOV_Y_DEG,
            width,
            height,
            pan: [0.0, 0.0],
        }
    }

    fn create_window(&mut self, event_loop: &ActiveEventLoop) -> Result<WindowState, GpuError> {
        let attrs = Window::default_attributes()
            .with_title("mipfit")
            .with_inner_size(PhysicalSize::new(self.opts.width, self.opts.height));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| GpuError::Window(format!("cannot open a window: {e}")))?,
        );
        let gpu = &self.renderer.gpu;
        let surface = gpu
            .instance
            .create_surface(window.clone())
            .map_err(|e| GpuError::Window(format!("cannot create a surface: {e}")))?;
        if !gpu.adapter.is_surface_supported(&surface) {
            return Err(GpuError::Window(
                "the adapter cannot present to this window".into(),
            ));
        }
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&gpu.adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| {
                GpuError::Window("the surface has no configuration for this adapter".into())
            })?;
        let caps = surface.get_capabilities(&gpu.adapter);
        if let Some(f) = caps.formats.iter().find(|f| f.is_srgb()) {
            config.format = *f;
        }
        config.usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
        surface.configure(&gpu.device, &config);
        let layout = gpu
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("display"),
                entries: &[
                    buffer_entry(
                        0,
                        wgpu::BufferBindingType::Uniform,
                        false,
                        wgpu::ShaderStages::FRAGMENT,
                    ),
                    texture_entry(1, false, wgpu::ShaderStages::FRAGMENT),
                ],
            });
        let module = shader_module(gpu, Shader::Display);
        let pipeline = gpu
            .device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("display"),
                layout: Some(&pipeline_layout(gpu, "display", &[&layout])),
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
                        format: config.format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            });
        let uniform = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("display uniforms"),
            size: std::mem::size_of::<DisplayUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(WindowState {
            window,
            surface,
            config,
            layout,
            pipeline,
            uniform,
        })
    }

    /// Renders and presents one frame; returns whether the viewer should exit.
    fn redraw(&mut self) -> Result<bool, GpuError> {
        let Some(state) = self.state.as_ref() else {
            return Ok(false);
        };
        let (w, h) = (state.config.width, state.config.height);
        let last = self.opts.frames.is_some_and(|n| self.frame + 1 >= n);
        let readback = last && self.opts.screenshot.is_some();
        let cam = self.camera(w, h);
        let (frame, stats) =
            self.renderer
                .render_frame(&self.scene, &cam, &self.render, readback)?;
        let gpu = &self.renderer.gpu;
        let texture = match state.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                state.surface.configure(&gpu.device, &state.config);
                None
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => None,
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(GpuError::Validation("acquiring the swapchain image".into()));
            }
        };
        if let (Some(texture), Some(targets)) = (texture, self.renderer.targets.as_ref()) {
            let scale = if stats.shaded_as == Mode::Reference {
                1.0 / self.render.spp.max(1) as f32
            } else {
                1.0
            };
            gpu.queue.write_buffer(
                &state.uniform,
                0,
                bytemuck::bytes_of(&DisplayUniforms {
                    scale,
                    ..Default::default()
                }),
            );
            let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("display"),
                layout: &state.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: state.uniform.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&targets.color_view),
                    },
                ],
            });
            let view = texture.texture.create_view(&Default::default());
            let mut enc = gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("display"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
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
                pass.set_pipeline(&state.pipeline);
                pass.set_bind_group(0, &group, &[]);
                pass.draw(0..3, 0..1);
            }
            gpu.queue.submit([enc.finish()]);
            state.window.pre_present_notify();
            gpu.queue.present(texture);
        }
        let times: Vec<String> = self
            .renderer
            .last_pass_times()
            .iter()
            .map(|(n, ms)| format!("{n} {ms:.1}"))
            .collect();
        let aniso = match self.render.filter {
            Filter::Trilinear => "trilinear".to_string(),
            Filter::Anisotropic(n) => format!("aniso {n}"),
        };
        state.window.set_title(&format!(
            "mipfit — {} ({}) | m {} D {} | {aniso} | {} ms",
            stats.mode,
            stats.shaded_as,
            stats.level_m,
            stats.distant_level,
            times.join(", ")
        ));
        self.frame += 1;
        if let (Some(frame), Some(path)) = (frame, self.opts.screenshot.as_ref()) {
            mipfit_report::output::write_image(path, &frame.image, true)?;
        }
        Ok(last)
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_none() {
            match self.create_window(event_loop) {
                Ok(s) => {
                    s.window.request_redraw();
                    self.state = Some(s);
                }
                Err(e) => self.fail(event_loop, e),
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(state) = self.state.as_mut() {
                    if size.width > 0 && size.height > 0 {
                        state.config.width = size.width;
                        state.config.height = size.height;
                        state
                            .surface
                            .configure(&self.renderer.gpu.device, &state.config);
                    }
                }
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                match event.logical_key.as_ref() {
                    Key::Named(NamedKey::Escape) => event_loop.exit(),
                    Key::Character(c) => {
                        let mode = match c {
                            "1" => Some(Mode::Reference),
                            "2" => Some(Mode::ScreenLinear),
                            "3" => Some(Mode::ScreenFitted),
                            "4" => Some(Mode::Tsl),
                            "5" => Some(Mode::TslFull),
                            _ => None,
                        };
                        if let Some(m) = mode {
                            self.render.mode = m;
                        } else if c.eq_ignore_ascii_case("a") {
                            self.render.filter = match self.render.filter {
                                Filter::Trilinear => Filter::Anisotropic(16),
                                Filter::Anisotropic(_) => Filter::Trilinear,
                            };
                        }
                    }
                    _ => {}
                }
            }
            WindowEvent::MouseInput {
                state,
                button: MouseButton::Left,
                ..
            } => {
                if state == ElementState::Released {
                    self.drag = None;
                } else {
                    self.drag = Some((f64::NAN, f64::NAN));
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                if let Some((x0, y0)) = self.drag {
                    if x0.is_finite() {
                        self.yaw -= ((position.x - x0) * 0.01) as f32;
                        self.pitch =
                            (self.pitch + ((position.y - y0) * 0.01) as f32).clamp(-1.5, 1.5);
                    }
                    self.drag = Some((position.x, position.y));
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                self.distance = (self.distance * 0.9f32.powf(steps)).max(1.05);
            }
            WindowEvent::RedrawRequested => match self.redraw() {
                Ok(true) => event_loop.exit(),
                Ok(false) => {}
                Err(e) => self.fail(event_loop, e),
            },
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(state) = self.state.as_ref() {
            state.window.request_redraw();
        }
    }
}
