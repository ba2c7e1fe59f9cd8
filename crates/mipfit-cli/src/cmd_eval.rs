//! `mipfit eval NORMAL CHAIN.ktx2`: per-level error of a chain against the level-0 truth, by
//! the independent estimator of `mipfit_core::eval`, beside the closed-form baselines of the
//! chain's lobe model.
//!
//! The truth is the chain's own level 0 — the decoded input, powers included — read with the
//! chain's metadata (lobe model, normal convention). `NORMAL` is decoded the way the chain
//! records and must match that level 0: a chain is scored against the map it was made from.
//! Material flags may restate what the chain records; a flag that contradicts it is an error
//! naming both values.

use crate::args::{named, JsonArg};
use crate::exit::Fail;
use crate::material::MaterialArgs;
use crate::output::print;
use crate::progress::note;
use crate::Context;
use clap::Args;
use mipfit_cli::scores::{baseline_chains, ratio_table, score_chains_beside};
use mipfit_core::baseline::vmf;
use mipfit_core::error::ErrorIntegral;
use mipfit_core::eval::{EvalOptions, LevelScore};
use mipfit_core::footprint::{level_stats, FootprintStats, LevelPlan};
use mipfit_core::{level_count, Brdf, LobeMap, Method, Named, ParamChain};
use mipfit_io::{NormalReadOptions, NormalY};
use mipfit_render::image_measure::{
    measure_chains, ImageMode, ImageOptions, ImageReport, MeasuredChain,
};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// The normal map the chain was made from (with --exported: the chain).
    pub normal: PathBuf,
    /// The chain to score (.ktx2).
    #[arg(required_unless_present = "exported")]
    pub chain: Option<PathBuf>,
    /// Score an exported file set (`mipfit export`: OUT.ktx2, OUT.dds or OUT_0.png) against
    /// the chain instead: per level, the normals' angular error and |Δρ| that quantization and
    /// compression added. Takes the chain as the only positional argument.
    #[arg(long, value_name = "FILE")]
    pub exported: Option<PathBuf>,
    #[command(flatten)]
    pub material: MaterialArgs,
    /// Lobe model: may only restate the chain's own (its `mipfit.brdf` metadata), which is
    /// what is scored.
    #[arg(long, value_parser = named::<Brdf>())]
    pub brdf: Option<Brdf>,
    /// Error integral to report.
    #[arg(long, value_parser = named::<ErrorIntegral>(), default_value = "eq4")]
    pub error: ErrorIntegral,
    /// Most texels scored per level (evenly spread).
    #[arg(long, value_name = "N", default_value_t = 48)]
    pub texels: usize,
    /// Also measure what a viewer sees (SPEC §8): relative RMSE and shimmer of images of a
    /// plane, the chain's parameters filtered and shaded per pixel (sampled) and its level ⌊λ⌋
    /// shaded and filtered (tsl), float and 8-bit storage, beside the baselines.
    #[arg(long)]
    pub image: bool,
    #[command(flatten)]
    pub report: JsonArg,
}

/// Largest difference (normal components, log power) between the chain's level 0 and the
/// decoded normal map that still counts as the same input (8-bit decoding is exact to far less).
const SAME_INPUT: f32 = 1e-3;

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

/// The mean-error table of `scores` (the chain in the first column).
pub fn table(method: &str, scores: &[LevelScore], opts: &EvalOptions) -> String {
    let mut s =
        String::from("Mean error e/∫T² per level (independent estimator; lower is better)\n");
    s.push_str(&ratio_table(method, "", scores, opts).to_text());
    s
}

