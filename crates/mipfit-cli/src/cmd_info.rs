//! `mipfit info FILE.ktx2`: header, levels, metadata, and whether the file validates.

use crate::exit::Fail;
use crate::output::print;
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// A KTX2 file.
    pub file: PathBuf,
    /// Print JSON on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &InfoArgs) -> Result<(), Fail> {
    let bytes = std::fs::read(&a.file)
        .map_err(|e| Fail::Io(format!("{}: cannot read: {e}", a.file.display())))?;
    let info = mipfit_io::ktx2_info(&bytes)
        .map_err(|e| Fail::Invalid(format!("{}: {e}", a.file.display())))?;
    let issues = mipfit_io::validate_ktx2(&bytes);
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
    if a.json {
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
            "valid": issues.is_empty(),
            "issues": issues,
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
        if issues.is_empty() {
            s.push_str("  valid: yes\n");
        } else {
            s.push_str(&format!("  valid: no ({} issues)\n", issues.len()));
            for i in &issues {
                s.push_str(&format!("    - {i}\n"));
            }
        }
        match &chain_ok {
            None => s.push_str("  mipfit parameter chain: yes\n"),
            Some(e) => s.push_str(&format!("  mipfit parameter chain: no ({e})\n")),
        }
        print(&s)?;
    }
    if !issues.is_empty() {
        return Err(Fail::Invalid(format!(
            "{}: does not validate ({} issues)",
            a.file.display(),
            issues.len()
        )));
    }
    Ok(())
}
