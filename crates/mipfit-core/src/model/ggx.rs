//! The GGX (Trowbridge–Reitz) microfacet NDF as a texel's lobe: `f(H) = k D(H; N, α)`.
//!
//! Based on: B. Walter, S. Marschner, H. Li, K. Torrance, "Microfacet Models for Refraction
//! through Rough Surfaces", EGSR 2007, eq. 33 (the GGX distribution) and eq. 35 (its sampling);
//! SPEC §7: `D(H; N, α) = α² / (π ((N·H)² (α² − 1) + 1)²)` for `N·H > 0`, else 0, normalized as
//! `∫ D (N·H) dω = 1`; `α = ρ²` with `ρ` the perceptual roughness that textures store; and the
//! Blinn-Phong correspondence `α = sqrt(2/(p + 2))`, which is how mipfit's sharpness `p`
//! ([`crate::model`]) parameterizes a GGX lobe.
//!
//! With `β = 1 − α²` and `x = N·H`, `(N·H)² (α² − 1) + 1 = 1 − β x²`, so:
//! - kernel `g(x; p) = D(x)/D(1) = α⁴ / (1 − β x²)²` (peak 1), amplitude `c = w k D(1) = w k /
//!   (π α²)`;
//! - energy `∫ c g dω = c π α² ∫ D dω = 2 c α² ∫_0^1 α² (1 − β x²)^{−2} dx` ([`d_integral`]);
//! - mean resultant length of the normalized kernel `|E[H]| = ∫ D x dω / ∫ D dω = 1 / ∫ D dω`;
//! - `∫ D² dω = (2/π) α⁴ I₄`, `I_n = ∫_0^1 (1 − β x²)^{−n} dx`, by the recurrence
//!   `I_{n+1}(x) = (x (1 − β x²)^{−n} + (2n − 1) I_n(x)) / (2n)` from
//!   `I₁(x) = atanh(√β x)/√β` (integration by parts of `d/dx [x (1 − β x²)^{−n}]`);
//!   for sharp lobes `∫ D² dω → 1/(3π α²)`.
//!
//! The estimator's squared-lobe samples are exact: `x = N·H` is drawn from the density
//! `∝ (1 − β x²)^{−4}` on `[0, 1]` by inverting `I₄(x)/I₄(1)` (safeguarded Newton), the azimuth
//! uniformly, so the density is `g² / ∫ g² dω` exactly.
//!
//! Files: the chain's fourth channel holds `α` (SPEC §7, metadata `mipfit.brdf = ggx`); the
//! renderers' textures hold the perceptual roughness `ρ = sqrt(α)` (what engines store and
//! GPUs filter linearly). Its machinery: the error of [`crate::error::ggx`], the closed forms of
//! [`crate::baseline::ggx`].

use super::{Brdf, LobeModel};
use crate::baseline;
use crate::error::ggx::GgxProblem;
use crate::error::quadrature::frame;
use crate::error::{ErrorIntegral, QuadratureOptions};
use crate::fit::Method;
use crate::footprint::FootprintStats;
use crate::lobe::{dot, Lobe, MAX_POWER, MIN_POWER};
use crate::target::Comp;
use std::f64::consts::{PI, TAU};

/// The GGX lobe model (marker type; see [`LobeModel`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ggx;

/// GGX `α` of sharpness `p`: `α = sqrt(2/(p + 2))` (SPEC §7).
#[inline]
pub fn alpha_of_sharpness(p: f64) -> f64 {
    (2.0 / (p + 2.0)).sqrt()
}

/// Sharpness of GGX `α`: `p = 2/α² − 2` ([`alpha_of_sharpness`] inverted; not clamped).
#[inline]
pub fn sharpness_of_alpha(alpha: f64) -> f64 {
    2.0 / (alpha * alpha) - 2.0
}

