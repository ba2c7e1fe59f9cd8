//! Output: PNG/EXR round trips, GIF/APNG frame counts and looping, the labelled grid, atomic
//! writes.

use std::io::Cursor;
use std::path::Path;

use image::codecs::gif::GifDecoder;
use image::codecs::png::PngDecoder;
use image::{AnimationDecoder, ImageFormat};
use mipfit_io::IoError;
use mipfit_render::image::{to_srgb8, Image};
use mipfit_report::output::{
    encode_apng, encode_exr_linear, encode_gif, encode_png_srgb8, side_by_side, write_animation,
    write_image, BACKGROUND, CAPTION_HEIGHT, GAP,
};

/// A deterministic test picture with many colours (more than a GIF palette holds).
fn picture(w: u32, h: u32, t: u32) -> Image {
    let mut img = Image::filled(w, h, [0.0; 3]);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            img.pixels[i] = [
                ((x + t) % w) as f32 / w as f32,
                y as f32 / h as f32,
                ((x * 7 + y * 13 + t * 3) % 31) as f32 / 30.0,
            ];
        }
    }
    img
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn png_round_trip_equals_to_srgb8() {
    let mut img = picture(37, 23, 0);
    img.pixels[0] = [-1.0, 2.0, 0.5]; // clamped
    let bytes = encode_png_srgb8(&img);
    let decoded = image::load_from_memory_with_format(&bytes, ImageFormat::Png)
        .unwrap()
        .into_rgb8();
    assert_eq!(decoded.dimensions(), (37, 23));
    assert_eq!(decoded.into_raw(), to_srgb8(&img));
    // The sRGB chunk is there (type code right after its length).
    assert!(bytes.windows(4).any(|w| w == b"sRGB"));
    assert_eq!(bytes, encode_png_srgb8(&img), "deterministic");
}

#[test]
fn exr_round_trip_is_exact() {
    let mut img = picture(19, 11, 2);
    img.pixels[3] = [-0.25, 1234.5, 1.0e-7];
    let bytes = encode_exr_linear(&img);
    let decoded = image::load_from_memory_with_format(&bytes, ImageFormat::OpenExr)
        .unwrap()
        .into_rgb32f();
    assert_eq!(decoded.dimensions(), (19, 11));
    let flat: Vec<f32> = img.pixels.iter().flatten().copied().collect();
    assert_eq!(decoded.into_raw(), flat);
    assert_eq!(bytes, encode_exr_linear(&img), "deterministic");
}

/// Several chunks (the `image` crate's encoder wrote 64×64 tiles in the order its threads
/// finished them, so two runs gave different bytes): the bytes must not depend on threads.
#[test]
fn exr_bytes_do_not_depend_on_threads() {
    let img = picture(300, 170, 1);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| encode_exr_linear(&img));
    for _ in 0..8 {
        let many = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap()
            .install(|| encode_exr_linear(&img));
        assert!(many == one, "EXR bytes changed between runs");
    }
}

#[test]
fn gif_has_every_frame_and_loops() {
    let frames: Vec<Image> = (0..5).map(|t| picture(40, 30, t)).collect();
    let bytes = encode_gif(&frames, 40);
    assert_eq!(bytes, encode_gif(&frames, 40), "deterministic");
    let dec = GifDecoder::new(Cursor::new(&bytes)).unwrap();
    assert!(matches!(
        dec.loop_count(),
        image::metadata::LoopCount::Infinite
    ));
    let decoded = dec.into_frames().collect_frames().unwrap();
    assert_eq!(decoded.len(), 5);
    for f in &decoded {
        assert_eq!(f.buffer().dimensions(), (40, 30));
        assert_eq!(f.delay().numer_denom_ms(), (40, 1));
    }
    // Quantized, but close. These frames fill the colour cube evenly (the worst case): 256 boxes
    // of about 40 steps a side err by about 10 steps on average.
    let want = to_srgb8(&frames[2]);
    let got: Vec<u8> = decoded[2]
        .buffer()
        .pixels()
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mean_err = want
        .iter()
        .zip(&got)
        .map(|(&a, &b)| (a as f64 - b as f64).abs())
        .sum::<f64>()
        / want.len() as f64;
    assert!(mean_err < 14.0, "{mean_err}");
}

