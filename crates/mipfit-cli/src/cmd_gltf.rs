//! `mipfit gltf IN.gltf|IN.glb -o OUT.glb|OUT.gltf`: every material with a `normalTexture`
//! gets the GGX chain fitted from its normal map and roughness, written as UASTC KTX2
//! (`KHR_texture_basisu`) with all of mipfit's levels; everything else is kept as it was. The
//! job itself is `mipfit_jobs::gltf` (also `mipfit.gltf` in Python); this module holds the
//! flags, the progress bar and what is printed.

use crate::args::OutputArgs;
use crate::cmd_fit::fit_with_progress;
use crate::exit::Fail;
use crate::output::print;
use crate::progress::note;
use crate::Context;
use clap::Args;
use mipfit_core::aniso::LobeShape;
use mipfit_jobs::gltf::{convert, GltfOptions};
use std::path::PathBuf;

/// `mipfit gltf`'s flags.
#[derive(Args, Debug)]
#[command(mut_arg("output", |a| a.help("Output glTF (.glb embeds everything; .gltf writes files beside it)").value_name("OUT.glb|OUT.gltf")))]
pub struct GltfArgs {
    /// Input glTF (.gltf with its files, or .glb).
    pub input: PathBuf,
    #[command(flatten)]
    pub out: OutputArgs,
    /// Drop the PNG/JPEG fallback `source`: KHR_texture_basisu becomes required.
    #[arg(long)]
    pub no_fallback: bool,
    /// Downsize each normal map (and its roughness) so that its larger side is at most N
    /// before fitting (a power of two keeps UASTC's multiple-of-4 rule); for quick runs.
    #[arg(long, value_name = "N")]
    pub max_size: Option<u32>,
    /// Lobe shape: `aniso` also fits anisotropic GGX lobes and writes them as
    /// KHR_materials_anisotropy (an `anisotropyTexture`, UASTC, with all levels).
    #[arg(long, value_parser = crate::args::named::<LobeShape>(), default_value = "iso")]
    pub lobe: LobeShape,
}

pub fn run(a: &GltfArgs, ctx: &Context) -> Result<(), Fail> {
    if a.max_size == Some(0) {
        return Err(Fail::Usage("--max-size must be at least 1".into()));
    }
    let o = GltfOptions {
        input: a.input.clone(),
        output: a.out.path().to_path_buf(),
        force: a.out.force,
        no_fallback: a.no_fallback,
        max_size: a.max_size,
        lobe: a.lobe,
        max_memory: ctx.max_memory,
    };
    let report = convert(
        &o,
        &|level0, opts, lobe| fit_with_progress(level0, opts, lobe, ctx.quiet).0,
        &|line| note(ctx.quiet, line),
    )?;
    for w in &report.warnings {
        note(ctx.quiet, &format!("mipfit: warning: {w}"));
    }
    if a.out.json() {
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&report.to_json(&o)).unwrap_or_default()
        ))?;
    } else {
        print(&format!("{}\n", report.summary_line()))?;
    }
    note(ctx.quiet, &format!("wrote {}", o.output.display()));
    Ok(())
}
