//! Fitting one lobe to one texel's target: the parametrization, the candidate starts, BFGS.
//!
//! Based on: US 7,973,799 B2 FIG. 6 (steps 40–44): minimize the error integral over the lobe's
//! normal and power with BFGS, `k` held at the footprint mean (or, with `fit_k`, eliminated in
//! closed form: the error is quadratic in `k`, so `k* = B/C` and `e = A − B²/C`, a variable
//! projection that keeps BFGS in three variables).
//!
//! Variables: `θ = (u, v, ln p)` with `N = normalize(N₀ + σ (u e₁ + v e₂))`, `(e₁, e₂)` a frame
//! about the start normal `N₀` and `σ = 1/sqrt(p₀ + 1)` one lobe width, so that a unit step in
//! any variable changes the lobe by about as much; the objective is divided by `A = ∫T²` so
//! that it is dimensionless (0 for a perfect fit, 1 for the zero lobe).

use super::bfgs::{minimize, minimize_from, BfgsOptions};
use crate::error::quadrature::frame;
use crate::error::{Moments, TexelError};
use crate::lobe::{MAX_POWER, MIN_POWER};
use std::cell::RefCell;

/// How `k` is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KMode {
    /// Held at this value (the footprint mean of `k_i`, as the patent does).
    Fixed(f64),
    /// Fitted (closed form at every evaluation).
    Fit,
}

/// A lobe in `f64`, as the optimizer sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LobeParams {
    pub n: [f64; 3],
    pub p: f64,
}

/// Outcome of fitting one texel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelFit {
    pub n: [f64; 3],
    pub p: f64,
    pub k: f64,
    /// Absolute error `e` of the result (the fitter's own quadrature).
    pub error: f64,
    /// `e / A`.
    pub relative_error: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub converged: bool,
}

struct Chart {
    n0: [f64; 3],
    e1: [f64; 3],
    e2: [f64; 3],
    sigma: f64,
}

impl Chart {
    fn new(start: LobeParams) -> Self {
        let (e1, e2) = frame(start.n);
        Chart {
            n0: start.n,
            e1,
            e2,
            sigma: 1.0 / (start.p.max(MIN_POWER) + 1.0).sqrt(),
        }
    }

    /// `(N, p, ∂N/∂u, ∂N/∂v, p clamped?)` at θ.
    fn at(&self, x: &[f64; 3]) -> ([f64; 3], f64, [[f64; 3]; 2], bool) {
        let s = self.sigma;
        let m = [
            self.n0[0] + s * (x[0] * self.e1[0] + x[1] * self.e2[0]),
            self.n0[1] + s * (x[0] * self.e1[1] + x[1] * self.e2[1]),
            self.n0[2] + s * (x[0] * self.e1[2] + x[1] * self.e2[2]),
        ];
        let l = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
        let n = [m[0] / l, m[1] / l, m[2] / l];
        let proj = |e: [f64; 3]| {
            let d = n[0] * e[0] + n[1] * e[1] + n[2] * e[2];
            [
                s * (e[0] - n[0] * d) / l,
                s * (e[1] - n[1] * d) / l,
                s * (e[2] - n[2] * d) / l,
            ]
        };
        let p_raw = x[2].exp();
        let p = p_raw.clamp(MIN_POWER, MAX_POWER);
        (n, p, [proj(self.e1), proj(self.e2)], p != p_raw)
    }
}

/// The fitted `k = B/C` of every accurate evaluation of one texel, by its lobe `(N, p)`, so
/// that the answer's `k` is looked up rather than paid for with one more accurate evaluation
/// (a sixth of a polished texel's). `A`, `B` and `C` do not depend on the chart's `dn` (only
/// the gradients do), so the `k` found is the one a fresh evaluation gives, bit for bit.
#[derive(Default)]
struct KOfLobe {
    seen: RefCell<Vec<([f64; 3], f64, f64)>>,
}

impl KOfLobe {
    fn record(&self, n: [f64; 3], p: f64, k: f64) {
        self.seen.borrow_mut().push((n, p, k));
    }

