//! KTX2 files: the parameter chain written and read back, a structural summary, and mipfit's own
//! validator with a typed catalogue of problems.
//!
//! Based on: the KTX 2.0 specification (header, level index, DFD, key/value data, alignment),
//! SPEC §5 (the parameter chain file), and KTX-Software 5.0's `ktx validate` (its catalogue of
//! issues with stable numeric ids and a severity, `tools/ktx/validation_messages.h`).
//!
//! One job per file:
//! - [`mod@write`]: chain → bytes, exactly as libktx lays them out ([`encode_chain_ktx2`],
//!   [`write_chain`]; the per-texel `k` companion [`encode_k_ktx2`], [`k_companion_path`]);
//! - [`info`]: bytes → [`Ktx2Info`] (header, level index, basic DFD block, key/value pairs),
//!   unjudged;
//! - [`problem`]: the catalogue of what the validator can find: [`ProblemId`] (stable code,
//!   [`Area`], [`Severity`]) and [`Problem`] (the id and a message with the offending values);
//! - [`validate`]: mipfit's structural validator, bytes → `Vec<Problem>` ([`validate_ktx2`]);
//! - [`decode`]: bytes → `ParamChain` ([`decode_chain_ktx2`], with the `.k.ktx2` companion
//!   [`decode_chain_ktx2_with_k`]), and the file API [`read_chain`];
//! - [`error`]: the typed error of the byte API, [`Ktx2Error`] with its [`Ktx2ErrorKind`];
//! - this file: the constants and the bounds-checked byte readers they share.
//!
//! Every reader is safe on arbitrary bytes: every offset, length and product is checked,
//! truncated or corrupt files give errors, never panics, and nothing is allocated from an
//! unchecked count (fuzz target: `fuzz/fuzz_targets/ktx2_reader.rs`).

pub mod decode;
pub mod error;
pub mod info;
pub mod problem;
pub mod stream;
pub mod validate;
pub mod write;

use ::ktx2::dfd::{Basic, Block};
use ::ktx2::{ColorPrimaries, Format, TransferFunction};

pub use decode::{
    decode_aniso_ktx2, decode_chain_ktx2, decode_chain_ktx2_with_k, has_aniso, read_chain,
};
pub use error::{Ktx2Error, Ktx2ErrorKind};
pub use info::{ktx2_info, DfdBasicInfo, DfdSampleInfo, Ktx2Info, Ktx2LevelInfo};
pub use problem::{Area, Problem, ProblemId, Severity};
pub use stream::ChainWriter;
pub use validate::validate_ktx2;
pub use write::{
    aniso_companion_path, chain_uniform_k, check_chain, encode_aniso_ktx2, encode_chain_ktx2,
    encode_k_ktx2, encode_levels_ktx2, k_companion_path, write_chain,
};

/// `VK_FORMAT_R32G32B32A32_SFLOAT`: the chain's format (rgb = normal, a = power).
pub const VK_FORMAT_R32G32B32A32_SFLOAT: u32 = 109;
/// `VK_FORMAT_R32_SFLOAT`: the format of the per-texel `k` companion file.
pub const VK_FORMAT_R32_SFLOAT: u32 = 100;
/// `VK_FORMAT_R8G8B8A8_UNORM`: engine files of `mipfit-export` (normals, packed metallic-roughness).
pub const VK_FORMAT_R8G8B8A8_UNORM: u32 = 37;
/// `VK_FORMAT_R8_UNORM`: the roughness file of `mipfit-export`.
pub const VK_FORMAT_R8_UNORM: u32 = 9;
/// Value of `mipfit.ks` when `k` is stored per texel in the companion file.
pub const KS_PER_TEXEL: &str = "per-texel";
/// `KTXwriter` value: `mipfit <version>`.
pub const WRITER: &str = concat!("mipfit ", env!("CARGO_PKG_VERSION"));
/// The `mipfit.*` keys the writer sets itself; an `extra` entry of the same name is ignored.
pub const RESERVED_KEYS: [&str; 7] = ["brdf", "error", "input", "ks", "method", "power", "version"];

/// The KTX2 file identifier.
pub(crate) const MAGIC: [u8; 12] = ::ktx2::MAGIC;
/// Length of the header, in bytes.
pub(crate) const HEADER_LEN: u64 = 80;
/// Length of one level index entry (byteOffset, byteLength, uncompressedByteLength).
pub(crate) const LEVEL_INDEX_LEN: u64 = 24;
/// Most levels a texture can have: a full chain of a `2³² − 1` texel wide level 0.
pub(crate) const MAX_LEVELS: u32 = 32;

/// `len` bytes at `off`, `None` when they do not all lie within `bytes`.
#[inline]
pub(crate) fn get(bytes: &[u8], off: u64, len: u64) -> Option<&[u8]> {
    let start = usize::try_from(off).ok()?;
    let end = start.checked_add(usize::try_from(len).ok()?)?;
    bytes.get(start..end)
}

