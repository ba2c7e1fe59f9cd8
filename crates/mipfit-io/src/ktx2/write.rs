//! The parameter chain as a KTX2 file: an exact, minimal KTX2 writer for uncompressed
//! 32-bit float data with a full MIP chain.
//!
//! Based on: SPEC §5 (one KTX2 file, vkFormat 109 = `VK_FORMAT_R32G32B32A32_SFLOAT`, full chain,
//! level 0 = the decoded input, rgba = (n.x, n.y, n.z, p), canonical +Y), the KTX 2.0
//! specification (file layout, alignment, key/value data) and KTX-Software's
//! `lib/dfdutils/createdfd.c` (the data format descriptor libktx writes).
//!
//! File layout, in order (all little-endian):
//! 1. The 80-byte header: vkFormat 109, typeSize 4, pixelWidth/Height = level 0, pixelDepth 0,
//!    layerCount 0, faceCount 1, levelCount = number of levels, supercompressionScheme 0,
//!    sgdByteOffset/Length 0.
//! 2. The level index, 24 bytes per level, **level 0 first**.
//! 3. The data format descriptor: `u32` total size (92), then one basic block as
//!    `createDFDUnpacked(0, 4, 4, 0, s_SFLOAT)` makes it: version 2, colour model RGBSDA,
//!    primaries BT.709, transfer linear, straight alpha, 1×1×1×1 texel block, bytesPlane0 16,
//!    four 32-bit samples R, G, B, A at bit offsets 0/32/64/96 with qualifiers SIGNED|FLOAT,
//!    sampleLower `0xBF800000` (−1.0f) and sampleUpper `0x3F800000` (1.0f). Built with
//!    `ktx2::dfd::Basic::from_format_with` (see `dfd_bytes` in [`super`]) and checked byte for
//!    byte in the tests.
//! 4. Key/value data, entries sorted by key bytes, each `u32 length | key NUL value NUL |` zero
//!    padding to 4: `KTXorientation` = `rd`, `KTXwriter` = `mipfit <version>`, `mipfit.error`,
//!    `mipfit.input`, `mipfit.ks` (the uniform k as shortest round-trip decimal text, or
//!    `per-texel`), `mipfit.method`, `mipfit.power`, `mipfit.version`.
//! 5. Level data, **smallest level first**, each level starting at a multiple of
//!    lcm(texel size, 4) = 16 bytes, zero padding in between; level 0 ends the file.
//!
//! When `k` is not uniform, it goes into a companion file `<stem>.k.ktx2` with the same layout,
//! vkFormat 100 (`VK_FORMAT_R32_SFLOAT`, 4-byte alignment), keys `KTXorientation`, `KTXwriter`,
//! `mipfit.content` = `k` and `mipfit.version`.
//!
//! A chain with anisotropic lobes (`mipfit.lobe` = `aniso`) has a companion
//! `<stem>.aniso.ktx2` with the same layout and vkFormat 109, rgba = `(d_x, d_y, s, 0)` (SPEC
//! §7), keys `KTXorientation`, `KTXwriter`, `mipfit.content` = `anisotropy` and
//! `mipfit.version`.
//!
//! Limitations: 2-D textures only (no arrays, cube maps or 3-D); no supercompression; metadata
//! strings have NUL characters removed (a NUL would end the value).

use std::path::{Path, PathBuf};

use ::ktx2::{Format, Header, Index, LevelIndex};
use mipfit_core::chain::{level_count, level_size};
use mipfit_core::{Brdf, Named, ParamChain};

use super::error::{Ktx2Error, Ktx2ErrorKind};
use super::{align_up, dfd_bytes, lcm, texel_bytes, KS_PER_TEXEL, RESERVED_KEYS, WRITER};
use crate::atomic::write_files_atomic;
use crate::error::IoError;

