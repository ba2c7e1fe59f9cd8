//! A chain scored beside the closed-form baselines of its lobe model, by the independent
//! estimator (`mipfit eval`, the demo and the quality table build their rows here).

use crate::table::{RatioRow, RatioTable};
use mipfit_core::eval::{evaluate_chains, EvalOptions, LevelScore};
use mipfit_core::{build_chain, Brdf, FitOptions, LobeMap, Method, Named, ParamChain};

/// The closed-form baselines of `brdf` ([`mipfit_core::Brdf::baselines`]) built from
/// `level0`, full chains, in the order reports list them.
pub fn baseline_chains(level0: &LobeMap, brdf: Brdf) -> Vec<(Method, ParamChain)> {
    brdf.baselines()
        .iter()
        .map(|&m| {
            let fit = FitOptions {
                brdf,
                method: m,
                ..FitOptions::default()
            };
            (m, build_chain(level0, &fit, &|_| {}).0)
        })
        .collect()
}

/// Scores `chain` (levels of the same level 0) and, after it, the baselines of `opts.brdf`
/// built from `level0` ([`baseline_chains`]). Every chain is scored on the same directions, so
/// ratios between them are meaningful.
pub fn score_with_baselines(
    level0: &LobeMap,
    chain: &[LobeMap],
    opts: &EvalOptions,
) -> Vec<LevelScore> {
    score_beside(level0, chain, &baseline_chains(level0, opts.brdf), opts)
}

/// [`score_with_baselines`] with baselines already built (`baselines` in
/// [`baseline_chains`]' order).
pub fn score_beside(
    level0: &LobeMap,
    chain: &[LobeMap],
    baselines: &[(Method, ParamChain)],
    opts: &EvalOptions,
) -> Vec<LevelScore> {
    let mut all: Vec<&[LobeMap]> = vec![chain];
    all.extend(baselines.iter().map(|(_, c)| c.levels.as_slice()));
    evaluate_chains(level0, &all, opts)
}

/// [`score_beside`] for chains that may hold anisotropic lobes (`--lobe aniso`), all scored in
/// one call (so on the same directions: ratios between them are meaningful), each as the lobe
/// it holds ([`mipfit_core::eval::evaluate_chains_aniso`]).
pub fn score_chains(
    level0: &LobeMap,
    chains: &[&ParamChain],
    opts: &EvalOptions,
) -> Vec<LevelScore> {
    let levels: Vec<&[LobeMap]> = chains.iter().map(|c| c.levels.as_slice()).collect();
    let aniso: Vec<Option<&[mipfit_core::aniso::AnisoMap]>> =
        chains.iter().map(|c| c.aniso.as_deref()).collect();
    mipfit_core::eval::evaluate_chains_aniso(level0, &levels, &aniso, opts)
}

/// [`score_chains`] of `chain` and, after it, `baselines`.
pub fn score_chains_beside(
    level0: &LobeMap,
    chains: &[&ParamChain],
    baselines: &[(Method, ParamChain)],
    opts: &EvalOptions,
) -> Vec<LevelScore> {
    let all: Vec<&ParamChain> = chains
        .iter()
        .copied()
        .chain(baselines.iter().map(|(_, c)| c))
        .collect();
    score_chains(level0, &all, opts)
}

/// The column names of [`score_with_baselines`]'s scores: `name`, then the baselines'.
pub fn columns(name: &str, opts: &EvalOptions) -> Vec<String> {
    let mut v = vec![name.to_string()];
    v.extend(opts.brdf.baselines().iter().map(|m| m.name().to_string()));
    v
}

/// The scores as a table of mean relative errors (`group` names the map in Markdown).
pub fn ratio_table(
    name: &str,
    group: &str,
    scores: &[LevelScore],
    opts: &EvalOptions,
) -> RatioTable {
    RatioTable {
        columns: columns(name, opts),
        key: "level".into(),
        rows: scores
            .iter()
            .enumerate()
            .map(|(i, s)| RatioRow {
                group: if i == 0 {
                    group.to_string()
                } else {
                    String::new()
                },
                key: s.level.to_string(),
                size: (s.width, s.height),
                values: s.mean_relative_error.clone(),
            })
            .collect(),
    }
}
