//! Regenerates the quality table: `cargo run --release -p mipfit-cli --example quality_table`.
//! Writes `docs/quality.md` and `crates/mipfit-cli/tests/quality_table.json`. With map names
//! as arguments, prints those rows as Markdown instead (nothing is written). With
//! `--brdf NAME`, recomputes that lobe model's rows and keeps the committed ones of the others.
use mipfit_cli::quality::{data_dir, entries, row, to_json, to_markdown, BRDFS};
use mipfit_core::Named;
use std::path::Path;

fn main() {
    let data = data_dir();
    let mut rows = Vec::new();
    let mut only: Vec<String> = std::env::args().skip(1).collect();
    // `--brdf NAME`: recompute that model's rows only and keep the committed rows of the
    // others (a change that cannot touch them, e.g. to the anisotropic GGX pass).
    let mut keep_others = None;
    if let Some(i) = only.iter().position(|a| a == "--brdf") {
        let name = only.get(i + 1).cloned().unwrap_or_default();
        let brdf = mipfit_core::Brdf::from_name(&name).unwrap_or_else(|| {
            eprintln!(
                "quality_table: --brdf {name}: not one of {}",
                mipfit_core::Brdf::names()
            );
            std::process::exit(1)
        });
        only.drain(i..(i + 2).min(only.len()));
        keep_others = Some(brdf);
    }
    let committed: Vec<mipfit_cli::quality::Row> = keep_others
        .map(|_| {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/quality_table.json");
            let v: serde_json::Value =
                serde_json::from_slice(&std::fs::read(path).expect("read the committed table"))
                    .expect("the committed table parses");
            mipfit_cli::quality::from_json(&v).expect("the committed table has its shape")
        })
        .unwrap_or_default();
    for brdf in BRDFS {
        if keep_others.is_some_and(|b| b != brdf) {
            rows.extend(committed.iter().filter(|r| r.brdf == brdf).cloned());
            continue;
        }
        for e in entries()
            .into_iter()
            .filter(|e| only.is_empty() || only.contains(&e.name))
        {
            let t = std::time::Instant::now();
            match row(&e, &data, brdf) {
                Ok(r) => {
                    eprintln!(
                        "{:24} {:12} {:.1} s",
                        e.name,
                        brdf.name(),
                        t.elapsed().as_secs_f64()
                    );
                    rows.push(r);
                }
                Err(err) => {
                    eprintln!("quality_table: {}: {err}", e.name);
                    std::process::exit(3);
                }
            }
        }
    }
    if !only.is_empty() {
        print!("{}", to_markdown(&rows));
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    std::fs::write(root.join("docs/quality.md"), to_markdown(&rows))
        .expect("write docs/quality.md");
    let json = serde_json::to_string_pretty(&to_json(&rows)).expect("json");
    std::fs::write(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/quality_table.json"),
        json + "\n",
    )
    .expect("write json");
    eprintln!("wrote docs/quality.md and crates/mipfit-cli/tests/quality_table.json");
}
