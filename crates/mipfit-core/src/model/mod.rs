//! The lobe model: what one texel's specular lobe is. Everything that depends on it — the
//! fitter's error integrals, the target mixtures, the closed-form baselines, the estimator, the
//! renderers' BRDF (CPU and WGSL) and the chain's metadata — takes it from [`Brdf`].
//!
//! How to add a model: see ARCHITECTURE.md, "Adding a lobe model".

use crate::names::Named;

/// The specular lobe model of a chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Brdf {
    /// Normalized Blinn-Phong, `f(H) = k p max(0, N·H)^p` (the patent's eq. 5); the chain's
    /// fourth channel is the power `p`.
    #[default]
    BlinnPhong,
}

impl Named for Brdf {
    const ALL: &'static [Brdf] = &[Brdf::BlinnPhong];

    fn name(self) -> &'static str {
        match self {
            Brdf::BlinnPhong => "blinn-phong",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Brdf::BlinnPhong => "normalized Blinn-Phong k p (N·H)^p, the patent's eq. 5",
        }
    }
}
