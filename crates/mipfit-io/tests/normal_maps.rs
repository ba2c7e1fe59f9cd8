//! Normal-map decoding: 8/16-bit PNG, TGA, JPEG, OpenEXR; Y up and down; two-channel
//! reconstruction; the sRGB warning; invalid normals.

use std::path::Path;

use image::{ImageBuffer, Luma, LumaA, Rgb, Rgba};
use mipfit_io::{read_normal_map, ErrorKind, IoError, NormalReadOptions, NormalY};

const UP: NormalReadOptions = NormalReadOptions {
    y: NormalY::Up,
    fix_invalid: false,
    ..NormalReadOptions::DEFAULT
};
const DOWN: NormalReadOptions = NormalReadOptions {
    y: NormalY::Down,
    fix_invalid: false,
    ..NormalReadOptions::DEFAULT
};

fn unit(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

fn assert_close(got: [f32; 3], want: [f64; 3], tol: f64, what: &str) {
    for c in 0..3 {
        assert!(
            (got[c] as f64 - want[c]).abs() <= tol,
            "{what}: got {got:?}, want {want:?} (tolerance {tol})"
        );
    }
    let len = got.iter().map(|&x| x as f64 * x as f64).sum::<f64>().sqrt();
    assert!((len - 1.0).abs() < 1e-6, "{what}: not unit ({len})");
}

/// Test normals: a few directions, in +Y-up tangent space.
fn directions() -> Vec<[f64; 3]> {
    vec![
        [0.0, 0.0, 1.0],
        unit([0.5, 0.0, 0.8]),
        unit([0.0, 0.5, 0.8]),
        unit([-0.3, -0.6, 0.7]),
        unit([0.7, 0.7, 0.1]),
        unit([-0.9, 0.2, 0.3]),
    ]
}

fn encode8(n: f64) -> u8 {
    ((n * 0.5 + 0.5) * 255.0).round() as u8
}

fn encode16(n: f64) -> u16 {
    ((n * 0.5 + 0.5) * 65535.0).round() as u16
}

/// Writes the directions as a 3×2 RGB 8-bit image (row-major), with green flipped for DirectX.
fn write_rgb8(path: &Path, flip_y: bool) {
    let d = directions();
    let img = ImageBuffer::from_fn(3, 2, |x, y| {
        let n = d[(y * 3 + x) as usize];
        let g = if flip_y { -n[1] } else { n[1] };
        Rgb([encode8(n[0]), encode8(g), encode8(n[2])])
    });
    img.save(path).unwrap();
}

#[test]
fn png8_y_up_and_down() {
    let dir = tempfile::tempdir().unwrap();
    let gl = dir.path().join("gl.png");
    let dx = dir.path().join("dx.png");
    write_rgb8(&gl, false);
    write_rgb8(&dx, true);
    for (path, opts) in [(&gl, UP), (&dx, DOWN)] {
        let dn = read_normal_map(path, &opts).unwrap();
        assert_eq!((dn.width, dn.height), (3, 2));
        assert!(dn.warnings.is_empty(), "{:?}", dn.warnings);
        assert_eq!(dn.fixed_invalid, 0);
        for (t, want) in directions().into_iter().enumerate() {
            assert_close(
                dn.normals[t],
                want,
                1.0 / 255.0,
                &format!("{} texel {t}", path.display()),
            );
        }
    }
    // Reading a DirectX map as OpenGL mirrors y.
    let wrong = read_normal_map(&dx, &UP).unwrap();
    assert!(wrong.normals[2][1] < -0.4);
}

#[test]
fn png16_and_rgba_alpha_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("n16.png");
    let d = directions();
    let img: ImageBuffer<Rgba<u16>, Vec<u16>> = ImageBuffer::from_fn(2, 3, |x, y| {
        let n = d[(y * 2 + x) as usize];
        Rgba([
            encode16(n[0]),
            encode16(n[1]),
            encode16(n[2]),
            (x * 1000) as u16,
        ])
    });
    img.save(&path).unwrap();
    let dn = read_normal_map(&path, &UP).unwrap();
    assert_eq!((dn.width, dn.height), (2, 3));
    for (t, want) in d.iter().enumerate() {
        assert_close(dn.normals[t], *want, 1.0 / 20000.0, &format!("texel {t}"));
    }
    let dn = read_normal_map(&path, &DOWN).unwrap();
    for (t, want) in d.iter().enumerate() {
        assert_close(
            dn.normals[t],
            [want[0], -want[1], want[2]],
            1.0 / 20000.0,
            &format!("texel {t}"),
        );
    }
}

