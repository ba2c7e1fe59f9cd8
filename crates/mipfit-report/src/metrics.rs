//! Image and sequence metrics: RMSE, PSNR, FLIP, shimmer and temporal change.
//!
//! Every metric compares what a display can show: linear radiance clamped to `[0, 1]` (RMSE,
//! PSNR, shimmer), or its 8-bit sRGB encoding ([`mipfit_render::image::to_srgb8`]; FLIP).
//!
//! Based on:
//! - FLIP: P. Andersson, J. Nilsson, T. Akenine-Möller, M. Oskarsson, K. Åström, M. D. Fairchild,
//!   "FLIP: A Difference Evaluator for Alternating Images", Proc. ACM Comput. Graph. Interact.
//!   Tech. 3(2), 2020 — the LDR variant, through NVlabs' implementation (the `nv-flip` crate).
//! - Shimmer: mipfit's own measure of temporal aliasing (defined at [`shimmer`]): the
//!   frame-to-frame change of a renderer that the reference sequence of the same camera path
//!   does not have. A MIP chain that aliases shows highlights that sparkle as the camera moves
//!   by a fraction of a pixel; a correct filter changes only as much as the reference does.
//!
//! Preconditions, for every function here: the images compared have the same size and at least
//! one pixel, and `pixels.len() == width · height`. They panic otherwise (a bug of the caller,
//! not bad data: renderers produce the sizes they were asked for).
//!
//! Limitations: FLIP's LDR mode sees only the 8-bit image, so differences below one sRGB step
//! are invisible to it (RMSE sees them); HDR-FLIP is not used.

use serde::{Serialize, Serializer};

use mipfit_render::image::{to_srgb8, Image};

/// FLIP's default observer: 67.02 pixels per degree of visual angle (a 0.7 m viewing distance
/// from a 24" 4K monitor, the value the FLIP paper and NVlabs' tool use).
pub const DEFAULT_PIXELS_PER_DEGREE: f32 = 67.02;

/// Root-mean-square error over all pixels and channels of the values clamped to `[0, 1]`:
/// `sqrt(1/(3·W·H) · Σ_pixels Σ_c (clamp(R_c) − clamp(T_c))²)`.
///
/// # Panics
/// If the sizes differ or the images have no pixels (see the module documentation).
pub fn rmse(reference: &Image, test: &Image) -> f64 {
    check_pair(reference, test);
    let mut sum = 0.0f64;
    for (r, t) in reference.pixels.iter().zip(&test.pixels) {
        for c in 0..3 {
            let d = clamp01(r[c]) - clamp01(t[c]);
            sum += d * d;
        }
    }
    (sum / (3 * reference.pixels.len()) as f64).sqrt()
}

/// Peak signal-to-noise ratio in dB for a peak of 1: `20 · log10(1 / rmse)`;
/// `f64::INFINITY` when the clamped images are equal (serialize with [`serialize_finite`]).
///
/// # Panics
/// As [`rmse`].
pub fn psnr(reference: &Image, test: &Image) -> f64 {
    psnr_from_rmse(rmse(reference, test))
}

/// `20 · log10(1 / rmse)`, `f64::INFINITY` for `rmse == 0`.
pub fn psnr_from_rmse(rmse: f64) -> f64 {
    if rmse == 0.0 {
        f64::INFINITY
    } else {
        -20.0 * rmse.log10()
    }
}

/// Mean LDR FLIP error in `[0, 1]` of the 8-bit sRGB images, at
/// [`DEFAULT_PIXELS_PER_DEGREE`]. 0 for identical 8-bit images.
///
/// See also [`flip_map`] for the per-pixel error map.
///
/// # Panics
/// As [`rmse`].
pub fn flip(reference: &Image, test: &Image) -> f64 {
    mean_f32(&flip_errors(reference, test, DEFAULT_PIXELS_PER_DEGREE))
}

/// The mean LDR FLIP error (as [`flip`]) and the error map coloured with FLIP's magma colour
/// map, as 8-bit sRGB RGB bytes, row-major, row 0 at the top (`3 · W · H` bytes; what a test
/// harness writes as `-difference.png`).
///
/// # Panics
/// As [`rmse`].
pub fn flip_map(reference: &Image, test: &Image) -> (f64, Vec<u8>) {
    let (w, h) = (reference.width, reference.height);
    let errors = flip_errors(reference, test, DEFAULT_PIXELS_PER_DEGREE);
    let mean = mean_f32(&errors);
    let map = nv_flip::FlipImageFloat::with_data(w, h, &errors);
    let coloured = map.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    (mean, coloured)
}

/// Per-pixel LDR FLIP errors in `[0, 1]`, row-major.
fn flip_errors(reference: &Image, test: &Image, pixels_per_degree: f32) -> Vec<f32> {
    check_pair(reference, test);
    let (w, h) = (reference.width, reference.height);
    let r = nv_flip::FlipImageRgb8::with_data(w, h, &to_srgb8(reference));
    let t = nv_flip::FlipImageRgb8::with_data(w, h, &to_srgb8(test));
    nv_flip::flip(r, t, pixels_per_degree).to_vec()
}

