//! Uncompressed engine KTX2 files: `R8G8B8A8_UNORM` normals and `R8_UNORM` roughness (or an
//! RGBA8 occlusion-roughness-metallic file), every level of the chain, linear transfer.
//!
//! Based on: the KTX 2.0 specification and mipfit-io's writer (`encode_levels_ktx2`: the same
//! layout, DFD as libktx's `createDFDUnpacked`, `KTXorientation` `rd`, `KTXwriter`); glTF 2.0
//! `normalTexture` (RGB = `n·0.5 + 0.5`, linear) and `metallicRoughnessTexture` (G = ρ,
//! B = metallic; R holds occlusion in the common ORM packing).
//!
//! Normals are unit length before quantization; each channel is rounded to the nearest of 255
//! steps, A = 255. With a metallic-roughness image, its R and B are kept: the image is resized
//! to each level's size from the original with a triangle filter (the image is not ours, so
//! its levels are made here; ours are not).

use std::path::Path;

use ::ktx2::Format;
use image::imageops::FilterType;
use mipfit_io::IoError;

use crate::{encode_component, unorm8, EngineLevel, Role};

/// `KTX` key `mipfit.content` of each role.
pub fn content_key(role: Role) -> &'static str {
    match role {
        Role::Normal => "normal",
        Role::Roughness => "roughness",
        Role::Orm => "occlusion-roughness-metallic",
        Role::Anisotropy => "anisotropy",
    }
}

/// The 8-bit data of every level for `role`: RGBA8 for normals and ORM (`orm[l][i]` = the
/// image's (R, B) at texel `i` of level `l`), R8 for roughness. Level 0 first.
pub fn raw_levels(
    levels: &[EngineLevel],
    role: Role,
    orm: Option<&[Vec<[u8; 2]>]>,
) -> Vec<Vec<u8>> {
    levels
        .iter()
        .enumerate()
        .map(|(l, level)| match role {
            Role::Normal => level
                .normals
                .iter()
                .flat_map(|n| {
                    [
                        unorm8(encode_component(n[0])),
                        unorm8(encode_component(n[1])),
                        unorm8(encode_component(n[2])),
                        255,
                    ]
                })
                .collect(),
            Role::Roughness => level.roughness.iter().map(|&r| unorm8(r)).collect(),
            Role::Orm => {
                let om = &orm.expect("ORM needs the metallic-roughness image")[l];
                level
                    .roughness
                    .iter()
                    .zip(om)
                    .flat_map(|(&r, &[o, m])| [o, unorm8(r), m, 255])
                    .collect()
            }
            Role::Anisotropy => level.anisotropy_rgba8(),
        })
        .collect()
}

/// The vkFormat of `role`'s file.
pub fn format_of(role: Role) -> Format {
    match role {
        Role::Roughness => Format::R8_UNORM,
        Role::Normal | Role::Orm | Role::Anisotropy => Format::R8G8B8A8_UNORM,
    }
}

/// The KTX2 file of `role`.
pub fn encode(levels: &[EngineLevel], role: Role, orm: Option<&[Vec<[u8; 2]>]>) -> Vec<u8> {
    let raw = raw_levels(levels, role, orm);
    let kv = vec![
        ("mipfit.content", content_key(role).to_string()),
        ("mipfit.version", env!("CARGO_PKG_VERSION").to_string()),
    ];
    mipfit_io::encode_levels_ktx2(format_of(role), levels[0].width, levels[0].height, &raw, kv)
}

/// Reads a metallic-roughness image and returns, for every level, the (R, B) of each texel:
/// the image resized to the level's size (triangle filter) when its size differs.
///
/// # Errors
/// [`IoError`] when the image cannot be read or decoded.
pub fn load_mr(path: &Path, levels: &[EngineLevel]) -> Result<Vec<Vec<[u8; 2]>>, IoError> {
    let bytes = std::fs::read(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        op: "read",
        error,
    })?;
    let img = image::load_from_memory(&bytes)
        .map_err(|e| IoError::Decode {
            path: path.to_path_buf(),
            message: format!("cannot decode the metallic-roughness image: {e}"),
        })?
        .to_rgba8();
    Ok(levels
        .iter()
        .map(|level| {
            let resized;
            let src = if img.dimensions() == (level.width, level.height) {
                &img
            } else {
                resized =
                    image::imageops::resize(&img, level.width, level.height, FilterType::Triangle);
                &resized
            };
            src.pixels().map(|p| [p[0], p[2]]).collect()
        })
        .collect())
}
