//! Linear-radiance images: the one image type every renderer writes and every metric reads.

/// A linear RGB image, row-major, row 0 at the top, one `[r, g, b]` of linear radiance per pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
}

impl Image {
    /// A `width × height` image filled with `value`.
    pub fn filled(width: u32, height: u32, value: [f32; 3]) -> Self {
        Image {
            width,
            height,
            pixels: vec![value; width as usize * height as usize],
        }
    }

    /// The pixel at column `x`, row `y`.
    pub fn get(&self, x: u32, y: u32) -> [f32; 3] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }
}

/// The sRGB transfer function (IEC 61966-2-1) of one linear value, clamped to `[0, 1]`.
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// The image as 8-bit sRGB RGB bytes (what the PNG output and FLIP's LDR mode read).
pub fn to_srgb8(img: &Image) -> Vec<u8> {
    let mut out = Vec::with_capacity(img.pixels.len() * 3);
    for p in &img.pixels {
        for c in p {
            out.push((linear_to_srgb(*c) * 255.0 + 0.5) as u8);
        }
    }
    out
}

/// The inverse sRGB transfer function (IEC 61966-2-1) of one encoded value in `[0, 1]`.
///
/// See also [`linear_to_srgb`]; `from_srgb8(to_srgb8(img))` gives back `img` to within the
/// 8-bit quantization (for values in `[0, 1]`).
pub fn srgb_to_linear(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.040_45 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// An image from 8-bit sRGB RGB bytes, row 0 at the top (the inverse of [`to_srgb8`], e.g. for
/// a GPU read-back or a decoded PNG).
///
/// # Panics
/// If `bytes.len() != 3 · width · height`.
pub fn from_srgb8(width: u32, height: u32, bytes: &[u8]) -> Image {
    assert_eq!(
        bytes.len(),
        3 * width as usize * height as usize,
        "from_srgb8: {width}×{height} needs {} bytes, got {}",
        3 * width as usize * height as usize,
        bytes.len()
    );
    let lut: Vec<f32> = (0..=255u8)
        .map(|b| srgb_to_linear(f32::from(b) / 255.0))
        .collect();
    Image {
        width,
        height,
        pixels: bytes
            .chunks_exact(3)
            .map(|c| [lut[c[0] as usize], lut[c[1] as usize], lut[c[2] as usize]])
            .collect(),
    }
}