/// `1 − β x²` with `β = 1 − α²`, written `(1 − x)(1 + x) + α² x²` so that it keeps its
/// relative precision where `x → 1` and `α → 0`.
#[inline(always)]
pub(crate) fn denom(x: f64, a2: f64) -> f64 {
    (1.0 - x) * (1.0 + x) + a2 * x * x
}

/// The kernel `g(x) = α⁴/(1 − β x²)²` for `x > 0`, else 0 (Walter et al. 2007 eq. 33 over its
/// peak). Computed before the select, which is a bit mask ([`crate::lanes::zero_unless_above_zero`]),
/// so that the error integrals' node loops vectorize; whatever the discarded value is for
/// `x ≤ 0`, the result is 0.
#[inline(always)]
pub(crate) fn kernel_a2(x: f64, a2: f64) -> f64 {
    let q = a2 / denom(x, a2);
    crate::lanes::zero_unless_above_zero(x, q * q)
}

/// The NDF `D(x; α) = α²/(π (1 − β x²)²)` for `x = N·H > 0`, else 0 (Walter et al. 2007 eq. 33;
/// SPEC §7).
#[inline]
pub fn ndf(x: f64, alpha: f64) -> f64 {
    let a2 = alpha * alpha;
    if x <= 0.0 {
        0.0
    } else {
        let q = denom(x, a2);
        a2 / (PI * q * q)
    }
}

/// `[I₁(x), I₂(x), I₃(x), I₄(x)]`, `I_n(x) = ∫_0^x (1 − β t²)^{−n} dt`, `β = 1 − α²` (module doc).
pub(crate) fn i_integrals(x: f64, a2: f64) -> [f64; 4] {
    let beta = 1.0 - a2;
    let i1 = if beta < 1e-6 {
        // atanh(y)/√β = x (1 + y²/3 + y⁴/5 + …), y = √β x.
        let y2 = beta * x * x;
        x * (1.0 + y2 / 3.0 + y2 * y2 / 5.0 + y2 * y2 * y2 / 7.0)
    } else {
        let sb = beta.sqrt();
        (sb * x).atanh() / sb
    };
    let d = denom(x, a2);
    let mut out = [i1, 0.0, 0.0, 0.0];
    let mut dn = d; // (1 − β x²)^n
    for n in 1..4 {
        out[n] = (x / dn + (2 * n - 1) as f64 * out[n - 1]) / (2 * n) as f64;
        dn *= d;
    }
    out
}

/// `∫_{N·H>0} D(H; N, α) dω = 2 α² I₂(1)` (module doc); 2π for α = 1, `→ 1` for sharp lobes.
pub fn d_integral(alpha: f64) -> f64 {
    let a2 = alpha * alpha;
    2.0 * a2 * i_integrals(1.0, a2)[1]
}

/// `∫_{N·H>0} D(H; N, α)² dω = (2/π) α⁴ I₄(1)` (module doc); `→ 1/(3π α²)` for sharp lobes.
pub fn d_squared_integral(alpha: f64) -> f64 {
    let a2 = alpha * alpha;
    2.0 / PI * a2 * a2 * i_integrals(1.0, a2)[3]
}

/// `x ∈ [0, 1]` with `I₄(x) = u I₄(1)`: the cosine of a sample of density `∝ D²`.
fn invert_i4(u: f64, a2: f64) -> f64 {
    let total = i_integrals(1.0, a2)[3];
    let goal = u * total;
    // Start: the GGX sample (Walter et al. 2007 eq. 35) of the squared lobe's width (≈ 0.68 α).
    let a2s = 0.46 * a2;
    let t2 = a2s * u / (1.0 - u).max(1e-300);
    let mut x = (1.0 / (1.0 + t2)).sqrt();
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..100 {
        let f = i_integrals(x, a2)[3] - goal;
        if f > 0.0 {
            hi = x;
        } else {
            lo = x;
        }
        if f.abs() <= 1e-13 * total || hi - lo <= 1e-16 {
            break;
        }
        let d = denom(x, a2);
        let fp = 1.0 / (d * d * d * d);
        let next = x - f / fp;
        x = if next > lo && next < hi {
            next
        } else {
            0.5 * (lo + hi)
        };
    }
    x
}

