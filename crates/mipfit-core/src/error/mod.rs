//! Error integrals (patent eq. 3 and eq. 4) and the quadrature that evaluates them.
pub mod ggx;
pub mod half_vector;
pub mod light_view;
pub mod quadrature;
pub mod spherical_gaussian;

pub use half_vector::{ErrorIntegral, Moments, QuadratureOptions, TexelProblem};

use crate::target::Comp;

/// The error function of one texel for one lobe model ([`crate::model::LobeModel::Problem`]):
/// what the fitter ([`crate::fit::texel`]) evaluates. Lobes are `k f̂(H; N, p)`; errors are
/// `e(k) = A − 2kB + k²C` ([`Moments`]) with gradients in `θ = (u, v, ln p)`.
pub trait TexelError: Sync {
    /// The target components.
    fn comps(&self) -> &[Comp];

    /// The error integral measured.
    fn integral(&self) -> ErrorIntegral;

    /// Value of the target at `h`.
    fn target(&self, h: [f64; 3]) -> f64;

    /// `A = ∫ T² w`, accurately (the error of the zero lobe).
    fn target_energy(&self) -> f64;

    /// `A` from a cheap approximation: a scale for normalizing, never a reported error.
    fn approx_target_energy(&self) -> f64;

    /// `A`, `B`, `C` and the gradients of `B`, `C` of the unit-k lobe of normal `n` and
    /// sharpness `p`; `dn[i]` is `∂N/∂θ_i` for the two direction parameters.
    fn moments(&self, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments;

    /// `A`, `B` and `C` of [`TexelError::moments`], the same values bit for bit, with the
    /// gradients left at zero: for scoring starts, of which only the best is followed. By
    /// default `moments` itself; a model whose gradients cost much overrides it.
    fn value_moments(&self, n: [f64; 3], p: f64) -> Moments {
        self.moments(n, p, [[0.0; 3]; 2])
    }

    /// [`TexelError::moments`] from a cheap closed-form approximation, with `A = a` given:
    /// for ranking starts and the optimizer's travel phase, never for a reported error.
    fn approx_moments(&self, a: f64, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments;

    /// Errors of candidate lobes `(N, p, k)`, each accurate relative to itself even when it is
    /// far below `A` (where `A − 2kB + k²C` cancels to noise): for ranking nearly exact fits.
    fn direct_errors(&self, candidates: &[([f64; 3], f64, f64)]) -> Vec<f64>;
}

/// Shared checks of [`TexelError`] implementations (every lobe model's error).
#[cfg(test)]
pub(crate) mod checks {
    use super::TexelError;
    use crate::error::quadrature::frame;
    use crate::lobe::{dot, normalize};

    /// The analytic gradient of `prob`'s error (two direction parameters about a tilted normal,
    /// and `ln p` at `p = 30`) equals central finite differences within 2 % of its largest
    /// component.
    pub(crate) fn gradient_matches_finite_differences(prob: &impl TexelError) {
        let n0 = normalize([0.05, 0.02, 1.0]);
        let (e1, e2) = frame(n0);
        let at = |x: [f64; 3]| {
            let m = [
                n0[0] + x[0] * e1[0] + x[1] * e2[0],
                n0[1] + x[0] * e1[1] + x[1] * e2[1],
                n0[2] + x[0] * e1[2] + x[1] * e2[2],
            ];
            let l = dot(m, m).sqrt();
            let n = [m[0] / l, m[1] / l, m[2] / l];
            let proj = |e: [f64; 3]| {
                let d = dot(n, e);
                [
                    (e[0] - n[0] * d) / l,
                    (e[1] - n[1] * d) / l,
                    (e[2] - n[2] * d) / l,
                ]
            };
            prob.moments(n, x[2].exp(), [proj(e1), proj(e2)])
        };
        let x = [0.01, -0.02, 30.0f64.ln()];
        let g = at(x).gradient(1.0);
        let scale = g.iter().map(|v| v.abs()).fold(0.0, f64::max);
        for i in 0..3 {
            let h = 1e-5;
            let mut xp = x;
            xp[i] += h;
            let mut xm = x;
            xm[i] -= h;
            let fd = (at(xp).error(1.0) - at(xm).error(1.0)) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 2e-2 * scale,
                "component {i}: analytic {} vs fd {fd}",
                g[i]
            );
        }
    }
}
