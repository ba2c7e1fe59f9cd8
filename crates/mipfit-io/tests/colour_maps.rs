//! Colour maps (glTF base colour): sRGB-decoded integer files, linear float files, grey
//! images, and bad values naming the file.

use image::{ImageBuffer, Luma, Rgb, Rgba};
use mipfit_io::{read_colour_map, srgb_to_linear, IoError};

/// The sRGB curve at its published points: 0 and 1 fixed, the linear toe, mid-grey.
#[test]
fn srgb_curve() {
    assert_eq!(srgb_to_linear(0.0), 0.0);
    assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-12);
    assert!((srgb_to_linear(0.04) - 0.04 / 12.92).abs() < 1e-12);
    // 188/255 ≈ 0.7373 encodes about half the light; 0.5 encodes 0.214.
    assert!((srgb_to_linear(188.0 / 255.0) - 0.5029).abs() < 1e-4);
    assert!((srgb_to_linear(0.5) - 0.21404).abs() < 1e-5);
    // Continuous at the joint.
    let (a, b) = (srgb_to_linear(0.040_45), srgb_to_linear(0.040_450_001));
    assert!((a - b).abs() < 1e-8, "{a} {b}");
}

#[test]
fn integer_files_are_srgb_decoded_and_grey_is_replicated() {
    let dir = tempfile::tempdir().unwrap();
    let rgba = dir.path().join("c.png");
    ImageBuffer::from_fn(2, 1, |x, _| {
        if x == 0 {
            Rgba([255u8, 188, 0, 7])
        } else {
            Rgba([128, 64, 32, 255])
        }
    })
    .save(&rgba)
    .unwrap();
    let c = read_colour_map(&rgba).unwrap();
    assert_eq!((c.width, c.height), (2, 1));
    for (got, codes) in c.rgb.iter().zip([[255u8, 188, 0], [128, 64, 32]]) {
        for (g, code) in got.iter().zip(codes) {
            let want = srgb_to_linear(code as f64 / 255.0) as f32;
            assert_eq!(*g, want, "{got:?}");
        }
    }
    let grey = dir.path().join("g16.png");
    ImageBuffer::from_pixel(1, 1, Luma([40000u16]))
        .save(&grey)
        .unwrap();
    let g = read_colour_map(&grey).unwrap();
    let want = srgb_to_linear(40000.0 / 65535.0) as f32;
    assert_eq!(g.rgb, vec![[want; 3]]);
}

#[test]
fn float_files_are_linear_and_bad_values_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let exr = dir.path().join("c.exr");
    ImageBuffer::<Rgb<f32>, _>::from_pixel(1, 2, Rgb([0.25, 0.5, 2.0]))
        .save(&exr)
        .unwrap();
    let c = read_colour_map(&exr).unwrap();
    assert_eq!(c.rgb, vec![[0.25, 0.5, 2.0]; 2]);
    let bad = dir.path().join("neg.exr");
    ImageBuffer::<Rgb<f32>, _>::from_pixel(1, 1, Rgb([0.25, -0.5, 0.0]))
        .save(&bad)
        .unwrap();
    let e = read_colour_map(&bad).unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
    let s = e.to_string();
    assert!(
        s.starts_with(&bad.display().to_string()) && !s.contains('\n'),
        "{s}"
    );
    let missing = dir.path().join("none.png");
    assert!(read_colour_map(&missing)
        .unwrap_err()
        .to_string()
        .contains("none.png"));
}
