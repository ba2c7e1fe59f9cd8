//! `mipfit info FILE.ktx2`: header, levels, metadata, and whether the file validates: every
//! problem of `mipfit_io::validate_ktx2` with its code and severity (`error[105]: …`); the file
//! is valid when none is an error (warnings are listed, and do not fail the command).

use crate::args::JsonArg;
use crate::exit::Fail;
use crate::output::print;
use crate::Context;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// A KTX2 file.
    pub file: PathBuf,
    #[command(flatten)]
    pub report: JsonArg,
}

pub fn run(a: &InfoArgs, ctx: &Context) -> Result<(), Fail> {
    // Validating reads the file whole and decodes the chain: refused beyond the budget.
    if let Ok(h) = mipfit_io::probe_ktx2(&a.file) {
        mipfit_io::check_memory(
            &a.file,
            format!("describing the {}", h.describe()),
            h.read_chain_bytes(),
            ctx.max_memory,
        )?;
    }
    let bytes = std::fs::read(&a.file)
        .map_err(|e| Fail::Io(format!("{}: cannot read: {e}", a.file.display())))?;
    let info = mipfit_io::ktx2_info(&bytes)
        .map_err(|e| Fail::Invalid(format!("{}: {e}", a.file.display())))?;
    let issues = mipfit_io::validate_ktx2(&bytes);
    let errors = issues.iter().filter(|p| p.is_error()).count();
    let warnings = issues.len() - errors;
    // Through the file, so that a per-texel-k chain finds its companion.
    let chain_ok = mipfit_io::read_chain(&a.file).err().map(|e| e.to_string());
    let kv: Vec<(String, String)> = info
        .key_values
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                String::from_utf8_lossy(v.strip_suffix(&[0]).unwrap_or(v)).into_owned(),
            )
        })
        .collect();
    if a.report.json {
        let v = serde_json::json!({
            "file": a.file.display().to_string(),
            "bytes": info.file_len,
            "vk_format": info.vk_format,
            "type_size": info.type_size,
            "width": info.pixel_width, "height": info.pixel_height,
            "levels": info.levels.iter().map(|l| serde_json::json!({
                "level": l.level, "width": l.width, "height": l.height,
                "byte_offset": l.byte_offset, "byte_length": l.byte_length,
            })).collect::<Vec<_>>(),
            "key_values": kv.iter().map(|(k, v)| serde_json::json!({"key": k, "value": v})).collect::<Vec<_>>(),
            "valid": errors == 0,
            "issues": issues.iter().map(|p| serde_json::json!({
                "code": p.code(),
                "severity": p.severity().as_str(),
                "area": p.id.area().as_str(),
                "message": p.message,
            })).collect::<Vec<_>>(),
            "mipfit_chain": chain_ok.is_none(),
            "mipfit_chain_error": chain_ok,
        });
        print(&format!(
            "{}\n",
            serde_json::to_string_pretty(&v).unwrap_or_default()
        ))?;
    } else {
        let mut s = format!(
            "{}: KTX2, {} bytes\n  vkFormat {} (typeSize {}), {}x{}, {} levels, supercompression {}\n",
            a.file.display(),
            info.file_len,
            info.vk_format,
            info.type_size,
            info.pixel_width,
            info.pixel_height,
            info.level_count,
            info.supercompression_scheme
        );
        s.push_str("  level  size        offset      bytes\n");
        for l in &info.levels {
            s.push_str(&format!(
                "  {:>5}  {:<10}  {:<10}  {}\n",
                l.level,
                format!("{}x{}", l.width, l.height),
                l.byte_offset,
                l.byte_length
            ));
        }
        s.push_str("  metadata:\n");
        for (k, v) in &kv {
            s.push_str(&format!("    {k} = {v}\n"));
        }
        let counts = |n: usize, what: &str| match n {
            1 => format!("1 {what}"),
            n => format!("{n} {what}s"),
        };
        match (errors, warnings) {
            (0, 0) => s.push_str("  valid: yes\n"),
            (0, w) => s.push_str(&format!("  valid: yes ({})\n", counts(w, "warning"))),
            (e, 0) => s.push_str(&format!("  valid: no ({})\n", counts(e, "error"))),
            (e, w) => s.push_str(&format!(
                "  valid: no ({}, {})\n",
                counts(e, "error"),
                counts(w, "warning")
            )),
        }
        for i in &issues {
            s.push_str(&format!("    - {i}\n"));
        }
        match &chain_ok {
            None => s.push_str("  mipfit parameter chain: yes\n"),
            Some(e) => s.push_str(&format!("  mipfit parameter chain: no ({e})\n")),
        }
        print(&s)?;
    }
    if errors > 0 {
        return Err(Fail::Invalid(format!(
            "{}: does not validate ({} issues)",
            a.file.display(),
            errors
        )));
    }
    Ok(())
}
