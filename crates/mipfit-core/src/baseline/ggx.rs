//! The closed-form MIP filters engines use for GGX roughness, each from a footprint's moments.
//!
//! Every filter keeps the linear normal `N = normalize(mean N_i)` and widens the footprint's
//! linearly filtered roughness `ρ̄` (the mean perceptual roughness, what a GPU's trilinear filter
//! of a roughness texture gives; `ᾱ = ρ̄²`) by the spread of the normals, measured by the
//! mean-normal length `r` through the von Mises-Fisher concentration
//! `κ = (3r − r³)/(1 − r²)` (Banerjee et al. 2005, as used by Han et al. 2007; `κ = ∞`, no
//! widening, at `r = 1`). Sources, one function each:
//!
//! - [`linear`]: box-filtered normals and box-filtered `ρ` (SPEC §4 eq. 2 for GGX).
//! - [`vmf`]: `α'² = ᾱ² + 2/κ` — B. Karis, "Normal map filtering using vMF (part 3)", 2018;
//!   Filament's `roughness-prefilter` (current).
//! - [`toksvig`]: Toksvig's factor through the Blinn-Phong power, `p = 2/ᾱ² − 2`,
//!   `1/p' = 1/p + (1 − r)/r` — Unreal Engine's composite roughness (the texture compressor's
//!   normal-map-to-roughness pass) after M. Toksvig, JGT 2005.
//! - [`vmf_half`]: `α'² = ᾱ² + 1/(2κ)` — Filament 1.9 and Unity HDRP.
//! - [`godot`]: `ρ'² = ρ̄² + min(0.75/κ, 0.16)` — Godot's roughness limiter.
//! - [`ea`]: `ρ' = (ρ̄⁴ + 1/κ)^{1/4}`, i.e. `α'² = ᾱ² + 1/κ` — EA SEED / Frostbite's
//!   vMF variant.
//!
//! The result's sharpness is `p = 2/α'² − 2` (SPEC §7), clamped to `[MIN_POWER, MAX_POWER]`.
//! Known limitation: all of them are isotropic and see the normals only through `r`.

use super::vmf::kappa;
use crate::footprint::FootprintStats;
use crate::lobe::{narrow, normalize, power_from_alpha_sq, Lobe};

fn lobe_of_alpha_sq(s: &FootprintStats, alpha_sq: f64) -> Lobe {
    Lobe {
        n: narrow(normalize(s.n_mean)),
        k: s.k_mean as f32,
        p: power_from_alpha_sq(alpha_sq.min(1.0)) as f32,
    }
}

/// `ᾱ² = ρ̄⁴` and `1/κ` (0 for `r = 1`) of a footprint.
fn moments(s: &FootprintStats) -> (f64, f64) {
    let rho = s.rho_mean;
    let k = kappa(s.r());
    let inv_k = if k.is_finite() {
        1.0 / k.max(1e-12)
    } else {
        0.0
    };
    (rho * rho * rho * rho, inv_k)
}

/// Box-filtered normal and perceptual roughness.
pub fn linear(s: &FootprintStats) -> Lobe {
    lobe_of_alpha_sq(s, moments(s).0)
}

/// Karis 2018 / Filament: `α'² = ᾱ² + 2/κ`.
pub fn vmf(s: &FootprintStats) -> Lobe {
    let (a2, ik) = moments(s);
    lobe_of_alpha_sq(s, a2 + 2.0 * ik)
}

/// Unreal's composite roughness: Toksvig's factor on `p = 2/ᾱ² − 2`.
pub fn toksvig(s: &FootprintStats) -> Lobe {
    let p = power_from_alpha_sq(moments(s).0);
    Lobe {
        n: narrow(normalize(s.n_mean)),
        k: s.k_mean as f32,
        p: super::toksvig::power(p, s.r()) as f32,
    }
}

/// Filament 1.9 / Unity HDRP: `α'² = ᾱ² + 1/(2κ)`.
pub fn vmf_half(s: &FootprintStats) -> Lobe {
    let (a2, ik) = moments(s);
    lobe_of_alpha_sq(s, a2 + 0.5 * ik)
}

/// Godot: `ρ'² = ρ̄² + min(0.75/κ, 0.16)`.
pub fn godot(s: &FootprintStats) -> Lobe {
    let (_, ik) = moments(s);
    let rho2 = s.rho_mean * s.rho_mean + (0.75 * ik).min(0.16);
    lobe_of_alpha_sq(s, rho2 * rho2)
}

/// EA: `ρ' = (ρ̄⁴ + 1/κ)^{1/4}`.
pub fn ea(s: &FootprintStats) -> Lobe {
    let (a2, ik) = moments(s);
    lobe_of_alpha_sq(s, a2 + ik)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lobe::roughness_from_power;

    #[test]
    fn filters_keep_a_flat_footprint_and_widen_a_spread_one() {
        let flat = FootprintStats {
            n_mean: [0.0, 0.0, 1.0],
            rho_mean: 0.5,
            k_mean: 1.0,
            ..Default::default()
        };
        for f in [linear, vmf, toksvig, vmf_half, godot, ea] {
            let l = f(&flat);
            assert!((roughness_from_power(l.p as f64) - 0.5).abs() < 1e-5);
        }
        let spread = FootprintStats {
            n_mean: [0.0, 0.0, 0.9],
            ..flat
        };
        let k = kappa(0.9);
        let rho = |l: Lobe| roughness_from_power(l.p as f64);
        assert!((rho(vmf(&spread)).powi(4) - (0.0625 + 2.0 / k)).abs() < 1e-5);
        assert!((rho(vmf_half(&spread)).powi(4) - (0.0625 + 0.5 / k)).abs() < 1e-5);
        assert!((rho(ea(&spread)).powi(4) - (0.0625 + 1.0 / k)).abs() < 1e-5);
        assert!((rho(godot(&spread)).powi(2) - (0.25 + (0.75 / k).min(0.16))).abs() < 1e-5);
        assert!(rho(toksvig(&spread)) > 0.5);
    }
}
