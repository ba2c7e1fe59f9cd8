//! Image and animation output: 8-bit sRGB PNG, linear EXR, labelled side-by-side grids, GIF
//! and APNG animations, all written atomically.
//!
//! Based on: the PNG 3rd edition specification (sRGB chunk; APNG's acTL/fcTL/fdAT chunks,
//! through the `png` crate), OpenEXR (through the `exr` crate), GIF89a with the NETSCAPE2.0
//! loop extension (through the `image` crate), P. Heckbert, "Color Image Quantization for Frame
//! Buffer Display", SIGGRAPH 1982 (median cut, for the GIF palette), and
//! [`mipfit_io::write_atomic`] (temporary file + rename; `force` or
//! [`mipfit_io::IoError::OutputExists`]).
//!
//! Every encoder is deterministic: the same images give the same bytes (no timestamps, no
//! randomized or thread-dependent quantization).
//!
//! Limitations:
//! - GIF stores 256 colours and delays in hundredths of a second: the delay is rounded to
//!   10 ms, and browsers show delays under 20 ms as 100 ms. One palette (median cut over all
//!   frames) serves every frame, without dithering, so that a still part of the picture keeps
//!   its colour from frame to frame: a palette that changed per frame, or a dither pattern,
//!   would add flicker to animations that are meant to show flicker. Smooth gradients band;
//!   APNG (exact 8-bit sRGB) is the faithful format.
//! - PNG and APNG clamp to `[0, 1]` and encode with [`mipfit_render::image::to_srgb8`]; EXR keeps the
//!   linear values as they are (also negative or above 1).

use std::io::Cursor;
use std::path::Path;

use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};
use mipfit_io::IoError;

use mipfit_render::image::{to_srgb8, Image};

/// Encodes an 8-bit sRGB RGB PNG (values clamped to `[0, 1]`, [`to_srgb8`]) with an sRGB chunk
/// (perceptual intent).
///
/// # Panics
/// If the image has no pixels or `pixels.len() != width · height`.
pub fn encode_png_srgb8(img: &Image) -> Vec<u8> {
    check_image(img).unwrap_or_else(|e| panic!("encode_png_srgb8: {e}"));
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, img.width, img.height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut writer = enc.write_header().expect("PNG header of a valid image");
    writer
        .write_image_data(&to_srgb8(img))
        .expect("PNG data of a valid image");
    writer.finish().expect("PNG end of a valid image");
    out
}

/// Encodes an uncompressed RGB 32-bit float OpenEXR of the linear values, exactly (no clamp):
/// scan lines in increasing order, written by one thread, so that the bytes depend only on the
/// image (the `image` crate's encoder writes tiles in the order its threads finish them).
///
/// # Panics
/// If the image has no pixels or `pixels.len() != width · height`.
pub fn encode_exr_linear(img: &Image) -> Vec<u8> {
    use exr::prelude::{Encoding, Image as ExrImage, Layer, LayerAttributes, SpecificChannels};
    use exr::prelude::{Vec2, WritableImage};
    check_image(img).unwrap_or_else(|e| panic!("encode_exr_linear: {e}"));
    let w = img.width as usize;
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p = img.pixels[y * w + x];
        (p[0], p[1], p[2])
    });
    let layer = Layer::new(
        (w, img.height as usize),
        LayerAttributes::default(),
        Encoding::UNCOMPRESSED,
        channels,
    );
    let mut out = Cursor::new(Vec::new());
    ExrImage::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .expect("EXR of a valid image");
    out.into_inner()
}

/// Writes `img` to `path` atomically, as PNG ([`encode_png_srgb8`]) for a `.png` extension or
/// EXR ([`encode_exr_linear`]) for `.exr` (either case).
///
/// # Errors
/// - [`IoError::Unsupported`]: another extension.
/// - [`IoError::InvalidInput`]: an image without pixels, or whose pixel count does not match
///   its size.
/// - As [`mipfit_io::write_atomic`]: [`IoError::OutputExists`] without `force`, [`IoError::Io`].
pub fn write_image(path: &Path, img: &Image, force: bool) -> Result<(), IoError> {
    let bytes = match extension(path).as_deref() {
        Some("png") => ImageFormat::Png,
        Some("exr") => ImageFormat::Exr,
        _ => {
            return Err(IoError::Unsupported {
                path: path.to_path_buf(),
                message: "image output must end in .png or .exr".into(),
            })
        }
    };
    check_image(img).map_err(|message| IoError::InvalidInput {
        path: path.to_path_buf(),
        message,
    })?;
    let bytes = match bytes {
        ImageFormat::Png => encode_png_srgb8(img),
        ImageFormat::Exr => encode_exr_linear(img),
    };
    mipfit_io::write_atomic(path, &bytes, force)
}

enum ImageFormat {
    Png,
    Exr,
}

