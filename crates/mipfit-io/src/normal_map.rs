//! Tangent-space normal maps: decoding an image file into unit normals, +Y up.
//!
//! Based on: SPEC §3 (tangent space, z out of the surface; `N = 2v − 1`, renormalized;
//! canonical convention OpenGL +Y up as glTF, DirectX −Y as an input option; two-channel maps
//! reconstruct `z = sqrt(max(0, 1 − x² − y²))`; texel (0, 0) is the first row of the file).
//!
//! Decoding, per texel:
//! 1. `v` = channel value: `code / max` for 8- and 16-bit integer files (PNG, JPEG, TGA), the
//!    stored value for floating-point OpenEXR files.
//! 2. `N = 2v − 1` per channel. **OpenEXR exception:** if any R, G or B value of a float file is
//!    negative, the file is taken to store signed normals already and `N = v` for the whole
//!    image (a `[0, 1]`-encoded file never has negative values).
//! 3. Grey + alpha files (two channels): `x` = grey, `y` = alpha, `z = sqrt(max(0, 1 − x² − y²))`.
//!    RGBA files: alpha is ignored.
//! 4. [`NormalY::Down`] (DirectX): `y → −y`.
//! 5. Renormalize, after scaling `x` and `y` by [`NormalReadOptions::scale`] (glTF's
//!    `normalTexture.scale`, 1 by default: [`scaled_normal`]). An invalid normal is an error,
//!    or `+Z` with [`NormalReadOptions::fix_invalid`]: a non-finite vector, and a vector whose
//!    **encoded length** `|2v − 1|` (before scaling and renormalization) is below
//!    [`MIN_ENCODED_LENGTH`] — a grey texel, `v ≈ (0.5, 0.5, 0.5)`, encodes no direction (a
//!    height map or a mask fed as a normal map), and renormalizing it would give an arbitrary
//!    one.
//!
//! The grey rule applies to `[0, 1]`-encoded three-channel files (integer files, and float
//! files without negative values). It does not apply, and only a zero-length vector is invalid,
//! to two-channel files (their `z` is reconstructed, so their length is `≥ 1` and grey is the
//! flat normal `+Z`) and to signed float files (their vectors are stored as they are, at any
//! scale). For the same files the reader warns once when the mean encoded length is outside
//! [`MEAN_ENCODED_LENGTH_BAND`] ("mean encoded normal length 0.31; is this a normal map?").
//!
//! Values are always decoded as linear data: a PNG that declares sRGB or a non-linear gamma is
//! decoded the same way, with one warning.
//!
//! Limitations: single-channel (grey) files are rejected; palette PNGs are expanded to RGB by
//! `image` and decode like RGB; EXIF orientation is ignored.

use std::path::Path;

use crate::decode::{decode_image, pixels};
use crate::error::IoError;

/// Shortest encoded length `|2v − 1|` of a valid normal in a `[0, 1]`-encoded three-channel
/// file; shorter vectors are invalid normals (see the module documentation).
///
/// Chosen from the data: over every normal map in `../shared/data` (18 files: 8-bit PNG and
/// JPEG, one 16-bit PNG), the shortest encoded vector is 0.158 (ambientCG `rock/normal.jpg`, a
/// texel shortened by JPEG; next are Godot's `texture_bricks_normal.jpg` at 0.173 and
/// ambientCG bark at 0.220; the lossless maps stay above 0.94), while mid-grey is 0.0068 in
/// 8 bits (`|2·128/255 − 1|·√3`) and 2.6e-5 in 16 bits. 0.1 is 1.6× below the real minimum and
/// 15× above 8-bit grey. `tests/normal_maps.rs` measures the real maps
/// (`every_real_normal_map_is_accepted_without_doubt` prints the table).
pub const MIN_ENCODED_LENGTH: f64 = 0.1;