/// Mean in f64 (the pool of `nv-flip` works in f32 and through a histogram; the plain mean is
/// exact and independent of the bucket count).
fn mean_f32(v: &[f32]) -> f64 {
    v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64
}

/// Shimmer of a frame sequence against the reference sequence of the same camera path: the
/// mean absolute frame-to-frame change that the reference does not have,
///
/// `S = 1/((T−1)·W·H·3) · Σ_{t=0}^{T−2} Σ_pixels Σ_c |(I_{t+1} − I_t) − (R_{t+1} − R_t)|`,
///
/// with every value clamped to `[0, 1]` (linear) first; `I_t` are `frames`, `R_t` `reference`,
/// `T` the number of frames. A constant error (bias) does not shimmer; a renderer that flickers
/// by `±a` around a static reference has `S = 2a` (each step changes by `2a`). The camera path
/// is meant to be a sub-pixel pan, so that the reference itself changes little and smoothly.
///
/// See also [`temporal_change`], the same sum without the reference.
///
/// # Panics
/// If `frames` and `reference` differ in length, hold fewer than two frames, or any two images
/// differ in size (see the module documentation).
pub fn shimmer(frames: &[Image], reference: &[Image]) -> f64 {
    assert_eq!(
        frames.len(),
        reference.len(),
        "shimmer: {} frames but {} reference frames",
        frames.len(),
        reference.len()
    );
    check_sequence(frames);
    check_pair(&frames[0], &reference[0]);
    check_sequence(reference);
    let mut sum = 0.0f64;
    for t in 0..frames.len() - 1 {
        let (i0, i1) = (&frames[t].pixels, &frames[t + 1].pixels);
        let (r0, r1) = (&reference[t].pixels, &reference[t + 1].pixels);
        for p in 0..i0.len() {
            for c in 0..3 {
                let di = clamp01(i1[p][c]) - clamp01(i0[p][c]);
                let dr = clamp01(r1[p][c]) - clamp01(r0[p][c]);
                sum += (di - dr).abs();
            }
        }
    }
    sum / ((frames.len() - 1) * frames[0].pixels.len() * 3) as f64
}

/// Mean absolute frame-to-frame change of a sequence, values clamped to `[0, 1]`:
/// `1/((T−1)·W·H·3) · Σ_t Σ_pixels Σ_c |I_{t+1} − I_t|`.
///
/// Of the reference sequence, it says how much [`shimmer`] the camera path itself allows.
///
/// # Panics
/// If `frames` holds fewer than two frames or two frames differ in size.
pub fn temporal_change(frames: &[Image]) -> f64 {
    check_sequence(frames);
    let mut sum = 0.0f64;
    for t in 0..frames.len() - 1 {
        for (a, b) in frames[t].pixels.iter().zip(&frames[t + 1].pixels) {
            for c in 0..3 {
                sum += (clamp01(b[c]) - clamp01(a[c])).abs();
            }
        }
    }
    sum / ((frames.len() - 1) * frames[0].pixels.len() * 3) as f64
}

/// The image metrics of one test image against a reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ImageMetrics {
    /// [`rmse`] of the clamped linear values.
    pub rmse: f64,
    /// [`psnr`] in dB; infinite for equal images, serialized as `null`.
    #[serde(serialize_with = "serialize_finite")]
    pub psnr: f64,
    /// Mean LDR [`flip`].
    pub flip: f64,
}

/// [`rmse`], [`psnr`] and [`flip`] of `test` against `reference`.
///
/// # Panics
/// As [`rmse`].
pub fn compare_images(reference: &Image, test: &Image) -> ImageMetrics {
    let rmse = rmse(reference, test);
    ImageMetrics {
        rmse,
        psnr: psnr_from_rmse(rmse),
        flip: flip(reference, test),
    }
}

/// `Some(v)` for a finite `v`, `None` for infinities and NaN: JSON has no infinity, so JSON
/// writers put `null` there.
pub fn finite_or_none(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Serializes a finite `f64` as a number and a non-finite one (an infinite [`psnr`]) as
/// `None` (`null` in JSON). Use as `#[serde(serialize_with = "mipfit_report::metrics::serialize_finite")]`.
///
/// # Errors
/// Those of the serializer.
pub fn serialize_finite<S: Serializer>(v: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    finite_or_none(*v).serialize(serializer)
}

fn clamp01(v: f32) -> f64 {
    f64::from(v.clamp(0.0, 1.0))
}

fn check_image(img: &Image) {
    assert_eq!(
        img.pixels.len(),
        img.width as usize * img.height as usize,
        "image of {}×{} holds {} pixels",
        img.width,
        img.height,
        img.pixels.len()
    );
    assert!(!img.pixels.is_empty(), "metrics of an empty image");
}

fn check_pair(a: &Image, b: &Image) {
    check_image(a);
    check_image(b);
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "image sizes differ: {}×{} and {}×{}",
        a.width,
        a.height,
        b.width,
        b.height
    );
}

fn check_sequence(frames: &[Image]) {
    assert!(
        frames.len() >= 2,
        "a sequence metric needs at least two frames, got {}",
        frames.len()
    );
    for f in &frames[1..] {
        check_pair(&frames[0], f);
    }
}
