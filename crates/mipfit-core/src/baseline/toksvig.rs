//! Toksvig's factor: broaden the lobe by the shortening of the averaged normal.
//!
//! Based on: M. Toksvig, "Mipmapping Normal Maps", JGT 10(3), 2005; SPEC §4:
//! `N = normalize(mean N_i)`, `1/p' = 1/p̄ + (1 − r)/r`, `r = |mean N_i|`.
//! Known limitation: a single isotropic broadening from one scalar; it cannot tell two sharp
//! ridges apart from a smooth spread with the same `r`.

use crate::footprint::FootprintStats;
use crate::lobe::{narrow, normalize, Lobe, MAX_POWER, MIN_POWER};

/// Toksvig's power for mean power `p̄` and mean-normal length `r`.
pub fn power(p_mean: f64, r: f64) -> f64 {
    let r = r.clamp(1e-9, 1.0);
    let inv = 1.0 / p_mean.max(MIN_POWER) + (1.0 - r) / r;
    (1.0 / inv).clamp(MIN_POWER, MAX_POWER)
}

/// The Toksvig lobe of a footprint.
pub fn lobe(s: &FootprintStats) -> Lobe {
    Lobe {
        n: narrow(normalize(s.n_mean)),
        k: s.k_mean as f32,
        p: power(s.p_mean, s.r()) as f32,
    }
}