/// glTF's `normalTexture.scale`: x and y scaled, then renormalized (`normalize(n · (s, s, 1))`,
/// glTF 2.0 §3.9.3), after the DirectX flip; scale 1 is the file as stored, bit for bit; the
/// grey rule judges the file's own vector, so scale 0 flattens rather than refuses.
#[test]
fn normal_scale_is_folded_in_as_gltf_defines_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("n16.png");
    let d = directions();
    let img: ImageBuffer<Rgb<u16>, Vec<u16>> = ImageBuffer::from_fn(2, 3, |x, y| {
        let n = d[(y * 2 + x) as usize];
        Rgb([encode16(n[0]), encode16(n[1]), encode16(n[2])])
    });
    img.save(&path).unwrap();
    let plain = read_normal_map(&path, &UP).unwrap();
    let one = read_normal_map(&path, &NormalReadOptions { scale: 1.0, ..UP }).unwrap();
    assert_eq!(plain, one);
    for (s, opts) in [(0.5, UP), (2.0, UP), (0.5, DOWN), (-1.0, UP)] {
        let dn = read_normal_map(&path, &NormalReadOptions { scale: s, ..opts }).unwrap();
        let flip = if opts.y == NormalY::Down { -1.0 } else { 1.0 };
        for (t, n) in d.iter().enumerate() {
            let s64 = s as f64;
            let want = unit([n[0] * s64, n[1] * flip * s64, n[2]]);
            assert_close(
                dn.normals[t],
                want,
                1.0 / 10000.0,
                &format!("scale {s}, texel {t}"),
            );
        }
    }
    let flat = read_normal_map(&path, &NormalReadOptions { scale: 0.0, ..UP }).unwrap();
    assert_eq!(flat.fixed_invalid, 0);
    for (t, n) in flat.normals.iter().enumerate() {
        assert_close(*n, [0.0, 0.0, 1.0], 1e-6, &format!("scale 0, texel {t}"));
    }
}

#[test]
fn tga_and_content_sniffing() {
    let dir = tempfile::tempdir().unwrap();
    let tga = dir.path().join("n.tga");
    write_rgb8(&tga, false);
    let dn = read_normal_map(&tga, &UP).unwrap();
    assert_close(dn.normals[3], directions()[3], 1.0 / 255.0, "tga");
    // A PNG with a .tga name: decoded by content.
    let png = dir.path().join("p.png");
    write_rgb8(&png, false);
    let disguised = dir.path().join("disguised.tga");
    std::fs::copy(&png, &disguised).unwrap();
    let dn = read_normal_map(&disguised, &UP).unwrap();
    assert_close(dn.normals[4], directions()[4], 1.0 / 255.0, "sniffed");
}

#[test]
fn jpeg_flat_colour() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("n.jpg");
    let n = unit([0.3, -0.2, 0.9]);
    let img = ImageBuffer::from_pixel(16, 16, Rgb([encode8(n[0]), encode8(n[1]), encode8(n[2])]));
    img.save(&path).unwrap();
    let dn = read_normal_map(&path, &UP).unwrap();
    assert_eq!(dn.normals.len(), 256);
    assert_close(dn.normals[100], n, 4.0 / 255.0, "jpeg");
}

#[test]
fn two_channel_reconstructs_z() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("la.png");
    let d = directions();
    let img = ImageBuffer::from_fn(3, 2, |x, y| {
        let n = d[(y * 3 + x) as usize];
        LumaA([encode8(n[0]), encode8(n[1])])
    });
    img.save(&path).unwrap();
    let dn = read_normal_map(&path, &UP).unwrap();
    for (t, want) in d.iter().enumerate() {
        // z = sqrt(1 − x² − y²) amplifies quantization where z is small (texel 4: z = 0.1).
        let tol = if want[2] < 0.2 { 0.05 } else { 2.0 / 255.0 };
        assert_close(dn.normals[t], *want, tol, &format!("texel {t}"));
    }
    let dn = read_normal_map(&path, &DOWN).unwrap();
    assert_close(
        dn.normals[2],
        [d[2][0], -d[2][1], d[2][2]],
        2.0 / 255.0,
        "la down",
    );
}

#[test]
fn grey_is_unsupported() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grey.png");
    ImageBuffer::from_pixel(2, 2, Luma([128u8]))
        .save(&path)
        .unwrap();
    let e = read_normal_map(&path, &UP).unwrap_err();
    assert!(matches!(e, IoError::Unsupported { .. }), "{e}");
    assert!(e.to_string().contains("single-channel"), "{e}");
}

