//! Reading KTX2 files back: the parameter chain, a structural summary, and a validator.
//!
//! Based on: the KTX 2.0 specification (header, level index, DFD, key/value data, alignment),
//! SPEC §5 and the layout documented in [`crate::ktx2_write`].
//!
//! Three entry points, all safe on arbitrary bytes (every offset, length and product is checked;
//! truncated or corrupt files give errors, never panics, and nothing is allocated from an
//! unchecked count — there is a fuzz target, `fuzz/fuzz_targets/ktx2_reader.rs`):
//! - [`ktx2_info`]: header fields, per-level offsets/lengths/sizes, the basic DFD block and all
//!   key/value pairs, without judging them;
//! - [`validate_ktx2`]: mipfit's own structural checks of any uncompressed KTX2 file (and the
//!   exact DFD for the two formats mipfit writes);
//! - [`decode_chain_ktx2`] / [`read_chain`]: a mipfit chain (vkFormat 109, 2-D, one face, no
//!   supercompression) that passes [`validate_ktx2`], values bit for bit.
//!
//! Metadata: `mipfit.ks` gives the uniform `k` (`per-texel`: from the companion
//! `<stem>.k.ktx2`, see [`decode_chain_ktx2_with_k`]); a file without `mipfit.ks` (written by
//! another tool) reads with `k = 1`, and missing `mipfit.method`, `mipfit.error`,
//! `mipfit.input`, `mipfit.power` read as `unknown`.
//!
//! Limitations: the validator is not a replacement for KTX-Software's `ktx2check` (CI runs both,
//! see `tools/ktx/`): it does not check supercompressed data, format-specific DFDs other than
//! 109 and 100, or the meaning of standard metadata values other than `KTXorientation`'s form.
//! Non-finite values and negative powers are rejected on decoding.

use std::path::Path;

use ktx2::Format;
use mipfit_core::chain::level_size;
use mipfit_core::{ChainInfo, Lobe, LobeMap, ParamChain};

use crate::decode::read_bytes;
use crate::error::IoError;
use crate::ktx2_write::{
    align_up, dfd_bytes, k_companion_path, lcm, KS_PER_TEXEL, MAGIC, VK_FORMAT_R32G32B32A32_SFLOAT,
    VK_FORMAT_R32_SFLOAT,
};

const HEADER_LEN: u64 = 80;
const LEVEL_INDEX_LEN: u64 = 24;

/// One level of a KTX2 file as its index and the header describe it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ktx2LevelInfo {
    /// Level number, 0 = largest.
    pub level: u32,
    /// Size of the level from the header: `max(1, pixelWidth >> level)` (0 stays 0 for height
    /// and depth of lower-dimensional textures).
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    pub byte_offset: u64,
    pub byte_length: u64,
    pub uncompressed_byte_length: u64,
}

/// One sample of a basic DFD block.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DfdSampleInfo {
    pub bit_offset: u16,
    /// Number of bits (the stored value plus one).
    pub bit_length: u32,
    /// Channel id (low 4 bits of the channel byte).
    pub channel_id: u8,
    /// Qualifiers (high 4 bits of the channel byte): 8 = float, 4 = signed, 2 = exponent,
    /// 1 = linear.
    pub qualifiers: u8,
    pub sample_lower: u32,
    pub sample_upper: u32,
}

/// The first basic block of the data format descriptor.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DfdBasicInfo {
    pub version_number: u16,
    pub descriptor_block_size: u16,
    pub color_model: u8,
    pub color_primaries: u8,
    pub transfer_function: u8,
    pub flags: u8,
    /// Texel block dimensions as stored (size minus one).
    pub texel_block_dimension: [u8; 4],
    pub bytes_planes: [u8; 8],
    pub samples: Vec<DfdSampleInfo>,
}

