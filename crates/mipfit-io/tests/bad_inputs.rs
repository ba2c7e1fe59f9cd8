//! The bad-input corpus (`tests/bad/`, see its README): every file must fail with the right
//! error kind and a one-line message that names the file, without panicking.
//!
//! The corpus is committed; `cargo test -p mipfit-io --test bad_inputs -- --ignored
//! regenerate_bad_corpus` rewrites it deterministically.

mod common;

use std::path::{Path, PathBuf};

use common::random_chain;
use mipfit_io::{
    encode_chain_ktx2, read_chain, read_normal_map, read_scalar_map, ErrorKind, IoError,
    MapChannel, NormalReadOptions,
};

fn bad_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad")
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Want {
    Io,
    Decode,
    Unsupported,
    Invalid,
}

fn variant(e: &IoError) -> Want {
    match e {
        IoError::Io { .. } => Want::Io,
        IoError::Decode { .. } => Want::Decode,
        IoError::Unsupported { .. } => Want::Unsupported,
        IoError::InvalidInput { .. } => Want::Invalid,
        other => panic!("unexpected error variant: {other}"),
    }
}

fn check(path: &Path, result: Result<(), IoError>, want: Want) {
    let e = match result {
        Ok(()) => panic!("{} was accepted", path.display()),
        Err(e) => e,
    };
    let msg = e.to_string();
    println!("{msg}");
    assert_eq!(variant(&e), want, "{msg}");
    let kind = if want == Want::Io {
        ErrorKind::Io
    } else {
        ErrorKind::InvalidInput
    };
    assert_eq!(e.kind(), kind, "{msg}");
    assert!(
        !msg.contains('\n') && !msg.contains('\r'),
        "not one line: {msg:?}"
    );
    assert!(
        msg.starts_with(&format!("{}: ", path.display())),
        "does not start with the path: {msg}"
    );
    assert_eq!(e.path(), path);
}

/// Image files and what reading them as a normal map gives.
const IMAGES: &[(&str, Want)] = &[
    ("empty.png", Want::Decode),
    ("truncated.png", Want::Decode),
    ("corrupt.jpg", Want::Decode),
    ("text.png", Want::Decode),
    ("zero-width.png", Want::Invalid),
    ("zero-size.tga", Want::Invalid),
    ("image.bmp", Want::Unsupported),
    ("image.gif", Want::Unsupported),
    ("unknown.dat", Want::Unsupported),
    ("grey.png", Want::Unsupported),
];

/// KTX2 files and what reading them as a chain gives.
const CHAINS: &[(&str, Want)] = &[
    ("empty.ktx2", Want::Decode),
    ("truncated.ktx2", Want::Decode),
    ("bad-typesize.ktx2", Want::Decode),
    ("bad-level-index.ktx2", Want::Decode),
    ("huge-level-count.ktx2", Want::Decode),
    ("not-ktx2.ktx2", Want::Decode),
    ("wrong-format.ktx2", Want::Unsupported),
    ("nan.ktx2", Want::Invalid),
    // Regression: level size product overflowed in validate_ktx2 (found by cargo-fuzz).
    ("fuzz-level-size-overflow.ktx2", Want::Unsupported),
];

#[test]
fn bad_images_fail_cleanly() {
    let opts = NormalReadOptions::default();
    for &(name, want) in IMAGES {
        let path = bad_dir().join(name);
        assert!(path.is_file(), "missing corpus file {}", path.display());
        check(&path, read_normal_map(&path, &opts).map(drop), want);
        // Scalar maps read grey images; everything else fails the same way.
        if name != "grey.png" {
            check(
                &path,
                read_scalar_map(&path, MapChannel::Auto).map(drop),
                want,
            );
        }
    }
}

#[test]
fn bad_chains_fail_cleanly() {
    for &(name, want) in CHAINS {
        let path = bad_dir().join(name);
        assert!(path.is_file(), "missing corpus file {}", path.display());
        check(&path, read_chain(&path).map(drop), want);
        let bytes = std::fs::read(&path).unwrap();
        let _ = mipfit_io::ktx2_info(&bytes);
        if name != "nan.ktx2" && name != "wrong-format.ktx2" {
            assert!(
                !mipfit_io::validate_ktx2(&bytes).is_empty(),
                "{name} validates"
            );
        }
    }
}

#[test]
fn every_corpus_file_is_listed() {
    let listed: Vec<&str> = IMAGES
        .iter()
        .chain(CHAINS)
        .map(|(n, _)| *n)
        .chain(["README.md"])
        .collect();
    for entry in std::fs::read_dir(bad_dir()).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            listed.contains(&name.as_str()),
            "tests/bad/{name} is not tested"
        );
    }
}

