//! Reading an image file into memory and decoding it with `image`, shared by the normal-map and
//! scalar-map readers.
//!
//! Based on: SPEC §3 (maps are data, decoded linearly) and STYLE.md §6 (errors by who is at
//! fault). The file is read whole first, so that a file-system failure ([`IoError::Io`]) is told
//! apart from bad content ([`IoError::Decode`], [`IoError::Unsupported`]). The format is guessed
//! from the content (magic bytes) and only then from the extension (TGA has no magic).
//!
//! Limitations: only the formats compiled into `image` here (PNG, JPEG, TGA, OpenEXR) decode;
//! others that `image` recognizes (BMP, GIF, WebP, ...) fail as [`IoError::Unsupported`]. An
//! image may need at most [`MAX_DECODE_BYTES`] of memory (callers with a tighter budget probe
//! first, [`crate::probe_image`]); a PNG too short for the size its header declares is refused
//! before anything is allocated. Only PNG colour-space chunks are inspected for the "declares
//! sRGB/gamma" warning.

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageFormat, ImageReader};

use crate::error::{from_image_error, IoError};

/// Largest decoded image, in bytes, that the readers accept (`image`'s own default is 512 MiB,
/// which a 16-bit RGBA 8K map already exceeds).
pub const MAX_DECODE_BYTES: u64 = 4 << 30;

/// Reads a whole file. Failures are [`IoError::Io`] (missing file, directory, permission).
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => {
            return Err(IoError::io(
                path,
                "read",
                std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory"),
            ))
        }
        Ok(_) => {}
        Err(e) => return Err(IoError::io(path, "read", e)),
    }
    std::fs::read(path).map_err(|e| IoError::io(path, "read", e))
}

/// Samples of a decoded image, borrowed from the `DynamicImage`.
pub(crate) enum Samples<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
    F32(&'a [f32]),
}

/// A decoded image as interleaved channels. Integer samples read as `code / max` in `[0, 1]`;
/// float samples as they are.
pub(crate) struct Pixels<'a> {
    pub width: u32,
    pub height: u32,
    /// Channels per texel: 2 (grey + alpha), 3 (RGB) or 4 (RGBA); 1 for grey.
    pub channels: usize,
    /// True for floating-point samples (OpenEXR).
    pub float: bool,
    samples: Samples<'a>,
}

impl Pixels<'_> {
    /// Channel `c` of texel `t` (row-major index): `code / max` for integer samples.
    #[inline]
    pub fn value(&self, t: usize, c: usize) -> f32 {
        let i = t * self.channels + c;
        match self.samples {
            Samples::U8(s) => s[i] as f32 / 255.0,
            Samples::U16(s) => s[i] as f32 / 65535.0,
            Samples::F32(s) => s[i],
        }
    }

    /// Channel `c` of texel `t` in double precision (`code / max` computed in f64).
    #[inline]
    pub fn value_f64(&self, t: usize, c: usize) -> f64 {
        let i = t * self.channels + c;
        match self.samples {
            Samples::U8(s) => s[i] as f64 / 255.0,
            Samples::U16(s) => s[i] as f64 / 65535.0,
            Samples::F32(s) => s[i] as f64,
        }
    }

    /// Number of texels.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Views a decoded image as [`Pixels`].
///
/// # Errors
/// [`IoError::Unsupported`] for a pixel layout other than 8/16-bit grey, grey+alpha, RGB, RGBA
/// or 32-bit float RGB/RGBA.
pub(crate) fn pixels<'a>(path: &Path, img: &'a DynamicImage) -> Result<Pixels<'a>, IoError> {
    let (width, height) = (img.width(), img.height());
    let (channels, float, samples) = match img {
        DynamicImage::ImageLuma8(b) => (1, false, Samples::U8(b.as_raw())),
        DynamicImage::ImageLumaA8(b) => (2, false, Samples::U8(b.as_raw())),
        DynamicImage::ImageRgb8(b) => (3, false, Samples::U8(b.as_raw())),
        DynamicImage::ImageRgba8(b) => (4, false, Samples::U8(b.as_raw())),
        DynamicImage::ImageLuma16(b) => (1, false, Samples::U16(b.as_raw())),
        DynamicImage::ImageLumaA16(b) => (2, false, Samples::U16(b.as_raw())),
        DynamicImage::ImageRgb16(b) => (3, false, Samples::U16(b.as_raw())),
        DynamicImage::ImageRgba16(b) => (4, false, Samples::U16(b.as_raw())),
        DynamicImage::ImageRgb32F(b) => (3, true, Samples::F32(b.as_raw())),
        DynamicImage::ImageRgba32F(b) => (4, true, Samples::F32(b.as_raw())),
        other => {
            return Err(IoError::unsupported(
                path,
                format!("pixel layout {:?}", other.color()),
            ))
        }
    };
    Ok(Pixels {
        width,
        height,
        channels,
        float,
        samples,
    })
}

