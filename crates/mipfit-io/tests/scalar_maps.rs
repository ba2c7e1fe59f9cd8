//! Scalar maps and level-0 lobes: power, roughness and gloss maps, channels, sizes, bad values.

use std::path::{Path, PathBuf};

use image::{ImageBuffer, Luma, LumaA, Rgb, Rgba};
use mipfit_core::lobe::{power_from_roughness, MAX_POWER, MIN_POWER};
use mipfit_io::{
    load_lobes, read_scalar_map, resample, IoError, MapChannel, MapSize, NormalReadOptions,
    PowerSource,
};

fn flat_normal_map(dir: &Path, w: u32, h: u32) -> PathBuf {
    let path = dir.join(format!("n{w}x{h}.png"));
    ImageBuffer::from_pixel(w, h, Rgb([128u8, 128, 255]))
        .save(&path)
        .unwrap();
    path
}

fn opts() -> NormalReadOptions {
    NormalReadOptions::default()
}

#[test]
fn constant_power() {
    let dir = tempfile::tempdir().unwrap();
    let n = flat_normal_map(dir.path(), 3, 2);
    let (map, warnings, fixed) = load_lobes(
        &n,
        &opts(),
        &PowerSource::Constant(64.0),
        0.5,
        MapSize::Exact,
    )
    .unwrap();
    assert_eq!((map.width, map.height, map.lobes.len()), (3, 2, 6));
    assert!(warnings.is_empty());
    assert_eq!(fixed, 0);
    for l in &map.lobes {
        assert_eq!((l.k, l.p), (0.5, 64.0));
        assert!(l.n[2] > 0.9999);
    }
    for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let e = load_lobes(
            &n,
            &opts(),
            &PowerSource::Constant(bad),
            1.0,
            MapSize::Exact,
        )
        .unwrap_err();
        assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
        assert!(e.to_string().contains("specular power"), "{e}");
    }
    let e = load_lobes(
        &n,
        &opts(),
        &PowerSource::Constant(8.0),
        f32::NAN,
        MapSize::Exact,
    )
    .unwrap_err();
    assert!(e.to_string().contains("ks"), "{e}");
    // Clamped to the core's range.
    let (map, _, _) = load_lobes(
        &n,
        &opts(),
        &PowerSource::Constant(1.0e9),
        1.0,
        MapSize::Exact,
    )
    .unwrap();
    assert_eq!(map.lobes[0].p, MAX_POWER as f32);
}

#[test]
fn power_roughness_and_gloss_maps() {
    let dir = tempfile::tempdir().unwrap();
    let n = flat_normal_map(dir.path(), 4, 1);
    let codes = [0u16, 16384, 32768, 65535];
    let map_path = dir.path().join("m16.png");
    ImageBuffer::from_fn(4, 1, |x, _| Luma([codes[x as usize]]))
        .save(&map_path)
        .unwrap();
    let v: Vec<f64> = codes.iter().map(|&c| c as f64 / 65535.0).collect();

    let pm = PowerSource::PowerMap {
        path: map_path.clone(),
        scale: 1000.0,
        channel: MapChannel::Auto,
    };
    let (map, _, _) = load_lobes(&n, &opts(), &pm, 1.0, MapSize::Exact).unwrap();
    let got: Vec<f32> = map.lobes.iter().map(|l| l.p).collect();
    let want: Vec<f32> = v
        .iter()
        .map(|&v| (v * 1000.0).clamp(MIN_POWER, MAX_POWER) as f32)
        .collect();
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= w * 1e-6, "power map: {got:?} vs {want:?}");
    }
    assert_eq!(got[0], MIN_POWER as f32, "zero clamps to MIN_POWER");

    let rm = PowerSource::RoughnessMap {
        path: map_path.clone(),
        channel: MapChannel::Auto,
        factor: 1.0,
    };
    let (map, _, _) = load_lobes(&n, &opts(), &rm, 1.0, MapSize::Exact).unwrap();
    // A glTF roughnessFactor scales the texture's roughness before the mapping.
    let half = PowerSource::RoughnessMap {
        path: map_path.clone(),
        channel: MapChannel::Auto,
        factor: 0.5,
    };
    let (scaled, _, _) = load_lobes(&n, &opts(), &half, 1.0, MapSize::Exact).unwrap();
    for (l, &rho) in scaled.lobes.iter().zip(&v) {
        let want = (power_from_roughness(0.5 * rho).clamp(MIN_POWER, MAX_POWER)) as f32;
        assert!(
            (l.p - want).abs() <= 1e-3 * want,
            "factor 0.5, rho {rho}: p {} want {want}",
            l.p
        );
    }
    for (l, &rho) in map.lobes.iter().zip(&v) {
        let want = power_from_roughness(rho) as f32;
        assert!(
            (l.p - want).abs() <= want * 1e-5,
            "roughness {rho}: {} vs {want}",
            l.p
        );
    }
    assert_eq!(
        map.lobes[3].p, MIN_POWER as f32,
        "rho = 1 gives the smallest power"
    );

    let gm = PowerSource::GlossMap {
        path: map_path,
        channel: MapChannel::Auto,
    };
    let (map, _, _) = load_lobes(&n, &opts(), &gm, 1.0, MapSize::Exact).unwrap();
    for (l, &g) in map.lobes.iter().zip(&v) {
        let want = power_from_roughness(1.0 - g) as f32;
        assert!(
            (l.p - want).abs() <= want * 1e-5,
            "gloss {g}: {} vs {want}",
            l.p
        );
    }
}

