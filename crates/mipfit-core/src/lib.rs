//! mipfit-core: the maths of non-linearly optimized MIP chains (US 7,973,799 B2). No I/O.
//!
//! # The pipeline
//!
//! 1. **Level-0 lobes.** A normal map and a power (or roughness) map give one normalized
//!    Blinn-Phong lobe per texel, `f_i(H) = k_i p_i max(0, N_i·H)^{p_i}` ([`Lobe`], eq. 5),
//!    gathered in a [`LobeMap`] (decoding lives in `mipfit-io`).
//! 2. **Footprints.** Texel `(x, y)` of level `L` covers an exact rectangle of level 0, with
//!    fractional coverage for non-power-of-two sizes ([`chain::axis_weights`],
//!    [`footprint::LevelPlan`]). Its moments — mean normal, mean power, the eq. 6 covariance,
//!    slope moments — are exact and linear ([`footprint::FootprintStats`]); the closed-form
//!    baselines read them ([`baseline`]: linear = eq. 2, Toksvig, vMF, CLEAN).
//! 3. **Target.** What the coarse texel should shade like, `T(H) = Σ a_i f_i(H) / Σ a_i`
//!    (eq. 1 per texel), kept as a compact mixture of lobes built bottom-up
//!    ([`target::TargetLevel`]; exact while a footprint has few distinct lobes).
//! 4. **Error.** `e = ∫ (T − f)² dω_H` (eq. 4) or its light-and-view form (eq. 3, reduced
//!    exactly to a weight `w(H_z)`), with gradient, at a cost independent of the footprint
//!    ([`error::TexelProblem`]).
//! 5. **Fit.** For every texel of every level ≥ 1, fine to coarse: BFGS over the lobe's normal
//!    and power from the patent's initial-guess table and other candidate starts
//!    ([`fit::build_chain`], FIG. 6).
//! 6. **Chain.** The result is a [`ParamChain`] (level 0 = input) that `mipfit-io` writes as
//!    KTX2 and that the renderers read.
//! 7. **Measure.** [`eval::evaluate_chains`] scores any chains against the exact level-0
//!    target with an estimator independent of the fitter's.
//!
//! # Example
//!
//! ```
//! use mipfit_core::eval::{evaluate_chains, EvalOptions};
//! use mipfit_core::procedural::{lobe_map, Pattern};
//! use mipfit_core::{build_chain, FitOptions, Method};
//!
//! // 16×16 vertical stripes (the patent's FIG. 1B), power 64.
//! let level0 = lobe_map(&Pattern::Stripes { period: 8.0, tilt_deg: 30.0 }, 16, 16, 64.0, 1.0);
//! let (fit, reports) = build_chain(&level0, &FitOptions::default(), &|_| {});
//! assert_eq!(fit.levels.len(), 5);
//! assert_eq!(reports.len(), 4);
//! let (toksvig, _) = build_chain(&level0, &FitOptions { method: Method::Toksvig, ..Default::default() }, &|_| {});
//! let scores = evaluate_chains(&level0, &[&fit.levels, &toksvig.levels], &EvalOptions::default());
//! for s in &scores {
//!     // The fit is at or below Toksvig at every level (within the estimator's precision).
//!     assert!(s.mean_relative_error[0] <= s.mean_relative_error[1] * 1.01);
//! }
//! ```
#![forbid(unsafe_code)]
// Small fixed-size vector maths indexes parallel arrays; index loops read like the formulas.
#![allow(clippy::needless_range_loop)]

pub mod aniso;
pub mod baseline;
pub mod chain;
pub mod distant;
pub mod error;
pub mod eval;
pub mod fit;
pub mod footprint;
mod lanes;
pub mod lobe;
pub mod mip;
pub mod model;
pub mod names;
pub mod procedural;
pub mod random;
pub mod target;

pub use chain::{level_count, level_size, ChainInfo, LobeMap, ParamChain};
pub use fit::{
    build_chain, build_chain_owned, FitOptions, InitMode, LevelReport, Method, Objective,
};
pub use lobe::Lobe;
pub use model::Brdf;
pub use names::Named;