/// Reads and decodes an image file.
///
/// Returns the image and warnings (at most one: a PNG that declares sRGB or a non-linear gamma,
/// which mipfit nevertheless decodes as linear data).
///
/// # Errors
/// - [`IoError::Io`]: the file cannot be read.
/// - [`IoError::Decode`]: empty, truncated or corrupt file.
/// - [`IoError::Unsupported`]: the format is not recognized or not compiled in.
/// - [`IoError::InvalidInput`]: zero-size image, or larger than [`MAX_DECODE_BYTES`].
pub(crate) fn decode_image(path: &Path) -> Result<(DynamicImage, Vec<String>), IoError> {
    let bytes = read_bytes(path)?;
    if bytes.is_empty() {
        return Err(IoError::decode(path, "empty file"));
    }
    let mut reader = ImageReader::new(Cursor::new(&bytes[..]));
    if let Ok(format) = ImageFormat::from_path(path) {
        reader.set_format(format);
    }
    // Content wins over the extension; the extension remains for formats without magic bytes.
    let reader = reader
        .with_guessed_format()
        .map_err(|e| IoError::decode(path, e.to_string()))?;
    let format = check_format(path, reader.format())?;
    if let Some((w, h)) = header_size(format, &bytes) {
        if w == 0 || h == 0 {
            return Err(IoError::invalid(path, format!("zero-size image ({w}x{h})")));
        }
        check_png_can_hold(path, format, bytes.len() as u64, w, h)?;
    }
    let mut reader = reader;
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_DECODE_BYTES);
    reader.limits(limits);
    let img = reader.decode().map_err(|e| from_image_error(path, e))?;
    if img.width() == 0 || img.height() == 0 {
        return Err(IoError::invalid(
            path,
            format!("zero-size image ({}x{})", img.width(), img.height()),
        ));
    }
    let mut warnings = Vec::new();
    if format == ImageFormat::Png && png_declares_nonlinear(&bytes) {
        warnings.push(format!(
            "{}: file declares sRGB/gamma; decoded as linear data",
            path.display()
        ));
    }
    Ok((img, warnings))
}

/// The formats mipfit reads, from what `image` guessed.
///
/// # Errors
/// [`IoError::Unsupported`] for an unrecognized format, or one that is not PNG, JPEG, TGA or
/// OpenEXR.
pub(crate) fn check_format(
    path: &Path,
    format: Option<ImageFormat>,
) -> Result<ImageFormat, IoError> {
    let Some(format) = format else {
        return Err(IoError::unsupported(
            path,
            "unrecognized image format (mipfit reads PNG, JPEG, TGA and OpenEXR)",
        ));
    };
    // The workspace's `image` also encodes GIF (the renderer's animations); as an input it is
    // not a texture format (8-bit palette), so it is refused like any other.
    if !matches!(
        format,
        ImageFormat::Png | ImageFormat::Jpeg | ImageFormat::Tga | ImageFormat::OpenExr
    ) {
        return Err(IoError::unsupported(
            path,
            format!("{format:?} is not read (mipfit reads PNG, JPEG, TGA and OpenEXR)"),
        ));
    }
    Ok(format)
}

/// Largest expansion of deflate (RFC 1951): a 258-byte match coded in 2 bits, 1032:1.
const DEFLATE_MAX_RATIO: u64 = 1032;