#[test]
fn gif_with_few_colours_is_exact() {
    let frames = vec![
        Image::filled(4, 4, [1.0, 0.0, 0.0]),
        Image::filled(4, 4, [0.0, 0.0, 1.0]),
    ];
    let decoded = GifDecoder::new(Cursor::new(encode_gif(&frames, 100)))
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    assert_eq!(decoded[0].buffer().get_pixel(0, 0).0, [255, 0, 0, 255]);
    assert_eq!(decoded[1].buffer().get_pixel(3, 3).0, [0, 0, 255, 255]);
}

#[test]
fn apng_has_every_frame_exactly_and_loops() {
    let frames: Vec<Image> = (0..4).map(|t| picture(21, 13, t)).collect();
    let bytes = encode_apng(&frames, 50);
    assert_eq!(bytes, encode_apng(&frames, 50), "deterministic");
    let decoded = PngDecoder::new(Cursor::new(&bytes))
        .unwrap()
        .apng()
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    assert_eq!(decoded.len(), 4);
    for (f, src) in decoded.iter().zip(&frames) {
        let got: Vec<u8> = f
            .buffer()
            .pixels()
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        assert_eq!(got, to_srgb8(src));
        assert_eq!(f.delay().numer_denom_ms(), (50, 1));
    }
    let reader = png::Decoder::new(Cursor::new(&bytes)).read_info().unwrap();
    let actl = reader.info().animation_control.unwrap();
    assert_eq!((actl.num_frames, actl.num_plays), (4, 0));
    assert!(reader.info().srgb.is_some());
}

#[test]
fn side_by_side_layout_and_captions() {
    let a = Image::filled(50, 20, [0.2, 0.4, 0.6]);
    let b = Image::filled(50, 20, [0.9, 0.1, 0.1]);
    let c = Image::filled(50, 20, [0.0, 1.0, 0.0]);
    let grid = side_by_side(&[("ref", &a), ("fitted <x>", &b), ("linear", &c)], 2);
    assert_eq!(grid.width, 2 * 50 + 3 * GAP);
    assert_eq!(grid.height, 2 * (CAPTION_HEIGHT + 20) + 3 * GAP);
    // The first panel's pixels sit under its caption band.
    assert_eq!(grid.get(GAP, GAP + CAPTION_HEIGHT), a.pixels[0]);
    assert_eq!(grid.get(GAP + 49, GAP + CAPTION_HEIGHT + 19), a.pixels[0]);
    // The second panel, second column.
    assert_eq!(grid.get(2 * GAP + 50, GAP + CAPTION_HEIGHT), b.pixels[0]);
    // The third panel, second row.
    let y3 = 2 * GAP + CAPTION_HEIGHT + 20 + CAPTION_HEIGHT;
    assert_eq!(grid.get(GAP, y3), c.pixels[0]);
    // Every caption band has text in it.
    for (x0, y0) in [
        (GAP, GAP),
        (2 * GAP + 50, GAP),
        (GAP, 2 * GAP + CAPTION_HEIGHT + 20),
    ] {
        let lit = (y0..y0 + CAPTION_HEIGHT)
            .flat_map(|y| (x0..x0 + 50).map(move |x| (x, y)))
            .filter(|&(x, y)| grid.get(x, y) != BACKGROUND)
            .count();
        assert!(lit > 20, "caption at ({x0}, {y0}): {lit} lit pixels");
    }
    // The empty fourth cell stays background.
    assert_eq!(
        grid.get(2 * GAP + 50 + 10, 2 * GAP + CAPTION_HEIGHT + 20 + 30),
        BACKGROUND
    );
    // One column.
    let one = side_by_side(&[("a", &a), ("b", &b)], 1);
    assert_eq!(
        (one.width, one.height),
        (50 + 2 * GAP, 2 * (CAPTION_HEIGHT + 20) + 3 * GAP)
    );
    // More columns than panels: one row.
    let row = side_by_side(&[("a", &a), ("b", &b)], 8);
    assert_eq!(row.width, 2 * 50 + 3 * GAP);
}

