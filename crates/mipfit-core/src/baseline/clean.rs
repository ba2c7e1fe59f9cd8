//! CLEAN mapping: an isotropic Gaussian of the footprint's slope moments.
//!
//! Based on: M. Olano and D. Baker, "LEAN Mapping", I3D 2010 (§5, CLEAN: the isotropic
//! variant). Slopes `b = (−N_x/N_z, −N_y/N_z)`; a Blinn-Phong lobe of power `p` is a Gaussian of
//! slope variance `1/p` per axis, so the footprint's lobe has mean slope `b̄` and per-axis
//! variance `σ² = mean(1/p_i) + (mean |b|² − |b̄|²)/2`, i.e. `p' = 1/σ²` and
//! `N = normalize(b̄_x·(−1), b̄_y·(−1), 1)`. Known limitation: slopes blow up at grazing normals
//! (`N_z` is clamped at 10⁻⁴), and the isotropic variance discards LEAN's anisotropy.

use crate::footprint::FootprintStats;
use crate::lobe::{narrow, normalize, Lobe, MAX_POWER, MIN_POWER};

/// The CLEAN lobe of a footprint.
pub fn lobe(s: &FootprintStats) -> Lobe {
    let var_b = ((s.bxx + s.byy - s.b[0] * s.b[0] - s.b[1] * s.b[1]) * 0.5).max(0.0);
    let var = s.inv_p_mean + var_b;
    let p = (1.0 / var.max(1e-12)).clamp(MIN_POWER, MAX_POWER);
    Lobe {
        n: narrow(normalize([-s.b[0], -s.b[1], 1.0])),
        k: s.k_mean as f32,
        p: p as f32,
    }
}
