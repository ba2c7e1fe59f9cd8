//! A chain built band by band (`fit::streamed`) is the whole-map chain with its distant level,
//! bit for bit, whatever the band height: every level, the metadata, and the distant level's
//! figures.

use mipfit_core::fit::streamed::{band_rows, build_chain_streamed, can_stream};
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::random::hash01;
use mipfit_core::{build_chain, Brdf, FitOptions, Lobe, LobeMap, Method, ParamChain};
use std::convert::Infallible;

/// Noise normals with a varying power, so that footprints differ in both.
fn map(width: u32, height: u32) -> LobeMap {
    let mut m = lobe_map(
        &Pattern::Noise {
            period: 5.0,
            tilt_deg: 35.0,
            octaves: 3,
            seed: 7,
        },
        width,
        height,
        64.0,
        1.0,
    );
    for (i, l) in m.lobes.iter_mut().enumerate() {
        l.p = 16.0 + 200.0 * hash01(i as u64 * 3 + 1) as f32;
    }
    m
}

/// The whole-map chain and its distant level, as `mipfit fit` makes them.
fn whole(level0: &LobeMap, opts: &FitOptions) -> ParamChain {
    let (mut chain, _) = build_chain(level0, opts, &|_| {});
    mipfit_core::distant::record(&mut chain, mipfit_core::distant::DEFAULT_TOLERANCE);
    chain
}

/// The streamed chain: its levels gathered from the rows written.
fn streamed(level0: &LobeMap, opts: &FitOptions, band: u32) -> ParamChain {
    let (w, h) = (level0.width, level0.height);
    let n = mipfit_core::level_count(w, h) as usize;
    let mut levels: Vec<Vec<Lobe>> = vec![Vec::new(); n];
    let mut reads = Vec::new();
    let done = build_chain_streamed::<Infallible>(
        w,
        h,
        opts,
        band,
        mipfit_core::distant::DEFAULT_TOLERANCE,
        &mut |y0, rows| {
            reads.push((y0, rows));
            let a = (y0 * w) as usize;
            Ok(level0.lobes[a..a + (rows * w) as usize].to_vec())
        },
        &mut |level, rows| {
            levels[level as usize].extend_from_slice(rows);
            Ok(())
        },
        &|_| {},
    )
    .unwrap();
    // One read per band, in order.
    let expected: Vec<(u32, u32)> = (0..h / band).map(|b| (b * band, band)).collect();
    assert_eq!(reads, expected);
    ParamChain {
        levels: levels
            .into_iter()
            .enumerate()
            .map(|(l, lobes)| LobeMap {
                width: mipfit_core::level_size(w, l as u32),
                height: mipfit_core::level_size(h, l as u32),
                lobes,
            })
            .collect(),
        info: done.info,
        aniso: None,
    }
}

fn same(a: &ParamChain, b: &ParamChain, what: &str) {
    assert_eq!(a.levels.len(), b.levels.len(), "{what}: level count");
    for (l, (x, y)) in a.levels.iter().zip(&b.levels).enumerate() {
        assert_eq!(
            (x.width, x.height),
            (y.width, y.height),
            "{what}: level {l} size"
        );
        for (i, (p, q)) in x.lobes.iter().zip(&y.lobes).enumerate() {
            let bits = |l: &Lobe| {
                [
                    l.n[0].to_bits(),
                    l.n[1].to_bits(),
                    l.n[2].to_bits(),
                    l.k.to_bits(),
                    l.p.to_bits(),
                ]
            };
            assert_eq!(bits(p), bits(q), "{what}: level {l} texel {i}");
        }
        assert_eq!(x.lobes.len(), y.lobes.len(), "{what}: level {l} texels");
    }
    assert_eq!(
        a.info, b.info,
        "{what}: metadata, the distant level included"
    );
}

#[test]
fn bands_give_the_whole_chain_bit_for_bit() {
    // Large enough that level 3's footprints (64 lobes) are merged down to the whole level's
    // component budget (45 at 32 × 16 texels), where a band's own size would allow 128.
    let m = map(256, 128);
    for brdf in [Brdf::BlinnPhong, Brdf::Ggx] {
        let opts = FitOptions {
            brdf,
            ..FitOptions::default()
        };
        assert!(can_stream(256, 128, &opts));
        let reference = whole(&m, &opts);
        for band in [1, 16, 128] {
            same(
                &reference,
                &streamed(&m, &opts, band),
                &format!("{brdf:?}, bands of {band}"),
            );
        }
    }
}

