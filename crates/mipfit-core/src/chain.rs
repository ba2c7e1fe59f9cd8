//! Level sizes, footprints and the parameter chain that every part of mipfit reads.
//!
//! Based on: SPEC §3 (level sizes round down, footprints are exact level-0 rectangles with
//! fractional coverage) and SPEC §5 (the chain: level 0 = decoded input, rgb = unit normal,
//! a = power).

use crate::lobe::Lobe;

/// A 2-D grid of lobes: one MIP level, or the decoded input (level 0). Row-major, texel (0, 0) is
/// the first row of the image file (top-left).
#[derive(Clone, Debug, PartialEq)]
pub struct LobeMap {
    pub width: u32,
    pub height: u32,
    pub lobes: Vec<Lobe>,
}

impl LobeMap {
    /// A map filled with one lobe.
    pub fn filled(width: u32, height: u32, lobe: Lobe) -> Self {
        LobeMap {
            width,
            height,
            lobes: vec![lobe; width as usize * height as usize],
        }
    }

    /// The lobe at column `x`, row `y`.
    ///
    /// # Panics
    /// If `(x, y)` is outside the map.
    pub fn get(&self, x: u32, y: u32) -> Lobe {
        assert!(x < self.width && y < self.height);
        self.lobes[y as usize * self.width as usize + x as usize]
    }

    /// Number of texels.
    pub fn len(&self) -> usize {
        self.lobes.len()
    }

    /// True for a map without texels.
    pub fn is_empty(&self) -> bool {
        self.lobes.is_empty()
    }

    /// True when every lobe has the same `k` (then `k` is stored once, as metadata).
    pub fn uniform_k(&self) -> Option<f32> {
        let k0 = self.lobes.first()?.k;
        self.lobes.iter().all(|l| l.k == k0).then_some(k0)
    }
}

/// How the chain was made: written into the KTX2 key/value data.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChainInfo {
    /// The lobe model of every level (KTX2 `mipfit.brdf`, absent for Blinn-Phong: chains written
    /// before the key existed are Blinn-Phong).
    pub brdf: crate::model::Brdf,
    /// Method name: `fit`, `linear`, `toksvig`, `vmf`, `clean`.
    pub method: String,
    /// Error integral the fit minimized: `eq4` or `eq3` (baselines record `none`).
    pub error_integral: String,
    /// Input convention, e.g. `normal-y=up`: how the source file was decoded.
    pub input_convention: String,
    /// Free-form description of the power source, e.g. `power=64` or `roughness-map=r.png`.
    pub power_source: String,
    /// Further facts about the chain as `(name, value)`, written as the KTX2 keys
    /// `mipfit.<name>` (sorted with the others) and read back from any `mipfit.*` key not
    /// listed above — e.g. the distant level the CLI computes at fit time
    /// (`distantLevel`, `distantTolerance`, `aliasing`).
    pub extra: Vec<(String, String)>,
}

/// A full MIP chain of lobe parameters. `levels[0]` is the decoded input.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamChain {
    pub levels: Vec<LobeMap>,
    pub info: ChainInfo,
    /// The anisotropy of every level (`--lobe aniso`, [`crate::aniso`]; the companion file
    /// `NAME.aniso.ktx2`), or `None` for isotropic lobes.
    pub aniso: Option<Vec<crate::aniso::AnisoMap>>,
}

/// Size of MIP level `level` along one axis of length `size0`: `max(1, floor(size0 / 2^level))`.
pub fn level_size(size0: u32, level: u32) -> u32 {
    if level >= 32 {
        1
    } else {
        (size0 >> level).max(1)
    }
}

/// Number of levels in a full chain for a `width × height` image: `floor(log2(max(w, h))) + 1`.
///
/// # Panics
/// If the image is empty.
pub fn level_count(width: u32, height: u32) -> u32 {
    let m = width.max(height);
    assert!(m > 0, "empty image has no MIP chain");
    32 - m.leading_zeros()
}

/// Overlap weights between the cells of a fine and a coarse subdivision of one axis of length
/// `size0` (in level-0 texels). Fine cell `i` covers `[i·size0/n_fine, (i+1)·size0/n_fine)`,
/// coarse cell `x` covers `[x·size0/n_coarse, (x+1)·size0/n_coarse)` (SPEC §3).
///
/// Returns, for every coarse cell, the fine cells it overlaps with weights that sum to 1
/// (overlap length divided by the coarse cell's length). With `n_fine = size0` these are the
/// exact level-0 coverage weights; for power-of-two sizes each coarse cell gets two fine cells
/// of weight ½.
pub fn axis_weights(size0: u32, n_fine: u32, n_coarse: u32) -> Vec<Vec<(u32, f64)>> {
    let s = size0 as f64;
    let fine = s / n_fine as f64;
    let coarse = s / n_coarse as f64;
    (0..n_coarse)
        .map(|x| {
            let a = x as f64 * coarse;
            let b = (x + 1) as f64 * coarse;
            let i0 = ((a / fine).floor() as u32).min(n_fine - 1);
            let i1 = (((b / fine).ceil() as u32).max(i0 + 1)).min(n_fine);
            let mut out = Vec::with_capacity((i1 - i0) as usize);
            for i in i0..i1 {
                let lo = (i as f64 * fine).max(a);
                let hi = ((i + 1) as f64 * fine).min(b);
                if hi > lo {
                    out.push((i, (hi - lo) / coarse));
                }
            }
            // Renormalize away rounding so that weights sum to exactly 1 in f64.
            let sum: f64 = out.iter().map(|w| w.1).sum();
            for w in &mut out {
                w.1 /= sum;
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_sizes_round_down() {
        assert_eq!(level_count(1024, 512), 11);
        assert_eq!(level_count(745, 745), 10);
        assert_eq!(level_count(1, 1), 1);
        assert_eq!(level_size(745, 1), 372);
        assert_eq!(level_size(745, 9), 1);
        assert_eq!(level_size(512, 10), 1);
    }

    #[test]
    fn power_of_two_weights_are_pairs() {
        let w = axis_weights(8, 8, 4);
        assert_eq!(w[1], vec![(2, 0.5), (3, 0.5)]);
    }

    #[test]
    fn npot_weights_cover_exactly() {
        let w = axis_weights(745, 745, 372);
        // Total level-0 coverage of every level-0 texel sums to n_coarse/n_fine.
        let mut cover = vec![0.0; 745];
        for cell in &w {
            for &(i, wt) in cell {
                cover[i as usize] += wt * 745.0 / 372.0;
            }
        }
        for c in cover {
            assert!((c - 1.0).abs() < 1e-9);
        }
    }
}
