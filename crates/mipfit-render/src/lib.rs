//! mipfit-render: texture-space lighting (US 7,973,799 B2 part A, FIG. 3 blocks 12 and 14, FIG. 5
//! steps 32–34) and the CPU reference renderer it is measured against.
//!
//! # The pipeline of one frame
//!
//! 1. **Scene.** A [`mesh::Mesh`] (OBJ, glTF, PLY or built in), a [`camera::Camera`] looking at
//!    its centre, directional lights and a material: a [`mipfit_core::ParamChain`] of
//!    Blinn-Phong lobes ([`scene::Scene`]).
//! 2. **Level selection** ([`level::select_level`]): the finest level `m` the screen pass can
//!    read this frame, from the direction of least texture movement of every triangle projected
//!    at the object's closest depth (SPEC §2 A4).
//! 3. **Distant level** ([`distant::distant_level`]): per texture, the coarsest levels from which
//!    direct shading with the fitted chain agrees with texture-space lighting (SPEC §2 A5).
//! 4. **Modes** ([`render::render`]): `screen-linear`, `screen-fitted`, `tsl`, `tsl-full`,
//!    `reference`.
//! 5. **Measure** ([`metrics`]): RMSE, PSNR, FLIP, shimmer, cost.
#![forbid(unsafe_code)]
#![allow(clippy::needless_range_loop)]

pub mod camera;
pub mod compare;
pub mod distant;
pub mod image;
pub mod level;
pub mod mesh;
pub mod metrics;
pub mod output;
pub mod raster;
pub mod render;
pub mod report;
pub mod shading;
pub mod texture;
pub mod tsl;
