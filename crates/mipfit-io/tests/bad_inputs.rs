//! The bad-input corpus (`tests/bad/`, see its README): every file must fail with the right
//! error kind and a one-line message that names the file, without panicking.
//!
//! Files that declare absurd sizes must also be refused quickly, from their header, by the
//! probes (`probe_image`, `probe_ktx2`) before any decoding.
//!
//! The corpus is committed; `cargo test -p mipfit-io --test bad_inputs -- --ignored
//! regenerate_bad_corpus` rewrites it deterministically.

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::random_chain;
use mipfit_io::{
    check_memory, encode_chain_ktx2, probe_image, probe_ktx2, read_chain, read_normal_map,
    read_scalar_map, ErrorKind, ImageFileFormat, IoError, MapChannel, NormalReadOptions,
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
    // 69 bytes declaring 20000x20000: refused before `image` allocates 1.2 GB.
    ("huge-dimensions.png", Want::Decode),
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
    // Header and level index of a 65536x65536 chain, nothing else.
    ("huge-chain.ktx2", Want::Decode),
];

/// Mesh files, read by `mipfit-mesh` (its `tests/mesh.rs` checks them; `mipfit-io` has no mesh
/// reader).
const MESHES: &[&str] = &["huge-vertex-count.ply"];

#[test]
fn bad_images_fail_cleanly() {
    let opts = NormalReadOptions::default();
    for &(name, want) in IMAGES {
        let path = bad_dir().join(name);
        assert!(path.is_file(), "missing corpus file {}", path.display());
        check(&path, read_normal_map(&path, &opts).map(drop), want);
        // Read row by row (the streamed fit), a bad PNG fails the same way when it is opened.
        check(
            &path,
            mipfit_io::NormalRows::open_streaming(&path, &opts).map(drop),
            want,
        );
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
        .chain(MESHES.iter().copied())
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

/// Runs `f`, requiring it to return within a second (these inputs are refused from the header,
/// before anything big is allocated or decoded).
fn quickly<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    let took = start.elapsed();
    assert!(took < Duration::from_secs(1), "{what} took {took:?}");
    out
}

#[test]
fn absurd_sizes_are_refused_from_the_header() {
    let png = bad_dir().join("huge-dimensions.png");
    let header = quickly("probe_image", || probe_image(&png)).unwrap();
    assert_eq!((header.width, header.height), (20000, 20000));
    assert_eq!(header.format, ImageFileFormat::Png);
    assert_eq!(
        (header.channels, header.bits_per_sample, header.float),
        (3, 8, false)
    );
    assert_eq!(header.decoded_bytes(), 1_200_000_000);
    assert_eq!(header.file_len, 69);
    let limit = 512 << 20;
    let e = check_memory(
        &png,
        format!("decoding the {}", header.describe()),
        header.decoded_bytes(),
        limit,
    )
    .unwrap_err();
    assert!(matches!(e, IoError::TooLarge { .. }), "{e}");
    assert_eq!(e.kind(), ErrorKind::InvalidInput);
    assert_eq!(
        e.to_string(),
        format!(
            "{}: decoding the 20000x20000 RGB 8-bit image would need 1.1 GiB of memory, more \
             than the limit of 512.0 MiB",
            png.display()
        )
    );
    assert!(
        !e.to_string().contains("--"),
        "no CLI flag in library errors"
    );
    // The readers refuse it too, without allocating for 20000x20000.
    let e = quickly("read_normal_map", || {
        read_normal_map(&png, &NormalReadOptions::default())
    })
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("truncated PNG: 69 bytes cannot hold a 20000x20000 image"),
        "{e}"
    );

    let ktx2 = bad_dir().join("huge-chain.ktx2");
    let header = quickly("probe_ktx2", || probe_ktx2(&ktx2)).unwrap();
    assert_eq!((header.width, header.height), (65536, 65536));
    assert_eq!((header.level_count, header.levels.len()), (17, 17));
    assert_eq!((header.levels[16].width, header.levels[16].height), (1, 1));
    // Σ (65536 / 2^L)² over 17 levels = (4^17 − 1) / 3 texels, 20 bytes each.
    let texels = (4u64.pow(17) - 1) / 3;
    assert_eq!(header.texels(), texels);
    assert_eq!(header.decoded_bytes(), 20 * texels);
    assert_eq!(header.describe(), "65536x65536 chain of 17 levels");
    let e = check_memory(
        &ktx2,
        "decoding the chain",
        header.read_chain_bytes(),
        8 << 30,
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("would need 106.7 GiB of memory"),
        "{e}"
    );
    quickly("read_chain", || read_chain(&ktx2)).unwrap_err();

    // A level count no texture can have is refused without reading the index.
    let e = probe_ktx2(&bad_dir().join("huge-level-count.ktx2")).unwrap_err();
    assert!(matches!(e, IoError::Decode { .. }), "{e}");
}