#[test]
fn srgb_and_gamma_chunks_warn_once() {
    let dir = tempfile::tempdir().unwrap();
    let write =
        |name: &str, setup: &dyn Fn(&mut png::Encoder<'_, std::io::BufWriter<std::fs::File>>)| {
            let path = dir.path().join(name);
            let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
            let mut enc = png::Encoder::new(file, 2, 1);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            setup(&mut enc);
            let mut w = enc.write_header().unwrap();
            w.write_image_data(&[128, 128, 255, 255, 128, 128]).unwrap();
            w.finish().unwrap();
            path
        };
    let srgb = write("srgb.png", &|e| {
        e.set_source_srgb(png::SrgbRenderingIntent::Perceptual)
    });
    let gamma = write("gamma.png", &|e| {
        e.set_source_gamma(png::ScaledFloat::new(1.0 / 2.2))
    });
    let linear = write("linear.png", &|e| {
        e.set_source_gamma(png::ScaledFloat::from_scaled(100_000))
    });
    let plain = write("plain.png", &|_| {});
    for path in [&srgb, &gamma] {
        let dn = read_normal_map(path, &UP).unwrap();
        assert_eq!(dn.warnings.len(), 1, "{:?}", dn.warnings);
        let w = &dn.warnings[0];
        assert!(w.starts_with(&path.display().to_string()), "{w}");
        assert!(
            w.ends_with("file declares sRGB/gamma; decoded as linear data"),
            "{w}"
        );
        // Decoded linearly all the same.
        assert_close(
            dn.normals[1],
            unit([1.0, 2.0 * 128.0 / 255.0 - 1.0, 2.0 * 128.0 / 255.0 - 1.0]),
            1e-6,
            "linear",
        );
    }
    for path in [&linear, &plain] {
        assert!(
            read_normal_map(path, &UP).unwrap().warnings.is_empty(),
            "{}",
            path.display()
        );
    }
}

fn write_exr(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) {
    let img: ImageBuffer<Rgb<f32>, Vec<f32>> = ImageBuffer::from_fn(w, h, |x, y| Rgb(f(x, y)));
    image::DynamicImage::ImageRgb32F(img).save(path).unwrap();
}

#[test]
fn exr_unsigned_and_signed() {
    let dir = tempfile::tempdir().unwrap();
    let d = directions();
    // [0, 1]-encoded: N = 2v − 1.
    let enc = dir.path().join("encoded.exr");
    write_exr(&enc, 3, 2, |x, y| {
        d[(y * 3 + x) as usize].map(|c| (c * 0.5 + 0.5) as f32)
    });
    let dn = read_normal_map(&enc, &UP).unwrap();
    for (t, want) in d.iter().enumerate() {
        assert_close(dn.normals[t], *want, 1e-6, &format!("encoded texel {t}"));
    }
    // Signed (some value negative): N = v, and still renormalized.
    let signed = dir.path().join("signed.exr");
    write_exr(&signed, 3, 2, |x, y| {
        d[(y * 3 + x) as usize].map(|c| (2.0 * c) as f32)
    });
    let dn = read_normal_map(&signed, &DOWN).unwrap();
    for (t, want) in d.iter().enumerate() {
        assert_close(
            dn.normals[t],
            [want[0], -want[1], want[2]],
            1e-6,
            &format!("signed texel {t}"),
        );
    }
}

#[test]
fn invalid_normals_error_or_fix() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("holes.exr");
    // Signed file (has negatives) with zero vectors at (1, 0) and (0, 2) and a NaN at (2, 2).
    write_exr(&path, 3, 3, |x, y| match (x, y) {
        (1, 0) | (0, 2) => [0.0, 0.0, 0.0],
        (2, 2) => [f32::NAN, 0.0, 1.0],
        _ => [-0.1, 0.2, 1.0],
    });
    let e = read_normal_map(&path, &UP).unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
    assert_eq!(e.kind(), ErrorKind::InvalidInput);
    assert_eq!(
        e.to_string(),
        format!(
            "{}: 3 invalid normals (zero length or not finite), first at texel (1, 0)",
            path.display()
        )
    );
    let dn = read_normal_map(
        &path,
        &NormalReadOptions {
            y: NormalY::Up,
            fix_invalid: true,
            ..NormalReadOptions::DEFAULT
        },
    )
    .unwrap();
    assert_eq!(dn.fixed_invalid, 3);
    assert_eq!(dn.normals[1], [0.0, 0.0, 1.0]);
    assert_eq!(dn.normals[6], [0.0, 0.0, 1.0]);
    assert_eq!(dn.normals[8], [0.0, 0.0, 1.0]);
    assert_close(dn.normals[0], unit([-0.1, 0.2, 1.0]), 1e-6, "valid texel");

    // An unsigned float file whose values are all 0.5 decodes to zero vectors.
    let half = dir.path().join("half.exr");
    write_exr(&half, 2, 1, |_, _| [0.5, 0.5, 0.5]);
    let e = read_normal_map(&half, &UP).unwrap_err();
    assert!(e.to_string().contains("2 invalid normals"), "{e}");
}

