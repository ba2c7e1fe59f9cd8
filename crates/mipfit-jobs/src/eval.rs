//! `mipfit eval`'s report: a chain scored per level by the independent estimator
//! (`mipfit_core::eval`) beside the closed-form baselines of its lobe model, and optionally
//! the image measure (SPEC §8), as text and as the JSON of `mipfit eval --json` (also what
//! the Python package's `mipfit.eval` returns).
//!
//! The caller checks that the chain was made from `level0` (the CLI and Python both do, with
//! the same rule and message: [`check_same_input`]).

use crate::scores::{baseline_chains, ratio_table, score_chains_beside};
use mipfit_core::baseline::vmf;
use mipfit_core::eval::{EvalOptions, LevelScore};
use mipfit_core::footprint::{level_stats, FootprintStats, LevelPlan};
use mipfit_core::{level_count, Brdf, LobeMap, Method, Named, ParamChain};
use mipfit_render::image_measure::{
    measure_chains, ImageMode, ImageOptions, ImageReport, MeasuredChain,
};

/// Largest difference (normal components) between the chain's level 0 and the decoded normal
/// map that still counts as the same input (8-bit decoding is exact to far less).
pub const SAME_INPUT: f32 = 1e-3;

/// `Err(message)` unless `normals` (decoded from `normal_name`, read as `convention`) are the
/// chain's level 0 (`chain_name`): same size, normals within [`SAME_INPUT`].
pub fn check_same_input(
    chain_name: &str,
    level0: &LobeMap,
    normal_name: &str,
    convention: &str,
    (width, height): (u32, u32),
    normals: &[[f32; 3]],
) -> Result<(), String> {
    if (width, height) != (level0.width, level0.height) {
        return Err(format!(
            "{chain_name}: chain is {}x{} but {normal_name} is {width}x{height}",
            level0.width, level0.height
        ));
    }
    let max_dn = level0
        .lobes
        .iter()
        .zip(normals)
        .map(|(l, n)| (0..3).map(|i| (l.n[i] - n[i]).abs()).fold(0.0f32, f32::max))
        .fold(0.0f32, f32::max);
    if max_dn > SAME_INPUT {
        return Err(format!(
            "{chain_name}: its level 0 differs from {normal_name} read as {convention} (normals up to {max_dn:.3} apart): it was not made from this map"
        ));
    }
    Ok(())
}

/// A chain scored beside its baselines ([`evaluate`]).
pub struct EvalReport {
    pub method: String,
    pub opts: EvalOptions,
    pub scores: Vec<LevelScore>,
    /// The baselines, in the order of the scores' columns after the chain.
    pub baselines: Vec<Method>,
    /// Blinn-Phong: [`implied_vmf_constant`].
    pub implied_vmf_constant: Option<f64>,
    /// The image measure and its options, when asked for.
    pub image: Option<(ImageReport, ImageOptions)>,
}

/// Scores `chain` (made from `level0`, its own level 0) beside its lobe model's baselines
/// under `opts` (its `brdf` must be the chain's), and with `image` measures images too.
///
/// # Errors
/// `image` on a chain that is not full (one level per halving down to 1×1).
pub fn evaluate(chain: &ParamChain, opts: &EvalOptions, image: bool) -> Result<EvalReport, String> {
    let level0 = &chain.levels[0];
    let baselines = baseline_chains(level0, chain.info.brdf);
    let scores = score_chains_beside(level0, &[chain], &baselines, opts);
    let image = if image {
        Some(measure_images(chain, &baselines)?)
    } else {
        None
    };
    Ok(EvalReport {
        method: chain.info.method.clone(),
        opts: *opts,
        scores,
        baselines: baselines.iter().map(|(m, _)| *m).collect(),
        implied_vmf_constant: (chain.info.brdf == Brdf::BlinnPhong)
            .then(|| implied_vmf_constant(level0, chain))
            .flatten(),
        image,
    })
}

/// The image measure (SPEC §8) of `chain` and then each of `baselines` (its lobe model's
/// closed forms, [`baseline_chains`]), with the options it ran under.
///
/// # Errors
/// A chain that is not full (one level per halving down to 1×1).
pub fn measure_images(
    chain: &ParamChain,
    baselines: &[(Method, ParamChain)],
) -> Result<(ImageReport, ImageOptions), String> {
    let level0 = &chain.levels[0];
    let full = level_count(level0.width, level0.height) as usize;
    if chain.levels.len() != full {
        return Err(format!(
            "image measure needs a full chain ({full} levels), it has {}",
            chain.levels.len()
        ));
    }
    let io = ImageOptions::for_brdf(chain.info.brdf);
    let mut all = vec![MeasuredChain::of(chain)];
    all.extend(baselines.iter().map(|(_, c)| MeasuredChain::of(c)));
    Ok((measure_chains(level0, &all, &io), io))
}

impl EvalReport {
    /// `mipfit eval --json`: `normal` and `chain` name the inputs.
    pub fn to_json(&self, normal: &str, chain_name: &str, chain: &ParamChain) -> serde_json::Value {
        let mut v = serde_json::json!({
            "normal": normal,
            "chain": chain_name,
            "brdf": chain.info.brdf.name(),
            "lobe": if chain.aniso.is_some() { "aniso" } else { "iso" },
            "method": self.method,
            "power": chain.info.power_source,
            "error_integral": self.opts.integral.name(),
            "implied_vmf_constant": self.implied_vmf_constant,
            "levels": scores_json(&self.method, &self.scores, &self.opts),
        });
        if let Some((r, io)) = &self.image {
            v["image"] = image_json(r, io, &self.baselines);
        }
        v
    }

    /// `mipfit eval`'s text: the per-level table, the implied constant, the image measure.
    pub fn to_text(&self) -> String {
        let mut s = table(&self.method, &self.scores, &self.opts);
        if let Some(c) = self.implied_vmf_constant {
            s.push_str(&vmf_constant_line(c, "the chain's powers"));
        }
        if let Some((r, io)) = &self.image {
            s.push_str(&image_table(&self.method, r, io, &self.baselines));
        }
        s
    }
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

/// The mean-error table of `scores` (the chain in the first column).
pub fn table(method: &str, scores: &[LevelScore], opts: &EvalOptions) -> String {
    let mut s =
        String::from("Mean error e/∫T² per level (independent estimator; lower is better)\n");
    s.push_str(&ratio_table(method, "", scores, opts).to_text());
    s
}

/// The scores as JSON: per level, every column's mean, mean relative and largest relative error.
pub fn scores_json(method: &str, scores: &[LevelScore], opts: &EvalOptions) -> serde_json::Value {
    let names = crate::scores::columns(method, opts);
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
