//! MIP chains of float texels: levels, the exact box filter that builds coarser levels, and
//! bilinear reads with `REPEAT` addressing. The renderers' textures (lobe chains, the lit
//! texture of texture-space lighting) and the distant-level analysis ([`crate::distant`]) are
//! built on them; the screen pass's sampler (LOD, trilinear, anisotropic) is in
//! `mipfit-render`'s `texture` module.
//!
//! Based on: SPEC §3 (level sizes round down; coarse texels cover exact fractional
//! footprints, [`crate::chain::axis_weights`]); the OpenGL/Vulkan conventions for texel centres
//! (`(i + ½) / size`) and `REPEAT` addressing.

use crate::chain::{axis_weights, level_count, level_size, ParamChain};
use rayon::prelude::*;

/// One level: `width × height` texels of `C` floats, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Level<const C: usize> {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; C]>,
}

impl<const C: usize> Level<C> {
    /// A level filled with `value`.
    pub fn filled(width: u32, height: u32, value: [f32; C]) -> Self {
        Level {
            width,
            height,
            texels: vec![value; width as usize * height as usize],
        }
    }

    /// The texel at integer coordinates, wrapped (`REPEAT`).
    #[inline]
    pub fn fetch(&self, x: i64, y: i64) -> [f32; C] {
        // In range, the wrap is the identity: skip the two divisions of `rem_euclid`.
        let wrap = |v: i64, n: u32| {
            if (0..n as i64).contains(&v) {
                v as usize
            } else {
                v.rem_euclid(n as i64) as usize
            }
        };
        let (xi, yi) = (wrap(x, self.width), wrap(y, self.height));
        self.texels[yi * self.width as usize + xi]
    }

    /// The four texels and weights bilinear filtering reads at `uv`: `((x, y), weight)`.
    #[inline]
    pub fn bilinear_taps(&self, uv: [f32; 2]) -> [((i64, i64), f32); 4] {
        let x = uv[0] as f64 * self.width as f64 - 0.5;
        let y = uv[1] as f64 * self.height as f64 - 0.5;
        let (x0, y0) = (floor(x), floor(y));
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        [
            ((x0, y0), (1.0 - fx) * (1.0 - fy)),
            ((x0 + 1, y0), fx * (1.0 - fy)),
            ((x0, y0 + 1), (1.0 - fx) * fy),
            ((x0 + 1, y0 + 1), fx * fy),
        ]
    }

    /// Point sampling (`NEAREST`) at `uv`.
    #[inline]
    pub fn sample_nearest(&self, uv: [f32; 2]) -> [f32; C] {
        let x = (uv[0] as f64 * self.width as f64).floor() as i64;
        let y = (uv[1] as f64 * self.height as f64).floor() as i64;
        self.fetch(x, y)
    }

    /// Bilinear filtering (`LINEAR`) at `uv`.
    #[inline]
    pub fn sample_bilinear(&self, uv: [f32; 2]) -> [f32; C] {
        self.sample_taps(&self.bilinear_taps(uv))
    }

    /// The weighted sum of `taps` ([`Level::bilinear_taps`] of this level's size): a bilinear
    /// read whose taps serve several levels of one size.
    #[inline]
    pub fn sample_taps(&self, taps: &[((i64, i64), f32); 4]) -> [f32; C] {
        let mut out = [0.0f32; C];
        for &((x, y), w) in taps {
            if w != 0.0 {
                add_scaled(&mut out, &self.fetch(x, y), w);
            }
        }
        out
    }
}

/// `v.floor()`, exactly, without the library call that `f64::floor` is on the baseline x86-64
/// target (no SSE4.1 `roundsd`): the truncation, less one below a negative non-integer. The
/// renderers' and the distant level's bilinear reads take two per sample.
#[inline]
pub fn floor(v: f64) -> f64 {
    if v.abs() < 4_503_599_627_370_496.0 {
        // |v| < 2⁵²: the truncation is exact and fits an i64.
        let t = v as i64 as f64;
        if t > v {
            t - 1.0
        } else {
            // `floor(−0) = −0`.
            t.copysign(v)
        }
    } else {
        // Integers already, or not finite.
        v.floor()
    }
}

