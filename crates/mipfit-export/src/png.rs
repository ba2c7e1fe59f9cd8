//! One PNG per level: `OUT_L.png` holds the RGB normal of level `L` (`n·0.5 + 0.5`) and
//! `OUT_roughness_L.png` its perceptual roughness as grey, 8 or 16 bit, no colour-space chunk
//! (the values are linear data).
//!
//! Based on: the per-level file sets that engines' import pipelines take when they should not
//! make their own mips (Filament's `roughness-prefilter` writes a grey roughness image per
//! level; here the level index is the last part of the name, after an underscore, and level 0
//! is the full-size map).

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};

use crate::{encode_component, unorm16, unorm8, EngineLevel, Role};

/// The PNG of one level for `role` (normals RGB, roughness grey), 16 bit when `sixteen`.
///
/// # Errors
/// The encoder's message.
pub fn encode(level: &EngineLevel, role: Role, sixteen: bool) -> Result<Vec<u8>, String> {
    let values: Vec<f32> = match role {
        Role::Normal => level
            .normals
            .iter()
            .flat_map(|n| n.map(encode_component))
            .collect(),
        Role::Anisotropy => level
            .anisotropy_rgb()
            .ok_or("the anisotropy texture of an isotropic chain")?
            .concat(),
        _ => level.roughness.clone(),
    };
    let (bytes, color) = match (role, sixteen) {
        (Role::Normal | Role::Anisotropy, false) => (
            values.iter().map(|&v| unorm8(v)).collect::<Vec<u8>>(),
            ExtendedColorType::Rgb8,
        ),
        (Role::Normal | Role::Anisotropy, true) => (
            values
                .iter()
                .flat_map(|&v| unorm16(v).to_ne_bytes())
                .collect(),
            ExtendedColorType::Rgb16,
        ),
        (_, false) => (
            values.iter().map(|&v| unorm8(v)).collect(),
            ExtendedColorType::L8,
        ),
        (_, true) => (
            values
                .iter()
                .flat_map(|&v| unorm16(v).to_ne_bytes())
                .collect(),
            ExtendedColorType::L16,
        ),
    };
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Default, FilterType::Adaptive)
        .write_image(&bytes, level.width, level.height, color)
        .map_err(|e| e.to_string())?;
    Ok(out)
}
