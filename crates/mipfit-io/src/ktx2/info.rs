//! Summarizing a KTX2 file: header, level index, the basic DFD block and the key/value pairs,
//! parsed without judging them ([`super::validate_ktx2`] judges).
//!
//! Based on: the KTX 2.0 specification §3 (file structure), §4 (level index), the Khronos Data
//! Format specification 1.3 §5 (basic descriptor block) and §3.11 of KTX 2.0 (key/value data).
//!
//! Safe on arbitrary bytes: only the header and the level index must be readable; a DFD or
//! key/value data that does not lie within the bytes is left out. The level index is allocated
//! only after it is known to lie within the bytes.
//!
//! Limitations: only the first DFD block is parsed, and only when it is a Khronos basic block;
//! key/value parsing stops at the first malformed entry.

use super::error::Ktx2Error;
use super::problem::{Problem, ProblemId};
use super::{align_up, get, u32_at, u64_at, HEADER_LEN, LEVEL_INDEX_LEN, MAGIC};
use mipfit_core::chain::level_size;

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

/// What a KTX2 file says about itself, unjudged (see [`super::validate_ktx2`] for the judging).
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
/// Only when the header or the level index cannot be read: a [`Ktx2Error`] of kind
/// `Truncated` (shorter than the header, [`ProblemId::HeaderTruncated`]; a level index that runs
/// past the end, [`ProblemId::LevelIndexPastEnd`]) or `NotKtx2` (wrong identifier,
/// [`ProblemId::NotKtx2`]).
pub fn ktx2_info(bytes: &[u8]) -> Result<Ktx2Info, Ktx2Error> {
    let file_len = bytes.len() as u64;
    if file_len < HEADER_LEN {
        return Err(Ktx2Error::from_problem(
            ProblemId::HeaderTruncated,
            format!("{file_len} bytes, shorter than the 80-byte KTX2 header"),
        ));
    }
    if bytes[..12] != MAGIC {
        return Err(Ktx2Error::from_problem(
            ProblemId::NotKtx2,
            "not a KTX2 file (bad file identifier)",
        ));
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
        return Err(Ktx2Error::from_problem(
            ProblemId::LevelIndexPastEnd,
            format!(
                "level index of {n} levels ends at byte {index_end}, past the end of the file \
                 ({file_len} bytes)"
            ),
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
pub(super) type KeyValue<'a> = (&'a [u8], &'a [u8]);

/// Parses key/value data strictly. Returns the well-formed entries before the first problem
/// (`(key, value)` with the value as stored), and the problems found.
pub(super) fn parse_kvd(kvd: &[u8]) -> (Vec<KeyValue<'_>>, Vec<Problem>) {
    let mut entries = Vec::new();
    let mut problems = Vec::new();
    let mut off = 0u64;
    let len = kvd.len() as u64;
    while off < len {
        let Some(n) = u32_at(kvd, off) else {
            problems.push(Problem::new(
                ProblemId::KvdEntryTruncated,
                format!("key/value data: entry at byte {off} is truncated (no length)"),
            ));
            break;
        };
        let Some(entry) = get(kvd, off + 4, n as u64) else {
            problems.push(Problem::new(
                ProblemId::KvdEntryPastEnd,
                format!(
                    "key/value data: entry at byte {off} of length {n} runs past the end of the \
                     key/value data ({len} bytes)"
                ),
            ));
            break;
        };
        let Some(nul) = entry.iter().position(|&c| c == 0) else {
            problems.push(Problem::new(
                ProblemId::KeyNotTerminated,
                format!("key/value data: key at byte {off} is not NUL-terminated"),
            ));
            break;
        };
        let (key, value) = (&entry[..nul], &entry[nul + 1..]);
        if key.is_empty() {
            problems.push(Problem::new(
                ProblemId::KeyEmpty,
                format!("key/value data: empty key at byte {off}"),
            ));
        } else if std::str::from_utf8(key).is_err() {
            problems.push(Problem::new(
                ProblemId::KeyNotUtf8,
                format!("key/value data: key at byte {off} is not UTF-8"),
            ));
        }
        let next = align_up(off + 4 + n as u64, 4);
        match get(kvd, off + 4 + n as u64, next - (off + 4 + n as u64)) {
            Some(pad) if pad.iter().all(|&b| b == 0) => {}
            Some(_) => problems.push(Problem::new(
                ProblemId::PaddingNotZero,
                format!("key/value data: non-zero padding after entry at byte {off}"),
            )),
            None => problems.push(Problem::new(
                ProblemId::PaddingMissing,
                format!(
                    "key/value data: padding of the last entry is missing (kvdByteLength {len} \
                     is not a multiple of 4)"
                ),
            )),
        }
        entries.push((key, value));
        off = next;
    }
    (entries, problems)
}