/// Checks that a chain can be written: at least one level, level 0 not empty, level sizes as
/// SPEC §3 (`max(1, floor(size0 / 2^L))`), no more levels than a full chain, and
/// `width × height` lobes per level.
///
/// # Errors
/// A [`Ktx2Error`] of kind [`Ktx2ErrorKind::Inconsistent`] describing the first problem.
pub fn check_chain(chain: &ParamChain) -> Result<(), Ktx2Error> {
    let fail = |message: String| Err(Ktx2Error::new(Ktx2ErrorKind::Inconsistent, message));
    let Some(first) = chain.levels.first() else {
        return fail("chain has no levels".into());
    };
    let (w0, h0) = (first.width, first.height);
    if w0 == 0 || h0 == 0 {
        return fail(format!("level 0 is {w0}x{h0}"));
    }
    let full = level_count(w0, h0) as usize;
    if chain.levels.len() > full {
        return fail(format!(
            "{} levels, but a {w0}x{h0} chain has at most {full}",
            chain.levels.len()
        ));
    }
    for (l, level) in chain.levels.iter().enumerate() {
        let (w, h) = (level_size(w0, l as u32), level_size(h0, l as u32));
        if (level.width, level.height) != (w, h) {
            return fail(format!(
                "level {l} is {}x{}, expected {w}x{h}",
                level.width, level.height
            ));
        }
        if level.lobes.len() != w as usize * h as usize {
            return fail(format!(
                "level {l} has {} lobes, expected {}",
                level.lobes.len(),
                w as usize * h as usize
            ));
        }
    }
    if let Some(maps) = &chain.aniso {
        if maps.len() != chain.levels.len() {
            return fail(format!(
                "{} anisotropy levels for {} levels",
                maps.len(),
                chain.levels.len()
            ));
        }
        for (l, (m, level)) in maps.iter().zip(&chain.levels).enumerate() {
            if (m.width, m.height) != (level.width, level.height)
                || m.texels.len() != level.lobes.len()
            {
                return fail(format!(
                    "anisotropy level {l} is {}x{} with {} texels, expected {}x{}",
                    m.width,
                    m.height,
                    m.texels.len(),
                    level.width,
                    level.height
                ));
            }
        }
    }
    Ok(())
}

/// The uniform `k` of a chain (every lobe of every level equal), if it has one.
pub fn chain_uniform_k(chain: &ParamChain) -> Option<f32> {
    let k = chain.levels.first()?.uniform_k()?;
    chain
        .levels
        .iter()
        .all(|l| l.uniform_k() == Some(k))
        .then_some(k)
}

/// Encodes a chain as a KTX2 file, vkFormat 109 (see the module documentation for the layout).
///
/// `mipfit.ks` is the uniform `k` (see [`chain_uniform_k`]) or `per-texel`; in the latter case
/// also write [`encode_k_ktx2`].
///
/// # Panics
/// If [`check_chain`] fails (a malformed chain is a programming error; [`write_chain`] checks
/// first and returns an error instead).
pub fn encode_chain_ktx2(chain: &ParamChain) -> Vec<u8> {
    if let Err(e) = check_chain(chain) {
        panic!("encode_chain_ktx2: malformed chain: {e}");
    }
    let brdf = chain.info.brdf;
    let levels: Vec<Vec<u8>> = chain
        .levels
        .iter()
        .map(|level| {
            let mut data = Vec::with_capacity(level.lobes.len() * 16);
            for lobe in &level.lobes {
                let stored = brdf.stored_value(lobe.p);
                for v in [lobe.n[0], lobe.n[1], lobe.n[2], stored] {
                    data.extend_from_slice(&v.to_le_bytes());
                }
            }
            data
        })
        .collect();
    let first = &chain.levels[0];
    encode(
        Format::R32G32B32A32_SFLOAT,
        first.width,
        first.height,
        &levels,
        chain_kv(&chain.info, chain_uniform_k(chain))
            .iter()
            .map(|(k, v)| (k.as_str(), v.clone()))
            .collect(),
    )
}

/// The key/value entries of a chain file (module docs) for `info`, with `mipfit.ks` the
/// uniform `k`, or `per-texel` for `None`.
pub(super) fn chain_kv(
    info: &mipfit_core::ChainInfo,
    uniform_k: Option<f32>,
) -> Vec<(String, String)> {
    let ks = match uniform_k {
        Some(k) => format!("{k}"),
        None => KS_PER_TEXEL.to_string(),
    };
    let extra_keys: Vec<String> = info
        .extra
        .iter()
        .map(|(k, _)| format!("mipfit.{k}"))
        .collect();
    let mut kv = vec![
        ("mipfit.error", info.error_integral.clone()),
        ("mipfit.input", info.input_convention.clone()),
        ("mipfit.ks", ks),
        ("mipfit.method", info.method.clone()),
        ("mipfit.power", info.power_source.clone()),
        ("mipfit.version", env!("CARGO_PKG_VERSION").to_string()),
    ];
    // Blinn-Phong is the model of files without the key (written before it existed), so it is
    // not written: Blinn-Phong chains keep their bytes.
    if info.brdf != Brdf::BlinnPhong {
        kv.push(("mipfit.brdf", info.brdf.name().to_string()));
    }
    for (key, (name, value)) in extra_keys.iter().zip(&info.extra) {
        if !RESERVED_KEYS.contains(&name.as_str()) {
            kv.push((key.as_str(), value.clone()));
        }
    }
    kv.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

/// Encodes the per-texel `k` of a chain as a KTX2 file, vkFormat 100 (`R32_SFLOAT`), same
/// layout as [`encode_chain_ktx2`].
///
/// # Panics
/// If [`check_chain`] fails.
pub fn encode_k_ktx2(chain: &ParamChain) -> Vec<u8> {
    if let Err(e) = check_chain(chain) {
        panic!("encode_k_ktx2: malformed chain: {e}");
    }
    let levels: Vec<Vec<u8>> = chain
        .levels
        .iter()
        .map(|level| level.lobes.iter().flat_map(|l| l.k.to_le_bytes()).collect())
        .collect();
    let kv = vec![
        ("mipfit.content", "k".to_string()),
        ("mipfit.version", env!("CARGO_PKG_VERSION").to_string()),
    ];
    let first = &chain.levels[0];
    encode(Format::R32_SFLOAT, first.width, first.height, &levels, kv)
}

/// The companion file of `path` that holds per-texel `k`: `<stem>.k.ktx2` in the same
/// directory (`out.ktx2` → `out.k.ktx2`).
pub fn k_companion_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}.k.ktx2"))
}

