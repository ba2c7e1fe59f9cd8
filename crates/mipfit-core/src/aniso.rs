//! Anisotropic GGX lobes, as `KHR_materials_anisotropy` carries them, fitted per coarse texel.
//!
//! Based on: SPEC §7 (a tangent-space direction `d`, axial; a strength `s ∈ [0, 1]`;
//! `α_t = mix(α, 1, s²)` along `d`, `α_b = α` across it; the NDF
//! `D = 1 / (π α_t α_b ((H·t/α_t)² + (H·b/α_b)² + (H·N)²)²)` with `t` = `d` made orthogonal to
//! `N`, `b = N × t`); the glTF extension `KHR_materials_anisotropy` (the same lobe, the
//! direction stored as RG in `[−1, 1] → [0, 1]`, the strength as B); Heitz 2014 §5.3 (the
//! anisotropic NDF as a stretch of the slopes, used by the quadrature,
//! [`GgxProblem::aniso_error`]).
//!
//! **Why.** An isotropic lobe cannot hold a footprint whose normals spread along one axis
//! (brushed metal, grooves, stripes): the best one is round and too wide across the grain or
//! too narrow along it. The lobe glTF can carry is stretched along one tangent direction.
//!
//! **The fit** ([`fit_anisotropy`]) runs on a finished isotropic GGX chain, level by level,
//! and holds what that chain holds: each texel's normal and `k`. Per texel it minimizes the
//! same error integral as the isotropic fit (eq. 4 or eq. 3, against the same target of
//! level-0 lobes, [`crate::target::TargetLevel`]) over `(α_b, s, direction)`:
//! - two starts: the chain's own lobe (`s = 0`, `α_b = α`) and a closed form from the
//!   footprint's slope covariance about the held normal (principal axis `t`, eigenvalues
//!   `λ₁ ≥ λ₂`, `α_t² = ᾱ² + 2λ₁`, `α_b² = ᾱ² + 2λ₂` with `ᾱ²` the components' energy-weighted
//!   mean `α²`: vMF's `α'² = α² + 2/κ` axis by axis, which for an isotropic spread gives the
//!   isotropic closed form);
//! - Nelder–Mead from the better start over `(ln α_b, s, θ)` (`θ` the angle of `t` in the
//!   tangent plane of the normal), at most [`AnisoOptions::max_evaluations`] evaluations;
//! - the texel stays isotropic (strength 0, the chain's `α` unchanged) unless the anisotropic
//!   lobe lowers the error by at least [`AnisoOptions::min_gain`]. Where it is kept, the
//!   chain's sharpness becomes that of `α_b` (glTF's roughness is `α_b`'s).
//!
//! So the fitted error is never above the isotropic chain's, texel by texel.
//!
//! **The direction's sign.** `d` and `−d` are the same lobe, but a GPU averages the stored
//! vectors, and two opposite vectors average to nothing. After a level is fitted its
//! directions are made consistent in raster order: each texel's `d` is flipped if it points
//! away from the strength-weighted sum of the directions already decided around it (left,
//! upper-left, up, upper-right, and the four texels of the finer level under it). Isotropic
//! texels take that neighbourhood's direction (their strength is 0, so it does not change how
//! they shade, and the sampler's blend of directions stays smooth).
//!
//! Known limitations: the normal is held at the isotropic chain's (the sampled objective's
//! box-filtered normal by default); `k` is not refitted.

use crate::chain::{level_count, level_size, ParamChain};
use crate::error::ggx::GgxProblem;
use crate::error::{ErrorIntegral, QuadratureOptions, TexelError};
use crate::fit::ProgressFn;
use crate::footprint::LevelPlan;
use crate::lobe::{dot, normalize, MAX_POWER};
use crate::model::ggx::{alpha_of_sharpness, sharpness_of_alpha};
use crate::model::{Brdf, Ggx, LobeModel};
use crate::target::{Source, TargetLevel};
use rayon::prelude::*;

/// The shape of a chain's lobes (`--lobe`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LobeShape {
    /// Round lobes: normal and sharpness per texel.
    #[default]
    Iso,
    /// GGX lobes stretched along a fitted tangent direction, as `KHR_materials_anisotropy`
    /// carries them ([`fit_anisotropy`]).
    Aniso,
}

impl crate::Named for LobeShape {
    const ALL: &'static [LobeShape] = &[LobeShape::Iso, LobeShape::Aniso];

    fn name(self) -> &'static str {
        match self {
            LobeShape::Iso => "iso",
            LobeShape::Aniso => "aniso",
        }
    }

    fn help(self) -> &'static str {
        match self {
            LobeShape::Iso => "isotropic lobes (default)",
            LobeShape::Aniso => {
                "anisotropic GGX lobes (KHR_materials_anisotropy: direction, strength), written as NAME.aniso.ktx2"
            }
        }
    }
}

/// One texel's anisotropy (SPEC §7): the unit tangent-space direction `d` of `α_t` and the
/// strength `s` (0: isotropic).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aniso {
    pub d: [f32; 2],
    pub s: f32,
}