impl LobeModel for Ggx {
    const BRDF: Brdf = Brdf::Ggx;
    const BASELINES: &'static [Method] = &[
        Method::Linear,
        Method::Vmf,
        Method::Toksvig,
        Method::VmfHalf,
        Method::Godot,
        Method::Ea,
    ];
    type Problem = GgxProblem;

    fn problem(comps: &[Comp], integral: ErrorIntegral, quad: QuadratureOptions) -> GgxProblem {
        GgxProblem::new(comps, integral, quad)
    }

    fn closed_form(method: Method) -> Option<fn(&FootprintStats) -> Lobe> {
        match method {
            Method::Fit | Method::Clean => None,
            Method::Linear => Some(baseline::ggx::linear),
            Method::Vmf => Some(baseline::ggx::vmf),
            Method::Toksvig => Some(baseline::ggx::toksvig),
            Method::VmfHalf => Some(baseline::ggx::vmf_half),
            Method::Godot => Some(baseline::ggx::godot),
            Method::Ea => Some(baseline::ggx::ea),
        }
    }

    #[inline]
    fn kernel(cos: f64, p: f64) -> f64 {
        kernel_a2(cos, 2.0 / (p + 2.0))
    }

    /// `w k D(1; α) = w k / (π α²) = w k (p + 2)/(2π)`.
    #[inline]
    fn amplitude(w: f64, k: f64, p: f64) -> f64 {
        w * k * (p + 2.0) / TAU
    }

    /// `c π α² ∫ D dω`.
    #[inline]
    fn energy(c: f64, p: f64) -> f64 {
        let alpha = alpha_of_sharpness(p);
        c * PI * alpha * alpha * d_integral(alpha)
    }

    #[inline]
    fn amplitude_of_energy(e: f64, p: f64) -> f64 {
        let alpha = alpha_of_sharpness(p);
        e / (PI * alpha * alpha * d_integral(alpha))
    }

    /// `∫ D (N·H) dω / ∫ D dω = 1/∫ D dω`.
    #[inline]
    fn resultant(p: f64) -> f64 {
        1.0 / d_integral(alpha_of_sharpness(p))
    }

    /// Bisection in `ln p` ([`LobeModel::resultant`] is increasing in `p`).
    fn sharpness_of_resultant(r: f64) -> f64 {
        let (mut lo, mut hi) = (MIN_POWER.ln(), MAX_POWER.ln());
        if r <= Self::resultant(MIN_POWER) {
            return MIN_POWER;
        }
        if r >= Self::resultant(MAX_POWER) {
            return MAX_POWER;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if Self::resultant(mid.exp()) < r {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (0.5 * (lo + hi)).exp()
    }

    /// Slope variances added, not the first moment: `α'² = Σ e_i α_i² / e + 2 Σ e_i (1 − N_i·n) / e`
    /// (`e_i` the components' energies), the convolution rule of the vMF filters (Karis 2018:
    /// a spread of normals of angular variance `σ²` per axis adds `2σ²` to `α²`, and
    /// `1 − N_i·n ≈ θ_i²/2`) applied to the cluster. GGX's tails make the mean resultant
    /// length a measure of the tails more than of the peak: on a 32² noise map of mixed
    /// roughness the moment-matched targets made the fit lose to the vMF filter at the 1×1
    /// level under the exact target (e/∫T² 0.0372 vs 0.0346), and matching the peak instead
    /// was worse still.
    fn merged_sharpness(comps: &[Comp], n: [f64; 3], e_sum: f64, len: f64) -> f64 {
        if e_sum <= 0.0 {
            return Self::sharpness_of_resultant(len);
        }
        let mut a2 = 0.0;
        for c in comps {
            let e = Self::energy(c.c, c.p);
            a2 += e * (2.0 / (c.p + 2.0) + 2.0 * (1.0 - dot(c.n, n)).max(0.0));
        }
        (2.0 / (a2 / e_sum).clamp(1e-300, 1.0) - 2.0).clamp(MIN_POWER, MAX_POWER)
    }

    /// Peak over scale is `D(1) = (p + 2)/(2π)`, so `p = 2π x − 2`.
    #[inline]
    fn sharpness_of_peak(peak_over_k: f64) -> f64 {
        (TAU * peak_over_k - 2.0).clamp(MIN_POWER, MAX_POWER)
    }

    /// `∫ (c g)² dω = c² π² α⁴ ∫ D² dω`.
    #[inline]
    fn squared_weight(c: f64, p: f64) -> f64 {
        let alpha = alpha_of_sharpness(p);
        let a2 = alpha * alpha;
        c * c * PI * PI * a2 * a2 * d_squared_integral(alpha)
    }

    fn sample_squared(z: [f64; 3], p: f64, u: [f64; 2]) -> [f64; 3] {
        let ct = invert_i4(u[0], 2.0 / (p + 2.0));
        let st = (1.0 - ct * ct).max(0.0).sqrt();
        let (sp, cp) = (TAU * u[1]).sin_cos();
        let (e1, e2) = frame(z);
        [
            st * (cp * e1[0] + sp * e2[0]) + ct * z[0],
            st * (cp * e1[1] + sp * e2[1]) + ct * z[1],
            st * (cp * e1[2] + sp * e2[2]) + ct * z[2],
        ]
    }

    /// `sel g² / ∫ g² dω`, `∫ g² dω = 2π α⁸ I₄(1)`.
    #[inline]
    fn squared_density(sel: f64, p: f64, g: f64) -> f64 {
        let a2 = 2.0 / (p + 2.0);
        let a8 = a2 * a2 * a2 * a2;
        sel * g * g / (TAU * a8 * i_integrals(1.0, a2)[3])
    }

    #[inline]
    fn squared_pdf(z: [f64; 3], p: f64, h: [f64; 3]) -> f64 {
        let g = Self::kernel(dot(z, h), p);
        Self::squared_density(1.0, p, g)
    }

    /// `α = sqrt(2/(p + 2))` (SPEC §7: the chain stores `α`).
    #[inline]
    fn stored_value(p: f32) -> f32 {
        (2.0 / (p + 2.0)).sqrt()
    }

    /// `p = 2/α² − 2`.
    #[inline]
    fn sharpness_of_stored(v: f32) -> f32 {
        2.0 / (v * v) - 2.0
    }

    /// Perceptual roughness `ρ = sqrt(α)`.
    #[inline]
    fn texture_value(p: f32) -> f32 {
        (2.0 / (p + 2.0)).sqrt().sqrt()
    }

    /// `scale · D(cos; α = v²)` (SPEC §7), `v = ρ`.
    #[inline]
    fn specular_f32(scale: f32, cos: f32, v: f32) -> f32 {
        let a2 = v * v * v * v;
        let d = cos * cos * (a2 - 1.0) + 1.0;
        scale * a2 / (std::f32::consts::PI * d * d)
    }

    /// Cook–Torrance (SPEC §7), times `N·L`:
    /// `scale · D(N·H; α) · Vis(N·L, N·V; α) · F(V·H) · N·L`, `α = v²`, with
    /// - `D` the GGX NDF (Walter et al. 2007 eq. 33, as [`Ggx::specular_f32`]);
    /// - `Vis = G₂/(4 (N·L)(N·V)) = 0.5 / (N·L sqrt((N·V)² (1 − α²) + α²) + N·V sqrt((N·L)² (1 − α²) + α²))`,
    ///   the height-correlated Smith masking-shadowing of GGX (Heitz 2014, "Understanding the
    ///   Masking-Shadowing Function in Microfacet-Based BRDFs", eq. 99 with Λ of eq. 72), in the
    ///   visibility form of Karis 2013 ("Real Shading in Unreal Engine 4") and Filament;
    /// - `F = F0 + (1 − F0)(1 − V·H)⁵` (Schlick 1994, "An Inexpensive BRDF Model for
    ///   Physically-based Rendering", eq. 15), `V·H` clamped to `[0, 1]`.
    ///
    /// 0 where `N·L ≤ 0` or `N·V ≤ 0` (the perturbed normal faces away from the light or the eye).
    /// WGSL twin: `specular_shade` in `lobe_ggx.wgsl`, the same operations in the same order.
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
        if n_dot_l <= 0.0 || n_dot_v <= 0.0 {
            return 0.0;
        }
        let a2 = v * v * v * v;
        let d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
        let ndf = a2 / (std::f32::consts::PI * d * d);
        let g_v = n_dot_l * (n_dot_v * n_dot_v * (1.0 - a2) + a2).sqrt();
        let g_l = n_dot_v * (n_dot_l * n_dot_l * (1.0 - a2) + a2).sqrt();
        let vis = 0.5 / (g_v + g_l);
        let m = 1.0 - v_dot_h.clamp(0.0, 1.0);
        let m2 = m * m;
        let fresnel = f0 + (1.0 - f0) * (m2 * m2 * m);
        scale * ndf * vis * fresnel * n_dot_l
    }
}

