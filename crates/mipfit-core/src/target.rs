//! The target lobe of a coarse texel, `T(H) = Σ a_i f_i(H) / Σ a_i`, as a compact mixture.
//!
//! Based on: SPEC §3 (the target is linear in the footprint); the moment-matching merge of
//! directional lobes used for vMF mixtures (Han et al. 2007, "Frequency domain normal map
//! filtering", §5), written for Blinn-Phong lobes: a lobe `(N·H)^p` normalized over the
//! hemisphere about `N` has mean resultant length `r(p) = (p+1)/(p+2)`, so two lobes merge into
//! the one with the same energy and the same energy-weighted mean direction vector, whose power
//! is `p = (2R − 1)/(1 − R)`.
//!
//! Representation and its error bound: a texel's target keeps every distinct lobe of its
//! footprint while there are at most [`components_for_level`] of them (exact: level 1 of any
//! chain, level 2 of levels under 2¹⁴ texels, and every level of maps with few distinct lobes
//! such as stripes). Beyond that the
//! components are clustered (farthest-point seeds in a width-relative metric, then nearest-seed
//! assignment) and each cluster is merged by moment matching, which preserves the target's
//! energy and its first directional moment exactly and changes its shape only within a cluster
//! (components closer than the cluster radius, in units of lobe width). The remaining shape
//! error is not bounded a priori; `mipfit eval` measures every chain against the exact level-0
//! target with an independent estimator, and the quality table in `docs/quality.md` records it.
//!
//! Levels are built from the level below when the subdivisions nest and from level 0 otherwise
//! (see [`crate::footprint::LevelPlan`]), so the target at each level is the coverage-weighted
//! mixture of exactly the level-0 lobes under the footprint, up to the merges.

use crate::chain::LobeMap;
use crate::footprint::LevelPlan;
use crate::model::LobeModel;
use rayon::prelude::*;

/// Components kept per texel on mid-sized levels. 16 keeps level 2 exact there and costs at most 17 pair
/// integrals per error evaluation.
pub const MAX_COMPONENTS: usize = 16;
/// Most components kept per texel on small levels (see [`components_for_level`]).
pub const MAX_COMPONENTS_SMALL_LEVELS: usize = 256;

/// Components kept per texel on a level of `texels` texels: [`MAX_COMPONENTS`], raised towards
/// [`MAX_COMPONENTS_SMALL_LEVELS`] while `texels × K²` stays under 2²⁰ (the cost of a level
/// grows with `K²`: `∫T²` has `K²/2` pair integrals), so that coarse levels (large, varied
/// footprints) keep more of their shape at a bounded cost per level.
pub fn components_for_level(texels: usize) -> usize {
    if texels >= LARGE_LEVEL_TEXELS {
        return MAX_COMPONENTS_LARGE_LEVELS;
    }
    let k = ((1u64 << 20) as f64 / texels.max(1) as f64).sqrt() as usize;
    k.clamp(MAX_COMPONENTS, MAX_COMPONENTS_SMALL_LEVELS)
}

/// Levels of at least this many texels keep [`MAX_COMPONENTS_LARGE_LEVELS`] components: there
/// the cost of `∫T²` (`K²/2` pair integrals per texel) dominated the whole fit.
pub const LARGE_LEVEL_TEXELS: usize = 1 << 14;
/// Components kept per texel on large levels.
pub const MAX_COMPONENTS_LARGE_LEVELS: usize = 8;

/// One component of a target mixture: `c · max(0, n·H)^p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comp {
    pub n: [f64; 3],
    pub p: f64,
    pub c: f64,
}

impl Comp {
    /// Energy `∫ c g(n·H; p) dω` over the hemisphere about `n` under model `M`
    /// ([`LobeModel::energy`]; Blinn-Phong: `2π c / (p + 1)`).
    pub fn energy<M: LobeModel>(&self) -> f64 {
        M::energy(self.c, self.p)
    }
}

/// Merges components: the merged component keeps the cluster's energy and the direction of
/// its energy-weighted mean vector ([`LobeModel::resultant`]); its sharpness is
/// [`LobeModel::merged_sharpness`] (Blinn-Phong: the moment match, whose mean resultant length
/// is that of the cluster; GGX: the vMF convolution rule). Identical components merge exactly
/// into themselves.
pub fn merge<M: LobeModel>(comps: &[Comp]) -> Comp {
    if comps.len() == 1 {
        return comps[0];
    }
    if comps.iter().all(|c| c.n == comps[0].n && c.p == comps[0].p) {
        let c = comps.iter().map(|c| c.c).sum();
        return Comp { c, ..comps[0] };
    }
    let mut e_sum = 0.0;
    let mut m = [0.0; 3];
    for c in comps {
        let e = c.energy::<M>();
        let r = M::resultant(c.p);
        e_sum += e;
        for i in 0..3 {
            m[i] += e * r * c.n[i];
        }
    }
    if e_sum <= 0.0 {
        return Comp { c: 0.0, ..comps[0] };
    }
    for v in &mut m {
        *v /= e_sum;
    }
    let len = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
    let n = if len > 0.0 {
        [m[0] / len, m[1] / len, m[2] / len]
    } else {
        comps[0].n
    };
    let p = M::merged_sharpness(comps, n, e_sum, len);
    Comp {
        n,
        p,
        c: M::amplitude_of_energy(e_sum, p),
    }
}

