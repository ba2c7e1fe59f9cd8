//! The lobe model: what one texel's specular lobe is. Everything that depends on it — the
//! fitter's error integrals, the target mixtures, the closed-form baselines, the estimator, the
//! renderers' BRDF (CPU and WGSL) and the chain's metadata — takes it from [`Brdf`].
//!
//! How to add a model: see ARCHITECTURE.md, "Adding a lobe model".

pub mod blinn_phong;

pub use blinn_phong::BlinnPhong;

use crate::names::Named;

/// What mipfit needs to know about one lobe model, implemented once per model (a marker type
/// such as [`BlinnPhong`]) and reached at run time through [`Brdf`]. A texel's lobe is
/// `k · f̂(H; N, p)`: a unit normal `N`, a scale `k` and the model's shape parameter `p`
/// (Blinn-Phong: the power).
pub trait LobeModel: Copy + Send + Sync + 'static {
    /// The model's name at run time.
    const BRDF: Brdf;

    /// The specular lobe as the renderers shade it, in `f32`: `scale · f̂` at `cos = N·H > 0`
    /// for a lobe whose texture value is `v` ([`LobeModel::texture_value`]). The GPU's WGSL
    /// twin is `specular_lobe` in `mipfit-gpu`'s `shaders/lobe_<model>.wgsl`.
    fn specular_f32(scale: f32, cos: f32, v: f32) -> f32;

    /// What the renderers' sampled textures hold for shape `p` (and what a GPU filters
    /// linearly between texels and levels).
    fn texture_value(p: f32) -> f32;
}

/// The specular lobe model of a chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Brdf {
    /// Normalized Blinn-Phong, `f(H) = k p max(0, N·H)^p` (the patent's eq. 5); the chain's
    /// fourth channel is the power `p`.
    #[default]
    BlinnPhong,
}

impl Brdf {
    /// [`LobeModel::specular_f32`] of this model.
    #[inline]
    pub fn specular_f32(self, scale: f32, cos: f32, v: f32) -> f32 {
        match self {
            Brdf::BlinnPhong => BlinnPhong::specular_f32(scale, cos, v),
        }
    }

    /// [`LobeModel::texture_value`] of this model.
    #[inline]
    pub fn texture_value(self, p: f32) -> f32 {
        match self {
            Brdf::BlinnPhong => BlinnPhong::texture_value(p),
        }
    }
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
