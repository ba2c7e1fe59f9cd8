//! The Python package (crates/mipfit-py): built with maturin into a fresh virtual environment,
//! as `pip install ./crates/mipfit-py` does, and its pytest suite run against this `mipfit`
//! binary (byte-identical chains, errors, atomic writes, threads, the GIL), and the batch farm
//! on a Dask LocalCluster (tests/test_farm.py).
//!
//! Needs `python3` with `venv` and a package index for maturin, numpy, pytest and
//! dask[distributed]. Without them
//! it prints a SKIP line, unless `MIPFIT_REQUIRE_PYTHON=1` (set in CI) makes it fail.
use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `cmd`; on failure, SKIP (or panic when required) with `what` and its output.
fn run(cmd: &mut Command, what: &str) -> Result<(), String> {
    match cmd.output() {
        Ok(o) if o.status.success() => Ok(()),
        Ok(o) => Err(format!(
            "{what} failed ({}):\n{}\n{}",
            o.status,
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )),
        Err(e) => Err(format!("{what}: cannot run: {e}")),
    }
}

fn skip_or_fail(message: &str) {
    let required = std::env::var("MIPFIT_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    assert!(!required, "{message} (MIPFIT_REQUIRE_PYTHON=1)");
    eprintln!("SKIP python_package: {message}");
}

#[test]
fn the_python_package_builds_installs_and_passes_its_tests() {
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("mipfit-py-venv");
    let _ = std::fs::remove_dir_all(&venv);
    if let Err(e) = run(
        Command::new("python3").args(["-m", "venv"]).arg(&venv),
        "python3 -m venv",
    ) {
        return skip_or_fail(&e);
    }
    let bin = venv.join("bin");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let pip = || {
        let mut c = Command::new(bin.join("pip"));
        c.env("PATH", &path)
            .args(["--disable-pip-version-check", "-q"]);
        c
    };
    if let Err(e) = run(
        pip().args([
            "install",
            "maturin>=1.5,<2",
            "numpy",
            "pytest",
            "dask[distributed]",
        ]),
        "pip install maturin numpy pytest dask[distributed]",
    ) {
        return skip_or_fail(&e);
    }
    // `pip install ./crates/mipfit-py`, through maturin's PEP 517 backend. The dev profile and
    // this workspace's target folder reuse what `cargo test` has already compiled (the package
    // itself builds with `--release` by default).
    let ws = workspace();
    run(
        pip()
            .args([
                "install",
                "--no-build-isolation",
                // The long form: `-C` is pip ≥ 23.1, and Debian's venvs may bundle 23.0.
                "--config-settings=build-args=--profile dev",
            ])
            .arg(ws.join("crates/mipfit-py"))
            .env("CARGO_TARGET_DIR", ws.join("target")),
        "pip install ./crates/mipfit-py",
    )
    .unwrap();
    let data = std::env::var("MIPFIT_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| ws.join("../shared/data"));
    run(
        Command::new(bin.join("python"))
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(ws.join("crates/mipfit-py/tests"))
            .env("PATH", &path)
            .env("MIPFIT_BIN", env!("CARGO_BIN_EXE_mipfit"))
            .env("MIPFIT_DATA", data)
            .env("PYTHONDONTWRITEBYTECODE", "1")
            // The tests must import the installed wheel, not the source folder.
            .current_dir(std::env::temp_dir()),
        "pytest crates/mipfit-py/tests",
    )
    .unwrap();
}