#[test]
fn exr_half_float() {
    use half::f16;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("half.exr");
    let d = directions();
    exr::prelude::write_rgb_file(&path, 3, 2, |x, y| {
        let n = d[y * 3 + x];
        let e = |c: f64| f16::from_f64(c * 0.5 + 0.5);
        (e(n[0]), e(n[1]), e(n[2]))
    })
    .unwrap();
    let dn = read_normal_map(&path, &UP).unwrap();
    for (t, want) in d.iter().enumerate() {
        assert_close(dn.normals[t], *want, 2e-3, &format!("half texel {t}"));
    }
}

// ---- grey fed as a normal map --------------------------------------------------------------

const FIX: NormalReadOptions = NormalReadOptions {
    y: NormalY::Up,
    fix_invalid: true,
    ..NormalReadOptions::DEFAULT
};

/// True for a "is this a normal map?" warning.
fn doubts_normal_map(dn: &mipfit_io::DecodedNormals) -> bool {
    dn.warnings
        .iter()
        .any(|w| w.ends_with("is this a normal map?"))
}

#[test]
fn mid_grey_is_refused_or_fixed_8_and_16_bit() {
    let dir = tempfile::tempdir().unwrap();
    let grey8 = dir.path().join("grey8.png");
    ImageBuffer::from_pixel(4, 3, Rgb([128u8, 128, 128]))
        .save(&grey8)
        .unwrap();
    let grey16 = dir.path().join("grey16.png");
    ImageBuffer::from_pixel(4, 3, Rgb([32768u16, 32768, 32768]))
        .save(&grey16)
        .unwrap();
    for (path, len) in [(&grey8, 0.0068), (&grey16, 2.6e-5)] {
        let e = read_normal_map(path, &UP).unwrap_err();
        assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
        assert_eq!(
            e.to_string(),
            format!(
                "{}: 12 invalid normals (encoded length below 0.1, e.g. grey, or not finite), \
                 first at texel (0, 0)",
                path.display()
            )
        );
        let dn = read_normal_map(path, &FIX).unwrap();
        assert_eq!(dn.fixed_invalid, 12);
        assert!(dn.normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
        let stats = dn.encoded_length.unwrap();
        assert!((stats.mean - len).abs() < 0.1 * len, "{stats:?}");
        assert!(doubts_normal_map(&dn), "{:?}", dn.warnings);
        assert_eq!(dn.warnings.len(), 1, "warned once: {:?}", dn.warnings);
    }
    // A grey region inside a real normal map: refused at its first texel.
    let patch = dir.path().join("patch.png");
    ImageBuffer::from_fn(4, 3, |x, y| {
        if (x, y) == (2, 1) {
            Rgb([127u8, 128, 128])
        } else {
            Rgb([128u8, 128, 255])
        }
    })
    .save(&patch)
    .unwrap();
    let e = read_normal_map(&patch, &UP).unwrap_err();
    assert!(e.to_string().contains("1 invalid normals"), "{e}");
    assert!(e.to_string().ends_with("first at texel (2, 1)"), "{e}");
    let dn = read_normal_map(&patch, &FIX).unwrap();
    assert_eq!(dn.fixed_invalid, 1);
    assert!(!doubts_normal_map(&dn), "{:?}", dn.warnings);
}

#[test]
fn height_map_like_images_are_doubted() {
    let dir = tempfile::tempdir().unwrap();
    // A dark height field (R = G = B = h in [0.2, 0.45]): every texel has a direction (encoded
    // length √3·|2h − 1| ≥ 0.17), but the mean length is far from 1.
    let dark = dir.path().join("height.png");
    ImageBuffer::from_fn(16, 16, |x, y| {
        let h = 0.2 + 0.25 * ((x as f32 * 0.7).sin() * (y as f32 * 0.4).cos() * 0.5 + 0.5);
        let c = (h * 255.0).round() as u8;
        Rgb([c, c, c])
    })
    .save(&dark)
    .unwrap();
    let dn = read_normal_map(&dark, &UP).unwrap();
    let mean = dn.encoded_length.unwrap().mean;
    assert!((0.2..0.7).contains(&mean), "{mean}");
    assert_eq!(dn.warnings.len(), 1, "{:?}", dn.warnings);
    assert_eq!(
        dn.warnings[0],
        format!(
            "{}: mean encoded normal length {mean:.2}; is this a normal map?",
            dark.display()
        )
    );
    // A height field crossing mid-grey: refused (grey texels), warned with fix_invalid.
    let crossing = dir.path().join("crossing.png");
    ImageBuffer::from_fn(16, 16, |x, _| {
        let c = (96 + 4 * x) as u8;
        Rgb([c, c, c])
    })
    .save(&crossing)
    .unwrap();
    assert!(read_normal_map(&crossing, &UP).is_err());
    let dn = read_normal_map(&crossing, &FIX).unwrap();
    assert!(dn.fixed_invalid > 0);
    assert!(doubts_normal_map(&dn), "{:?}", dn.warnings);
}

#[test]
fn grey_rule_does_not_apply_to_two_channel_or_signed_files() {
    let dir = tempfile::tempdir().unwrap();
    // Grey + alpha (x, y) = (0.5, 0.5) is the flat normal +Z, not a grey texel.
    let la = dir.path().join("flat.png");
    ImageBuffer::from_pixel(2, 2, LumaA([128u8, 128]))
        .save(&la)
        .unwrap();
    let dn = read_normal_map(&la, &UP).unwrap();
    assert_eq!(dn.fixed_invalid, 0);
    assert!(dn.encoded_length.is_none() && dn.warnings.is_empty());
    assert_close(dn.normals[0], [0.0, 0.0, 1.0], 1e-2, "two-channel grey");
    // Signed float file with short (but non-zero) vectors: stored as they are, any scale.
    let signed = dir.path().join("short.exr");
    write_exr(&signed, 2, 1, |x, _| [-0.01, 0.0, 0.02 * (x + 1) as f32]);
    let dn = read_normal_map(&signed, &UP).unwrap();
    assert!(dn.encoded_length.is_none() && dn.warnings.is_empty());
    assert_close(
        dn.normals[1],
        unit([-0.01, 0.0, 0.04]),
        1e-6,
        "signed short",
    );
}

/// The shared data folder: `MIPFIT_DATA`, else `../shared/data` beside the workspace.
fn data_root() -> std::path::PathBuf {
    match std::env::var_os("MIPFIT_DATA") {
        Some(d) => d.into(),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    }
}

/// Every normal map under `dir`: image files whose stem's last `_` part is `normal`,
/// `normalgl` or `normaldx`, or whose stem contains `_nor_` (Poly Haven), case-insensitive.
fn normal_maps(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            normal_maps(&path, out);
            continue;
        }
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let image =
            ["png", "jpg", "jpeg", "tga", "exr"].contains(&ext.to_ascii_lowercase().as_str());
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let last = stem.rsplit('_').next().unwrap_or("");
        if image && (["normal", "normalgl", "normaldx"].contains(&last) || stem.contains("_nor_")) {
            out.push(path);
        }
    }
}

