//! The image measure (SPEC §8) on a procedural bumpy map: mipfit's fitted chain against the
//! linear baseline (what a GPU's trilinear filter of normals and powers gives), in the sampled
//! mode, where every engine is.

use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::{build_chain, FitOptions, Method};
use mipfit_render::image_measure::{measure_images, ImageMode, ImageOptions, Storage};

/// Bumps of period 8 at p = 64, 64², the default scene (float storage). Measured: fit relative
/// RMSE 0.367, shimmer 0.070; linear 0.680, 0.191 (tsl mode: fit 0.305 / 0.049, linear 0.519 /
/// 0.097). The assertions keep a margin of 1.25× on both figures.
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