/// Distance between two components in units of their widths: the squared angle between them
/// times the harmonic power, plus the squared log-ratio of their powers.
/// (`ln p` of both sides precomputed: the clustering's inner loop.)
#[inline]
fn distance_with_logs(a: &Comp, ln_a: f64, b: &Comp, ln_b: f64) -> f64 {
    let cosang = a.n[0] * b.n[0] + a.n[1] * b.n[1] + a.n[2] * b.n[2];
    let hp = a.p * b.p / (a.p + b.p);
    let lr = ln_a - ln_b;
    // A factor e in power is as far as about one lobe width in direction: merging lobes of
    // different sharpness changes the shape the most.
    2.0 * hp * (1.0 - cosang).max(0.0) + lr * lr
}

/// Reduces `comps` to at most `max` components (see the module docs). Deterministic: ties go
/// to the lower index.
pub fn compress<M: LobeModel>(comps: &mut Vec<Comp>, max: usize) {
    // Exact duplicates first (common: quantized 8-bit normals, constant power, flat areas).
    {
        let mut index: std::collections::HashMap<[u64; 4], usize> =
            std::collections::HashMap::with_capacity(comps.len().min(4096));
        let mut out: Vec<Comp> = Vec::with_capacity(comps.len());
        for c in comps.iter() {
            let key = [
                c.n[0].to_bits(),
                c.n[1].to_bits(),
                c.n[2].to_bits(),
                c.p.to_bits(),
            ];
            match index.get(&key) {
                Some(&i) => out[i].c += c.c,
                None => {
                    index.insert(key, out.len());
                    out.push(*c);
                }
            }
        }
        *comps = out;
    }
    if comps.len() <= max {
        return;
    }
    // Power bands (a factor e^{1/2} wide, widened until there are at most max/2 of them):
    // clusters never mix lobes of very different sharpness, whose moment-matched merge would
    // replace a spike on a broad base by one medium lobe.
    let mut width = 0.5f64;
    let bands = loop {
        let mut keys: Vec<i64> = comps
            .iter()
            .map(|c| (c.p.ln() / width).floor() as i64)
            .collect();
        keys.sort_unstable();
        keys.dedup();
        if keys.len() <= (max / 2).max(1) {
            break keys;
        }
        width *= 2.0;
    };
    let band_of = |c: &Comp| {
        bands
            .binary_search(&((c.p.ln() / width).floor() as i64))
            .unwrap_or(0)
    };
    let mut members: Vec<Vec<Comp>> = vec![Vec::new(); bands.len()];
    for c in comps.iter() {
        members[band_of(c)].push(*c);
    }
    // Budget per band ∝ its energy, at least one each (largest remainder, ties to the lower band).
    let energy: Vec<f64> = members
        .iter()
        .map(|m| m.iter().map(Comp::energy::<M>).sum::<f64>().max(0.0))
        .collect();
    let total: f64 = energy.iter().sum::<f64>().max(1e-300);
    let spare = max - bands.len();
    let mut budget: Vec<usize> = energy
        .iter()
        .map(|e| 1 + (e / total * spare as f64).floor() as usize)
        .collect();
    let mut left = max - budget.iter().sum::<usize>();
    let mut order: Vec<usize> = (0..bands.len()).collect();
    order.sort_by(|&a, &b| {
        let fa = energy[a] / total * spare as f64;
        let fb = energy[b] / total * spare as f64;
        (fb - fb.floor())
            .total_cmp(&(fa - fa.floor()))
            .then(a.cmp(&b))
    });
    for &b in &order {
        if left == 0 {
            break;
        }
        budget[b] += 1;
        left -= 1;
    }
    let mut out = Vec::with_capacity(max);
    for (m, k) in members.iter().zip(budget) {
        cluster_into::<M>(m, k.min(m.len()), &mut out);
    }
    *comps = out;
}

