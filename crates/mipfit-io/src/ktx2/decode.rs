//! Decoding a mipfit chain from KTX2 bytes, bit for bit, with its per-texel `k` companion.
//!
//! Based on: SPEC §5 (the chain file: vkFormat 109, rgba = (n, p), full chain, `mipfit.*`
//! metadata) and the layout written by [`super::write`].
//!
//! A chain is a vkFormat-109, 2-D, one-face, non-array, uncompressed texture with no error in
//! [`super::validate_ktx2`]'s structural areas (the first one found is the error). Values are
//! decoded bit for bit; non-finite values and negative powers are refused.
//!
//! Metadata: `mipfit.ks` gives the uniform `k` (`per-texel`: from the companion
//! `<stem>.k.ktx2`, see [`decode_chain_ktx2_with_k`]); a file without `mipfit.ks` (written by
//! another tool) reads with `k = 1`, and missing `mipfit.method`, `mipfit.error`,
//! `mipfit.input`, `mipfit.power` read as `unknown`; `mipfit.*` keys other than the reserved
//! ones become [`ChainInfo::extra`].
//!
//! Limitations: the whole file is in memory while decoding (file bytes plus 20 bytes per texel
//! of `Lobe`s; see [`crate::probe_ktx2`] to know before reading).

use std::path::Path;

use mipfit_core::{Brdf, ChainInfo, Lobe, LobeMap, Named, ParamChain};

use super::error::{Ktx2Error, Ktx2ErrorKind};
use super::info::{ktx2_info, Ktx2Info, Ktx2LevelInfo};
use super::problem::{Area, ProblemId};
use super::validate::validate_ktx2;
use super::write::{aniso_companion_path, k_companion_path};
use super::{
    get, KS_PER_TEXEL, RESERVED_KEYS, VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R32_SFLOAT,
};
use crate::decode::read_bytes;
use crate::error::IoError;

/// Checks that `bytes` is a valid 2-D float KTX2 of `vk_format` and returns its summary.
fn open(bytes: &[u8], vk_format: u32) -> Result<Ktx2Info, Ktx2Error> {
    let info = ktx2_info(bytes)?;
    if info.vk_format != vk_format {
        return Err(Ktx2Error::new(
            Ktx2ErrorKind::Unsupported,
            format!("vkFormat {}, expected {vk_format}", info.vk_format),
        ));
    }
    let shape_problem = if info.pixel_height == 0 {
        Some("1-D texture".to_string())
    } else if info.pixel_depth != 0 {
        Some("3-D texture".to_string())
    } else if info.layer_count != 0 {
        Some(format!("array texture ({} layers)", info.layer_count))
    } else if info.face_count != 1 {
        Some(format!("{} faces", info.face_count))
    } else if info.supercompression_scheme != 0 {
        Some(format!(
            "supercompression scheme {}",
            info.supercompression_scheme
        ))
    } else {
        None
    };
    if let Some(s) = shape_problem {
        return Err(Ktx2Error::new(
            Ktx2ErrorKind::Unsupported,
            format!("{s}; mipfit chains are plain 2-D textures"),
        ));
    }
    // Structural errors only: warnings do not prevent decoding, and mipfit's metadata is judged
    // by the decoder itself (with the values it reads).
    let errors: Vec<_> = validate_ktx2(bytes)
        .into_iter()
        .filter(|p| p.is_error() && p.id.area() != Area::Mipfit)
        .collect();
    if let Some(first) = errors.first() {
        let more = match errors.len() {
            1 => String::new(),
            n => format!(" (and {} more problems)", n - 1),
        };
        let message = format!("invalid KTX2: {}{more}", first.message);
        return Err(Ktx2Error::from_problem(first.id, message));
    }
    Ok(info)
}