impl Aniso {
    /// Strength 0 along `+u`.
    pub const ISOTROPIC: Aniso = Aniso {
        d: [1.0, 0.0],
        s: 0.0,
    };
}

/// The anisotropy of one level, row-major like [`crate::LobeMap`].
#[derive(Clone, Debug, PartialEq)]
pub struct AnisoMap {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Aniso>,
}

impl AnisoMap {
    /// A map of isotropic texels.
    pub fn isotropic(width: u32, height: u32) -> Self {
        AnisoMap {
            width,
            height,
            texels: vec![Aniso::ISOTROPIC; width as usize * height as usize],
        }
    }
}

/// `α_t = mix(α_b, 1, s²)` (SPEC §7).
#[inline]
pub fn alpha_t(alpha_b: f64, s: f64) -> f64 {
    alpha_b + (1.0 - alpha_b) * s * s
}

/// The strength whose `α_t` is `alpha_t` across `alpha_b`: `s = sqrt((α_t − α_b)/(1 − α_b))`,
/// clamped to `[0, 1]`.
#[inline]
pub fn strength_of(alpha_t: f64, alpha_b: f64) -> f64 {
    if alpha_b >= 1.0 {
        return 0.0;
    }
    ((alpha_t - alpha_b) / (1.0 - alpha_b))
        .clamp(0.0, 1.0)
        .sqrt()
}

/// The unit tangent `t` of direction `d` at unit normal `n` (SPEC §7: `(d, 0)` made orthogonal
/// to `n`); `None` where `(d, 0)` is parallel to `n`.
#[inline]
pub fn tangent_of_direction(n: [f64; 3], d: [f64; 2]) -> Option<[f64; 3]> {
    let v = [d[0], d[1], 0.0];
    let c = dot(n, v);
    let t = [v[0] - c * n[0], v[1] - c * n[1], v[2] - c * n[2]];
    let l = dot(t, t).sqrt();
    (l > 1e-9).then(|| [t[0] / l, t[1] / l, t[2] / l])
}

/// The unit direction `d` whose tangent at `n` is the unit tangent `t ⟂ n` (the inverse of
/// [`tangent_of_direction`]): `(d, 0) = t + c n` with `c = −t_z/n_z`.
#[inline]
pub fn direction_of_tangent(n: [f64; 3], t: [f64; 3]) -> [f64; 2] {
    let c = -t[2] / n[2].max(1e-6);
    let d = [t[0] + c * n[0], t[1] + c * n[1]];
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if l > 1e-12 {
        [d[0] / l, d[1] / l]
    } else {
        [1.0, 0.0]
    }
}

/// Options of [`fit_anisotropy`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnisoOptions {
    /// The error integral (the isotropic chain's).
    pub error: ErrorIntegral,
    /// A texel becomes anisotropic only if its error falls by at least this fraction
    /// (default 0.02: below that the isotropic lobe is as good, and strength 0 filters best).
    pub min_gain: f64,
    /// Error evaluations per texel of the Nelder–Mead search (default 30: on the aluminium
    /// crop of the quality table, 60 lowered the per-level error by at most 2 % more and the
    /// image RMSE by 0.2 %, at 1.7× the time).
    pub max_evaluations: usize,
    /// Texels whose isotropic lobe's `e/∫T²` is below this are not searched (default 10⁻³:
    /// such footprints are nearly uniform, and most of a 160×120 crop of a flat map is): they
    /// take the closed form where it does better, else stay isotropic.
    pub min_error: f64,
    /// No fit: every texel takes the closed form from its footprint's slope moments (module
    /// doc: LEAN's moments, Olano & Baker 2010, carried as the glTF lobe by vMF's rule axis by
    /// axis), whatever its error. The anisotropic closed-form baseline (`aniso-moments`).
    pub closed_form: bool,
}

impl Default for AnisoOptions {
    fn default() -> Self {
        AnisoOptions {
            error: ErrorIntegral::Eq4,
            min_gain: 0.02,
            max_evaluations: 30,
            min_error: 1e-3,
            closed_form: false,
        }
    }
}

/// The result of one texel's fit ([`fit_texel_aniso`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnisoTexelFit {
    pub aniso: Aniso,
    /// The sharpness of `α_b` (the isotropic lobe's own where the texel stays isotropic).
    pub p: f64,
    /// `e / ∫T²` of the isotropic lobe and of the result (both 0 for
    /// [`AnisoOptions::closed_form`], which evaluates nothing).
    pub relative_error_iso: f64,
    pub relative_error: f64,
    pub evaluations: usize,
}

/// The unit axes `(e₁, e₂)` of the tangent plane at `n` in which the angle `θ` of the search
/// is measured: `e₁` is `+u` made orthogonal to `n`.
fn plane_axes(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let e1 = tangent_of_direction(n, [1.0, 0.0])
        .or_else(|| tangent_of_direction(n, [0.0, 1.0]))
        .unwrap_or([1.0, 0.0, 0.0]);
    let e2 = [
        n[1] * e1[2] - n[2] * e1[1],
        n[2] * e1[0] - n[0] * e1[2],
        n[0] * e1[1] - n[1] * e1[0],
    ];
    (e1, e2)
}

