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

    /// [`TexelError::moments`] from a cheap closed-form approximation, with `A = a` given:
    /// for ranking starts and the optimizer's travel phase, never for a reported error.
    fn approx_moments(&self, a: f64, n: [f64; 3], p: f64, dn: [[f64; 3]; 2]) -> Moments;

    /// Errors of candidate lobes `(N, p, k)`, each accurate relative to itself even when it is
    /// far below `A` (where `A − 2kB + k²C` cancels to noise): for ranking nearly exact fits.
    fn direct_errors(&self, candidates: &[([f64; 3], f64, f64)]) -> Vec<f64>;
}
