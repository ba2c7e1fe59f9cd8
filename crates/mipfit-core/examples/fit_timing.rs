//! Quick timing of the fit on procedural maps: `cargo run --release -p mipfit-core --example fit_timing -- 256`.
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::{build_chain, FitOptions, Method};
use std::time::Instant;

fn main() {
    let size: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let power: f32 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(64.0);
    for pat in mipfit_core::procedural::standard_patterns() {
        let map = lobe_map(&pat, size, size, power, 1.0);
        let t = Instant::now();
        let (_, rep) = build_chain(&map, &FitOptions::default(), &|_| {});
        let fit_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let _ = build_chain(
            &map,
            &FitOptions {
                method: Method::Toksvig,
                ..Default::default()
            },
            &|_| {},
        );
        let tok_s = t.elapsed().as_secs_f64();
        println!(
            "{:8} {size}² p={power}: fit {fit_s:.3}s toksvig {tok_s:.4}s",
            pat.name()
        );
        for r in &rep {
            println!("  L{:2} {:4}x{:<4} rel mean {:.4} max {:.4} iters {:.1} evals {:.1} nc {} table {}", r.level, r.width, r.height, r.mean_relative_error, r.max_relative_error, r.mean_iterations, r.mean_evaluations, r.not_converged, r.table_entries);
        }
        let _ = Pattern::Bumps { period: 1.0 };
    }
}
