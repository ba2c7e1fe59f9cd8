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
use mipfit_core::error::ErrorIntegral;
use mipfit_core::eval::EvalOptions;
use mipfit_core::{Brdf, Named};
use mipfit_io::{NormalReadOptions, NormalY};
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
    mipfit_jobs::eval::check_same_input(
        &chain_path.display().to_string(),
        level0,
        &a.normal.display().to_string(),
        y.as_convention(),
        (decoded.width, decoded.height),
        &decoded.normals,
    )
    .map_err(Fail::Invalid)?;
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
    if a.image {
        note(ctx.quiet, "measuring images (SPEC §8)…");
    }
    let report = mipfit_jobs::eval::evaluate(&chain, &opts, a.image)
        .map_err(|e| Fail::Invalid(format!("{}: {e}", chain_path.display())))?;
    if a.report.json {
        let v = report.to_json(
            &a.normal.display().to_string(),
            &chain_path.display().to_string(),
            &chain,
        );
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        ))?;
    } else {
        print(&report.to_text())?;
    }
    Ok(())
}
