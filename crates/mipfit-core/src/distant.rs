//! The distant level `D` (SPEC §2 A5): from level `D` on, the material no longer aliases, and
//! direct shading with the fitted chain replaces texture-space lighting.
//!
//! The patent finds `D` "by accumulating aliasing information" and gives no formula. Here:
//!
//! - **Aliasing information of level `L`**, `a_L`: how much the error of *direct shading* at
//!   level `L` varies across the texture. Direct shading `F_L` is the chain's lobe at level `L`
//!   bilinearly filtered (normal renormalized, as `screen-fitted` reads it); the truth `G_L` is
//!   texture-space lighting (the level-0 lobes shaded, box-filtered to level `L`, bilinearly
//!   filtered), i.e. eq. 1. Both are evaluated on the specular term at the texel centres and
//!   texel corners of level `L`, for a fixed set of light/view pairs. For each pair the error
//!   `e = F_L − G_L` is split into its mean over the texture (a uniform bias: a highlight of
//!   slightly wrong shape, stable under motion, which is the fit's business) and the rest,
//!   which changes from texel to texel and therefore shimmers when pixels move across texels:
//!   `a_L = sqrt(Σ (e − ē)² / Σ G_L²)` over all pairs and positions. A level whose texels all
//!   shade alike (the patent's "homogeneous" material) has `a_L ≈ 0` whatever its bias.
//! - **Accumulation**: walking from the coarsest level towards level 0, `D` is the finest level
//!   such that `a_L ≤ τ` for `L = D` and **every** coarser level. A map whose coarsest level
//!   still fails gets `D = level count` (texture-space lighting is never switched off).
//! - **Tolerance** `τ` ([`DEFAULT_TOLERANCE`] = 0.05: a 5 % RMS specular difference).
//!
//! The light/view pairs: views at 0° and 45° from the normal; half vectors on a fixed spiral
//! within 50° of the normal; light = reflection of the view about the half vector, kept when
//! above the horizon. They sample where highlights are, which is where aliasing shows.

use crate::mip::{Level, LobeChain, MipChain};
use crate::model::Brdf;
use rayon::prelude::*;

/// A direction in `f32`, with the exact operations of `glam::Vec3` (component-wise products and
/// sums in the same order), so that the distant level the renderers read is the one they would
/// compute with glam; core does not depend on glam.
type V3 = [f32; 3];

#[inline]
fn dot(a: V3, b: V3) -> f32 {
    (a[0] * b[0]) + (a[1] * b[1]) + (a[2] * b[2])
}

#[inline]
fn scale(a: V3, s: f32) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `glam::Vec3::normalize_or`: `a · (1/|a|)` when `1/|a|` is finite and positive, else `fallback`.
#[inline]
fn normalize_or(a: V3, fallback: V3) -> V3 {
    let rcp = 1.0 / dot(a, a).sqrt();
    if rcp.is_finite() && rcp > 0.0 {
        scale(a, rcp)
    } else {
        fallback
    }
}

/// `glam::Vec3::normalize`.
#[inline]
fn normalize(a: V3) -> V3 {
    scale(a, 1.0 / dot(a, a).sqrt())
}

/// Default tolerance `τ` of the distant level.
pub const DEFAULT_TOLERANCE: f64 = 0.05;

/// The distant level of a material and the evidence for it.
#[derive(Clone, Debug, PartialEq)]
pub struct DistantLevel {
    /// `D`; equal to the level count when no level qualifies.
    pub level: u32,
    /// `τ`.
    pub tolerance: f64,
    /// `a_L` for every level.
    pub aliasing: Vec<f64>,
}

/// The fixed tangent-space light/view pairs `(L, V)` (module doc).
pub fn direction_pairs() -> Vec<([f32; 3], [f32; 3])> {
    let mut pairs = Vec::new();
    let views = [0.0f32, 45.0].map(|d| {
        let t = d.to_radians();
        [t.sin(), 0.0, t.cos()]
    });
    let n = 12;
    for v in views {
        for i in 0..n {
            // Spiral: polar angle grows with i up to 50°, golden-angle azimuth.
            let theta = 50.0f32.to_radians() * ((i as f32 + 0.5) / n as f32).sqrt();
            let phi = i as f32 * 2.399_963;
            let h = [
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            ];
            let s = 2.0 * dot(v, h);
            let l = [s * h[0] - v[0], s * h[1] - v[1], s * h[2] - v[2]];
            if l[2] > 0.05 {
                pairs.push((normalize(l), v));
            }
        }
    }
    pairs
}

#[inline]
fn specular(brdf: Brdf, t: &[f32; 5], h: V3) -> f32 {
    let n = normalize_or([t[0], t[1], t[2]], [0.0, 0.0, 1.0]);
    let c = dot(n, h);
    if c <= 0.0 {
        0.0
    } else {
        brdf.specular_f32(t[3], c, t[4])
    }
}

