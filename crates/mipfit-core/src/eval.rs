//! The analyzer: error of any chain against the level-0 truth, by an estimator independent of
//! the one the fitter minimizes (SPEC §6).
//!
//! Based on: SPEC §3 (eq. 3, eq. 4), §6; multiple importance sampling with the balance
//! heuristic (Veach & Guibas 1995), here with deterministic low-discrepancy points (the R2
//! sequence, Roberts 2018) instead of random ones.
//!
//! Independence from the fitter: (1) the target is rebuilt from the level-0 lobes of the
//! footprint with exact coverage weights, not from the fitter's compressed mixture; identical
//! lobes are merged exactly, and where a footprint holds more than [`EvalOptions::max_lobes`]
//! distinct lobes, lobes are binned in cells of side `β/√p` in `(N_x, N_y)` (a fraction `β` of
//! each lobe's own width) and 0.1 in `ln p`, with `β` from 0.05 up until the budget is met (a
//! shape change of order `β²/8` of a lobe); the `β` reached is reported as `binning`. (2) The directions are
//! importance samples of the target's squared lobes, of each scored lobe, and of the uniform
//! hemisphere, mapped from an R2 sequence rotated per texel: none coincides with the fitter's
//! Gauss–Laguerre nodes, and there are hundreds per texel instead of tens per pair.
//!
//! Levels with many texels are scored on a deterministic, evenly spread subset
//! ([`EvalOptions::max_texels`]).

use crate::aniso::{Aniso, AnisoMap};
use crate::chain::{axis_weights, level_size, LobeMap};
use crate::error::light_view::eq3_weight;
use crate::error::quadrature::sample_cosine_power;
use crate::error::ErrorIntegral;
use crate::lobe::{dot, widen, Lobe};
use crate::model::{Brdf, LobeModel};
use rayon::prelude::*;
use std::collections::HashMap;

/// Options of [`evaluate_chains`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalOptions {
    /// The lobe model of the chains (default Blinn-Phong).
    pub brdf: Brdf,
    pub integral: ErrorIntegral,
    /// Most texels scored per level (evenly spread); default 48.
    pub max_texels: usize,
    /// Most distinct target lobes per texel before binning; default 4096 (binning then stays
    /// below β ≈ 0.3 on the real maps; at β ≈ 3 the estimate is meaningless).
    pub max_lobes: usize,
    /// Samples of the target's lobes, of the uniform hemisphere, and of each scored lobe.
    pub target_samples: usize,
    pub uniform_samples: usize,
    pub lobe_samples: usize,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            brdf: Brdf::BlinnPhong,
            integral: ErrorIntegral::Eq4,
            max_texels: 48,
            max_lobes: 4096,
            target_samples: 384,
            uniform_samples: 128,
            lobe_samples: 128,
        }
    }
}

/// Scores of several chains at one level.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelScore {
    pub level: u32,
    pub width: u32,
    pub height: u32,
    pub texels_scored: usize,
    /// Per chain: mean over the scored texels of the error `e`.
    pub mean_error: Vec<f64>,
    /// Per chain: mean of `e / ∫T²`.
    pub mean_relative_error: Vec<f64>,
    /// Per chain: largest `e / ∫T²`.
    pub max_relative_error: Vec<f64>,
    /// Largest `δ·sqrt(p)` of the binning (0 where every footprint was exact).
    pub binning: f64,
}

#[derive(Clone, Copy, Debug)]
struct TLobe {
    n: [f64; 3],
    p: f64,
    c: f64,
}