/// The closed-form start (module doc): `(θ, α_t, α_b)` from the components' slope covariance
/// about `n` in the axes `(e₁, e₂)`.
fn covariance_start(
    problem: &GgxProblem,
    n: [f64; 3],
    e1: [f64; 3],
    e2: [f64; 3],
) -> (f64, f64, f64) {
    let (mut sw, mut sa2, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for c in problem.comps() {
        let z = dot(c.n, n);
        if z <= 0.1 {
            continue;
        }
        let w = Ggx::energy(c.c, c.p);
        let (x, y) = (dot(c.n, e1) / z, dot(c.n, e2) / z);
        let a = alpha_of_sharpness(c.p);
        sw += w;
        sa2 += w * a * a;
        sxx += w * x * x;
        syy += w * y * y;
        sxy += w * x * y;
    }
    if sw <= 0.0 {
        return (0.0, 1.0, 1.0);
    }
    let (a2, xx, yy, xy) = (sa2 / sw, sxx / sw, syy / sw, sxy / sw);
    let theta = 0.5 * (2.0 * xy).atan2(xx - yy);
    let mid = 0.5 * (xx + yy);
    let rad = (0.25 * (xx - yy) * (xx - yy) + xy * xy).sqrt();
    let (l1, l2) = (mid + rad, (mid - rad).max(0.0));
    (
        theta,
        (a2 + 2.0 * l1).sqrt().min(1.0),
        (a2 + 2.0 * l2).sqrt().min(1.0),
    )
}

/// Fits the anisotropic lobe of one texel whose isotropic lobe is `(n, p, k)` (module doc).
pub fn fit_texel_aniso(
    problem: &GgxProblem,
    n: [f64; 3],
    p: f64,
    k: f64,
    opts: &AnisoOptions,
) -> AnisoTexelFit {
    let n = normalize(n);
    let alpha = alpha_of_sharpness(p);
    let a_min = alpha_of_sharpness(MAX_POWER);
    let (e1, e2) = plane_axes(n);
    let tangent = |theta: f64| {
        let (s, c) = theta.sin_cos();
        normalize([
            c * e1[0] + s * e2[0],
            c * e1[1] + s * e2[1],
            c * e1[2] + s * e2[2],
        ])
    };
    let mut evaluations = 0;
    // x = (ln α_b, s, θ).
    let mut eval = |x: &[f64; 3]| {
        evaluations += 1;
        let ab = x[0].exp().clamp(a_min, 1.0);
        let s = x[1].clamp(0.0, 1.0);
        problem.aniso_error(n, tangent(x[2]), alpha_t(ab, s), ab, k)
    };
    let (theta0, at_cf, ab_cf) = covariance_start(problem, n, e1, e2);
    if opts.closed_form {
        let ab = ab_cf.max(a_min);
        let s = strength_of(at_cf, ab);
        return AnisoTexelFit {
            aniso: if s < 1e-3 {
                Aniso::ISOTROPIC
            } else {
                let d = direction_of_tangent(n, tangent(theta0));
                Aniso {
                    d: [d[0] as f32, d[1] as f32],
                    s: s as f32,
                }
            },
            p: sharpness_of_alpha(ab),
            relative_error_iso: 0.0,
            relative_error: 0.0,
            evaluations: 0,
        };
    }
    // ∫T² builds the accurate nodes: only past the closed form, which evaluates nothing.
    let energy = problem.target_energy();
    let iso_x = [alpha.ln(), 0.0, theta0];
    let e_iso = eval(&iso_x);
    let rel = |e: f64| if energy > 0.0 { e / energy } else { 0.0 };
    let cf_x = [
        ab_cf.max(a_min).ln(),
        strength_of(at_cf, ab_cf.max(a_min)),
        theta0,
    ];
    let e_cf = eval(&cf_x);
    let (best_x, best_e) = if rel(e_iso) < opts.min_error {
        // A nearly exact texel: no search, the closed form only if it does better.
        (cf_x, e_cf)
    } else {
        let start = if e_cf < e_iso { cf_x } else { iso_x };
        let step = [0.15, 0.15, 0.25];
        let (x, e) = nelder_mead(&mut eval, start, step, opts.max_evaluations);
        if e_cf < e {
            (cf_x, e_cf)
        } else {
            (x, e)
        }
    };
    let s = best_x[1].clamp(0.0, 1.0);
    // (Written so that a NaN error keeps the texel isotropic.)
    let gained = e_iso - best_e > opts.min_gain * e_iso;
    if !gained || s < 1e-3 {
        return AnisoTexelFit {
            aniso: Aniso::ISOTROPIC,
            p,
            relative_error_iso: rel(e_iso),
            relative_error: rel(e_iso),
            evaluations,
        };
    }
    let ab = best_x[0].exp().clamp(a_min, 1.0);
    let d = direction_of_tangent(n, tangent(best_x[2]));
    AnisoTexelFit {
        aniso: Aniso {
            d: [d[0] as f32, d[1] as f32],
            s: s as f32,
        },
        p: sharpness_of_alpha(ab),
        relative_error_iso: rel(e_iso),
        relative_error: rel(best_e),
        evaluations,
    }
}

/// Nelder–Mead (Nelder & Mead 1965, the standard coefficients 1, 2, ½, ½) in three dimensions
/// from `start` with a simplex of `step` along each axis, at most `max_evals` evaluations
/// (after the `n + 1` of the simplex). Written here: `mipfit-core` depends on rayon alone, and
/// three parameters need forty lines, not a crate.
fn nelder_mead(
    f: &mut impl FnMut(&[f64; 3]) -> f64,
    start: [f64; 3],
    step: [f64; 3],
    max_evals: usize,
) -> ([f64; 3], f64) {
    let mut pts: Vec<([f64; 3], f64)> = Vec::with_capacity(4);
    pts.push((start, f(&start)));
    for i in 0..3 {
        let mut x = start;
        x[i] += step[i];
        pts.push((x, f(&x)));
    }
    let mut evals = 0;
    let along = |a: &[f64; 3], b: &[f64; 3], t: f64| {
        [
            a[0] + t * (b[0] - a[0]),
            a[1] + t * (b[1] - a[1]),
            a[2] + t * (b[2] - a[2]),
        ]
    };
    while evals < max_evals {
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (lo, hi) = (pts[0].1, pts[3].1);
        if hi - lo <= 1e-6 * lo.abs().max(1e-300) {
            break;
        }
        let mut c = [0.0; 3];
        for p in &pts[..3] {
            for i in 0..3 {
                c[i] += p.0[i] / 3.0;
            }
        }
        let worst = pts[3].0;
        let r = along(&c, &worst, -1.0);
        let fr = f(&r);
        evals += 1;
        if fr < pts[0].1 {
            let e = along(&c, &worst, -2.0);
            let fe = f(&e);
            evals += 1;
            pts[3] = if fe < fr { (e, fe) } else { (r, fr) };
        } else if fr < pts[2].1 {
            pts[3] = (r, fr);
        } else {
            let (x, fx) = if fr < pts[3].1 {
                let x = along(&c, &r, 0.5);
                (x, f(&x))
            } else {
                let x = along(&c, &worst, 0.5);
                (x, f(&x))
            };
            evals += 1;
            if fx < pts[3].1.min(fr) {
                pts[3] = (x, fx);
            } else {
                let best = pts[0].0;
                for p in pts.iter_mut().skip(1) {
                    p.0 = along(&best, &p.0, 0.5);
                    p.1 = f(&p.0);
                    evals += 1;
                }
            }
        }
    }
    pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    pts[0]
}

/// What [`fit_anisotropy`] did at one level.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AnisoLevelReport {
    pub level: u32,
    /// Mean `e/∫T²` of the isotropic chain's lobes and of the result (the fit's quadrature).
    pub mean_relative_error_iso: f64,
    pub mean_relative_error: f64,
    /// Fraction of the level's texels that became anisotropic.
    pub anisotropic_fraction: f64,
    pub mean_evaluations: f64,
    pub seconds: f64,
}