/// Every real normal map is accepted without the "is this a normal map?" warning; prints the
/// shortest and mean encoded lengths the constants of `normal_map.rs` are chosen from.
#[test]
fn every_real_normal_map_is_accepted_without_doubt() {
    let root = data_root();
    if !root.is_dir() {
        println!("SKIP: {} not found (set MIPFIT_DATA)", root.display());
        return;
    }
    let mut maps = Vec::new();
    normal_maps(&root, &mut maps);
    assert!(
        maps.len() >= 18,
        "found only {} normal maps: {maps:?}",
        maps.len()
    );
    let (lo, hi) = mipfit_io::MEAN_ENCODED_LENGTH_BAND;
    let mut shortest = (f64::INFINITY, std::path::PathBuf::new());
    let (mut mean_lo, mut mean_hi) = (f64::INFINITY, 0.0f64);
    for path in &maps {
        let dn = read_normal_map(path, &UP).unwrap_or_else(|e| panic!("{e}"));
        assert!(!doubts_normal_map(&dn), "{:?}", dn.warnings);
        let s = dn.encoded_length.expect("three-channel [0, 1] maps");
        println!(
            "{:>8.4} {:>8.4}  {}",
            s.min,
            s.mean,
            path.strip_prefix(&root).unwrap().display()
        );
        assert!(s.min >= mipfit_io::MIN_ENCODED_LENGTH && (lo..=hi).contains(&s.mean));
        if s.min < shortest.0 {
            shortest = (s.min, path.clone());
        }
        mean_lo = mean_lo.min(s.mean);
        mean_hi = mean_hi.max(s.mean);
    }
    println!(
        "{} maps: shortest encoded length {:.4} ({}), means {mean_lo:.4} to {mean_hi:.4}",
        maps.len(),
        shortest.0,
        shortest.1.display()
    );
}