/// Height of a caption band: 8×8 glyphs scaled 2× plus 4 px above and below.
pub const CAPTION_HEIGHT: u32 = 8 * GLYPH_SCALE + 2 * CAPTION_PAD;
/// The gap between panels, and around the grid.
pub const GAP: u32 = 4;
/// Background of gaps and caption bands: near-black (linear 0.008, sRGB 22/255).
pub const BACKGROUND: [f32; 3] = [0.008, 0.008, 0.008];
/// Caption text colour: white.
pub const CAPTION_COLOR: [f32; 3] = [1.0, 1.0, 1.0];
const GLYPH_SCALE: u32 = 2;
const CAPTION_PAD: u32 = 4;

/// A labelled grid of equally sized panels, row by row, `columns` per row: each panel with a
/// caption band of [`CAPTION_HEIGHT`] px above it (white text on near-black), [`GAP`] px
/// between panels and around the grid.
///
/// With panels of `w × h`, `c = min(columns, n)` columns and `r = ceil(n / c)` rows, the image
/// is `(c·w + (c+1)·GAP) × (r·(CAPTION_HEIGHT + h) + (r+1)·GAP)`; cells after the last panel
/// stay background. Captions are drawn with the 8×8 bitmap glyphs of `font8x8` scaled 2×, or 1×
/// when the caption does not fit the panel's width at 2× (ASCII, Latin-1 and Greek; other
/// characters as `?`), clipped at the panel's right edge.
/// A bitmap font needs no font file and rasterizes the same on every machine, so the grid's
/// pixels are deterministic. Values are copied as they are (linear).
///
/// # Panics
/// If `panels` is empty, `columns == 0`, or the panels differ in size or have no pixels.
pub fn side_by_side(panels: &[(&str, &Image)], columns: usize) -> Image {
    assert!(!panels.is_empty(), "side_by_side: no panels");
    assert!(columns > 0, "side_by_side: zero columns");
    let (w, h) = (panels[0].1.width, panels[0].1.height);
    for (label, img) in panels {
        check_image(img).unwrap_or_else(|e| panic!("side_by_side: panel {label:?}: {e}"));
        assert_eq!(
            (img.width, img.height),
            (w, h),
            "side_by_side: panel {label:?} is {}×{}, the first is {w}×{h}",
            img.width,
            img.height
        );
    }
    let cols = columns.min(panels.len()) as u32;
    let rows = panels.len().div_ceil(cols as usize) as u32;
    let cell_h = CAPTION_HEIGHT + h;
    let mut out = Image::filled(
        cols * w + (cols + 1) * GAP,
        rows * cell_h + (rows + 1) * GAP,
        BACKGROUND,
    );
    // 2× when every caption fits, else 1× (twice the characters), centred in the band: one
    // size for all, so that captions read alike side by side.
    let longest = panels
        .iter()
        .map(|(label, _)| label.chars().count() as u32)
        .max()
        .unwrap_or(0);
    let scale = if longest * 8 * GLYPH_SCALE <= w.saturating_sub(2 * CAPTION_PAD) {
        GLYPH_SCALE
    } else {
        1
    };
    for (i, (label, img)) in panels.iter().enumerate() {
        let (col, row) = (i as u32 % cols, i as u32 / cols);
        let x0 = GAP + col * (w + GAP);
        let y0 = GAP + row * (cell_h + GAP);
        let ty = y0 + (CAPTION_HEIGHT - 8 * scale) / 2;
        draw_text(&mut out, label, x0 + CAPTION_PAD, ty, x0 + w, scale);
        for y in 0..h {
            let src = (y * w) as usize;
            let dst = ((y0 + CAPTION_HEIGHT + y) * out.width + x0) as usize;
            out.pixels[dst..dst + w as usize].copy_from_slice(&img.pixels[src..src + w as usize]);
        }
    }
    out
}

/// Draws `text` with 8×8 glyphs scaled by `scale`, its top-left corner at `(x, y)`, clipping
/// columns at `x_end`.
fn draw_text(img: &mut Image, text: &str, x: u32, y: u32, x_end: u32, scale: u32) {
    use font8x8::UnicodeFonts;
    let advance = 8 * scale;
    for (i, ch) in text.chars().enumerate() {
        let gx = x + i as u32 * advance;
        if gx >= x_end {
            break;
        }
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
            .or_else(|| font8x8::LATIN_FONTS.get(ch))
            .or_else(|| font8x8::GREEK_FONTS.get(ch))
            .or_else(|| font8x8::BASIC_FONTS.get('?'))
            .unwrap_or([0; 8]);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8u32 {
                // font8x8: bit 0 is the leftmost pixel of the row.
                if bits & (1 << col) == 0 {
                    continue;
                }
                for sy in 0..scale {
                    for sx in 0..scale {
                        let px = gx + col * scale + sx;
                        let py = y + row as u32 * scale + sy;
                        if px < x_end && px < img.width && py < img.height {
                            img.pixels[(py * img.width + px) as usize] = CAPTION_COLOR;
                        }
                    }
                }
            }
        }
    }
}

