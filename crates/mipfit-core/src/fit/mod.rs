//! The patent's non-linearly optimized MIP chain: fit every texel of every level ≥ 1, fine to
//! coarse, so that it shades like the average of the level-0 lobes under it.
//!
//! Based on: US 7,973,799 B2 FIG. 3 block 16, FIG. 6, claims 1–9; SPEC §2 B.
//!
//! Per level: (1) aggregate the footprint moments and the compact target mixtures
//! ([`crate::footprint`], [`crate::target`]); (2) fit the ≈5% table texels from the standard
//! start and build the initial-guess table ([`init_table`]); (3) fit every texel from the best
//! of its candidate starts ([`texel`]). With `InitMode::Table` (default) the candidates are the
//! table's answer, the fitted lobes of the level below under the footprint (the patent's
//! fine-to-coarse order, offered as starts), the closed-form baselines (linear, Toksvig, vMF)
//! and the target's strongest components ([`footprint_starts`]); BFGS only lowers the error of its start, so the fit is never worse than those
//! baselines under the fitter's error. `InitMode::Toksvig` and `InitMode::Standard` start from
//! that one lobe alone, for comparison.
//!
//! [`Objective::Sampled`] (the default) holds every coarse texel's normal at the footprint's
//! box-filtered normal and fits the sharpness alone; [`Objective::Texel`] is the patent's
//! per-texel optimum over both (ARCHITECTURE.md "The fit", "Objective").
//!
//! Deterministic: every texel is computed independently from the previous level, in parallel
//! with rayon, and statistics are reduced in texel order afterwards.

pub mod bfgs;
pub mod init_table;
pub mod reference;
pub mod streamed;
pub mod texel;

use crate::chain::{level_count, level_size, ChainInfo, LobeMap, ParamChain};
use crate::error::{ErrorIntegral, QuadratureOptions, TexelError};
use crate::footprint::{level_stats, FootprintStats, LevelPlan};
use crate::lobe::{narrow, normalize, widen, Lobe};
use crate::model::{Brdf, LobeModel};
use crate::names::Named;
use crate::target::{Source, TargetLevel};
use bfgs::BfgsOptions;
use init_table::{is_sample, Answer, FootprintFrame, InitTable};
use rayon::prelude::*;
use texel::{fit_texel, fit_texel_sharpness, KMode, LobeParams, TexelFit};

/// How coarse levels are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// The patent's per-texel fit (default).
    #[default]
    Fit,
    /// Eq. 2: normalized mean normal, mean power.
    Linear,
    /// Toksvig 2005.
    Toksvig,
    /// vMF / Filament `roughness-prefilter`.
    Vmf,
    /// CLEAN (isotropic LEAN).
    Clean,
    /// GGX: vMF with `α'² = α² + 1/(2κ)`, Filament 1.9 and Unity HDRP
    /// ([`crate::baseline::ggx::vmf_half`]).
    VmfHalf,
    /// GGX: Godot's roughness limiter, `ρ'² = ρ² + min(0.75/κ, 0.16)`
    /// ([`crate::baseline::ggx::godot`]).
    Godot,
    /// GGX: EA's `ρ' = (ρ⁴ + 1/κ)^{1/4}` ([`crate::baseline::ggx::ea`]).
    Ea,
}

impl Named for Method {
    const ALL: &'static [Method] = &[
        Method::Fit,
        Method::Linear,
        Method::Toksvig,
        Method::Vmf,
        Method::Clean,
        Method::VmfHalf,
        Method::Godot,
        Method::Ea,
    ];

    /// Name used on the command line and in KTX2 metadata.
    fn name(self) -> &'static str {
        match self {
            Method::Fit => "fit",
            Method::Linear => "linear",
            Method::Toksvig => "toksvig",
            Method::Vmf => "vmf",
            Method::Clean => "clean",
            Method::VmfHalf => "vmf-half",
            Method::Godot => "godot",
            Method::Ea => "ea",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Method::Fit => "the patent's per-texel non-linear fit (default)",
            Method::Linear => "eq. 2: mean normal, mean power (what a GPU does)",
            Method::Toksvig => "Toksvig 2005",
            Method::Vmf => "von Mises-Fisher, as Filament's roughness-prefilter",
            Method::Clean => "CLEAN: isotropic Gaussian of slope moments",
            Method::VmfHalf => "GGX: vMF with 1/(2κ) (Filament 1.9, Unity HDRP)",
            Method::Godot => "GGX: Godot's roughness limiter, ρ² + min(0.75/κ, 0.16)",
            Method::Ea => "GGX: EA's (ρ⁴ + 1/κ)^¼",
        }
    }
}

