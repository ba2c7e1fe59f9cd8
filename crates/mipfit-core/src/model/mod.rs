//! The lobe model: what one texel's specular lobe is. Everything that depends on it — the
//! fitter's error integrals, the target mixtures, the closed-form baselines, the estimator, the
//! renderers' BRDF (CPU and WGSL) and the chain's metadata — takes it from here: one
//! [`LobeModel`] implementation per model (a marker type such as [`BlinnPhong`]), reached at
//! run time through [`Brdf`], whose methods are the only `match` on the model.
//!
//! **One parameterization inside mipfit.** Every model's lobe is `k · f̂(H; N, p)`: a unit
//! normal `N`, a scale `k` and a *sharpness* `p`, the Blinn-Phong power or, for another model,
//! the power of the Blinn-Phong lobe it corresponds to (SPEC §7: `α = sqrt(2/(p + 2))`). The
//! fitter's variables, footprint moments, initial-guess table, target clustering and clamps
//! ([`crate::lobe::MIN_POWER`], [`crate::lobe::MAX_POWER`]) all work in `p`, a measure of lobe
//! width that means the same for every model. What differs per model is the lobe's shape
//! (`f̂` and its integrals, moments and samples) and what files and textures store
//! ([`LobeModel::stored_value`], [`LobeModel::texture_value`]).
//!
//! How to add a model: see ARCHITECTURE.md, "Adding a lobe model".

pub mod blinn_phong;
pub mod ggx;

pub use blinn_phong::BlinnPhong;
pub use ggx::Ggx;

use crate::error::{ErrorIntegral, QuadratureOptions, TexelError};
use crate::fit::Method;
use crate::footprint::FootprintStats;
use crate::lobe::Lobe;
use crate::names::Named;
use crate::target::Comp;

/// What mipfit needs to know about one lobe model (module doc). Methods that take extra
/// factors (`w`, `sel`) fold them in the order the model's formulas were written, so that
/// results are reproducible to the bit.
pub trait LobeModel: Copy + Send + Sync + 'static {
    /// The model's name at run time.
    const BRDF: Brdf;

    /// The closed-form filters engines use for this model, in the order reports list them:
    /// scored beside the fit by `mipfit eval` and the quality table, and offered as starts.
    /// The first is the linear filter (the patent's standard start).
    const BASELINES: &'static [Method];

    /// The per-texel error function the fitter minimizes ([`TexelError`]).
    type Problem: TexelError;

    /// The error function of a texel whose target is `comps` (non-empty).
    fn problem(comps: &[Comp], integral: ErrorIntegral, quad: QuadratureOptions) -> Self::Problem;

    /// The closed-form lobe of `method` for this model, or `None` (the fit, or a method the
    /// model does not define).
    fn closed_form(method: Method) -> Option<fn(&FootprintStats) -> Lobe>;

    // --- The lobe's shape, in f64 (fitter, targets, estimator).

    /// The unnormalized kernel `g(cos; p)` of a target component `c · g(N·H; p)`, with peak 1
    /// at `cos = 1` and 0 for `cos ≤ 0`.
    fn kernel(cos: f64, p: f64) -> f64;

    /// `w · (peak of the lobe k f̂)`: a component's amplitude `c` (Blinn-Phong: `w k p`).
    fn amplitude(w: f64, k: f64, p: f64) -> f64;

    /// Energy `∫ c g(N·H; p) dω` over the hemisphere about `N`.
    fn energy(c: f64, p: f64) -> f64;

    /// The amplitude `c` whose component has energy `e` ([`LobeModel::energy`] inverted).
    fn amplitude_of_energy(e: f64, p: f64) -> f64;

    /// Mean resultant length `|E[H]|` of the normalized kernel (for moment-matched merges).
    fn resultant(p: f64) -> f64;

    /// The sharpness whose kernel has mean resultant length `r` ([`LobeModel::resultant`]
    /// inverted, clamped to the valid range).
    fn sharpness_of_resultant(r: f64) -> f64;

    /// The sharpness of the one component that replaces the cluster `comps` in a target
    /// ([`crate::target::merge`]): with total energy `e_sum`, about the unit `n` (the direction of
    /// the energy-weighted mean vector, of length `len`). Default: the moment-matched
    /// [`LobeModel::sharpness_of_resultant`]`(len)`.
    fn merged_sharpness(comps: &[Comp], n: [f64; 3], e_sum: f64, len: f64) -> f64 {
        let _ = (comps, n, e_sum);
        Self::sharpness_of_resultant(len)
    }

    /// The sharpness of a lobe whose peak over its scale is `peak_over_k` (`p` itself for
    /// Blinn-Phong), clamped to the valid range: a start that matches a target's height.
    fn sharpness_of_peak(peak_over_k: f64) -> f64;

    /// Weight proportional to `∫ (c g)²`, for choosing a component to sample.
    fn squared_weight(c: f64, p: f64) -> f64;

    /// A direction from `u ∈ [0,1)²` with density [`LobeModel::squared_pdf`] about `z`.
    fn sample_squared(z: [f64; 3], p: f64, u: [f64; 2]) -> [f64; 3];

    /// `sel ·` the density, at a direction where the kernel is `g`, of
    /// [`LobeModel::sample_squared`] (proportional to `g²`).
    fn squared_density(sel: f64, p: f64, g: f64) -> f64;

    /// The density of [`LobeModel::sample_squared`] about `z` at `h`.
    fn squared_pdf(z: [f64; 3], p: f64, h: [f64; 3]) -> f64;

    // --- What files and textures hold, and what renderers shade, in f32.

    /// What the chain file's fourth channel holds for sharpness `p` (Blinn-Phong: `p`).
    fn stored_value(p: f32) -> f32;

    /// The sharpness of a stored value ([`LobeModel::stored_value`] inverted).
    fn sharpness_of_stored(v: f32) -> f32;

    /// What the renderers' sampled textures hold for sharpness `p` (and what a GPU filters
    /// linearly between texels and levels; Blinn-Phong: `p`).
    fn texture_value(p: f32) -> f32;

    /// The specular lobe as the renderers shade it, in `f32`: `scale · f̂` at `cos = N·H > 0`
    /// for a lobe whose texture value is `v` ([`LobeModel::texture_value`]). The GPU's WGSL
    /// twin is `specular_lobe` in `mipfit-gpu`'s `shaders/lobe_<model>.wgsl`.
    fn specular_f32(scale: f32, cos: f32, v: f32) -> f32;

    /// The specular radiance factor the renderers shade for one light, in `f32`: reflected
    /// radiance over light intensity, `N·L` included, for a lobe of scale `scale` (`ks · k`) and
    /// texture value `v`, with `n_dot_h = N·H > 0` and the cosines `N·L`, `N·V`, `V·H` of the
    /// texel's normal `N` (tangent space, unit light and view). `f0` is the Fresnel reflectance
    /// at normal incidence of models that have one ([`crate::model::Ggx`]: Cook–Torrance).
    ///
    /// Default: the patent's eq. 5, `scale · f̂(N·H)` = [`LobeModel::specular_f32`], exactly (the
    /// other arguments unused), which is what Blinn-Phong shades. The GPU's WGSL twin is
    /// `specular_shade` in `mipfit-gpu`'s `shaders/lobe_<model>.wgsl`.
    #[inline]
    fn shade_specular_f32(
        scale: f32,
        n_dot_h: f32,
        n_dot_l: f32,
        n_dot_v: f32,
        v_dot_h: f32,
        v: f32,
        f0: f32,
    ) -> f32 {
        let _ = (n_dot_l, n_dot_v, v_dot_h, f0);
        Self::specular_f32(scale, n_dot_h, v)
    }
}

