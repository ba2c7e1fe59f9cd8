//! The committed quality table (`docs/quality.md`, `tests/quality_table.json`) is reproduced
//! by the code, and shows `fit` at or below Toksvig and vMF at every level of every map.
//!
//! Tolerances, stated: recomputed values must match the committed ones within 2% relative
//! (the computation is deterministic; the margin covers other platforms' libm), and "at or
//! below" allows 1% (the independent estimator's precision: its relative error on one texel's
//! `e`, measured against 16× more samples, is a few tenths of a percent).
//!
//! Needs `../shared/data` (or `MIPFIT_DATA`); it is part of the project's checkout and CI.

use mipfit_cli::quality::{data_dir, entries, from_json, row, Row};

const MATCH_TOLERANCE: f64 = 0.02;
const ESTIMATOR_PRECISION: f64 = 0.01;

fn committed() -> Vec<Row> {
    let text = include_str!("quality_table.json");
    let v: serde_json::Value = serde_json::from_str(text).expect("quality_table.json parses");
    from_json(&v).expect("quality_table.json has the expected shape")
}

#[test]
fn quality_table_is_reproduced_and_fit_beats_baselines() {
    let data = data_dir();
    assert!(
        data.is_dir(),
        "shared data not found at {} (set MIPFIT_DATA)",
        data.display()
    );
    let table = committed();
    let entries = entries();
    assert_eq!(
        table.len(),
        entries.len(),
        "table rows vs entries: regenerate the table"
    );
    let mut failures = Vec::new();
    for (e, want) in entries.iter().zip(&table) {
        assert_eq!(e.name, want.name);
        let got = row(e, &data).unwrap_or_else(|err| panic!("{}: {err}", e.name));
        assert_eq!(
            got.levels.len(),
            want.levels.len(),
            "{}: level count",
            e.name
        );
        for (lvl, (g, w)) in got.levels.iter().zip(&want.levels).enumerate() {
            for j in 0..4 {
                let tol = MATCH_TOLERANCE * w[j].abs() + 1e-12;
                if (g[j] - w[j]).abs() > tol {
                    failures.push(format!(
                        "{} level {}: column {j} is {:.6e}, table says {:.6e}",
                        e.name,
                        lvl + 1,
                        g[j],
                        w[j]
                    ));
                }
            }
            let best_baseline = g[2].min(g[3]);
            if g[0] > best_baseline * (1.0 + ESTIMATOR_PRECISION) + 1e-12 {
                failures.push(format!(
                    "{} level {}: fit {:.4e} above min(toksvig, vmf) {:.4e}",
                    e.name,
                    lvl + 1,
                    g[0],
                    best_baseline
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