/// Where the fit of each texel starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum InitMode {
    /// The patent's table, plus the previous level's answers and the closed-form baselines.
    #[default]
    Table,
    /// Toksvig's lobe alone.
    Toksvig,
    /// The linear lobe alone (the patent's "standard initial guess").
    Standard,
}

impl Named for InitMode {
    const ALL: &'static [InitMode] = &[InitMode::Table, InitMode::Toksvig, InitMode::Standard];

    fn name(self) -> &'static str {
        match self {
            InitMode::Table => "table",
            InitMode::Toksvig => "toksvig",
            InitMode::Standard => "standard",
        }
    }

    fn help(self) -> &'static str {
        match self {
            InitMode::Table => "the patent's table of precise fits on 5% of each level, plus the level below's answers and the closed-form baselines as candidate starts (default)",
            InitMode::Toksvig => "start every texel from Toksvig's lobe",
            InitMode::Standard => "start every texel from the linear lobe (the patent's \"standard initial guess\")",
        }
    }
}

/// What the fit of a coarse texel minimizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Objective {
    /// What the viewer sees when a GPU samples the chain (default): the normal is the
    /// footprint's box-filtered normal, the one the sampler's own blending of the level below
    /// reproduces, and only the sharpness is fitted to the footprint (eq. 4 or eq. 3 over
    /// `ln p`). Per-texel optimal normals sit on one mode of a bimodal footprint and flip from
    /// texel to texel; interpolated by the sampler they shade worse than the closed forms
    /// (docs/quality.md, "Objectives").
    #[default]
    Sampled,
    /// The patent's per-texel optimum: normal and sharpness both fitted.
    Texel,
}

impl Named for Objective {
    const ALL: &'static [Objective] = &[Objective::Sampled, Objective::Texel];

    fn name(self) -> &'static str {
        match self {
            Objective::Sampled => "sampled",
            Objective::Texel => "texel",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Objective::Sampled => "what a GPU's sampler shows: the box-filtered normal, the sharpness fitted to the footprint (default)",
            Objective::Texel => "the patent's per-texel optimum: normal and sharpness fitted",
        }
    }
}

/// Options of [`build_chain`]. `Default` gives the documented defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// The lobe model (default Blinn-Phong).
    pub brdf: Brdf,
    pub method: Method,
    /// What the fit minimizes (default [`Objective::Sampled`]).
    pub objective: Objective,
    /// Error integral minimized (default eq. 4).
    pub error: ErrorIntegral,
    pub init: InitMode,
    /// Fit `k` too (default: `k` is the footprint mean of `k_i`).
    pub fit_k: bool,
    /// Fraction of each level fitted precisely for the table (default 0.05).
    pub table_fraction: f64,
    pub quadrature: QuadratureOptions,
    pub bfgs: BfgsOptions,
    /// Fit the patent's way instead ([`reference`](mod@reference)): eq. 3 by 4-D quadrature, numeric
    /// gradients, standard start. Orders of magnitude slower; for benchmarks.
    pub reference: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            brdf: Brdf::BlinnPhong,
            method: Method::Fit,
            objective: Objective::Sampled,
            error: ErrorIntegral::Eq4,
            init: InitMode::Table,
            fit_k: false,
            table_fraction: 0.05,
            quadrature: QuadratureOptions::default(),
            bfgs: BfgsOptions::default(),
            reference: false,
        }
    }
}

/// What happened at one level.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LevelReport {
    pub level: u32,
    pub width: u32,
    pub height: u32,
    /// Mean and largest error `e` (the fitter's own estimate; `mipfit eval` measures
    /// independently). Zero for baselines, which are not evaluated here.
    pub mean_error: f64,
    pub max_error: f64,
    /// Mean and largest `e / ∫T²`.
    pub mean_relative_error: f64,
    pub max_relative_error: f64,
    pub mean_iterations: f64,
    /// Mean number of accurate error evaluations per texel.
    pub mean_evaluations: f64,
    pub not_converged: usize,
    pub table_entries: usize,
    /// Wall-clock seconds spent on the level (targets, table and fits).
    pub seconds: f64,
}