/// The specular lobe model of a chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Brdf {
    /// Normalized Blinn-Phong, `f(H) = k p max(0, N·H)^p` (the patent's eq. 5); the chain's
    /// fourth channel is the power `p`.
    #[default]
    BlinnPhong,
    /// The GGX (Trowbridge–Reitz) NDF, `f(H) = k D(H; N, α)` (Walter et al. 2007; SPEC §7); the
    /// chain's fourth channel is `α`, metadata `mipfit.brdf = ggx`.
    Ggx,
}

/// Calls `$body` with `$m` bound to the [`LobeModel`] type of `$brdf`: the one place where a
/// run-time [`Brdf`] becomes a model type.
#[macro_export]
macro_rules! with_model {
    ($brdf:expr, $m:ident => $body:expr) => {
        match $brdf {
            $crate::model::Brdf::BlinnPhong => {
                type $m = $crate::model::BlinnPhong;
                $body
            }
            $crate::model::Brdf::Ggx => {
                type $m = $crate::model::Ggx;
                $body
            }
        }
    };
}

impl Brdf {
    /// [`LobeModel::specular_f32`] of this model.
    #[inline]
    pub fn specular_f32(self, scale: f32, cos: f32, v: f32) -> f32 {
        with_model!(self, M => M::specular_f32(scale, cos, v))
    }

    /// [`LobeModel::shade_specular_f32`] of this model.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn shade_specular_f32(
        self,
        scale: f32,
        n_dot_h: f32,
        n_dot_l: f32,
        n_dot_v: f32,
        v_dot_h: f32,
        v: f32,
        f0: f32,
    ) -> f32 {
        with_model!(self, M => M::shade_specular_f32(scale, n_dot_h, n_dot_l, n_dot_v, v_dot_h, v, f0))
    }

    /// [`LobeModel::texture_value`] of this model.
    #[inline]
    pub fn texture_value(self, p: f32) -> f32 {
        with_model!(self, M => M::texture_value(p))
    }

    /// [`LobeModel::stored_value`] of this model.
    #[inline]
    pub fn stored_value(self, p: f32) -> f32 {
        with_model!(self, M => M::stored_value(p))
    }

    /// [`LobeModel::sharpness_of_stored`] of this model.
    #[inline]
    pub fn sharpness_of_stored(self, v: f32) -> f32 {
        with_model!(self, M => M::sharpness_of_stored(v))
    }

    /// [`LobeModel::BASELINES`] of this model.
    pub fn baselines(self) -> &'static [Method] {
        with_model!(self, M => M::BASELINES)
    }

    /// Whether `method` is defined for this model (the fit always is).
    pub fn supports(self, method: Method) -> bool {
        method == Method::Fit || with_model!(self, M => M::closed_form(method).is_some())
    }

    /// What the chain's fourth channel holds, for messages and `mipfit info`.
    pub fn stored_name(self) -> &'static str {
        match self {
            Brdf::BlinnPhong => "power p",
            Brdf::Ggx => "alpha (GGX)",
        }
    }
}

impl Named for Brdf {
    const ALL: &'static [Brdf] = &[Brdf::BlinnPhong, Brdf::Ggx];

    fn name(self) -> &'static str {
        match self {
            Brdf::BlinnPhong => "blinn-phong",
            Brdf::Ggx => "ggx",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Brdf::BlinnPhong => "normalized Blinn-Phong k p (N·H)^p, the patent's eq. 5",
            Brdf::Ggx => "the GGX (Trowbridge-Reitz) NDF k D(H; N, α), α = ρ² (SPEC §7)",
        }
    }
}
