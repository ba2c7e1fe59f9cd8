//! The normalized Blinn-Phong lobe, `f(H) = k p max(0, N·H)^p`: the patent's model.
//!
//! Based on: US 7,973,799 B2 eq. 5; SPEC §3. The sharpness is the power `p` itself; the chain's
//! fourth channel and the renderers' textures hold `p` (engines filter it linearly). Its
//! machinery: the pair integrals of [`crate::error::half_vector`] (the error and its gradient),
//! the spherical-Gaussian travel phase of [`crate::error::spherical_gaussian`], the closed
//! forms of [`crate::baseline`] (linear, Toksvig, vMF, CLEAN). The kernel `(N·H)^p` normalized
//! over the hemisphere has mean resultant length `(p + 1)/(p + 2)`; its square is the kernel of
//! power `2p`, sampled exactly by `cos θ = (1 − u)^{1/(2p+1)}`.

use super::{Brdf, LobeModel};
use crate::baseline;
use crate::error::half_vector::clamped_pow;
use crate::error::quadrature::{cosine_power_pdf, sample_cosine_power};
use crate::error::{ErrorIntegral, QuadratureOptions, TexelProblem};
use crate::fit::Method;
use crate::footprint::FootprintStats;
use crate::lobe::{Lobe, MAX_POWER, MIN_POWER};
use crate::target::Comp;
use std::f64::consts::TAU;

/// The Blinn-Phong lobe model (marker type; see [`LobeModel`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BlinnPhong;

impl LobeModel for BlinnPhong {
    const BRDF: Brdf = Brdf::BlinnPhong;
    const BASELINES: &'static [Method] = &[Method::Linear, Method::Toksvig, Method::Vmf];
    type Problem = TexelProblem;

    fn problem(comps: &[Comp], integral: ErrorIntegral, quad: QuadratureOptions) -> TexelProblem {
        TexelProblem::new(comps, integral, quad)
    }

    fn closed_form(method: Method) -> Option<fn(&FootprintStats) -> Lobe> {
        match method {
            Method::Fit => None,
            Method::Linear => Some(baseline::linear::lobe),
            Method::Toksvig => Some(baseline::toksvig::lobe),
            Method::Vmf => Some(baseline::vmf::lobe),
            Method::Clean => Some(baseline::clean::lobe),
            Method::VmfHalf | Method::Godot | Method::Ea => None,
        }
    }

    #[inline]
    fn kernel(cos: f64, p: f64) -> f64 {
        clamped_pow(cos, p)
    }

    #[inline]
    fn amplitude(w: f64, k: f64, p: f64) -> f64 {
        w * k * p
    }

    #[inline]
    fn energy(c: f64, p: f64) -> f64 {
        TAU * c / (p + 1.0)
    }

    #[inline]
    fn amplitude_of_energy(e: f64, p: f64) -> f64 {
        e * (p + 1.0) / TAU
    }

    #[inline]
    fn resultant(p: f64) -> f64 {
        (p + 1.0) / (p + 2.0)
    }

    #[inline]
    fn sharpness_of_resultant(r: f64) -> f64 {
        let r = r.min(1.0 - 1e-15);
        ((2.0 * r - 1.0) / (1.0 - r)).clamp(MIN_POWER, MAX_POWER)
    }

    #[inline]
    fn sharpness_of_peak(peak_over_k: f64) -> f64 {
        peak_over_k.clamp(MIN_POWER, MAX_POWER)
    }

    #[inline]
    fn squared_weight(c: f64, p: f64) -> f64 {
        c * c / (2.0 * p + 1.0)
    }

    #[inline]
    fn sample_squared(z: [f64; 3], p: f64, u: [f64; 2]) -> [f64; 3] {
        sample_cosine_power(z, 2.0 * p, u)
    }

    #[inline]
    fn squared_density(sel: f64, p: f64, g: f64) -> f64 {
        sel * (2.0 * p + 1.0) / TAU * g * g
    }

    #[inline]
    fn squared_pdf(z: [f64; 3], p: f64, h: [f64; 3]) -> f64 {
        cosine_power_pdf(z, 2.0 * p, h)
    }

    #[inline]
    fn stored_value(p: f32) -> f32 {
        p
    }

    #[inline]
    fn sharpness_of_stored(v: f32) -> f32 {
        v
    }

    #[inline]
    fn texture_value(p: f32) -> f32 {
        p
    }

    #[inline]
    fn specular_f32(scale: f32, cos: f32, v: f32) -> f32 {
        scale * v * cos.powf(v)
    }
}