/// Progress of a long build: called with the number of texels just finished. Must be cheap
/// and thread-safe.
pub type ProgressFn<'a> = &'a (dyn Fn(u64) + Sync);

/// Total number of texels in levels ≥ 1 (the units of progress).
pub fn work_units(width: u32, height: u32) -> u64 {
    (1..level_count(width, height))
        .map(|l| level_size(width, l) as u64 * level_size(height, l) as u64)
        .sum()
}

/// Builds the whole chain of `level0` with `opts.method` (clones `level0` into the chain; see
/// [`build_chain_owned`] to move it instead).
///
/// `level0` must hold unit normals and positive powers (as `mipfit-io` decodes them).
pub fn build_chain(
    level0: &LobeMap,
    opts: &FitOptions,
    progress: ProgressFn<'_>,
) -> (ParamChain, Vec<LevelReport>) {
    build_chain_owned(level0.clone(), opts, progress)
}

/// [`build_chain`] that moves `level0` into the chain (`chain.levels[0]`), so that a large map
/// is held once.
///
/// # Panics
/// If `opts.method` is not defined for `opts.brdf` ([`Brdf::supports`]), or `opts.reference`
/// is set for a model other than Blinn-Phong (the patent-literal fit is Blinn-Phong's).
pub fn build_chain_owned(
    level0: LobeMap,
    opts: &FitOptions,
    progress: ProgressFn<'_>,
) -> (ParamChain, Vec<LevelReport>) {
    crate::with_model!(opts.brdf, M => build_chain_for::<M>(level0, opts, progress))
}

/// [`build_chain_owned`] for the lobe model `M` (`opts.brdf` is ignored).
pub fn build_chain_for<M: LobeModel>(
    level0: LobeMap,
    opts: &FitOptions,
    progress: ProgressFn<'_>,
) -> (ParamChain, Vec<LevelReport>) {
    let (chain, reports, _) = build_chain_then::<M, ()>(level0, opts, progress, &|_, _| ());
    (chain, reports)
}

/// A step run on each fitted texel of levels ≥ 1 right after its fit, with the texel's error
/// function (its quadrature nodes already built) and its lobe as the chain stores it.
pub type TexelStep<'a, P, X> = &'a (dyn Fn(&P, &Lobe) -> X + Sync);

/// [`build_chain_for`], running `then` on every texel of levels ≥ 1 as soon as it is fitted;
/// returns what it gave, per level ≥ 1 in texel order (empty for a closed-form
/// `opts.method` and for `opts.reference`, where no error function is built). The chain is
/// [`build_chain_for`]'s whatever `then` does. The anisotropic fit runs this way
/// ([`crate::aniso::build_chain_aniso`]), so that each texel's quadrature nodes are built once
/// for both fits.
pub fn build_chain_then<M: LobeModel, X: Send>(
    level0: LobeMap,
    opts: &FitOptions,
    progress: ProgressFn<'_>,
    then: TexelStep<'_, M::Problem, X>,
) -> (ParamChain, Vec<LevelReport>, Vec<Vec<X>>) {
    assert!(
        opts.method == Method::Fit || M::closed_form(opts.method).is_some(),
        "{} is not defined for {}",
        opts.method.name(),
        M::BRDF.name()
    );
    assert!(
        !opts.reference || M::BRDF == Brdf::BlinnPhong,
        "the patent-literal fit is Blinn-Phong's"
    );
    let (w0, h0) = (level0.width, level0.height);
    let n_levels = level_count(w0, h0);
    // Levels ≥ 1; level 0 joins them at the end (it is borrowed throughout).
    let mut levels: Vec<LobeMap> = Vec::with_capacity(n_levels as usize);
    let mut reports = Vec::new();
    let mut steps = Vec::new();
    let mut prev_stats: Vec<FootprintStats> = Vec::new();
    let mut prev_targets: Option<TargetLevel> = None;
    for level in 1..n_levels {
        let plan = LevelPlan::new(w0, h0, level);
        let finer = if level == 1 {
            &level0
        } else {
            &levels[level as usize - 2]
        };
        let out = build_level::<M, X>(
            level,
            &plan,
            LevelInputs {
                level0: &level0,
                finer,
                stats: &prev_stats,
                targets: prev_targets.as_ref(),
            },
            opts,
            progress,
            then,
        );
        levels.push(out.lobes);
        reports.push(out.report);
        steps.extend(out.step);
        prev_stats = out.stats;
        prev_targets = out.targets;
    }
    levels.insert(0, level0);
    let info = chain_info::<M>(opts);
    (
        ParamChain {
            levels,
            info,
            aniso: None,
        },
        reports,
        steps,
    )
}