/// Refuses a PNG that is too short for the size its header declares, before `image` allocates
/// the decoded image: its IDAT data, inflated at most [`DEFLATE_MAX_RATIO`]:1, must hold at
/// least one byte per texel (the smallest layout, 8-bit grey, before filter bytes).
///
/// This is what a 100-byte PNG declaring 20000×20000 (which would allocate 1.2 GB and then fail
/// on the missing data) gets instead.
///
/// # Errors
/// [`IoError::Decode`] naming the declared size and the file's length.
fn check_png_can_hold(
    path: &Path,
    format: ImageFormat,
    file_len: u64,
    w: u32,
    h: u32,
) -> Result<(), IoError> {
    let texels = w as u64 * h as u64;
    if format == ImageFormat::Png && texels > file_len.saturating_mul(DEFLATE_MAX_RATIO) {
        return Err(IoError::decode(
            path,
            format!(
                "truncated PNG: {file_len} bytes cannot hold a {w}x{h} image (deflate expands \
                 at most {DEFLATE_MAX_RATIO}:1)"
            ),
        ));
    }
    Ok(())
}

/// Image size from the header of formats whose decoders reject a zero size as corrupt data
/// (PNG, TGA), so that a zero-size image is reported as such.
pub(crate) fn header_size(format: ImageFormat, bytes: &[u8]) -> Option<(u32, u32)> {
    match format {
        ImageFormat::Png if bytes.get(12..16) == Some(b"IHDR") => {
            let be =
                |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
            (bytes.len() >= 24).then(|| (be(16), be(20)))
        }
        ImageFormat::Tga if bytes.len() >= 18 => Some((
            u16::from_le_bytes([bytes[12], bytes[13]]) as u32,
            u16::from_le_bytes([bytes[14], bytes[15]]) as u32,
        )),
        _ => None,
    }
}

/// True when a PNG carries an `sRGB`, `iCCP` or `cICP` chunk, or a `gAMA` chunk other than
/// exactly 1.0 (linear). Chunks after the first `IDAT` are not looked at (the PNG specification
/// puts colour-space chunks before it).
fn png_declares_nonlinear(bytes: &[u8]) -> bool {
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_ignore_text_chunk(true);
    let Ok(reader) = decoder.read_info() else {
        return false;
    };
    info_declares_nonlinear(reader.info())
}

/// [`png_declares_nonlinear`] of a PNG's header chunks.
fn info_declares_nonlinear(info: &png::Info<'_>) -> bool {
    let gamma_nonlinear = info.gama_chunk.is_some_and(|g| g.into_scaled() != 100_000);
    info.srgb.is_some()
        || info.icc_profile.is_some()
        || info.coding_independent_code_points.is_some()
        || gamma_nonlinear
}

/// Whether `path` is a PNG that [`crate::NormalRows::open_streaming`] decodes row by row
/// (from its header alone).
///
/// # Errors
/// As [`PngRows::open`].
pub fn png_reads_row_by_row(path: &Path) -> Result<bool, IoError> {
    Ok(PngRows::open(path)?.is_some())
}

/// Samples of some rows of an image, owned (a [`PngRows`] read).
pub(crate) enum RowSamples {
    U8(Vec<u8>),
    U16(Vec<u16>),
}

/// A PNG decoded row by row, for maps too large to decode whole (the streamed fit): only
/// non-interlaced 8- and 16-bit grey+alpha, RGB and RGBA files without a `tRNS` chunk, whose
/// samples are then exactly those [`decode_image`] gives (`image` expands palettes, low bit
/// depths and `tRNS`, which these files do not have). Others are decoded whole.
pub(crate) struct PngRows {
    reader: png::Reader<std::io::BufReader<std::fs::File>>,
    path: std::path::PathBuf,
    pub width: u32,
    pub height: u32,
    pub channels: usize,
    sixteen: bool,
    /// The next row the reader gives.
    pub next: u32,
    /// The "declares sRGB/gamma" warning, as [`decode_image`] gives it.
    pub warnings: Vec<String>,
}

