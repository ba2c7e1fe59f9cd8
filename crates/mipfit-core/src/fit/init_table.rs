//! The patent's initial-guess table: precise fits on 5% of a level, keyed by the mean power and
//! the two eigenvalues of the eq. 6 covariance, looked up by nearest key for the other 95%.
//!
//! Based on: US 7,973,799 B2, eq. 6 and the paragraph after it ("a three entry table is
//! generated using a precise fit on five percent of the texture ... the nearest entry in the
//! table is used as the initial guess").
//!
//! Keys are made dimensionless so that one table serves texels of any orientation and scale:
//! `(ln p̄, ln(1 + sqrt(λ₁ p̄)), ln(1 + sqrt(λ₂ p̄)))` — the footprint's spread along its two
//! principal axes in units of the lobe width `1/sqrt(p̄)`. Answers are stored relative to the
//! texel too: `ln(p_fit/p̄)` and the fitted normal's offset from the mean normal along the
//! principal axes in units of `sqrt(λ)` (sign made positive along the major axis; footprints
//! are symmetric under that flip to the accuracy of the key).
//!
//! The lookup is a uniform grid over key space, searched ring by ring (written by hand: the
//! table has a few thousand 3-D points per level and must break ties deterministically).

use super::texel::LobeParams;
use crate::footprint::FootprintStats;
use crate::lobe::normalize;
use std::collections::HashMap;

const CELL: f64 = 0.25;

/// Whether texel `index` of a level is among the ≈5% used for precise fits (a fixed hash, so
/// the choice is spread over the image and independent of thread count).
pub fn is_sample(index: usize, fraction: f64) -> bool {
    let h = (index as u64 ^ 0x5851_F42D_4C95_7F2D).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    ((h >> 40) as f64) < fraction * (1u64 << 24) as f64
}

/// The texel-relative frame of a footprint: mean normal and principal axes.
#[derive(Clone, Copy, Debug)]
pub struct FootprintFrame {
    pub n_mean: [f64; 3],
    pub p_mean: f64,
    pub axes: [[f64; 3]; 2],
    pub spread: [f64; 2],
}

impl FootprintFrame {
    pub fn new(s: &FootprintStats) -> Self {
        let n = normalize(s.n_mean);
        let (l1, l2) = s.covariance_eigenvalues();
        let cxx = s.nxx - s.n_mean[0] * s.n_mean[0];
        let cyy = s.nyy - s.n_mean[1] * s.n_mean[1];
        let cxy = s.nxy - s.n_mean[0] * s.n_mean[1];
        let v = if cxy.abs() > 1e-15 {
            [l1 - cyy, cxy]
        } else if cxx >= cyy {
            [1.0, 0.0]
        } else {
            [0.0, 1.0]
        };
        // Lift (x, y) directions into the tangent plane of the mean normal.
        let lift = |d: [f64; 2]| {
            let t = [d[0], d[1], 0.0];
            let k = t[0] * n[0] + t[1] * n[1];
            normalize([t[0] - k * n[0], t[1] - k * n[1], -k * n[2]])
        };
        let a1 = lift(v);
        let a2 = normalize([
            n[1] * a1[2] - n[2] * a1[1],
            n[2] * a1[0] - n[0] * a1[2],
            n[0] * a1[1] - n[1] * a1[0],
        ]);
        FootprintFrame {
            n_mean: n,
            p_mean: s.p_mean.max(crate::lobe::MIN_POWER),
            axes: [a1, a2],
            spread: [l1.sqrt(), l2.sqrt()],
        }
    }

    fn key(&self) -> [f64; 3] {
        let w = self.p_mean.sqrt();
        [
            self.p_mean.ln(),
            (1.0 + self.spread[0] * w).ln(),
            (1.0 + self.spread[1] * w).ln(),
        ]
    }
}

/// A table answer, relative to its footprint (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Answer {
    pub log_power_ratio: f64,
    pub offset: [f64; 2],
}

impl Answer {
    /// Expresses a fitted lobe relative to its footprint.
    pub fn of_fit(frame: &FootprintFrame, fit: LobeParams) -> Self {
        let d = [
            fit.n[0] - frame.n_mean[0],
            fit.n[1] - frame.n_mean[1],
            fit.n[2] - frame.n_mean[2],
        ];
        let mut o = [0.0; 2];
        for i in 0..2 {
            let a = frame.axes[i];
            o[i] = (d[0] * a[0] + d[1] * a[1] + d[2] * a[2]) / frame.spread[i].max(1e-9);
        }
        if o[0] < 0.0 {
            o = [-o[0], -o[1]];
        }
        Answer {
            log_power_ratio: (fit.p.max(crate::lobe::MIN_POWER) / frame.p_mean).ln(),
            offset: o,
        }
    }

