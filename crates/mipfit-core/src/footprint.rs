//! Footprints of coarse texels and the exact moments of the level-0 lobes under them.
//!
//! Based on: SPEC §3 (footprints, coverage weights); US 7,973,799 B2 eq. 6 (the covariance of
//! the footprint normals' x and y components); Toksvig 2005 and Olano & Baker 2010 for the
//! moments the baselines read.
//!
//! Every quantity here is linear in the footprint, so a coarse level can be built from the level
//! below it whenever the two subdivisions nest exactly (each fine texel lies inside one coarse
//! texel: the fine size is twice the coarse size, or both are 1). Where they do not (an odd size
//! on the way down a non-power-of-two chain), the level is built from level 0 with the exact
//! fractional coverage weights instead, so the result is always exact.

use crate::chain::{axis_weights, level_size, LobeMap};
use rayon::prelude::*;

/// Which level a coarse level is aggregated from, and with which weights.
#[derive(Clone, Debug)]
pub struct LevelPlan {
    /// The level the sources are read from (the level below, or 0).
    pub source_level: u32,
    pub src_w: u32,
    pub src_h: u32,
    pub dst_w: u32,
    pub dst_h: u32,
    wx: Vec<Vec<(u32, f64)>>,
    wy: Vec<Vec<(u32, f64)>>,
    /// Texels of the whole level (the plan of a band of rows covers part of it): what the
    /// target's component budget is sized by ([`crate::target::components_for_level`]).
    level_texels: usize,
}

fn nests(fine: u32, coarse: u32) -> bool {
    fine == 2 * coarse || (fine == 1 && coarse == 1)
}

impl LevelPlan {
    /// The plan for level `level ≥ 1` of a `w0 × h0` chain.
    pub fn new(w0: u32, h0: u32, level: u32) -> Self {
        assert!(level >= 1);
        let (dst_w, dst_h) = (level_size(w0, level), level_size(h0, level));
        let (fw, fh) = (level_size(w0, level - 1), level_size(h0, level - 1));
        let source_level = if nests(fw, dst_w) && nests(fh, dst_h) {
            level - 1
        } else {
            0
        };
        let (src_w, src_h) = (level_size(w0, source_level), level_size(h0, source_level));
        LevelPlan {
            source_level,
            src_w,
            src_h,
            dst_w,
            dst_h,
            wx: axis_weights(w0, src_w, dst_w),
            wy: axis_weights(h0, src_h, dst_h),
            level_texels: dst_w as usize * dst_h as usize,
        }
    }

    /// The plan for level `level ≥ 1` of a band of `band_h` rows of a `w0 × h0` chain
    /// ([`crate::fit::streamed`]): the band's own plan (`w0 × band_h`), whose footprints are
    /// the whole chain's where both nest (power-of-two sizes, `band_h` dividing `h0`), with the
    /// whole level's texel count for the component budget.
    pub fn for_band(w0: u32, h0: u32, band_h: u32, level: u32) -> Self {
        LevelPlan {
            level_texels: level_size(w0, level) as usize * level_size(h0, level) as usize,
            ..LevelPlan::new(w0, band_h, level)
        }
    }

    /// Texels of the whole level this plan is part of (its own [`len`](Self::len) unless it is
    /// a band's plan, [`LevelPlan::for_band`]).
    pub fn level_texels(&self) -> usize {
        self.level_texels
    }

    /// Number of destination texels.
    pub fn len(&self) -> usize {
        self.dst_w as usize * self.dst_h as usize
    }

    /// True when the level has no texels (never, for a valid chain).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Calls `visit(source_index, weight)` for every source texel under destination texel `i`
    /// (row-major); the weights sum to 1.
    #[inline]
    pub fn for_each_source(&self, i: usize, mut visit: impl FnMut(usize, f64)) {
        let x = i % self.dst_w as usize;
        let y = i / self.dst_w as usize;
        for &(sy, wy) in &self.wy[y] {
            for &(sx, wx) in &self.wx[x] {
                visit(sy as usize * self.src_w as usize + sx as usize, wx * wy);
            }
        }
    }