    /// `k` of lobe `(n, p)`: as recorded, or from its accurate `A`, `B`, `C`.
    fn k_of<P: TexelError>(&self, problem: &P, n: [f64; 3], p: f64) -> f64 {
        let seen = self.seen.borrow();
        let same = |&&(m, q, _): &&([f64; 3], f64, f64)| {
            m.map(f64::to_bits) == n.map(f64::to_bits) && q.to_bits() == p.to_bits()
        };
        match seen.iter().rev().find(same) {
            Some(&(_, _, k)) => k,
            None => problem.value_moments(n, p).best_k(),
        }
    }
}

/// Below this relative error the default quadrature (accurate to about 10⁻⁵ of `∫T²`) cannot
/// rank lobes; the answer is then chosen with a dense one.
const NEAR_EXACT: f64 = 1e-4;

/// For a nearly homogeneous footprint: the best of `found` and `baselines` by
/// [`TexelError::direct_errors`], which stays accurate relative to errors far below what
/// the expansion used by the optimizer resolves, so that the answer is never worse than the
/// closed-form baselines where all errors are tiny. `(iterations, evaluations)` are those the
/// fit has spent so far.
fn near_exact_choice<P: TexelError>(
    problem: &P,
    seen: &KOfLobe,
    found: &[LobeParams],
    baselines: &[LobeParams],
    k: KMode,
    a: f64,
    (iterations, evaluations): (usize, usize),
) -> TexelFit {
    let cands: Vec<([f64; 3], f64, f64)> = found
        .iter()
        .chain(baselines)
        .map(|c| {
            let kk = match k {
                KMode::Fixed(v) => v,
                KMode::Fit => seen.k_of(problem, c.n, c.p),
            };
            (c.n, c.p, kk)
        })
        .collect();
    let errors = problem.direct_errors(&cands);
    let (i, e) =
        errors.iter().enumerate().fold(
            (0, f64::INFINITY),
            |b, (i, &e)| if e < b.1 { (i, e) } else { b },
        );
    let (n, p, kk) = cands[i];
    TexelFit {
        n,
        p,
        k: kk,
        error: e,
        relative_error: if a > 0.0 { e / a } else { 0.0 },
        iterations,
        evaluations: evaluations + cands.len(),
        converged: true,
    }
}

/// Fits one lobe, starting from the best of `starts`.
///
/// Two phases: the starts are ranked, and BFGS travels, on the closed-form spherical-Gaussian
/// error ([`crate::error::spherical_gaussian`]); then BFGS polishes on the accurate quadrature
/// from the better (by the accurate error) of that answer and the first `accurate_starts`
/// starts, which are the closed-form baselines in the driver's order. So the result is never
/// worse, by the accurate error, than those starts.
///
/// # Panics
/// If `starts` is empty.
pub fn fit_texel<P: TexelError>(
    problem: &P,
    starts: &[LobeParams],
    k: KMode,
    opts: &BfgsOptions,
) -> TexelFit {
    fit_texel_with(problem, starts, starts.len().min(3), k, opts)
}

/// [`fit_texel`] with the number of starts that are also scored accurately.
pub fn fit_texel_with<P: TexelError>(
    problem: &P,
    starts: &[LobeParams],
    accurate_starts: usize,
    k: KMode,
    opts: &BfgsOptions,
) -> TexelFit {
    fit_texel_impl(problem, starts, accurate_starts, k, opts, true)
}

/// Fits the sharpness alone, the normal held at `starts[0].n` (every start's normal is
/// replaced by it, duplicates dropped): the objective [`crate::fit::Objective::Sampled`]. The
/// same two phases as [`fit_texel_with`], over the one variable `ln p`. The first
/// `accurate_starts` starts are scored accurately along each side of the travelled answer,
/// nearest first, until one does worse than the best so far ([`best_start`]): so the
/// result is never worse, by the fitter's accurate error, than the travelled answer and the
/// nearest start on each side, and than every start where that error is unimodal in `ln p`.
///
/// # Panics
/// If `starts` is empty.
pub fn fit_texel_sharpness<P: TexelError>(
    problem: &P,
    starts: &[LobeParams],
    accurate_starts: usize,
    k: KMode,
    opts: &BfgsOptions,
) -> TexelFit {
    assert!(!starts.is_empty());
    let n = starts[0].n;
    let mut held: Vec<LobeParams> = Vec::with_capacity(starts.len());
    for s in starts {
        let c = LobeParams { n, p: s.p };
        if !held.contains(&c) {
            held.push(c);
        }
    }
    fit_texel_impl(
        problem,
        &held,
        accurate_starts.min(held.len()),
        k,
        opts,
        false,
    )
}