/// Fits the anisotropy of every level ≥ 1 of the isotropic GGX chain `chain` (module doc),
/// and sets the sharpness of each anisotropic texel to its `α_b`'s. Stores one map per
/// level (level 0 isotropic) in `chain.aniso`, records `mipfit.lobe = aniso` in the chain's
/// info, and returns what happened at each level.
///
/// Any isotropic GGX chain will do (a closed form's too). For a chain the fit is making,
/// [`build_chain_aniso`] gives the same result in less time.
///
/// # Panics
/// If the chain is not GGX.
pub fn fit_anisotropy(
    chain: &mut ParamChain,
    opts: &AnisoOptions,
    progress: ProgressFn<'_>,
) -> Vec<AnisoLevelReport> {
    assert_eq!(chain.info.brdf, Brdf::Ggx, "anisotropic lobes are GGX's");
    let (w0, h0) = (chain.levels[0].width, chain.levels[0].height);
    let mut fitted = Vec::new();
    let mut prev_targets: Option<TargetLevel> = None;
    for level in 1..level_count(w0, h0) {
        let started = std::time::Instant::now();
        let plan = LevelPlan::new(w0, h0, level);
        let targets = {
            let source = match (&prev_targets, plan.source_level) {
                (Some(t), s) if s > 0 => Source::Level(t),
                _ => Source::Level0(&chain.levels[0]),
            };
            TargetLevel::build::<Ggx>(&plan, source)
        };
        let lobes = &chain.levels[level as usize].lobes;
        let fits: Vec<AnisoTexelFit> = (0..lobes.len())
            .into_par_iter()
            .map(|i| {
                let problem =
                    GgxProblem::new(&targets.get(i), opts.error, QuadratureOptions::default());
                let fit = fit_lobe(&problem, &lobes[i], opts);
                progress(1);
                fit
            })
            .collect();
        fitted.push((fits, started.elapsed().as_secs_f64()));
        prev_targets = Some(targets);
    }
    apply_fits(chain, fitted)
}