/// Captions are drawn at one size: a short caption beside one too long for 2× is drawn at
/// 1× too (8 pixel rows), so that captions read alike side by side.
#[test]
fn side_by_side_captions_share_one_size() {
    let a = Image::filled(200, 20, [0.2, 0.4, 0.6]);
    let lit_rows = |grid: &Image| {
        (GAP..GAP + CAPTION_HEIGHT)
            .filter(|&y| (GAP..GAP + 200).any(|x| grid.get(x, y) != BACKGROUND))
            .count()
    };
    let alone = side_by_side(&[("ref", &a), ("vmf", &a)], 2);
    assert!(lit_rows(&alone) > 8, "short captions alone are drawn at 2×");
    let mixed = side_by_side(&[("ref", &a), ("a caption far too long for 2x", &a)], 2);
    let rows = lit_rows(&mixed);
    assert!(
        (1..=8).contains(&rows),
        "the short caption spans {rows} rows beside a long one"
    );
}

#[test]
#[should_panic(expected = "the first is")]
fn side_by_side_needs_equal_sizes() {
    side_by_side(
        &[
            ("a", &Image::filled(2, 2, [0.0; 3])),
            ("b", &Image::filled(3, 2, [0.0; 3])),
        ],
        2,
    );
}

#[test]
fn writes_are_atomic_and_respect_force() {
    let dir = tempfile::tempdir().unwrap();
    let img = picture(8, 8, 0);
    let png_path = dir.path().join("a.png");
    write_image(&png_path, &img, false).unwrap();
    assert_eq!(std::fs::read(&png_path).unwrap(), encode_png_srgb8(&img));
    let e = write_image(&png_path, &picture(8, 8, 1), false).unwrap_err();
    assert!(matches!(e, IoError::OutputExists { .. }), "{e}");
    assert_eq!(std::fs::read(&png_path).unwrap(), encode_png_srgb8(&img));
    write_image(&png_path, &picture(8, 8, 1), true).unwrap();
    assert_eq!(
        std::fs::read(&png_path).unwrap(),
        encode_png_srgb8(&picture(8, 8, 1))
    );
    let exr_path = dir.path().join("b.EXR");
    write_image(&exr_path, &img, false).unwrap();
    assert_eq!(std::fs::read(&exr_path).unwrap(), encode_exr_linear(&img));

    let frames = vec![img.clone(), picture(8, 8, 1)];
    write_animation(&dir.path().join("c.gif"), &frames, 40, false).unwrap();
    write_animation(&dir.path().join("d.apng"), &frames, 40, false).unwrap();
    write_animation(&dir.path().join("e.png"), &frames, 40, false).unwrap();
    let e = write_animation(&dir.path().join("c.gif"), &frames, 40, false).unwrap_err();
    assert!(matches!(e, IoError::OutputExists { .. }), "{e}");

    let e = write_image(&dir.path().join("f.jpg"), &img, false).unwrap_err();
    assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
    assert!(e.to_string().contains("f.jpg"), "{e}");
    let e = write_animation(&dir.path().join("g.mp4"), &frames, 40, false).unwrap_err();
    assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
    let e = write_animation(&dir.path().join("h.gif"), &[], 40, false).unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
    let e = write_image(
        &dir.path().join("i.png"),
        &Image::filled(0, 0, [0.0; 3]),
        false,
    )
    .unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
    let mismatched = vec![img.clone(), picture(9, 8, 0)];
    let e = write_animation(&dir.path().join("j.png"), &mismatched, 40, false).unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");

    // Only the files written, no temporary files.
    assert_eq!(
        entries(dir.path()),
        vec!["a.png", "b.EXR", "c.gif", "d.apng", "e.png"]
    );
}