/// Computes `a_L` for every level and the distant level `D` for tolerance `tolerance`.
pub fn distant_level(brdf: Brdf, chain: &LobeChain, tolerance: f64) -> DistantLevel {
    let pairs = direction_pairs();
    let levels = chain.levels.len();
    let mut num = vec![0.0f64; levels];
    let mut den = vec![0.0f64; levels];
    for (l, v) in &pairs {
        let h = normalize(add(*l, *v));
        let base = &chain.levels[0];
        let lit0 = Level {
            width: base.width,
            height: base.height,
            texels: base
                .texels
                .par_iter()
                .map(|t| [specular(brdf, t, h)])
                .collect(),
        };
        let lit = MipChain::box_filtered(chain.width0, chain.height0, 0, lit0);
        for level in 0..levels {
            let (n, d) = varying_error(
                brdf,
                &chain.levels[level],
                &lit.levels[level],
                h,
                level == 0,
            );
            num[level] += n;
            den[level] += d;
        }
    }
    let aliasing: Vec<f64> = (0..levels)
        .map(|l| {
            if den[l] > 0.0 {
                (num[l] / den[l]).sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let mut d = levels as u32;
    for l in (0..levels).rev() {
        if aliasing[l] <= tolerance {
            d = l as u32;
        } else {
            break;
        }
    }
    DistantLevel {
        level: d,
        tolerance,
        aliasing,
    }
}

/// `(Σ (e − ē)², Σ G²)` over the texel centres and corners of one level, `e = F − G`.
/// `lit_is_shaded_lobes`: `lit` is `lobes` shaded texel by texel (level 0), so that where a
/// read lands on one texel with weight 1 (the texel centres of power-of-two sizes), `F = G`
/// exactly and `F` need not be shaded again.
fn varying_error(
    brdf: Brdf,
    lobes: &Level<5>,
    lit: &Level<1>,
    h: V3,
    lit_is_shaded_lobes: bool,
) -> (f64, f64) {
    let (w, hgt) = (lobes.width, lobes.height);
    assert_eq!(
        (lit.width, lit.height),
        (w, hgt),
        "a lit level of the lobes' size"
    );
    // Per row: Σe, Σe², ΣG², in row order for a thread-count-independent sum.
    let rows: Vec<(f64, f64, f64)> = (0..hgt)
        .into_par_iter()
        .map(|y| {
            let (mut se, mut se2, mut sg2) = (0.0f64, 0.0f64, 0.0f64);
            for x in 0..w {
                for (ox, oy) in [(0.5f32, 0.5f32), (1.0, 1.0)] {
                    let uv = [(x as f32 + ox) / w as f32, (y as f32 + oy) / hgt as f32];
                    // One set of taps for both reads: the levels have one size.
                    let taps = lobes.bilinear_taps(uv);
                    let g = lit.sample_taps(&taps)[0] as f64;
                    let one_texel = taps[0].1 == 1.0 && taps[1..].iter().all(|t| t.1 == 0.0);
                    // One texel read with weight 1: the lobe read is that texel and `G` its
                    // shading, the very value `F` would be (same function, same inputs).
                    let f = if lit_is_shaded_lobes && one_texel {
                        g
                    } else {
                        specular(brdf, &lobes.sample_taps(&taps), h) as f64
                    };
                    se += f - g;
                    se2 += (f - g) * (f - g);
                    sg2 += g * g;
                }
            }
            (se, se2, sg2)
        })
        .collect();
    let (se, se2, sg2) = rows
        .into_iter()
        .fold((0.0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
    let n = 2.0 * w as f64 * hgt as f64;
    ((se2 - se * se / n).max(0.0), sg2)
}

/// Computes the distant level of `chain` for `tolerance` and records it in the chain's metadata
/// ([`to_metadata`]), as `mipfit fit` does: the distant level is a property of the texture (the
/// patent computes it offline), so renderers read it instead of recomputing it.
pub fn record(chain: &mut crate::ParamChain, tolerance: f64) -> DistantLevel {
    let d = distant_level(chain.info.brdf, &crate::mip::lobe_chain(chain), tolerance);
    chain.info.extra.extend(to_metadata(&d));
    d
}

/// Names of the chain metadata ([`crate::ChainInfo::extra`], KTX2 keys `mipfit.<name>`)
/// that carry the distant level computed at fit time.
pub const KEY_LEVEL: &str = "distantLevel";
pub const KEY_TOLERANCE: &str = "distantTolerance";
pub const KEY_ALIASING: &str = "aliasing";

/// The distant level as chain metadata entries (`mipfit fit` writes them, so that renderers
/// need not recompute it: the patent's "per texture", offline).
pub fn to_metadata(d: &DistantLevel) -> Vec<(String, String)> {
    vec![
        (
            KEY_ALIASING.to_string(),
            d.aliasing
                .iter()
                .map(|a| format!("{a:.6e}"))
                .collect::<Vec<_>>()
                .join(","),
        ),
        (KEY_LEVEL.to_string(), d.level.to_string()),
        (KEY_TOLERANCE.to_string(), d.tolerance.to_string()),
    ]
}

/// The distant level stored in a chain's metadata, if it was computed with `tolerance` for a
/// chain of `levels` levels; `None` otherwise (absent, other tolerance, malformed).
pub fn from_metadata(
    extra: &[(String, String)],
    levels: usize,
    tolerance: f64,
) -> Option<DistantLevel> {
    let get = |k: &str| extra.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
    let stored_tolerance: f64 = get(KEY_TOLERANCE)?.parse().ok()?;
    if stored_tolerance != tolerance {
        return None;
    }
    let level: u32 = get(KEY_LEVEL)?.parse().ok()?;
    let aliasing: Vec<f64> = get(KEY_ALIASING)?
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
        })
        .collect::<Option<Vec<_>>>()?;
    (aliasing.len() == levels && level as usize <= levels).then_some(DistantLevel {
        level,
        tolerance,
        aliasing,
    })
}
