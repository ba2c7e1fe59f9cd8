//! Probes: what reading a file will cost, from its header alone, before anything is decoded, so
//! that an input that would exhaust the machine is refused before the work starts.
//!
//! Based on: STYLE.md §6 (errors by who is at fault: a refused resource is the input's fault) and image-rs/image's `Limits` (refuse from the header, before allocating). Images are
//! probed with `image`'s own decoders (`ImageReader::into_decoder`: dimensions and colour type
//! from the header, the same numbers the decoder will allocate by); KTX2 chains from their
//! header and level index.
//!
//! - [`probe_image`]: PNG, JPEG, TGA, OpenEXR → [`ImageHeader`] (size, channels, bits, and
//!   [`ImageHeader::decoded_bytes`], what `image` will allocate);
//! - [`probe_ktx2`]: KTX2 → [`Ktx2Header`] (levels and their sizes, and
//!   [`Ktx2Header::decoded_bytes`], what the decoded `ParamChain` will take).
//!
//! A caller with a memory budget compares an estimate with it through
//! [`crate::check_memory`], which returns [`IoError::TooLarge`].
//!
//! Limitations: the estimates count the big buffers (file bytes, decoded pixels, per-texel
//! arrays), not allocator overhead or small metadata. `image`'s JPEG decoder reads the whole
//! (compressed) file to parse its header; every other probe reads only the first bytes.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use image::{ColorType, ImageDecoder, ImageFormat, ImageReader};
use mipfit_core::Lobe;

use crate::decode::{check_format, header_size, MAX_DECODE_BYTES};
use crate::error::{from_image_error, IoError};
use crate::ktx2::{ktx2_info, Ktx2LevelInfo, HEADER_LEN, LEVEL_INDEX_LEN, MAGIC, MAX_LEVELS};

/// The image formats mipfit reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ImageFileFormat {
    Png,
    Jpeg,
    Tga,
    OpenExr,
}

/// What an image file's header says, as `image` will decode it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImageHeader {
    pub format: ImageFileFormat,
    pub width: u32,
    pub height: u32,
    /// Channels of the decoded image: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA (palette PNGs
    /// decode to RGB or RGBA).
    pub channels: u8,
    /// Bits per sample of the decoded image: 8, 16, or 32 for float (OpenEXR, half or float).
    pub bits_per_sample: u8,
    /// Floating-point samples.
    pub float: bool,
    /// Length of the file, in bytes (the readers hold it in memory while decoding).
    pub file_len: u64,
}

impl ImageHeader {
    /// `width × height`.
    pub fn texels(&self) -> u64 {
        self.width as u64 * self.height as u64
    }

    /// Bytes of the decoded image as `image` allocates it:
    /// `width × height × channels × bits_per_sample / 8`.
    pub fn decoded_bytes(&self) -> u64 {
        self.texels()
            .saturating_mul(self.channels as u64 * self.bits_per_sample as u64 / 8)
    }

    /// Bytes [`crate::read_normal_map`] holds at its peak: the file, the decoded image and the
    /// normals (`3 × f32` per texel): `file_len + decoded_bytes + 12 · texels`.
    pub fn normal_map_bytes(&self) -> u64 {
        self.file_len
            .saturating_add(self.decoded_bytes())
            .saturating_add(self.texels().saturating_mul(12))
    }

    /// Bytes [`crate::read_scalar_map`] holds at its peak: the file, the decoded image and one
    /// `f32` per texel: `file_len + decoded_bytes + 4 · texels`.
    pub fn scalar_map_bytes(&self) -> u64 {
        self.file_len
            .saturating_add(self.decoded_bytes())
            .saturating_add(self.texels().saturating_mul(4))
    }

    /// E.g. `20000x20000 RGB 8-bit image`, for messages ("decoding the … would need …").
    pub fn describe(&self) -> String {
        let layout = match self.channels {
            1 => "grey",
            2 => "grey+alpha",
            3 => "RGB",
            _ => "RGBA",
        };
        let depth = if self.float {
            format!("{}-bit float", self.bits_per_sample)
        } else {
            format!("{}-bit", self.bits_per_sample)
        };
        format!("{}x{} {layout} {depth} image", self.width, self.height)
    }
}