/// Step for the finite differences of [`travel_inverse_hessian`], in the chart's units (lobe
/// widths and `ln p`).
const HESSIAN_STEP: f64 = 1e-4;

/// The inverse Hessian of the travel phase's closed-form objective `sg` at `x`, by forward
/// differences of its gradient, scaled by `scale` (`A_sg / A`: the two objectives divide the
/// same error by their own `∫T²`), or `None` where it is not positive definite. The polish
/// starts from it: the closed form has nearly the accurate error's curvature, so the first
/// quasi-Newton step lands near the minimum instead of probing with a capped gradient step
/// and halving it (before this, a polish spent about 1.8 halvings per iteration). With the
/// normal held, only the `ln p` curvature counts (the other gradient components are zero).
fn travel_inverse_hessian(
    sg: impl Fn(&[f64; 3]) -> (f64, [f64; 3]),
    x: [f64; 3],
    free_normal: bool,
    scale: f64,
) -> Option<[[f64; 3]; 3]> {
    let g0 = sg(&x).1;
    let mut hess = [[0.0; 3]; 3];
    let vars: &[usize] = if free_normal { &[0, 1, 2] } else { &[2] };
    for &i in vars {
        let mut xi = x;
        xi[i] += HESSIAN_STEP;
        let gi = sg(&xi).1;
        for j in 0..3 {
            hess[i][j] = (gi[j] - g0[j]) / HESSIAN_STEP * scale;
        }
    }
    if !free_normal {
        let h22 = hess[2][2];
        return (h22 > 0.0 && h22.is_finite())
            .then(|| [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0 / h22]]);
    }
    // A clamped power has no gradient along ln p: keep that variable's unit curvature.
    if hess[2] == [0.0; 3] {
        hess[2][2] = 1.0;
    }
    let h = |i: usize, j: usize| 0.5 * (hess[i][j] + hess[j][i]);
    // Positive definite by the leading principal minors (Sylvester).
    let m1 = h(0, 0);
    let m2 = h(0, 0) * h(1, 1) - h(0, 1) * h(1, 0);
    let cof = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        h(r0, c0) * h(r1, c1) - h(r0, c1) * h(r1, c0)
    };
    let det = h(0, 0) * cof(0, 0) + h(0, 1) * cof(0, 1) + h(0, 2) * cof(0, 2);
    if !(m1 > 0.0 && m2 > 0.0 && det > 0.0 && det.is_finite()) {
        return None;
    }
    // The inverse of a symmetric matrix: its cofactors over the determinant.
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = cof(j, i) / det;
        }
    }
    Some(inv)
}

/// The start that beats `best_f` (the travelled answer's value) under `score`, and the best
/// value: of equal values the earliest start wins, as a scan in the starts' order chooses.
///
/// With `walk = None` every start is scored. With `walk = Some(p)` (the held-normal fit,
/// [`fit_texel_sharpness`], whose starts differ only in sharpness; `p` the travelled answer's)
/// each side of `p` is walked outwards, nearest start first ([`sharpness_sides`]), and a side
/// stops at the first start that does worse than the best so far. Where the score is unimodal
/// in `ln p` the choice is the full scan's: a start farther out than one that loses cannot
/// win. Measured on 256² crops of `../shared/data` (ARCHITECTURE.md, "Starts walked by
/// sharpness"), the walk scores 1.8–2.9 of GGX's 7 baselines and 2.1 of Blinn-Phong's 4, and
/// picks another start than the full scan for at most 11 of 21 619 texels (5·10⁻⁴; quadrature
/// noise between starts within 1 % in `p`, or a second minimum).
fn best_start(
    starts: &[LobeParams],
    mut best_f: f64,
    walk: Option<f64>,
    mut score: impl FnMut(&LobeParams) -> f64,
) -> (Option<LobeParams>, f64) {
    let mut winner: Option<(usize, LobeParams)> = None;
    // Scores start `i`; whether it does at least as well as the best so far.
    let mut try_start = |i: usize, s: &LobeParams| {
        let f = score(s);
        let earlier = winner.is_some_and(|(j, _)| i < j);
        if f < best_f || (f == best_f && earlier) {
            best_f = f;
            winner = Some((i, *s));
        }
        f <= best_f
    };
    match walk {
        None => {
            for (i, s) in starts.iter().enumerate() {
                try_start(i, s);
            }
        }
        Some(p) => {
            for side in sharpness_sides(starts, p) {
                for (i, s) in side {
                    if !try_start(i, &s) {
                        break;
                    }
                }
            }
        }
    }
    (winner.map(|w| w.1), best_f)
}

