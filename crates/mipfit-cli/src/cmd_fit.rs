//! `mipfit fit NORMAL -o OUT.ktx2`: the parameter chain of SPEC §5, all levels.

use crate::args::{named, ExportFormatArgs, OutputArgs};
use crate::exit::Fail;
use crate::material::MaterialArgs;
use crate::output::print;
use crate::progress::{bar, note};
use crate::Context;
use clap::Args;
use mipfit_core::aniso::{AnisoLevelReport, LobeShape};
use mipfit_core::error::ErrorIntegral;
use mipfit_core::fit::{InitMode, LevelReport, Method, Objective};
use mipfit_core::{Brdf, FitOptions, LobeMap, Named, ParamChain};
use mipfit_io::IoError;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// `mipfit fit`'s flags.
#[derive(Args, Debug)]
#[command(mut_arg("output", |a| a.help("Output chain (.ktx2)").value_name("OUT.ktx2")))]
pub struct FitArgs {
    /// Normal map (PNG 8/16-bit, JPEG, TGA, OpenEXR).
    pub normal: PathBuf,
    #[command(flatten)]
    pub out: OutputArgs,
    #[command(flatten)]
    pub material: MaterialArgs,
    /// The lobe model.
    #[arg(long, value_parser = named::<Brdf>(), default_value = "blinn-phong")]
    pub brdf: Brdf,
    /// How coarse levels are made.
    #[arg(long, value_parser = named::<Method>(), default_value = "fit")]
    pub method: Method,
    /// What the fit minimizes: `sampled` (what a GPU's sampler shows) or `texel` (the
    /// patent's per-texel optimum).
    #[arg(long, value_parser = named::<Objective>(), default_value = "sampled")]
    pub objective: Objective,
    /// Lobe shape: `aniso` also fits the anisotropic GGX lobe of KHR_materials_anisotropy per
    /// texel (needs `--brdf ggx`; written as OUT.aniso.ktx2 beside the chain).
    #[arg(long, value_parser = named::<LobeShape>(), default_value = "iso")]
    pub lobe: LobeShape,
    /// Error integral the fit minimizes.
    #[arg(long, value_parser = named::<ErrorIntegral>(), default_value = "eq4")]
    pub error: ErrorIntegral,
    /// Initial guess of each texel's fit.
    #[arg(long, value_parser = named::<InitMode>(), default_value = "table")]
    pub init: InitMode,
    /// Fit k (ks) too, instead of keeping the footprint mean.
    #[arg(long)]
    pub fit_ks: bool,
    /// Patent-literal fit (eq. 3 by 4-D quadrature, numeric gradients, standard start): slow,
    /// for benchmarks on small crops.
    #[arg(long)]
    pub reference: bool,
    /// Also write per-level preview PNGs into DIR.
    #[arg(long, value_name = "DIR")]
    pub preview: Option<PathBuf>,
    /// Fit band by band in bounded memory, writing the chain as it goes: the same bytes as
    /// the whole-map fit. For maps whose sizes are powers of two, without --format and
    /// --preview (and not --objective texel with --init table, nor --reference). Automatic
    /// for such maps above 2048x2048 texels.
    #[arg(long)]
    pub stream: bool,
    /// Rows per band of a streamed fit (a power of two; default: bands of about 2^20 texels).
    #[arg(long, value_name = "ROWS", hide = true, requires = "stream")]
    pub band_rows: Option<u32>,
    #[command(flatten)]
    pub export: ExportFormatArgs,
}

/// Where `mipfit fit -o OUT.ktx2 --format F` writes its engine files: `OUT_engine.<ext>` beside
/// the chain (and the files named after it, e.g. `OUT_engine_roughness.ktx2`).
pub fn engine_output(out: &Path, format: mipfit_export::Format) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}_engine.{}", format.extension()))
}