/// The isotropic GGX fit ([`crate::fit::build_chain_for`]) and [`fit_anisotropy`] in one
/// pass: each texel's anisotropic fit runs as soon as its isotropic fit is done, on the same
/// error function, so that the texel's targets and quadrature nodes (a third of the time of
/// the two passes) are built once. The chain and both reports' figures are the two passes'
/// (the same bytes); the seconds of a level are shared between its two reports in
/// proportion to the thread time of each fit.
///
/// Where the two passes would not share their error function (a closed-form `opts.method`,
/// `opts.reference`, or `aopts.error` other than `opts.error`), it runs them one after the
/// other.
///
/// # Panics
/// If `opts.brdf` is not GGX.
pub fn build_chain_aniso(
    level0: crate::LobeMap,
    opts: &crate::FitOptions,
    aopts: &AnisoOptions,
    progress: ProgressFn<'_>,
) -> (ParamChain, Vec<crate::LevelReport>, Vec<AnisoLevelReport>) {
    assert_eq!(opts.brdf, Brdf::Ggx, "anisotropic lobes are GGX's");
    if opts.method != crate::Method::Fit || opts.reference || aopts.error != opts.error {
        let (mut chain, reports) = crate::fit::build_chain_for::<Ggx>(level0, opts, progress);
        let aniso = fit_anisotropy(&mut chain, aopts, progress);
        return (chain, reports, aniso);
    }
    let step = |problem: &GgxProblem, lobe: &crate::Lobe| {
        let started = std::time::Instant::now();
        let fit = fit_lobe(problem, lobe, aopts);
        progress(1);
        (fit, started.elapsed().as_secs_f64())
    };
    let threads = rayon::current_num_threads().max(1);
    let (mut chain, mut reports, steps) =
        crate::fit::build_chain_then::<Ggx, _>(level0, opts, progress, &step);
    let mut fitted = Vec::with_capacity(steps.len());
    for (report, step) in reports.iter_mut().zip(steps) {
        let (fits, seconds): (Vec<AnisoTexelFit>, Vec<f64>) = step.into_iter().unzip();
        // The level's share of the anisotropic fits, in wall time: their thread time over
        // the threads that had a texel, at most the level's time.
        let busy = threads.min(fits.len()).max(1) as f64;
        let aniso_s = (seconds.iter().sum::<f64>() / busy).min(report.seconds);
        report.seconds -= aniso_s;
        fitted.push((fits, aniso_s));
    }
    let aniso = apply_fits(&mut chain, fitted);
    (chain, reports, aniso)
}

/// `write_aniso(level, texels)` of [`build_chain_aniso_streamed`]: the next whole rows of a
/// level's anisotropy.
pub type WriteAnisoRows<'a, E> = dyn FnMut(u32, &[Aniso]) -> Result<(), E> + 'a;