/// The bytes of one level; `open` has checked that it lies within the file.
fn level_data<'a>(bytes: &'a [u8], lv: &Ktx2LevelInfo) -> Result<&'a [u8], Ktx2Error> {
    get(bytes, lv.byte_offset, lv.byte_length).ok_or_else(|| {
        let message = format!("level {} runs past the end", lv.level);
        Ktx2Error::new(Ktx2ErrorKind::Truncated, message)
    })
}

fn f32_at(data: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]])
}

fn decode_chain(bytes: &[u8], k_bytes: Option<&[u8]>) -> Result<ParamChain, Ktx2Error> {
    let info = open(bytes, VK_FORMAT_R32G32B32A32_SFLOAT)?;
    let text = |key: &str| info.value(key).unwrap_or("unknown").to_string();
    // Files without the key were written before it existed: Blinn-Phong.
    let brdf = match info.value("mipfit.brdf") {
        None => Brdf::BlinnPhong,
        Some(name) => Brdf::from_name(name).ok_or_else(|| Ktx2Error {
            problem: Some(ProblemId::BrdfUnknown),
            ..Ktx2Error::new(
                Ktx2ErrorKind::Unsupported,
                format!("mipfit.brdf is '{name}', not one of {}", Brdf::names()),
            )
        })?,
    };
    let chain_info = ChainInfo {
        brdf,
        method: text("mipfit.method"),
        error_integral: text("mipfit.error"),
        input_convention: text("mipfit.input"),
        power_source: text("mipfit.power"),
        extra: info
            .key_values
            .iter()
            .filter_map(|(k, v)| {
                let name = k.strip_prefix("mipfit.")?;
                if RESERVED_KEYS.contains(&name) {
                    return None;
                }
                let v = std::str::from_utf8(v.strip_suffix(&[0]).unwrap_or(v)).ok()?;
                Some((name.to_string(), v.to_string()))
            })
            .collect(),
    };
    let ks = info.value("mipfit.ks");
    let uniform_k = match ks {
        None => Some(1.0),
        Some(KS_PER_TEXEL) => None,
        Some(s) => match s.parse::<f32>() {
            Ok(k) if k.is_finite() => Some(k),
            _ => {
                return Err(Ktx2Error::new(
                    Ktx2ErrorKind::InvalidValue,
                    format!("mipfit.ks is '{s}', not a finite number"),
                ))
            }
        },
    };

    let mut levels = Vec::with_capacity(info.levels.len());
    for lv in &info.levels {
        let data = level_data(bytes, lv)?;
        let (w, h) = (lv.width, lv.height);
        let mut lobes = Vec::with_capacity(w as usize * h as usize);
        for (t, texel) in data.chunks_exact(16).enumerate() {
            let v = [
                f32_at(texel, 0),
                f32_at(texel, 4),
                f32_at(texel, 8),
                f32_at(texel, 12),
            ];
            if v.iter().any(|x| !x.is_finite()) || v[3] < 0.0 {
                let what = if v[3] < 0.0 {
                    "negative power"
                } else {
                    "non-finite value"
                };
                return Err(Ktx2Error::new(
                    Ktx2ErrorKind::InvalidValue,
                    format!(
                        "level {} texel ({}, {}): {what} ({}, {}, {}, {})",
                        lv.level,
                        t % w as usize,
                        t / w as usize,
                        v[0],
                        v[1],
                        v[2],
                        v[3]
                    ),
                ));
            }
            lobes.push(Lobe {
                n: [v[0], v[1], v[2]],
                k: uniform_k.unwrap_or(1.0),
                p: brdf.sharpness_of_stored(v[3]),
            });
        }
        levels.push(LobeMap {
            width: w,
            height: h,
            lobes,
        });
    }

    if uniform_k.is_none() {
        let k_bytes = k_bytes.ok_or_else(needs_companion)?;
        apply_k(&mut levels, &info, k_bytes).map_err(Ktx2Error::at_companion)?;
    }
    Ok(ParamChain {
        levels,
        info: chain_info,
        aniso: None,
    })
}

