//! The normalized Blinn-Phong lobe, `f(H) = k p max(0, N·H)^p`: the patent's model.
//!
//! Based on: US 7,973,799 B2 eq. 5; SPEC §3. The shape parameter is the power `p`; the chain's
//! fourth channel and the renderers' textures hold `p` itself (engines filter it linearly).
//! The fitter's machinery for this model: the pair integrals of `crate::error::half_vector`,
//! the spherical-Gaussian travel phase of `crate::error::spherical_gaussian`, the baselines of
//! `crate::baseline`.

use super::LobeModel;
use crate::model::Brdf;

/// The Blinn-Phong lobe model (marker type; see [`LobeModel`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BlinnPhong;

impl LobeModel for BlinnPhong {
    const BRDF: Brdf = Brdf::BlinnPhong;

    #[inline]
    fn specular_f32(scale: f32, cos: f32, v: f32) -> f32 {
        scale * v * cos.powf(v)
    }

    #[inline]
    fn texture_value(p: f32) -> f32 {
        p
    }
}