/// The little-endian `u32` at `off`, if it lies within `bytes`.
#[inline]
pub(crate) fn u32_at(bytes: &[u8], off: u64) -> Option<u32> {
    get(bytes, off, 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The little-endian `u64` at `off`, if it lies within `bytes`.
#[inline]
pub(crate) fn u64_at(bytes: &[u8], off: u64) -> Option<u64> {
    get(bytes, off, 8).map(|b| {
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        u64::from_le_bytes(a)
    })
}

/// Least common multiple; `lcm(0, b) = b`.
pub(crate) fn lcm(a: u64, b: u64) -> u64 {
    fn gcd(mut a: u64, mut b: u64) -> u64 {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    }
    if a == 0 || b == 0 {
        return a.max(b);
    }
    a / gcd(a, b) * b
}

/// `x` rounded up to a multiple of `a` (`a > 0`), saturating instead of overflowing.
pub(crate) fn align_up(x: u64, a: u64) -> u64 {
    x.div_ceil(a).saturating_mul(a)
}

/// The data format descriptor (with its leading `u32` total size) libktx writes for `format`,
/// and the typeSize that goes with it.
///
/// Built with [`::ktx2::dfd::Basic::from_format_with`] (linear transfer, BT.709 primaries,
/// straight alpha) and checked byte for byte against KTX-Software's `createDFDUnpacked` in the
/// tests.
///
/// # Panics
/// For a format without an uncompressed DFD (mipfit only asks for vkFormats 109 and 100).
pub(crate) fn dfd_bytes(format: Format) -> (Vec<u8>, u32) {
    let (basic, type_size) = Basic::from_format_with(
        format,
        false,
        Some(TransferFunction::Linear),
        Some(ColorPrimaries::BT709),
        None,
    )
    .expect("uncompressed float formats have a DFD");
    let block = Block::Basic(basic).to_vec();
    let mut out = Vec::with_capacity(4 + block.len());
    out.extend_from_slice(&(4 + block.len() as u32).to_le_bytes());
    out.extend_from_slice(&block);
    (out, type_size)
}

/// Bytes per texel of the uncompressed formats mipfit writes.
pub(crate) fn texel_bytes(format: Format) -> Option<u64> {
    match format.value() {
        VK_FORMAT_R32G32B32A32_SFLOAT => Some(16),
        VK_FORMAT_R32_SFLOAT => Some(4),
        VK_FORMAT_R8G8B8A8_UNORM => Some(4),
        VK_FORMAT_R8_UNORM => Some(1),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The DFD that KTX-Software's createDFDUnpacked(0, 4, 4, 0, s_SFLOAT) produces, written out
    /// word by word from khr_df.h, independently of the `ktx2` crate.
    fn libktx_dfd_rgba32f() -> Vec<u8> {
        let mut words: Vec<u32> = vec![
            92,                       // dfdTotalSize
            0,                        // vendorId 0 (Khronos) | descriptorType 0 (basic) << 17
            2 | (88 << 16),           // versionNumber 2 (1.3) | descriptorBlockSize 88
            1 | (1 << 8) | (1 << 16), // model RGBSDA | primaries BT709 | transfer linear | flags 0
            0,                        // texelBlockDimension 1x1x1x1 (stored minus one)
            16,                       // bytesPlane0 = 16
            0,                        // bytesPlane4..7
        ];
        for (c, channel) in [0u32, 1, 2, 15].iter().enumerate() {
            let qualifiers = 0x80 | 0x40; // FLOAT | SIGNED
            words.push((32 * c as u32) | (31 << 16) | ((channel | qualifiers) << 24));
            words.push(0); // sample position
            words.push((-1.0f32).to_bits());
            words.push(1.0f32.to_bits());
        }
        words.iter().flat_map(|w| w.to_le_bytes()).collect()
    }

    #[test]
    fn dfd_matches_libktx() {
        let (dfd, type_size) = dfd_bytes(Format::R32G32B32A32_SFLOAT);
        assert_eq!(type_size, 4);
        assert_eq!(dfd, libktx_dfd_rgba32f());
        assert_eq!(&dfd[28 + 8..28 + 16], &[0, 0, 0x80, 0xBF, 0, 0, 0x80, 0x3F]);
        let (dfd, type_size) = dfd_bytes(Format::R32_SFLOAT);
        assert_eq!((dfd.len(), type_size), (44, 4));
    }

    #[test]
    fn byte_readers_are_bounds_checked() {
        let b = [1u8, 0, 0, 0, 2, 0, 0, 0];
        assert_eq!(u32_at(&b, 4), Some(2));
        assert_eq!(u32_at(&b, 5), None);
        assert_eq!(u64_at(&b, 0), Some(1 | (2 << 32)));
        assert_eq!(get(&b, u64::MAX, 2), None);
        assert_eq!(get(&b, 2, u64::MAX), None);
        assert_eq!(align_up(u64::MAX, 16), u64::MAX);
        assert_eq!((lcm(16, 4), lcm(4, 6), lcm(0, 4)), (16, 12, 4));
    }
}