/// `starts` (with their indices) split at the sharpness `p`: those at or above it, nearest
/// first, and those below it, nearest first.
fn sharpness_sides(starts: &[LobeParams], p: f64) -> [Vec<(usize, LobeParams)>; 2] {
    let (mut up, mut down): (Vec<_>, Vec<_>) = starts
        .iter()
        .copied()
        .enumerate()
        .partition(|(_, s)| s.p >= p);
    up.sort_by(|a, b| a.1.p.total_cmp(&b.1.p).then(a.0.cmp(&b.0)));
    down.sort_by(|a, b| b.1.p.total_cmp(&a.1.p).then(a.0.cmp(&b.0)));
    [up, down]
}

/// The fit of one texel; `free_normal = false` holds the normal at the starts' (the gradient
/// along `u` and `v` is zero, so BFGS never leaves `u = v = 0`).
fn fit_texel_impl<P: TexelError>(
    problem: &P,
    starts: &[LobeParams],
    accurate_starts: usize,
    k: KMode,
    opts: &BfgsOptions,
    free_normal: bool,
) -> TexelFit {
    assert!(!starts.is_empty());
    // The scale of the travel phase; the accurate ∫T² is computed only if the polish runs.
    let a_sg = problem.approx_target_energy();
    if a_sg <= 0.0 || !a_sg.is_finite() {
        let kk = if let KMode::Fixed(v) = k { v } else { 0.0 };
        return TexelFit {
            n: starts[0].n,
            p: starts[0].p,
            k: kk,
            error: 0.0,
            relative_error: 0.0,
            iterations: 0,
            evaluations: 0,
            converged: true,
        };
    }
    let pick_k = |m: &Moments| match k {
        KMode::Fixed(v) => v,
        KMode::Fit => m.best_k(),
    };
    // The objective and its gradient from a lobe's moments, divided by `scale` (an `∫T²`).
    let normalized = |m: Moments, scale: f64, clamped: bool| {
        let kk = pick_k(&m);
        let mut g = m.gradient(kk);
        if clamped {
            g[2] = 0.0;
        }
        if !free_normal {
            g[0] = 0.0;
            g[1] = 0.0;
        }
        (
            m.error(kk) / scale,
            [g[0] / scale, g[1] / scale, g[2] / scale],
        )
    };
    // Phase 1: closed-form ranking and travel.
    let sg = |chart: &Chart, x: &[f64; 3]| {
        let (n, p, dn, clamped) = chart.at(x);
        normalized(problem.approx_moments(a_sg, n, p, dn), a_sg, clamped)
    };
    let mut best = starts[0];
    let mut best_e = f64::INFINITY;
    for s in starts {
        let chart = Chart::new(*s);
        let e = sg(&chart, &[0.0, 0.0, s.p.max(MIN_POWER).ln()]).0;
        if e < best_e {
            best_e = e;
            best = *s;
        }
    }
    let chart = Chart::new(best);
    let coarse = minimize(
        [0.0, 0.0, best.p.max(MIN_POWER).ln()],
        |x| sg(&chart, x),
        opts,
    );
    let (n1, p1, _, _) = chart.at(&coarse.x);
    let mut evaluations = 0;
    if coarse.f < NEAR_EXACT * 0.1 {
        // Nearly exact already under the closed form: rank directly, skip the polish.
        return near_exact_choice(
            problem,
            &KOfLobe::default(),
            &[LobeParams { n: n1, p: p1 }],
            &starts[..accurate_starts],
            k,
            a_sg,
            (coarse.iterations, 0),
        );
    }
    let a = problem.target_energy();
    let seen = KOfLobe::default();
    let objective = |chart: &Chart, x: &[f64; 3]| {
        let (n, p, dn, clamped) = chart.at(x);
        let m = problem.moments(n, p, dn);
        seen.record(n, p, pick_k(&m));
        normalized(m, a, clamped)
    };
    // The objective's value alone (the same bits as `objective`'s), for scoring starts.
    let value = |chart: &Chart, x: &[f64; 3]| {
        let (n, p, _, clamped) = chart.at(x);
        let m = problem.value_moments(n, p);
        seen.record(n, p, pick_k(&m));
        normalized(m, a, clamped).0
    };
    // Phase 2: accurate polish from the better of the travelled answer and the baselines.
    // The travelled answer, which usually wins, is scored with its gradient in its own chart
    // (its evaluation is then the polish's first); the baselines by value, and a baseline
    // that wins is evaluated once more with its gradient.
    let mut start = LobeParams { n: n1, p: p1 };
    let mut start_chart = Chart::new(start);
    let x0 = |s: &LobeParams| [0.0, 0.0, s.p.max(MIN_POWER).ln()];
    let mut start_fg = objective(&start_chart, &x0(&start));
    evaluations += 1;
    let scored = |s: &LobeParams| {
        evaluations += 1;
        value(&Chart::new(*s), &x0(s))
    };
    let scoring = &starts[..accurate_starts];
    // With the normal held the starts differ only in sharpness, and are walked outwards from
    // the travelled answer ([`best_start`]); otherwise every one is scored.
    let walk = (!free_normal).then_some(p1);
    let (winner, best_f) = best_start(scoring, start_fg.0, walk, scored);
    if let Some(s) = winner {
        start = s;
        start_chart = Chart::new(s);
        start_fg = objective(&start_chart, &x0(&s));
        evaluations += 1;
        debug_assert_eq!(start_fg.0.to_bits(), best_f.to_bits());
    }
    if start_fg.0 < 1e-9 {
        // Already exact to the default quadrature's accuracy (a nearly homogeneous footprint).
        return near_exact_choice(
            problem,
            &seen,
            &[start],
            &starts[..accurate_starts],
            k,
            a,
            (coarse.iterations, evaluations),
        );
    }
    let chart = start_chart;
    let x_start = x0(&start);
    let h0 = travel_inverse_hessian(|x| sg(&chart, x), x_start, free_normal, a_sg / a);
    let r = minimize_from(x_start, Some(start_fg), h0, |x| objective(&chart, x), opts);
    let (n, p, _, _) = chart.at(&r.x);
    if r.f < NEAR_EXACT {
        return near_exact_choice(
            problem,
            &seen,
            &[LobeParams { n, p }],
            &starts[..accurate_starts],
            k,
            a,
            (
                coarse.iterations + r.iterations,
                evaluations + r.evaluations,
            ),
        );
    }
    let kk = match k {
        KMode::Fixed(v) => v,
        KMode::Fit => seen.k_of(problem, n, p),
    };
    TexelFit {
        n,
        p,
        k: kk,
        error: r.f * a,
        relative_error: r.f,
        iterations: coarse.iterations + r.iterations,
        evaluations: evaluations + r.evaluations,
        converged: r.converged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ggx::GgxProblem;
    use crate::error::{ErrorIntegral, QuadratureOptions};
    use crate::target::Comp;

    fn start(p: f64) -> LobeParams {
        LobeParams {
            n: [0.0, 0.0, 1.0],
            p,
        }
    }

    /// Each side nearest first, with the starts' own indices; a start at the split belongs to
    /// the upper side.
    #[test]
    fn sharpness_sides_are_nearest_first() {
        let starts = [
            start(8.0),
            start(40.0),
            start(20.0),
            start(2.0),
            start(20.0 + 1e-9),
        ];
        let [up, down] = sharpness_sides(&starts, 20.0);
        let order = |side: &[(usize, LobeParams)]| side.iter().map(|s| s.0).collect::<Vec<_>>();
        assert_eq!(order(&up), [2, 4, 1]);
        assert_eq!(order(&down), [0, 3]);
    }

    /// The walk picks what scoring every start picks where the score is unimodal in `ln p`,
    /// with fewer scores; of equal scores the earliest start wins either way.
    #[test]
    fn the_walk_picks_the_full_scan_s_start_on_unimodal_scores() {
        let ps = [90.0, 5.0, 2000.0, 30.0, 400.0, 12.0, 150.0, 60.0, 1.0];
        let starts: Vec<LobeParams> = ps.iter().map(|&p| start(p)).collect();
        let mut fewer = 0;
        for optimum in [0.5f64, 3.0, 20.0, 47.0, 55.0, 140.0, 1000.0, 5000.0] {
            let f = |s: &LobeParams| (s.p.ln() - optimum.ln()).powi(2);
            for p1 in [1.0f64, 10.0, 50.0, 100.0, 3000.0] {
                let f1 = (p1.ln() - optimum.ln()).powi(2);
                let mut n_scan = 0;
                let scan = best_start(&starts, f1, None, |s| {
                    n_scan += 1;
                    f(s)
                });
                let mut n_walk = 0;
                let walk = best_start(&starts, f1, Some(p1), |s| {
                    n_walk += 1;
                    f(s)
                });
                assert_eq!(walk, scan, "optimum {optimum}, travelled {p1}");
                assert!(n_walk <= n_scan);
                fewer += usize::from(n_walk < n_scan);
            }
        }
        assert!(
            fewer > 20,
            "the walk scored fewer starts in only {fewer} of 40 cases"
        );
        // Equal scores (a flat score, as clamped powers give): the earliest start wins.
        for walk in [None, Some(100.0)] {
            let flat = best_start(&starts, 2.0, walk, |s| if s.p > 80.0 { 1.0 } else { 3.0 });
            assert_eq!(flat, (Some(start(90.0)), 1.0), "walk {walk:?}");
        }
        // Nothing beats the travelled answer: no winner, its value kept.
        assert_eq!(best_start(&starts, 0.5, Some(60.0), |_| 1.0), (None, 0.5));
    }

    /// The held-normal fit, whose starts are walked outwards from the travelled answer, still
    /// ends at or below every start's accurate error where that error is unimodal in `ln p`
    /// (a target of two lobes near the held normal, starts on both sides in no order), with
    /// the polish (100 iterations) and without it (0: the answer is then the best start).
    #[test]
    fn walked_starts_keep_the_never_worse_guarantee() {
        let tilt = |a: f64| [a.sin(), 0.0, a.cos()];
        let comps = [
            Comp {
                n: tilt(0.05),
                p: 300.0,
                c: 0.6,
            },
            Comp {
                n: tilt(-0.08),
                p: 60.0,
                c: 0.4,
            },
        ];
        let prob = GgxProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
        let n = crate::lobe::normalize([0.0, 0.0, 1.0]);
        let starts: Vec<LobeParams> = [90.0, 5.0, 2000.0, 30.0, 400.0, 12.0, 150.0]
            .iter()
            .map(|&p| LobeParams { n, p })
            .collect();
        let error_of = |p: f64| {
            let m = prob.value_moments(n, p);
            m.error(m.best_k())
        };
        for max_iter in [0, 100] {
            let opts = BfgsOptions {
                max_iter,
                ..BfgsOptions::default()
            };
            let f = fit_texel_sharpness(&prob, &starts, starts.len(), KMode::Fit, &opts);
            for s in &starts {
                assert!(
                    f.error <= error_of(s.p) * (1.0 + 1e-12),
                    "max_iter {max_iter}: fit {} above start p = {}: {}",
                    f.error,
                    s.p,
                    error_of(s.p)
                );
            }
        }
    }
}