/// Encodes an animated GIF that loops forever, every frame shown `delay_ms` (rounded to 10 ms,
/// GIF's unit).
///
/// Frames are 8-bit sRGB ([`to_srgb8`]) mapped to one palette of at most 256 colours: the
/// exact colours when all frames together have no more, else a median cut over the colours of
/// all frames weighted by pixel count (deterministic; no dithering, see the module
/// documentation).
///
/// # Panics
/// If `frames` is empty, the frames differ in size, have no pixels, or are larger than
/// 65535 px in either direction (GIF's limit).
pub fn encode_gif(frames: &[Image], delay_ms: u16) -> Vec<u8> {
    check_frames(frames, true).unwrap_or_else(|e| panic!("encode_gif: {e}"));
    let srgb: Vec<Vec<u8>> = frames.iter().map(to_srgb8).collect();
    let quantize = Palette::median_cut(&srgb);
    // GIF counts hundredths of a second; `image` truncates milliseconds to them, so round here.
    let delay = Delay::from_numer_denom_ms((u32::from(delay_ms) + 5) / 10 * 10, 1);
    let mut out = Vec::new();
    {
        let mut enc = GifEncoder::new(&mut out);
        enc.set_repeat(Repeat::Infinite).expect("GIF repeat");
        for (f, bytes) in frames.iter().zip(&srgb) {
            let mut rgba = Vec::with_capacity(bytes.len() / 3 * 4);
            for c in bytes.chunks_exact(3) {
                let q = quantize.map([c[0], c[1], c[2]]);
                rgba.extend_from_slice(&[q[0], q[1], q[2], 255]);
            }
            let buffer = RgbaImage::from_raw(f.width, f.height, rgba).expect("RGBA frame size");
            // At most 256 colours per frame: `image`/`gif` store them exactly (no NeuQuant).
            enc.encode_frame(Frame::from_parts(buffer, 0, 0, delay))
                .expect("GIF frame of a valid image");
        }
    }
    out
}

/// Encodes an APNG (8-bit sRGB RGB, sRGB chunk) that loops forever, every frame shown
/// `delay_ms`. The first frame is the default image, so viewers without APNG show it.
///
/// # Panics
/// If `frames` is empty, the frames differ in size or have no pixels.
pub fn encode_apng(frames: &[Image], delay_ms: u16) -> Vec<u8> {
    check_frames(frames, false).unwrap_or_else(|e| panic!("encode_apng: {e}"));
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, frames[0].width, frames[0].height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    enc.set_animated(frames.len() as u32, 0)
        .expect("APNG with frames");
    enc.set_frame_delay(delay_ms, 1000).expect("APNG delay");
    let mut writer = enc.write_header().expect("APNG header of valid frames");
    for f in frames {
        writer
            .write_image_data(&to_srgb8(f))
            .expect("APNG frame of a valid image");
    }
    writer.finish().expect("APNG end");
    out
}

/// Writes an animation to `path` atomically: GIF ([`encode_gif`]) for `.gif`, APNG
/// ([`encode_apng`]) for `.png` or `.apng` (either case).
///
/// # Errors
/// - [`IoError::Unsupported`]: another extension.
/// - [`IoError::InvalidInput`]: no frames, frames of different sizes or without pixels, or too
///   large for GIF.
/// - As [`mipfit_io::write_atomic`]: [`IoError::OutputExists`] without `force`, [`IoError::Io`].
pub fn write_animation(
    path: &Path,
    frames: &[Image],
    delay_ms: u16,
    force: bool,
) -> Result<(), IoError> {
    let gif = match extension(path).as_deref() {
        Some("gif") => true,
        Some("png" | "apng") => false,
        _ => {
            return Err(IoError::Unsupported {
                path: path.to_path_buf(),
                message: "animation output must end in .gif, .png or .apng".into(),
            })
        }
    };
    check_frames(frames, gif).map_err(|message| IoError::InvalidInput {
        path: path.to_path_buf(),
        message,
    })?;
    let bytes = if gif {
        encode_gif(frames, delay_ms)
    } else {
        encode_apng(frames, delay_ms)
    };
    mipfit_io::write_atomic(path, &bytes, force)
}

/// The lower-case extension of `path`.
fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

fn check_image(img: &Image) -> Result<(), String> {
    if img.pixels.len() != img.width as usize * img.height as usize {
        return Err(format!(
            "image of {}×{} holds {} pixels",
            img.width,
            img.height,
            img.pixels.len()
        ));
    }
    if img.pixels.is_empty() {
        return Err(format!("empty image ({}×{})", img.width, img.height));
    }
    Ok(())
}