/// [`build_chain_aniso`] band by band ([`crate::fit::streamed`]), for power-of-two maps: the
/// same chain, anisotropy maps, metadata and distant level, byte for byte (tested). `write`
/// takes the chain's rows as stored (sharpness of `α_b` where anisotropic), `write_aniso` the
/// anisotropy's rows (level 0's isotropic), each level's in order. The isotropic reports'
/// seconds include the anisotropic fits'.
///
/// # Errors
/// The first error of `read`, `write` or `write_aniso`.
///
/// # Panics
/// If `opts` is not GGX's fit with `aopts.error`, or cannot stream
/// ([`crate::fit::streamed::can_stream`]).
#[allow(clippy::too_many_arguments)]
pub fn build_chain_aniso_streamed<E>(
    width: u32,
    height: u32,
    opts: &crate::FitOptions,
    aopts: &AnisoOptions,
    band: u32,
    tolerance: f64,
    read: &mut crate::fit::streamed::ReadRows<'_, E>,
    write: &mut crate::fit::streamed::WriteRows<'_, E>,
    write_aniso: &mut WriteAnisoRows<'_, E>,
    progress: ProgressFn<'_>,
) -> Result<(crate::fit::streamed::Streamed, Vec<AnisoLevelReport>), E> {
    assert_eq!(opts.brdf, Brdf::Ggx, "anisotropic lobes are GGX's");
    assert!(
        opts.method == crate::Method::Fit && !opts.reference && aopts.error == opts.error,
        "the fused anisotropic fit"
    );
    let step = |problem: &GgxProblem, lobe: &crate::Lobe| {
        let started = std::time::Instant::now();
        let fit = fit_lobe(problem, lobe, aopts);
        progress(1);
        (fit, started.elapsed().as_secs_f64())
    };
    let n_levels = level_count(width, height) as usize;
    // Per level: the report so far (texels counted in `anisotropic_fraction`'s place until
    // the end), the last row decided (the next band's row above), and the level's latest rows
    // (the finer rows of the next level's part).
    let mut reports: Vec<(AnisoLevelReport, f64)> = (1..n_levels as u32)
        .map(|level| {
            (
                AnisoLevelReport {
                    level,
                    ..Default::default()
                },
                0.0,
            )
        })
        .collect();
    let mut last_rows: Vec<Option<Vec<Aniso>>> = vec![None; n_levels];
    let mut latest: Vec<Option<AnisoMap>> = vec![None; n_levels];
    let threads = rayon::current_num_threads().max(1);
    // The bands' coarsest level: its rows come one band at a time, and the first level above
    // the bands reads them whole.
    let top = band.trailing_zeros();
    let mut hook = |level: u32,
                    fitted: &crate::LobeMap,
                    steps: Vec<(AnisoTexelFit, f64)>|
     -> Result<Option<Vec<crate::Lobe>>, E> {
        let l = level as usize;
        if level == 0 {
            let iso = AnisoMap::isotropic(fitted.width, fitted.height);
            write_aniso(0, &iso.texels)?;
            latest[0] = Some(iso);
            return Ok(None);
        }
        let (fits, seconds): (Vec<AnisoTexelFit>, Vec<f64>) = steps.into_iter().unzip();
        let mut lobes = fitted.lobes.clone();
        for (lobe, f) in lobes.iter_mut().zip(&fits) {
            lobe.p = f.p as f32;
        }
        let mut map = AnisoMap {
            width: fitted.width,
            height: fitted.height,
            texels: fits.iter().map(|f| f.aniso).collect(),
        };
        // The finer rows under these: the finer level's latest part (this band's rows; above
        // the bands, the whole level).
        let finer = if level > 1 {
            latest[l - 1].as_ref()
        } else {
            None
        };
        make_rows_consistent(&mut map, last_rows[l].as_deref(), finer);
        write_aniso(level, &map.texels)?;
        let w = map.width as usize;
        last_rows[l] = Some(map.texels[map.texels.len() - w..].to_vec());
        // The report: sums now, means at the end.
        let (r, aniso_s) = &mut reports[l - 1];
        r.mean_relative_error_iso += fits.iter().map(|f| f.relative_error_iso).sum::<f64>();
        r.mean_relative_error += fits.iter().map(|f| f.relative_error).sum::<f64>();
        r.anisotropic_fraction += fits.iter().filter(|f| f.aniso.s > 0.0).count() as f64;
        r.mean_evaluations += fits.iter().map(|f| f.evaluations as f64).sum::<f64>();
        let busy = threads.min(fits.len()).max(1) as f64;
        *aniso_s += seconds.iter().sum::<f64>() / busy;
        latest[l] = Some(match latest[l].take() {
            // The bands' coarsest rows, gathered.
            Some(mut prev) if level == top => {
                prev.height += map.height;
                prev.texels.extend_from_slice(&map.texels);
                prev
            }
            _ => map,
        });
        Ok(Some(lobes))
    };
    let done = crate::fit::streamed::build_then::<Ggx, (AnisoTexelFit, f64), E>(
        width,
        height,
        opts,
        band,
        tolerance,
        read,
        write,
        &step,
        &mut hook,
        vec![("lobe".to_string(), "aniso".to_string())],
        progress,
    )?;
    let mut done = done;
    let reports = reports
        .into_iter()
        .enumerate()
        .map(|(i, (mut r, aniso_s))| {
            let level = i as u32 + 1;
            let n = (level_size(width, level) as f64 * level_size(height, level) as f64).max(1.0);
            r.mean_relative_error_iso /= n;
            r.mean_relative_error /= n;
            r.anisotropic_fraction /= n;
            r.mean_evaluations /= n;
            let iso = &mut done.reports[i];
            r.seconds = aniso_s.min(iso.seconds);
            iso.seconds -= r.seconds;
            r
        })
        .collect();
    Ok((done, reports))
}

/// [`fit_texel_aniso`] for a texel whose isotropic lobe is `lobe`, as the chain stores it.
fn fit_lobe(problem: &GgxProblem, lobe: &crate::Lobe, opts: &AnisoOptions) -> AnisoTexelFit {
    let n = [lobe.n[0] as f64, lobe.n[1] as f64, lobe.n[2] as f64];
    fit_texel_aniso(problem, n, lobe.p as f64, lobe.k as f64, opts)
}

