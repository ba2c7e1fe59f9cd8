//! PNG previews of a parameter chain, one pair of images per level, for looking at a fit.
//!
//! Based on: SPEC §5 (the chain: rgb = unit normal, a = power). Previews are for eyes only and
//! lose precision; the KTX2 file is the data.
//!
//! Limitations: `k` is not previewed; powers above 10000 saturate.

use std::path::{Path, PathBuf};

use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};
use mipfit_core::ParamChain;

use crate::atomic::write_files_atomic;
use crate::error::IoError;
use crate::ktx2::check_chain;

/// Power at which the power preview saturates to white.
pub const PREVIEW_MAX_POWER: f64 = 10000.0;

/// Preview grey value of a power: `v = 65535 · clamp(ln(1 + p) / ln(1 + 10000), 0, 1)`,
/// rounded.
pub fn power_preview_value(p: f32) -> u16 {
    let v = ((1.0 + p as f64).ln() / (1.0 + PREVIEW_MAX_POWER).ln()).clamp(0.0, 1.0);
    if v.is_nan() {
        0
    } else {
        (v * 65535.0).round() as u16
    }
}

/// Preview 8-bit value of a normal component: `round(255 · clamp(n · 0.5 + 0.5, 0, 1))`.
pub fn normal_preview_value(n: f32) -> u8 {
    let v = (n as f64 * 0.5 + 0.5).clamp(0.0, 1.0);
    if v.is_nan() {
        0
    } else {
        (v * 255.0).round() as u8
    }
}

/// Writes previews of every level into `dir` (created if missing), atomically per file:
/// - `level-NN-normal.png`: RGB 8-bit, `n · 0.5 + 0.5` ([`normal_preview_value`]), +Y up;
/// - `level-NN-power.png`: grey 16-bit, `v = 65535 · clamp(ln(1 + p) / ln(1 + 10000), 0, 1)`
///   ([`power_preview_value`]): a log scale on which p = 1, 10, 100, 1000, 10000 are at
///   0.075, 0.26, 0.50, 0.75, 1.
///
/// `NN` is the level number, two digits. Returns the files written, level 0 first, normal
/// before power.
///
/// # Errors
/// - [`IoError::InvalidInput`]: a malformed chain.
/// - [`IoError::OutputExists`]: a preview exists and `force` is false (nothing is written).
/// - [`IoError::Io`]: the directory cannot be created or written.
pub fn write_previews(
    dir: &Path,
    chain: &ParamChain,
    force: bool,
) -> Result<Vec<PathBuf>, IoError> {
    check_chain(chain).map_err(|e| IoError::invalid(dir, format!("cannot preview chain: {e}")))?;
    std::fs::create_dir_all(dir).map_err(|e| IoError::io(dir, "create directory", e))?;
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::with_capacity(2 * chain.levels.len());
    for (l, level) in chain.levels.iter().enumerate() {
        let normal: Vec<u8> = level
            .lobes
            .iter()
            .flat_map(|lobe| lobe.n.map(normal_preview_value))
            .collect();
        let power: Vec<u8> = level
            .lobes
            .iter()
            .flat_map(|lobe| power_preview_value(lobe.p).to_ne_bytes())
            .collect();
        let normal_path = dir.join(format!("level-{l:02}-normal.png"));
        let power_path = dir.join(format!("level-{l:02}-power.png"));
        let normal_png = encode_png(
            &normal_path,
            &normal,
            level.width,
            level.height,
            ExtendedColorType::Rgb8,
        )?;
        let power_png = encode_png(
            &power_path,
            &power,
            level.width,
            level.height,
            ExtendedColorType::L16,
        )?;
        files.push((normal_path, normal_png));
        files.push((power_path, power_png));
    }
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    write_files_atomic(&refs, force)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// Encodes a PNG in memory. 16-bit samples are native-endian bytes (`image` reorders them).
fn encode_png(
    path: &Path,
    data: &[u8],
    width: u32,
    height: u32,
    color: ExtendedColorType,
) -> Result<Vec<u8>, IoError> {
    let mut out = Vec::new();
    PngEncoder::new(&mut out)
        .write_image(data, width, height, color)
        .map_err(|e| IoError::invalid(path, format!("cannot encode PNG: {e}")))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_scale() {
        assert_eq!(power_preview_value(0.0), 0);
        assert_eq!(power_preview_value(10000.0), 65535);
        assert_eq!(power_preview_value(1.0e6), 65535);
        assert_eq!(power_preview_value(-5.0), 0);
        let mid = power_preview_value(100.0) as f64 / 65535.0;
        assert!((mid - 0.501).abs() < 0.01, "{mid}");
        assert_eq!(normal_preview_value(-1.0), 0);
        assert_eq!(normal_preview_value(1.0), 255);
        assert_eq!(normal_preview_value(0.0), 128);
    }
}