/// The scores as JSON: per level, every column's mean, mean relative and largest relative error.
pub fn scores_json(method: &str, scores: &[LevelScore], opts: &EvalOptions) -> serde_json::Value {
    let names = mipfit_cli::scores::columns(method, opts);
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
                        n.clone(),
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

/// The implied-constant line of the reports (`what`: "the chain's powers", "the fit").
pub fn vmf_constant_line(c: f64, what: &str) -> String {
    format!(
        "vMF constant implied by {what} (α'² = α² + c/κ): c ≈ {c:.3} (Filament uses 2, HDRP 0.5)\n"
    )
}

/// The best baseline (smallest value) of `values` (the chain's first) and the chain's ratio to
/// it, when that is positive.
fn best_baseline(values: &[f64], names: &[Method]) -> (Option<&'static str>, Option<f64>) {
    let best = (1..values.len()).min_by(|&i, &j| values[i].total_cmp(&values[j]));
    match best {
        Some(j) => (
            Some(names[j - 1].name()),
            (values[j] > 0.0).then(|| values[0] / values[j]),
        ),
        None => (None, None),
    }
}

/// One row per mode, storage and figure: the chain's value, its baselines' and the ratio to the
/// best baseline, `(mode, storage, figure, values)`.
fn image_rows(
    r: &ImageReport,
    io: &ImageOptions,
) -> Vec<(ImageMode, usize, &'static str, Vec<f64>)> {
    let mut rows = Vec::new();
    for &mode in ImageMode::ALL {
        for s in 0..io.storages.len() {
            let f: Vec<_> = r.chains.iter().map(|c| c.figures(s, mode)).collect();
            rows.push((mode, s, "rmse", f.iter().map(|f| f.rmse).collect()));
            rows.push((mode, s, "shimmer", f.iter().map(|f| f.shimmer).collect()));
        }
    }
    rows
}

/// The image measure as text: a header naming the scene, then one row per mode, storage and
/// figure (the chain, the baselines, `÷best`: the chain over the best baseline, named).
pub fn image_table(method: &str, r: &ImageReport, io: &ImageOptions, names: &[Method]) -> String {
    let mut s = String::from(
        "\nImage measure (SPEC §8; lower is better): relative RMSE sqrt(Σ(I−G)²/ΣG²), \
         shimmer Σ|ΔI−ΔG|/Σ|G|\n",
    );
    s.push_str(&format!(
        "{} configurations ({} λ × {} footprints × {} light/view pairs), {}-frame pans, \
         {} pixel-frames per chain, mode and storage\n",
        r.configurations,
        io.lambdas.len(),
        io.footprints.len(),
        io.pairs.len(),
        io.frames,
        r.pixels
    ));
    s.push_str(&format!("mode     storage  figure   {method:<11}"));
    for m in names {
        s.push_str(&format!(" {:<11}", m.name()));
    }
    s.push_str(" ÷best\n");
    for (mode, si, figure, values) in image_rows(r, io) {
        s.push_str(&format!(
            "{:<8} {:<8} {:<8}",
            mode.name(),
            io.storages[si].name(),
            figure
        ));
        for v in &values {
            s.push_str(&format!(" {v:<11.4e}"));
        }
        let (best, q) = best_baseline(&values, names);
        match (best, q) {
            (Some(b), Some(q)) => s.push_str(&format!(" {q:.3} ({b})\n")),
            _ => s.push_str(" -\n"),
        }
    }
    s
}

/// The image measure as JSON: the scene, then per mode and storage the chain's figures, the
/// baselines' and the ratio of each figure to the best baseline.
pub fn image_json(r: &ImageReport, io: &ImageOptions, names: &[Method]) -> serde_json::Value {
    let fig = |f: mipfit_render::image_measure::ImageFigures| serde_json::json!({ "rmse": f.rmse, "shimmer": f.shimmer });
    let mut modes = serde_json::Map::new();
    for &mode in ImageMode::ALL {
        let mut storages = serde_json::Map::new();
        for (si, st) in io.storages.iter().enumerate() {
            let f: Vec<_> = r.chains.iter().map(|c| c.figures(si, mode)).collect();
            let mut baselines = serde_json::Map::new();
            for (m, f) in names.iter().zip(&f[1..]) {
                baselines.insert(m.name().into(), fig(*f));
            }
            let mut best = serde_json::Map::new();
            for (figure, values) in [
                ("rmse", f.iter().map(|f| f.rmse).collect::<Vec<_>>()),
                ("shimmer", f.iter().map(|f| f.shimmer).collect()),
            ] {
                let (b, q) = best_baseline(&values, names);
                best.insert(
                    figure.into(),
                    serde_json::json!({ "baseline": b, "ratio": q }),
                );
            }
            let by_footprint: Vec<_> = io
                .footprints
                .iter()
                .enumerate()
                .map(|(fi, fp)| {
                    let f: Vec<_> = r
                        .chains
                        .iter()
                        .map(|c| c.by_footprint[fi][si][mode as usize].figures())
                        .collect();
                    let mut baselines = serde_json::Map::new();
                    for (m, f) in names.iter().zip(&f[1..]) {
                        baselines.insert(m.name().into(), fig(*f));
                    }
                    serde_json::json!({
                        "ratio": fp.ratio,
                        "chain": fig(f[0]),
                        "baselines": baselines,
                    })
                })
                .collect();
            storages.insert(
                st.name().into(),
                serde_json::json!({
                    "chain": fig(f[0]),
                    "baselines": baselines,
                    "best_baseline": best,
                    "by_footprint": by_footprint,
                }),
            );
        }
        modes.insert(mode.name().into(), serde_json::Value::Object(storages));
    }
    serde_json::json!({
        "configurations": r.configurations,
        "pixel_frames": r.pixels,
        "lambdas": io.lambdas,
        "footprints": io.footprints.iter().map(|f| serde_json::json!({"ratio": f.ratio, "angle_deg": f.angle_deg})).collect::<Vec<_>>(),
        "light_view_pairs": io.pairs.len(),
        "frames": io.frames,
        "pan_step_px": io.pan_step,
        "max_screen": io.max_screen,
        "modes": modes,
    })
}

/// `mipfit eval CHAIN --exported FILE`: what the export added, per level.
fn run_exported(a: &EvalArgs, exported: &Path, ctx: &Context) -> Result<(), Fail> {
    if a.chain.is_some() {
        return Err(Fail::Usage(
            "--exported takes one positional argument, the chain: mipfit eval CHAIN.ktx2 --exported FILE".into(),
        ));
    }
    let chain_path = &a.normal;
    let header = mipfit_io::probe_ktx2(chain_path)?;
    mipfit_io::check_memory(
        chain_path,
        format!("scoring an export of the {}", header.describe()),
        4 * header.read_chain_bytes(),
        ctx.max_memory,
    )?;
    let chain = mipfit_io::read_chain(chain_path)?;
    let set = mipfit_export::readback::read_exported(exported)?;
    let levels = mipfit_export::EngineLevel::from_chain(&chain);
    let errors = mipfit_export::readback::compare(&levels, &set)
        .map_err(|m| Fail::Invalid(format!("{}: {m}", exported.display())))?;
    if a.report.json {
        let v = serde_json::json!({
            "chain": chain_path.display().to_string(),
            "exported": exported.display().to_string(),
            "format": set.format.name(),
            "encoding": set.encoding,
            "files": set.files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "levels": errors.iter().map(|e| serde_json::json!({
                "level": e.level, "width": e.width, "height": e.height,
                "mean_angle_deg": e.mean_angle_deg, "max_angle_deg": e.max_angle_deg,
                "mean_abs_roughness": e.mean_abs_roughness, "max_abs_roughness": e.max_abs_roughness,
            })).collect::<Vec<_>>(),
        });
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        ))?;
    } else {
        let mut s = format!(
            "Error the export adds per level: {} ({}) against {}\n",
            exported.display(),
            set.encoding,
            chain_path.display()
        );
        s.push_str("level  size        mean angle°  max angle°  mean |Δρ|  max |Δρ|\n");
        for e in &errors {
            s.push_str(&format!(
                "{:>5}  {:<10}  {:>11.4}  {:>10.4}  {:>9.5}  {:>8.5}\n",
                e.level,
                format!("{}x{}", e.width, e.height),
                e.mean_angle_deg,
                e.max_angle_deg,
                e.mean_abs_roughness,
                e.max_abs_roughness
            ));
        }
        print(&s)?;
    }
    Ok(())
}