#[test]
fn bands_of_closed_forms_and_tall_maps_are_the_whole_chain() {
    // Taller than wide: the band's width reaches 1 before its height does.
    let m = map(8, 64);
    for method in [Method::Toksvig, Method::Vmf] {
        let opts = FitOptions {
            method,
            ..FitOptions::default()
        };
        let reference = whole(&m, &opts);
        for band in [2, 16, 64] {
            same(
                &reference,
                &streamed(&m, &opts, band),
                &format!("{method:?}, bands of {band}"),
            );
        }
    }
    let opts = FitOptions::default();
    same(
        &whole(&m, &opts),
        &streamed(&m, &opts, 8),
        "fit, 8 × 64, bands of 8",
    );
}

#[test]
fn what_cannot_stream_is_said() {
    let opts = FitOptions::default();
    assert!(
        !can_stream(96, 64, &opts),
        "a size that is not a power of two"
    );
    let texel = FitOptions {
        objective: mipfit_core::fit::Objective::Texel,
        ..opts
    };
    assert!(
        !can_stream(64, 64, &texel),
        "the init table samples the whole level"
    );
    assert!(can_stream(
        64,
        64,
        &FitOptions {
            init: mipfit_core::fit::InitMode::Toksvig,
            ..texel
        }
    ));
    assert_eq!(band_rows(16384, 16384, 1 << 20), 64);
    assert_eq!(band_rows(1000, 8, 1 << 20), 8, "at most the height");
    assert_eq!(band_rows(1 << 22, 8, 1 << 20), 1, "at least one row");
    assert_eq!(band_rows(64, 64, 64 * 48), 32, "a power of two");
}

/// The anisotropic fit band by band: the chain as stored (sharpness of `α_b`), the
/// anisotropy maps (directions made consistent across the bands' seams) and the metadata.
#[test]
fn anisotropic_bands_give_the_whole_chain_bit_for_bit() {
    use mipfit_core::aniso::{build_chain_aniso, build_chain_aniso_streamed, AnisoOptions};
    // Grooves under a noise of directions: anisotropic footprints of both signs.
    let mut m = lobe_map(
        &Pattern::Grooves {
            period: 6.0,
            tilt_deg: 30.0,
        },
        64,
        32,
        64.0,
        1.0,
    );
    let noise = map(64, 32);
    for (l, n) in m.lobes.iter_mut().zip(&noise.lobes) {
        let v = [l.n[0] + 0.3 * n.n[0], l.n[1] + 0.3 * n.n[1], l.n[2]];
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        l.n = [v[0] / len, v[1] / len, v[2] / len];
    }
    let opts = FitOptions {
        brdf: Brdf::Ggx,
        ..FitOptions::default()
    };
    let aopts = AnisoOptions::default();
    let (mut reference, _, _) = build_chain_aniso(m.clone(), &opts, &aopts, &|_| {});
    mipfit_core::distant::record(&mut reference, mipfit_core::distant::DEFAULT_TOLERANCE);
    let maps = reference.aniso.as_ref().unwrap();
    assert!(
        maps[2].texels.iter().any(|a| a.s > 0.0 && a.d[0] < 0.0)
            && maps[2].texels.iter().any(|a| a.s > 0.0 && a.d[0] > 0.0),
        "directions of both signs to make consistent"
    );
    let n = mipfit_core::level_count(64, 32) as usize;
    for band in [1, 4, 32] {
        let mut levels: Vec<Vec<Lobe>> = vec![Vec::new(); n];
        let mut aniso: Vec<Vec<mipfit_core::aniso::Aniso>> = vec![Vec::new(); n];
        let (done, reports) = build_chain_aniso_streamed::<Infallible>(
            64,
            32,
            &opts,
            &aopts,
            band,
            mipfit_core::distant::DEFAULT_TOLERANCE,
            &mut |y0, rows| Ok(m.lobes[(y0 * 64) as usize..((y0 + rows) * 64) as usize].to_vec()),
            &mut |level, rows| {
                levels[level as usize].extend_from_slice(rows);
                Ok(())
            },
            &mut |level, rows| {
                aniso[level as usize].extend_from_slice(rows);
                Ok(())
            },
            &|_| {},
        )
        .unwrap();
        assert_eq!(reports.len(), n - 1);
        let chain = ParamChain {
            levels: levels
                .into_iter()
                .enumerate()
                .map(|(l, lobes)| LobeMap {
                    width: mipfit_core::level_size(64, l as u32),
                    height: mipfit_core::level_size(32, l as u32),
                    lobes,
                })
                .collect(),
            info: done.info,
            aniso: None,
        };
        same(&reference, &chain, &format!("aniso, bands of {band}"));
        for (l, (a, b)) in maps.iter().zip(&aniso).enumerate() {
            assert_eq!(
                &a.texels, b,
                "aniso, bands of {band}: anisotropy of level {l}"
            );
        }
    }
}