/// Clusters `comps` into at most `k` merged components (farthest-point seeds weighted by
/// sqrt(energy), nearest-seed assignment, one Lloyd step), appending them to `out`.
fn cluster_into<M: LobeModel>(comps: &[Comp], k: usize, out: &mut Vec<Comp>) {
    if comps.len() <= k {
        out.extend_from_slice(comps);
        return;
    }
    let energy: Vec<f64> = comps
        .iter()
        .map(|c| c.energy::<M>().max(0.0).sqrt())
        .collect();
    let logs: Vec<f64> = comps.iter().map(|c| c.p.ln()).collect();
    let first = (0..comps.len()).fold(0, |best, i| if energy[i] > energy[best] { i } else { best });
    let mut seeds: Vec<Comp> = vec![comps[first]];
    let mut dmin: Vec<f64> = (0..comps.len())
        .map(|i| distance_with_logs(&comps[i], logs[i], &comps[first], logs[first]))
        .collect();
    while seeds.len() < k {
        let mut best = usize::MAX;
        let mut best_score = 0.0;
        for i in 0..comps.len() {
            let s = dmin[i] * energy[i];
            if s > best_score {
                best_score = s;
                best = i;
            }
        }
        if best == usize::MAX {
            break;
        }
        seeds.push(comps[best]);
        for i in 0..comps.len() {
            dmin[i] = dmin[i].min(distance_with_logs(
                &comps[i],
                logs[i],
                &comps[best],
                logs[best],
            ));
        }
    }
    let assign = |seeds: &[Comp]| -> Vec<Vec<Comp>> {
        let seed_logs: Vec<f64> = seeds.iter().map(|s| s.p.ln()).collect();
        let mut groups: Vec<Vec<Comp>> = vec![Vec::new(); seeds.len()];
        for (c, &lc) in comps.iter().zip(&logs) {
            let mut bi = 0;
            let mut bd = f64::INFINITY;
            for (si, s) in seeds.iter().enumerate() {
                let d = distance_with_logs(c, lc, s, seed_logs[si]);
                if d < bd {
                    bd = d;
                    bi = si;
                }
            }
            groups[bi].push(*c);
        }
        groups
    };
    let groups = assign(&seeds);
    let centroids: Vec<Comp> = groups
        .iter()
        .filter(|g| !g.is_empty())
        .map(|g| merge::<M>(g))
        .collect();
    let groups = assign(&centroids);
    out.extend(
        groups
            .iter()
            .filter(|g| !g.is_empty())
            .map(|g| merge::<M>(g)),
    );
}