/// Options of the core from the flags.
pub fn fit_options(a: &FitArgs) -> Result<FitOptions, Fail> {
    if !a.brdf.supports(a.method) {
        return Err(Fail::Usage(format!(
            "--method {} is not defined for --brdf {}",
            a.method.name(),
            a.brdf.name()
        )));
    }
    if a.init == InitMode::Toksvig && !a.brdf.supports(Method::Toksvig) {
        return Err(Fail::Usage(format!(
            "--init toksvig: Toksvig's filter is not defined for --brdf {}",
            a.brdf.name()
        )));
    }
    if a.lobe == LobeShape::Aniso && (a.brdf != Brdf::Ggx || a.method != Method::Fit) {
        return Err(Fail::Usage(
            "--lobe aniso is a fitted GGX lobe: use --brdf ggx with --method fit".into(),
        ));
    }
    if a.reference && a.brdf != Brdf::BlinnPhong {
        return Err(Fail::Usage(
            "--reference is the patent's Blinn-Phong fit; use --brdf blinn-phong".into(),
        ));
    }
    Ok(FitOptions {
        brdf: a.brdf,
        method: a.method,
        objective: a.objective,
        error: a.error,
        init: a.init,
        fit_k: a.fit_ks,
        reference: a.reference,
        ..FitOptions::default()
    })
}

/// Fits `level0` (moved into the chain as its level 0, so a large map is held once) with a
/// progress bar, and records the chain's distant level in its metadata; returns the chain, the
/// reports and the seconds the fit took.
pub fn fit_with_progress(
    level0: LobeMap,
    opts: &FitOptions,
    lobe: LobeShape,
    quiet: bool,
) -> (ParamChain, Vec<LevelReport>, Vec<AnisoLevelReport>, f64) {
    let pb = bar(
        mipfit_jobs::fit::fit_units(level0.width, level0.height, lobe),
        opts.method.name(),
        quiet,
    );
    let t = Instant::now();
    let (chain, reports, aniso_reports) =
        mipfit_jobs::fit::fit_level0(level0, opts, lobe, &|n| pb.inc(n));
    pb.finish_and_clear();
    let seconds = t.elapsed().as_secs_f64();
    (chain, reports, aniso_reports, seconds)
}

fn check_output(a: &FitArgs) -> Result<(), Fail> {
    let out = a.out.path();
    let mut inputs: Vec<&Path> = vec![a.normal.as_path()];
    inputs.extend(a.material.map_paths());
    mipfit_io::check_not_same_file(out, &inputs)?;
    if out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.eq_ignore_ascii_case("ktx2"))
        != Some(true)
    {
        return Err(Fail::Usage(format!(
            "{}: output must be a .ktx2 file",
            out.display()
        )));
    }
    let mut outputs = vec![out.to_path_buf()];
    if a.lobe == LobeShape::Aniso {
        outputs.push(mipfit_io::aniso_companion_path(out));
    }
    for p in outputs {
        if p.exists() && !a.out.force {
            return Err(IoError::OutputExists { path: p }.into());
        }
    }
    Ok(())
}

/// The per-level report as a table.
pub fn report_table(reports: &[LevelReport], method: Method) -> String {
    let mut s = String::new();
    if method != Method::Fit {
        s.push_str(&format!(
            "{} levels made with closed-form {} (no fit).\n",
            reports.len() + 1,
            method.name()
        ));
        return s;
    }
    s.push_str("level  size        mean e      max e       mean e/∫T²  max e/∫T²  iters  not conv.  table  texels/s\n");
    for r in reports {
        s.push_str(&format!(
            "{:>5}  {:<10}  {:<10.4e}  {:<10.4e}  {:<10.4}  {:<9.4}  {:>5.1}  {:>9}  {:>5}  {:>8.0}\n",
            r.level,
            format!("{}x{}", r.width, r.height),
            r.mean_error,
            r.max_error,
            r.mean_relative_error,
            r.max_relative_error,
            r.mean_iterations,
            r.not_converged,
            r.table_entries,
            if r.seconds > 0.0 { r.width as f64 * r.height as f64 / r.seconds } else { 0.0 }
        ));
    }
    s
}

/// The per-level report of the anisotropic pass (`--lobe aniso`) as a table.
pub fn aniso_table(reports: &[AnisoLevelReport]) -> String {
    let mut s = String::from(
        "\nanisotropic lobes (--lobe aniso): mean e/∫T² of the isotropic lobes and of the result\n\
         level  iso e/∫T²   aniso e/∫T²  ratio  anisotropic  evals  seconds\n",
    );
    for r in reports {
        s.push_str(&format!(
            "{:>5}  {:<10.4}  {:<11.4}  {:<5.3}  {:>10.1}%  {:>5.1}  {:>7.2}\n",
            r.level,
            r.mean_relative_error_iso,
            r.mean_relative_error,
            if r.mean_relative_error_iso > 0.0 {
                r.mean_relative_error / r.mean_relative_error_iso
            } else {
                1.0
            },
            100.0 * r.anisotropic_fraction,
            r.mean_evaluations,
            r.seconds
        ));
    }
    s
}