fn check_frames(frames: &[Image], gif: bool) -> Result<(), String> {
    let first = frames
        .first()
        .ok_or("an animation needs at least one frame")?;
    for (i, f) in frames.iter().enumerate() {
        check_image(f).map_err(|e| format!("frame {i}: {e}"))?;
        if (f.width, f.height) != (first.width, first.height) {
            return Err(format!(
                "frame {i} is {}×{}, frame 0 is {}×{}",
                f.width, f.height, first.width, first.height
            ));
        }
    }
    if gif && (first.width > 65535 || first.height > 65535) {
        return Err(format!(
            "{}×{} is larger than GIF allows (65535 × 65535)",
            first.width, first.height
        ));
    }
    Ok(())
}

/// A palette of at most 256 colours and the map of every colour of the frames onto it.
struct Palette {
    /// Distinct colours of all frames, sorted, and the palette colour each maps to.
    map: Vec<([u8; 3], [u8; 3])>,
}

impl Palette {
    /// Median cut (Heckbert 1982) over the distinct colours of `frames` (RGB8), weighted by
    /// pixel count: repeatedly split the box with the widest channel range (ties: the most
    /// pixels, then the first) at the weighted median of that channel, until 256 boxes or no
    /// box has two colours; each box's colour is its pixel-weighted mean. Deterministic: the
    /// colours are sorted before anything else.
    fn median_cut(frames: &[Vec<u8>]) -> Self {
        let mut counts: std::collections::HashMap<[u8; 3], u64> = Default::default();
        for f in frames {
            for c in f.chunks_exact(3) {
                *counts.entry([c[0], c[1], c[2]]).or_default() += 1;
            }
        }
        let mut colours: Vec<([u8; 3], u64)> = counts.into_iter().collect();
        colours.sort_unstable();
        if colours.len() <= 256 {
            return Palette {
                map: colours.into_iter().map(|(c, _)| (c, c)).collect(),
            };
        }
        let mut boxes = vec![ColourBox::new(colours)];
        while boxes.len() < 256 {
            // The splittable box with the widest range, then the most pixels, then the first.
            let mut best: Option<usize> = None;
            for (i, b) in boxes.iter().enumerate() {
                if b.colours.len() < 2 {
                    continue;
                }
                let better = match best {
                    None => true,
                    Some(j) => (b.range, b.pixels) > (boxes[j].range, boxes[j].pixels),
                };
                if better {
                    best = Some(i);
                }
            }
            let Some(i) = best else {
                break;
            };
            let ColourBox {
                mut colours,
                channel,
                pixels,
                ..
            } = std::mem::replace(&mut boxes[i], ColourBox::new(Vec::new()));
            colours.sort_unstable_by_key(|&(c, _)| (c[channel], c));
            let mut acc = 0u64;
            let mut split = colours.len() - 1;
            for (k, &(_, n)) in colours.iter().enumerate() {
                acc += n;
                if 2 * acc >= pixels {
                    split = k + 1;
                    break;
                }
            }
            let upper = colours.split_off(split.clamp(1, colours.len() - 1));
            boxes[i] = ColourBox::new(colours);
            boxes.push(ColourBox::new(upper));
        }
        let mut map = Vec::new();
        for b in &boxes {
            let mut mean = [0u8; 3];
            for ch in 0..3 {
                let s: u64 = b.colours.iter().map(|(c, n)| u64::from(c[ch]) * n).sum();
                mean[ch] = ((s + b.pixels / 2) / b.pixels) as u8;
            }
            map.extend(b.colours.iter().map(|&(c, _)| (c, mean)));
        }
        map.sort_unstable();
        Palette { map }
    }

    /// The palette colour of a colour of the frames.
    fn map(&self, c: [u8; 3]) -> [u8; 3] {
        let i = self
            .map
            .binary_search_by_key(&c, |e| e.0)
            .expect("colour of the frames");
        self.map[i].1
    }
}

/// A box of the median cut: its colours with their pixel counts, the channel of widest range,
/// that range and the pixel count.
struct ColourBox {
    colours: Vec<([u8; 3], u64)>,
    channel: usize,
    range: u8,
    pixels: u64,
}

impl ColourBox {
    fn new(colours: Vec<([u8; 3], u64)>) -> Self {
        let (mut channel, mut range) = (0, 0);
        for ch in 0..3 {
            let lo = colours.iter().map(|c| c.0[ch]).min().unwrap_or(0);
            let hi = colours.iter().map(|c| c.0[ch]).max().unwrap_or(0);
            if hi - lo > range {
                (channel, range) = (ch, hi - lo);
            }
        }
        let pixels = colours.iter().map(|c| c.1).sum();
        ColourBox {
            colours,
            channel,
            range,
            pixels,
        }
    }
}
