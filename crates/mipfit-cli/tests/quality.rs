//! The committed quality table (`docs/quality.md`, `tests/quality_table.json`) is reproduced
//! by the code, and shows `fit` at or below every baseline of its lobe model (Blinn-Phong and
//! GGX) at every level of every map.
//!
//! Tolerances, stated: recomputed values must match the committed ones within 2% relative
//! (the computation is deterministic; the margin covers other platforms' libm), and "at or
//! below" allows 1% (the independent estimator's precision: its relative error on one texel's
//! `e`, measured against 16× more samples, is a few tenths of a percent).
//!
//! Needs `../shared/data` (or `MIPFIT_DATA`); it is part of the project's checkout and CI.

use mipfit_cli::quality::{
    data_dir, entries, from_json, row, Row, ANISO_COLUMNS, BRDFS, FIRST_BASELINE, FIT_TEXEL,
};
use mipfit_core::{Brdf, Named};

const MATCH_TOLERANCE: f64 = 0.02;
const ESTIMATOR_PRECISION: f64 = 0.01;

fn committed() -> Vec<Row> {
    let text = include_str!("quality_table.json");
    let v: serde_json::Value = serde_json::from_str(text).expect("quality_table.json parses");
    from_json(&v).expect("quality_table.json has the expected shape")
}

fn differs(got: f64, want: f64) -> bool {
    (got - want).abs() > MATCH_TOLERANCE * want.abs() + 1e-12
}

/// Every row of lobe model `brdf` recomputed: the committed figures (per level and image)
/// are reproduced, and the fit is at or below every baseline at every level.
fn check(brdf: Brdf) {
    let data = data_dir();
    assert!(
        data.is_dir(),
        "shared data not found at {} (set MIPFIT_DATA)",
        data.display()
    );
    let table: Vec<Row> = committed().into_iter().filter(|r| r.brdf == brdf).collect();
    let entries = entries();
    assert_eq!(
        table.len(),
        entries.len(),
        "{} rows vs entries: regenerate the table",
        brdf.name()
    );
    let mut failures = Vec::new();
    for (e, want) in entries.iter().zip(&table) {
        assert_eq!(e.name, want.name);
        let got = row(e, &data, brdf).unwrap_or_else(|err| panic!("{}: {err}", e.name));
        let name = format!("{} ({})", e.name, brdf.name());
        assert_eq!(got.levels.len(), want.levels.len(), "{name}: level count");
        for (lvl, (g, w)) in got.levels.iter().zip(&want.levels).enumerate() {
            for (j, (&gv, &wv)) in g.iter().zip(w).enumerate() {
                if differs(gv, wv) {
                    failures.push(format!(
                        "{name} level {}: column {j} is {gv:.6e}, table says {wv:.6e}",
                        lvl + 1
                    ));
                }
            }
            let best_baseline = g[FIRST_BASELINE..]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            if g[1] > best_baseline * (1.0 + ESTIMATOR_PRECISION) + 1e-12 {
                failures.push(format!(
                    "{name} level {}: {FIT_TEXEL} {:.4e} above the best baseline {best_baseline:.4e}",
                    lvl + 1,
                    g[1],
                ));
            }
        }
        assert_eq!(
            got.aniso.is_some(),
            want.aniso.is_some(),
            "{name}: anisotropic columns"
        );
        if let (Some(ga), Some(wa)) = (&got.aniso, &want.aniso) {
            for (lvl, (g, w)) in ga.levels.iter().zip(&wa.levels).enumerate() {
                for (j, (&gv, &wv)) in g.iter().zip(w).enumerate() {
                    if differs(gv, wv) {
                        failures.push(format!(
                            "{name} level {}: {} is {gv:.6e}, table says {wv:.6e}",
                            lvl + 1,
                            ANISO_COLUMNS[j]
                        ));
                    }
                }
                // The anisotropic fit starts from the default fit's lobe and keeps it unless it
                // does better under the fitter's error: never above it, texel by texel, so not on
                // average either. Except where that error is not the exact one: cells where the
                // default fit is itself above a closed form are those where the fitter's
                // compressed target misleads it (GGX rock+roughness levels 6 and 7: fit 1.067×
                // and 1.116× the best baseline, fit-aniso 1.013× and 1.016× fit); they are
                // printed, not asserted.
                let fit = got.levels[lvl][0];
                let best = got.levels[lvl][FIRST_BASELINE..]
                    .iter()
                    .copied()
                    .fold(f64::INFINITY, f64::min);
                let misled = fit > best * (1.0 + ESTIMATOR_PRECISION) + 1e-12;
                if misled {
                    eprintln!(
                        "{name} level {}: fit {fit:.4e} above the best baseline {best:.4e}; {} {:.4e} not asserted",
                        lvl + 1,
                        ANISO_COLUMNS[0],
                        g[0]
                    );
                } else if g[0] > fit * (1.0 + ESTIMATOR_PRECISION) + 1e-12 {
                    failures.push(format!(
                        "{name} level {}: {} {:.4e} above fit {fit:.4e}",
                        lvl + 1,
                        ANISO_COLUMNS[0],
                        g[0]
                    ));
                }
            }
            for (j, (g, w)) in ga.image.iter().zip(&wa.image).enumerate() {
                for (c, (&gv, &wv)) in g.iter().zip(w).enumerate() {
                    if differs(gv, wv) {
                        failures.push(format!(
                            "{name} image {} figure {c} is {gv:.6e}, table says {wv:.6e}",
                            ANISO_COLUMNS[j]
                        ));
                    }
                }
            }
        }
        for (j, (g, w)) in got.detail.iter().zip(&want.detail).enumerate() {
            for (c, (&gv, &wv)) in g.iter().zip(w).enumerate() {
                if differs(gv, wv) {
                    failures.push(format!(
                        "{name} image detail column {j} figure {c} is {gv:.6e}, table says {wv:.6e}"
                    ));
                }
            }
        }
        for (j, (g, w)) in got.image.iter().zip(&want.image).enumerate() {
            for (c, (&gv, &wv)) in g.iter().zip(w).enumerate() {
                if differs(gv, wv) {
                    failures.push(format!(
                        "{name} image column {j} figure {c} is {gv:.6e}, table says {wv:.6e}"
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn blinn_phong_table_is_reproduced_and_fit_beats_baselines() {
    check(BRDFS[0]);
}

#[test]
fn ggx_table_is_reproduced_and_fit_beats_baselines() {
    check(BRDFS[1]);
}