/// The exact level-0 target under texel `(x, y)` of `level`, with identical lobes merged and,
/// beyond `max_lobes` distinct ones, binned (returns the `δ√p` used, 0 if none).
fn exact_target<M: LobeModel>(
    level0: &LobeMap,
    level: u32,
    x: u32,
    y: u32,
    max_lobes: usize,
) -> (Vec<TLobe>, f64) {
    let (w0, h0) = (level0.width, level0.height);
    let wx = &axis_weights(w0, w0, level_size(w0, level))[x as usize];
    let wy = &axis_weights(h0, h0, level_size(h0, level))[y as usize];
    let mut exact: HashMap<(u32, u32, u32, u32), (TLobe, f64)> = HashMap::new();
    let mut order: Vec<(u32, u32, u32, u32)> = Vec::new();
    for &(sy, ay) in wy {
        for &(sx, ax) in wx {
            let l = level0.lobes[(sy * w0 + sx) as usize];
            let key = (
                l.n[0].to_bits(),
                l.n[1].to_bits(),
                l.n[2].to_bits(),
                l.p.to_bits(),
            );
            let w = ax * ay;
            let e = exact.entry(key).or_insert_with(|| {
                order.push(key);
                (
                    TLobe {
                        n: widen(l.n),
                        p: l.p as f64,
                        c: 0.0,
                    },
                    0.0,
                )
            });
            e.0.c += M::amplitude(w, l.k as f64, l.p as f64);
            e.1 += w;
        }
    }
    let lobes: Vec<TLobe> = order.iter().map(|k| exact[k].0).collect();
    if lobes.len() <= max_lobes {
        return (lobes, 0.0);
    }
    // Binning, finest first: cells of side β/√p in (N_x, N_y) — a fixed fraction β of each
    // lobe's own width, so sharp and broad lobes are binned alike — and 0.1 in ln p.
    let mut beta = 0.05;
    loop {
        let mut bins: HashMap<(i64, i64, i64), TLobe> = HashMap::new();
        let mut border: Vec<(i64, i64, i64)> = Vec::new();
        for l in &lobes {
            let lp = (l.p.max(1e-3).ln() / 0.1).floor();
            // Bin width from the band's lower power, the same for all its members.
            let cell = beta / (lp * 0.1).exp().max(1.0).sqrt();
            let key = (
                (l.n[0] / cell).floor() as i64,
                (l.n[1] / cell).floor() as i64,
                lp as i64,
            );
            let b = bins.entry(key).or_insert_with(|| {
                border.push(key);
                TLobe {
                    n: [0.0; 3],
                    p: 0.0,
                    c: 0.0,
                }
            });
            // Energy-weighted mean direction and power.
            for i in 0..3 {
                b.n[i] += l.c * l.n[i];
            }
            b.p += l.c * l.p;
            b.c += l.c;
        }
        if bins.len() <= max_lobes || beta > 4.0 {
            let out = border
                .iter()
                .map(|k| {
                    let b = bins[k];
                    let len = (b.n[0] * b.n[0] + b.n[1] * b.n[1] + b.n[2] * b.n[2]).sqrt();
                    TLobe {
                        n: [b.n[0] / len, b.n[1] / len, b.n[2] / len],
                        p: b.p / b.c,
                        c: b.c,
                    }
                })
                .collect();
            return (out, beta);
        }
        beta *= 1.25;
    }
}

/// R2 low-discrepancy point `i` in `[0,1)²`, rotated by `shift`.
fn r2(i: usize, shift: [f64; 2]) -> [f64; 2] {
    const G: f64 = 1.324_717_957_244_746;
    let a = [1.0 / G, 1.0 / (G * G)];
    [
        (shift[0] + a[0] * (i as f64 + 1.0)).fract(),
        (shift[1] + a[1] * (i as f64 + 1.0)).fract(),
    ]
}

use crate::random::hash01;

/// An anisotropic candidate's tangent `t`, bitangent `b`, `α_t` and `α_b`.
type AnisoFrame = ([f64; 3], [f64; 3], f64, f64);