#[test]
fn directories_and_missing_files_are_io_errors() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("a-directory.png");
    std::fs::create_dir(&sub).unwrap();
    let missing = dir.path().join("missing.png");
    let opts = NormalReadOptions::default();
    for path in [&sub, &missing] {
        check(path, read_normal_map(path, &opts).map(drop), Want::Io);
        check(
            path,
            read_scalar_map(path, MapChannel::Auto).map(drop),
            Want::Io,
        );
        check(path, read_chain(path).map(drop), Want::Io);
    }
}

// ---- corpus generation -------------------------------------------------------------------

fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn png_bytes(img: image::DynamicImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
#[ignore = "rewrites tests/bad/; run by hand"]
fn regenerate_bad_corpus() {
    let dir = bad_dir();
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).unwrap();

    let rgb = image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(8, 8, |x, y| {
        image::Rgb([(x * 30) as u8, (y * 30) as u8, 255])
    }));
    let png = png_bytes(rgb.clone());
    write("empty.png", b"");
    write("truncated.png", &png[..png.len() / 2]);
    write("text.png", b"This is a text file, not a PNG.\n");
    write(
        "grey.png",
        &png_bytes(image::DynamicImage::ImageLuma8(image::GrayImage::new(4, 4))),
    );

    // PNG whose IHDR says width 0 (CRC fixed, so only the dimension is wrong).
    let mut zero = png.clone();
    zero[16..20].copy_from_slice(&0u32.to_be_bytes());
    let crc = crc32(&zero[12..29]);
    zero[29..33].copy_from_slice(&crc.to_be_bytes());
    write("zero-width.png", &zero);

    // JPEG: start-of-image and a JFIF APP0 marker, then garbage.
    let mut jpg = vec![
        0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x10, b'J', b'F', b'I', b'F', 0, 1, 1, 0, 0, 1, 0, 1, 0, 0,
    ];
    jpg.extend((0..64u8).map(|i| i.wrapping_mul(37)));
    write("corrupt.jpg", &jpg);

    // TGA header: uncompressed true colour, 0×0, 24 bits, top-left origin; no pixels.
    write(
        "zero-size.tga",
        &[0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 24, 0x20],
    );

    // 2×2 24-bit BMP (a format image recognizes but mipfit does not compile in).
    let mut bmp = Vec::new();
    bmp.extend_from_slice(b"BM");
    bmp.extend_from_slice(&70u32.to_le_bytes()); // file size
    bmp.extend_from_slice(&0u32.to_le_bytes());
    bmp.extend_from_slice(&54u32.to_le_bytes()); // pixel data offset
    bmp.extend_from_slice(&40u32.to_le_bytes()); // BITMAPINFOHEADER
    bmp.extend_from_slice(&2i32.to_le_bytes());
    bmp.extend_from_slice(&2i32.to_le_bytes());
    bmp.extend_from_slice(&1u16.to_le_bytes());
    bmp.extend_from_slice(&24u16.to_le_bytes());
    bmp.extend_from_slice(&[0; 24]); // compression, size, resolution, colours
    bmp.extend_from_slice(&[
        255, 128, 128, 255, 128, 128, 0, 0, 255, 128, 128, 255, 128, 128, 0, 0,
    ]);
    write("image.bmp", &bmp);

    // The classic 1×1 GIF89a.
    write(
        "image.gif",
        &[
            0x47, 0x49, 0x46, 0x38, 0x39, 0x61, 0x01, 0x00, 0x01, 0x00, 0x80, 0x00, 0x00, 0xFF,
            0xFF, 0xFF, 0x00, 0x00, 0x00, 0x2C, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x01, 0x00,
            0x00, 0x02, 0x02, 0x44, 0x01, 0x00, 0x3B,
        ],
    );
    write(
        "unknown.dat",
        &(0..100u8)
            .map(|i| i.wrapping_mul(91).wrapping_add(7))
            .collect::<Vec<_>>(),
    );

    // KTX2 files derived from a valid 4×4 chain (3 levels).
    let good = encode_chain_ktx2(&random_chain(4, 4, 1, |_, _| 1.0));
    write("empty.ktx2", b"");
    write("truncated.ktx2", &good[..good.len() - 40]);
    let mut ts = good.clone();
    ts[16..20].copy_from_slice(&3u32.to_le_bytes());
    write("bad-typesize.ktx2", &ts);
    let mut li = good.clone();
    li[80..88].copy_from_slice(&0xFFFF_FFFF_FFFF_FFF0u64.to_le_bytes());
    write("bad-level-index.ktx2", &li);
    let mut lc = good.clone();
    lc[40..44].copy_from_slice(&u32::MAX.to_le_bytes());
    write("huge-level-count.ktx2", &lc);
    write("not-ktx2.ktx2", &png);
    let mut wf = good.clone();
    wf[12..16].copy_from_slice(&97u32.to_le_bytes()); // R16G16B16A16_SFLOAT
    write("wrong-format.ktx2", &wf);
    let mut nan = good.clone();
    let level0 = u64::from_le_bytes(good[80..88].try_into().unwrap()) as usize;
    nan[level0 + 4..level0 + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    write("nan.ktx2", &nan);
}