/// The anisotropic GGX NDF (SPEC §7) at a half vector with frame coordinates
/// `(H·t, H·b, H·N) = (x, y, z)`: `1 / (π α_t α_b ((x/α_t)² + (y/α_b)² + z²)²)` for `z > 0`,
/// else 0. For `α_t = α_b = α` it is [`ndf`].
#[inline]
pub fn ndf_aniso(x: f64, y: f64, z: f64, alpha_t: f64, alpha_b: f64) -> f64 {
    if z <= 0.0 {
        return 0.0;
    }
    let (u, v) = (x / alpha_t, y / alpha_b);
    let q = u * u + v * v + z * z;
    1.0 / (PI * alpha_t * alpha_b * q * q)
}

/// The anisotropic GGX lobe's Cook–Torrance term (SPEC §7, the form `KHR_materials_anisotropy`
/// shades), times `N·L`: [`Ggx::shade_specular_f32`] with
/// - `D = 1 / (π α_t α_b ((H·t/α_t)² + (H·b/α_b)² + (H·N)²)²)`;
/// - `Vis = 0.5 / (N·L |(α_t T·V, α_b B·V, N·V)| + N·V |(α_t T·L, α_b B·L, N·L)|)`, the
///   height-correlated Smith term with the projected roughness (Heitz 2014 eq. 99; the glTF
///   extension's `V_GGX_anisotropic`);
///
/// `α = ρ²` from the texture value `rho`, `α_t = mix(α, 1, s²)`, `α_b = α`. Each `*_dot_*`
/// argument is the dot product of the frame's axis (`t`, `b`, `n`) with `h`, `l` or `v`. For
/// `s = 0` it equals [`Ggx::shade_specular_f32`] up to rounding. WGSL twin:
/// `specular_shade_aniso` in `lobe_ggx.wgsl`.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn shade_specular_aniso_f32(
    scale: f32,
    h: [f32; 3],
    l: [f32; 3],
    v: [f32; 3],
    v_dot_h: f32,
    rho: f32,
    strength: f32,
    f0: f32,
) -> f32 {
    // h, l, v are (t·x, b·x, n·x).
    let (n_dot_l, n_dot_v) = (l[2], v[2]);
    if n_dot_l <= 0.0 || n_dot_v <= 0.0 || h[2] <= 0.0 {
        return 0.0;
    }
    let ab = rho * rho;
    let at = ab + (1.0 - ab) * strength * strength;
    let x = h[0] / at;
    let y = h[1] / ab;
    let q = x * x + y * y + h[2] * h[2];
    let ndf = 1.0 / (std::f32::consts::PI * at * ab * q * q);
    let len = |a: f32, b: f32, c: f32| (a * a + b * b + c * c).sqrt();
    let g_v = n_dot_l * len(at * v[0], ab * v[1], n_dot_v);
    let g_l = n_dot_v * len(at * l[0], ab * l[1], n_dot_l);
    let vis = 0.5 / (g_v + g_l);
    let m = 1.0 - v_dot_h.clamp(0.0, 1.0);
    let m2 = m * m;
    let fresnel = f0 + (1.0 - f0) * (m2 * m2 * m);
    scale * ndf * vis * fresnel * n_dot_l
}