/// Writes the anisotropic fits of every level ≥ 1 (`fitted[level − 1]`: the texels' fits and
/// the level's seconds) into `chain`, level by level: each anisotropic texel's sharpness
/// becomes its `α_b`'s, the directions are made consistent, the maps are stored and
/// `mipfit.lobe = aniso` recorded. Returns the levels' reports.
fn apply_fits(
    chain: &mut ParamChain,
    fitted: Vec<(Vec<AnisoTexelFit>, f64)>,
) -> Vec<AnisoLevelReport> {
    let (w0, h0) = (chain.levels[0].width, chain.levels[0].height);
    let mut maps = vec![AnisoMap::isotropic(w0, h0)];
    let mut reports = Vec::with_capacity(fitted.len());
    for (i, (fits, seconds)) in fitted.into_iter().enumerate() {
        let level = i as u32 + 1;
        let n = fits.len().max(1) as f64;
        reports.push(AnisoLevelReport {
            level,
            mean_relative_error_iso: fits.iter().map(|f| f.relative_error_iso).sum::<f64>() / n,
            mean_relative_error: fits.iter().map(|f| f.relative_error).sum::<f64>() / n,
            anisotropic_fraction: fits.iter().filter(|f| f.aniso.s > 0.0).count() as f64 / n,
            mean_evaluations: fits.iter().map(|f| f.evaluations as f64).sum::<f64>() / n,
            seconds,
        });
        let lobes = &mut chain.levels[level as usize];
        for (l, f) in lobes.lobes.iter_mut().zip(&fits) {
            l.p = f.p as f32;
        }
        let mut map = AnisoMap {
            width: lobes.width,
            height: lobes.height,
            texels: fits.iter().map(|f| f.aniso).collect(),
        };
        make_directions_consistent(&mut map, maps.last().filter(|_| level > 1));
        maps.push(map);
    }
    chain.info.extra.retain(|(k, _)| k != "lobe");
    chain
        .info
        .extra
        .push(("lobe".to_string(), "aniso".to_string()));
    chain.aniso = Some(maps);
    reports
}

/// The sign pass of the module doc: flips directions to agree with the strength-weighted
/// directions decided before them (raster order, and the finer level `finer` under them), and
/// gives isotropic texels that neighbourhood's direction.
pub fn make_directions_consistent(map: &mut AnisoMap, finer: Option<&AnisoMap>) {
    make_rows_consistent(map, None, finer)
}

