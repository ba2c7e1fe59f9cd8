use mipfit_cli::quality::{data_dir, entries, level0};
use mipfit_core::aniso::{alpha_t, fit_texel_aniso, tangent_of_direction, AnisoOptions};
use mipfit_core::error::ggx::GgxProblem;
use mipfit_core::error::{ErrorIntegral, QuadratureOptions, TexelError};
use mipfit_core::footprint::LevelPlan;
use mipfit_core::model::ggx::{alpha_of_sharpness, ndf_aniso};
use mipfit_core::model::{Ggx, LobeModel};
use mipfit_core::target::{Source, TargetLevel};
use mipfit_core::{build_chain, Brdf, FitOptions};
fn brute(
    comps: &[mipfit_core::target::Comp],
    n: [f64; 3],
    t: [f64; 3],
    at: f64,
    ab: f64,
    k: f64,
) -> (f64, f64) {
    let b = [
        n[1] * t[2] - n[2] * t[1],
        n[2] * t[0] - n[0] * t[2],
        n[0] * t[1] - n[1] * t[0],
    ];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (nt, np) = (4000, 2000);
    let (mut e, mut tt) = (0.0, 0.0);
    for i in 0..nt {
        let u = (i as f64 + 0.5) / nt as f64;
        let z = 1.0 - u * u; // graded to pole
        let dz = 2.0 * u / nt as f64;
        let r = (1.0 - z * z).max(0.0).sqrt();
        for j in 0..np {
            let phi = (j as f64 + 0.5) * std::f64::consts::TAU / np as f64;
            let h = [r * phi.cos(), r * phi.sin(), z];
            let tv: f64 = comps
                .iter()
                .map(|c| c.c * Ggx::kernel(dot(c.n, h), c.p))
                .sum();
            let f = k * ndf_aniso(dot(t, h), dot(b, h), dot(n, h), at, ab);
            e += (tv - f) * (tv - f) * dz;
            tt += tv * tv * dz;
        }
    }
    let w = std::f64::consts::TAU / np as f64;
    (e * w, tt * w)
}
fn main() {
    let name = std::env::args()
        .nth(1)
        .unwrap_or("lantern+roughness".into());
    let level: u32 = std::env::args()
        .nth(2)
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let e = entries().into_iter().find(|e| e.name == name).unwrap();
    let l0 = level0(&e, &data_dir()).unwrap();
    let chain = build_chain(
        &l0,
        &FitOptions {
            brdf: Brdf::Ggx,
            ..FitOptions::default()
        },
        &|_| {},
    )
    .0;
    if std::env::var("WHOLE").is_ok() {
        let mut an = chain.clone();
        mipfit_core::aniso::fit_anisotropy(&mut an, &AnisoOptions::default(), &|_| {});
        let maps = an.aniso.as_ref().unwrap();
        let m = &maps[level as usize];
        let n_t = m.texels.len();
        let picks: Vec<usize> = (0..24)
            .map(|k| ((k as f64 + 0.5) * n_t as f64 / 24.0) as usize)
            .collect();
        for i in picks {
            let a = m.texels[i];
            let (li, la) = (
                chain.levels[level as usize].lobes[i],
                an.levels[level as usize].lobes[i],
            );
            if a.s > 0.0 || li != la {
                println!(
                    "texel {i}: s {:.3} d {:?} p {} -> {} n {:?} -> {:?}",
                    a.s, a.d, li.p, la.p, li.n, la.n
                );
            }
        }
        let opts = mipfit_core::eval::EvalOptions {
            brdf: Brdf::Ggx,
            max_texels: 24,
            ..Default::default()
        };
        let sc = mipfit_core::eval::evaluate_chains_aniso(
            &l0,
            &[&chain.levels, &an.levels, &an.levels],
            &[None, an.aniso.as_deref(), None],
            &opts,
        );
        for s in &sc {
            println!(
                "L{} fit {:.4e} aniso {:.4e} aniso-levels-as-iso {:.4e}",
                s.level,
                s.mean_relative_error[0],
                s.mean_relative_error[1],
                s.mean_relative_error[2]
            );
        }
        return;
    }
    let mut prev = None;
    for lv in 1..=level {
        let plan = LevelPlan::new(l0.width, l0.height, lv);
        let src = match (&prev, plan.source_level) {
            (Some(t), s) if s > 0 => Source::Level(t),
            _ => Source::Level0(&l0),
        };
        let tl = TargetLevel::build::<Ggx>(&plan, src);
        if lv == level {
            let n_t = tl.len();
            let picks: Vec<usize> = (0..24)
                .map(|k| ((k as f64 + 0.5) * n_t as f64 / 24.0) as usize)
                .collect();
            for i in picks {
                let comps = tl.get(i);
                let l = chain.levels[lv as usize].lobes[i];
                let prob =
                    GgxProblem::new(&comps, ErrorIntegral::Eq4, QuadratureOptions::default());
                let n = {
                    let v = [l.n[0] as f64, l.n[1] as f64, l.n[2] as f64];
                    let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    [v[0] / s, v[1] / s, v[2] / s]
                };
                let f = fit_texel_aniso(&prob, n, l.p as f64, l.k as f64, &AnisoOptions::default());
                if f.aniso.s == 0.0 {
                    continue;
                }
                let ab = alpha_of_sharpness(f.p);
                let at = alpha_t(ab, f.aniso.s as f64);
                let t =
                    tangent_of_direction(n, [f.aniso.d[0] as f64, f.aniso.d[1] as f64]).unwrap();
                let ai = alpha_of_sharpness(l.p as f64);
                let q_iso = prob.aniso_error(n, t, ai, ai, l.k as f64);
                let q_an = prob.aniso_error(n, t, at, ab, l.k as f64);
                let (b_iso, tt) = brute(&comps, n, t, ai, ai, l.k as f64);
                let (b_an, _) = brute(&comps, n, t, at, ab, l.k as f64);
                let a = prob.target_energy();
                println!("texel {i}: comps {} nz {:.3} α {:.3} → α_b {:.3} s {:.2} α_t {:.3} | quad iso {:.4} an {:.4} | brute iso {:.4} an {:.4} (∫T² quad {:.4e} brute {:.4e}) minα {:.4}", comps.len(), n[2], ai, ab, f.aniso.s, at, q_iso/a, q_an/a, b_iso/tt, b_an/tt, a, tt, comps.iter().map(|c| alpha_of_sharpness(c.p)).fold(1.0, f64::min));
            }
        }
        prev = Some(tl);
    }
}
#[allow(dead_code)]
fn unused() {}