/// What a KTX2 file says about itself, unjudged (see [`validate_ktx2`] for the judging).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ktx2Info {
    pub file_len: u64,
    pub vk_format: u32,
    pub type_size: u32,
    pub pixel_width: u32,
    pub pixel_height: u32,
    pub pixel_depth: u32,
    pub layer_count: u32,
    pub face_count: u32,
    pub level_count: u32,
    pub supercompression_scheme: u32,
    pub dfd_byte_offset: u32,
    pub dfd_byte_length: u32,
    pub kvd_byte_offset: u32,
    pub kvd_byte_length: u32,
    pub sgd_byte_offset: u64,
    pub sgd_byte_length: u64,
    /// `max(1, levelCount)` entries, level 0 first.
    pub levels: Vec<Ktx2LevelInfo>,
    /// The first basic DFD block, when the DFD lies within the file and has one.
    pub dfd: Option<DfdBasicInfo>,
    /// Key/value pairs in file order, values as stored (usually with a trailing NUL). Parsing
    /// stops at the first malformed entry or at the end of the file.
    pub key_values: Vec<(String, Vec<u8>)>,
}

impl Ktx2Info {
    /// The value of `key` as text, without its trailing NUL; `None` if absent or not UTF-8.
    pub fn value(&self, key: &str) -> Option<&str> {
        let (_, v) = self.key_values.iter().find(|(k, _)| k == key)?;
        std::str::from_utf8(v.strip_suffix(&[0]).unwrap_or(v)).ok()
    }
}

#[inline]
fn get(bytes: &[u8], off: u64, len: u64) -> Option<&[u8]> {
    let start = usize::try_from(off).ok()?;
    let end = start.checked_add(usize::try_from(len).ok()?)?;
    bytes.get(start..end)
}

