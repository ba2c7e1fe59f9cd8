//! Metrics: RMSE/PSNR by hand, FLIP sanity, shimmer and temporal change on sequences whose
//! values are computed by hand.

use mipfit_render::image::{from_srgb8, to_srgb8, Image};
use mipfit_report::metrics::{
    compare_images, finite_or_none, flip, flip_map, psnr, rmse, shimmer, temporal_change,
    ImageMetrics,
};

/// A `w × h` horizontal ramp plus `offset` (a sub-pixel pan moves it).
fn ramp(w: u32, h: u32, offset: f32) -> Image {
    let mut img = Image::filled(w, h, [0.0; 3]);
    for y in 0..h {
        for x in 0..w {
            let v = (x as f32 + offset) / w as f32;
            img.pixels[(y * w + x) as usize] = [v, 0.5 * v, 1.0 - v];
        }
    }
    img
}

#[test]
fn rmse_and_psnr_by_hand() {
    let a = Image::filled(4, 2, [0.5, 0.5, 0.5]);
    let b = Image::filled(4, 2, [0.75, 0.5, 0.25]);
    // Per pixel: (0.25² + 0 + 0.25²) / 3 = 0.125 / 3.
    let expected = (0.125f64 / 3.0).sqrt();
    assert!((rmse(&a, &b) - expected).abs() < 1e-12);
    assert!((psnr(&a, &b) - 20.0 * (1.0 / expected).log10()).abs() < 1e-9);
    assert_eq!(rmse(&a, &a), 0.0);
    assert_eq!(psnr(&a, &a), f64::INFINITY);
}