/// [`make_directions_consistent`] of some rows of a level: `above` is the row above the
/// map's first, already decided (a band's rows, [`crate::fit::streamed`]; `None` for a
/// level's first rows), and `finer` the finer level's rows under the map's.
pub fn make_rows_consistent(map: &mut AnisoMap, above: Option<&[Aniso]>, finer: Option<&AnisoMap>) {
    let (w, h) = (map.width as i64, map.height as i64);
    for y in 0..h {
        for x in 0..w {
            let mut r = [0.0f64; 2];
            let mut add = |a: &Aniso| {
                r[0] += a.s as f64 * a.d[0] as f64;
                r[1] += a.s as f64 * a.d[1] as f64;
            };
            for (dx, dy) in [(-1, 0), (-1, -1), (0, -1), (1, -1)] {
                let (nx, ny) = (x + dx, y + dy);
                if (0..w).contains(&nx) && (0..h).contains(&ny) {
                    add(&map.texels[(ny * w + nx) as usize]);
                } else if let (Some(row), true, -1) = (above, (0..w).contains(&nx), ny) {
                    add(&row[nx as usize]);
                }
            }
            if let Some(f) = finer {
                let (fw, fh) = (f.width as i64, f.height as i64);
                for fy in (2 * y).min(fh - 1)..=(2 * y + 1).min(fh - 1) {
                    for fx in (2 * x).min(fw - 1)..=(2 * x + 1).min(fw - 1) {
                        add(&f.texels[(fy * fw + fx) as usize]);
                    }
                }
            }
            let t = &mut map.texels[(y * w + x) as usize];
            let len = (r[0] * r[0] + r[1] * r[1]).sqrt();
            if t.s > 0.0 {
                let agree = if len > 1e-9 {
                    t.d[0] as f64 * r[0] + t.d[1] as f64 * r[1]
                } else {
                    // Nothing decided nearby: the half-plane of +u (then +v).
                    if t.d[0] != 0.0 {
                        t.d[0] as f64
                    } else {
                        t.d[1] as f64
                    }
                };
                if agree < 0.0 {
                    t.d = [-t.d[0], -t.d[1]];
                }
            } else if len > 1e-9 {
                t.d = [(r[0] / len) as f32, (r[1] / len) as f32];
            } else {
                t.d = Aniso::ISOTROPIC.d;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::Comp;

    fn comp(n: [f64; 3], p: f64) -> Comp {
        Comp {
            n: normalize(n),
            p,
            c: Ggx::amplitude(1.0, 1.0, p),
        }
    }

    #[test]
    fn strength_round_trips_and_direction_maps_to_its_tangent() {
        for &(ab, s) in &[(0.1, 0.5), (0.3, 0.9), (0.05, 0.2)] {
            assert!((strength_of(alpha_t(ab, s), ab) - s).abs() < 1e-12);
        }
        let n = normalize([0.3, -0.2, 1.0]);
        for &d in &[[1.0, 0.0], [0.6, 0.8], [-0.28, 0.96]] {
            let t = tangent_of_direction(n, d).unwrap();
            assert!(dot(t, n).abs() < 1e-12);
            let back = direction_of_tangent(n, t);
            assert!(
                (back[0] - d[0]).abs() < 1e-9 && (back[1] - d[1]).abs() < 1e-9,
                "{d:?} → {back:?}"
            );
        }
    }

    /// The fused pass ([`build_chain_aniso`]) makes the chain the two passes make, bit for bit,
    /// with the same report figures, for both error integrals and both objectives (on a
    /// grooved map, where most texels become anisotropic).
    #[test]
    fn the_fused_pass_makes_the_two_passes_chain() {
        use crate::fit::{build_chain_for, FitOptions, Objective};
        let pattern = crate::procedural::Pattern::Grooves {
            period: 8.0,
            tilt_deg: 25.0,
        };
        let level0 = crate::procedural::lobe_map(&pattern, 24, 16, 200.0, 1.0);
        for (error, objective) in [
            (ErrorIntegral::Eq4, Objective::Sampled),
            (ErrorIntegral::Eq3, Objective::Texel),
        ] {
            let opts = FitOptions {
                brdf: Brdf::Ggx,
                error,
                objective,
                ..FitOptions::default()
            };
            let aopts = AnisoOptions {
                error,
                ..AnisoOptions::default()
            };
            let (mut two, two_reports) = build_chain_for::<Ggx>(level0.clone(), &opts, &|_| {});
            let two_aniso = fit_anisotropy(&mut two, &aopts, &|_| {});
            let units = std::sync::atomic::AtomicU64::new(0);
            let (one, one_reports, one_aniso) =
                build_chain_aniso(level0.clone(), &opts, &aopts, &|n| {
                    units.fetch_add(n, std::sync::atomic::Ordering::Relaxed);
                });
            assert_eq!(one.levels, two.levels, "{error:?}");
            assert_eq!(one.aniso, two.aniso, "{error:?}");
            assert_eq!(one.info, two.info);
            assert!(
                one_aniso.iter().any(|r| r.anisotropic_fraction > 0.5),
                "{one_aniso:?}"
            );
            let without_time = |r: &AnisoLevelReport| AnisoLevelReport { seconds: 0.0, ..*r };
            assert_eq!(
                one_aniso.iter().map(without_time).collect::<Vec<_>>(),
                two_aniso.iter().map(without_time).collect::<Vec<_>>()
            );
            let iso = |r: &crate::LevelReport| crate::LevelReport {
                seconds: 0.0,
                ..r.clone()
            };
            assert_eq!(
                one_reports.iter().map(iso).collect::<Vec<_>>(),
                two_reports.iter().map(iso).collect::<Vec<_>>()
            );
            // Progress counts both fits of every texel of levels ≥ 1.
            assert_eq!(units.into_inner(), 2 * crate::fit::work_units(24, 16));
        }
    }

    /// A groove's normals, spread along u: the fitted lobe is stretched along u, with an
    /// error well below the best isotropic lobe's; a footprint of one lobe stays isotropic.
    #[test]
    fn a_grooved_footprint_gets_a_lobe_along_its_spread() {
        // Normals spread evenly over ±0.25 along u, closer than their own width (α ≈ 0.1).
        let comps: Vec<Comp> = (0..11)
            .map(|i| Comp {
                c: Ggx::amplitude(1.0 / 11.0, 1.0, 200.0),
                ..comp([-0.25 + 0.05 * i as f64, 0.0, 1.0], 200.0)
            })
            .collect();
        let prob = GgxProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
        let n = [0.0, 0.0, 1.0];
        // The best isotropic sharpness for this held normal, by a scan.
        let (p_iso, _) = (0..200)
            .map(|i| 2.0 * 1.04f64.powi(i))
            .map(|p| (p, prob.direct_errors(&[(n, p, 1.0)])[0]))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        let fit = fit_texel_aniso(&prob, n, p_iso, 1.0, &AnisoOptions::default());
        assert!(fit.aniso.s > 0.3, "{fit:?}");
        assert!(fit.aniso.d[0].abs() > 0.95, "direction along u: {fit:?}");
        assert!(fit.relative_error < 0.4 * fit.relative_error_iso, "{fit:?}");
        let single = vec![comp([0.0, 0.0, 1.0], 100.0)];
        let prob = GgxProblem::new(&single, ErrorIntegral::Eq4, QuadratureOptions::default());
        let fit = fit_texel_aniso(&prob, n, 100.0, 1.0, &AnisoOptions::default());
        assert_eq!(fit.aniso, Aniso::ISOTROPIC);
        assert_eq!(fit.p, 100.0);
    }

    #[test]
    fn directions_are_made_consistent_and_isotropic_texels_follow_their_neighbours() {
        let a = |d: [f32; 2], s: f32| Aniso { d, s };
        let mut map = AnisoMap {
            width: 3,
            height: 1,
            texels: vec![a([1.0, 0.0], 0.5), a([-1.0, 0.0], 0.5), a([1.0, 0.0], 0.0)],
        };
        map.texels[2].d = [0.0, 1.0];
        make_directions_consistent(&mut map, None);
        assert_eq!(map.texels[1].d, [1.0, 0.0]);
        assert_eq!(map.texels[2].d, [1.0, 0.0]);
        // The first texel, with nothing before it, points into +u.
        let mut map = AnisoMap {
            width: 1,
            height: 1,
            texels: vec![a([-0.6, 0.8], 0.5)],
        };
        make_directions_consistent(&mut map, None);
        assert_eq!(map.texels[0].d, [0.6, -0.8]);
    }
}