/// Range of the mean encoded length `|2v − 1|` of a normal map outside which the reader warns
/// "is this a normal map?" (same files as [`MIN_ENCODED_LENGTH`]).
///
/// The real maps' means are 0.916 (Poly Haven `exterior_concrete_tile_facade`, JPEG, the
/// shortest) to 1.010 (glTF Lantern), 0.95–1.0 for the rest; a grey height map has means of a
/// few tenths (√3·|2h − 1| averaged), a flat grey mask 0.007. `[0.7, 1.3]` leaves room on both
/// sides of the real ones.
pub const MEAN_ENCODED_LENGTH_BAND: (f64, f64) = (0.7, 1.3);

/// Direction of the green channel in the file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum NormalY {
    /// +Y up: OpenGL, glTF, Blender (mipfit's canonical convention). The default.
    #[default]
    Up,
    /// +Y down: DirectX, Unreal. Green is flipped on reading (`y → −y`).
    Down,
}

impl NormalY {
    /// The convention as written into chain metadata: `normal-y=up` or `normal-y=down`.
    pub fn as_convention(self) -> &'static str {
        match self {
            NormalY::Up => "normal-y=up",
            NormalY::Down => "normal-y=down",
        }
    }
}

impl mipfit_core::Named for NormalY {
    const ALL: &'static [NormalY] = &[NormalY::Up, NormalY::Down];

    fn name(self) -> &'static str {
        match self {
            NormalY::Up => "up",
            NormalY::Down => "down",
        }
    }

    fn help(self) -> &'static str {
        match self {
            NormalY::Up => "OpenGL / glTF: green is +Y (default)",
            NormalY::Down => "DirectX: green is −Y (flipped on reading)",
        }
    }
}

/// How to read a normal map. `Default`: Y up, invalid normals are an error, scale 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalReadOptions {
    /// Green channel convention of the file.
    pub y: NormalY,
    /// Replace invalid normals (non-finite, or shorter than [`MIN_ENCODED_LENGTH`] where that
    /// applies) with `+Z` (counted in [`DecodedNormals::fixed_invalid`]) instead of failing.
    pub fix_invalid: bool,
    /// glTF's `normalTexture.scale`: the decoded `x` and `y` are multiplied by it before the
    /// normal is renormalized ([`scaled_normal`]); 1 reads the file as stored. The grey rule
    /// judges the encoded length before scaling.
    pub scale: f32,
}

impl NormalReadOptions {
    /// Y up, invalid normals are an error, scale 1 (the `Default`).
    pub const DEFAULT: NormalReadOptions = NormalReadOptions {
        y: NormalY::Up,
        fix_invalid: false,
        scale: 1.0,
    };
}

impl Default for NormalReadOptions {
    fn default() -> NormalReadOptions {
        NormalReadOptions::DEFAULT
    }
}