/// Errors of `lobes[j]` (one candidate per chain) against `target`, by MIS.
/// Returns `(e_j, ∫T²)`.
fn score_texel<M: LobeModel>(
    target: &[TLobe],
    lobes: &[Lobe],
    aniso: &[Option<Aniso>],
    opts: &EvalOptions,
    seed: u64,
) -> (Vec<f64>, f64) {
    // Anisotropic candidates (GGX): `k D(H; n, t, α_t, α_b)` with `α_b` the lobe's own; they
    // are importance-sampled as their isotropic `α_b` lobe (any density is a valid technique
    // of the balance heuristic; the target's and the uniform samples cover the long axis).
    let frames: Vec<Option<AnisoFrame>> = lobes
        .iter()
        .zip(aniso)
        .map(|(l, a)| {
            let a = a.filter(|a| a.s > 0.0)?;
            let n = widen(l.n);
            let t = crate::aniso::tangent_of_direction(n, [a.d[0] as f64, a.d[1] as f64])?;
            let b = [
                n[1] * t[2] - n[2] * t[1],
                n[2] * t[0] - n[0] * t[2],
                n[0] * t[1] - n[1] * t[0],
            ];
            let ab = crate::model::ggx::alpha_of_sharpness(l.p as f64);
            Some((t, b, crate::aniso::alpha_t(ab, a.s as f64), ab))
        })
        .collect();
    let shift = [hash01(seed), hash01(seed ^ 0xABCD)];
    let energies: Vec<f64> = target.iter().map(|t| M::squared_weight(t.c, t.p)).collect();
    let total: f64 = energies.iter().sum();
    let mut cdf = Vec::with_capacity(target.len());
    let mut acc = 0.0;
    for e in &energies {
        acc += e / total;
        cdf.push(acc);
    }
    let sel: Vec<f64> = energies.iter().map(|e| e / total).collect();
    let (n_t, n_u, n_l) = (opts.target_samples, opts.uniform_samples, opts.lobe_samples);
    let mut dirs: Vec<[f64; 3]> = Vec::with_capacity(n_t + n_u + n_l * lobes.len());
    for i in 0..n_t {
        // Stratified component choice, then a point in its squared lobe.
        let xi = ((i as f64 + 0.5) / n_t as f64 + shift[0]).fract();
        let j = cdf.partition_point(|&c| c < xi).min(target.len() - 1);
        let u = r2(i, shift);
        dirs.push(M::sample_squared(target[j].n, target[j].p, u));
    }
    for i in 0..n_u {
        let u = r2(i + 7919, shift);
        dirs.push(sample_cosine_power([0.0, 0.0, 1.0], 0.0, u));
    }
    for (m, l) in lobes.iter().enumerate() {
        for i in 0..n_l {
            let u = r2(i + 104_729 * (m + 1), shift);
            dirs.push(M::sample_squared(widen(l.n), l.p as f64, u));
        }
    }
    let mut err = vec![0.0; lobes.len()];
    let mut tt = 0.0;
    for h in dirs {
        if h[2] <= 0.0 {
            continue;
        }
        let mut t = 0.0;
        let mut q_t = 0.0;
        for (k, tl) in target.iter().enumerate() {
            let v = M::kernel(dot(tl.n, h), tl.p);
            t += tl.c * v;
            q_t += M::squared_density(sel[k], tl.p, v);
        }
        let mut denom = n_t as f64 * q_t + n_u as f64 / std::f64::consts::TAU;
        let fv: Vec<f64> = lobes
            .iter()
            .zip(&frames)
            .map(|(l, fr)| {
                let ln = widen(l.n);
                denom += n_l as f64 * M::squared_pdf(ln, l.p as f64, h);
                match fr {
                    Some((t, b, at, ab)) => {
                        l.k as f64
                            * crate::model::ggx::ndf_aniso(
                                dot(*t, h),
                                dot(*b, h),
                                dot(ln, h),
                                *at,
                                *ab,
                            )
                    }
                    None => {
                        M::amplitude(1.0, l.k as f64, l.p as f64)
                            * M::kernel(dot(ln, h), l.p as f64)
                    }
                }
            })
            .collect();
        let w = match opts.integral {
            ErrorIntegral::Eq4 => 1.0,
            ErrorIntegral::Eq3 => eq3_weight(h[2]),
        } / denom;
        tt += w * t * t;
        for (e, f) in err.iter_mut().zip(&fv) {
            *e += w * (t - f) * (t - f);
        }
    }
    (err, tt)
}

/// Scores several chains of the same level-0 map, level by level (levels ≥ 1), with the lobe
/// model `opts.brdf`.
///
/// `chains[j][level]` is the `LobeMap` of chain `j` at that level; all chains must share
/// level 0's size and level count.
pub fn evaluate_chains(
    level0: &LobeMap,
    chains: &[&[LobeMap]],
    opts: &EvalOptions,
) -> Vec<LevelScore> {
    let none: Vec<Option<&[AnisoMap]>> = vec![None; chains.len()];
    crate::with_model!(opts.brdf, M => evaluate_chains_for::<M>(level0, chains, &none, opts))
}

