//! A material's appearance beside its lobes: the base colour and metallic of a glTF material,
//! as both renderers shade them (per texel `kd` and Schlick's `F0` in place of the scene's).
//!
//! Based on: glTF 2.0 Appendix B (the metal/rough BRDF): `c_diff = lerp(base, black, metallic)`,
//! `F0 = lerp(0.04, base, metallic)`. Here, per texel of base colour luminance `Y` and metallic
//! `m` ([`Appearance::surface`]):
//! - `kd = (1 − m) · Y`, the diffuse albedo of eq. 5's diffuse term `kd · max(0, N·L)` (which,
//!   as for the scene's `kd`, has no `1/π` and no `(1 − F)` factor);
//! - `F0 = (1 − m) · f0 + m · Y`, with `f0` the scene's dielectric reflectance
//!   ([`crate::shading::Surface::f0`], default 0.04: glTF's);
//! - `ks` stays the scene's. Blinn-Phong (eq. 5) has no Fresnel term: a metal there only loses
//!   its diffuse term.
//!
//! An explicit scene `kd` wins over the base colour's ([`Appearance::kd_from_base`] false);
//! `F0` is then still the material's.
//!
//! **Filtering.** `[Y, m]` is a chain of the material chain's own level sizes, box-filtered
//! from level 0 as the chain's levels are ([`MipChain::box_filtered`]), so that every mode reads
//! it at the very texels and with the very weights it reads the lobes with: the screen passes
//! filter it with the lobes' sampler at the pixel's UV and derivatives (as an engine filters
//! its base colour and metallic textures, then computes `kd` and `F0` per pixel), the
//! texture-space pass shades texel `(x, y)` of level `m` with its texel of level `m`, and the
//! reference shades every level-0 bilinear tap with its own. `Y` and `m` are linear (the base
//! colour is decoded from sRGB before anything is filtered: `mipfit_io::read_colour_map`).
//!
//! Known limitations: radiance is grey, so the base colour enters as its linear luminance
//! (Rec. 709 weights, [`luminance`]): a red and a green of equal luminance render alike.
//! Occlusion (`occlusionTexture`) is not used: glTF defines it to attenuate indirect light
//! only, and these scenes have directional lights and no ambient term, so it would change
//! nothing that glTF lets it change.

use crate::shading::Surface;
use crate::texture::{Level, MipChain};

/// Rec. 709 (sRGB primaries) luminance weights of linear R, G, B.
pub const LUMINANCE: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Linear luminance `Y` of linear RGB ([`LUMINANCE`]).
#[inline]
pub fn luminance(rgb: [f32; 3]) -> f32 {
    LUMINANCE[0] * rgb[0] + LUMINANCE[1] * rgb[1] + LUMINANCE[2] * rgb[2]
}

/// Base colour luminance and metallic, per texel of every level (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct Appearance {
    /// `[Y, m]`: linear luminance of the base colour and metallic, levels `0 …` of the
    /// material chain's sizes.
    pub levels: MipChain<2>,
    /// `kd = (1 − m) Y` (true), or the scene's `kd` (false: given explicitly, it wins).
    pub kd_from_base: bool,
}

impl Appearance {
    /// The appearance of level-0 texels `[Y, m]` (`width0 × height0`, row-major), its levels
    /// box-filtered.
    ///
    /// # Panics
    /// If `texels.len() != width0 × height0`.
    pub fn new(width0: u32, height0: u32, texels: Vec<[f32; 2]>, kd_from_base: bool) -> Self {
        assert_eq!(texels.len(), width0 as usize * height0 as usize);
        let level0 = Level {
            width: width0,
            height: height0,
            texels,
        };
        Appearance {
            levels: MipChain::box_filtered(width0, height0, 0, level0),
            kd_from_base,
        }
    }

    /// The surface of one filtered or fetched texel `[Y, m]` in a scene of surface `scene`:
    /// `kd = (1 − m) Y` (or the scene's), `F0 = (1 − m) f0 + m Y`, the scene's `ks`.
    #[inline]
    pub fn surface(&self, scene: &Surface, texel: [f32; 2]) -> Surface {
        let [y, m] = texel;
        Surface {
            kd: if self.kd_from_base {
                (1.0 - m) * y
            } else {
                scene.kd
            },
            ks: scene.ks,
            f0: (1.0 - m) * scene.f0 + m * y,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dielectric_metal_and_explicit_kd() {
        let scene = Surface::default();
        let a = Appearance::new(1, 1, vec![[0.5, 0.0]], true);
        // A dielectric: its luminance is the albedo, the scene's F0.
        let s = a.surface(&scene, [0.5, 0.0]);
        assert_eq!((s.kd, s.ks, s.f0), (0.5, scene.ks, scene.f0));
        // A metal: no diffuse, F0 = its colour.
        let s = a.surface(&scene, [0.8, 1.0]);
        assert_eq!((s.kd, s.f0), (0.0, 0.8));
        // Half way, linearly.
        let s = a.surface(&scene, [1.0, 0.5]);
        assert!((s.kd - 0.5).abs() < 1e-7 && (s.f0 - 0.52).abs() < 1e-7);
        // An explicit kd wins; F0 stays the material's.
        let fixed = Appearance {
            kd_from_base: false,
            ..a
        };
        let s = fixed.surface(&scene, [0.8, 1.0]);
        assert_eq!((s.kd, s.f0), (scene.kd, 0.8));
    }

    #[test]
    fn levels_are_box_filtered_like_the_chain() {
        let a = Appearance::new(
            2,
            2,
            vec![[0.0, 1.0], [1.0, 1.0], [0.5, 0.0], [0.5, 0.0]],
            true,
        );
        assert_eq!(a.levels.levels.len(), 2);
        let top = a.levels.level(1).texels[0];
        assert!(
            (top[0] - 0.5).abs() < 1e-7 && (top[1] - 0.5).abs() < 1e-7,
            "{top:?}"
        );
        assert!((luminance([1.0, 1.0, 1.0]) - 1.0).abs() < 1e-6);
    }
}
