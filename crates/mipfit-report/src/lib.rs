//! mipfit-report: how good a render is, and the files that show it.
//!
//! The renderers (`mipfit-render` on the CPU, `mipfit-gpu`) produce [`mipfit_render::render::Frame`]s;
//! this crate measures and presents them, and holds every heavy dependency that measuring needs
//! (FLIP's C++, the SVG plots), so that the renderers stay light:
//!
//! 1. **Metrics** ([`metrics`]): RMSE and PSNR of linear radiance, FLIP (NVIDIA's perceptual
//!    difference, through `nv-flip`), shimmer (frame-to-frame change the reference does not
//!    have) and temporal change.
//! 2. **Comparisons** ([`compare`]): every mode along a camera path (a dolly with a sub-pixel pan
//!    at each stop), scored against the supersampled reference.
//! 3. **Files** ([`output`], [`report`]): 8-bit sRGB PNG, linear EXR, labelled side-by-side
//!    grids, GIF and APNG animations, and a self-contained HTML report with SVG plots. Every
//!    encoder is deterministic.
#![forbid(unsafe_code)]
#![allow(clippy::needless_range_loop)]

pub mod compare;
pub mod metrics;
pub mod output;
pub mod report;
