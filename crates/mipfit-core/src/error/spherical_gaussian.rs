//! A closed-form approximation of the eq. 4 error, used to rank starts and to do the bulk of
//! the optimizer's travel before the accurate quadrature polishes the answer.
//!
//! Based on: the spherical-Gaussian (SG) view of a Blinn-Phong lobe (Wang et al. 2009,
//! "All-frequency rendering of dynamic, spatially-varying reflectance"; Xu et al. 2013):
//! `(N·H)^p ≈ exp(λ (N·H − 1))` with `λ = p + ½`, which makes the product of two coincident
//! lobes integrate exactly (`2π/(a + b + 1)`), and the SG product rule
//! `∫ e^{λ₁(μ₁·H−1)} e^{λ₂(μ₂·H−1)} dω ≈ 2π e^{ρ − λ₁ − λ₂} / ρ`, `ρ = |λ₁μ₁ + λ₂μ₂|`
//! (full sphere, `e^{−2ρ}` dropped). Known limitations: ignores the horizon, and is poor for
//! broad lobes (`p ≲ 5`), where `(N·H)^p` is far from Gaussian; it is never used for a
//! reported error.

use super::half_vector::Moments;
use crate::target::Comp;

#[inline]
fn sg_lambda(p: f64) -> f64 {
    p + 0.5
}

/// `A`, `B`, `C` and the gradients of `B`, `C` (θ = (u, v, ln p)) under the SG approximation,
/// with `A` given (the accurate `∫T²`). Same conventions as
/// [`super::TexelProblem::moments`].
pub fn sg_moments(comps: &[Comp], a: f64, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments {
    let tau = std::f64::consts::TAU;
    let lf = sg_lambda(p);
    let mut m = Moments {
        a,
        ..Moments::default()
    };
    for c in comps {
        let lj = sg_lambda(c.p);
        let r = [
            lj * c.n[0] + lf * n[0],
            lj * c.n[1] + lf * n[1],
            lj * c.n[2] + lf * n[2],
        ];
        let rho = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt().max(1e-12);
        let pij = tau * (rho - lj - lf).exp() / rho;
        // B += c_j p P; ∂P/∂ρ = P (1 − 1/ρ); ∂ρ/∂N = λ_f r/ρ; ∂ρ/∂λ_f = (r·N)/ρ.
        let dp_drho = pij * (1.0 - 1.0 / rho);
        let rn = r[0] * n[0] + r[1] * n[1] + r[2] * n[2];
        let dp_dlf = dp_drho * rn / rho - pij;
        let w = c.c * p;
        m.b += w * pij;
        for i in 0..2 {
            let rd = r[0] * dn[i][0] + r[1] * dn[i][1] + r[2] * dn[i][2];
            m.db[i] += w * dp_drho * lf * rd / rho;
        }
        // ∂(p P)/∂ln p = p P + p² ∂P/∂λ_f.
        m.db[2] += c.c * (p * pij + p * p * dp_dlf);
    }
    // C = p² · 2π/(2p + 1) exactly (away from the horizon).
    let d = 2.0 * p + 1.0;
    m.c = tau * p * p / d;
    m.dc = [0.0, 0.0, tau * p * (2.0 * p * p + 2.0 * p) / (d * d)];
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::{ErrorIntegral, QuadratureOptions, TexelProblem};

    #[test]
    fn close_to_the_quadrature_for_sharp_lobes() {
        let comps = vec![
            Comp {
                n: [0.1, 0.0, (1.0f64 - 0.01).sqrt()],
                p: 200.0,
                c: 100.0,
            },
            Comp {
                n: [-0.1, 0.05, (1.0f64 - 0.0125).sqrt()],
                p: 300.0,
                c: 150.0,
            },
        ];
        let prob = TexelProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
        let n = [0.0, 0.02, (1.0f64 - 0.0004).sqrt()];
        let q = prob.moments(n, 80.0, [[0.0; 3]; 2]);
        let s = sg_moments(&comps, prob.target_energy(), n, 80.0, [[0.0; 3]; 2]);
        assert!((q.b / s.b - 1.0).abs() < 0.02, "{} vs {}", q.b, s.b);
        assert!((q.c / s.c - 1.0).abs() < 1e-6);
    }
}
