//! The fit is within 1% of a brute-force optimum on small footprints (issue: "Quality").
//!
//! Brute force: a dense search over the normal (a grid on the tangent plane of the mean
//! normal, ±0.7 rad) and the power (log grid 0.5 … 20 000), refined three times around the best
//! point, each candidate scored with a dense quadrature (16×16 nodes per product, 48×64 on the
//! hemisphere), i.e. not the fitter's own node counts. The GGX cases do the same with the GGX
//! error ([`mipfit_core::error::ggx::GgxProblem`]) at 32 × 32 nodes per patch.

use mipfit_core::error::ggx::GgxProblem;
use mipfit_core::error::quadrature::frame;
use mipfit_core::error::{ErrorIntegral, QuadratureOptions, TexelError, TexelProblem};
use mipfit_core::fit::bfgs::BfgsOptions;
use mipfit_core::fit::footprint_starts;
use mipfit_core::fit::texel::{fit_texel, KMode};
use mipfit_core::footprint::FootprintStats;
use mipfit_core::model::{Ggx, LobeModel};
use mipfit_core::target::Comp;
use mipfit_core::Lobe;

fn unit(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / l, v[1] / l, v[2] / l]
}

fn brute_force<P: TexelError>(prob: &P, center: [f64; 3]) -> f64 {
    let (e1, e2) = frame(center);
    let err = |u: f64, v: f64, lp: f64| {
        let n = unit([
            center[0] + u * e1[0] + v * e2[0],
            center[1] + u * e1[1] + v * e2[1],
            center[2] + u * e1[2] + v * e2[2],
        ]);
        prob.moments(n, lp.exp(), [[0.0; 3]; 2]).error(1.0)
    };
    let (mut bu, mut bv, mut bp, mut best) = (0.0, 0.0, 1.0f64.ln(), f64::INFINITY);
    let (mut ru, mut rp) = (0.7, ((20000.0f64).ln() - (0.5f64).ln()) / 2.0);
    let mut cp = ((20000.0f64).ln() + (0.5f64).ln()) / 2.0;
    let (mut cu, mut cv) = (0.0, 0.0);
    for _round in 0..4 {
        let n = 14;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let u = cu + ru * (2.0 * i as f64 / n as f64 - 1.0);
                    let v = cv + ru * (2.0 * j as f64 / n as f64 - 1.0);
                    let lp = cp + rp * (2.0 * k as f64 / n as f64 - 1.0);
                    let e = err(u, v, lp);
                    if e < best {
                        best = e;
                        (bu, bv, bp) = (u, v, lp);
                    }
                }
            }
        }
        (cu, cv, cp) = (bu, bv, bp);
        ru *= 0.25;
        rp *= 0.25;
    }
    best
}

fn stats_of(lobes: &[Lobe]) -> FootprintStats {
    let mut s = FootprintStats::default();
    for l in lobes {
        s.add_scaled(&FootprintStats::of_lobe(l), 1.0 / lobes.len() as f64);
    }
    s
}

fn check(lobes: &[Lobe]) {
    let comps: Vec<Comp> = lobes
        .iter()
        .map(|l| Comp {
            n: [l.n[0] as f64, l.n[1] as f64, l.n[2] as f64],
            p: l.p as f64,
            c: (l.k * l.p) as f64 / lobes.len() as f64,
        })
        .collect();
    let dense = QuadratureOptions {
        lobe: (16, 16),
        hemisphere: (48, 64),
    };
    let exact = TexelProblem::new(&comps, ErrorIntegral::Eq4, dense);
    let fitter = TexelProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
    let s = stats_of(lobes);
    // The starts the fitter offers every texel (without the table and the level below).
    let starts = footprint_starts::<mipfit_core::model::BlinnPhong>(&s, &fitter);
    let fit = fit_texel(&fitter, &starts, KMode::Fixed(1.0), &BfgsOptions::default());
    let fit_err = exact.moments(fit.n, fit.p, [[0.0; 3]; 2]).error(1.0);
    let center = unit(s.n_mean);
    let best = brute_force(&exact, center);
    let a = exact.target_energy();
    eprintln!(
        "fit {:.6} brute {:.6} (relative to ∫T²: {:.4} / {:.4})",
        fit_err,
        best,
        fit_err / a,
        best / a
    );
    assert!(
        fit_err <= best * 1.01 + 1e-9 * a,
        "fit error {fit_err} > 1.01 × brute-force {best}"
    );
}