impl PngRows {
    /// Opens `path` for reading row by row; `None` when it is not a PNG of that kind.
    ///
    /// # Errors
    /// [`IoError::Io`] when the file cannot be read; [`IoError::Decode`] for a PNG whose header
    /// is corrupt or too short for its declared size; [`IoError::InvalidInput`] for a zero size.
    pub fn open(path: &Path) -> Result<Option<Self>, IoError> {
        let file = std::fs::File::open(path).map_err(|e| IoError::io(path, "read", e))?;
        let file_len = file
            .metadata()
            .map_err(|e| IoError::io(path, "read", e))?
            .len();
        let mut head = [0u8; 24];
        {
            use std::io::{Read, Seek};
            let mut f = &file;
            if f.read_exact(&mut head).is_err() || head[..8] != *b"\x89PNG\r\n\x1a\n" {
                return Ok(None);
            }
            f.rewind().map_err(|e| IoError::io(path, "read", e))?;
        }
        // A zero size, as `decode_image` reports it (png refuses it as corrupt data).
        if let Some((w, h)) = header_size(ImageFormat::Png, &head) {
            if w == 0 || h == 0 {
                return Err(IoError::invalid(path, format!("zero-size image ({w}x{h})")));
            }
        }
        let mut decoder = png::Decoder::new(std::io::BufReader::with_capacity(1 << 20, file));
        decoder.set_ignore_text_chunk(true);
        decoder.set_transformations(png::Transformations::IDENTITY);
        let reader = decoder
            .read_info()
            .map_err(|e| IoError::decode(path, e.to_string()))?;
        let info = reader.info();
        let (w, h) = (info.width, info.height);
        if w == 0 || h == 0 {
            return Err(IoError::invalid(path, format!("zero-size image ({w}x{h})")));
        }
        check_png_can_hold(path, ImageFormat::Png, file_len, w, h)?;
        let channels = match info.color_type {
            png::ColorType::GrayscaleAlpha => 2,
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            _ => return Ok(None),
        };
        let sixteen = match info.bit_depth {
            png::BitDepth::Eight => false,
            png::BitDepth::Sixteen => true,
            _ => return Ok(None),
        };
        if info.interlaced || info.trns.is_some() {
            return Ok(None);
        }
        let warnings = if info_declares_nonlinear(info) {
            vec![format!(
                "{}: file declares sRGB/gamma; decoded as linear data",
                path.display()
            )]
        } else {
            Vec::new()
        };
        Ok(Some(PngRows {
            reader,
            path: path.to_path_buf(),
            width: w,
            height: h,
            channels,
            sixteen,
            next: 0,
            warnings,
        }))
    }

    /// The next `rows` rows' samples.
    ///
    /// # Errors
    /// [`IoError::Decode`] for corrupt or truncated image data.
    ///
    /// # Panics
    /// If the rows run past the image.
    pub fn read(&mut self, rows: u32) -> Result<RowSamples, IoError> {
        assert!(self.next + rows <= self.height, "rows past the image");
        let n = self.width as usize * self.channels * rows as usize;
        let mut bytes = Vec::with_capacity(n * if self.sixteen { 2 } else { 1 });
        for _ in 0..rows {
            let row = self
                .reader
                .next_row()
                .map_err(|e| IoError::decode(&self.path, e.to_string()))?
                .ok_or_else(|| {
                    IoError::decode(&self.path, "truncated PNG: image data ends early")
                })?;
            bytes.extend_from_slice(row.data());
        }
        self.next += rows;
        Ok(if self.sixteen {
            RowSamples::U16(
                bytes
                    .chunks_exact(2)
                    .map(|b| u16::from_be_bytes([b[0], b[1]]))
                    .collect(),
            )
        } else {
            RowSamples::U8(bytes)
        })
    }
}

impl RowSamples {
    /// The rows as [`Pixels`] of `width × rows` texels of `channels` channels.
    pub fn pixels(&self, width: u32, rows: u32, channels: usize) -> Pixels<'_> {
        Pixels {
            width,
            height: rows,
            channels,
            float: false,
            samples: match self {
                RowSamples::U8(v) => Samples::U8(v),
                RowSamples::U16(v) => Samples::U16(v),
            },
        }
    }
}