/// The companion file of `path` that holds the anisotropy (`--lobe aniso`):
/// `<stem>.aniso.ktx2` in the same directory (SPEC §7).
pub fn aniso_companion_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}.aniso.ktx2"))
}

/// Encodes the anisotropy of a chain (`chain.aniso`) as a KTX2 file, vkFormat 109 with the
/// layout of [`encode_chain_ktx2`]: rgba = `(d_x, d_y, s, 0)` per texel (SPEC §7), keys
/// `mipfit.content` = `anisotropy` and `mipfit.version`.
///
/// # Panics
/// If the chain has no anisotropy or [`check_chain`] fails.
pub fn encode_aniso_ktx2(chain: &ParamChain) -> Vec<u8> {
    if let Err(e) = check_chain(chain) {
        panic!("encode_aniso_ktx2: malformed chain: {e}");
    }
    let maps = chain
        .aniso
        .as_ref()
        .expect("encode_aniso_ktx2: no anisotropy");
    let levels: Vec<Vec<u8>> = maps
        .iter()
        .map(|m| {
            let mut data = Vec::with_capacity(m.texels.len() * 16);
            for a in &m.texels {
                for v in [a.d[0], a.d[1], a.s, 0.0] {
                    data.extend_from_slice(&v.to_le_bytes());
                }
            }
            data
        })
        .collect();
    let kv = vec![
        ("mipfit.content", "anisotropy".to_string()),
        ("mipfit.version", env!("CARGO_PKG_VERSION").to_string()),
    ];
    let first = &chain.levels[0];
    encode(
        Format::R32G32B32A32_SFLOAT,
        first.width,
        first.height,
        &levels,
        kv,
    )
}

