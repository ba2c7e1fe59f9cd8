use mipfit_core::error::{ErrorIntegral, QuadratureOptions, TexelProblem};
use mipfit_core::footprint::LevelPlan;
use mipfit_core::procedural::{lobe_map, Pattern};
use mipfit_core::target::{Source, TargetLevel};
fn main() {
    let map = lobe_map(
        &Pattern::Stripes {
            period: 16.0,
            tilt_deg: 30.0,
        },
        64,
        64,
        64.0,
        1.0,
    );
    let mut t = TargetLevel::build(&LevelPlan::new(64, 64, 1), Source::Level0(&map));
    for l in 2..=4 {
        t = TargetLevel::build(&LevelPlan::new(64, 64, l), Source::Level(&t));
    }
    let comps = t.get(0);
    println!("{} comps: {:?}", comps.len(), &comps[..comps.len().min(20)]);
    let prob = TexelProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
    let a = prob.target_energy();
    for p in [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0] {
        for nx in [0.0, 0.3, 0.45] {
            let n = [nx, 0.0, (1.0f64 - nx * nx).sqrt()];
            let m = prob.moments(n, p, [[1.0, 0.0, 0.0], [0.0; 3]]);
            println!(
                "p {p} nx {nx}: rel {:.4} g {:?}",
                m.error(1.0) / a,
                m.gradient(1.0).map(|g| g / a)
            );
        }
    }
}
