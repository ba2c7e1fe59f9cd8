//! mipfit-gpu: the GPU renderer of mipfit on wgpu 30 — texture-space lighting (US 7,973,799 B2
//! part A, FIG. 3 block 12, FIG. 5 steps 32–34), the screen passes and the supersampled
//! reference — producing the same [`mipfit_render::render::Frame`] as the CPU renderer of
//! `mipfit-render`, against which it is tested (`crates/mipfit-gpu-tests`, FLIP thresholds).
//!
//! # One frame
//!
//! 1. **Host decisions, shared with the CPU crate.** [`mipfit_render::plan::FramePlan`]: level
//!    selection ([`mipfit_render::level::select_level`], or the feedback rule: a GPU pre-pass
//!    and a 4-byte read-back, `src/feedback.rs`), the distant-level switch (`tsl` at `m ≥ D`
//!    renders as `screen-fitted`), texture-space culling ([`mipfit_render::tsl::culled`]), the
//!    reference's sub-sample offsets ([`mipfit_render::render::stratified_pattern`]).
//!    `src/renderer.rs` plans, uploads what the plan needs, and hands each section to its pass.
//! 2. **Texture-space lighting** (`src/tsl_lighting.rs`): the mesh rasterized at its UVs into level
//!    `m` of the lit texture (`src/lit.rs`), each texel shading its own lobe of level `m` with eq. 5
//!    (`shaders/brdf.wgsl`, a line-for-line mirror of `mipfit_render::shading`, with the lobe
//!    model's `shaders/lobe_<model>.wgsl`: [`shaders`]).
//! 3. **Gutter** (`src/gutter.rs`): a jump flood fills every uncovered texel from a nearest covered one.
//! 4. **MIP** (`src/mipgen.rs`): levels `m + 1 …` box-filtered with the CPU's exact weights.
//! 5. **Screen** (`src/screen.rs`): the lit chain (`tsl`, `tsl-full`) or the lobe chain
//!    (`screen-linear`, `screen-fitted`) sampled with hardware trilinear or anisotropic
//!    filtering; or the **reference** (`src/reference.rs`): one pass per sub-sample, accumulated.
//! 6. **Read-back** (`src/renderer.rs`): radiance, coverage and λ per pixel, the TSL counters, and
//!    per-pass times (`src/timing.rs`: timestamp queries, or CPU time of submit + wait).
//!
//! Every GPU failure is a [`GpuError`] (error scopes, a poll timeout, device-lost and
//! uncaptured-error handlers): an error, never a hang.
//!
//! # Drawing a frame elsewhere
//!
//! [`GpuRenderer::render_to_target`] renders into the renderer's kept target without reading it
//! back, and [`GpuRenderer::target`] gives that target's view (with [`GpuRenderer::instance`],
//! [`GpuRenderer::adapter`], [`GpuRenderer::device`], [`GpuRenderer::queue`] to create a surface
//! and record a pass that reads it): what the interactive viewer (`crates/mipfit-view`) uses.
//! [`shaders::FULLSCREEN`] is the vertex stage of a full-screen pass.
//!
//! # Example
//!
//! ```
//! use mipfit_core::procedural::{lobe_map, Pattern};
//! use mipfit_core::{build_chain, FitOptions};
//! use mipfit_gpu::{GpuError, GpuRenderer};
//! use mipfit_render::camera::Camera;
//! use mipfit_mesh::builtin_mesh;
//! use mipfit_render::render::{Material, Mode, RenderOptions, Scene};
//! use mipfit_render::shading::{Light, Surface};
//!
//! let mut gpu = match GpuRenderer::new() {
//!     Ok(g) => g,
//!     Err(GpuError::NoAdapter) => return, // no GPU here: run without --gpu
//!     Err(e) => panic!("{e}"),
//! };
//! let map = lobe_map(&Pattern::Stripes { period: 8.0, tilt_deg: 30.0 }, 32, 32, 64.0, 1.0);
//! let (chain, _) = build_chain(&map, &FitOptions::default(), &|_| {});
//! let mesh = builtin_mesh("sphere").unwrap();
//! let (centre, radius) = mesh.bounding_sphere();
//! let scene = Scene::new(
//!     mesh,
//!     Material::new(&chain, mipfit_core::distant::DEFAULT_TOLERANCE),
//!     vec![Light { direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(), intensity: 1.0 }],
//!     Surface { kd: 0.1, ks: 0.01, f0: 0.04 },
//! );
//! let cam = Camera::framing(centre, radius, 3.0, 64, 64);
//! let opts = RenderOptions { mode: Mode::Tsl, ..RenderOptions::default() };
//! let frame = gpu.render(&scene, &cam, &opts).unwrap();
//! assert_eq!(frame.stats.shaded_as, Mode::Tsl);
//! assert!(frame.stats.texels_shaded > 0);
//! println!("{:?}", gpu.last_pass_times());
//! ```

#![warn(missing_docs)]

mod context;
pub mod error;
mod feedback;
mod gutter;
mod lit;
mod mipgen;
mod projection;
mod reference;
mod renderer;
mod resources;
mod screen;
pub mod shaders;
mod targets;
mod timing;
mod tsl_lighting;
pub mod uniforms;
mod view;

/// Adapter requirements and the default frame timeout.
pub use context::{DEFAULT_TIMEOUT, OPTIONAL_FEATURES, REQUIRED_FEATURES};
pub use error::GpuError;
pub use renderer::{FrameTarget, GpuRenderer};
/// The wgpu this crate is built on (the types of [`GpuRenderer::device`] and
/// [`FrameTarget`]).
pub use wgpu;
