//! mipfit-render: texture-space lighting (US 7,973,799 B2 part A, FIG. 3 blocks 12 and 14, FIG. 5
//! steps 32–34) and the CPU reference renderer it is measured against.
//!
//! # The pipeline of one frame
//!
//! 1. **Scene.** A [`mipfit_mesh::Mesh`] (OBJ, glTF, PLY or built in: the `mipfit-mesh` crate), a [`camera::Camera`] looking at
//!    its centre, directional lights and a material: a [`mipfit_core::ParamChain`] of
//!    Blinn-Phong lobes, prepared as a [`render::Material`] (fitted and linear chains, distant
//!    level, and a glTF material's base colour and metallic, [`appearance::Appearance`])
//!    inside a [`render::Scene`].
//! 2. **Level selection** ([`level::select_level`]): the finest level `m` the screen pass can
//!    read this frame, from the least texel movement of every triangle at its closest
//!    configuration (SPEC §2 A4); or [`level::LevelRule::Feedback`].
//! 3. **Distant level** ([`mipfit_core::distant::distant_level`]): per texture, the level from which direct
//!    shading with the fitted chain no longer aliases (SPEC §2 A5); stored in the chain by
//!    `mipfit fit`.
//! 4. **Modes** ([`render::render`]): `screen-linear`, `screen-fitted`, `tsl`
//!    ([`tsl::shade_texture_space`]), `tsl-full`, `reference`; all through one BRDF
//!    ([`shading::shade`]), one rasterizer ([`raster`]) and one sampler ([`texture`]).
//! 5. **Measure**: RMSE, PSNR, FLIP, shimmer and cost along a camera path, images and an HTML
//!    report live in the `mipfit-report` crate, which holds the heavy dependencies (FLIP's C++,
//!    SVG plots) so that the renderers stay light. What a viewer sees of a chain, without a
//!    mesh or a reference render, is [`image_measure::measure_images`] (SPEC §8): the sampler's
//!    own weights applied to the truth's radiance and to the chain's parameters.
//!
//! # Example
//!
//! ```
//! use mipfit_core::procedural::{lobe_map, Pattern};
//! use mipfit_core::{build_chain, FitOptions};
//! use mipfit_render::camera::Camera;
//! use mipfit_mesh::builtin_mesh;
//! use mipfit_render::render::{render, Material, Mode, RenderOptions, Scene};
//! use mipfit_render::shading::{Light, Surface, DEFAULT_F0, DEFAULT_KD, DEFAULT_KS};
//!
//! // Vertical stripes (the patent's FIG. 1B) on a UV sphere, seen from 8 radii.
//! let map = lobe_map(&Pattern::Stripes { period: 8.0, tilt_deg: 30.0 }, 64, 64, 64.0, 1.0);
//! let (chain, _) = build_chain(&map, &FitOptions::default(), &|_| {});
//! let mesh = builtin_mesh("sphere").unwrap();
//! let (centre, radius) = mesh.bounding_sphere();
//! let light = Light { direction: glam::Vec3::new(0.3, 0.4, 1.0).normalize(), intensity: 1.0 };
//! let scene = Scene::new(mesh, Material::new(&chain, 0.05), vec![light], Surface { kd: DEFAULT_KD, ks: DEFAULT_KS, f0: DEFAULT_F0 });
//! let cam = Camera::framing(centre, radius, 8.0, 64, 64);
//! let frame = render(&scene, &cam, &RenderOptions { mode: Mode::Tsl, ..Default::default() }).unwrap();
//! // The lit texture was shaded at the level the screen reads, never finer.
//! assert!(frame.stats.finest_level_read.unwrap() >= frame.stats.level_m);
//! assert!(frame.stats.texels_shaded > 0);
//! ```
#![forbid(unsafe_code)]
#![allow(clippy::needless_range_loop)]

pub mod appearance;
pub mod camera;
pub mod image;
pub mod image_measure;
pub mod level;
pub mod plan;
pub mod raster;
pub mod render;
pub mod setup;
pub mod shading;
pub mod texture;
pub mod tsl;