#[test]
fn probes_never_panic_on_the_corpus() {
    for &(name, _) in IMAGES {
        let path = bad_dir().join(name);
        if let Err(e) = probe_image(&path) {
            let msg = e.to_string();
            assert!(
                !msg.contains('\n') && msg.starts_with(&path.display().to_string()),
                "{msg}"
            );
        }
    }
    for &(name, _) in CHAINS {
        let path = bad_dir().join(name);
        match probe_ktx2(&path) {
            Ok(h) => assert_eq!(h.levels.len() as u32, h.level_count.max(1), "{name}"),
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    !msg.contains('\n') && msg.starts_with(&path.display().to_string()),
                    "{msg}"
                );
            }
        }
    }
    // What the probes do on the chains `read_chain` refuses as not KTX2 or too short.
    for name in ["empty.ktx2", "not-ktx2.ktx2"] {
        let e = probe_ktx2(&bad_dir().join(name)).unwrap_err();
        assert!(matches!(e, IoError::Decode { .. }), "{name}: {e}");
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
        check(path, probe_image(path).map(drop), Want::Io);
        check(path, probe_ktx2(path).map(drop), Want::Io);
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

    // Absurd sizes, refused from the header (tests/bad/README.md).
    write("huge-dimensions.png", &huge_png());
    // The header of the 4x4 chain, now 65536x65536 with a full chain of 17 levels, and its
    // level index (all zero): nothing else.
    let mut huge = good[..80].to_vec();
    huge[20..24].copy_from_slice(&65536u32.to_le_bytes());
    huge[24..28].copy_from_slice(&65536u32.to_le_bytes());
    huge[40..44].copy_from_slice(&17u32.to_le_bytes());
    huge[48..52].copy_from_slice(&(80u32 + 17 * 24).to_le_bytes()); // dfdByteOffset
    huge.resize(80 + 17 * 24, 0);
    write("huge-chain.ktx2", &huge);
    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n\
        property float x\nproperty float y\nproperty float z\nelement face 1\n\
        property list uchar int vertex_indices\nend_header\n"
        .to_vec();
    ply.extend([0.0f32, 1.0, 0.0].iter().flat_map(|v| v.to_le_bytes()));
    write("huge-vertex-count.ply", &ply);
}

/// A PNG chunk: length, type, data, CRC of type and data.
fn png_chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut out = (data.len() as u32).to_be_bytes().to_vec();
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    out.extend(crc32(&out[4..]).to_be_bytes());
    out
}

/// A 69-byte PNG whose IHDR declares 20000x20000 RGB 8-bit, with an IDAT holding only the first
/// row's filter byte (a stored deflate block), then IEND.
fn huge_png() -> Vec<u8> {
    let mut ihdr = Vec::new();
    ihdr.extend(20000u32.to_be_bytes());
    ihdr.extend(20000u32.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]); // 8 bits, RGB, deflate, adaptive filtering, no interlace
                                  // zlib: header 78 01, one final stored block of 1 byte (a 0 filter byte), Adler-32 of it.
    let idat = [
        0x78, 0x01, 0x01, 0x01, 0x00, 0xFE, 0xFF, 0x00, 0x00, 0x01, 0x00, 0x01,
    ];
    let mut png = vec![0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    png.extend(png_chunk(b"IHDR", &ihdr));
    png.extend(png_chunk(b"IDAT", &idat));
    png.extend(png_chunk(b"IEND", &[]));
    png
}
