//! A GGX chain of procedural maps scores at or below every GGX baseline at every level, by the
//! independent estimator (`mipfit_core::eval`), and its stored values are `α`.

use mipfit_core::eval::{evaluate_chains, EvalOptions};
use mipfit_core::lobe::power_from_roughness;
use mipfit_core::model::{Ggx, LobeModel};
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::random::hash01;
use mipfit_core::{build_chain, Brdf, FitOptions, LobeMap, Named};

fn check(map: &LobeMap) {
    let fit = FitOptions {
        brdf: Brdf::Ggx,
        ..FitOptions::default()
    };
    let (chain, _) = build_chain(map, &fit, &|_| {});
    assert_eq!(chain.info.brdf, Brdf::Ggx);
    let baselines: Vec<_> = Ggx::BASELINES
        .iter()
        .map(|&m| {
            let o = FitOptions { method: m, ..fit };
            build_chain(map, &o, &|_| {}).0
        })
        .collect();
    let mut all: Vec<&[LobeMap]> = vec![&chain.levels];
    all.extend(baselines.iter().map(|c| c.levels.as_slice()));
    let opts = EvalOptions {
        brdf: Brdf::Ggx,
        max_texels: 32,
        ..EvalOptions::default()
    };
    let scores = evaluate_chains(map, &all, &opts);
    for s in &scores {
        let fit = s.mean_relative_error[0];
        let row: Vec<String> = Ggx::BASELINES
            .iter()
            .enumerate()
            .map(|(j, m)| format!("{} {:.5}", m.name(), s.mean_relative_error[j + 1]))
            .collect();
        eprintln!("level {}: fit {fit:.5} | {}", s.level, row.join(", "));
        for (j, m) in Ggx::BASELINES.iter().enumerate() {
            let b = s.mean_relative_error[j + 1];
            // The estimator's own noise is far below 0.2 % of these errors.
            assert!(
                fit <= b * 1.002 + 1e-7,
                "level {}: fit {fit} above {} {b}",
                s.level,
                m.name()
            );
        }
    }
    for level in &chain.levels[1..] {
        for l in &level.lobes {
            let a = Brdf::Ggx.stored_value(l.p);
            assert!(a > 0.0 && a <= 1.0 && l.n[2] > 0.0);
        }
    }
}

#[test]
fn ggx_chain_of_noise_with_mixed_roughness_beats_every_baseline() {
    let mut map = lobe_map(
        &Pattern::Noise {
            period: 8.0,
            tilt_deg: 25.0,
            octaves: 3,
            seed: 11,
        },
        32,
        32,
        1.0,
        1.0,
    );
    for (i, l) in map.lobes.iter_mut().enumerate() {
        let rho = 0.15 + 0.6 * hash01(i as u64 ^ 0x5eed);
        l.p = power_from_roughness(rho) as f32;
    }
    check(&map);
}

#[test]
fn ggx_chain_of_stripes_beats_every_baseline() {
    let map = lobe_map(
        &Pattern::Stripes {
            period: 8.0,
            tilt_deg: 30.0,
        },
        32,
        16,
        power_from_roughness(0.3) as f32,
        1.0,
    );
    check(&map);
}