/// [`Ggx::shade_specular_f32`] written plainly in `f64` from the textbook forms (for tests):
/// `D G₂ F / (4 (N·L)(N·V)) · N·L`, with `G₂ = 1/(1 + Λ(V) + Λ(L))`,
/// `Λ(ω) = (−1 + sqrt(1 + α² tan²θ_ω))/2` (Heitz 2014 eqs. 72, 99), `F` Schlick's.
pub fn cook_torrance_f64(
    n_dot_h: f64,
    n_dot_l: f64,
    n_dot_v: f64,
    v_dot_h: f64,
    alpha: f64,
    f0: f64,
) -> f64 {
    if n_dot_l <= 0.0 || n_dot_v <= 0.0 || n_dot_h <= 0.0 {
        return 0.0;
    }
    let lambda = |c: f64| {
        let tan2 = (1.0 - c * c) / (c * c);
        0.5 * (-1.0 + (1.0 + alpha * alpha * tan2).sqrt())
    };
    let g2 = 1.0 / (1.0 + lambda(n_dot_v) + lambda(n_dot_l));
    let f = f0 + (1.0 - f0) * (1.0 - v_dot_h.clamp(0.0, 1.0)).powi(5);
    ndf(n_dot_h, alpha) * g2 * f / (4.0 * n_dot_l * n_dot_v) * n_dot_l
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `∫_0^1 f(x) dx` by the midpoint rule on `n` cells of a grid graded towards `x = 1`.
    fn graded(n: usize, f: impl Fn(f64) -> f64) -> f64 {
        // x = 1 − y⁴: cells crowd where sharp lobes live.
        let mut s = 0.0;
        for i in 0..n {
            let t = (i as f64 + 0.5) / n as f64;
            let x = 1.0 - (1.0 - t).powi(4);
            let dx = 4.0 * (1.0 - t).powi(3) / n as f64;
            s += f(x) * dx;
        }
        s
    }

    #[test]
    fn integrals_match_quadrature() {
        for &alpha in &[0.999f64, 0.8, 0.5, 0.2, 0.05, 0.01] {
            let d1 = graded(400_000, |x| TAU * ndf(x, alpha));
            let dc = graded(400_000, |x| TAU * ndf(x, alpha) * x);
            let d2 = graded(400_000, |x| TAU * ndf(x, alpha).powi(2));
            assert!((d_integral(alpha) / d1 - 1.0).abs() < 1e-6, "α {alpha}");
            assert!((dc - 1.0).abs() < 1e-6, "∫ D cos = {dc} for α {alpha}");
            assert!(
                (d_squared_integral(alpha) / d2 - 1.0).abs() < 1e-6,
                "α {alpha}: {} vs {d2}",
                d_squared_integral(alpha)
            );
        }
        let a = 1e-3;
        assert!((d_squared_integral(a) * 3.0 * PI * a * a - 1.0).abs() < 1e-3);
    }

    /// With strength 0 the anisotropic term is the isotropic one; with strength > 0 it
    /// is brighter along `t` than across it for a half vector tilted by the same angle.
    #[test]
    fn the_anisotropic_term_reduces_to_the_isotropic_one() {
        let unit = |v: [f32; 3]| {
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [v[0] / l, v[1] / l, v[2] / l]
        };
        let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        for &(l, v) in &[
            ([0.3f32, 0.1, 1.0], [-0.2f32, 0.05, 1.0]),
            ([0.8, -0.4, 0.5], [-0.1, 0.6, 0.9]),
        ] {
            let (l, v) = (unit(l), unit(v));
            let h = unit([l[0] + v[0], l[1] + v[1], l[2] + v[2]]);
            for &rho in &[0.2f32, 0.5, 0.9] {
                let iso = Ggx::shade_specular_f32(1.0, h[2], l[2], v[2], dot(v, h), rho, 0.04);
                let an = shade_specular_aniso_f32(1.0, h, l, v, dot(v, h), rho, 0.0, 0.04);
                assert!((an / iso - 1.0).abs() < 1e-5, "ρ {rho}: {an} vs {iso}");
            }
        }
        let tilt = |h: [f32; 3]| {
            let h = unit(h);
            shade_specular_aniso_f32(1.0, h, [0.0, 0.0, 1.0], h, h[2], 0.4, 0.6, 0.04)
        };
        assert!(tilt([0.3, 0.0, 1.0]) > 2.0 * tilt([0.0, 0.3, 1.0]));
    }

    #[test]
    fn conversions_round_trip() {
        for &p in &[0.01f64, 1.0, 30.0, 1e4] {
            assert!((sharpness_of_alpha(alpha_of_sharpness(p)) / p - 1.0).abs() < 1e-12);
            let back = Ggx::sharpness_of_resultant(Ggx::resultant(p));
            assert!((back / p - 1.0).abs() < 1e-9, "p {p}: {back}");
            let c = Ggx::amplitude(1.0, 2.0, p);
            assert!((Ggx::amplitude_of_energy(Ggx::energy(c, p), p) / c - 1.0).abs() < 1e-12);
            assert!((Ggx::sharpness_of_peak(c / 2.0) / p - 1.0).abs() < 1e-9);
            let pf = p as f32;
            let s = Ggx::sharpness_of_stored(Ggx::stored_value(pf));
            assert!((s / pf - 1.0).abs() < 1e-4, "p {p}: {s}");
        }
        // ρ = 0.5: α = 0.25, p = 30; D(1) = 1/(π α²).
        let v = Ggx::texture_value(30.0);
        assert!((v - 0.5).abs() < 1e-6);
        let d = Ggx::specular_f32(1.0, 1.0, v);
        assert!((d / (1.0 / (std::f32::consts::PI * 0.0625)) - 1.0).abs() < 1e-5);
        // The lobe k D is amplitude · kernel.
        let x = 0.97;
        let lobe = Ggx::amplitude(1.0, 1.0, 30.0) * Ggx::kernel(x, 30.0);
        assert!((lobe / ndf(x, 0.25) - 1.0).abs() < 1e-12);
    }

    /// Cook–Torrance as shaded (f32) agrees with the plain f64 form at the same (f32-rounded)
    /// cosines within 5e-4 relative (f32 rounding of `1 − β (N·H)²` near the peak of the
    /// sharpest lobe, α = 0.04, is the largest term), and with `F = 1` its directional albedo
    /// `∫ f (N·L) dω_L` is at most 1 + 2e-3 (the quadrature's tolerance; single scattering
    /// loses energy at high α, Heitz 2014 §6) and close to 1 for smooth lobes seen from above.
    /// The integral is taken over `H` (`dω_L = 4 (V·H) dω_H`, `L = 2 (V·H) H − V`) on a grid
    /// graded towards `H = N`, where `D` peaks for every view.
    #[test]
    fn cook_torrance_matches_f64_and_conserves_energy() {
        for &rho in &[0.2f32, 0.35, 0.5, 0.7, 0.9, 1.0] {
            let alpha = (rho as f64) * (rho as f64);
            for &theta_v in &[0.0f64, 0.5, 1.0, 1.3, 1.5] {
                let view = [theta_v.sin(), 0.0, theta_v.cos()];
                let (n, m) = (600, 600);
                let mut albedo = 0.0f64;
                let mut worst = 0.0f64;
                for i in 0..n {
                    // θ_H = (π/2) t², dθ_H = π t dt.
                    let t = (i as f64 + 0.5) / n as f64;
                    let th = 0.5 * PI * t * t;
                    let dth = PI * t / n as f64;
                    let (st, ct) = th.sin_cos();
                    for j in 0..m {
                        let phi = TAU * (j as f64 + 0.5) / m as f64;
                        let h = [st * phi.cos(), st * phi.sin(), ct];
                        let vh = dot(view, h);
                        let l = [
                            2.0 * vh * h[0] - view[0],
                            2.0 * vh * h[1] - view[1],
                            2.0 * vh * h[2] - view[2],
                        ];
                        if vh <= 0.0 || l[2] <= 0.0 {
                            continue;
                        }
                        let c = [h[2], l[2], view[2], vh].map(|x| x as f32);
                        let f = Ggx::shade_specular_f32(1.0, c[0], c[1], c[2], c[3], rho, 1.0);
                        let c = c.map(f64::from);
                        let want = cook_torrance_f64(c[0], c[1], c[2], c[3], alpha, 1.0);
                        if want > 1e-6 {
                            worst = worst.max((f as f64 - want).abs() / want);
                        }
                        // f carries N·L already.
                        albedo += f as f64 * 4.0 * vh * st * dth * TAU / m as f64;
                    }
                }
                assert!(
                    worst < 5e-4,
                    "ρ {rho} θv {theta_v}: f32 vs f64 relative {worst}"
                );
                assert!(
                    albedo <= 1.0 + 2e-3,
                    "ρ {rho} θv {theta_v}: albedo {albedo}"
                );
                assert!(albedo > 0.3, "ρ {rho} θv {theta_v}: albedo {albedo}");
                if rho <= 0.35 && theta_v <= 0.5 {
                    assert!(albedo > 0.95, "ρ {rho} θv {theta_v}: albedo {albedo}");
                }
            }
        }
        // F0 = 0.04 at normal incidence on the mirror direction: F = F0 exactly.
        let with_f0 = Ggx::shade_specular_f32(1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 0.04);
        let plain = Ggx::shade_specular_f32(1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 1.0);
        assert!((with_f0 / plain - 0.04).abs() < 1e-6);
        // Below the perturbed horizon: nothing.
        assert_eq!(
            Ggx::shade_specular_f32(1.0, 0.9, -0.1, 0.5, 0.5, 0.5, 0.04),
            0.0
        );
    }

    #[test]
    fn squared_samples_have_their_density() {
        // The histogram of N·H of the squared-lobe samples matches the density's CDF.
        for &p in &[0.5f64, 10.0, 300.0, 1e5] {
            let a2 = 2.0 / (p + 2.0);
            let n = 20_000;
            let z = [0.0, 0.0, 1.0];
            let mut xs: Vec<f64> = (0..n)
                .map(|i| {
                    let u = [(i as f64 + 0.5) / n as f64, 0.3];
                    Ggx::sample_squared(z, p, u)[2]
                })
                .collect();
            xs.sort_by(f64::total_cmp);
            let total = i_integrals(1.0, a2)[3];
            for (i, &x) in xs.iter().enumerate().step_by(997) {
                let cdf = i_integrals(x, a2)[3] / total;
                let want = (i as f64 + 0.5) / n as f64;
                assert!((cdf - want).abs() < 1e-6, "p {p}: cdf {cdf} at sample {i}");
            }
            // Density integrates to 1.
            let s = graded(200_000, |x| {
                TAU * Ggx::squared_pdf(z, p, [(1.0 - x * x).sqrt(), 0.0, x])
            });
            assert!((s - 1.0).abs() < 1e-5, "p {p}: ∫ pdf = {s}");
        }
    }
}