    /// Maps every destination texel through `f(i)`, in parallel, in row-major order.
    pub fn map<T: Send>(&self, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
        (0..self.len()).into_par_iter().map(f).collect()
    }
}

/// Coverage-weighted moments of the level-0 lobes under one texel's footprint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootprintStats {
    /// Mean of the unit normals (its length `r ≤ 1` measures their spread).
    pub n_mean: [f64; 3],
    /// Mean specular power `p̄`.
    pub p_mean: f64,
    /// Mean specular scale `k̄`.
    pub k_mean: f64,
    /// Mean of `N_x²`, `N_y²`, `N_x N_y` (for the eq. 6 covariance).
    pub nxx: f64,
    pub nyy: f64,
    pub nxy: f64,
    /// Mean slope `b = (−N_x/N_z, −N_y/N_z)` and its second moments (CLEAN / LEAN).
    pub b: [f64; 2],
    pub bxx: f64,
    pub byy: f64,
    pub bxy: f64,
    /// Mean of `1/p` (the per-texel slope variance of a Blinn-Phong lobe, Olano & Baker 2010).
    pub inv_p_mean: f64,
    /// Mean perceptual roughness `ρ̄` of the lobes, `ρ = (2/(p + 2))^{1/4}` (SPEC §7; what
    /// engines filter linearly; the GGX baselines read it).
    pub rho_mean: f64,
}

impl FootprintStats {
    /// The moments of a single level-0 lobe.
    pub fn of_lobe(l: &crate::lobe::Lobe) -> Self {
        let n = [l.n[0] as f64, l.n[1] as f64, l.n[2] as f64];
        let nz = n[2].max(1e-4);
        let b = [-n[0] / nz, -n[1] / nz];
        let p = l.p as f64;
        FootprintStats {
            n_mean: n,
            p_mean: p,
            k_mean: l.k as f64,
            nxx: n[0] * n[0],
            nyy: n[1] * n[1],
            nxy: n[0] * n[1],
            b,
            bxx: b[0] * b[0],
            byy: b[1] * b[1],
            bxy: b[0] * b[1],
            inv_p_mean: 1.0 / p.max(crate::lobe::MIN_POWER),
            rho_mean: crate::lobe::roughness_from_power(p),
        }
    }

    /// Adds `w ×` another footprint's moments (moments are linear in the footprint).
    pub fn add_scaled(&mut self, o: &FootprintStats, w: f64) {
        for i in 0..3 {
            self.n_mean[i] += w * o.n_mean[i];
        }
        self.p_mean += w * o.p_mean;
        self.k_mean += w * o.k_mean;
        self.nxx += w * o.nxx;
        self.nyy += w * o.nyy;
        self.nxy += w * o.nxy;
        self.b[0] += w * o.b[0];
        self.b[1] += w * o.b[1];
        self.bxx += w * o.bxx;
        self.byy += w * o.byy;
        self.bxy += w * o.bxy;
        self.inv_p_mean += w * o.inv_p_mean;
        self.rho_mean += w * o.rho_mean;
    }

