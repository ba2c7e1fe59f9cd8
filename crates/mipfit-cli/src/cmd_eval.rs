//! `mipfit eval NORMAL CHAIN.ktx2`: per-level error of a chain against the level-0 truth, by
//! the independent estimator of `mipfit_core::eval`, beside linear, Toksvig and vMF.

use crate::cmd_fit::ErrorArg;
use crate::exit::Fail;
use crate::material::MaterialArgs;
use crate::output::print;
use crate::progress::note;
use clap::Args;
use mipfit_core::baseline::vmf;
use mipfit_core::eval::{evaluate_chains, EvalOptions, LevelScore};
use mipfit_core::fit::Method;
use mipfit_core::footprint::{level_stats, FootprintStats, LevelPlan};
use mipfit_core::Named;
use mipfit_core::{build_chain, FitOptions, LobeMap, ParamChain};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// The normal map the chain was made from (level-0 truth).
    pub normal: PathBuf,
    /// The chain to score (.ktx2).
    pub chain: PathBuf,
    #[command(flatten)]
    pub material: MaterialArgs,
    /// Error integral to report.
    #[arg(long, value_enum, default_value_t = ErrorArg::Eq4)]
    pub error: ErrorArg,
    /// Most texels scored per level (evenly spread).
    #[arg(long, value_name = "N", default_value_t = 48)]
    pub texels: usize,
    /// Print JSON on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Names of the columns: the chain, then the baselines.
pub const BASELINES: [Method; 3] = [Method::Linear, Method::Toksvig, Method::Vmf];

/// Scores `chain` and the baselines built from `level0`.
pub fn score(level0: &LobeMap, chain: &ParamChain, opts: &EvalOptions) -> Vec<LevelScore> {
    let baselines: Vec<ParamChain> = BASELINES
        .iter()
        .map(|&m| {
            build_chain(
                level0,
                &FitOptions {
                    method: m,
                    ..FitOptions::default()
                },
                &|_| {},
            )
            .0
        })
        .collect();
    let mut all: Vec<&[LobeMap]> = vec![&chain.levels];
    all.extend(baselines.iter().map(|c| c.levels.as_slice()));
    evaluate_chains(level0, &all, opts)
}

/// Median over texels (levels ≥ 1, `r < 0.99`) of the constant `c` in `α'² = α² + c/κ` that
/// the chain's powers imply (SPEC §4: Filament uses 2, its 1.9 release and HDRP ½).
pub fn implied_vmf_constant(level0: &LobeMap, chain: &ParamChain) -> Option<f64> {
    let mut cs = Vec::new();
    let mut prev: Vec<FootprintStats> = Vec::new();
    for level in 1..chain.levels.len() as u32 {
        let plan = LevelPlan::new(level0.width, level0.height, level);
        let stats = level_stats(level0, &plan, (plan.source_level > 0).then_some(&prev[..]));
        for (s, l) in stats.iter().zip(&chain.levels[level as usize].lobes) {
            if s.r() < 0.99 {
                if let Some(c) = vmf::implied_constant(s.p_mean, s.r(), l.p as f64) {
                    if c.is_finite() {
                        cs.push(c);
                    }
                }
            }
        }
        prev = stats;
    }
    if cs.is_empty() {
        return None;
    }
    cs.sort_by(f64::total_cmp);
    Some(cs[cs.len() / 2])
}

pub fn table(method: &str, scores: &[LevelScore]) -> String {
    let mut s =
        String::from("Mean error e/∫T² per level (independent estimator; lower is better)\n");
    s.push_str(&format!(
        "level  size        {:<10} linear     toksvig    vmf        ÷linear  ÷toksvig  ÷vmf\n",
        method
    ));
    for l in scores {
        let e = &l.mean_relative_error;
        let ratio = |b: f64| {
            if b > 0.0 {
                format!("{:.3}", e[0] / b)
            } else {
                "-".into()
            }
        };
        s.push_str(&format!(
            "{:>5}  {:<10}  {:<10.4e} {:<10.4e} {:<10.4e} {:<10.4e} {:<8} {:<9} {}\n",
            l.level,
            format!("{}x{}", l.width, l.height),
            e[0],
            e[1],
            e[2],
            e[3],
            ratio(e[1]),
            ratio(e[2]),
            ratio(e[3])
        ));
    }
    s
}

pub fn scores_json(method: &str, scores: &[LevelScore]) -> serde_json::Value {
    let names = [method, "linear", "toksvig", "vmf"];
    serde_json::Value::Array(
        scores
            .iter()
            .map(|l| {
                let mut m = serde_json::Map::new();
                m.insert("level".into(), l.level.into());
                m.insert("width".into(), l.width.into());
                m.insert("height".into(), l.height.into());
                m.insert("texels_scored".into(), l.texels_scored.into());
                m.insert("binning_delta_sqrt_p".into(), l.binning.into());
                for (j, n) in names.iter().enumerate() {
                    m.insert(
                        (*n).to_string(),
                        serde_json::json!({
                            "mean_error": l.mean_error[j],
                            "mean_relative_error": l.mean_relative_error[j],
                            "max_relative_error": l.max_relative_error[j],
                        }),
                    );
                }
                serde_json::Value::Object(m)
            })
            .collect(),
    )
}

pub fn run(a: &EvalArgs, quiet: bool) -> Result<(), Fail> {
    let chain = mipfit_io::read_chain(&a.chain)?;
    let level0 = a.material.load(&a.normal, quiet)?;
    let c0 = &chain.levels[0];
    if (c0.width, c0.height) != (level0.width, level0.height) {
        return Err(Fail::Invalid(format!(
            "{}: chain is {}x{} but {} is {}x{}",
            a.chain.display(),
            c0.width,
            c0.height,
            a.normal.display(),
            level0.width,
            level0.height
        )));
    }
    let max_dn = c0
        .lobes
        .iter()
        .zip(&level0.lobes)
        .map(|(x, y)| {
            let dn = (0..3)
                .map(|i| (x.n[i] - y.n[i]).abs())
                .fold(0.0f32, f32::max);
            dn.max((x.p / y.p).ln().abs())
        })
        .fold(0.0f32, f32::max);
    if max_dn > 1e-3 {
        note(quiet, &format!("mipfit: warning: {}: level 0 differs from {} (up to {max_dn:.3}); scoring against the normal map", a.chain.display(), a.normal.display()));
    }
    if a.texels == 0 {
        return Err(Fail::Usage("--texels must be at least 1".into()));
    }
    let opts = EvalOptions {
        integral: a.error.into(),
        max_texels: a.texels,
        ..EvalOptions::default()
    };
    note(
        quiet,
        &format!(
            "scoring {} levels ({} texels per level at most)…",
            chain.levels.len() - 1,
            a.texels
        ),
    );
    let scores = score(&level0, &chain, &opts);
    let c = implied_vmf_constant(&level0, &chain);
    let method = chain.info.method.clone();
    if a.json {
        let v = serde_json::json!({
            "normal": a.normal.display().to_string(),
            "chain": a.chain.display().to_string(),
            "method": method,
            "error_integral": opts.integral.name(),
            "implied_vmf_constant": c,
            "levels": scores_json(&method, &scores),
        });
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        ))?;
    } else {
        let mut s = table(&method, &scores);
        if let Some(c) = c {
            s.push_str(&format!("vMF constant implied by the chain's powers (α'² = α² + c/κ): c ≈ {c:.3} (Filament uses 2, HDRP 0.5)\n"));
        }
        print(&s)?;
    }
    Ok(())
}
