//! The chain of a map too large to hold, built band by band in bounded memory.
//!
//! Where a chain's sizes are powers of two, every footprint nests: a coarse texel covers
//! exactly the 2 × 2 texels of the level below, so a band of `T` level-0 rows (`T` a power of
//! two) holds every level-0 texel under the rows of levels `1..=log2 T` above it. The band is
//! built as a chain of its own (its moments, targets and fits), with each level's component
//! budget set by the whole level's size ([`LevelPlan::for_band`]). Under the default
//! objective ([`Objective::Sampled`]) and for the closed forms every texel then depends on its
//! footprint alone, so the band's levels are the whole chain's rows, bit for bit. The bands'
//! coarsest levels (one row each) are assembled into one level, and the levels above it are
//! built whole: they are `T²` times smaller than level 0.
//!
//! The levels leave as rows (`write`), level 0 first in each band, and the distant level is
//! computed on the way ([`DistantStream`]), with the same sums in the same order as
//! [`crate::distant::record`]. So the chain, its metadata and the distant level are those of
//! [`super::build_chain_owned`] followed by `distant::record`, byte for byte (tested), and the
//! memory is that of one band (about `w0 × T` texels of working set) and the assembled level.
//!
//! Not streamed: the patent-literal objective with the init table ([`Objective::Texel`] with
//! [`InitMode::Table`], whose table is sampled across the whole level), the reference fit, and
//! sizes that are not powers of two (their footprints do not nest, and some levels are built
//! from level 0 with fractional weights). [`can_stream`] says which.

use super::{
    build_level, chain_info, FitOptions, InitMode, LevelInputs, LevelReport, Method, Objective,
    ProgressFn,
};
use crate::chain::{level_count, level_size, ChainInfo, LobeMap};
use crate::distant::{DistantLevel, DistantStream};
use crate::footprint::{FootprintStats, LevelPlan};
use crate::lobe::Lobe;
use crate::mip::{box_filter, lobe_texel, Level};
use crate::model::LobeModel;
use crate::target::TargetLevel;
use rayon::prelude::*;

/// `read(y0, rows)` of [`build_chain_streamed`]: level-0 rows `y0..y0 + rows`.
pub type ReadRows<'a, E> = dyn FnMut(u32, u32) -> Result<Vec<Lobe>, E> + 'a;
/// `write(level, lobes)` of [`build_chain_streamed`]: the next whole rows of `level`.
pub type WriteRows<'a, E> = dyn FnMut(u32, &[Lobe]) -> Result<(), E> + 'a;

/// Whether a `width × height` map fitted with `opts` can be built band by band, with the
/// same bytes as the whole-map build (module docs).
pub fn can_stream(width: u32, height: u32, opts: &FitOptions) -> bool {
    let local = opts.method != Method::Fit
        || opts.objective == Objective::Sampled
        || opts.init != InitMode::Table;
    width.is_power_of_two() && height.is_power_of_two() && !opts.reference && local
}

/// Rows per band for a `width × height` map so that a band holds at most `texels` level-0
/// texels: the largest power of two within that, at least 1 and at most `height`.
pub fn band_rows(width: u32, height: u32, texels: u64) -> u32 {
    let most = (texels / width.max(1) as u64).clamp(1, height.max(1) as u64);
    1u32 << (63 - most.leading_zeros())
}

/// What a streamed build gives beside its levels: the chain's metadata (less the input
/// convention and power source), the fitter's reports, and the distant level (already in
/// `info.extra`, as [`crate::distant::record`] puts it).
pub struct Streamed {
    pub info: ChainInfo,
    pub reports: Vec<LevelReport>,
    pub distant: DistantLevel,
}

/// Builds the chain of a `width × height` map band by band (module docs).
///
/// - `read(y0, rows)` gives level-0 rows `y0..y0 + rows` (`width × rows` lobes, row-major);
///   it is called once per band, in order.
/// - `write(level, lobes)` takes the next whole rows of `level`; every level's rows arrive in
///   order, level 0 first within each band, the levels above the bands last.
/// - `band_rows` (a power of two, at most `height`) sets the band; see [`band_rows`].
/// - The distant level is computed for `tolerance`.
///
/// # Errors
/// The first error of `read` or `write`; nothing more is read or written after it.
///
/// # Panics
/// If [`can_stream`] is false, `band_rows` is not a power of two within `height`, or `read`
/// gives the wrong number of lobes.
#[allow(clippy::too_many_arguments)]
pub fn build_chain_streamed<E>(
    width: u32,
    height: u32,
    opts: &FitOptions,
    band_rows: u32,
    tolerance: f64,
    read: &mut ReadRows<'_, E>,
    write: &mut WriteRows<'_, E>,
    progress: ProgressFn<'_>,
) -> Result<Streamed, E> {
    crate::with_model!(opts.brdf, M => build_for::<M, E>(width, height, opts, band_rows, tolerance, read, write, progress))
}