/// How a chain fitted with `opts` under model `M` was made (its KTX2 metadata, less the input
/// convention and the power source, which the caller knows).
pub fn chain_info<M: LobeModel>(opts: &FitOptions) -> ChainInfo {
    ChainInfo {
        brdf: M::BRDF,
        method: opts.method.name().to_string(),
        error_integral: if opts.method == Method::Fit {
            opts.error.name().to_string()
        } else {
            "none".to_string()
        },
        input_convention: String::new(),
        power_source: String::new(),
        extra: if opts.method == Method::Fit && !opts.reference {
            vec![("objective".to_string(), opts.objective.name().to_string())]
        } else {
            Vec::new()
        },
    }
}

/// What one level is built from: level 0, the level below's lobes (`finer`; level 0 at level
/// 1), and the level below's footprint moments and targets (empty and `None` at level 1).
pub(crate) struct LevelInputs<'a> {
    pub level0: &'a LobeMap,
    pub finer: &'a LobeMap,
    pub stats: &'a [FootprintStats],
    pub targets: Option<&'a TargetLevel>,
}

/// One built level: its lobes and report, what the next level is built from (its moments, and
/// its targets for a fitted method), and what the texel step gave.
pub(crate) struct LevelOutput<X> {
    pub lobes: LobeMap,
    pub report: LevelReport,
    pub stats: Vec<FootprintStats>,
    pub targets: Option<TargetLevel>,
    pub step: Option<Vec<X>>,
}

/// Builds level `level` of `plan` (a whole level, or a band of one: [`streamed`]): footprint
/// moments, then the closed form, or the targets and the fit.
pub(crate) fn build_level<M: LobeModel, X: Send>(
    level: u32,
    plan: &LevelPlan,
    input: LevelInputs<'_>,
    opts: &FitOptions,
    progress: ProgressFn<'_>,
    then: TexelStep<'_, M::Problem, X>,
) -> LevelOutput<X> {
    let started = std::time::Instant::now();
    let stats = level_stats(
        input.level0,
        plan,
        (plan.source_level > 0).then_some(input.stats),
    );
    let (lobes, report, targets, step) = if let Some(lobe_of) = M::closed_form(opts.method) {
        let lobes: Vec<Lobe> = stats.par_iter().map(lobe_of).collect();
        progress(lobes.len() as u64);
        let report = LevelReport {
            level,
            width: plan.dst_w,
            height: plan.dst_h,
            ..Default::default()
        };
        (lobes, report, None, None)
    } else {
        let source = match (input.targets, plan.source_level) {
            (Some(t), s) if s > 0 => Source::Level(t),
            _ => Source::Level0(input.level0),
        };
        let targets = TargetLevel::build::<M>(plan, source);
        let (lobes, report, step) = fit_level::<M, X>(
            level,
            plan,
            &stats,
            &targets,
            input.finer,
            opts,
            progress,
            then,
        );
        (lobes, report, Some(targets), step)
    };
    LevelOutput {
        lobes: LobeMap {
            width: plan.dst_w,
            height: plan.dst_h,
            lobes,
        },
        report: LevelReport {
            seconds: started.elapsed().as_secs_f64(),
            ..report
        },
        stats,
        targets,
        step,
    }
}

