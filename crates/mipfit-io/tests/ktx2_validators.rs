//! Our KTX2 files checked by independent tools: KTX-Software's `ktx2check` (built by
//! `tools/ktx/build-ktx2check.sh`) and the `ktx-parse` npm reader
//! (`tools/ktx/check-ktx-parse.mjs`, after `npm ci` in `tools/ktx`).
//!
//! A missing tool prints `SKIP: ...` and the test passes, unless `MIPFIT_REQUIRE_VALIDATORS=1`
//! (CI sets it), which turns a missing tool into a failure. `MIPFIT_KTX2CHECK` overrides the
//! path of `ktx2check`. Each tool must accept our files and reject a file with a corrupted
//! typeSize, so that a tool that accepts everything is noticed. `ktx2check` 4.0 reports every
//! custom key as a warning (`Custom metadata "mipfit.ks" found.`), so warnings are not made
//! errors (`--warn-as-error`); instead any reported issue other than those fails the test.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::random_chain;
use mipfit_io::{encode_chain_ktx2, write_chain};

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn required() -> bool {
    std::env::var("MIPFIT_REQUIRE_VALIDATORS").is_ok_and(|v| v == "1")
}

fn skip(message: &str) {
    if required() {
        panic!("{message} (MIPFIT_REQUIRE_VALIDATORS=1)");
    }
    println!("SKIP: {message}");
}

/// Writes the sample chains: power-of-two 8×8, non-square 6×3, 1×1, and a 5×3 chain with
/// per-texel k (main file and companion). Returns the valid files and one with a bad typeSize.
fn sample_files(dir: &Path) -> (Vec<PathBuf>, PathBuf) {
    let mut files = Vec::new();
    for (name, w, h) in [("pot-8x8", 8, 8), ("npot-6x3", 6, 3), ("one-1x1", 1, 1)] {
        let path = dir.join(format!("{name}.ktx2"));
        files.extend(write_chain(&path, &random_chain(w, h, 7, |_, _| 1.0), false).unwrap());
    }
    let per_texel = random_chain(5, 3, 8, |l, t| 0.25 + (l + t) as f32 / 16.0);
    files.extend(write_chain(&dir.join("k-5x3.ktx2"), &per_texel, false).unwrap());
    // An anisotropic chain: its companion NAME.aniso.ktx2 is checked like the others.
    let mut aniso = random_chain(4, 2, 10, |_, _| 1.0);
    aniso.aniso = Some(
        aniso
            .levels
            .iter()
            .map(|m| mipfit_core::aniso::AnisoMap::isotropic(m.width, m.height))
            .collect(),
    );
    aniso.info.extra.push(("lobe".into(), "aniso".into()));
    files.extend(write_chain(&dir.join("aniso-4x2.ktx2"), &aniso, false).unwrap());
    let mut bad = encode_chain_ktx2(&random_chain(4, 4, 9, |_, _| 1.0));
    bad[16] = 3; // typeSize
    let bad_path = dir.join("bad-typesize.ktx2");
    std::fs::write(&bad_path, bad).unwrap();
    (files, bad_path)
}

fn show(out: &std::process::Output) -> String {
    format!(
        "status {:?}\n--- stdout\n{}--- stderr\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

#[test]
fn ktx2check_accepts_our_files() {
    let tool = std::env::var_os("MIPFIT_KTX2CHECK")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join(".tools/bin/ktx2check"));
    if !tool.is_file() {
        skip(&format!(
            "ktx2check not found at {} (run tools/ktx/build-ktx2check.sh)",
            tool.display()
        ));
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (files, bad) = sample_files(dir.path());
    for file in &files {
        let out = Command::new(&tool)
            .arg(file)
            .output()
            .expect("run ktx2check");
        println!("ktx2check {}: {}", file.display(), show(&out));
        assert!(
            out.status.success(),
            "ktx2check rejected {}:\n{}",
            file.display(),
            show(&out)
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        for line in stdout.lines().map(str::trim) {
            let expected = line.is_empty()
                || line.starts_with("Issues in: ")
                || (line.starts_with("WARNING: Custom metadata \"mipfit.")
                    && line.ends_with("\" found."));
            assert!(
                expected,
                "ktx2check reported an issue in {}: {line}",
                file.display()
            );
        }
    }
    let out = Command::new(&tool)
        .arg(&bad)
        .output()
        .expect("run ktx2check");
    println!("ktx2check {} (must fail): {}", bad.display(), show(&out));
    assert!(
        !out.status.success(),
        "ktx2check accepted a corrupt typeSize"
    );
}

#[test]
fn ktx_parse_accepts_our_files() {
    let root = workspace_root();
    let script = root.join("tools/ktx/check-ktx-parse.mjs");
    if !root.join("tools/ktx/node_modules/ktx-parse").is_dir() {
        skip("ktx-parse not installed (run 'npm ci' in tools/ktx)");
        return;
    }
    if Command::new("node").arg("--version").output().is_err() {
        skip("node not found");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (files, bad) = sample_files(dir.path());
    let out = Command::new("node")
        .arg(&script)
        .args(&files)
        .output()
        .expect("run node");
    println!("check-ktx-parse: {}", show(&out));
    assert!(
        out.status.success(),
        "check-ktx-parse rejected our files:\n{}",
        show(&out)
    );
    let out = Command::new("node")
        .arg(&script)
        .arg(&bad)
        .output()
        .expect("run node");
    println!("check-ktx-parse (must fail): {}", show(&out));
    assert_eq!(
        out.status.code(),
        Some(1),
        "check-ktx-parse accepted a corrupt typeSize"
    );
}
