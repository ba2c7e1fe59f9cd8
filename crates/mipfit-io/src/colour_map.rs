//! Colour maps (a glTF material's `baseColorTexture`): decoding an image file into linear RGB.
//!
//! Based on: glTF 2.0 §3.9.2 ("the base color texture MUST contain 8-bit values encoded with
//! the sRGB opto-electronic transfer function", so RGB is decoded to linear before any
//! filtering or shading) and IEC 61966-2-1 (the sRGB transfer function,
//! [`srgb_to_linear`]). Unlike the data maps (normal, roughness), colour is sRGB-encoded
//! whatever the file declares: an 8/16-bit file is decoded through the sRGB curve (no warning
//! for a PNG declaring sRGB: it says what is true); an OpenEXR float file is linear already and
//! read as stored. Grey images give `R = G = B`; alpha is ignored (the renderers shade opaque
//! surfaces).
//!
//! Limitations: PNG gamma or ICC chunks other than sRGB are not honoured (glTF requires sRGB).

use std::path::Path;

use crate::decode::{decode_image, pixels};
use crate::error::IoError;

/// A decoded colour map: linear RGB, row-major from the file's first row.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourMap {
    pub width: u32,
    pub height: u32,
    /// `width × height` linear RGB triples.
    pub rgb: Vec<[f32; 3]>,
}

/// The sRGB electro-optical transfer function: linear value of an encoded `v ∈ [0, 1]`,
/// `v / 12.92` up to 0.04045, else `((v + 0.055) / 1.055)^2.4`.
#[inline]
pub fn srgb_to_linear(v: f64) -> f64 {
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Reads a colour map file (PNG 8/16-bit grey or colour, JPEG, TGA: sRGB-decoded; OpenEXR
/// float: as stored) into linear RGB (module doc).
///
/// # Errors
/// As [`crate::read_normal_map`]'s decoding ([`IoError::Io`], [`IoError::Decode`],
/// [`IoError::Unsupported`]); [`IoError::InvalidInput`] for a non-finite or negative value in a
/// float file.
pub fn read_colour_map(path: &Path) -> Result<ColourMap, IoError> {
    let (img, _declares_srgb) = decode_image(path)?;
    let px = pixels(path, &img)?;
    let grey = px.channels < 3;
    let n = px.len();
    let mut rgb = Vec::with_capacity(n);
    for t in 0..n {
        let mut c = [0.0f32; 3];
        for (i, out) in c.iter_mut().enumerate() {
            let v = px.value_f64(t, if grey { 0 } else { i });
            if !(v.is_finite() && v >= 0.0) {
                let w = px.width as usize;
                return Err(IoError::invalid(
                    path,
                    format!(
                        "colour value {v} at texel ({}, {}) is not finite and >= 0",
                        t % w,
                        t / w
                    ),
                ));
            }
            *out = if px.float { v } else { srgb_to_linear(v) } as f32;
        }
        rgb.push(c);
    }
    Ok(ColourMap {
        width: px.width,
        height: px.height,
        rgb,
    })
}