/// `acc += w · t`, component by component (the weighted sums of every filter here).
#[inline]
pub fn add_scaled<const C: usize>(acc: &mut [f32; C], t: &[f32; C], w: f32) {
    for c in 0..C {
        acc[c] += w * t[c];
    }
}

/// A MIP chain whose first stored level is level `base` of a texture of level-0 size
/// `width0 × height0` (the lit texture of texture-space lighting starts at level `m`).
#[derive(Clone, Debug, PartialEq)]
pub struct MipChain<const C: usize> {
    pub width0: u32,
    pub height0: u32,
    pub base: u32,
    pub levels: Vec<Level<C>>,
}

/// Lobe texels as the renderers sample them: `[nx, ny, nz, k, p]`.
pub type LobeChain = MipChain<5>;

impl<const C: usize> MipChain<C> {
    /// Absolute index of the coarsest stored level.
    pub fn last_level(&self) -> u32 {
        self.base + self.levels.len() as u32 - 1
    }

    /// The stored level with absolute index `level` (clamped to the stored range).
    pub fn level(&self, level: u32) -> &Level<C> {
        let i = level.clamp(self.base, self.last_level()) - self.base;
        &self.levels[i as usize]
    }

    /// Builds levels `base + 1 …` from `base_level` with a box filter that weights fine texels
    /// by their exact coverage of each coarse texel (SPEC §3; a 2×2 mean for power-of-two
    /// sizes). Level sizes follow `level_size` of the level-0 size.
    pub fn box_filtered(width0: u32, height0: u32, base: u32, base_level: Level<C>) -> Self {
        let count = level_count(width0, height0);
        let mut levels = vec![base_level];
        for l in base + 1..count {
            let fine = levels.last().expect("at least the base level");
            let (w, h) = (level_size(width0, l), level_size(height0, l));
            levels.push(box_filter(fine, width0, height0, w, h));
        }
        MipChain {
            width0,
            height0,
            base,
            levels,
        }
    }
}

/// The weights of [`axis_weights`] when every coarse texel has exactly two fine ones.
fn two_taps(weights: &[Vec<(u32, f64)>]) -> Option<Vec<[(usize, f64); 2]>> {
    weights
        .iter()
        .map(|w| match w[..] {
            [(a, wa), (b, wb)] => Some([(a as usize, wa), (b as usize, wb)]),
            _ => None,
        })
        .collect()
}

/// One coarse level from a fine one: exact fractional box filter (rows in parallel).
pub(crate) fn box_filter<const C: usize>(
    fine: &Level<C>,
    width0: u32,
    height0: u32,
    w: u32,
    h: u32,
) -> Level<C> {
    box_filter_with(fine, width0, height0, w, h, true)
}

/// [`box_filter`], with the two-tap path where it applies (`unrolled`) or the general one
/// everywhere (for the test that they agree).
fn box_filter_with<const C: usize>(
    fine: &Level<C>,
    width0: u32,
    height0: u32,
    w: u32,
    h: u32,
    unrolled: bool,
) -> Level<C> {
    let wx = axis_weights(width0, fine.width, w);
    let wy = axis_weights(height0, fine.height, h);
    let mut texels = vec![[0.0f32; C]; w as usize * h as usize];
    let taps = (two_taps(&wx), two_taps(&wy));
    if let (true, Some(tx), Some(ty)) = (unrolled, taps.0, taps.1) {
        // The nesting halvings of a chain (every texel of a power-of-two chain): the loop
        // below with its two-by-two taps unrolled, the same products summed in the same order
        // (so the same bits), without the per-texel walk over nested weight lists, which was a
        // tenth of a Blinn-Phong fit (the distant level filters every light/view pair's values).
        let fw = fine.width as usize;
        texels
            .par_chunks_mut(w as usize)
            .zip(ty.par_iter())
            .for_each(|(row, &[(y0, wy0), (y1, wy1)])| {
                let r0 = &fine.texels[y0 * fw..(y0 + 1) * fw];
                let r1 = &fine.texels[y1 * fw..(y1 + 1) * fw];
                for (out, &[(x0, wx0), (x1, wx1)]) in row.iter_mut().zip(&tx) {
                    for c in 0..C {
                        let mut acc = 0.0f64;
                        acc += wy0 * wx0 * r0[x0][c] as f64;
                        acc += wy0 * wx1 * r0[x1][c] as f64;
                        acc += wy1 * wx0 * r1[x0][c] as f64;
                        acc += wy1 * wx1 * r1[x1][c] as f64;
                        out[c] = acc as f32;
                    }
                }
            });
        return Level {
            width: w,
            height: h,
            texels,
        };
    }
    texels
        .par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, out) in row.iter_mut().enumerate() {
                let mut acc = [0.0f64; C];
                for &(fy, wyv) in &wy[y] {
                    for &(fx, wxv) in &wx[x] {
                        let t = fine.texels[fy as usize * fine.width as usize + fx as usize];
                        for c in 0..C {
                            acc[c] += wyv * wxv * t[c] as f64;
                        }
                    }
                }
                for c in 0..C {
                    out[c] = acc[c] as f32;
                }
            }
        });
    Level {
        width: w,
        height: h,
        texels,
    }
}

