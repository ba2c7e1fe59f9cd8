//! Error integrals (patent eq. 3 and eq. 4) and the quadrature that evaluates them.
pub mod half_vector;
pub mod light_view;
pub mod quadrature;
pub mod spherical_gaussian;

pub use half_vector::{ErrorIntegral, Moments, QuadratureOptions, TexelProblem};
