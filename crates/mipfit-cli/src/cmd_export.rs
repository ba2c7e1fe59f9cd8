//! `mipfit export CHAIN.ktx2 --format F -o OUT`: engine files with the chain's own levels
//! (`mipfit_export`): normals and perceptual roughness as KTX2 RGBA8/R8, KTX2 UASTC, DDS
//! BC5/BC7 + BC4, or PNG per level. Nothing is regenerated; every file is written atomically;
//! existing outputs are refused without `--force`.

use crate::args::{ExportFormatArgs, OutputArgs};
use crate::exit::Fail;
use crate::output::print;
use crate::progress::note;
use crate::Context;
use clap::Args;
use mipfit_core::Named;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(mut_arg("output", |a| a.help("Output: OUT.ktx2, OUT.dds or OUT.png (the other files are named after it)").value_name("OUT")))]
pub struct ExportArgs {
    /// The fitted chain (.ktx2, RGBA32F, as `mipfit fit` writes it).
    pub chain: PathBuf,
    #[command(flatten)]
    pub export: ExportFormatArgs,
    #[command(flatten)]
    pub out: OutputArgs,
}

/// Checks that `out` has the extension of `format`.
pub fn check_extension(out: &Path, format: mipfit_export::Format) -> Result<(), Fail> {
    if !format.is_named_by(out) {
        return Err(Fail::Usage(format!(
            "{}: --format {} writes .{} files",
            out.display(),
            format.name(),
            format.extension()
        )));
    }
    Ok(())
}

/// Exports `chain` and returns the files written (the one place both commands call).
pub fn export_chain(
    chain: &mipfit_core::ParamChain,
    chain_path: &Path,
    format: mipfit_export::Format,
    opts: &mipfit_export::ExportOptions,
    out: &Path,
    force: bool,
) -> Result<Vec<PathBuf>, Fail> {
    Ok(mipfit_export::export(
        format, chain, chain_path, out, opts, force,
    )?)
}

pub fn run(a: &ExportArgs, ctx: &Context) -> Result<(), Fail> {
    let format = a
        .export
        .format
        .ok_or_else(|| Fail::Usage("mipfit export needs --format".into()))?;
    let opts = a.export.options(format)?;
    check_extension(a.out.path(), format)?;
    let header = mipfit_io::probe_ktx2(&a.chain)?;
    mipfit_io::check_memory(
        &a.chain,
        format!("exporting the {}", header.describe()),
        4 * header.read_chain_bytes(),
        ctx.max_memory,
    )?;
    let chain = mipfit_io::read_chain(&a.chain)?;
    let written = export_chain(&chain, &a.chain, format, &opts, a.out.path(), a.out.force)?;
    if a.out.json() {
        let v = serde_json::json!({
            "chain": a.chain.display().to_string(),
            "format": format.name(),
            "levels": chain.levels.len(),
            "output": written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        });
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        ))?;
    } else {
        let mut s = String::new();
        for p in &written {
            s.push_str(&format!("{}\n", p.display()));
        }
        print(&s)?;
    }
    note(
        ctx.quiet,
        &format!(
            "wrote {} files ({}, {} levels)",
            written.len(),
            format.name(),
            chain.levels.len()
        ),
    );
    Ok(())
}
