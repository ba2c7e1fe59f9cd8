//! mipfit's own structural validator for KTX2 files: every rule of the catalogue
//! ([`super::problem`]) checked on bytes, returning the problems found.
//!
//! Based on: the KTX 2.0 specification (§3 file structure and alignment, §3.9 level index,
//! §3.10 DFD, §3.11 key/value data, §3.12 supercompression global data, §4.3 mip level
//! ordering), and KTX-Software 5.0's `ktx validate` for the choice of what is a warning
//! (vendor supercompression, a missing `KTXwriter`).
//!
//! The checks run in file order — header, DFD, key/value data, supercompression global data,
//! levels — and, last, mipfit's metadata; every problem is reported, not only the first.
//! [`super::decode_chain_ktx2`] reports the first structural error it finds here.
//!
//! Limitations: not a replacement for KTX-Software's `ktx validate`/`ktx2check` (CI runs both,
//! see `tools/ktx/`): supercompressed data, format-specific DFDs other than those of vkFormat
//! 109 and 100, and the meaning of standard metadata other than `KTXorientation`'s form are not
//! checked. Level values are not looked at (the decoder rejects non-finite values).

use ::ktx2::Format;

use super::info::{ktx2_info, parse_kvd, Ktx2Info};
use super::problem::{Problem, ProblemId};
use super::{
    align_up, dfd_bytes, get, lcm, u32_at, HEADER_LEN, KS_PER_TEXEL, LEVEL_INDEX_LEN,
    VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R32_SFLOAT,
};