fn apply_k(levels: &mut [LobeMap], main: &Ktx2Info, k_bytes: &[u8]) -> Result<(), Ktx2Error> {
    let info = open(k_bytes, VK_FORMAT_R32_SFLOAT)?;
    if (info.pixel_width, info.pixel_height, info.levels.len())
        != (main.pixel_width, main.pixel_height, main.levels.len())
    {
        return Err(Ktx2Error::new(
            Ktx2ErrorKind::Inconsistent,
            format!(
                "{}x{} with {} levels, but the chain is {}x{} with {} levels",
                info.pixel_width,
                info.pixel_height,
                info.levels.len(),
                main.pixel_width,
                main.pixel_height,
                main.levels.len()
            ),
        ));
    }
    for (lv, level) in info.levels.iter().zip(levels.iter_mut()) {
        let data = level_data(k_bytes, lv)?;
        for (t, (lobe, k)) in level.lobes.iter_mut().zip(data.chunks_exact(4)).enumerate() {
            let k = f32_at(k, 0);
            if !k.is_finite() {
                let w = lv.width as usize;
                return Err(Ktx2Error::new(
                    Ktx2ErrorKind::InvalidValue,
                    format!(
                        "level {} texel ({}, {}): k is not finite",
                        lv.level,
                        t % w,
                        t / w
                    ),
                ));
            }
            lobe.k = k;
        }
    }
    Ok(())
}

/// Decodes a mipfit chain from KTX2 bytes (vkFormat 109; see the module documentation).
///
/// # Errors
/// A [`Ktx2Error`] whose kind says what is wrong: `NotKtx2`; `Truncated` or `Corrupt` (fails
/// [`validate_ktx2`], the first structural error named, with [`Ktx2Error::problem`]);
/// `Unsupported` (not a 2-D vkFormat-109 texture); `InvalidValue` (non-finite values, a
/// negative power, unusable `mipfit.ks`); `NeedsCompanion` (`mipfit.ks = per-texel`: use
/// [`decode_chain_ktx2_with_k`] or [`read_chain`]).
pub fn decode_chain_ktx2(bytes: &[u8]) -> Result<ParamChain, Ktx2Error> {
    decode_chain(bytes, None)
}

/// Decodes a chain whose `k` is per texel: `bytes` is the main file, `k_bytes` the companion
/// `.k.ktx2` (vkFormat 100, same size and level count). `k_bytes` is ignored when the main file
/// has a uniform `k`.
///
/// # Errors
/// As [`decode_chain_ktx2`], and a companion that is invalid (the same kinds, with
/// [`Ktx2Error::in_companion`] set) or does not match the chain (`Inconsistent`).
pub fn decode_chain_ktx2_with_k(bytes: &[u8], k_bytes: &[u8]) -> Result<ParamChain, Ktx2Error> {
    decode_chain(bytes, Some(k_bytes))
}

/// Reads a chain file, and its companion `<stem>.k.ktx2` when `mipfit.ks = per-texel`, and
/// `<stem>.aniso.ktx2` when `mipfit.lobe = aniso`.
///
/// # Errors
/// - [`IoError::Io`]: a file cannot be read.
/// - [`IoError::Decode`]: empty, truncated or structurally invalid KTX2.
/// - [`IoError::Unsupported`]: a valid KTX2 that is not a 2-D vkFormat-109 texture.
/// - [`IoError::InvalidInput`]: unusable values or metadata, or a companion that does not match
///   (these errors name the companion file).
pub fn read_chain(path: &Path) -> Result<ParamChain, IoError> {
    let bytes = read_bytes(path)?;
    if bytes.is_empty() {
        return Err(IoError::decode(path, "empty file"));
    }
    let k_path = k_companion_path(path);
    let mut chain = match decode_chain(&bytes, None) {
        Err(e) if e.kind == Ktx2ErrorKind::NeedsCompanion => {
            let k_bytes = read_bytes(&k_path)?;
            if k_bytes.is_empty() {
                return Err(IoError::decode(&k_path, "empty file"));
            }
            decode_chain(&bytes, Some(&k_bytes)).map_err(|e| e.into_io(path, &k_path))
        }
        other => other.map_err(|e| e.into_io(path, &k_path)),
    }?;
    if has_aniso(&chain) {
        let a_path = aniso_companion_path(path);
        let a_bytes = read_bytes(&a_path)?;
        if a_bytes.is_empty() {
            return Err(IoError::decode(&a_path, "empty file"));
        }
        chain.aniso =
            Some(decode_aniso_ktx2(&a_bytes, &chain).map_err(|e| e.into_io(&a_path, &a_path))?);
    }
    Ok(chain)
}