/// The lobe chain of a parameter chain, as `[nx, ny, nz, k, v]` texels, `v` the lobe model's
/// texture value of the shape ([`crate::Brdf::texture_value`]; Blinn-Phong: the power).
/// A lobe as a [`LobeChain`] texel: `(n, k, texture value of p)` under `brdf`.
#[inline]
pub fn lobe_texel(brdf: crate::model::Brdf, l: &crate::lobe::Lobe) -> [f32; 5] {
    [l.n[0], l.n[1], l.n[2], l.k, brdf.texture_value(l.p)]
}

pub fn lobe_chain(chain: &ParamChain) -> LobeChain {
    let brdf = chain.info.brdf;
    let levels = chain
        .levels
        .iter()
        .map(|m| Level {
            width: m.width,
            height: m.height,
            texels: m.lobes.iter().map(|l| lobe_texel(brdf, l)).collect(),
        })
        .collect();
    MipChain {
        width0: chain.levels[0].width,
        height0: chain.levels[0].height,
        base: 0,
        levels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unrolled two-tap path of [`box_filter`] gives the general path's bits, on a
    /// halving (where it applies) and on an odd size (where it does not).
    #[test]
    fn the_two_tap_box_filter_is_the_general_one() {
        for (w0, h0, fw, fh, w, h) in [(32, 16, 32, 16, 16, 8), (12, 10, 6, 5, 3, 2)] {
            let texels: Vec<[f32; 2]> = (0..fw * fh)
                .map(|i| {
                    let x = i as f32;
                    [(x * 0.37).sin() * 5.0 + 5.0, (x * 1.7).cos() - 0.25]
                })
                .collect();
            let fine = Level {
                width: fw,
                height: fh,
                texels,
            };
            let a = box_filter_with(&fine, w0, h0, w, h, true);
            let b = box_filter_with(&fine, w0, h0, w, h, false);
            let bits = |l: &Level<2>| -> Vec<u32> {
                l.texels.iter().flatten().map(|v| v.to_bits()).collect()
            };
            assert_eq!(bits(&a), bits(&b), "{fw}x{fh} -> {w}x{h}");
        }
    }

    /// [`floor`] is `f64::floor` bit for bit, at integers, halves, tiny and huge values and
    /// non-finite ones.
    #[test]
    fn floor_is_the_library_floor() {
        let mut cases = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.0 - f64::EPSILON,
            -1.0 + f64::EPSILON,
            1e-300,
            -1e-300,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Texel coordinates as the bilinear reads make them.
        for i in -2000..2000 {
            cases.push(i as f64 * 0.37 - 0.5);
            cases.push((i as f32 / 1024.0) as f64 * 1024.0 - 0.5);
        }
        for v in cases {
            assert_eq!(floor(v).to_bits(), v.floor().to_bits(), "floor({v:e})");
        }
        assert!(floor(f64::NAN).is_nan());
    }

    /// `fetch` wraps (`REPEAT`) outside the level and reads in place inside it.
    #[test]
    fn fetch_wraps_outside_and_reads_inside() {
        let level = Level::<1> {
            width: 3,
            height: 2,
            texels: (0..6).map(|i| [i as f32]).collect(),
        };
        assert_eq!(level.fetch(1, 1), [4.0]);
        assert_eq!(level.fetch(-1, 0), [2.0]);
        assert_eq!(level.fetch(3, -1), [3.0]);
        assert_eq!(level.fetch(7, 5), [4.0]);
    }
}