#[inline]
fn u32_at(bytes: &[u8], off: u64) -> Option<u32> {
    get(bytes, off, 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

#[inline]
fn u64_at(bytes: &[u8], off: u64) -> Option<u64> {
    get(bytes, off, 8).map(|b| {
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        u64::from_le_bytes(a)
    })
}

fn dim_at(size0: u32, level: u32) -> u32 {
    if size0 == 0 {
        0
    } else {
        level_size(size0, level)
    }
}

/// Summarizes a KTX2 file: header, level index, basic DFD block, key/value pairs.
///
/// # Errors
/// Only when the header or the level index cannot be read: shorter than the header, wrong
/// identifier, or a level index that runs past the end of the file.
pub fn ktx2_info(bytes: &[u8]) -> Result<Ktx2Info, String> {
    let file_len = bytes.len() as u64;
    if file_len < HEADER_LEN {
        return Err(format!(
            "{file_len} bytes, shorter than the 80-byte KTX2 header"
        ));
    }
    if bytes[..12] != MAGIC {
        return Err("not a KTX2 file (bad file identifier)".into());
    }
    let w = |i: u64| u32_at(bytes, 12 + 4 * i).unwrap_or(0);
    let mut info = Ktx2Info {
        file_len,
        vk_format: w(0),
        type_size: w(1),
        pixel_width: w(2),
        pixel_height: w(3),
        pixel_depth: w(4),
        layer_count: w(5),
        face_count: w(6),
        level_count: w(7),
        supercompression_scheme: w(8),
        dfd_byte_offset: w(9),
        dfd_byte_length: w(10),
        kvd_byte_offset: w(11),
        kvd_byte_length: w(12),
        sgd_byte_offset: u64_at(bytes, 64).unwrap_or(0),
        sgd_byte_length: u64_at(bytes, 72).unwrap_or(0),
        levels: Vec::new(),
        dfd: None,
        key_values: Vec::new(),
    };
    let n = info.level_count.max(1) as u64;
    let index_end = HEADER_LEN + n * LEVEL_INDEX_LEN; // ≤ 80 + 24·2³² — no overflow in u64
    if index_end > file_len {
        return Err(format!(
            "level index of {n} levels ends at byte {index_end}, past the end of the file \
             ({file_len} bytes)"
        ));
    }
    // n is bounded by the file length here, so this allocation is too.
    info.levels = (0..n)
        .map(|l| {
            let at = HEADER_LEN + l * LEVEL_INDEX_LEN;
            let l = l as u32;
            Ktx2LevelInfo {
                level: l,
                width: dim_at(info.pixel_width, l),
                height: dim_at(info.pixel_height, l),
                depth: dim_at(info.pixel_depth, l),
                byte_offset: u64_at(bytes, at).unwrap_or(0),
                byte_length: u64_at(bytes, at + 8).unwrap_or(0),
                uncompressed_byte_length: u64_at(bytes, at + 16).unwrap_or(0),
            }
        })
        .collect();
    if let Some(dfd) = get(
        bytes,
        info.dfd_byte_offset as u64,
        info.dfd_byte_length as u64,
    ) {
        info.dfd = parse_basic_dfd(dfd);
    }
    if let Some(kvd) = get(
        bytes,
        info.kvd_byte_offset as u64,
        info.kvd_byte_length as u64,
    ) {
        let (entries, _) = parse_kvd(kvd);
        info.key_values = entries
            .into_iter()
            .map(|(k, v)| (String::from_utf8_lossy(k).into_owned(), v.to_vec()))
            .collect();
    }
    Ok(info)
}

/// Parses the first block of a DFD (`dfd` starts with the `u32` total size) if it is a Khronos
/// basic block that fits.
fn parse_basic_dfd(dfd: &[u8]) -> Option<DfdBasicInfo> {
    let first = u32_at(dfd, 4)?;
    let (vendor, descriptor_type) = (first & 0x1FFFF, first >> 17);
    let version_number = u16::from_le_bytes([*dfd.get(8)?, *dfd.get(9)?]);
    let block_size = u16::from_le_bytes([*dfd.get(10)?, *dfd.get(11)?]);
    if vendor != 0 || descriptor_type != 0 || block_size < 24 {
        return None;
    }
    let block = get(dfd, 4, block_size as u64)?;
    let mut texel_block_dimension = [0u8; 4];
    texel_block_dimension.copy_from_slice(&block[12..16]);
    let mut bytes_planes = [0u8; 8];
    bytes_planes.copy_from_slice(&block[16..24]);
    let samples = block[24..]
        .chunks_exact(16)
        .map(|s| DfdSampleInfo {
            bit_offset: u16::from_le_bytes([s[0], s[1]]),
            bit_length: s[2] as u32 + 1,
            channel_id: s[3] & 0x0F,
            qualifiers: s[3] >> 4,
            sample_lower: u32::from_le_bytes([s[8], s[9], s[10], s[11]]),
            sample_upper: u32::from_le_bytes([s[12], s[13], s[14], s[15]]),
        })
        .collect();
    Some(DfdBasicInfo {
        version_number,
        descriptor_block_size: block_size,
        color_model: block[8],
        color_primaries: block[9],
        transfer_function: block[10],
        flags: block[11],
        texel_block_dimension,
        bytes_planes,
        samples,
    })
}

/// One key/value entry: key bytes (without NUL), value bytes as stored.
type KeyValue<'a> = (&'a [u8], &'a [u8]);

/// Parses key/value data strictly. Returns the well-formed entries before the first problem
/// (`(key, value)` with the value as stored), and the problems found.
fn parse_kvd(kvd: &[u8]) -> (Vec<KeyValue<'_>>, Vec<String>) {
    let mut entries = Vec::new();
    let mut problems = Vec::new();
    let mut off = 0u64;
    let len = kvd.len() as u64;
    while off < len {
        let Some(n) = u32_at(kvd, off) else {
            problems.push(format!(
                "key/value data: entry at byte {off} is truncated (no length)"
            ));
            break;
        };
        let Some(entry) = get(kvd, off + 4, n as u64) else {
            problems.push(format!(
                "key/value data: entry at byte {off} of length {n} runs past the end of the \
                 key/value data ({len} bytes)"
            ));
            break;
        };
        let Some(nul) = entry.iter().position(|&c| c == 0) else {
            problems.push(format!(
                "key/value data: key at byte {off} is not NUL-terminated"
            ));
            break;
        };
        let (key, value) = (&entry[..nul], &entry[nul + 1..]);
        if key.is_empty() {
            problems.push(format!("key/value data: empty key at byte {off}"));
        } else if std::str::from_utf8(key).is_err() {
            problems.push(format!("key/value data: key at byte {off} is not UTF-8"));
        }
        let next = align_up(off + 4 + n as u64, 4);
        match get(kvd, off + 4 + n as u64, next - (off + 4 + n as u64)) {
            Some(pad) if pad.iter().all(|&b| b == 0) => {}
            Some(_) => problems.push(format!(
                "key/value data: non-zero padding after entry at byte {off}"
            )),
            None => problems.push(format!(
                "key/value data: padding of the last entry is missing (kvdByteLength {len} is \
                 not a multiple of 4)"
            )),
        }
        entries.push((key, value));
        off = next;
    }
    (entries, problems)
}

/// Checks the structure of a KTX2 file. Returns the problems found, one line each; empty when
/// the file passes.
///
/// Checks: identifier and header length; non-zero width and typeSize, typeSize 4 for formats
/// 109 and 100, 3-D textures have a height, faceCount 1 or 6 (square, 2-D), levelCount at most
/// the full chain; the level index within the file; the DFD right after the level index,
/// 4-aligned, its total size field equal to dfdByteLength, its blocks filling it exactly, a
/// basic block of `24 + 16·samples` bytes, and for vkFormat 109 and 100 byte-equal to the DFD
/// libktx writes; key/value data right after the DFD (or offset 0 when empty), entries
/// well-formed, NUL-terminated keys (and values of `KTX*` and `mipfit.*` keys), zero padding,
/// keys sorted and unique, `KTXorientation` of the right form; no SGD without supercompression
/// (BasisLZ, scheme 1, is the only one with global data); each level within the file,
/// `byteLength = uncompressedByteLength` and the exact size `w·h·d·layers·faces·texel` when
/// uncompressed, aligned to lcm(texel size, 4), stored smallest level first without overlaps or
/// gaps, and level 0 ending the file.
pub fn validate_ktx2(bytes: &[u8]) -> Vec<String> {
    let info = match ktx2_info(bytes) {
        Ok(info) => info,
        Err(e) => return vec![e],
    };
    let mut p = Vec::new();
    let file_len = info.file_len;

    // Header.
    if info.pixel_width == 0 {
        p.push("pixelWidth is 0".to_string());
    }
    if info.type_size == 0 {
        p.push("typeSize is 0".to_string());
    }
    let ours = matches!(
        info.vk_format,
        VK_FORMAT_R32G32B32A32_SFLOAT | VK_FORMAT_R32_SFLOAT
    );
    if ours && info.type_size != 4 {
        p.push(format!(
            "typeSize is {}, vkFormat {} needs 4",
            info.type_size, info.vk_format
        ));
    }
    if info.pixel_depth > 0 && info.pixel_height == 0 {
        p.push("pixelDepth > 0 but pixelHeight is 0".to_string());
    }
    match info.face_count {
        1 => {}
        6 if info.pixel_width == info.pixel_height && info.pixel_depth == 0 => {}
        6 => p.push("faceCount 6 but the faces are not square 2-D images".to_string()),
        n => p.push(format!("faceCount is {n}, must be 1 or 6")),
    }
    let max_dim = info
        .pixel_width
        .max(info.pixel_height)
        .max(info.pixel_depth);
    let full = if max_dim == 0 {
        1
    } else {
        32 - max_dim.leading_zeros()
    };
    if info.level_count > full {
        p.push(format!(
            "levelCount is {}, a {}x{}x{} texture has at most {full} levels",
            info.level_count, info.pixel_width, info.pixel_height, info.pixel_depth
        ));
    }
    if info.supercompression_scheme > 3 {
        p.push(format!(
            "unknown supercompressionScheme {}",
            info.supercompression_scheme
        ));
    }

    // DFD.
    let index_end = HEADER_LEN + info.levels.len() as u64 * LEVEL_INDEX_LEN;
    let dfd_off = info.dfd_byte_offset as u64;
    let dfd_len = info.dfd_byte_length as u64;
    let mut dfd_ok = false;
    if dfd_off != index_end {
        p.push(format!(
            "dfdByteOffset is {dfd_off}, the DFD must follow the level index at {index_end}"
        ));
    }
    if !dfd_off.is_multiple_of(4) {
        p.push(format!("dfdByteOffset {dfd_off} is not a multiple of 4"));
    }
    match get(bytes, dfd_off, dfd_len) {
        None => p.push(format!(
            "DFD ({dfd_len} bytes at {dfd_off}) runs past the end of the file ({file_len} bytes)"
        )),
        Some(dfd) if dfd_len < 4 + 24 => {
            let _ = dfd;
            p.push(format!(
                "dfdByteLength is {dfd_len}, too short for a basic DFD block"
            ));
        }
        Some(dfd) => {
            let before = p.len();
            check_dfd(dfd, &mut p);
            if ours {
                let format = Format::new(info.vk_format).expect("109 and 100 are formats");
                if dfd != dfd_bytes(format).0.as_slice() {
                    p.push(format!(
                        "DFD differs from the one libktx writes for vkFormat {}",
                        info.vk_format
                    ));
                }
            }
            dfd_ok = p.len() == before;
        }
    }

    // Key/value data.
    let kvd_off = info.kvd_byte_offset as u64;
    let kvd_len = info.kvd_byte_length as u64;
    let mut meta_end = dfd_off.saturating_add(dfd_len);
    if kvd_len == 0 {
        if kvd_off != 0 {
            p.push(format!(
                "kvdByteLength is 0 but kvdByteOffset is {kvd_off} (must be 0)"
            ));
        }
    } else {
        if kvd_off != dfd_off.saturating_add(dfd_len) {
            p.push(format!(
                "kvdByteOffset is {kvd_off}, key/value data must follow the DFD at {}",
                dfd_off.saturating_add(dfd_len)
            ));
        }
        if !kvd_off.is_multiple_of(4) {
            p.push(format!("kvdByteOffset {kvd_off} is not a multiple of 4"));
        }
        match get(bytes, kvd_off, kvd_len) {
            None => p.push(format!(
                "key/value data ({kvd_len} bytes at {kvd_off}) runs past the end of the file \
                 ({file_len} bytes)"
            )),
            Some(kvd) => check_kvd(kvd, &mut p),
        }
        meta_end = kvd_off.saturating_add(kvd_len);
    }

    // Supercompression global data.
    let sgd_off = info.sgd_byte_offset;
    let sgd_len = info.sgd_byte_length;
    if info.supercompression_scheme != 1 {
        if sgd_len != 0 || sgd_off != 0 {
            p.push(format!(
                "sgdByteOffset/Length are {sgd_off}/{sgd_len}, must be 0 without BasisLZ"
            ));
        }
    } else if sgd_len > 0 {
        if sgd_off % 8 != 0 {
            p.push(format!("sgdByteOffset {sgd_off} is not a multiple of 8"));
        }
        if get(bytes, sgd_off, sgd_len).is_none() {
            p.push("supercompression global data runs past the end of the file".to_string());
        }
        meta_end = meta_end.max(sgd_off.saturating_add(sgd_len));
    }

    // Levels.
    let uncompressed = info.supercompression_scheme == 0;
    let texel = info
        .dfd
        .as_ref()
        .filter(|d| dfd_ok && d.texel_block_dimension == [0; 4])
        .map(|d| d.bytes_planes[0] as u64)
        .filter(|&b| b > 0);
    let align = if uncompressed {
        texel.map_or(4, |t| lcm(t, 4))
    } else {
        1
    };
    let mut all_in_file = true;
    for lv in &info.levels {
        let l = lv.level;
        let end = lv.byte_offset.checked_add(lv.byte_length);
        if end.is_none_or(|e| e > file_len) {
            p.push(format!(
                "level {l}: data ({} bytes at {}) runs past the end of the file ({file_len} bytes)",
                lv.byte_length, lv.byte_offset
            ));
            all_in_file = false;
        }
        if lv.byte_offset % align != 0 {
            p.push(format!(
                "level {l}: byteOffset {} is not a multiple of {align}",
                lv.byte_offset
            ));
        }
        if lv.byte_offset < meta_end {
            p.push(format!(
                "level {l}: byteOffset {} overlaps the metadata (which ends at {meta_end})",
                lv.byte_offset
            ));
        }
        if uncompressed {
            if lv.uncompressed_byte_length != lv.byte_length {
                p.push(format!(
                    "level {l}: uncompressedByteLength {} differs from byteLength {} without \
                     supercompression",
                    lv.uncompressed_byte_length, lv.byte_length
                ));
            }
            if let Some(t) = texel {
                // Six factors of up to 32 bits each can exceed even u128: multiply checked
                // (found by the fuzz target, tests/bad/fuzz-level-size-overflow.ktx2).
                let expect = [
                    lv.width.max(1) as u64,
                    lv.height.max(1) as u64,
                    lv.depth.max(1) as u64,
                    info.layer_count.max(1) as u64,
                    info.face_count.max(1) as u64,
                    t,
                ]
                .iter()
                .try_fold(1u64, |acc, &f| acc.checked_mul(f));
                if expect != Some(lv.byte_length) {
                    let needs = match expect {
                        Some(n) => n.to_string(),
                        None => "more than 2^64 bytes".to_string(),
                    };
                    p.push(format!(
                        "level {l}: byteLength {} but a {}x{}x{} level of {} layers and {} faces \
                         needs {needs}",
                        lv.byte_length,
                        lv.width,
                        lv.height,
                        lv.depth.max(1),
                        info.layer_count.max(1),
                        info.face_count
                    ));
                }
            }
        }
    }
    if all_in_file {
        // Smallest level first: level i+1 ends before level i starts, with less than one
        // alignment unit of padding in between; the smallest starts right after the metadata
        // and level 0 ends the file.
        let n = info.levels.len();
        for i in 0..n.saturating_sub(1) {
            let (big, small) = (&info.levels[i], &info.levels[i + 1]);
            let small_end = small.byte_offset + small.byte_length;
            if small_end > big.byte_offset {
                p.push(format!(
                    "levels {} and {}: level data must be stored smallest level first without \
                     overlap (level {} ends at {small_end}, level {} starts at {})",
                    i + 1,
                    i,
                    i + 1,
                    i,
                    big.byte_offset
                ));
            } else if big.byte_offset - small_end >= align.max(1) {
                p.push(format!(
                    "levels {} and {}: {} bytes of padding between them, more than alignment \
                     {align} needs",
                    i + 1,
                    i,
                    big.byte_offset - small_end
                ));
            }
        }
        if let Some(smallest) = info.levels.last() {
            let first_start = align_up(meta_end, align.max(1));
            if smallest.byte_offset > first_start {
                p.push(format!(
                    "level {}: the smallest level should start at {first_start}, right after \
                     the metadata, not at {}",
                    smallest.level, smallest.byte_offset
                ));
            }
        }
        let last = &info.levels[0];
        let end = last.byte_offset + last.byte_length;
        if end < file_len {
            p.push(format!("{} bytes after the end of level 0", file_len - end));
        }
    }
    p
}

/// Checks the DFD's own structure: total size field, block sizes.
fn check_dfd(dfd: &[u8], p: &mut Vec<String>) {
    let total = u32_at(dfd, 0).unwrap_or(0) as u64;
    if total != dfd.len() as u64 {
        p.push(format!(
            "DFD total size field is {total}, dfdByteLength is {}",
            dfd.len()
        ));
    }
    let mut off = 4u64;
    let mut blocks = 0;
    while off < dfd.len() as u64 {
        let Some(first) = u32_at(dfd, off) else {
            p.push(format!("DFD block at byte {off} is truncated"));
            return;
        };
        let Some(size_bytes) = get(dfd, off + 6, 2) else {
            p.push(format!("DFD block at byte {off} is truncated"));
            return;
        };
        let size = u16::from_le_bytes([size_bytes[0], size_bytes[1]]) as u64;
        if size < 8 || get(dfd, off, size).is_none() {
            p.push(format!(
                "DFD block at byte {off} has size {size}, which does not fit"
            ));
            return;
        }
        if first == 0 && (size < 24 || !(size - 24).is_multiple_of(16)) {
            p.push(format!(
                "basic DFD block has size {size}, must be 24 + 16 x number of samples"
            ));
        }
        blocks += 1;
        off += size;
    }
    if blocks == 0 {
        p.push("DFD has no descriptor block".to_string());
    }
}

/// Checks key/value data: entries, NUL termination, sorting, standard values.
fn check_kvd(kvd: &[u8], p: &mut Vec<String>) {
    let (entries, problems) = parse_kvd(kvd);
    p.extend(problems);
    for pair in entries.windows(2) {
        if pair[0].0 >= pair[1].0 {
            p.push(format!(
                "key/value data: keys not sorted and unique: '{}' before '{}'",
                String::from_utf8_lossy(pair[0].0),
                String::from_utf8_lossy(pair[1].0)
            ));
        }
    }
    for (key, value) in &entries {
        let text_key =
            key.starts_with(b"KTX") || key.starts_with(b"ktx") || key.starts_with(b"mipfit.");
        if text_key && value.last() != Some(&0) {
            p.push(format!(
                "key/value data: value of '{}' is not NUL-terminated",
                String::from_utf8_lossy(key)
            ));
        }
        if *key == b"KTXorientation" {
            let v = value.strip_suffix(&[0]).unwrap_or(value);
            let ok = !v.is_empty()
                && v.len() <= 3
                && [&b"rl"[..], b"du", b"oi"]
                    .iter()
                    .zip(v)
                    .all(|(allowed, c)| allowed.contains(c));
            if !ok {
                p.push(format!(
                    "KTXorientation is '{}', expected e.g. 'rd'",
                    String::from_utf8_lossy(v)
                ));
            }
        }
    }
}

/// Why a chain could not be decoded, classified for [`IoError`].
#[derive(Debug)]
enum ChainError {
    /// Structurally broken: truncated, bad offsets, fails validation.
    Corrupt(String),
    /// A valid KTX2 file that is not a mipfit chain (other format, array, cube map, ...).
    Unsupported(String),
    /// A chain whose values or metadata are unusable.
    Invalid(String),
    /// `mipfit.ks = per-texel` and no companion file was given.
    NeedsK,
    /// The problem is in the companion `.k.ktx2` file.
    Companion(Box<ChainError>),
}

impl ChainError {
    fn message(self) -> String {
        match self {
            ChainError::Corrupt(m) | ChainError::Invalid(m) => m,
            ChainError::Unsupported(m) => format!("unsupported: {m}"),
            ChainError::NeedsK => "mipfit.ks is 'per-texel': k is in the companion .k.ktx2 file \
                                   (use read_chain or decode_chain_ktx2_with_k)"
                .to_string(),
            ChainError::Companion(e) => format!("k file: {}", e.message()),
        }
    }

    /// The error as an [`IoError`]: about `path`, or about `k_path` for companion problems.
    fn into_io(self, path: &Path, k_path: &Path) -> IoError {
        match self {
            ChainError::Corrupt(m) => IoError::decode(path, m),
            ChainError::Unsupported(m) => IoError::unsupported(path, m),
            ChainError::Invalid(m) => IoError::invalid(path, m),
            e @ ChainError::NeedsK => IoError::invalid(path, e.message()),
            ChainError::Companion(e) => e.into_io(k_path, k_path),
        }
    }
}

/// Checks that `bytes` is a valid 2-D float KTX2 of `vk_format` and returns its summary.
fn open(bytes: &[u8], vk_format: u32) -> Result<Ktx2Info, ChainError> {
    let info = ktx2_info(bytes).map_err(ChainError::Corrupt)?;
    if info.vk_format != vk_format {
        return Err(ChainError::Unsupported(format!(
            "vkFormat {}, expected {vk_format}",
            info.vk_format
        )));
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
        return Err(ChainError::Unsupported(format!(
            "{s}; mipfit chains are plain 2-D textures"
        )));
    }
    let problems = validate_ktx2(bytes);
    if let Some(first) = problems.first() {
        let more = match problems.len() {
            1 => String::new(),
            n => format!(" (and {} more problems)", n - 1),
        };
        return Err(ChainError::Corrupt(format!("invalid KTX2: {first}{more}")));
    }
    Ok(info)
}

/// The bytes of one level; `open` has checked that it lies within the file.
fn level_data<'a>(bytes: &'a [u8], lv: &Ktx2LevelInfo) -> Result<&'a [u8], ChainError> {
    get(bytes, lv.byte_offset, lv.byte_length)
        .ok_or_else(|| ChainError::Corrupt(format!("level {} runs past the end", lv.level)))
}