pub fn run(a: &EvalArgs, ctx: &Context) -> Result<(), Fail> {
    if let Some(exported) = &a.exported {
        return run_exported(a, exported, ctx);
    }
    let chain_path = a
        .chain
        .as_ref()
        .expect("clap requires CHAIN without --exported");
    if a.texels == 0 {
        return Err(Fail::Usage("--texels must be at least 1".into()));
    }
    a.material.check()?;
    let header = mipfit_io::probe_ktx2(chain_path)?;
    mipfit_io::check_memory(
        chain_path,
        format!("scoring the {}", header.describe()),
        // The chain and its baselines; with --image also the four as sampled textures.
        if a.image { 8 } else { 4 } * header.read_chain_bytes(),
        ctx.max_memory,
    )?;
    let chain = mipfit_io::read_chain(chain_path)?;
    a.material.check_against_chain(chain_path, &chain)?;
    crate::scene_args::check_brdf_against_chain(a.brdf, chain_path, &chain)?;
    // The chain's own convention, unless a flag restated it.
    let y = a
        .material
        .normal_y
        .or(match chain.info.input_convention.as_str() {
            "normal-y=down" => Some(NormalY::Down),
            _ => None,
        })
        .unwrap_or_default();
    a.material.check_memory(&a.normal, false, ctx)?;
    let read = NormalReadOptions {
        y,
        fix_invalid: a.material.fix_invalid,
        ..NormalReadOptions::DEFAULT
    };
    let decoded = mipfit_io::read_normal_map(&a.normal, &read)?;
    for w in &decoded.warnings {
        note(ctx.quiet, &format!("mipfit: warning: {w}"));
    }
    let level0 = &chain.levels[0];
    if (decoded.width, decoded.height) != (level0.width, level0.height) {
        return Err(Fail::Invalid(format!(
            "{}: chain is {}x{} but {} is {}x{}",
            chain_path.display(),
            level0.width,
            level0.height,
            a.normal.display(),
            decoded.width,
            decoded.height
        )));
    }
    let max_dn = level0
        .lobes
        .iter()
        .zip(&decoded.normals)
        .map(|(l, n)| (0..3).map(|i| (l.n[i] - n[i]).abs()).fold(0.0f32, f32::max))
        .fold(0.0f32, f32::max);
    if max_dn > SAME_INPUT {
        return Err(Fail::Invalid(format!(
            "{}: its level 0 differs from {} read as {} (normals up to {max_dn:.3} apart): it was not made from this map",
            chain_path.display(),
            a.normal.display(),
            y.as_convention()
        )));
    }
    let opts = EvalOptions {
        brdf: chain.info.brdf,
        integral: a.error,
        max_texels: a.texels,
        ..EvalOptions::default()
    };
    note(
        ctx.quiet,
        &format!(
            "scoring {} levels ({} texels per level at most)…",
            chain.levels.len() - 1,
            a.texels
        ),
    );
    let baselines = baseline_chains(level0, chain.info.brdf);
    let scores = score_chains_beside(level0, &[&chain], &baselines, &opts);
    let image = if a.image {
        if chain.levels.len() != level_count(level0.width, level0.height) as usize {
            return Err(Fail::Invalid(format!(
                "{}: --image needs a full chain ({} levels), it has {}",
                chain_path.display(),
                level_count(level0.width, level0.height),
                chain.levels.len()
            )));
        }
        note(ctx.quiet, "measuring images (SPEC §8)…");
        let io = ImageOptions::for_brdf(chain.info.brdf);
        let mut all = vec![MeasuredChain::of(&chain)];
        all.extend(baselines.iter().map(|(_, c)| MeasuredChain::of(c)));
        Some((measure_chains(level0, &all, &io), io))
    } else {
        None
    };
    let names: Vec<Method> = baselines.iter().map(|(m, _)| *m).collect();
    let c = (chain.info.brdf == Brdf::BlinnPhong)
        .then(|| implied_vmf_constant(level0, &chain))
        .flatten();
    let method = chain.info.method.clone();
    if a.report.json {
        let v = serde_json::json!({
            "normal": a.normal.display().to_string(),
            "chain": chain_path.display().to_string(),
            "brdf": chain.info.brdf.name(),
            "lobe": if chain.aniso.is_some() { "aniso" } else { "iso" },
            "method": method,
            "power": chain.info.power_source,
            "error_integral": opts.integral.name(),
            "implied_vmf_constant": c,
            "levels": scores_json(&method, &scores, &opts),
        });
        let mut v = v;
        if let Some((r, io)) = &image {
            v["image"] = image_json(r, io, &names);
        }
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        ))?;
    } else {
        let mut s = table(&method, &scores, &opts);
        if let Some(c) = c {
            s.push_str(&vmf_constant_line(c, "the chain's powers"));
        }
        if let Some((r, io)) = &image {
            s.push_str(&image_table(&method, r, io, &names));
        }
        print(&s)?;
    }
    Ok(())
}