fn lobe(n: [f64; 3], p: f32) -> Lobe {
    let n = unit(n);
    Lobe {
        n: [n[0] as f32, n[1] as f32, n[2] as f32],
        k: 1.0,
        p,
    }
}

#[test]
fn two_by_two_stripes_footprint() {
    check(&[
        lobe([0.4, 0.0, 1.0], 64.0),
        lobe([-0.4, 0.0, 1.0], 64.0),
        lobe([0.4, 0.0, 1.0], 64.0),
        lobe([-0.4, 0.0, 1.0], 64.0),
    ]);
}

#[test]
fn two_by_two_mixed_roughness() {
    check(&[
        lobe([0.1, 0.05, 1.0], 400.0),
        lobe([-0.15, 0.0, 1.0], 20.0),
        lobe([0.0, 0.2, 1.0], 100.0),
        lobe([0.05, -0.1, 1.0], 8.0),
    ]);
}

#[test]
fn four_by_four_bump() {
    let mut v = Vec::new();
    for y in 0..4 {
        for x in 0..4 {
            let (dx, dy) = (x as f64 - 1.5, y as f64 - 1.5);
            v.push(lobe([dx * 0.15, dy * 0.15, 1.0], 200.0));
        }
    }
    check(&v);
}

#[test]
fn two_by_two_sharp_and_broad() {
    check(&[
        lobe([0.0, 0.0, 1.0], 5000.0),
        lobe([0.3, 0.0, 1.0], 5000.0),
        lobe([0.0, 0.3, 1.0], 4.0),
        lobe([-0.2, -0.2, 1.0], 50.0),
    ]);
}

/// The GGX fit of a footprint against the brute-force optimum of the GGX error (dense nodes).
fn check_ggx(lobes: &[Lobe]) {
    let comps: Vec<Comp> = lobes
        .iter()
        .map(|l| Comp {
            n: [l.n[0] as f64, l.n[1] as f64, l.n[2] as f64],
            p: l.p as f64,
            c: Ggx::amplitude(1.0 / lobes.len() as f64, l.k as f64, l.p as f64),
        })
        .collect();
    let exact = GgxProblem::with_nodes(&comps, ErrorIntegral::Eq4, (32, 32), (24, 32));
    let fitter = Ggx::problem(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
    let s = stats_of(lobes);
    let starts = footprint_starts::<Ggx>(&s, &fitter);
    let fit = fit_texel(&fitter, &starts, KMode::Fixed(1.0), &BfgsOptions::default());
    let fit_err = exact.moments(fit.n, fit.p, [[0.0; 3]; 2]).error(1.0);
    let best = brute_force(&exact, unit(s.n_mean));
    let a = exact.target_energy();
    eprintln!(
        "GGX fit {:.6} brute {:.6} (relative to ∫T²: {:.5} / {:.5}; ratio {:.4})",
        fit_err,
        best,
        fit_err / a,
        best / a,
        fit_err / best
    );
    assert!(
        fit_err <= best * 1.01 + 1e-9 * a,
        "GGX fit error {fit_err} > 1.01 × brute-force {best}"
    );
}

#[test]
fn ggx_two_by_two_stripes_footprint() {
    check_ggx(&[
        lobe([0.4, 0.0, 1.0], 64.0),
        lobe([-0.4, 0.0, 1.0], 64.0),
        lobe([0.4, 0.0, 1.0], 64.0),
        lobe([-0.4, 0.0, 1.0], 64.0),
    ]);
}

#[test]
fn ggx_two_by_two_mixed_roughness() {
    check_ggx(&[
        lobe([0.1, 0.05, 1.0], 400.0),
        lobe([-0.15, 0.0, 1.0], 20.0),
        lobe([0.0, 0.2, 1.0], 100.0),
        lobe([0.05, -0.1, 1.0], 8.0),
    ]);
}

#[test]
fn ggx_four_by_four_bump() {
    let mut v = Vec::new();
    for y in 0..4 {
        for x in 0..4 {
            let (dx, dy) = (x as f64 - 1.5, y as f64 - 1.5);
            v.push(lobe([dx * 0.15, dy * 0.15, 1.0], 200.0));
        }
    }
    check_ggx(&v);
}

#[test]
fn ggx_two_by_two_sharp_and_broad() {
    check_ggx(&[
        lobe([0.0, 0.0, 1.0], 2000.0),
        lobe([0.3, 0.0, 1.0], 2000.0),
        lobe([0.0, 0.3, 1.0], 4.0),
        lobe([-0.2, -0.2, 1.0], 50.0),
    ]);
}