/// Where a level's targets are aggregated from.
#[derive(Clone, Copy, Debug)]
pub enum Source<'a> {
    /// The level-0 lobes (one component each, `c = k p`).
    Level0(&'a LobeMap),
    /// An already built level.
    Level(&'a TargetLevel),
}

/// The component of one level-0 lobe: its amplitude `c` ([`LobeModel::amplitude`];
/// Blinn-Phong: `c = k p`).
pub fn comp_of_lobe<M: LobeModel>(l: &crate::lobe::Lobe) -> Comp {
    Comp {
        n: [l.n[0] as f64, l.n[1] as f64, l.n[2] as f64],
        p: l.p as f64,
        c: M::amplitude(1.0, l.k as f64, l.p as f64),
    }
}

/// The targets of every texel of one level, stored compactly in `f32` (offsets into one
/// array) so that level 1 of a 4096² map fits in a few hundred MB.
#[derive(Clone, Debug, Default)]
pub struct TargetLevel {
    pub width: u32,
    pub height: u32,
    offsets: Vec<u32>,
    comps: Vec<[f32; 5]>,
}

fn pack(c: &Comp) -> [f32; 5] {
    [
        c.n[0] as f32,
        c.n[1] as f32,
        c.n[2] as f32,
        c.p as f32,
        c.c as f32,
    ]
}

fn unpack(v: &[f32; 5]) -> Comp {
    Comp {
        n: [v[0] as f64, v[1] as f64, v[2] as f64],
        p: v[3] as f64,
        c: v[4] as f64,
    }
}

impl TargetLevel {
    /// The target of texel `i` (row-major), appended to `out`.
    pub fn get_into(&self, i: usize, out: &mut Vec<Comp>) {
        let r = self.offsets[i] as usize..self.offsets[i + 1] as usize;
        out.extend(self.comps[r].iter().map(unpack));
    }

    /// The target of texel `i` (row-major).
    pub fn get(&self, i: usize) -> Vec<Comp> {
        let mut v = Vec::new();
        self.get_into(i, &mut v);
        v
    }

    /// Number of texels.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when the level has no texels.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The targets of bands of rows, in order, as one level of `width × height` texels.
    ///
    /// # Panics
    /// If the parts do not hold `width × height` texels.
    pub fn concat(parts: Vec<TargetLevel>, width: u32, height: u32) -> Self {
        let mut offsets = vec![0u32];
        let mut comps = Vec::with_capacity(parts.iter().map(|p| p.comps.len()).sum());
        for part in parts {
            let base = comps.len() as u32;
            offsets.extend(part.offsets[1..].iter().map(|o| base + o));
            comps.extend_from_slice(&part.comps);
        }
        assert_eq!(
            offsets.len() - 1,
            width as usize * height as usize,
            "whole rows"
        );
        TargetLevel {
            width,
            height,
            offsets,
            comps,
        }
    }

    /// Builds the level described by `plan` from `source` (the level named by
    /// `plan.source_level`).
    pub fn build<M: LobeModel>(plan: &LevelPlan, source: Source<'_>) -> Self {
        // One buffer per row, not per texel: level 1 of a 4096² map has 4 M texels.
        let w = plan.dst_w as usize;
        let rows: Vec<(Vec<u32>, Vec<[f32; 5]>)> = (0..plan.dst_h as usize)
            .into_par_iter()
            .map(|y| {
                let mut counts = Vec::with_capacity(w);
                let mut comps = Vec::with_capacity(w * 4);
                for x in 0..w {
                    let v = Self::gather::<M>(plan, source, y * w + x);
                    counts.push(v.len() as u32);
                    comps.extend(v.iter().map(pack));
                }
                (counts, comps)
            })
            .collect();
        let total: usize = rows.iter().map(|r| r.1.len()).sum();
        let mut offsets = Vec::with_capacity(plan.len() + 1);
        let mut comps = Vec::with_capacity(total);
        offsets.push(0u32);
        for (counts, row) in rows {
            let mut at = comps.len() as u32;
            for c in counts {
                at += c;
                offsets.push(at);
            }
            comps.extend_from_slice(&row);
        }
        TargetLevel {
            width: plan.dst_w,
            height: plan.dst_h,
            offsets,
            comps,
        }
    }

    /// The compressed target of destination texel `i` of `plan`, in `f64`.
    pub fn gather<M: LobeModel>(plan: &LevelPlan, source: Source<'_>, i: usize) -> Vec<Comp> {
        let mut v = Vec::new();
        let mut tmp = Vec::new();
        plan.for_each_source(i, |j, w| match source {
            Source::Level0(map) => {
                let c = comp_of_lobe::<M>(&map.lobes[j]);
                v.push(Comp { c: c.c * w, ..c });
            }
            Source::Level(level) => {
                tmp.clear();
                level.get_into(j, &mut tmp);
                v.extend(tmp.iter().map(|c| Comp { c: c.c * w, ..*c }));
            }
        });
        compress::<M>(&mut v, components_for_level(plan.level_texels()));
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::BlinnPhong;

    fn comp(n: [f64; 3], p: f64) -> Comp {
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        Comp {
            n: [n[0] / l, n[1] / l, n[2] / l],
            p,
            c: p,
        }
    }

    #[test]
    fn merging_identical_lobes_is_exact() {
        let a = comp([0.2, 0.1, 1.0], 40.0);
        let m = merge::<BlinnPhong>(&[a, a, a]);
        assert_eq!(m.n, a.n);
        assert_eq!(m.p, a.p);
        assert!((m.c - 3.0 * a.c).abs() < 1e-12);
    }

    #[test]
    fn merge_preserves_energy_and_broadens() {
        let a = comp([0.1, 0.0, 1.0], 100.0);
        let b = comp([-0.1, 0.0, 1.0], 100.0);
        let m = merge::<BlinnPhong>(&[a, b]);
        let e = Comp::energy::<BlinnPhong>;
        assert!((e(&m) - e(&a) - e(&b)).abs() < 1e-9 * e(&m));
        assert!(m.p < 100.0 && m.p > 10.0, "{}", m.p);
        assert!(m.n[0].abs() < 1e-12);
    }

    #[test]
    fn compress_keeps_distinct_clusters() {
        // Two tight clusters of 20 lobes each reduce to few components near each cluster.
        let mut v = Vec::new();
        for i in 0..20 {
            let e = i as f64 * 1e-4;
            v.push(comp([0.5 + e, 0.0, 1.0], 500.0));
            v.push(comp([-0.5 - e, 0.0, 1.0], 500.0));
        }
        let e0: f64 = v.iter().map(Comp::energy::<BlinnPhong>).sum();
        compress::<BlinnPhong>(&mut v, 4);
        assert!(v.len() <= 4);
        let e1: f64 = v.iter().map(Comp::energy::<BlinnPhong>).sum();
        assert!((e0 - e1).abs() < 1e-9 * e0);
        assert!(v.iter().any(|c| c.n[0] > 0.4) && v.iter().any(|c| c.n[0] < -0.4));
    }
}