pub fn reports_json(reports: &[LevelReport]) -> serde_json::Value {
    serde_json::Value::Array(
        reports
            .iter()
            .map(|r| {
                serde_json::json!({
                    "level": r.level, "width": r.width, "height": r.height,
                    "mean_error": r.mean_error, "max_error": r.max_error,
                    "mean_relative_error": r.mean_relative_error, "max_relative_error": r.max_relative_error,
                    "mean_iterations": r.mean_iterations, "not_converged": r.not_converged,
                    "table_entries": r.table_entries,
                    "seconds": r.seconds,
                    "texels_per_second": if r.seconds > 0.0 { (r.width as f64 * r.height as f64) / r.seconds } else { 0.0 },
                })
            })
            .collect(),
    )
}

pub fn run(a: &FitArgs, ctx: &Context) -> Result<(), Fail> {
    let quiet = ctx.quiet;
    let opts = fit_options(a)?;
    check_output(a)?;
    let export = match a.export.format {
        Some(f) => Some((f, a.export.options(f)?)),
        None => None,
    };
    if let Some(band) = stream_band(a, &opts)? {
        return run_streamed(a, &opts, band, ctx);
    }
    let level0 = a.material.load(&a.normal, true, ctx)?;
    // The engine files are checked before the fit, so that a long fit does not end in a refusal.
    if let Some((format, eopts)) = &export {
        let levels = mipfit_core::chain::level_count(level0.width, level0.height) as usize;
        mipfit_export::check_export(
            *format,
            &a.normal,
            (level0.width, level0.height, levels),
            &engine_output(a.out.path(), *format),
            &mipfit_export::ExportOptions {
                anisotropy: a.lobe == LobeShape::Aniso,
                ..eopts.clone()
            },
            a.out.force,
        )?;
    }
    let (mut chain, reports, aniso_reports, secs) = fit_with_progress(level0, &opts, a.lobe, quiet);
    let (width, height) = (chain.levels[0].width, chain.levels[0].height);
    chain.info.input_convention = a.material.convention();
    chain.info.power_source = a.material.power_source().describe();
    let mut written = mipfit_io::write_chain(a.out.path(), &chain, a.out.force)?;
    if let Some((format, eopts)) = &export {
        let out = engine_output(a.out.path(), *format);
        match crate::cmd_export::export_chain(
            &chain,
            a.out.path(),
            *format,
            eopts,
            &out,
            a.out.force,
        ) {
            Ok(files) => written.extend(files),
            Err(e) => {
                // Nothing partial: a failed export leaves no chain either.
                for p in &written {
                    let _ = std::fs::remove_file(p);
                }
                return Err(e);
            }
        }
    }
    if let Some(dir) = &a.preview {
        if let Err(e) = mipfit_io::write_previews(dir, &chain, a.out.force) {
            // Nothing partial: a failed run leaves no chain either.
            for p in &written {
                let _ = std::fs::remove_file(p);
            }
            return Err(e.into());
        }
    }
    print_result(
        a,
        &opts,
        &written,
        (width, height, chain.levels.len()),
        &chain.info.error_integral,
        secs,
        &reports,
        &aniso_reports,
        quiet,
    )
}