#[test]
fn rmse_clamps_to_what_the_display_shows() {
    let a = Image::filled(2, 2, [1.0, 0.0, 0.5]);
    let b = Image::filled(2, 2, [7.0, -3.0, 0.5]);
    assert_eq!(rmse(&a, &b), 0.0);
    let c = Image::filled(2, 2, [2.0, 0.0, 0.5]);
    let d = Image::filled(2, 2, [0.0, 0.0, 0.5]);
    // Only the first channel differs, by 1 after clamping: sqrt(1/3).
    assert!((rmse(&c, &d) - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
}

#[test]
#[should_panic(expected = "image sizes differ")]
fn size_mismatch_panics() {
    rmse(
        &Image::filled(2, 2, [0.0; 3]),
        &Image::filled(2, 3, [0.0; 3]),
    );
}

#[test]
fn flip_is_zero_for_equal_and_positive_for_different() {
    let a = ramp(32, 24, 0.0);
    assert_eq!(flip(&a, &a), 0.0);
    let mut b = a.clone();
    for p in b.pixels.iter_mut().skip(100).take(200) {
        *p = [1.0, 1.0, 1.0];
    }
    let f = flip(&a, &b);
    assert!(f > 0.01 && f <= 1.0, "{f}");
    let (mean, map) = flip_map(&a, &b);
    assert_eq!(mean, f);
    assert_eq!(map.len(), 32 * 24 * 3);
    // Equal images: every pixel has the magma colour of zero error (near black).
    let (zero, map0) = flip_map(&a, &a);
    assert_eq!(zero, 0.0);
    assert!(map0.chunks_exact(3).all(|c| c == &map0[..3]));
    assert!(map0[..3].iter().all(|&v| v < 16), "{:?}", &map0[..3]);
    // A single pixel works too.
    let one = Image::filled(1, 1, [0.5; 3]);
    assert_eq!(flip(&one, &one), 0.0);
    assert!(flip(&one, &Image::filled(1, 1, [0.0; 3])) > 0.0);
    // Differences below one 8-bit step are invisible to LDR FLIP.
    let c = from_srgb8(32, 24, &to_srgb8(&a));
    assert_eq!(flip(&a, &c), 0.0);
}

#[test]
fn compare_images_and_json() {
    let a = ramp(16, 16, 0.0);
    let m = compare_images(&a, &a);
    assert_eq!(
        m,
        ImageMetrics {
            rmse: 0.0,
            psnr: f64::INFINITY,
            flip: 0.0
        }
    );
    let json = serde_json::to_string(&m).unwrap();
    assert_eq!(json, r#"{"rmse":0.0,"psnr":null,"flip":0.0}"#);
    let b = ramp(16, 16, 0.5);
    let m = compare_images(&a, &b);
    assert_eq!(m.rmse, rmse(&a, &b));
    assert_eq!(m.psnr, psnr(&a, &b));
    assert!(m.psnr.is_finite() && m.flip > 0.0);
    assert!(serde_json::to_string(&m).unwrap().contains("\"psnr\":"));
    assert_eq!(finite_or_none(1.5), Some(1.5));
    assert_eq!(finite_or_none(f64::INFINITY), None);
    assert_eq!(finite_or_none(f64::NAN), None);
}

#[test]
fn static_sequence_has_no_shimmer() {
    let f = vec![ramp(8, 4, 0.0); 5];
    assert_eq!(temporal_change(&f), 0.0);
    assert_eq!(shimmer(&f, &f), 0.0);
}

#[test]
fn flicker_shimmers_by_twice_its_amplitude() {
    // Reference static at 0.5; the renderer alternates 0.5 ± 0.25: every step changes by 0.5.
    let a = 0.25f32;
    let reference = vec![Image::filled(3, 2, [0.5; 3]); 4];
    let frames: Vec<Image> = (0..4)
        .map(|t| {
            let s = if t % 2 == 0 { a } else { -a };
            Image::filled(3, 2, [0.5 + s; 3])
        })
        .collect();
    assert_eq!(shimmer(&frames, &reference), 2.0 * a as f64);
    assert_eq!(temporal_change(&frames), 2.0 * a as f64);
    assert_eq!(temporal_change(&reference), 0.0);
}

#[test]
fn following_the_reference_does_not_shimmer_even_with_a_bias() {
    // The reference pans; a renderer that pans the same way with a constant bias changes exactly
    // as the reference does.
    let reference: Vec<Image> = (0..4).map(|t| ramp(16, 2, 0.25 * t as f32)).collect();
    let biased: Vec<Image> = reference
        .iter()
        .map(|r| Image {
            pixels: r.pixels.iter().map(|p| p.map(|v| v * 0.5)).collect(),
            ..r.clone()
        })
        .collect();
    assert!(temporal_change(&reference) > 0.0);
    assert_eq!(shimmer(&reference, &reference), 0.0);
    // Halved values change by half as much: shimmer = half the reference's temporal change.
    let s = shimmer(&biased, &reference);
    assert!((s - 0.5 * temporal_change(&reference)).abs() < 1e-7, "{s}");
    // A static renderer misses all the motion: its shimmer is the reference's change.
    let frozen = vec![reference[0].clone(); 4];
    assert!((shimmer(&frozen, &reference) - temporal_change(&reference)).abs() < 1e-12);
}

#[test]
fn shimmer_by_hand_with_clamping() {
    // One pixel, two frames. Renderer: [0.2, 1.5, 0.0] → [0.6, 2.0, 0.1] (clamped: 1 → 1).
    // Reference: [0.2, 0.5, 0.0] → [0.4, 0.5, 0.0].
    // |(0.4) − (0.2)| + |0 − 0| + |0.1 − 0| = 0.3, over 3 channels: 0.1.
    let frames = [
        Image::filled(1, 1, [0.2, 1.5, 0.0]),
        Image::filled(1, 1, [0.6, 2.0, 0.1]),
    ];
    let reference = [
        Image::filled(1, 1, [0.2, 0.5, 0.0]),
        Image::filled(1, 1, [0.4, 0.5, 0.0]),
    ];
    assert!((shimmer(&frames, &reference) - 0.1).abs() < 1e-7);
    // |0.4| + 0 + |0.1| over 3.
    assert!((temporal_change(&frames) - 0.5 / 3.0).abs() < 1e-7);
}

#[test]
#[should_panic(expected = "at least two frames")]
fn one_frame_is_no_sequence() {
    temporal_change(&[Image::filled(1, 1, [0.0; 3])]);
}