/// Whether the chain's metadata says its lobes are anisotropic (`mipfit.lobe = aniso`), so
/// that its anisotropy is in the companion `<stem>.aniso.ktx2`.
pub fn has_aniso(chain: &ParamChain) -> bool {
    chain
        .info
        .extra
        .iter()
        .any(|(k, v)| k == "lobe" && v == "aniso")
}

/// Decodes the anisotropy companion of `chain` (vkFormat 109, rgba = `(d_x, d_y, s, 0)`, the
/// chain's size and level count; see [`super::write`]).
///
/// # Errors
/// As [`decode_chain_ktx2`]; `Inconsistent` for another size or level count; `InvalidValue`
/// for a non-finite value, a strength outside `[0, 1]` or a direction of zero length.
pub fn decode_aniso_ktx2(
    bytes: &[u8],
    chain: &ParamChain,
) -> Result<Vec<mipfit_core::aniso::AnisoMap>, Ktx2Error> {
    use mipfit_core::aniso::{Aniso, AnisoMap};
    let info = open(bytes, VK_FORMAT_R32G32B32A32_SFLOAT)?;
    let first = &chain.levels[0];
    if (info.pixel_width, info.pixel_height, info.levels.len())
        != (first.width, first.height, chain.levels.len())
    {
        return Err(Ktx2Error::new(
            Ktx2ErrorKind::Inconsistent,
            format!(
                "anisotropy is {}x{} with {} levels, but the chain is {}x{} with {} levels",
                info.pixel_width,
                info.pixel_height,
                info.levels.len(),
                first.width,
                first.height,
                chain.levels.len()
            ),
        ));
    }
    let mut maps = Vec::with_capacity(info.levels.len());
    for lv in &info.levels {
        let data = level_data(bytes, lv)?;
        let mut texels = Vec::with_capacity(lv.width as usize * lv.height as usize);
        for (t, texel) in data.chunks_exact(16).enumerate() {
            let (dx, dy, s) = (f32_at(texel, 0), f32_at(texel, 4), f32_at(texel, 8));
            let bad = if !(dx.is_finite() && dy.is_finite() && s.is_finite()) {
                Some("non-finite value")
            } else if !(0.0..=1.0).contains(&s) {
                Some("strength outside [0, 1]")
            } else if dx * dx + dy * dy < 1e-6 {
                Some("direction of zero length")
            } else {
                None
            };
            if let Some(what) = bad {
                let w = lv.width as usize;
                return Err(Ktx2Error::new(
                    Ktx2ErrorKind::InvalidValue,
                    format!(
                        "anisotropy level {} texel ({}, {}): {what} ({dx}, {dy}, {s})",
                        lv.level,
                        t % w,
                        t / w
                    ),
                ));
            }
            texels.push(Aniso { d: [dx, dy], s });
        }
        maps.push(AnisoMap {
            width: lv.width,
            height: lv.height,
            texels,
        });
    }
    Ok(maps)
}

/// The error of a per-texel chain decoded without its companion.
fn needs_companion() -> Ktx2Error {
    Ktx2Error::new(
        Ktx2ErrorKind::NeedsCompanion,
        "mipfit.ks is 'per-texel': k is in the companion .k.ktx2 file \
         (use read_chain or decode_chain_ktx2_with_k)",
    )
}