/// [`evaluate_chains`] of chains that may have anisotropic lobes (`aniso[j]` for chain `j`,
/// [`crate::ParamChain::aniso`]): those are scored as the anisotropic GGX lobe they hold.
///
/// # Panics
/// If an anisotropic chain is scored under a model other than GGX.
pub fn evaluate_chains_aniso(
    level0: &LobeMap,
    chains: &[&[LobeMap]],
    aniso: &[Option<&[AnisoMap]>],
    opts: &EvalOptions,
) -> Vec<LevelScore> {
    assert!(
        opts.brdf == Brdf::Ggx || aniso.iter().all(|a| a.is_none()),
        "anisotropic lobes are GGX's"
    );
    crate::with_model!(opts.brdf, M => evaluate_chains_for::<M>(level0, chains, aniso, opts))
}

/// [`evaluate_chains_aniso`] for the lobe model `M`.
pub fn evaluate_chains_for<M: LobeModel>(
    level0: &LobeMap,
    chains: &[&[LobeMap]],
    aniso: &[Option<&[AnisoMap]>],
    opts: &EvalOptions,
) -> Vec<LevelScore> {
    let n_levels = chains.iter().map(|c| c.len()).min().unwrap_or(0);
    let mut out = Vec::new();
    for level in 1..n_levels as u32 {
        let (w, h) = (
            level_size(level0.width, level),
            level_size(level0.height, level),
        );
        let n = (w * h) as usize;
        let picks: Vec<usize> = if n <= opts.max_texels {
            (0..n).collect()
        } else {
            (0..opts.max_texels)
                .map(|k| ((k as f64 + 0.5) * n as f64 / opts.max_texels as f64) as usize)
                .collect()
        };
        let rows: Vec<(Vec<f64>, f64, f64)> = picks
            .par_iter()
            .map(|&i| {
                let (x, y) = ((i % w as usize) as u32, (i / w as usize) as u32);
                let (target, binning) = exact_target::<M>(level0, level, x, y, opts.max_lobes);
                let lobes: Vec<Lobe> = chains.iter().map(|c| c[level as usize].lobes[i]).collect();
                let an: Vec<Option<Aniso>> = (0..chains.len())
                    .map(|j| {
                        aniso
                            .get(j)
                            .copied()
                            .flatten()
                            .map(|a| a[level as usize].texels[i])
                    })
                    .collect();
                let (e, tt) =
                    score_texel::<M>(&target, &lobes, &an, opts, (level as u64) << 32 | i as u64);
                (e, tt, binning)
            })
            .collect();
        let m = chains.len();
        let cnt = rows.len().max(1) as f64;
        let mut mean = vec![0.0; m];
        let mut mean_rel = vec![0.0; m];
        let mut max_rel = vec![0.0f64; m];
        let mut binning: f64 = 0.0;
        for (e, tt, b) in &rows {
            binning = binning.max(*b);
            for j in 0..m {
                mean[j] += e[j] / cnt;
                let r = if *tt > 0.0 { e[j] / tt } else { 0.0 };
                mean_rel[j] += r / cnt;
                max_rel[j] = max_rel[j].max(r);
            }
        }
        out.push(LevelScore {
            level,
            width: w,
            height: h,
            texels_scored: rows.len(),
            mean_error: mean,
            mean_relative_error: mean_rel,
            max_relative_error: max_rel,
            binning,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::{QuadratureOptions, TexelProblem};
    use crate::target::Comp;

    #[test]
    fn estimator_agrees_with_the_fitters_quadrature() {
        // Two lobes and a candidate between them: the independent estimate and the fitter's
        // quadrature agree to a fraction of a percent of ∫T².
        let n1 = [0.3f64, 0.0, (1.0f64 - 0.09).sqrt()];
        let n2 = [-0.2f64, 0.1, (1.0f64 - 0.05).sqrt()];
        let target = vec![
            TLobe {
                n: n1,
                p: 80.0,
                c: 40.0,
            },
            TLobe {
                n: n2,
                p: 120.0,
                c: 60.0,
            },
        ];
        let cand = Lobe {
            n: [0.05, 0.03, (1.0f32 - 0.0034).sqrt()],
            k: 1.0,
            p: 30.0,
        };
        let opts = EvalOptions {
            target_samples: 4096,
            uniform_samples: 1024,
            lobe_samples: 2048,
            ..Default::default()
        };
        let (e, tt) = score_texel::<crate::model::BlinnPhong>(&target, &[cand], &[None], &opts, 1);
        let comps: Vec<Comp> = target
            .iter()
            .map(|t| Comp {
                n: t.n,
                p: t.p,
                c: t.c,
            })
            .collect();
        let prob = TexelProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
        let m = prob.moments(widen(cand.n), 30.0, [[0.0; 3]; 2]);
        let q = m.error(1.0);
        assert!(
            (tt / prob.target_energy() - 1.0).abs() < 0.01,
            "∫T²: {tt} vs {}",
            prob.target_energy()
        );
        assert!((e[0] - q).abs() < 0.01 * tt, "e: {} vs {q}", e[0]);
    }

    #[test]
    fn ggx_estimator_agrees_with_the_fitters_quadrature() {
        use crate::error::ggx::GgxProblem;
        use crate::model::{Ggx, LobeModel};
        let n1 = [0.3f64, 0.0, (1.0f64 - 0.09).sqrt()];
        let n2 = [-0.2f64, 0.1, (1.0f64 - 0.05).sqrt()];
        let target = vec![
            TLobe {
                n: n1,
                p: 80.0,
                c: Ggx::amplitude(0.4, 1.0, 80.0),
            },
            TLobe {
                n: n2,
                p: 12.0,
                c: Ggx::amplitude(0.6, 1.0, 12.0),
            },
        ];
        let cand = Lobe {
            n: [0.05, 0.03, (1.0f32 - 0.0034).sqrt()],
            k: 1.0,
            p: 30.0,
        };
        let opts = EvalOptions {
            brdf: Brdf::Ggx,
            target_samples: 8192,
            uniform_samples: 2048,
            lobe_samples: 4096,
            ..Default::default()
        };
        let (e, tt) = score_texel::<Ggx>(&target, &[cand], &[None], &opts, 1);
        let comps: Vec<Comp> = target
            .iter()
            .map(|t| Comp {
                n: t.n,
                p: t.p,
                c: t.c,
            })
            .collect();
        let prob = GgxProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
        let q =
            crate::error::TexelError::moments(&prob, widen(cand.n), 30.0, [[0.0; 3]; 2]).error(1.0);
        let a = crate::error::TexelError::target_energy(&prob);
        assert!((tt / a - 1.0).abs() < 0.01, "∫T²: {tt} vs {a}");
        assert!((e[0] - q).abs() < 0.01 * tt, "e: {} vs {q}", e[0]);

        // An anisotropic candidate: the estimator agrees with the fitter's stretched patch.
        let a = Aniso {
            d: [0.8, 0.6],
            s: 0.5,
        };
        let (e, tt) = score_texel::<Ggx>(&target, &[cand, cand], &[Some(a), None], &opts, 2);
        let n = widen(cand.n);
        let t = crate::aniso::tangent_of_direction(n, [0.8, 0.6]).unwrap();
        let ab = crate::model::ggx::alpha_of_sharpness(30.0);
        let q_aniso = prob.aniso_error(n, t, crate::aniso::alpha_t(ab, 0.5), ab, 1.0);
        assert!(
            (e[0] - q_aniso).abs() < 0.01 * tt,
            "anisotropic e: {} vs {q_aniso}",
            e[0]
        );
        assert!(
            (e[1] - q).abs() < 0.01 * tt,
            "the isotropic one beside it: {}",
            e[1]
        );
        assert!(
            (e[0] - e[1]).abs() > 0.05 * tt,
            "the strength matters: {} vs {}",
            e[0],
            e[1]
        );
    }
}