/// Writes a chain to `path` (and its per-texel `k` to [`k_companion_path`] when `k` is not
/// uniform, and its anisotropy to [`aniso_companion_path`] when it has one), atomically (see
/// [`crate::atomic`]: every file or none). Returns the files written.
///
/// With a uniform `k`, a companion left beside `path` by an earlier per-texel write is not
/// touched; readers ignore it, because they only look for it when `mipfit.ks` is `per-texel`.
///
/// # Errors
/// - [`IoError::InvalidInput`]: the chain fails [`check_chain`].
/// - [`IoError::OutputExists`]: a destination exists and `force` is false (nothing is written).
/// - [`IoError::Io`]: the file system refused.
pub fn write_chain(path: &Path, chain: &ParamChain, force: bool) -> Result<Vec<PathBuf>, IoError> {
    check_chain(chain).map_err(|e| IoError::invalid(path, format!("cannot write chain: {e}")))?;
    let mut files: Vec<(PathBuf, Vec<u8>)> = vec![(path.to_path_buf(), encode_chain_ktx2(chain))];
    if chain_uniform_k(chain).is_none() {
        files.push((k_companion_path(path), encode_k_ktx2(chain)));
    }
    if chain.aniso.is_some() {
        files.push((aniso_companion_path(path), encode_aniso_ktx2(chain)));
    }
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    write_files_atomic(&refs, force)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// Lays out a KTX2 file of uncompressed 8-bit levels (vkFormat 37 `R8G8B8A8_UNORM` or 9
/// `R8_UNORM`) the way the chain is laid out (linear transfer, BT.709 primaries, `KTXorientation`
/// `rd`, `KTXwriter`), with the extra key/value entries `kv`. `levels[0]` is the largest level,
/// each tightly packed rows. Used by `mipfit-export` for its engine files.
///
/// # Panics
/// For any other format.
pub fn encode_levels_ktx2(
    format: Format,
    width: u32,
    height: u32,
    levels: &[Vec<u8>],
    kv: Vec<(&str, String)>,
) -> Vec<u8> {
    assert!(
        matches!(
            format.value(),
            super::VK_FORMAT_R8G8B8A8_UNORM | super::VK_FORMAT_R8_UNORM
        ),
        "encode_levels_ktx2: unsupported format {format:?}"
    );
    encode(format, width, height, levels, kv)
}

/// Serializes key/value entries, sorted by key bytes.
fn encode_kvd(mut entries: Vec<(&str, String)>) -> Vec<u8> {
    entries.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut out = Vec::new();
    for (key, value) in entries {
        let value = value.replace('\0', "");
        let len = key.len() + 1 + value.len() + 1;
        out.extend_from_slice(&(len as u32).to_le_bytes());
        out.extend_from_slice(key.as_bytes());
        out.push(0);
        out.extend_from_slice(value.as_bytes());
        out.push(0);
        out.resize(align_up(out.len() as u64, 4) as usize, 0);
    }
    out
}

/// Lays out one KTX2 file. `levels[0]` is the largest level.
fn encode(
    format: Format,
    width: u32,
    height: u32,
    levels: &[Vec<u8>],
    kv: Vec<(&str, String)>,
) -> Vec<u8> {
    let lengths: Vec<u64> = levels.iter().map(|l| l.len() as u64).collect();
    let (mut out, index) = layout(format, width, height, &lengths, kv);
    for l in (0..levels.len()).rev() {
        out.resize(index[l].byte_offset as usize, 0);
        out.extend_from_slice(&levels[l]);
    }
    out
}

/// The bytes of a KTX2 file before its level data (header, level index, DFD, key/value data)
/// and its level index, for levels of `lengths` bytes (`lengths[0]` the largest level). The
/// levels follow, smallest first, each at its `byte_offset` with zero padding before it.
pub(super) fn layout(
    format: Format,
    width: u32,
    height: u32,
    lengths: &[u64],
    mut kv: Vec<(&str, String)>,
) -> (Vec<u8>, Vec<LevelIndex>) {
    let (dfd, type_size) = dfd_bytes(format);
    kv.push(("KTXorientation", "rd".to_string()));
    kv.push(("KTXwriter", WRITER.to_string()));
    let kvd = encode_kvd(kv);

    let n = lengths.len();
    let dfd_offset = Header::LENGTH + n * LevelIndex::LENGTH;
    let kvd_offset = dfd_offset + dfd.len();
    let align = lcm(
        texel_bytes(format).expect("mipfit writes 109, 100, 37 or 9"),
        4,
    );

    // Level data, smallest level first.
    let mut index = vec![
        LevelIndex {
            byte_offset: 0,
            byte_length: 0,
            uncompressed_byte_length: 0
        };
        n
    ];
    let mut offset = (kvd_offset + kvd.len()) as u64;
    for l in (0..n).rev() {
        offset = align_up(offset, align);
        let len = lengths[l];
        index[l] = LevelIndex {
            byte_offset: offset,
            byte_length: len,
            uncompressed_byte_length: len,
        };
        offset += len;
    }
    let header = Header {
        format: Some(format),
        type_size,
        pixel_width: width,
        pixel_height: height,
        pixel_depth: 0,
        layer_count: 0,
        face_count: 1,
        level_count: n as u32,
        supercompression_scheme: None,
        index: Index {
            dfd_byte_offset: dfd_offset as u32,
            dfd_byte_length: dfd.len() as u32,
            kvd_byte_offset: kvd_offset as u32,
            kvd_byte_length: kvd.len() as u32,
            sgd_byte_offset: 0,
            sgd_byte_length: 0,
        },
    };

    let mut out = Vec::with_capacity(kvd_offset + kvd.len());
    out.extend_from_slice(&header.as_bytes());
    for entry in &index {
        out.extend_from_slice(&entry.as_bytes());
    }
    out.extend_from_slice(&dfd);
    out.extend_from_slice(&kvd);
    (out, index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kvd_is_sorted_nul_terminated_and_padded() {
        let kvd = encode_kvd(vec![
            ("b", "x".into()),
            ("KTXa", "yy".into()),
            ("a", "".into()),
        ]);
        // "KTXa\0yy\0" (8), "a\0\0" (3 + 1 pad), "b\0x\0" (4)
        let expect: Vec<u8> = [
            &8u32.to_le_bytes()[..],
            b"KTXa\0yy\0",
            &3u32.to_le_bytes()[..],
            b"a\0\0\0",
            &4u32.to_le_bytes()[..],
            b"b\0x\0",
        ]
        .concat();
        assert_eq!(kvd, expect);
    }

    #[test]
    fn companion_path() {
        assert_eq!(
            k_companion_path(Path::new("d/out.ktx2")),
            Path::new("d/out.k.ktx2")
        );
        assert_eq!(k_companion_path(Path::new("out")), Path::new("out.k.ktx2"));
    }
}