/// A normal map read row by row (`NormalRows::open_streaming`: PNG rows decoded as they are
/// asked for) gives `read_normal_map`'s normals, counts and warnings, for every PNG layout it
/// streams and those it decodes whole, and rows asked for again or out of order.
#[test]
fn rows_read_row_by_row_are_the_whole_maps() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (37u32, 150u32);
    let v = |x: u32, y: u32, c: u32| ((x * 7 + y * 3 + c * 50) % 200 + 28) as f64 / 255.0;
    let images: Vec<(&str, image::DynamicImage)> = vec![
        (
            "rgb8",
            ImageBuffer::from_fn(w, h, |x, y| {
                Rgb([0, 1, 2].map(|c| (v(x, y, c) * 255.0) as u8))
            })
            .into(),
        ),
        (
            "rgba8",
            ImageBuffer::from_fn(w, h, |x, y| {
                Rgba([0, 1, 2, 3].map(|c| (v(x, y, c) * 255.0) as u8))
            })
            .into(),
        ),
        (
            "la8",
            ImageBuffer::from_fn(w, h, |x, y| {
                LumaA([0, 1].map(|c| (v(x, y, c) * 200.0 + 20.0) as u8))
            })
            .into(),
        ),
        (
            "rgb16",
            ImageBuffer::from_fn(w, h, |x, y| {
                Rgb([0, 1, 2].map(|c| (v(x, y, c) * 65535.0) as u16))
            })
            .into(),
        ),
        (
            "rgba16",
            ImageBuffer::from_fn(w, h, |x, y| {
                Rgba([0, 1, 2, 3].map(|c| (v(x, y, c) * 65535.0) as u16))
            })
            .into(),
        ),
        // Decoded whole: one channel is refused the same way.
        (
            "grey8",
            ImageBuffer::from_fn(w, h, |x, y| Luma([(v(x, y, 0) * 255.0) as u8])).into(),
        ),
    ];
    for (name, img) in images {
        let path = dir.path().join(format!("{name}.png"));
        img.save(&path).unwrap();
        for opts in [
            UP,
            NormalReadOptions {
                scale: 0.5,
                fix_invalid: true,
                ..DOWN
            },
        ] {
            let whole = read_normal_map(&path, &opts);
            let rows = mipfit_io::NormalRows::open_streaming(&path, &opts);
            let (whole, mut rows) = match (whole, rows) {
                (Ok(a), Ok(b)) => (a, b),
                (Err(a), Err(b)) => {
                    assert_eq!(a.to_string(), b.to_string(), "{name}");
                    continue;
                }
                (a, b) => panic!(
                    "{name}: {:?} vs {:?}",
                    a.err(),
                    b.err().map(|e| e.to_string())
                ),
            };
            assert_eq!((rows.width, rows.height), (w, h));
            assert_eq!(rows.fixed_invalid, whole.fixed_invalid, "{name}");
            assert_eq!(rows.encoded_length, whole.encoded_length, "{name}");
            assert_eq!(rows.warnings, whole.warnings, "{name}");
            let mut got = Vec::new();
            for (y0, n) in [(0, 64), (64, 1), (65, 85)] {
                got.extend(rows.rows(y0, n).unwrap());
            }
            assert_eq!(got, whole.normals, "{name}: rows in order");
            // Back to an earlier row, and a skip ahead.
            assert_eq!(
                rows.rows(10, 5).unwrap(),
                whole.normals[10 * w as usize..15 * w as usize]
            );
            assert_eq!(
                rows.rows(140, 10).unwrap(),
                whole.normals[140 * w as usize..]
            );
        }
        assert_eq!(
            mipfit_io::png_reads_row_by_row(&path).unwrap(),
            name != "grey8",
            "{name}"
        );
    }
}
