//! Regenerates the quality table: `cargo run --release -p mipfit-cli --example quality_table`.
//! Writes `docs/quality.md` and `crates/mipfit-cli/tests/quality_table.json`.
use mipfit_cli::quality::{data_dir, entries, row, to_json, to_markdown};
use std::path::Path;

fn main() {
    let data = data_dir();
    let mut rows = Vec::new();
    let only: Vec<String> = std::env::args().skip(1).collect();
    for e in entries()
        .into_iter()
        .filter(|e| only.is_empty() || only.contains(&e.name))
    {
        let t = std::time::Instant::now();
        match row(&e, &data) {
            Ok(r) => {
                eprintln!("{:24} {:.1} s", e.name, t.elapsed().as_secs_f64());
                rows.push(r);
            }
            Err(err) => {
                eprintln!("quality_table: {}: {err}", e.name);
                std::process::exit(3);
            }
        }
    }
    if !only.is_empty() {
        // The rows asked for, as Markdown (nothing is written).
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
