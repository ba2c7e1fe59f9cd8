use mipfit_cli::quality::{data_dir, entries, image_options, level0};
use mipfit_cli::scores::baseline_chains;
use mipfit_core::aniso::{fit_anisotropy, AnisoOptions};
use mipfit_core::{build_chain, Brdf, FitOptions};
use mipfit_render::image_measure::{measure_chains, ImageMode, MeasuredChain};
fn main() {
    let want: Vec<String> = std::env::args().skip(1).collect();
    let data = data_dir();
    for e in entries() {
        if !want.is_empty() && !want.iter().any(|w| e.name.contains(w.as_str())) {
            continue;
        }
        let l0 = level0(&e, &data).unwrap();
        let opts = FitOptions {
            brdf: Brdf::Ggx,
            ..FitOptions::default()
        };
        let t = std::time::Instant::now();
        let iso = build_chain(&l0, &opts, &|_| {}).0;
        let t_iso = t.elapsed().as_secs_f64();
        let mut an = iso.clone();
        let t = std::time::Instant::now();
        let me: usize = std::env::var("ME")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(60);
        let reps = fit_anisotropy(
            &mut an,
            &AnisoOptions {
                max_evaluations: me,
                ..AnisoOptions::default()
            },
            &|_| {},
        );
        for r in &reps {
            eprintln!(
                "  L{} {:.3} ev {:.0}",
                r.level,
                r.mean_relative_error / r.mean_relative_error_iso.max(1e-300),
                r.mean_evaluations
            );
        }
        let t_an = t.elapsed().as_secs_f64();
        let base = baseline_chains(&l0, Brdf::Ggx);
        let mut chains = vec![MeasuredChain::of(&iso), MeasuredChain::of(&an)];
        chains.extend(base.iter().map(|(_, c)| MeasuredChain::of(c)));
        let r = measure_chains(&l0, &chains, &image_options(Brdf::Ggx));
        let names: Vec<String> = ["fit", "aniso"]
            .iter()
            .map(|s| s.to_string())
            .chain(base.iter().map(|(m, _)| format!("{m:?}")))
            .collect();
        let frac: f64 =
            reps.iter().map(|r| r.anisotropic_fraction).sum::<f64>() / reps.len() as f64;
        println!(
            "{}: iso fit {:.2}s aniso +{:.2}s frac {:.2}",
            e.name, t_iso, t_an, frac
        );
        for mode in [ImageMode::Sampled, ImageMode::Tsl] {
            let v: Vec<String> = r
                .chains
                .iter()
                .zip(&names)
                .map(|(c, n)| {
                    let f = c.figures(0, mode);
                    format!("{n} {:.4}/{:.4}", f.rmse, f.shimmer)
                })
                .collect();
            println!("  {mode:?}: {}", v.join("  "));
        }
    }
}