#[test]
fn mismatched_sizes_name_both() {
    let dir = tempfile::tempdir().unwrap();
    let n = flat_normal_map(dir.path(), 4, 4);
    let m = dir.path().join("small.png");
    ImageBuffer::from_pixel(4, 2, Luma([100u8]))
        .save(&m)
        .unwrap();
    let src = PowerSource::RoughnessMap {
        path: m.clone(),
        channel: MapChannel::Auto,
        factor: 1.0,
    };
    let e = load_lobes(&n, &opts(), &src, 1.0, MapSize::Exact).unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
    let s = e.to_string();
    assert!(s.starts_with(&m.display().to_string()), "{s}");
    assert!(s.contains("4x2") && s.contains("4x4"), "{s}");
}

/// With `MapSize::Resample` a map of another size is resampled to the normal map's size (a
/// glTF material's roughness texture): its values are those of `resample`, mapped to powers
/// as a map of the right size would be; negative values are still refused.
#[test]
fn mismatched_sizes_are_resampled_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let n = flat_normal_map(dir.path(), 4, 4);
    let m = dir.path().join("small.png");
    let codes = [20u8, 90, 160, 250, 60, 130, 200, 10];
    ImageBuffer::from_fn(4, 2, |x, y| Luma([codes[(y * 4 + x) as usize]]))
        .save(&m)
        .unwrap();
    let src = PowerSource::RoughnessMap {
        path: m.clone(),
        channel: MapChannel::Auto,
        factor: 0.8,
    };
    let (map, _, _) = load_lobes(&n, &opts(), &src, 1.0, MapSize::Resample).unwrap();
    assert_eq!((map.width, map.height), (4, 4));
    let values: Vec<f32> = codes.iter().map(|&c| c as f32 / 255.0).collect();
    let resampled = resample(&values, 4, 2, 4, 4);
    for (lobe, &v) in map.lobes.iter().zip(&resampled) {
        let p = power_from_roughness((0.8f32 as f64 * v as f64).min(1.0)) as f32;
        assert_eq!(lobe.p, p);
    }
    // Not a copy of the rows: the rows between the map's two rows are blends of both.
    assert_ne!(map.lobes[4].p, map.lobes[0].p);
    // The same file read at its own size gives its own powers (no resampling).
    let n42 = flat_normal_map(dir.path(), 4, 2);
    let (own, _, _) = load_lobes(&n42, &opts(), &src, 1.0, MapSize::Resample).unwrap();
    for (lobe, &v) in own.lobes.iter().zip(&values) {
        assert_eq!(
            lobe.p,
            power_from_roughness((0.8f32 as f64 * v as f64).min(1.0)) as f32
        );
    }
}