/// Checks the structure of a KTX2 file. Returns the problems found, in file order; empty when
/// the file passes. The file is valid when no problem is an error
/// ([`Problem::is_error`]); warnings do not prevent decoding.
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
/// gaps, and level 0 ending the file. Warnings: a vendor supercompression scheme, no
/// `KTXwriter`. mipfit metadata: `mipfit.ks` a finite number or `per-texel` (error); a
/// vkFormat-109 file without `mipfit.*` keys, a `mipfit.*` value that is not UTF-8 (warnings).
///
/// When the header or the level index cannot be read, the one problem is that
/// ([`ProblemId::NotKtx2`], [`ProblemId::HeaderTruncated`] or [`ProblemId::LevelIndexPastEnd`]).
///
/// # Example
/// ```
/// use mipfit_io::{validate_ktx2, ProblemId};
///
/// let problems = validate_ktx2(b"not a KTX2 file");
/// assert_eq!(problems[0].id, ProblemId::HeaderTruncated);
/// assert_eq!(problems[0].to_string(), "error[102]: 15 bytes, shorter than the 80-byte KTX2 header");
/// ```
pub fn validate_ktx2(bytes: &[u8]) -> Vec<Problem> {
    let info = match ktx2_info(bytes) {
        Ok(info) => info,
        Err(e) => {
            let id = e.problem.expect("ktx2_info errors come from a check");
            return vec![Problem::new(id, e.message)];
        }
    };
    let mut p = Vec::new();
    let file_len = info.file_len;

    // Header.
    if info.pixel_width == 0 {
        p.push(Problem::new(ProblemId::WidthZero, "pixelWidth is 0"));
    }
    if info.type_size == 0 {
        p.push(Problem::new(ProblemId::TypeSizeZero, "typeSize is 0"));
    }
    let ours = matches!(
        info.vk_format,
        VK_FORMAT_R32G32B32A32_SFLOAT | VK_FORMAT_R32_SFLOAT
    );
    if ours && info.type_size != 4 {
        p.push(Problem::new(
            ProblemId::TypeSizeMismatch,
            format!(
                "typeSize is {}, vkFormat {} needs 4",
                info.type_size, info.vk_format
            ),
        ));
    }
    if info.pixel_depth > 0 && info.pixel_height == 0 {
        p.push(Problem::new(
            ProblemId::DepthWithoutHeight,
            "pixelDepth > 0 but pixelHeight is 0",
        ));
    }
    match info.face_count {
        1 => {}
        6 if info.pixel_width == info.pixel_height && info.pixel_depth == 0 => {}
        6 => p.push(Problem::new(
            ProblemId::CubeNotSquare,
            "faceCount 6 but the faces are not square 2-D images",
        )),
        n => p.push(Problem::new(
            ProblemId::InvalidFaceCount,
            format!("faceCount is {n}, must be 1 or 6"),
        )),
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
        p.push(Problem::new(
            ProblemId::TooManyLevels,
            format!(
                "levelCount is {}, a {}x{}x{} texture has at most {full} levels",
                info.level_count, info.pixel_width, info.pixel_height, info.pixel_depth
            ),
        ));
    }
    match info.supercompression_scheme {
        0..=3 => {}
        s @ 0x1_0000..=0x1_FFFF => p.push(Problem::new(
            ProblemId::VendorSupercompression,
            format!("vendor supercompressionScheme {s:#x}: its data is not checked"),
        )),
        s => p.push(Problem::new(
            ProblemId::InvalidSupercompression,
            format!("unknown supercompressionScheme {s}"),
        )),
    }

    // DFD.
    let index_end = HEADER_LEN + info.levels.len() as u64 * LEVEL_INDEX_LEN;
    let dfd_off = info.dfd_byte_offset as u64;
    let dfd_len = info.dfd_byte_length as u64;
    let mut dfd_ok = false;
    if dfd_off != index_end {
        p.push(Problem::new(
            ProblemId::DfdOffset,
            format!(
                "dfdByteOffset is {dfd_off}, the DFD must follow the level index at {index_end}"
            ),
        ));
    }
    if !dfd_off.is_multiple_of(4) {
        p.push(Problem::new(
            ProblemId::DfdMisaligned,
            format!("dfdByteOffset {dfd_off} is not a multiple of 4"),
        ));
    }
    match get(bytes, dfd_off, dfd_len) {
        None => p.push(Problem::new(
            ProblemId::DfdPastEnd,
            format!(
            "DFD ({dfd_len} bytes at {dfd_off}) runs past the end of the file ({file_len} bytes)"
        ),
        )),
        Some(dfd) if dfd_len < 4 + 24 => {
            let _ = dfd;
            p.push(Problem::new(
                ProblemId::DfdTooShort,
                format!("dfdByteLength is {dfd_len}, too short for a basic DFD block"),
            ));
        }
        Some(dfd) => {
            let before = p.len();
            check_dfd(dfd, &mut p);
            if ours {
                let format = Format::new(info.vk_format).expect("109 and 100 are formats");
                if dfd != dfd_bytes(format).0.as_slice() {
                    p.push(Problem::new(
                        ProblemId::DfdNotLibktx,
                        format!(
                            "DFD differs from the one libktx writes for vkFormat {}",
                            info.vk_format
                        ),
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
            p.push(Problem::new(
                ProblemId::KvdOffsetWithoutLength,
                format!("kvdByteLength is 0 but kvdByteOffset is {kvd_off} (must be 0)"),
            ));
        }
        p.push(Problem::new(
            ProblemId::WriterMissing,
            "no key/value data, so no KTXwriter",
        ));
    } else {
        if kvd_off != dfd_off.saturating_add(dfd_len) {
            p.push(Problem::new(
                ProblemId::KvdOffset,
                format!(
                    "kvdByteOffset is {kvd_off}, key/value data must follow the DFD at {}",
                    dfd_off.saturating_add(dfd_len)
                ),
            ));
        }
        if !kvd_off.is_multiple_of(4) {
            p.push(Problem::new(
                ProblemId::KvdMisaligned,
                format!("kvdByteOffset {kvd_off} is not a multiple of 4"),
            ));
        }
        match get(bytes, kvd_off, kvd_len) {
            None => p.push(Problem::new(
                ProblemId::KvdPastEnd,
                format!(
                    "key/value data ({kvd_len} bytes at {kvd_off}) runs past the end of the file \
                 ({file_len} bytes)"
                ),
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
            p.push(Problem::new(
                ProblemId::SgdNotApplicable,
                format!("sgdByteOffset/Length are {sgd_off}/{sgd_len}, must be 0 without BasisLZ"),
            ));
        }
    } else if sgd_len > 0 {
        if sgd_off % 8 != 0 {
            p.push(Problem::new(
                ProblemId::SgdMisaligned,
                format!("sgdByteOffset {sgd_off} is not a multiple of 8"),
            ));
        }
        if get(bytes, sgd_off, sgd_len).is_none() {
            p.push(Problem::new(
                ProblemId::SgdPastEnd,
                "supercompression global data runs past the end of the file",
            ));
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
            p.push(Problem::new(
                ProblemId::LevelPastEnd,
                format!(
                "level {l}: data ({} bytes at {}) runs past the end of the file ({file_len} bytes)",
                lv.byte_length, lv.byte_offset
            ),
            ));
            all_in_file = false;
        }
        if lv.byte_offset % align != 0 {
            p.push(Problem::new(
                ProblemId::LevelMisaligned,
                format!(
                    "level {l}: byteOffset {} is not a multiple of {align}",
                    lv.byte_offset
                ),
            ));
        }
        if lv.byte_offset < meta_end {
            p.push(Problem::new(
                ProblemId::LevelOverlapsMetadata,
                format!(
                    "level {l}: byteOffset {} overlaps the metadata (which ends at {meta_end})",
                    lv.byte_offset
                ),
            ));
        }
        if uncompressed {
            if lv.uncompressed_byte_length != lv.byte_length {
                p.push(Problem::new(
                    ProblemId::UncompressedLengthMismatch,
                    format!(
                        "level {l}: uncompressedByteLength {} differs from byteLength {} without \
                     supercompression",
                        lv.uncompressed_byte_length, lv.byte_length
                    ),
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
                    p.push(Problem::new(
                        ProblemId::LevelByteLength,
                        format!(
                        "level {l}: byteLength {} but a {}x{}x{} level of {} layers and {} faces \
                         needs {needs}",
                        lv.byte_length,
                        lv.width,
                        lv.height,
                        lv.depth.max(1),
                        info.layer_count.max(1),
                        info.face_count
                    ),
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
                p.push(Problem::new(
                    ProblemId::LevelOrder,
                    format!(
                        "levels {} and {}: level data must be stored smallest level first without \
                     overlap (level {} ends at {small_end}, level {} starts at {})",
                        i + 1,
                        i,
                        i + 1,
                        i,
                        big.byte_offset
                    ),
                ));
            } else if big.byte_offset - small_end >= align.max(1) {
                p.push(Problem::new(
                    ProblemId::LevelPadding,
                    format!(
                        "levels {} and {}: {} bytes of padding between them, more than alignment \
                     {align} needs",
                        i + 1,
                        i,
                        big.byte_offset - small_end
                    ),
                ));
            }
        }
        if let Some(smallest) = info.levels.last() {
            let first_start = align_up(meta_end, align.max(1));
            if smallest.byte_offset > first_start {
                p.push(Problem::new(
                    ProblemId::FirstLevelOffset,
                    format!(
                        "level {}: the smallest level should start at {first_start}, right after \
                     the metadata, not at {}",
                        smallest.level, smallest.byte_offset
                    ),
                ));
            }
        }
        let last = &info.levels[0];
        let end = last.byte_offset + last.byte_length;
        if end < file_len {
            p.push(Problem::new(
                ProblemId::TrailingBytes,
                format!("{} bytes after the end of level 0", file_len - end),
            ));
        }
    }
    check_mipfit(&info, &mut p);
    p
}

/// Checks mipfit's metadata: `mipfit.ks` usable, `mipfit.brdf` a known model, `mipfit.*` values
/// text, a vkFormat-109 file carrying some `mipfit.*` key.
fn check_mipfit(info: &Ktx2Info, p: &mut Vec<Problem>) {
    let mut any = false;
    for (key, value) in &info.key_values {
        if !key.starts_with("mipfit.") {
            continue;
        }
        any = true;
        let text = value.strip_suffix(&[0]).unwrap_or(value);
        if std::str::from_utf8(text).is_err() {
            p.push(Problem::new(
                ProblemId::MipfitValueNotUtf8,
                format!("value of '{key}' is not UTF-8 text; it is ignored when reading"),
            ));
        }
    }
    if info.vk_format == VK_FORMAT_R32G32B32A32_SFLOAT && !any {
        p.push(Problem::new(
            ProblemId::NoMipfitMetadata,
            "vkFormat 109 without mipfit.* metadata: reads as a chain with k = 1 and unknown \
             provenance",
        ));
    }
    if let Some(name) = info.value("mipfit.brdf") {
        if <mipfit_core::Brdf as mipfit_core::Named>::from_name(name).is_none() {
            p.push(Problem::new(
                ProblemId::BrdfUnknown,
                format!(
                    "mipfit.brdf is '{name}', not one of {}",
                    <mipfit_core::Brdf as mipfit_core::Named>::names()
                ),
            ));
        }
    }
    if let Some(ks) = info.value("mipfit.ks") {
        if ks != KS_PER_TEXEL && !ks.parse::<f32>().is_ok_and(f32::is_finite) {
            p.push(Problem::new(
                ProblemId::KsInvalid,
                format!("mipfit.ks is '{ks}', not a finite number"),
            ));
        }
    }
}

/// Checks the DFD's own structure: total size field, block sizes.
fn check_dfd(dfd: &[u8], p: &mut Vec<Problem>) {
    let total = u32_at(dfd, 0).unwrap_or(0) as u64;
    if total != dfd.len() as u64 {
        p.push(Problem::new(
            ProblemId::DfdTotalSize,
            format!(
                "DFD total size field is {total}, dfdByteLength is {}",
                dfd.len()
            ),
        ));
    }
    let mut off = 4u64;
    let mut blocks = 0;
    while off < dfd.len() as u64 {
        let Some(first) = u32_at(dfd, off) else {
            p.push(Problem::new(
                ProblemId::DfdBlockTruncated,
                format!("DFD block at byte {off} is truncated"),
            ));
            return;
        };
        let Some(size_bytes) = get(dfd, off + 6, 2) else {
            p.push(Problem::new(
                ProblemId::DfdBlockTruncated,
                format!("DFD block at byte {off} is truncated"),
            ));
            return;
        };
        let size = u16::from_le_bytes([size_bytes[0], size_bytes[1]]) as u64;
        if size < 8 || get(dfd, off, size).is_none() {
            p.push(Problem::new(
                ProblemId::DfdBlockSize,
                format!("DFD block at byte {off} has size {size}, which does not fit"),
            ));
            return;
        }
        if first == 0 && (size < 24 || !(size - 24).is_multiple_of(16)) {
            p.push(Problem::new(
                ProblemId::BasicBlockSize,
                format!("basic DFD block has size {size}, must be 24 + 16 x number of samples"),
            ));
        }
        blocks += 1;
        off += size;
    }
    if blocks == 0 {
        p.push(Problem::new(
            ProblemId::DfdNoBlock,
            "DFD has no descriptor block",
        ));
    }
}

/// Checks key/value data: entries, NUL termination, sorting, standard values.
fn check_kvd(kvd: &[u8], p: &mut Vec<Problem>) {
    let (entries, problems) = parse_kvd(kvd);
    p.extend(problems);
    if !entries.iter().any(|(key, _)| *key == b"KTXwriter") {
        p.push(Problem::new(
            ProblemId::WriterMissing,
            "key/value data: no KTXwriter",
        ));
    }
    for pair in entries.windows(2) {
        if pair[0].0 >= pair[1].0 {
            p.push(Problem::new(
                ProblemId::KeysNotSorted,
                format!(
                    "key/value data: keys not sorted and unique: '{}' before '{}'",
                    String::from_utf8_lossy(pair[0].0),
                    String::from_utf8_lossy(pair[1].0)
                ),
            ));
        }
    }
    for (key, value) in &entries {
        let text_key =
            key.starts_with(b"KTX") || key.starts_with(b"ktx") || key.starts_with(b"mipfit.");
        if text_key && value.last() != Some(&0) {
            p.push(Problem::new(
                ProblemId::ValueNotTerminated,
                format!(
                    "key/value data: value of '{}' is not NUL-terminated",
                    String::from_utf8_lossy(key)
                ),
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
                p.push(Problem::new(
                    ProblemId::OrientationInvalid,
                    format!(
                        "KTXorientation is '{}', expected e.g. 'rd'",
                        String::from_utf8_lossy(v)
                    ),
                ));
            }
        }
    }
}