/// Reads the header of an image file (PNG, JPEG, TGA, OpenEXR) without decoding its pixels.
///
/// The format is found as [`crate::read_normal_map`] finds it (content first, then the
/// extension). Sizes are as declared: a file too short for them is not judged here (the reader
/// refuses it).
///
/// # Errors
/// - [`IoError::Io`]: the file cannot be opened or read.
/// - [`IoError::Decode`]: empty file, or a header that cannot be parsed.
/// - [`IoError::Unsupported`]: not PNG, JPEG, TGA or OpenEXR; a pixel layout `image` does not
///   decode.
/// - [`IoError::InvalidInput`]: zero-size image.
pub fn probe_image(path: &Path) -> Result<ImageHeader, IoError> {
    let file_len = file_len(path)?;
    if file_len == 0 {
        return Err(IoError::decode(path, "empty file"));
    }
    let mut head = Vec::with_capacity(32);
    open(path)?
        .take(32)
        .read_to_end(&mut head)
        .map_err(|e| IoError::io(path, "read", e))?;

    let mut reader = ImageReader::new(BufReader::new(open(path)?));
    if let Ok(format) = ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    let mut reader = reader
        .with_guessed_format()
        .map_err(|e| IoError::io(path, "read", e))?;
    let format = check_format(path, reader.format())?;
    if let Some((w, h)) = header_size(format, &head) {
        if w == 0 || h == 0 {
            return Err(IoError::invalid(path, format!("zero-size image ({w}x{h})")));
        }
    }
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_DECODE_BYTES);
    reader.limits(limits);
    let decoder = reader
        .into_decoder()
        .map_err(|e| from_image_error(path, e))?;
    let (width, height) = decoder.dimensions();
    if width == 0 || height == 0 {
        return Err(IoError::invalid(
            path,
            format!("zero-size image ({width}x{height})"),
        ));
    }
    let colour = decoder.color_type();
    let (float, bits_per_sample) = match colour {
        ColorType::Rgb32F | ColorType::Rgba32F => (true, 32),
        c => (false, 8 * c.bytes_per_pixel() / c.channel_count()),
    };
    Ok(ImageHeader {
        format: match format {
            ImageFormat::Png => ImageFileFormat::Png,
            ImageFormat::Jpeg => ImageFileFormat::Jpeg,
            ImageFormat::Tga => ImageFileFormat::Tga,
            _ => ImageFileFormat::OpenExr,
        },
        width,
        height,
        channels: colour.channel_count(),
        bits_per_sample,
        float,
        file_len,
    })
}

/// What a KTX2 file's header and level index say about the chain it holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ktx2Header {
    /// Length of the file, in bytes.
    pub file_len: u64,
    pub vk_format: u32,
    /// Size of level 0 (`pixelWidth`, `pixelHeight`).
    pub width: u32,
    pub height: u32,
    /// `levelCount` as stored (0 means one level).
    pub level_count: u32,
    /// `max(1, levelCount)` levels, level 0 first: sizes from the header, offsets and lengths
    /// from the level index.
    pub levels: Vec<Ktx2LevelInfo>,
}

impl Ktx2Header {
    /// Texels of all levels, `Σ_L max(1, w_L) · max(1, h_L)`.
    pub fn texels(&self) -> u64 {
        self.levels
            .iter()
            .map(|l| l.width.max(1) as u64 * l.height.max(1) as u64)
            .fold(0u64, u64::saturating_add)
    }

    /// Bytes the decoded `ParamChain` takes: one [`Lobe`] (20 bytes) per texel of every level.
    pub fn decoded_bytes(&self) -> u64 {
        self.texels()
            .saturating_mul(std::mem::size_of::<Lobe>() as u64)
    }

    /// Bytes [`crate::read_chain`] holds at its peak: the file and the decoded chain (a
    /// per-texel `k` companion adds its own length, about `4 · texels`).
    pub fn read_chain_bytes(&self) -> u64 {
        self.file_len.saturating_add(self.decoded_bytes())
    }

    /// E.g. `65536x65536 chain of 17 levels`, for messages.
    pub fn describe(&self) -> String {
        format!(
            "{}x{} chain of {} levels",
            self.width,
            self.height,
            self.levels.len()
        )
    }
}