    /// The start this answer gives for another footprint.
    pub fn apply(&self, frame: &FootprintFrame) -> LobeParams {
        let mut n = frame.n_mean;
        for i in 0..2 {
            let s = self.offset[i] * frame.spread[i];
            for (c, a) in n.iter_mut().zip(frame.axes[i]) {
                *c += s * a;
            }
        }
        LobeParams {
            n: normalize(n),
            p: (frame.p_mean * self.log_power_ratio.exp())
                .clamp(crate::lobe::MIN_POWER, crate::lobe::MAX_POWER),
        }
    }
}

/// Nearest-key lookup table of answers.
#[derive(Clone, Debug)]
pub struct InitTable {
    keys: Vec<[f64; 3]>,
    answers: Vec<Answer>,
    cells: HashMap<[i32; 3], Vec<u32>>,
    /// Side of the grid cells: [`CELL`], or smaller so that a large table keeps about one
    /// entry per occupied cell (keys of real maps crowd into a small region of key space; a
    /// fixed cell made lookups quadratic in the table's size).
    cell: f64,
}

impl Default for InitTable {
    fn default() -> Self {
        InitTable {
            keys: Vec::new(),
            answers: Vec::new(),
            cells: HashMap::new(),
            cell: CELL,
        }
    }
}

fn cell_of(k: &[f64; 3], cell: f64) -> [i32; 3] {
    [
        (k[0] / cell).floor() as i32,
        (k[1] / cell).floor() as i32,
        (k[2] / cell).floor() as i32,
    ]
}

impl InitTable {
    /// Number of entries.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// True when the table has no entries.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// Builds a table from its entries (ties are broken by entry order).
    pub fn from_entries(entries: &[(FootprintFrame, Answer)]) -> Self {
        let keys: Vec<[f64; 3]> = entries.iter().map(|(f, _)| f.key()).collect();
        let answers = entries.iter().map(|e| e.1).collect();
        // Cell side from the keys' extent: about one entry per cell of the occupied box.
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for k in &keys {
            for i in 0..3 {
                lo[i] = lo[i].min(k[i]);
                hi[i] = hi[i].max(k[i]);
            }
        }
        let spans: Vec<f64> = (0..3)
            .map(|i| hi[i] - lo[i])
            .filter(|s| *s > 1e-9)
            .collect();
        let cell = if keys.len() > 64 && !spans.is_empty() {
            let vol: f64 = spans.iter().product();
            (vol / keys.len() as f64)
                .powf(1.0 / spans.len() as f64)
                .clamp(1e-6, CELL)
        } else {
            CELL
        };
        let mut cells: HashMap<[i32; 3], Vec<u32>> = HashMap::new();
        for (i, k) in keys.iter().enumerate() {
            cells.entry(cell_of(k, cell)).or_default().push(i as u32);
        }
        InitTable {
            keys,
            answers,
            cells,
            cell,
        }
    }