    /// Length of the mean normal, `r = |mean N_i|`.
    pub fn r(&self) -> f64 {
        let n = self.n_mean;
        (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
    }

    /// Eigenvalues `λ1 ≥ λ2 ≥ 0` of the eq. 6 covariance of `(N_x, N_y)`.
    pub fn covariance_eigenvalues(&self) -> (f64, f64) {
        let cxx = (self.nxx - self.n_mean[0] * self.n_mean[0]).max(0.0);
        let cyy = (self.nyy - self.n_mean[1] * self.n_mean[1]).max(0.0);
        let cxy = self.nxy - self.n_mean[0] * self.n_mean[1];
        let tr = cxx + cyy;
        let det = cxx * cyy - cxy * cxy;
        let disc = (tr * tr * 0.25 - det).max(0.0).sqrt();
        let l1 = tr * 0.5 + disc;
        let l2 = (tr * 0.5 - disc).max(0.0);
        (l1, l2)
    }
}

/// Footprint moments of level `plan.dst` from its source: the level-0 lobes themselves when
/// `plan.source_level == 0`, else `prev` (the moments of the level below).
///
/// # Panics
/// If `plan.source_level > 0` and `prev` is `None`.
pub fn level_stats(
    level0: &LobeMap,
    plan: &LevelPlan,
    prev: Option<&[FootprintStats]>,
) -> Vec<FootprintStats> {
    plan.map(|i| {
        let mut s = FootprintStats::default();
        if plan.source_level == 0 {
            plan.for_each_source(i, |j, w| {
                s.add_scaled(&FootprintStats::of_lobe(&level0.lobes[j]), w)
            });
        } else {
            let prev = prev.expect("level_stats: moments of the level below are needed");
            plan.for_each_source(i, |j, w| s.add_scaled(&prev[j], w));
        }
        s
    })
}

/// Footprint moments of every level (index 0 = the lobes themselves). Convenience for small
/// maps and tests; the fitter keeps only two levels in memory.
pub fn chain_stats(level0: &LobeMap) -> Vec<Vec<FootprintStats>> {
    let (w0, h0) = (level0.width, level0.height);
    let n_levels = crate::chain::level_count(w0, h0);
    let mut out: Vec<Vec<FootprintStats>> = Vec::with_capacity(n_levels as usize);
    out.push(level0.lobes.iter().map(FootprintStats::of_lobe).collect());
    for level in 1..n_levels {
        let plan = LevelPlan::new(w0, h0, level);
        let next = level_stats(level0, &plan, Some(&out[level as usize - 1]));
        out.push(next);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lobe::Lobe;

    fn map(w: u32, h: u32) -> LobeMap {
        let lobes = (0..w * h)
            .map(|i| {
                let x = (i % w) as f32 / w as f32 - 0.5;
                let y = (i / w) as f32 / h as f32 - 0.5;
                let l = (x * x + y * y + 1.0).sqrt();
                Lobe {
                    n: [x / l, y / l, 1.0 / l],
                    k: 1.0,
                    p: 10.0 + i as f32,
                }
            })
            .collect();
        LobeMap {
            width: w,
            height: h,
            lobes,
        }
    }

    #[test]
    fn hierarchical_equals_direct_from_level0() {
        for (w, h) in [(16, 8), (7, 5), (745 / 16, 9)] {
            let m = map(w, h);
            let stats = chain_stats(&m);
            let l0: Vec<FootprintStats> = m.lobes.iter().map(FootprintStats::of_lobe).collect();
            for level in 1..stats.len() as u32 {
                // Direct: aggregate level 0 with exact coverage weights.
                let wx = axis_weights(w, w, level_size(w, level));
                let wy = axis_weights(h, h, level_size(h, level));
                for (i, s) in stats[level as usize].iter().enumerate() {
                    let (x, y) = (
                        i % level_size(w, level) as usize,
                        i / level_size(w, level) as usize,
                    );
                    let mut d = FootprintStats::default();
                    for &(sy, a) in &wy[y] {
                        for &(sx, b) in &wx[x] {
                            d.add_scaled(&l0[(sy * w + sx) as usize], a * b);
                        }
                    }
                    assert!(
                        (d.p_mean - s.p_mean).abs() < 1e-9 * d.p_mean,
                        "{w}x{h} level {level}"
                    );
                    assert!((d.n_mean[0] - s.n_mean[0]).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn covariance_of_two_normals() {
        let a = Lobe {
            n: [0.6, 0.0, 0.8],
            k: 1.0,
            p: 8.0,
        };
        let b = Lobe {
            n: [-0.6, 0.0, 0.8],
            k: 1.0,
            p: 8.0,
        };
        let mut s = FootprintStats::default();
        s.add_scaled(&FootprintStats::of_lobe(&a), 0.5);
        s.add_scaled(&FootprintStats::of_lobe(&b), 0.5);
        let (l1, l2) = s.covariance_eigenvalues();
        // Inputs are f32: compare at f32 precision.
        assert!((l1 - 0.36).abs() < 1e-6 && l2.abs() < 1e-9);
        assert!((s.r() - 0.8).abs() < 1e-6);
    }
}