/// Reads the header and the level index of a KTX2 file — its first `80 + 24 · levels` bytes,
/// never the rest — without judging them.
///
/// # Errors
/// - [`IoError::Io`]: the file cannot be opened or read.
/// - [`IoError::Decode`]: empty, shorter than the header, not KTX2, a level index that runs
///   past the end of the file, or more than 32 levels (no texture has more).
pub fn probe_ktx2(path: &Path) -> Result<Ktx2Header, IoError> {
    let file_len = file_len(path)?;
    if file_len == 0 {
        return Err(IoError::decode(path, "empty file"));
    }
    let mut file = open(path)?;
    let mut prefix = Vec::with_capacity(HEADER_LEN as usize);
    read_up_to(path, &mut file, &mut prefix, HEADER_LEN)?;
    let fail = |e: crate::ktx2::Ktx2Error| e.into_io(path, path);
    if prefix.len() < HEADER_LEN as usize || prefix[..12] != MAGIC {
        // The same error as `ktx2_info` on the whole file: too short, or not KTX2.
        return Err(fail(ktx2_info(&prefix).expect_err("short or not KTX2")));
    }
    let level_count = u32::from_le_bytes([prefix[40], prefix[41], prefix[42], prefix[43]]);
    let n = level_count.max(1) as u64;
    let index_end = HEADER_LEN + n * LEVEL_INDEX_LEN; // ≤ 80 + 24·2³²: no overflow
    if index_end > file_len {
        return Err(IoError::decode(
            path,
            format!(
                "level index of {n} levels ends at byte {index_end}, past the end of the file \
                 ({file_len} bytes)"
            ),
        ));
    }
    if n > MAX_LEVELS as u64 {
        return Err(IoError::decode(
            path,
            format!(
                "levelCount is {level_count}, more than the {MAX_LEVELS} levels any texture \
                 can have"
            ),
        ));
    }
    read_up_to(path, &mut file, &mut prefix, index_end - HEADER_LEN)?;
    let info = ktx2_info(&prefix).map_err(fail)?;
    Ok(Ktx2Header {
        file_len,
        vk_format: info.vk_format,
        width: info.pixel_width,
        height: info.pixel_height,
        level_count: info.level_count,
        levels: info.levels,
    })
}

/// Appends up to `len` more bytes of `file` to `buf` (fewer at the end of the file).
fn read_up_to(path: &Path, file: &mut File, buf: &mut Vec<u8>, len: u64) -> Result<(), IoError> {
    file.take(len)
        .read_to_end(buf)
        .map(drop)
        .map_err(|e| IoError::io(path, "read", e))
}

/// The length of a regular file; a directory or a missing file is an [`IoError::Io`].
fn file_len(path: &Path) -> Result<u64, IoError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(IoError::io(
            path,
            "read",
            std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory"),
        )),
        Ok(m) => Ok(m.len()),
        Err(e) => Err(IoError::io(path, "read", e)),
    }
}

fn open(path: &Path) -> Result<File, IoError> {
    File::open(path).map_err(|e| IoError::io(path, "read", e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_from_the_sizes() {
        let h = ImageHeader {
            format: ImageFileFormat::Png,
            width: 20000,
            height: 20000,
            channels: 3,
            bits_per_sample: 8,
            float: false,
            file_len: 100,
        };
        assert_eq!(h.decoded_bytes(), 1_200_000_000);
        assert_eq!(h.normal_map_bytes(), 100 + 1_200_000_000 + 4_800_000_000);
        assert_eq!(h.describe(), "20000x20000 RGB 8-bit image");
        let level = |l: u32, w: u32, h: u32| Ktx2LevelInfo {
            level: l,
            width: w,
            height: h,
            depth: 0,
            byte_offset: 0,
            byte_length: 0,
            uncompressed_byte_length: 0,
        };
        let k = Ktx2Header {
            file_len: 10,
            vk_format: 109,
            width: 4,
            height: 2,
            level_count: 3,
            levels: vec![level(0, 4, 2), level(1, 2, 1), level(2, 1, 1)],
        };
        assert_eq!(k.texels(), 11);
        assert_eq!(k.decoded_bytes(), 220);
        assert_eq!(k.read_chain_bytes(), 230);
        assert_eq!(k.describe(), "4x2 chain of 3 levels");
    }
}
