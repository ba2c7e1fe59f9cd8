//! One texel's specular lobe — normal, scale, sharpness — and the power/roughness conversions.
//!
//! Based on: US 7,973,799 B2 eq. 5, `l = kd (N·L) + ks p (N·H)^p`. The lobe's shape is the lobe
//! model's ([`crate::model`]); its sharpness `p` is the Blinn-Phong power, or for another model
//! the power of the Blinn-Phong lobe it corresponds to (SPEC §7), so that `p` means the same
//! width whatever the model. For Blinn-Phong the lobe is `f(H) = k p max(0, N·H)^p` (SPEC §3):
//! multiplying by `p` keeps the lobe's energy nearly constant as `p` changes (its integral over
//! the hemisphere around `N` is `2π k p / (p + 1)`), which is why `k` stays nearly linear under
//! MIP-mapping and is not fitted by default.

/// Smallest specular power the fitter and the baselines produce. `p = 0` is a constant lobe
/// (`ρ = 1` gives `p = 0` exactly); the fit keeps `p ≥ MIN_POWER` so that `ln p` is finite.
pub const MIN_POWER: f64 = 1.0e-3;
/// Largest specular power accepted (sharper lobes are not representable in the error integrals).
pub const MAX_POWER: f64 = 1.0e6;

/// One lobe `k f̂(H; N, p)` of the chain's lobe model (Blinn-Phong: `k p max(0, N·H)^p`).
///
/// Preconditions: `n` is a unit vector in tangent space (z out of the surface), `p > 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lobe {
    /// Unit normal, tangent space, +Y up (OpenGL / glTF convention).
    pub n: [f32; 3],
    /// Specular scale `k` (ks).
    pub k: f32,
    /// Sharpness: the Blinn-Phong power `p` (module doc; files store
    /// [`crate::Brdf::stored_value`] of it).
    pub p: f32,
}

/// Blinn-Phong power from perceptual roughness ρ: `α = ρ²`, `p = 2/α² − 2` (SPEC §3, the map used
/// by Unity HDRP, Unreal and TheRealMJP/SpecularAA). Clamped to `[MIN_POWER, MAX_POWER]`.
pub fn power_from_roughness(rho: f64) -> f64 {
    let alpha = (rho * rho).max(1.0e-6);
    (2.0 / (alpha * alpha) - 2.0).clamp(MIN_POWER, MAX_POWER)
}

/// Perceptual roughness ρ from Blinn-Phong power: the inverse of [`power_from_roughness`],
/// `α = sqrt(2/(p+2))`, `ρ = sqrt(α)`.
pub fn roughness_from_power(p: f64) -> f64 {
    (2.0 / (p + 2.0)).sqrt().sqrt()
}

/// Squared Beckmann-style roughness `α² = 2/(p + 2)` of a Blinn-Phong power.
pub fn alpha_sq_from_power(p: f64) -> f64 {
    2.0 / (p + 2.0)
}

/// Blinn-Phong power of a squared roughness: `p = 2/α² − 2`, clamped to `[MIN_POWER, MAX_POWER]`.
pub fn power_from_alpha_sq(alpha_sq: f64) -> f64 {
    (2.0 / alpha_sq.max(1.0e-12) - 2.0).clamp(MIN_POWER, MAX_POWER)
}

#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn widen(v: [f32; 3]) -> [f64; 3] {
    [v[0] as f64, v[1] as f64, v[2] as f64]
}

#[inline]
pub(crate) fn normalize(v: [f64; 3]) -> [f64; 3] {
    let l = dot(v, v).sqrt();
    if l > 0.0 {
        [v[0] / l, v[1] / l, v[2] / l]
    } else {
        [0.0, 0.0, 1.0]
    }
}

#[inline]
pub(crate) fn narrow(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roughness_power_round_trip() {
        for &rho in &[0.1, 0.3, 0.5, 0.8, 0.95] {
            let p = power_from_roughness(rho);
            assert!((roughness_from_power(p) - rho).abs() < 1e-9, "rho {rho}");
        }
        // ρ = 0.5 → α = 0.25 → p = 2/0.0625 − 2 = 30.
        assert!((power_from_roughness(0.5) - 30.0).abs() < 1e-9);
    }
}