fn f32_at(data: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([data[i], data[i + 1], data[i + 2], data[i + 3]])
}

fn decode_chain(bytes: &[u8], k_bytes: Option<&[u8]>) -> Result<ParamChain, ChainError> {
    let info = open(bytes, VK_FORMAT_R32G32B32A32_SFLOAT)?;
    let text = |key: &str| info.value(key).unwrap_or("unknown").to_string();
    let chain_info = ChainInfo {
        brdf: Default::default(),
        method: text("mipfit.method"),
        error_integral: text("mipfit.error"),
        input_convention: text("mipfit.input"),
        power_source: text("mipfit.power"),
        extra: info
            .key_values
            .iter()
            .filter_map(|(k, v)| {
                let name = k.strip_prefix("mipfit.")?;
                if crate::ktx2_write::RESERVED_KEYS.contains(&name) {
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
                return Err(ChainError::Invalid(format!(
                    "mipfit.ks is '{s}', not a finite number"
                )))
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
                return Err(ChainError::Invalid(format!(
                    "level {} texel ({}, {}): {what} ({}, {}, {}, {})",
                    lv.level,
                    t % w as usize,
                    t / w as usize,
                    v[0],
                    v[1],
                    v[2],
                    v[3]
                )));
            }
            lobes.push(Lobe {
                n: [v[0], v[1], v[2]],
                k: uniform_k.unwrap_or(1.0),
                p: v[3],
            });
        }
        levels.push(LobeMap {
            width: w,
            height: h,
            lobes,
        });
    }

    if uniform_k.is_none() {
        let k_bytes = k_bytes.ok_or(ChainError::NeedsK)?;
        apply_k(&mut levels, &info, k_bytes).map_err(|e| ChainError::Companion(Box::new(e)))?;
    }
    Ok(ParamChain {
        levels,
        info: chain_info,
    })
}

fn apply_k(levels: &mut [LobeMap], main: &Ktx2Info, k_bytes: &[u8]) -> Result<(), ChainError> {
    let info = open(k_bytes, VK_FORMAT_R32_SFLOAT)?;
    if (info.pixel_width, info.pixel_height, info.levels.len())
        != (main.pixel_width, main.pixel_height, main.levels.len())
    {
        return Err(ChainError::Invalid(format!(
            "{}x{} with {} levels, but the chain is {}x{} with {} levels",
            info.pixel_width,
            info.pixel_height,
            info.levels.len(),
            main.pixel_width,
            main.pixel_height,
            main.levels.len()
        )));
    }
    for (lv, level) in info.levels.iter().zip(levels.iter_mut()) {
        let data = level_data(k_bytes, lv)?;
        for (t, (lobe, k)) in level.lobes.iter_mut().zip(data.chunks_exact(4)).enumerate() {
            let k = f32_at(k, 0);
            if !k.is_finite() {
                let w = lv.width as usize;
                return Err(ChainError::Invalid(format!(
                    "level {} texel ({}, {}): k is not finite",
                    lv.level,
                    t % w,
                    t / w
                )));
            }
            lobe.k = k;
        }
    }
    Ok(())
}

/// Decodes a mipfit chain from KTX2 bytes (vkFormat 109; see the module documentation).
///
/// # Errors
/// A one-line message: not KTX2, truncated or failing [`validate_ktx2`], not a 2-D
/// vkFormat-109 texture, non-finite values or a negative power, unusable `mipfit.ks`, or
/// `mipfit.ks = per-texel` (use [`decode_chain_ktx2_with_k`] or [`read_chain`]).
pub fn decode_chain_ktx2(bytes: &[u8]) -> Result<ParamChain, String> {
    decode_chain(bytes, None).map_err(ChainError::message)
}

/// Decodes a chain whose `k` is per texel: `bytes` is the main file, `k_bytes` the companion
/// `.k.ktx2` (vkFormat 100, same size and level count). `k_bytes` is ignored when the main file
/// has a uniform `k`.
///
/// # Errors
/// As [`decode_chain_ktx2`], and a companion file that is invalid or does not match.
pub fn decode_chain_ktx2_with_k(bytes: &[u8], k_bytes: &[u8]) -> Result<ParamChain, String> {
    decode_chain(bytes, Some(k_bytes)).map_err(ChainError::message)
}

/// Reads a chain file, and its companion `<stem>.k.ktx2` when `mipfit.ks = per-texel`.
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
    match decode_chain(&bytes, None) {
        Err(ChainError::NeedsK) => {
            let k_bytes = read_bytes(&k_path)?;
            if k_bytes.is_empty() {
                return Err(IoError::decode(&k_path, "empty file"));
            }
            decode_chain(&bytes, Some(&k_bytes)).map_err(|e| e.into_io(path, &k_path))
        }
        other => other.map_err(|e| e.into_io(path, &k_path)),
    }
}