#[test]
fn channels_and_auto_warning() {
    let dir = tempfile::tempdir().unwrap();
    // Packed map: R = 10, G = 100, B = 200, A = 250 (ORM-like).
    let packed = dir.path().join("packed.png");
    ImageBuffer::from_pixel(2, 2, Rgba([10u8, 100, 200, 250]))
        .save(&packed)
        .unwrap();
    let auto = read_scalar_map(&packed, MapChannel::Auto).unwrap();
    assert_eq!(auto.values[0], 10.0 / 255.0);
    assert_eq!(auto.warnings.len(), 1);
    // The library names no flag (the CLI adds "--map-channel" to this warning).
    assert!(
        auto.warnings[0].contains("name its channel") && !auto.warnings[0].contains("--"),
        "{}",
        auto.warnings[0]
    );
    assert!(auto.warnings[0].starts_with(&packed.display().to_string()));
    for (ch, code) in [
        (MapChannel::R, 10),
        (MapChannel::G, 100),
        (MapChannel::B, 200),
        (MapChannel::A, 250),
    ] {
        let m = read_scalar_map(&packed, ch).unwrap();
        assert_eq!(m.values, vec![code as f32 / 255.0; 4], "{ch:?}");
        assert!(m.warnings.is_empty());
    }
    // Near-grey colour: no warning.
    let grey_rgb = dir.path().join("greyish.png");
    ImageBuffer::from_pixel(2, 2, Rgb([100u8, 104, 96]))
        .save(&grey_rgb)
        .unwrap();
    assert!(read_scalar_map(&grey_rgb, MapChannel::Auto)
        .unwrap()
        .warnings
        .is_empty());
    // No alpha.
    let e = read_scalar_map(&grey_rgb, MapChannel::A).unwrap_err();
    assert!(matches!(e, IoError::NoAlphaChannel { .. }), "{e}");
    assert_eq!(e.kind(), mipfit_io::ErrorKind::InvalidInput);
    assert!(
        !e.to_string().contains("--"),
        "no CLI flag in library errors: {e}"
    );
    // Grey + alpha: Auto/R/G/B = grey, A = alpha.
    let la = dir.path().join("la.png");
    ImageBuffer::from_pixel(1, 1, LumaA([51u8, 204]))
        .save(&la)
        .unwrap();
    assert_eq!(
        read_scalar_map(&la, MapChannel::G).unwrap().values,
        vec![0.2]
    );
    assert_eq!(
        read_scalar_map(&la, MapChannel::A).unwrap().values,
        vec![0.8]
    );
}

#[test]
fn exr_maps_as_stored_and_bad_values() {
    let dir = tempfile::tempdir().unwrap();
    let n = flat_normal_map(dir.path(), 2, 1);
    let write = |name: &str, vals: [f32; 2]| {
        let path = dir.path().join(name);
        let img: ImageBuffer<Rgb<f32>, Vec<f32>> =
            ImageBuffer::from_fn(2, 1, |x, _| Rgb([vals[x as usize]; 3]));
        image::DynamicImage::ImageRgb32F(img).save(&path).unwrap();
        path
    };
    let p = write("p.exr", [250.0, 2.5]);
    let m = read_scalar_map(&p, MapChannel::Auto).unwrap();
    assert_eq!(m.values, vec![250.0, 2.5]);
    let src = PowerSource::PowerMap {
        path: p,
        scale: 2.0,
        channel: MapChannel::R,
    };
    let (map, _, _) = load_lobes(&n, &opts(), &src, 1.0, MapSize::Exact).unwrap();
    assert_eq!((map.lobes[0].p, map.lobes[1].p), (500.0, 5.0));

    let neg = write("neg.exr", [1.0, -0.5]);
    let src = PowerSource::PowerMap {
        path: neg.clone(),
        scale: 1.0,
        channel: MapChannel::R,
    };
    let e = load_lobes(&n, &opts(), &src, 1.0, MapSize::Exact).unwrap_err();
    assert!(matches!(e, IoError::InvalidInput { .. }), "{e}");
    assert!(
        e.to_string()
            .contains("negative value -0.5 at texel (1, 0)"),
        "{e}"
    );

    let nan = write("nan.exr", [f32::NAN, 1.0]);
    let e = read_scalar_map(&nan, MapChannel::Auto).unwrap_err();
    assert!(e.to_string().contains("not finite"), "{e}");

    let src = PowerSource::PowerMap {
        path: dir.path().join("p.exr"),
        scale: 0.0,
        channel: MapChannel::R,
    };
    assert!(load_lobes(&n, &opts(), &src, 1.0, MapSize::Exact).is_err());
}

#[test]
fn describe_power_sources() {
    assert_eq!(PowerSource::Constant(64.0).describe(), "power=64");
    let g = PowerSource::GlossMap {
        path: "g.png".into(),
        channel: MapChannel::A,
    };
    assert_eq!(g.describe(), "gloss-map=g.png:a");
    let p = PowerSource::PowerMap {
        path: "p.exr".into(),
        scale: 10000.0,
        channel: MapChannel::Auto,
    };
    assert_eq!(p.describe(), "power-map=p.exr*10000");
}