/// The unit normal of a decoded tangent-space vector `n` under glTF's `normalTexture.scale`
/// `s` (glTF 2.0 §3.9.3): `normalize(n · (s, s, 1))`; `s = 1` is plain renormalization. A
/// zero or non-finite result is `+Z`.
///
/// The one implementation of the scale: [`read_normal_map`] applies it to every texel, and
/// `mipfit gltf` to the normal maps it fits.
#[inline]
pub fn scaled_normal(n: [f64; 3], scale: f64) -> [f32; 3] {
    let (x, y, z) = (n[0] * scale, n[1] * scale, n[2]);
    let len = (x * x + y * y + z * z).sqrt();
    if len > 0.0 && len.is_finite() {
        [(x / len) as f32, (y / len) as f32, (z / len) as f32]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// A decoded normal map: unit normals, tangent space, +Y up, row-major from the file's first row.
#[derive(Clone, Debug, PartialEq)]
pub struct DecodedNormals {
    pub width: u32,
    pub height: u32,
    /// `width × height` unit normals.
    pub normals: Vec<[f32; 3]>,
    /// How many invalid normals were replaced by `+Z` (0 unless `fix_invalid`).
    pub fixed_invalid: usize,
    /// Shortest and mean encoded length `|2v − 1|` over the texels, for the files the grey
    /// rule applies to (`[0, 1]`-encoded three-channel); `None` for the others.
    pub encoded_length: Option<EncodedLength>,
    /// Non-fatal remarks, each one line naming the file (e.g. "file declares sRGB/gamma").
    pub warnings: Vec<String>,
}

/// Shortest and mean encoded length `|2v − 1|` of a normal map (finite texels only).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncodedLength {
    pub min: f64,
    pub mean: f64,
}

/// Reads a normal map file (PNG 8/16-bit, JPEG, TGA, OpenEXR half/float) into unit normals.
///
/// See the module documentation for the decoding rules.
///
/// # Errors
/// - [`IoError::Io`]: the file cannot be read (missing, a directory, permission).
/// - [`IoError::Decode`]: empty, truncated or corrupt file.
/// - [`IoError::Unsupported`]: unknown format, or a single-channel image.
/// - [`IoError::InvalidInput`]: zero-size image; invalid normals without `fix_invalid`
///   ("N invalid normals (encoded length below 0.1, e.g. grey, or not finite), first at texel
///   (x, y)"; "(zero length or not finite)" where the grey rule does not apply).
pub fn read_normal_map(path: &Path, opts: &NormalReadOptions) -> Result<DecodedNormals, IoError> {
    let mut rows = NormalRows::open(path, opts)?;
    let normals = rows.rows(0, rows.height)?;
    Ok(DecodedNormals {
        width: rows.width,
        height: rows.height,
        normals,
        fixed_invalid: rows.fixed_invalid,
        encoded_length: rows.encoded_length,
        warnings: std::mem::take(&mut rows.warnings),
    })
}

/// A normal map decoded and checked, whose unit normals are made row by row on request: a
/// map too large for its normals to be held (the streamed fit) keeps only its decoded samples,
/// or none ([`NormalRows::open_streaming`]). [`read_normal_map`] is `open` and every row; all
/// make the same normals.
pub struct NormalRows {
    source: RowSource,
    pub width: u32,
    pub height: u32,
    channels: usize,
    signed: bool,
    min_len: f64,
    flip: f64,
    scale: f64,
    /// How many invalid normals are replaced by `+Z` (0 unless `fix_invalid`).
    pub fixed_invalid: usize,
    /// As [`DecodedNormals::encoded_length`].
    pub encoded_length: Option<EncodedLength>,
    /// As [`DecodedNormals::warnings`].
    pub warnings: Vec<String>,
}

/// Where a [`NormalRows`]'s samples come from.
enum RowSource {
    /// The image, decoded whole.
    Whole {
        path: std::path::PathBuf,
        img: image::DynamicImage,
    },
    /// A PNG decoded row by row, read again from the start when an earlier row is asked for.
    Png {
        path: std::path::PathBuf,
        reader: Option<Box<crate::decode::PngRows>>,
    },
}

/// Rows per read of a PNG decoded row by row.
const PNG_CHUNK_ROWS: u32 = 64;

/// Running statistics of a normal map's texels (the checks of [`read_normal_map`]).
struct Scan {
    invalid: usize,
    first_invalid: Option<usize>,
    shortest: f64,
    sum: f64,
    finite: usize,
}

impl Scan {
    fn new() -> Self {
        Scan {
            invalid: 0,
            first_invalid: None,
            shortest: f64::INFINITY,
            sum: 0.0,
            finite: 0,
        }
    }
}

impl NormalRows {
    /// Decodes `path` whole and checks every texel, as [`read_normal_map`].
    ///
    /// # Errors
    /// As [`read_normal_map`].
    pub fn open(path: &Path, opts: &NormalReadOptions) -> Result<Self, IoError> {
        let (img, warnings) = decode_image(path)?;
        let px = pixels(path, &img)?;
        let mut rows = Self::start(path, opts, px.channels, px.width, px.height, warnings)?;
        let used = if rows.two_channel() { 2 } else { 3 };
        // A float file with any negative value stores signed normals directly.
        rows.signed = px.float && (0..px.len()).any(|t| (0..used).any(|c| px.value(t, c) < 0.0));
        rows.min_len = if rows.grey_rule() {
            MIN_ENCODED_LENGTH
        } else {
            0.0
        };
        let mut scan = Scan::new();
        rows.scan(&px, 0, &mut scan);
        rows.finish_scan(path, opts, scan)?;
        rows.source = RowSource::Whole {
            path: path.to_path_buf(),
            img,
        };
        Ok(rows)
    }

    /// As [`NormalRows::open`], but a PNG that can be is decoded row by row, twice (once to
    /// check it, once as its rows are asked for), so that its decoded samples are never held:
    /// non-interlaced 8/16-bit grey+alpha, RGB and RGBA without `tRNS`. Other files are
    /// decoded whole.
    ///
    /// # Errors
    /// As [`read_normal_map`].
    pub fn open_streaming(path: &Path, opts: &NormalReadOptions) -> Result<Self, IoError> {
        let Some(mut png) = crate::decode::PngRows::open(path)? else {
            return Self::open(path, opts);
        };
        let warnings = std::mem::take(&mut png.warnings);
        let mut rows = Self::start(path, opts, png.channels, png.width, png.height, warnings)?;
        rows.min_len = if rows.grey_rule() {
            MIN_ENCODED_LENGTH
        } else {
            0.0
        };
        let mut scan = Scan::new();
        let mut y = 0;
        while y < png.height {
            let n = PNG_CHUNK_ROWS.min(png.height - y);
            let samples = png.read(n)?;
            let px = samples.pixels(png.width, n, png.channels);
            rows.scan(&px, y as usize * png.width as usize, &mut scan);
            y += n;
        }
        rows.finish_scan(path, opts, scan)?;
        rows.source = RowSource::Png {
            path: path.to_path_buf(),
            reader: None,
        };
        Ok(rows)
    }

    /// The rows' settings for a map of `channels` channels (the signed rule is set after).
    fn start(
        path: &Path,
        opts: &NormalReadOptions,
        channels: usize,
        width: u32,
        height: u32,
        warnings: Vec<String>,
    ) -> Result<Self, IoError> {
        if !(2..=4).contains(&channels) {
            return Err(IoError::unsupported(
                path,
                "single-channel image cannot be a normal map (need RGB, RGBA or grey+alpha)",
            ));
        }
        Ok(NormalRows {
            source: RowSource::Png {
                path: path.to_path_buf(),
                reader: None,
            },
            width,
            height,
            channels,
            signed: false,
            min_len: 0.0,
            flip: if opts.y == NormalY::Down { -1.0 } else { 1.0 },
            scale: opts.scale as f64,
            fixed_invalid: 0,
            encoded_length: None,
            warnings,
        })
    }

    /// A grey + alpha map (`x`, `y` stored, `z` reconstructed).
    fn two_channel(&self) -> bool {
        self.channels == 2
    }

    /// Where the encoded length means something (see the module documentation).
    fn grey_rule(&self) -> bool {
        !self.two_channel() && !self.signed
    }

    /// Adds the texels of `px` (level-0 texels `first..`) to `scan`.
    fn scan(&self, px: &crate::decode::Pixels<'_>, first: usize, scan: &mut Scan) {
        for t in 0..px.len() {
            let (_, len) = self.texel(px, t);
            if len.is_finite() {
                scan.shortest = scan.shortest.min(len);
                scan.sum += len;
                scan.finite += 1;
            }
            if !(len > self.min_len && len.is_finite()) {
                scan.invalid += 1;
                if scan.first_invalid.is_none() {
                    scan.first_invalid = Some(first + t);
                }
            }
        }
    }

    /// The verdict of a whole scan: the invalid-normal error, or the counts and the warning.
    fn finish_scan(
        &mut self,
        path: &Path,
        opts: &NormalReadOptions,
        scan: Scan,
    ) -> Result<(), IoError> {
        let grey_rule = self.grey_rule();
        if let Some(t) = scan.first_invalid {
            if !opts.fix_invalid {
                let w = self.width as usize;
                let rule = if grey_rule {
                    format!("encoded length below {MIN_ENCODED_LENGTH}, e.g. grey, or not finite")
                } else {
                    "zero length or not finite".to_string()
                };
                return Err(IoError::invalid(
                    path,
                    format!(
                        "{} invalid normals ({rule}), first at texel ({}, {})",
                        scan.invalid,
                        t % w,
                        t / w
                    ),
                ));
            }
        }
        self.fixed_invalid = scan.invalid;
        self.encoded_length = (grey_rule && scan.finite > 0).then(|| EncodedLength {
            min: scan.shortest,
            mean: scan.sum / scan.finite as f64,
        });
        if let Some(EncodedLength { mean, .. }) = self.encoded_length {
            let (lo, hi) = MEAN_ENCODED_LENGTH_BAND;
            if !(lo..=hi).contains(&mean) {
                self.warnings.push(format!(
                    "{}: mean encoded normal length {mean:.2}; is this a normal map?",
                    path.display()
                ));
            }
        }
        Ok(())
    }

    /// The decoded vector of texel `t` (y flipped as the options say) and its length.
    #[inline]
    fn texel(&self, px: &crate::decode::Pixels<'_>, t: usize) -> ([f64; 3], f64) {
        let decode = |c: usize| {
            let v = px.value_f64(t, c);
            if self.signed {
                v
            } else {
                2.0 * v - 1.0
            }
        };
        let x = decode(0);
        let y = decode(1);
        let z = if self.two_channel() {
            (1.0 - x * x - y * y).max(0.0).sqrt()
        } else {
            decode(2)
        };
        let y = y * self.flip;
        let len = (x * x + y * y + z * z).sqrt();
        ([x, y, z], len)
    }

    /// The unit normals of rows `y0..y0 + rows`, row-major (`+Z` where a normal is invalid).
    ///
    /// # Errors
    /// [`IoError::Decode`] or [`IoError::Io`] when a PNG read row by row fails the second time
    /// (it changed since it was checked).
    ///
    /// # Panics
    /// If the rows run past the map.
    pub fn rows(&mut self, y0: u32, rows: u32) -> Result<Vec<[f32; 3]>, IoError> {
        assert!(y0 + rows <= self.height, "rows past the map");
        let w = self.width as usize;
        if let RowSource::Whole { path, img } = &self.source {
            let px = pixels(path, img).expect("checked when opened");
            return Ok((y0 as usize * w..(y0 + rows) as usize * w)
                .map(|t| self.unit(&px, t))
                .collect());
        }
        let RowSource::Png { path, reader } = &mut self.source else {
            unreachable!("a map is decoded whole or row by row")
        };
        if reader.as_ref().is_none_or(|r| r.next > y0) {
            *reader = crate::decode::PngRows::open(path)?.map(Box::new);
        }
        let r = reader
            .as_mut()
            .ok_or_else(|| IoError::decode(path.as_path(), "changed since it was checked"))?;
        if r.next < y0 {
            r.read(y0 - r.next)?;
        }
        let samples = r.read(rows)?;
        let px = samples.pixels(self.width, rows, self.channels);
        Ok((0..px.len()).map(|t| self.unit(&px, t)).collect())
    }

    /// The unit normal of texel `t` of `px` (`+Z` where it is invalid).
    #[inline]
    fn unit(&self, px: &crate::decode::Pixels<'_>, t: usize) -> [f32; 3] {
        let (v, len) = self.texel(px, t);
        if len > self.min_len && len.is_finite() {
            scaled_normal(v, self.scale)
        } else {
            [0.0, 0.0, 1.0]
        }
    }
}
