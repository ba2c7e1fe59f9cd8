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
    of_sums(&num, &den, tolerance)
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
            row_error(
                brdf,
                lobes,
                lit,
                (w, hgt),
                y,
                y as usize,
                h,
                lit_is_shaded_lobes,
                |ty| ty.rem_euclid(hgt as i64) as usize,
            )
        })
        .collect();
    let (se, se2, sg2) = rows
        .into_iter()
        .fold((0.0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
    error_of_sums(se, se2, sg2, w, hgt)
}

/// `(Σ (e − ē)², Σ G²)` of a level of `w × hgt` texels from its sums `Σe`, `Σe²`, `ΣG²`.
fn error_of_sums(se: f64, se2: f64, sg2: f64, w: u32, hgt: u32) -> (f64, f64) {
    let n = 2.0 * w as f64 * hgt as f64;
    ((se2 - se * se / n).max(0.0), sg2)
}

/// `(Σe, Σe², ΣG²)` of row `y` of a level of `size` texels, read from the rows `window` holds:
/// `row_of(ty)` is the window row of the level's row `ty` (any integer: reads wrap as
/// [`Level::fetch`] does), and `at` is row `y`'s own window row. The whole level is a window
/// ([`varying_error`]); so are a band's rows and the next one ([`DistantStream`]).
#[allow(clippy::too_many_arguments)]
fn row_error(
    brdf: Brdf,
    window: &Level<5>,
    lit: &Level<1>,
    (w, hgt): (u32, u32),
    y: u32,
    at: usize,
    h: V3,
    lit_is_shaded_lobes: bool,
    row_of: impl Fn(i64) -> usize,
) -> (f64, f64, f64) {
    debug_assert_eq!(row_of(y as i64), at);
    // Where the taps land, on a level of the whole level's size.
    let shape = Level::<1> {
        width: w,
        height: hgt,
        texels: Vec::new(),
    };
    let (mut se, mut se2, mut sg2) = (0.0f64, 0.0f64, 0.0f64);
    for x in 0..w {
        for (ox, oy) in [(0.5f32, 0.5f32), (1.0, 1.0)] {
            let uv = [(x as f32 + ox) / w as f32, (y as f32 + oy) / hgt as f32];
            // One set of taps for both reads: the levels have one size.
            let mut taps = shape.bilinear_taps(uv);
            for t in &mut taps {
                t.0 .1 = row_of(t.0 .1) as i64;
            }
            let g = lit.sample_taps(&taps)[0] as f64;
            let one_texel = taps[0].1 == 1.0 && taps[1..].iter().all(|t| t.1 == 0.0);
            // One texel read with weight 1: the lobe read is that texel and `G` its
            // shading, the very value `F` would be (same function, same inputs).
            let f = if lit_is_shaded_lobes && one_texel {
                g
            } else {
                specular(brdf, &window.sample_taps(&taps), h) as f64
            };
            se += f - g;
            se2 += (f - g) * (f - g);
            sg2 += g * g;
        }
    }
    (se, se2, sg2)
}

/// The distant level of a chain whose levels arrive as bands of rows, finest level first
/// within each band ([`crate::fit::streamed`]), computed without the whole chain in memory:
/// the same sums in the same order as [`distant_level`], so the same bits, for chains whose
/// sizes are powers of two (where row `y`'s reads touch rows `y` and `y + 1` alone).
///
/// Each level keeps its first row (the last row's reads wrap to it) and its latest row, whose
/// sums wait for the row after it; per light/view pair, the level-0 band is shaded and box
/// filtered up the band's levels by the caller ([`DistantStream::shade`]).
pub struct DistantStream {
    brdf: Brdf,
    pairs: Vec<([f32; 3], [f32; 3])>,
    levels: Vec<LevelStream>,
}

/// One level of a [`DistantStream`].
struct LevelStream {
    width: u32,
    height: u32,
    /// Rows received so far.
    rows: u32,
    /// Per pair: `(Σe, Σe², ΣG²)` of the rows done, in row order.
    sums: Vec<(f64, f64, f64)>,
    /// Row 0.
    first: Option<Row>,
    /// The latest row, waiting for the next.
    latest: Option<Row>,
}

/// One row of a level in a [`DistantStream`]: its lobes, and its lit values per pair.
type Row = (Vec<[f32; 5]>, Vec<Vec<[f32; 1]>>);

impl DistantStream {
    /// A stream for a `width0 × height0` chain of model `brdf`.
    pub fn new(brdf: Brdf, width0: u32, height0: u32) -> Self {
        let pairs = direction_pairs();
        let levels = (0..crate::chain::level_count(width0, height0))
            .map(|l| LevelStream {
                width: crate::chain::level_size(width0, l),
                height: crate::chain::level_size(height0, l),
                rows: 0,
                sums: vec![(0.0, 0.0, 0.0); pairs.len()],
                first: None,
                latest: None,
            })
            .collect();
        DistantStream {
            brdf,
            pairs,
            levels,
        }
    }

    /// Number of light/view pairs (the lit values [`feed`](Self::feed) takes per pair).
    pub fn pair_count(&self) -> usize {
        self.pairs.len()
    }

    /// Level-0 texels (as [`crate::mip::lobe_chain`] stores them) shaded for every pair: the
    /// lit level 0 that [`distant_level`] box-filters, per pair (as [`Level`] texels).
    pub fn shade(&self, texels: &[[f32; 5]]) -> Vec<Vec<[f32; 1]>> {
        self.pairs
            .iter()
            .map(|(l, v)| {
                let h = normalize(add(*l, *v));
                texels
                    .par_iter()
                    .map(|t| [specular(self.brdf, t, h)])
                    .collect()
            })
            .collect()
    }

    /// The next rows of `level`: its lobes (as [`crate::mip::lobe_chain`] stores them), and
    /// per pair its lit values (the level-0 shading box-filtered to this level, the same rows).
    /// Rows come in order.
    ///
    /// # Panics
    /// If the rows are not whole rows of the level, or run past its last row.
    pub fn feed(&mut self, level: u32, lobes: &[[f32; 5]], lit: &[Level<1>]) {
        let brdf = self.brdf;
        let pairs = &self.pairs;
        let s = &mut self.levels[level as usize];
        let w = s.width as usize;
        assert_eq!(lobes.len() % w, 0, "whole rows");
        assert_eq!(lit.len(), pairs.len(), "lit values per pair");
        assert!(
            lit.iter().all(|l| l.texels.len() == lobes.len()),
            "lit values of the same rows"
        );
        let new_rows = (lobes.len() / w) as u32;
        assert!(s.rows + new_rows <= s.height, "rows past the level's last");
        if new_rows == 0 {
            return;
        }
        if s.rows == 0 {
            s.first = Some((
                lobes[..w].to_vec(),
                lit.iter().map(|l| l.texels[..w].to_vec()).collect(),
            ));
        }
        // The window: the waiting row, then the new rows; every row but the last is done.
        let (start, window_lobes, window_lit) = match s.latest.take() {
            Some((row, row_lit)) => {
                let mut wl = row;
                wl.extend_from_slice(lobes);
                let lits: Vec<Vec<[f32; 1]>> = row_lit
                    .into_iter()
                    .zip(lit)
                    .map(|(mut r, l)| {
                        r.extend_from_slice(&l.texels);
                        r
                    })
                    .collect();
                (s.rows - 1, wl, lits)
            }
            None => (
                s.rows,
                lobes.to_vec(),
                lit.iter().map(|l| l.texels.clone()).collect(),
            ),
        };
        let end = s.rows + new_rows;
        let height = s.height as i64;
        let last = (end - 1 - start) as usize;
        let latest = (
            window_lobes[last * w..].to_vec(),
            window_lit.iter().map(|l| l[last * w..].to_vec()).collect(),
        );
        Self::rows_done(
            brdf,
            pairs,
            s,
            level,
            start..end - 1,
            (window_lobes, window_lit),
            |ty| (ty.rem_euclid(height) as u32 - start) as usize,
        );
        s.latest = Some(latest);
        s.rows = end;
    }

    /// Adds the sums of level rows `done` of level `level` to `s`, read from `window` (the
    /// lobes and the lit values per pair of the rows `row_of` maps to).
    fn rows_done(
        brdf: Brdf,
        pairs: &[([f32; 3], [f32; 3])],
        s: &mut LevelStream,
        level: u32,
        done: std::ops::Range<u32>,
        (window_lobes, window_lit): Row,
        row_of: impl Fn(i64) -> usize + Sync,
    ) {
        let (w, hgt) = (s.width, s.height);
        let rows = (window_lobes.len() / w as usize) as u32;
        let window = Level {
            width: w,
            height: rows,
            texels: window_lobes,
        };
        for (p, ((l, v), texels)) in pairs.iter().zip(window_lit).enumerate() {
            let h = normalize(add(*l, *v));
            let lit = Level {
                width: w,
                height: rows,
                texels,
            };
            let sums: Vec<(f64, f64, f64)> = done
                .clone()
                .into_par_iter()
                .map(|y| {
                    row_error(
                        brdf,
                        &window,
                        &lit,
                        (w, hgt),
                        y,
                        row_of(y as i64),
                        h,
                        level == 0,
                        &row_of,
                    )
                })
                .collect();
            for r in sums {
                let a = &mut s.sums[p];
                *a = (a.0 + r.0, a.1 + r.1, a.2 + r.2);
            }
        }
    }

    /// The distant level for `tolerance`, once every row of every level has been fed.
    ///
    /// # Panics
    /// If a level is missing rows.
    pub fn finish(mut self, tolerance: f64) -> DistantLevel {
        let brdf = self.brdf;
        let n_levels = self.levels.len();
        for (level, s) in self.levels.iter_mut().enumerate() {
            assert_eq!(s.rows, s.height, "level {level} has every row");
            // The last row reads the first: the window is the two.
            let (mut wl, mut wlit) = s.latest.take().expect("a level has rows");
            let (fl, flit) = s.first.take().expect("a level has rows");
            wl.extend_from_slice(&fl);
            for (r, f) in wlit.iter_mut().zip(flit) {
                r.extend_from_slice(&f);
            }
            let last = s.height - 1;
            let height = s.height;
            Self::rows_done(
                brdf,
                &self.pairs,
                s,
                level as u32,
                last..last + 1,
                (wl, wlit),
                |ty| {
                    if ty.rem_euclid(height as i64) as u32 == last {
                        0
                    } else {
                        1
                    }
                },
            );
        }
        let mut num = vec![0.0f64; n_levels];
        let mut den = vec![0.0f64; n_levels];
        for p in 0..self.pairs.len() {
            for (level, s) in self.levels.iter().enumerate() {
                let (se, se2, sg2) = s.sums[p];
                let (n, d) = error_of_sums(se, se2, sg2, s.width, s.height);
                num[level] += n;
                den[level] += d;
            }
        }
        of_sums(&num, &den, tolerance)
    }
}

/// `a_L` of every level from its summed numerators and denominators, and `D` (module docs).
fn of_sums(num: &[f64], den: &[f64], tolerance: f64) -> DistantLevel {
    let levels = num.len();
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