/// Prints what `mipfit fit` reports: the per-level table (or JSON) and the closing note.
#[allow(clippy::too_many_arguments)]
fn print_result(
    a: &FitArgs,
    opts: &FitOptions,
    written: &[PathBuf],
    (width, height, levels): (u32, u32, usize),
    error_integral: &str,
    secs: f64,
    reports: &[LevelReport],
    aniso_reports: &[AnisoLevelReport],
    quiet: bool,
) -> Result<(), Fail> {
    if a.out.json() {
        let v = serde_json::json!({
            "input": a.normal.display().to_string(),
            "output": written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "brdf": opts.brdf.name(),
            "lobe": a.lobe.name(),
            "method": opts.method.name(),
            "error_integral": error_integral,
            "width": width, "height": height,
            "levels": levels,
            "seconds": secs,
            "per_level": reports_json(reports),
            "aniso_per_level": aniso_reports.iter().map(|r| serde_json::json!({
                "level": r.level,
                "mean_relative_error_iso": r.mean_relative_error_iso,
                "mean_relative_error": r.mean_relative_error,
                "anisotropic_fraction": r.anisotropic_fraction,
                "mean_evaluations": r.mean_evaluations,
                "seconds": r.seconds,
            })).collect::<Vec<_>>(),
        });
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        ))?;
    } else {
        print(&report_table(reports, opts.method))?;
        if !aniso_reports.is_empty() {
            print(&aniso_table(aniso_reports))?;
        }
    }
    note(
        quiet,
        &format!(
            "wrote {} ({} levels, {:.2} s)",
            a.out.path().display(),
            levels,
            secs
        ),
    );
    Ok(())
}

/// The band of a streamed fit (`--stream`, or automatic: module docs of
/// `mipfit_core::fit::streamed`), or `None` for the whole-map fit.
fn stream_band(a: &FitArgs, opts: &FitOptions) -> Result<Option<u32>, Fail> {
    let h = mipfit_io::probe_image(&a.normal)?;
    let why_not = if a.export.format.is_some() {
        Some("--format")
    } else if a.preview.is_some() {
        Some("--preview")
    } else {
        mipfit_jobs::fit::why_not_streamed(h.width, h.height, opts, a.lobe)
    };
    if !a.stream {
        return Ok(why_not
            .is_none()
            .then(|| mipfit_jobs::fit::auto_stream_band(h.width, h.height, opts, a.lobe))
            .flatten());
    }
    if let Some(why) = why_not {
        return Err(Fail::Usage(format!(
            "--stream: {} ({}x{}) cannot be fitted band by band with {why}",
            a.normal.display(),
            h.width,
            h.height
        )));
    }
    match a.band_rows {
        Some(r) if r.is_power_of_two() && r <= h.height => Ok(Some(r)),
        Some(r) => Err(Fail::Usage(format!(
            "--band-rows {r}: a power of two of at most the map's {} rows",
            h.height
        ))),
        None => Ok(Some(mipfit_core::fit::streamed::band_rows(
            h.width,
            h.height,
            mipfit_jobs::fit::STREAM_BAND_TEXELS,
        ))),
    }
}

/// `mipfit fit` band by band: the map's lobes are made row by row and the chain is written as
/// it is fitted ([`mipfit_jobs::fit::fit_streamed`]).
fn run_streamed(a: &FitArgs, opts: &FitOptions, band: u32, ctx: &Context) -> Result<(), Fail> {
    let quiet = ctx.quiet;
    a.material.check()?;
    let job = mipfit_jobs::fit::FitJob {
        normal: a.normal.clone(),
        read: a.material.normal_options(),
        power: a.material.power_source(),
        ks: a.material.ks(),
        fit: *opts,
        lobe: a.lobe,
    };
    let header = mipfit_io::probe_image(&a.normal)?;
    let maps = a
        .material
        .map_paths()
        .into_iter()
        .map(mipfit_io::probe_image)
        .collect::<Result<Vec<_>, _>>()?;
    mipfit_io::check_memory(
        &a.normal,
        format!("fitting the {} band by band", header.describe()),
        job.streamed_bytes(&header, &maps, band)?,
        ctx.max_memory,
    )?;
    let (mut rows, warnings) = job.open_rows()?;
    crate::material::print_warnings(warnings, ctx);
    let (w, h) = (rows.width(), rows.height());
    let pb = bar(
        mipfit_jobs::fit::fit_units(w, h, a.lobe),
        opts.method.name(),
        quiet,
    );
    let t = Instant::now();
    let fitted = job.fit_rows_into(&mut rows, band, a.out.path(), a.out.force, &|n| pb.inc(n))?;
    pb.finish_and_clear();
    let secs = t.elapsed().as_secs_f64();
    let levels = mipfit_core::level_count(w, h) as usize;
    let error_integral =
        mipfit_core::fit::chain_info::<mipfit_core::model::BlinnPhong>(opts).error_integral;
    print_result(
        a,
        opts,
        &fitted.written,
        (w, h, levels),
        &error_integral,
        secs,
        &fitted.reports,
        &fitted.aniso_reports,
        quiet,
    )
}
