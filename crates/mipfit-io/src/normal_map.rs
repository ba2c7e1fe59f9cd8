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
//! 5. Renormalize. A zero-length or non-finite vector is an invalid normal: an error, or `+Z`
//!    with [`NormalReadOptions::fix_invalid`].
//!
//! Values are always decoded as linear data: a PNG that declares sRGB or a non-linear gamma is
//! decoded the same way, with one warning.
//!
//! Limitations: single-channel (grey) files are rejected; palette PNGs are expanded to RGB by
//! `image` and decode like RGB; EXIF orientation is ignored.

use std::path::Path;

use crate::decode::{decode_image, pixels};
use crate::error::IoError;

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

/// How to read a normal map. `Default`: Y up, invalid normals are an error.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NormalReadOptions {
    /// Green channel convention of the file.
    pub y: NormalY,
    /// Replace zero-length or non-finite normals with `+Z` (counted in
    /// [`DecodedNormals::fixed_invalid`]) instead of failing.
    pub fix_invalid: bool,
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
    /// Non-fatal remarks, each one line naming the file (e.g. "file declares sRGB/gamma").
    pub warnings: Vec<String>,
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
///   ("N invalid normals (zero length or not finite), first at texel (x, y)").
pub fn read_normal_map(path: &Path, opts: &NormalReadOptions) -> Result<DecodedNormals, IoError> {
    let (img, warnings) = decode_image(path)?;
    let px = pixels(path, &img)?;
    let two_channel = match px.channels {
        2 => true,
        3 | 4 => false,
        _ => {
            return Err(IoError::unsupported(
                path,
                "single-channel image cannot be a normal map (need RGB, RGBA or grey+alpha)",
            ))
        }
    };
    let used = if two_channel { 2 } else { 3 };
    let n = px.len();
    // A float file with any negative value stores signed normals directly.
    let signed = px.float && (0..n).any(|t| (0..used).any(|c| px.value(t, c) < 0.0));
    let flip = if opts.y == NormalY::Down { -1.0 } else { 1.0 };

    let mut normals = Vec::with_capacity(n);
    let mut invalid = 0usize;
    let mut first_invalid = None;
    for t in 0..n {
        let decode = |c: usize| {
            let v = px.value_f64(t, c);
            if signed {
                v
            } else {
                2.0 * v - 1.0
            }
        };
        let x = decode(0);
        let y = decode(1);
        let z = if two_channel {
            (1.0 - x * x - y * y).max(0.0).sqrt()
        } else {
            decode(2)
        };
        let y = y * flip;
        let len = (x * x + y * y + z * z).sqrt();
        if len > 0.0 && len.is_finite() {
            normals.push([(x / len) as f32, (y / len) as f32, (z / len) as f32]);
        } else {
            invalid += 1;
            if first_invalid.is_none() {
                first_invalid = Some(t);
            }
            normals.push([0.0, 0.0, 1.0]);
        }
    }
    if let Some(t) = first_invalid {
        if !opts.fix_invalid {
            let w = px.width as usize;
            return Err(IoError::invalid(
                path,
                format!(
                    "{invalid} invalid normals (zero length or not finite), first at texel ({}, {})",
                    t % w,
                    t / w
                ),
            ));
        }
    }
    Ok(DecodedNormals {
        width: px.width,
        height: px.height,
        normals,
        fixed_invalid: invalid,
        warnings,
    })
}