/// Adds a band's report of one level to the level's report (means weighted by texels).
fn add_report(total: &mut LevelReport, band: &LevelReport, width: u32, height: u32) {
    let n_total = total.width as f64 * total.height as f64;
    let n_band = band.width as f64 * band.height as f64;
    let n = n_total + n_band;
    let mean = |a: f64, b: f64| (a * n_total + b * n_band) / n;
    *total = LevelReport {
        level: band.level,
        width: total.width,
        height: total.height + band.height,
        mean_error: mean(total.mean_error, band.mean_error),
        max_error: total.max_error.max(band.max_error),
        mean_relative_error: mean(total.mean_relative_error, band.mean_relative_error),
        max_relative_error: total.max_relative_error.max(band.max_relative_error),
        mean_iterations: mean(total.mean_iterations, band.mean_iterations),
        mean_evaluations: mean(total.mean_evaluations, band.mean_evaluations),
        not_converged: total.not_converged + band.not_converged,
        table_entries: total.table_entries + band.table_entries,
        seconds: total.seconds + band.seconds,
    };
    debug_assert!(total.height <= height && total.width == width);
}

/// The lit values of a level from the level below's, per pair (exact box filter on the
/// whole level's grid: `size0` is `(w0, h0)`, or the band's `(w0, T)`).
fn lit_up(fine: &[Level<1>], size0: (u32, u32), w: u32, h: u32) -> Vec<Level<1>> {
    fine.iter()
        .map(|l| box_filter(l, size0.0, size0.1, w, h))
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn build_for<M: LobeModel, E>(
    w0: u32,
    h0: u32,
    opts: &FitOptions,
    band: u32,
    tolerance: f64,
    read: &mut ReadRows<'_, E>,
    write: &mut WriteRows<'_, E>,
    progress: ProgressFn<'_>,
) -> Result<Streamed, E> {
    let no_step = |_: &M::Problem, _: &Lobe| ();
    build_then::<M, (), E>(
        w0,
        h0,
        opts,
        band,
        tolerance,
        read,
        write,
        &no_step,
        &mut |_, _, _| Ok(None),
        Vec::new(),
        progress,
    )
}

/// What builds one part of a level (a band's rows, or a level above the bands) and passes it
/// on: to the hook, the writer and the distant level.
struct Part<'a, 'h, M: LobeModel, X, E> {
    opts: &'a FitOptions,
    progress: ProgressFn<'a>,
    then: super::TexelStep<'a, M::Problem, X>,
    hook: &'h mut LevelHook<'a, X, E>,
    write: &'h mut WriteRows<'a, E>,
}

impl<M: LobeModel, X: Send, E> Part<'_, '_, M, X, E> {
    /// Builds `level` of `plan` from `input`, hands it on, and lifts the lit values (per
    /// pair) to it on the grid of `size0` (the band's or the whole map's).
    fn level(
        self,
        level: u32,
        plan: &LevelPlan,
        input: LevelInputs<'_>,
        distant: &mut DistantStream,
        lit: &mut Vec<Level<1>>,
        size0: (u32, u32),
    ) -> Result<super::LevelOutput<X>, E> {
        let mut out = build_level::<M, X>(level, plan, input, self.opts, self.progress, self.then);
        let stored = (self.hook)(level, &out.lobes, out.step.take().unwrap_or_default())?;
        let lobes = stored.as_deref().unwrap_or(&out.lobes.lobes);
        (self.write)(level, lobes)?;
        *lit = lit_up(lit, size0, plan.dst_w, plan.dst_h);
        // The distant level sees the lobes as stored.
        let brdf = M::BRDF;
        let texels: Vec<[f32; 5]> = lobes.par_iter().map(|l| lobe_texel(brdf, l)).collect();
        distant.feed(level, &texels, lit);
        Ok(out)
    }
}

/// What a streamed build does with each built part of a level (its rows of a band, or a whole
/// level above the bands; level 0's rows too, with no steps): it takes the level, the lobes
/// built and what the texel step gave for each, and returns the lobes to store instead, if
/// any. Called in the order the rows are written.
pub type LevelHook<'a, X, E> =
    dyn FnMut(u32, &LobeMap, Vec<X>) -> Result<Option<Vec<Lobe>>, E> + 'a;

/// [`build_chain_streamed`] for model `M`, running `then` on every fitted texel (as
/// [`super::build_chain_then`]) and `hook` on every part of a level as it is built; the lobes
/// `hook` returns are the ones written and seen by the distant level, while the next level is
/// built from the fitted ones (as the anisotropic pass does, [`crate::aniso`]). `extra` joins
/// the metadata before the distant level's entries.
#[allow(clippy::too_many_arguments)]
pub(crate) fn build_then<M: LobeModel, X: Send, E>(
    w0: u32,
    h0: u32,
    opts: &FitOptions,
    band: u32,
    tolerance: f64,
    read: &mut ReadRows<'_, E>,
    write: &mut WriteRows<'_, E>,
    then: super::TexelStep<'_, M::Problem, X>,
    hook: &mut LevelHook<'_, X, E>,
    extra: Vec<(String, String)>,
    progress: ProgressFn<'_>,
) -> Result<Streamed, E> {
    assert!(
        can_stream(w0, h0, opts),
        "{w0}x{h0} with these options cannot stream"
    );
    assert!(
        band.is_power_of_two() && band <= h0,
        "a band of {band} rows of {h0}"
    );
    let brdf = M::BRDF;
    let n_levels = level_count(w0, h0);
    let top = band.trailing_zeros();
    let texels = |m: &LobeMap| -> Vec<[f32; 5]> {
        m.lobes.par_iter().map(|l| lobe_texel(brdf, l)).collect()
    };
    let mut distant = DistantStream::new(brdf, w0, h0);
    let mut reports: Vec<LevelReport> = (1..n_levels)
        .map(|l| LevelReport {
            level: l,
            width: level_size(w0, l),
            height: 0,
            ..Default::default()
        })
        .collect();

    // The bands' coarsest level (`top`), assembled: lobes, moments, targets, lit values.
    let mut top_lobes: Vec<Lobe> = Vec::new();
    let mut top_stats: Vec<FootprintStats> = Vec::new();
    let mut top_targets: Vec<TargetLevel> = Vec::new();
    let mut top_lit: Vec<Vec<[f32; 1]>> = vec![Vec::new(); distant.pair_count()];

    for b in 0..h0 / band {
        let lobes = read(b * band, band)?;
        assert_eq!(
            lobes.len(),
            w0 as usize * band as usize,
            "a band of whole rows"
        );
        let level0 = LobeMap {
            width: w0,
            height: band,
            lobes,
        };
        let stored0 = hook(0, &level0, Vec::new())?;
        write(0, stored0.as_deref().unwrap_or(&level0.lobes))?;
        let tex0 = texels(&level0);
        let mut lit: Vec<Level<1>> = distant
            .shade(&tex0)
            .into_iter()
            .map(|texels| Level {
                width: w0,
                height: band,
                texels,
            })
            .collect();
        distant.feed(0, &tex0, &lit);
        drop(tex0);

        let mut finer: Option<LobeMap> = None;
        let mut stats: Vec<FootprintStats> = Vec::new();
        let mut targets: Option<TargetLevel> = None;
        for level in 1..=top {
            let plan = LevelPlan::for_band(w0, h0, band, level);
            let input = LevelInputs {
                level0: &level0,
                finer: finer.as_ref().unwrap_or(&level0),
                stats: &stats,
                targets: targets.as_ref(),
            };
            let run: Part<'_, '_, M, X, E> = Part {
                opts,
                progress,
                then,
                hook: &mut *hook,
                write: &mut *write,
            };
            let out = run.level(level, &plan, input, &mut distant, &mut lit, (w0, band))?;
            add_report(
                &mut reports[level as usize - 1],
                &out.report,
                plan.dst_w,
                level_size(h0, level),
            );
            finer = Some(out.lobes);
            stats = out.stats;
            targets = out.targets;
        }
        if top > 0 {
            top_lobes.extend(finer.expect("a band has levels").lobes);
            top_stats.extend(stats);
            if let Some(t) = targets {
                top_targets.push(t);
            }
        } else {
            top_lobes.extend(level0.lobes);
        }
        for (all, l) in top_lit.iter_mut().zip(lit) {
            all.extend(l.texels);
        }
    }

    // The levels above the bands, whole.
    let (tw, th) = (level_size(w0, top), level_size(h0, top));
    let mut finer = LobeMap {
        width: tw,
        height: th,
        lobes: top_lobes,
    };
    let mut stats = top_stats;
    let mut targets = (!top_targets.is_empty()).then(|| TargetLevel::concat(top_targets, tw, th));
    let mut lit: Vec<Level<1>> = top_lit
        .into_iter()
        .map(|texels| Level {
            width: tw,
            height: th,
            texels,
        })
        .collect();
    // Never read above the bands: every level there is built from the level below.
    let no_level0 = LobeMap {
        width: 0,
        height: 0,
        lobes: Vec::new(),
    };
    for level in top + 1..n_levels {
        let plan = LevelPlan::new(w0, h0, level);
        let level0 = if level == 1 { &finer } else { &no_level0 };
        assert!(
            level == 1 || plan.source_level == level - 1,
            "power-of-two levels nest"
        );
        let input = LevelInputs {
            level0,
            finer: &finer,
            stats: &stats,
            targets: targets.as_ref(),
        };
        let run: Part<'_, '_, M, X, E> = Part {
            opts,
            progress,
            then,
            hook: &mut *hook,
            write: &mut *write,
        };
        let out = run.level(level, &plan, input, &mut distant, &mut lit, (w0, h0))?;
        reports[level as usize - 1] = out.report;
        finer = out.lobes;
        stats = out.stats;
        targets = out.targets;
    }

    let distant = distant.finish(tolerance);
    let mut info = chain_info::<M>(opts);
    info.extra.extend(extra);
    info.extra.extend(crate::distant::to_metadata(&distant));
    Ok(Streamed {
        info,
        reports,
        distant,
    })
}
