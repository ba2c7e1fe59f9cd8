//! The image measure (SPEC §8) on a procedural bumpy map: mipfit's fitted chain against the
//! linear baseline (what a GPU's trilinear filter of normals and powers gives), in the sampled
//! mode, where every engine is.

use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::{build_chain, FitOptions, Method};
use mipfit_render::image_measure::{measure_images, ImageMode, ImageOptions, Storage};

/// Bumps of period 8 at p = 64, 64², the default scene (float storage). Measured (default
/// objective): fit relative RMSE 0.342, shimmer 0.091; linear 0.680, 0.191 (tsl mode: fit
/// 0.211 / 0.034, linear 0.519 / 0.097). The assertions keep a margin of 1.25× on both figures.
#[test]
fn the_fit_beats_the_linear_baseline_in_the_sampled_mode() {
    let map = lobe_map(&Pattern::Bumps { period: 8.0 }, 64, 64, 64.0, 1.0);
    let fit = build_chain(&map, &FitOptions::default(), &|_| {}).0;
    let linear = build_chain(
        &map,
        &FitOptions {
            method: Method::Linear,
            ..FitOptions::default()
        },
        &|_| {},
    )
    .0;
    let opts = ImageOptions {
        storages: vec![Storage::Float],
        ..ImageOptions::default()
    };
    let r = measure_images(&map, &[&fit.levels, &linear.levels], &opts);
    let (f, l) = (
        r.chains[0].figures(0, ImageMode::Sampled),
        r.chains[1].figures(0, ImageMode::Sampled),
    );
    eprintln!("sampled: fit {f:?}, linear {l:?}");
    eprintln!(
        "tsl: fit {:?}, linear {:?}",
        r.chains[0].figures(0, ImageMode::Tsl),
        r.chains[1].figures(0, ImageMode::Tsl)
    );
    assert!(l.rmse > 1.25 * f.rmse, "rmse: fit {f:?}, linear {l:?}");
    assert!(
        l.shimmer > 1.25 * f.shimmer,
        "shimmer: fit {f:?}, linear {l:?}"
    );
}

/// The default objective (`Objective::Sampled`: the box-filtered normal, the sharpness fitted)
/// against the patent's per-texel optimum (`Objective::Texel`), GGX, on the grooves of the
/// standard patterns (two slopes per period: footprints whose per-texel optimum sits on one
/// slope and flips from texel to texel), 64², the default GGX scene (float storage).
/// Measured: relative RMSE sampled 0.132 vs 0.158 (0.84×), tsl 0.032 vs 0.052 (0.61×); the
/// assertion asks for below 0.9× in both modes.
#[test]
fn the_sampled_objective_beats_the_per_texel_optimum_where_the_sampler_blends_it() {
    use mipfit_core::procedural::standard_patterns;
    use mipfit_core::{Brdf, Named, Objective};
    let grooves = standard_patterns()
        .into_iter()
        .find(|p| p.name() == "grooves")
        .expect("the standard patterns have grooves");
    let map = lobe_map(&grooves, 64, 64, 64.0, 1.0);
    let fit = |objective| {
        let opts = FitOptions {
            brdf: Brdf::Ggx,
            objective,
            ..FitOptions::default()
        };
        build_chain(&map, &opts, &|_| {}).0
    };
    let (sampled, texel) = (fit(Objective::Sampled), fit(Objective::Texel));
    assert_eq!(
        sampled.info.extra,
        vec![(
            "objective".to_string(),
            Objective::Sampled.name().to_string()
        )]
    );
    let opts = ImageOptions {
        storages: vec![Storage::Float],
        ..ImageOptions::for_brdf(Brdf::Ggx)
    };
    let r = measure_images(&map, &[&sampled.levels, &texel.levels], &opts);
    for mode in [ImageMode::Sampled, ImageMode::Tsl] {
        let (s, t) = (r.chains[0].figures(0, mode), r.chains[1].figures(0, mode));
        eprintln!("{mode:?}: sampled objective {s:?}, texel objective {t:?}");
        assert!(s.rmse < 0.9 * t.rmse, "{mode:?}: {s:?} vs {t:?}");
    }
}
