//! von Mises-Fisher roughness from the averaged normal, as Filament's `roughness-prefilter`.
//!
//! Based on: Han et al., "Frequency Domain Normal Map Filtering", SIGGRAPH 2007 (κ from the
//! mean-normal length); Filament's `roughness-prefilter` and The Order: 1886 (Neubelt & Pettineo
//! 2013); SPEC §4: `κ = (3r − r³)/(1 − r²)`, `α² = 2/(p + 2)`, `α'² = α² + c/κ` with `c = 2`
//! (current Filament; its 1.9 release and Unity HDRP use `1/(2κ)`, i.e. `c = 1/2`).

use crate::footprint::FootprintStats;
use crate::lobe::{alpha_sq_from_power, narrow, normalize, power_from_alpha_sq, Lobe};

/// The constant `c` in `α'² = α² + c/κ` used by current Filament.
pub const FILAMENT_CONSTANT: f64 = 2.0;

/// Concentration `κ = (3r − r³)/(1 − r²)` of the vMF fitted to a mean-normal length `r`
/// (`+∞` for `r = 1`).
pub fn kappa(r: f64) -> f64 {
    let r = r.clamp(0.0, 1.0);
    if r >= 1.0 - 1e-12 {
        f64::INFINITY
    } else {
        (3.0 * r - r * r * r) / (1.0 - r * r)
    }
}

/// The vMF power for mean power `p̄`, mean-normal length `r` and constant `c`.
pub fn power_with_constant(p_mean: f64, r: f64, c: f64) -> f64 {
    let k = kappa(r);
    let a2 = alpha_sq_from_power(p_mean) + if k.is_finite() { c / k.max(1e-12) } else { 0.0 };
    power_from_alpha_sq(a2.min(1.0e12))
}

/// The vMF lobe of a footprint with Filament's constant.
pub fn lobe(s: &FootprintStats) -> Lobe {
    Lobe {
        n: narrow(normalize(s.n_mean)),
        k: s.k_mean as f32,
        p: power_with_constant(s.p_mean, s.r(), FILAMENT_CONSTANT) as f32,
    }
}

/// The constant `c` that would turn the vMF formula into the given power (`(α² − ᾱ²) κ`),
/// or `None` where it is undefined (`r = 1`).
pub fn implied_constant(p_mean: f64, r: f64, p: f64) -> Option<f64> {
    let k = kappa(r);
    k.is_finite()
        .then(|| (alpha_sq_from_power(p) - alpha_sq_from_power(p_mean)) * k)
}