/// The starts every texel is offered under `InitMode::Table`, besides the table's answer and
/// the level below's answers: the closed-form baselines (linear = the patent's standard start,
/// Toksvig, vMF) and the target's strongest components (up to four, strongest first; for a
/// footprint of a few distinct lobes the best single lobe often sits on one of them, a minimum
/// that a start at the mean normal cannot reach). A component start takes the power whose peak
/// `k p` matches the target's value there, so that a half-height spike is offered as a
/// half-height lobe.
pub fn footprint_starts<M: LobeModel>(s: &FootprintStats, problem: &M::Problem) -> Vec<LobeParams> {
    let comps = problem.comps();
    let mut starts: Vec<LobeParams> = M::BASELINES
        .iter()
        .map(|&b| {
            params(&M::closed_form(b)
                .expect("a model's baselines are closed forms")(
                s
            ))
        })
        .collect();
    let mut idx: Vec<usize> = (0..comps.len()).collect();
    idx.sort_by(|&a, &b| {
        comps[b]
            .energy::<M>()
            .total_cmp(&comps[a].energy::<M>())
            .then(a.cmp(&b))
    });
    let k = s.k_mean.max(1e-12);
    for &j in idx.iter().take(4) {
        let p = M::sharpness_of_peak(problem.target(comps[j].n) / k);
        let c = LobeParams { n: comps[j].n, p };
        if !starts.contains(&c) {
            starts.push(c);
        }
    }
    starts
}

fn params(l: &Lobe) -> LobeParams {
    LobeParams {
        n: widen(l.n),
        p: l.p as f64,
    }
}

