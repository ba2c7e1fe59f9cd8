//! mipfit-view: the interactive viewer of mipfit (`mipfit view`) — the GPU renderer of
//! `mipfit-gpu` in a window (winit 0.30, X11).
//!
//! Controls: drag with the left button to orbit around the object's centre, the wheel to zoom;
//! keys `1`–`5` switch modes (reference, screen-linear, screen-fitted, tsl, tsl-full), `A`
//! toggles anisotropic filtering (16), `Esc` quits. The title shows the mode, `m`, `D` and the
//! per-pass GPU milliseconds of the last frame.
//!
//! Each frame renders into the renderer's linear `Rgba32Float` target
//! ([`mipfit_gpu::GpuRenderer::render_to_target`], no read-back) and a present pass
//! (`src/present.rs`, `shaders/display.wgsl`) copies it to the sRGB swapchain (the swapchain
//! encodes sRGB, as the PNG output does). [`ViewerOptions::frames`] exits after that many
//! frames and [`ViewerOptions::screenshot`] writes the last one as PNG (that frame is rendered
//! with [`mipfit_gpu::GpuRenderer::render`], read back from the linear target and encoded like
//! `mipfit render`'s output, then presented like the others).
//!
//! The camera is [`orbit_camera`]; at start (no drag) it is
//! [`mipfit_render::camera::Camera::framing`]'s view, so a screenshot of the first frames is
//! the CPU renderer's frame of the same scene and options (`tests/viewer.rs` compares them with
//! FLIP).

#![warn(missing_docs)]

mod error;
mod present;

pub use error::ViewError;

use mipfit_gpu::wgpu;
use mipfit_gpu::GpuRenderer;
use mipfit_render::camera::{Camera, DEFAULT_FOV_Y_DEG};
use mipfit_render::render::{FrameStats, Mode, RenderOptions, Scene};
use mipfit_render::texture::Filter;
use present::Present;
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

/// The viewer's camera: looking at the centre of the mesh's bounding sphere from `distance`
/// radii, the eye orbited by `yaw` about +Y (from the +Z side towards +X) and `pitch` towards
/// +Y (radians), up +Y, the default field of view, a `width × height` image. At `yaw = pitch =
/// 0` (the viewer's start) this is [`Camera::framing`]'s view.
pub fn orbit_camera(
    scene: &Scene,
    distance: f32,
    yaw: f32,
    pitch: f32,
    width: u32,
    height: u32,
) -> Camera {
    let (centre, radius) = scene.mesh.bounding_sphere();
    orbit(
        glam::Vec3::from(centre),
        radius.max(1e-6),
        distance,
        (yaw, pitch),
        (width, height),
    )
}

fn orbit(
    centre: glam::Vec3,
    radius: f32,
    distance: f32,
    (yaw, pitch): (f32, f32),
    (width, height): (u32, u32),
) -> Camera {
    let dir = glam::Vec3::new(
        pitch.cos() * yaw.sin(),
        pitch.sin(),
        pitch.cos() * yaw.cos(),
    );
    Camera {
        eye: centre + dir * distance * radius,
        target: centre,
        up: glam::Vec3::Y,
        fov_y_deg: DEFAULT_FOV_Y_DEG,
        width,
        height,
        pan: [0.0, 0.0],
    }
}

/// Opens a window and runs the viewer until it is closed (or after `opts.frames` frames).
///
/// # Errors
/// [`ViewError::Window`] when no window can be opened (no display) or the surface fails;
/// [`ViewError::Gpu`] for the renderer's errors; [`ViewError::Io`] when the screenshot cannot
/// be written.
pub fn run_viewer(scene: Scene, opts: ViewerOptions) -> Result<(), ViewError> {
    let mut builder = EventLoop::builder();
    // Allow a viewer outside the main thread (test harnesses, a CLI that renders elsewhere).
    #[cfg(all(unix, not(target_vendor = "apple"), not(target_os = "android")))]
    winit::platform::x11::EventLoopBuilderExtX11::with_any_thread(&mut builder, true);
    let event_loop = builder
        .build()
        .map_err(|e| ViewError::Window(format!("cannot open the event loop: {e}")))?;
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
        .map_err(|e| ViewError::Window(format!("event loop: {e}")))?;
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
    present: Present,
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
    error: Option<ViewError>,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: ViewError) {
        self.error = Some(e);
        event_loop.exit();
    }

    fn camera(&self, width: u32, height: u32) -> Camera {
        orbit(
            self.centre,
            self.radius,
            self.distance,
            (self.yaw, self.pitch),
            (width, height),
        )
    }

    fn create_window(&mut self, event_loop: &ActiveEventLoop) -> Result<WindowState, ViewError> {
        let attrs = Window::default_attributes()
            .with_title("mipfit")
            .with_inner_size(PhysicalSize::new(self.opts.width, self.opts.height));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| ViewError::Window(format!("cannot open a window: {e}")))?,
        );
        let renderer = &self.renderer;
        let surface = renderer
            .instance()
            .create_surface(window.clone())
            .map_err(|e| ViewError::Window(format!("cannot create a surface: {e}")))?;
        let adapter = renderer.adapter();
        if !adapter.is_surface_supported(&surface) {
            return Err(ViewError::Window(
                "the adapter cannot present to this window".into(),
            ));
        }
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| {
                ViewError::Window("the surface has no configuration for this adapter".into())
            })?;
        let caps = surface.get_capabilities(adapter);
        if let Some(f) = caps.formats.iter().find(|f| f.is_srgb()) {
            config.format = *f;
        }
        config.usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
        surface.configure(renderer.device(), &config);
        let present = Present::new(renderer.device(), config.format);
        Ok(WindowState {
            window,
            surface,
            config,
            present,
        })
    }

    /// Renders and presents one frame; returns whether the viewer should exit.
    fn redraw(&mut self) -> Result<bool, ViewError> {
        let Some(state) = self.state.as_ref() else {
            return Ok(false);
        };
        let (w, h) = (state.config.width, state.config.height);
        let last = self.opts.frames.is_some_and(|n| self.frame + 1 >= n);
        let screenshot = self.opts.screenshot.as_ref().filter(|_| last);
        let cam = self.camera(w, h);
        let stats: FrameStats = match screenshot {
            Some(path) => {
                let frame = self.renderer.render(&self.scene, &cam, &self.render)?;
                mipfit_report::output::write_image(path, &frame.image, true)?;
                frame.stats
            }
            None => self
                .renderer
                .render_to_target(&self.scene, &cam, &self.render)?,
        };
        let renderer = &self.renderer;
        let texture = match state.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => Some(t),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                state.surface.configure(renderer.device(), &state.config);
                None
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => None,
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(mipfit_gpu::GpuError::Validation(
                    "acquiring the swapchain image".into(),
                )
                .into());
            }
        };
        if let (Some(texture), Some(target)) = (texture, renderer.target()) {
            let view = texture.texture.create_view(&Default::default());
            state.present.draw(renderer, &target, &view);
            state.window.pre_present_notify();
            renderer.queue().present(texture);
        }
        let times: Vec<String> = renderer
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
                            .configure(self.renderer.device(), &state.config);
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