    /// The answer of the nearest key, or `None` for an empty table.
    pub fn nearest(&self, frame: &FootprintFrame) -> Option<Answer> {
        if self.keys.is_empty() {
            return None;
        }
        let k = frame.key();
        let cell = self.cell;
        let c = cell_of(&k, cell);
        let mut best: Option<(f64, u32)> = None;
        for ring in 0i32.. {
            // Every point outside rings < `ring` is at least (ring − 1)·cell away.
            if let Some((d, _)) = best {
                if ((ring - 1).max(0) as f64 * cell).powi(2) > d {
                    break;
                }
            }
            if ring > 24 {
                break;
            }
            for dx in -ring..=ring {
                for dy in -ring..=ring {
                    for dz in -ring..=ring {
                        if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                            continue;
                        }
                        if let Some(list) = self.cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                            for &i in list {
                                let q = &self.keys[i as usize];
                                let d = (q[0] - k[0]).powi(2)
                                    + (q[1] - k[1]).powi(2)
                                    + (q[2] - k[2]).powi(2);
                                if best.is_none_or(|(bd, bi)| d < bd || (d == bd && i < bi)) {
                                    best = Some((d, i));
                                }
                            }
                        }
                    }
                }
            }
        }
        match best {
            Some((_, i)) => Some(self.answers[i as usize]),
            None => {
                // Farther than 24 rings: linear scan.
                let i = (0..self.keys.len())
                    .min_by(|&a, &b| {
                        let da: f64 = (0..3).map(|j| (self.keys[a][j] - k[j]).powi(2)).sum();
                        let db: f64 = (0..3).map(|j| (self.keys[b][j] - k[j]).powi(2)).sum();
                        da.total_cmp(&db)
                    })
                    .unwrap_or(0);
                Some(self.answers[i])
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_fraction_is_about_five_percent() {
        let n = (0..100_000).filter(|&i| is_sample(i, 0.05)).count();
        assert!((4500..5500).contains(&n), "{n}");
    }

    #[test]
    fn answer_round_trips_through_its_own_frame() {
        let s = FootprintStats {
            n_mean: [0.1, 0.05, 0.95],
            p_mean: 50.0,
            k_mean: 1.0,
            nxx: 0.1 * 0.1 + 0.02,
            nyy: 0.05 * 0.05 + 0.005,
            nxy: 0.1 * 0.05 + 0.001,
            ..Default::default()
        };
        let f = FootprintFrame::new(&s);
        let fit = LobeParams {
            n: normalize([0.2, 0.08, 0.95]),
            p: 20.0,
        };
        let a = Answer::of_fit(&f, fit);
        let back = a.apply(&f);
        assert!((back.p - 20.0).abs() < 1e-9);
        // The sign flip may mirror the offset; the angle to the mean normal is preserved.
        let ang =
            |n: [f64; 3]| (n[0] * f.n_mean[0] + n[1] * f.n_mean[1] + n[2] * f.n_mean[2]).acos();
        assert!(
            (ang(back.n) - ang(fit.n)).abs() < 0.02,
            "{} vs {}",
            ang(back.n),
            ang(fit.n)
        );
    }

    #[test]
    fn large_crowded_tables_find_the_exact_nearest() {
        // Thousands of keys in a small region (as on real maps): the grid lookup agrees with a
        // linear scan.
        let frame = |p: f64, a: f64, b: f64| {
            FootprintFrame::new(&FootprintStats {
                n_mean: [0.0, 0.0, 1.0],
                p_mean: p,
                nxx: a,
                nyy: b,
                ..Default::default()
            })
        };
        let mut entries = Vec::new();
        for i in 0..3000 {
            let x = (i as f64 * 0.618_034).fract();
            let y = (i as f64 * 0.414_214).fract();
            entries.push((
                frame(64.0, 1e-4 + 1e-3 * x, 1e-4 + 1e-3 * x * y),
                Answer {
                    log_power_ratio: i as f64,
                    offset: [0.0; 2],
                },
            ));
        }
        let t = InitTable::from_entries(&entries);
        for q in 0..50 {
            let f = frame(64.0, 1e-4 + 1e-3 * ((q as f64 * 0.37).fract()), 2e-4);
            let k = f.key();
            let best = (0..entries.len())
                .min_by(|&a, &b| {
                    let ka = entries[a].0.key();
                    let kb = entries[b].0.key();
                    let da: f64 = (0..3).map(|j| (ka[j] - k[j]).powi(2)).sum();
                    let db: f64 = (0..3).map(|j| (kb[j] - k[j]).powi(2)).sum();
                    da.total_cmp(&db)
                })
                .unwrap();
            assert_eq!(t.nearest(&f).unwrap().log_power_ratio, best as f64);
        }
    }

    #[test]
    fn nearest_finds_the_closest_key() {
        let frame = |p: f64, v: f64| {
            FootprintFrame::new(&FootprintStats {
                n_mean: [0.0, 0.0, 1.0],
                p_mean: p,
                nxx: v,
                nyy: v * 0.5,
                ..Default::default()
            })
        };
        let entries: Vec<_> = [10.0, 100.0, 1000.0]
            .iter()
            .enumerate()
            .map(|(i, p)| {
                (
                    frame(*p, 0.01),
                    Answer {
                        log_power_ratio: i as f64,
                        offset: [0.0; 2],
                    },
                )
            })
            .collect();
        let t = InitTable::from_entries(&entries);
        assert_eq!(t.nearest(&frame(120.0, 0.01)).unwrap().log_power_ratio, 1.0);
        assert_eq!(
            t.nearest(&frame(5000.0, 0.01)).unwrap().log_power_ratio,
            2.0
        );
    }
}