/// One level's fit: its lobes, its report, and what `then` gave for each texel (`None` for
/// the reference fit, which calls no step).
#[allow(clippy::too_many_arguments)]
fn fit_level<M: LobeModel, X: Send>(
    level: u32,
    plan: &LevelPlan,
    stats: &[FootprintStats],
    targets: &TargetLevel,
    finer: &LobeMap,
    opts: &FitOptions,
    progress: ProgressFn<'_>,
    then: TexelStep<'_, M::Problem, X>,
) -> (Vec<Lobe>, LevelReport, Option<Vec<X>>) {
    let problem = |i: usize| M::problem(&targets.get(i), opts.error, opts.quadrature);
    let k_mode = |s: &FootprintStats| {
        if opts.fit_k {
            KMode::Fit
        } else {
            KMode::Fixed(s.k_mean)
        }
    };
    let linear = M::closed_form(M::BASELINES[0]).expect("the linear filter");
    let toksvig = M::closed_form(Method::Toksvig);
    let standard = |s: &FootprintStats| params(&linear(s));

    if opts.reference {
        let fits: Vec<TexelFit> = (0..plan.len())
            .into_par_iter()
            .map(|i| {
                let f = reference::fit_texel_reference(
                    &targets.get(i),
                    standard(&stats[i]),
                    stats[i].k_mean,
                    &opts.bfgs,
                );
                progress(1);
                f
            })
            .collect();
        let (lobes, report) = summarize(level, plan, &fits, 0);
        return (lobes, report, None);
    }

    // (2) Precise fits from the standard start on ≈5% of the texels, and the table.
    let mut table = InitTable::default();
    // The precise fits of the table's texels, by texel index (sorted).
    let mut sample_fits: Vec<(usize, TexelFit)> = Vec::new();
    let sampled = opts.objective == Objective::Sampled;
    if opts.init == InitMode::Table && !sampled {
        let samples: Vec<usize> = (0..plan.len())
            .filter(|&i| is_sample(i, opts.table_fraction))
            .collect();
        let fits: Vec<TexelFit> = samples
            .par_iter()
            .map(|&i| {
                fit_texel(
                    &problem(i),
                    &[standard(&stats[i])],
                    k_mode(&stats[i]),
                    &opts.bfgs,
                )
            })
            .collect();
        let mut entries = Vec::with_capacity(samples.len());
        for (&i, f) in samples.iter().zip(&fits) {
            let frame = FootprintFrame::new(&stats[i]);
            entries.push((frame, Answer::of_fit(&frame, LobeParams { n: f.n, p: f.p })));
            sample_fits.push((i, *f));
        }
        table = InitTable::from_entries(&entries);
    }

    // (3) Every texel from its best candidate start.
    let (fits, step): (Vec<TexelFit>, Vec<X>) = (0..plan.len())
        .into_par_iter()
        .map(|i| {
            let s = &stats[i];
            let prob = problem(i);
            let mut starts: Vec<LobeParams> = Vec::with_capacity(8);
            match opts.init {
                InitMode::Standard => starts.push(standard(s)),
                InitMode::Toksvig => starts
                    .push(params(&toksvig.expect(
                        "InitMode::Toksvig needs a model with Toksvig's filter",
                    )(s))),
                InitMode::Table => {
                    // Baselines first: `fit_texel` also scores the first three accurately.
                    starts.extend(footprint_starts::<M>(s, &prob));
                    if let Some(a) = table.nearest(&FootprintFrame::new(s)) {
                        starts.push(a.apply(&FootprintFrame::new(s)));
                    }
                    let (x, y) = (
                        (i % plan.dst_w as usize) as u32,
                        (i / plan.dst_w as usize) as u32,
                    );
                    // The answers of the level below (at level 1 these are the inputs, already
                    // offered as the target's components).
                    let children: &[(u32, u32)] = if level >= 2 {
                        &[(0, 0), (1, 0), (0, 1), (1, 1)]
                    } else {
                        &[]
                    };
                    for &(dx, dy) in children {
                        let fx = (2 * x + dx).min(finer.width - 1);
                        let fy = (2 * y + dy).min(finer.height - 1);
                        let c = params(&finer.get(fx, fy));
                        if !starts.contains(&c) {
                            starts.push(c);
                        }
                    }
                }
            }
            let mut f = if let [only] = prob.comps() {
                // A homogeneous footprint (one distinct lobe): that lobe is the exact answer.
                TexelFit {
                    n: only.n,
                    p: only.p,
                    k: only.c / M::amplitude(1.0, 1.0, only.p),
                    error: 0.0,
                    relative_error: 0.0,
                    iterations: 0,
                    evaluations: 0,
                    converged: true,
                }
            } else if sampled {
                // The linear filter's normal (the first start) is held; the baselines'
                // sharpnesses are scored accurately, walked outwards from the travelled answer.
                let mut held = vec![standard(s)];
                held.extend(starts.iter().copied());
                fit_texel_sharpness(&prob, &held, 1 + M::BASELINES.len(), k_mode(s), &opts.bfgs)
            } else {
                fit_texel(&prob, &starts, k_mode(s), &opts.bfgs)
            };
            if let Ok(j) = sample_fits.binary_search_by_key(&i, |s| s.0) {
                let sf = sample_fits[j].1;
                if sf.error < f.error {
                    f = sf;
                }
            }
            progress(1);
            let x = then(&prob, &stored_lobe(&f));
            (f, x)
        })
        .unzip();

    let (lobes, report) = summarize(level, plan, &fits, table.len());
    (lobes, report, Some(step))
}

/// A texel's fit as the chain stores it.
fn stored_lobe(f: &TexelFit) -> Lobe {
    Lobe {
        n: narrow(normalize(f.n)),
        k: f.k as f32,
        p: f.p as f32,
    }
}

fn summarize(
    level: u32,
    plan: &LevelPlan,
    fits: &[TexelFit],
    table_entries: usize,
) -> (Vec<Lobe>, LevelReport) {
    let lobes: Vec<Lobe> = fits.iter().map(stored_lobe).collect();
    let n = fits.len().max(1) as f64;
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    let report = LevelReport {
        level,
        width: plan.dst_w,
        height: plan.dst_h,
        mean_error: fits.iter().map(|f| f.error).sum::<f64>() / n,
        max_error: fits.iter().map(|f| f.error).fold(0.0, f64::max),
        mean_relative_error: fits.iter().map(|f| finite(f.relative_error)).sum::<f64>() / n,
        max_relative_error: fits
            .iter()
            .map(|f| finite(f.relative_error))
            .fold(0.0, f64::max),
        mean_iterations: fits.iter().map(|f| f.iterations as f64).sum::<f64>() / n,
        mean_evaluations: fits.iter().map(|f| f.evaluations as f64).sum::<f64>() / n,
        not_converged: fits.iter().filter(|f| !f.converged).count(),
        table_entries,
        seconds: 0.0,
    };
    (lobes, report)
}
