//! Regenerates the quality table: `cargo run --release -p mipfit-cli --example quality_table`.
//! Writes `docs/quality.md` and `crates/mipfit-cli/tests/quality_table.json`. With map names
//! as arguments, prints those rows as Markdown instead (nothing is written).
use mipfit_cli::quality::{data_dir, entries, row, to_json, to_markdown, BRDFS};
use mipfit_core::Named;
use std::path::Path;

fn main() {
    let data = data_dir();
    let mut rows = Vec::new();
    let only: Vec<String> = std::env::args().skip(1).collect();
    for brdf in BRDFS {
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
