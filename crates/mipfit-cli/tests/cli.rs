//! Black-box tests of the `mipfit` binary: exit codes (STYLE.md §6: 0 ok, 1 usage, 2 I/O,
//! 3 invalid input, 4 internal), one-line errors that name the file, no partial outputs, and
//! the files a successful run writes.
//!
//! Inputs are made at test time (tiny maps: the fit is expensive per texel) plus the committed
//! bad-input corpus of `mipfit-io` (`crates/mipfit-io/tests/bad/`, see its README). Most checks
//! are tables: arguments with `{placeholders}`, the expected exit code, and a substring.

mod common;

use common::{
    assert_no_panic, mipfit, ok, one_line_error, write_grey_map, write_normal_map, BIN, PANIC_TEXT,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

// ---------------------------------------------------------------------------------------------
// Inputs
// ---------------------------------------------------------------------------------------------

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../mipfit-io/tests/bad")
}

/// Every file and directory under `dir` (relative path → bytes, `None` for a directory).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Option<Vec<u8>>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_path_buf();
            if p.is_dir() {
                out.insert(rel, None);
                walk(root, &p, out);
            } else {
                out.insert(rel, Some(std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// A scratch directory with `in/` (inputs) and `out/` (where outputs go).
///
/// `in/`: `n.png` (12×10 normal map), `n24.png` (24×20), `r.png` (12×10 grey), `r8.png`
/// (8×8 grey), `a-directory.png/` (a directory). `out/`: `existing.ktx2` (not a chain),
/// `dir.ktx2/` (a directory).
struct Scratch {
    _tmp: tempfile::TempDir,
    input: PathBuf,
    out: PathBuf,
}

impl Scratch {
    fn new() -> Self {
        let tmp = tempfile::tempdir().unwrap();
        let input = tmp.path().join("in");
        let out = tmp.path().join("out");
        std::fs::create_dir(&input).unwrap();
        std::fs::create_dir(&out).unwrap();
        write_normal_map(&input.join("n.png"), 12, 10);
        write_normal_map(&input.join("n24.png"), 24, 20);
        write_grey_map(&input.join("r.png"), 12, 10);
        write_grey_map(&input.join("r8.png"), 8, 8);
        std::fs::create_dir(input.join("a-directory.png")).unwrap();
        std::fs::write(out.join("existing.ktx2"), b"not a chain, must survive").unwrap();
        std::fs::create_dir(out.join("dir.ktx2")).unwrap();
        Scratch {
            _tmp: tmp,
            input,
            out,
        }
    }

    /// Replaces `{in}`, `{out}`, `{n}` (the 12×10 normal map) and `{bad}` (the corpus).
    fn expand(&self, s: &str) -> String {
        s.replace("{n}", &self.input.join("n.png").display().to_string())
            .replace("{in}", &self.input.display().to_string())
            .replace("{out}", &self.out.display().to_string())
            .replace("{bad}", &corpus().display().to_string())
    }

    fn args(&self, args: &[&str]) -> Vec<String> {
        args.iter().map(|a| self.expand(a)).collect()
    }

    fn normal(&self) -> PathBuf {
        self.input.join("n.png")
    }

    /// Fits `normal` with `extra` flags into `out/<name>` and returns the chain's path.
    fn fit(&self, normal: &Path, name: &str, extra: &[&str]) -> PathBuf {
        let out = self.out.join(name);
        let mut args: Vec<String> = vec![
            "-q".into(),
            "fit".into(),
            normal.display().to_string(),
            "-o".into(),
            out.display().to_string(),
        ];
        args.extend(extra.iter().map(|a| self.expand(a)));
        ok(&args);
        assert!(out.is_file(), "{} not written", out.display());
        out
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Usage
// ---------------------------------------------------------------------------------------------

/// (args, exit code, substring of stdout (code 0) or stderr (otherwise)).
const USAGE: &[(&[&str], i32, &str)] = &[
    (&["--help"], 0, "Usage"),
    (&["--help"], 0, "fit"),
    (&["help"], 0, "Usage"),
    (&["--version"], 0, "mipfit"),
    (&["fit", "--help"], 0, "--method"),
    (&["fit", "--help"], 0, "--output"),
    (&["eval", "--help"], 0, "--texels"),
    (&["eval", "--help"], 0, "--image"),
    (&["info", "--help"], 0, "--json"),
    (&["demo", "--help"], 0, "--size"),
    (&[], 1, "Usage"),
    (&["frobnicate"], 1, "frobnicate"),
    (&["--bogus"], 1, "--bogus"),
    (
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--bogus"],
        1,
        "--bogus",
    ),
    (&["fit"], 1, "<NORMAL>"),
    (&["fit", "{n}"], 1, "--output"),
    (&["fit", "{n}", "-o"], 1, "--output"),
    (&["info"], 1, "<FILE>"),
    (&["eval", "{n}"], 1, "<CHAIN>"),
    (
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--method", "bogus"],
        1,
        "bogus",
    ),
    (
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--error", "eq5"],
        1,
        "eq5",
    ),
    (
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--init", "bogus"],
        1,
        "bogus",
    ),
    (
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--normal-y", "sideways"],
        1,
        "sideways",
    ),
    (
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--power", "abc"],
        1,
        "abc",
    ),
    (
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--power-map",
            "{in}/r.png",
            "--roughness-map",
            "{in}/r.png",
        ],
        1,
        "cannot be used with",
    ),
    (
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--power",
            "8",
            "--gloss-map",
            "{in}/r.png",
        ],
        1,
        "cannot be used with",
    ),
    (
        &["fit", "--threads", "0", "{n}", "-o", "{out}/o.ktx2"],
        1,
        "--threads",
    ),
    (
        &["--threads", "0", "info", "{out}/existing.ktx2"],
        1,
        "--threads",
    ),
    (
        &["--threads", "abc", "info", "{out}/existing.ktx2"],
        1,
        "abc",
    ),
    (&["--threads", "-2", "info", "{out}/existing.ktx2"], 1, "-2"),
    (&["demo", "--out", "{out}/demo", "--size", "0"], 1, "--size"),
    (
        &["demo", "--out", "{out}/demo", "--size", "9000"],
        1,
        "--size",
    ),
    (
        &["demo", "--out", "{out}/demo", "--size", "8", "--power", "0"],
        1,
        "--power",
    ),
];

#[test]
fn usage_exit_codes() {
    let s = Scratch::new();
    let mut failures = Vec::new();
    for &(args, code, needle) in USAGE {
        let before = snapshot(&s.out);
        let r = mipfit(&s.args(args));
        let text = if code == 0 { &r.stdout } else { &r.stderr };
        let mut why = Vec::new();
        if r.code != code {
            why.push(format!("exit {} instead of {code}", r.code));
        }
        if !text.contains(&s.expand(needle)) {
            why.push(format!(
                "no {needle:?} in {}",
                if code == 0 { "stdout" } else { "stderr" }
            ));
        }
        if PANIC_TEXT.iter().any(|t| r.stderr.contains(t)) {
            why.push("panic text on stderr".into());
        }
        if snapshot(&s.out) != before {
            why.push("the output directory changed".into());
        }
        if !why.is_empty() {
            failures.push(format!(
                "mipfit {args:?}: {}\n  stdout: {:?}\n  stderr: {:?}",
                why.join("; "),
                r.stdout,
                r.stderr
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} usage cases failed:\n{}",
        failures.len(),
        USAGE.len(),
        failures.join("\n")
    );
}

// ---------------------------------------------------------------------------------------------
// 2, 3. Bad input: exact exit code, one line naming the file, nothing written, inputs intact
// ---------------------------------------------------------------------------------------------

/// (what, args, exit code, text the one stderr line must contain).
const BAD: &[(&str, &[&str], i32, &str)] = &[
    // fit: the normal map.
    (
        "missing normal map",
        &["fit", "{in}/missing.png", "-o", "{out}/o.ktx2"],
        2,
        "{in}/missing.png",
    ),
    (
        "directory as normal map",
        &["fit", "{in}/a-directory.png", "-o", "{out}/o.ktx2"],
        2,
        "{in}/a-directory.png",
    ),
    // Every image of the corpus (empty, truncated, corrupt, unsupported, zero-size, grey) is
    // checked by `every_image_in_the_corpus_is_rejected_by_fit`, which walks the folder.
    (
        "a KTX2 as normal map",
        &["fit", "{bad}/truncated.ktx2", "-o", "{out}/o.ktx2"],
        3,
        "{bad}/truncated.ktx2",
    ),
    // fit: the power source.
    (
        "roughness map of another size",
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--roughness-map",
            "{in}/r8.png",
        ],
        3,
        "{in}/r8.png",
    ),
    (
        "gloss map of another size",
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--gloss-map",
            "{in}/r8.png",
        ],
        3,
        "{in}/r8.png",
    ),
    (
        "power map of another size",
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--power-map",
            "{in}/r8.png",
        ],
        3,
        "{in}/r8.png",
    ),
    (
        "missing roughness map",
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--roughness-map",
            "{in}/missing.png",
        ],
        2,
        "{in}/missing.png",
    ),
    (
        "truncated roughness map",
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--roughness-map",
            "{bad}/truncated.png",
        ],
        3,
        "{bad}/truncated.png",
    ),
    (
        "zero-size gloss map",
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--gloss-map",
            "{bad}/zero-size.tga",
        ],
        3,
        "{bad}/zero-size.tga",
    ),
    (
        "--power 0",
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--power", "0"],
        1,
        "--power",
    ),
    (
        "--power=-1",
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--power=-1"],
        1,
        "--power",
    ),
    // Inputs that would exhaust the machine: refused from their headers, before decoding.
    (
        "a PNG declaring 20000x20000 (a decompression bomb)",
        &["fit", "{bad}/huge-dimensions.png", "-o", "{out}/o.ktx2"],
        3,
        "--max-memory",
    ),
    (
        "a map beyond --max-memory",
        &["--max-memory", "1M", "fit", "{n}", "-o", "{out}/o.ktx2"],
        3,
        "{n}",
    ),
    (
        "a KTX2 declaring an enormous chain, scored",
        &["eval", "{n}", "{bad}/huge-chain.ktx2"],
        3,
        "--max-memory",
    ),
    (
        "a KTX2 declaring an enormous chain, described",
        &["info", "{bad}/huge-chain.ktx2"],
        3,
        "{bad}/huge-chain.ktx2",
    ),
    (
        // Two arguments: `-1` is the value, not a flag (clap's allow_negative_numbers).
        "--power -1",
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--power", "-1"],
        1,
        "--power",
    ),
    (
        "--power nan",
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--power", "nan"],
        1,
        "--power",
    ),
    (
        "--power inf",
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--power", "inf"],
        1,
        "--power",
    ),
    (
        "--power -inf",
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--power=-inf"],
        1,
        "--power",
    ),
    (
        "--ks 0",
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--ks", "0"],
        1,
        "--ks",
    ),
    (
        "--ks nan",
        &["fit", "{n}", "-o", "{out}/o.ktx2", "--ks", "nan"],
        1,
        "--ks",
    ),
    (
        "--power-scale 0",
        &[
            "fit",
            "{n}",
            "-o",
            "{out}/o.ktx2",
            "--power-map",
            "{in}/r.png",
            "--power-scale",
            "0",
        ],
        1,
        "--power-scale",
    ),
    // fit: the output.
    (
        "output directory missing",
        &["fit", "{n}", "-o", "{out}/missing/o.ktx2"],
        2,
        "{out}/missing/o.ktx2",
    ),
    (
        "output is a directory (--force)",
        &["fit", "{n}", "-o", "{out}/dir.ktx2", "--force"],
        2,
        "{out}/dir.ktx2",
    ),
    (
        "output is the input",
        &["fit", "{n}", "-o", "{n}"],
        3,
        "{n}",
    ),
    (
        "output is the input, other spelling",
        &["fit", "{n}", "-o", "{in}/../in/n.png"],
        3,
        "n.png",
    ),
    (
        "output is the roughness map",
        &[
            "fit",
            "{n}",
            "-o",
            "{in}/r.png",
            "--roughness-map",
            "{in}/r.png",
        ],
        3,
        "{in}/r.png",
    ),
    (
        "output exists",
        &["fit", "{n}", "-o", "{out}/existing.ktx2"],
        3,
        "{out}/existing.ktx2",
    ),
    (
        "output not .ktx2",
        &["fit", "{n}", "-o", "{out}/o.png"],
        1,
        "{out}/o.png",
    ),
    (
        "output without extension",
        &["fit", "{n}", "-o", "{out}/o"],
        1,
        "{out}/o",
    ),
    // info.
    (
        "info: truncated KTX2",
        &["info", "{bad}/truncated.ktx2"],
        3,
        "{bad}/truncated.ktx2",
    ),
    (
        "info: empty KTX2",
        &["info", "{bad}/empty.ktx2"],
        3,
        "{bad}/empty.ktx2",
    ),
    (
        "info: PNG named .ktx2",
        &["info", "{bad}/not-ktx2.ktx2"],
        3,
        "{bad}/not-ktx2.ktx2",
    ),
    (
        "info: bad typeSize",
        &["info", "{bad}/bad-typesize.ktx2"],
        3,
        "{bad}/bad-typesize.ktx2",
    ),
    (
        "info: bad level index",
        &["info", "{bad}/bad-level-index.ktx2"],
        3,
        "{bad}/bad-level-index.ktx2",
    ),
    (
        "info: huge level count",
        &["info", "{bad}/huge-level-count.ktx2"],
        3,
        "{bad}/huge-level-count.ktx2",
    ),
    (
        "info: fuzz regression",
        &["info", "{bad}/fuzz-level-size-overflow.ktx2"],
        3,
        "{bad}/fuzz-level-size-overflow.ktx2",
    ),
    (
        "info: --json, truncated KTX2",
        &["info", "--json", "{bad}/truncated.ktx2"],
        3,
        "{bad}/truncated.ktx2",
    ),
    (
        "info: missing file",
        &["info", "{in}/missing.ktx2"],
        2,
        "{in}/missing.ktx2",
    ),
    (
        "info: a directory",
        &["info", "{in}/a-directory.png"],
        2,
        "{in}/a-directory.png",
    ),
    // eval.
    (
        "eval: truncated KTX2",
        &["eval", "{n}", "{bad}/truncated.ktx2"],
        3,
        "{bad}/truncated.ktx2",
    ),
    (
        "eval: empty KTX2",
        &["eval", "{n}", "{bad}/empty.ktx2"],
        3,
        "{bad}/empty.ktx2",
    ),
    (
        "eval: PNG named .ktx2",
        &["eval", "{n}", "{bad}/not-ktx2.ktx2"],
        3,
        "{bad}/not-ktx2.ktx2",
    ),
    (
        "eval: wrong vkFormat",
        &["eval", "{n}", "{bad}/wrong-format.ktx2"],
        3,
        "{bad}/wrong-format.ktx2",
    ),
    (
        "eval: NaN in the chain",
        &["eval", "{n}", "{bad}/nan.ktx2"],
        3,
        "{bad}/nan.ktx2",
    ),
    (
        "eval: fuzz regression",
        &["eval", "{n}", "{bad}/fuzz-level-size-overflow.ktx2"],
        3,
        "{bad}/fuzz-level-size-overflow.ktx2",
    ),
    (
        "eval: missing chain",
        &["eval", "{n}", "{in}/missing.ktx2"],
        2,
        "{in}/missing.ktx2",
    ),
    (
        "eval: chain is a directory",
        &["eval", "{n}", "{in}/a-directory.png"],
        2,
        "{in}/a-directory.png",
    ),
];

/// Checks one bad-input row in a fresh scratch directory; `Err` says what went wrong.
fn check_bad(what: &str, args: &[&str], code: i32, needle: &str) -> Result<(), String> {
    let s = Scratch::new();
    let args = s.args(args);
    let needle = s.expand(needle);
    // Inputs outside the scratch directory (the corpus): their bytes must not change either.
    let outside: Vec<(PathBuf, Vec<u8>)> = args
        .iter()
        .map(PathBuf::from)
        .filter(|p| p.is_file() && !p.starts_with(&s.input) && !p.starts_with(&s.out))
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    let (in_before, out_before) = (snapshot(&s.input), snapshot(&s.out));
    let r = mipfit(&args);
    let mut why = Vec::new();
    if r.code != code {
        why.push(format!("exit {} instead of {code}", r.code));
    }
    if let Err(e) = one_line_error(&r.stderr, &needle) {
        why.push(e);
    }
    if PANIC_TEXT.iter().any(|t| r.stderr.contains(t)) {
        why.push("panic text on stderr".into());
    }
    let out_after = snapshot(&s.out);
    if out_after != out_before {
        let added: Vec<_> = out_after
            .keys()
            .filter(|k| !out_before.contains_key(*k))
            .collect();
        why.push(format!("the output directory changed (new: {added:?})"));
    }
    if snapshot(&s.input) != in_before {
        why.push("an input in in/ changed".into());
    }
    for (p, b) in &outside {
        if std::fs::read(p).ok().as_ref() != Some(b) {
            why.push(format!("{} changed", p.display()));
        }
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{what}: mipfit {args:?}: {}\n  stderr: {:?}",
            why.join("; "),
            r.stderr
        ))
    }
}

#[test]
fn bad_inputs_fail_with_one_line_and_no_output() {
    let failures: Vec<String> = BAD
        .iter()
        .filter_map(|&(what, args, code, needle)| check_bad(what, args, code, needle).err())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} bad-input cases failed:\n{}",
        failures.len(),
        BAD.len(),
        failures.join("\n")
    );
}

#[test]
fn every_image_in_the_corpus_is_rejected_by_fit() {
    // The corpus files that are images (not KTX2): each must be a one-line exit 3.
    for e in std::fs::read_dir(corpus()).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".ktx2") || name.ends_with(".md") {
            continue;
        }
        let path = p.display().to_string();
        if let Err(e) = check_bad(&name, &["fit", &path, "-o", "{out}/o.ktx2"], 3, &path) {
            panic!("{e}");
        }
    }
}

#[test]
fn force_overwrites_an_existing_output() {
    let s = Scratch::new();
    let out = s.out.join("existing.ktx2");
    // Without --force the run is refused: the "output exists" row of `BAD`.
    let old = std::fs::read(&out).unwrap();
    ok(&s.args(&["-q", "fit", "{n}", "-o", "{out}/existing.ktx2", "--force"]));
    assert_ne!(std::fs::read(&out).unwrap(), old);
    let info = ok(&s.args(&["info", "{out}/existing.ktx2"]));
    assert!(info.stdout.contains("valid: yes"), "{}", info.stdout);
    // A second --force run gives the same bytes (and no temporary file is left).
    let first = std::fs::read(&out).unwrap();
    ok(&s.args(&["-q", "fit", "{n}", "-o", "{out}/existing.ktx2", "--force"]));
    assert_eq!(std::fs::read(&out).unwrap(), first);
    let names: Vec<_> = snapshot(&s.out).into_keys().collect();
    assert_eq!(
        names,
        vec![PathBuf::from("dir.ktx2"), PathBuf::from("existing.ktx2")]
    );
}

#[test]
fn failing_preview_leaves_no_chain() {
    let s = Scratch::new();
    // Previews already there (from an earlier run), no --force.
    s.fit(&s.normal(), "first.ktx2", &["--preview", "{out}/prev"]);
    let mut failures = Vec::new();
    if let Err(e) = check_preview_failure(&s, "{out}/prev", 3, "{out}/prev") {
        failures.push(e);
    }
    // DIR is a file.
    if let Err(e) = check_preview_failure(&s, "{out}/existing.ktx2", 2, "{out}/existing.ktx2") {
        failures.push(e);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn check_preview_failure(s: &Scratch, dir: &str, code: i32, needle: &str) -> Result<(), String> {
    let before = snapshot(&s.out);
    let r = mipfit(&s.args(&["fit", "{n}", "-o", "{out}/second.ktx2", "--preview", dir]));
    let mut why = Vec::new();
    if r.code != code {
        why.push(format!("exit {} instead of {code}", r.code));
    }
    if let Err(e) = one_line_error(&r.stderr, &s.expand(needle)) {
        why.push(e);
    }
    if snapshot(&s.out) != before {
        why.push(format!(
            "the output directory changed: second.ktx2 exists = {}",
            s.out.join("second.ktx2").exists()
        ));
    }
    let _ = std::fs::remove_file(s.out.join("second.ktx2"));
    if why.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "--preview {dir}: {}; stderr {:?}",
            why.join("; "),
            r.stderr
        ))
    }
}

// ---------------------------------------------------------------------------------------------
// 4. A successful fit: a valid chain, JSON reports, previews
// ---------------------------------------------------------------------------------------------

#[test]
fn fit_writes_a_valid_chain() {
    let s = Scratch::new();
    let out = s.out.join("o.ktx2");
    let r = ok(&s.args(&["fit", "{n}", "-o", "{out}/o.ktx2"]));
    assert!(out.is_file());
    // The per-level report: a header and levels 1..=3 (12x10 → 6x5 → 3x2 → 1x1).
    assert!(r.stdout.contains("mean e"), "{}", r.stdout);
    for (level, size) in [(1, "6x5"), (2, "3x2"), (3, "1x1")] {
        assert!(
            r.stdout.lines().any(|l| l
                .split_whitespace()
                .take(2)
                .eq([level.to_string().as_str(), size])),
            "no row for level {level} ({size}):\n{}",
            r.stdout
        );
    }
    // Status goes to stderr, never an error.
    assert!(!r.stderr.contains("mipfit: "), "{}", r.stderr);

    let info = ok(&s.args(&["info", "{out}/o.ktx2"]));
    for needle in [
        "valid: yes",
        "mipfit parameter chain: yes",
        "12x10, 4 levels",
        "KTXwriter = mipfit",
        "mipfit.method = fit",
        "mipfit.error = eq4",
        "mipfit.input = normal-y=up",
        "mipfit.power = power=64",
        "mipfit.ks = 1",
        "vkFormat 109",
    ] {
        assert!(
            info.stdout.contains(needle),
            "info lacks {needle:?}:\n{}",
            info.stdout
        );
    }
    assert!(info.stderr.is_empty(), "{}", info.stderr);
    // Nothing else in the output directory (no temporary file).
    let names: Vec<_> = snapshot(&s.out).into_keys().collect();
    assert_eq!(
        names,
        vec![
            PathBuf::from("dir.ktx2"),
            PathBuf::from("existing.ktx2"),
            PathBuf::from("o.ktx2")
        ]
    );
}

fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}):\n{text}"))
}

#[test]
fn json_reports_parse() {
    let s = Scratch::new();
    let out = s.out.join("o.ktx2");
    let fit = json(&ok(&s.args(&["-q", "fit", "{n}", "-o", "{out}/o.ktx2", "--json"])).stdout);
    assert_eq!(fit["method"], "fit");
    assert_eq!(fit["width"], 12);
    assert_eq!(fit["height"], 10);
    assert_eq!(fit["levels"], 4);
    assert_eq!(
        fit["output"],
        serde_json::json!([out.display().to_string()])
    );
    assert!(fit["seconds"].is_number());
    let per_level = fit["per_level"].as_array().expect("per_level");
    assert_eq!(per_level.len(), 3, "{fit:#}");
    for (i, l) in per_level.iter().enumerate() {
        assert_eq!(l["level"], i + 1);
        for key in [
            "width",
            "height",
            "mean_error",
            "max_error",
            "mean_relative_error",
            "max_relative_error",
            "mean_iterations",
            "not_converged",
        ] {
            assert!(l[key].is_number(), "per_level[{i}].{key}: {l}");
        }
    }

    let info = json(&ok(&s.args(&["info", "--json", "{out}/o.ktx2"])).stdout);
    assert_eq!(info["valid"], true);
    assert_eq!(info["mipfit_chain"], true);
    assert_eq!(info["issues"], serde_json::json!([]));
    assert_eq!(info["vk_format"], 109);
    assert_eq!(
        (info["width"].as_u64(), info["height"].as_u64()),
        (Some(12), Some(10))
    );
    let levels = info["levels"].as_array().expect("levels");
    let sizes: Vec<_> = levels
        .iter()
        .map(|l| (l["width"].as_u64().unwrap(), l["height"].as_u64().unwrap()))
        .collect();
    assert_eq!(sizes, vec![(12, 10), (6, 5), (3, 2), (1, 1)]);
    let keys: Vec<&str> = info["key_values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|kv| kv["key"].as_str().unwrap())
        .collect();
    for k in [
        "KTXwriter",
        "KTXorientation",
        "mipfit.method",
        "mipfit.error",
        "mipfit.input",
        "mipfit.power",
        "mipfit.ks",
        "mipfit.version",
    ] {
        assert!(keys.contains(&k), "no {k} in {keys:?}");
    }

    let eval = json(&ok(&s.args(&["-q", "eval", "--json", "{n}", "{out}/o.ktx2"])).stdout);
    assert_eq!(eval["method"], "fit");
    assert_eq!(eval["error_integral"], "eq4");
    let levels = eval["levels"].as_array().expect("levels");
    assert_eq!(levels.len(), 3, "{eval:#}");
    for l in levels {
        for m in ["fit", "linear", "toksvig", "vmf"] {
            let e = &l[m]["mean_relative_error"];
            assert!(
                e.as_f64().is_some_and(|e| e.is_finite() && e >= 0.0),
                "{m}: {l}"
            );
        }
    }
}

#[test]
fn preview_writes_two_pngs_per_level() {
    let s = Scratch::new();
    s.fit(&s.normal(), "o.ktx2", &["--preview", "{out}/prev"]);
    let prev = s.out.join("prev");
    let mut want = Vec::new();
    for (l, (w, h)) in [(12, 10), (6, 5), (3, 2), (1, 1)].into_iter().enumerate() {
        for kind in ["normal", "power"] {
            let name = format!("level-{l:02}-{kind}.png");
            let dims =
                image::image_dimensions(prev.join(&name)).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(dims, (w, h), "{name}");
            want.push(PathBuf::from(name));
        }
    }
    want.sort();
    assert_eq!(snapshot(&prev).into_keys().collect::<Vec<_>>(), want);
    // Again with --force: replaced, not refused.
    ok(&s.args(&[
        "-q",
        "fit",
        "{n}",
        "-o",
        "{out}/o.ktx2",
        "--preview",
        "{out}/prev",
        "--force",
    ]));
}

// ---------------------------------------------------------------------------------------------
// 5. Determinism across thread counts
// ---------------------------------------------------------------------------------------------

#[test]
fn output_does_not_depend_on_threads() {
    let s = Scratch::new();
    let n24 = s.input.join("n24.png");
    for method in ["fit", "toksvig"] {
        let one = s.fit(
            &n24,
            &format!("{method}-1.ktx2"),
            &["--threads", "1", "--method", method],
        );
        let two = s.fit(
            &n24,
            &format!("{method}-2.ktx2"),
            &["--threads", "2", "--method", method],
        );
        let (a, b) = (std::fs::read(one).unwrap(), std::fs::read(two).unwrap());
        assert!(
            a == b,
            "--method {method}: --threads 1 and --threads 2 give different bytes"
        );
    }
    // --threads before the subcommand too.
    let out = s.out.join("global.ktx2");
    ok(&[
        "-q".into(),
        "--threads".into(),
        "2".into(),
        "fit".into(),
        n24.display().to_string(),
        "-o".into(),
        out.display().to_string(),
    ]);
    assert_eq!(
        std::fs::read(out).unwrap(),
        std::fs::read(s.out.join("fit-1.ktx2")).unwrap()
    );
}

// ---------------------------------------------------------------------------------------------
// 6. Every option runs
// ---------------------------------------------------------------------------------------------

/// (fit flags, text `mipfit info` must print for the chain). The flags whose effect is not in
/// the metadata (`--init`, `--power-scale`, `--fix-invalid`) are checked by what they do, in
/// [`init_effect`], [`power_scale_effect`] and [`fix_invalid_effect`].
const OPTIONS: &[(&[&str], &str)] = &[
    (&["--method", "fit"], "mipfit.method = fit"),
    (&["--method", "linear"], "mipfit.method = linear"),
    (&["--method", "toksvig"], "mipfit.method = toksvig"),
    (&["--method", "vmf"], "mipfit.method = vmf"),
    (&["--method", "clean"], "mipfit.method = clean"),
    (&["--error", "eq3"], "mipfit.error = eq3"),
    (&["--error", "eq4"], "mipfit.error = eq4"),
    (&["--fit-ks"], "mipfit.ks = per-texel"),
    (&["--normal-y", "down"], "mipfit.input = normal-y=down"),
    (&["--normal-y", "up"], "mipfit.input = normal-y=up"),
    (&["--power", "32"], "mipfit.power = power=32"),
    (&["--ks", "0.5"], "mipfit.ks = 0.5"),
    (
        &["--roughness-map", "{in}/r.png"],
        "mipfit.power = roughness-map=",
    ),
    (&["--gloss-map", "{in}/r.png"], "mipfit.power = gloss-map="),
    (&["--power-map", "{in}/r.png"], "mipfit.power = power-map="),
    (
        &[
            "--power-map",
            "{in}/r.png",
            "--power-scale",
            "200",
            "--map-channel",
            "r",
        ],
        "mipfit.power = power-map=",
    ),
];

#[test]
fn every_option_runs() {
    let s = Scratch::new();
    let mut failures = Vec::new();
    for (i, &(flags, needle)) in OPTIONS.iter().enumerate() {
        let out = s.out.join(format!("opt{i}.ktx2"));
        let mut args: Vec<String> = vec![
            "-q".into(),
            "fit".into(),
            s.normal().display().to_string(),
            "-o".into(),
            out.display().to_string(),
        ];
        args.extend(s.args(flags));
        let r = mipfit(&args);
        if r.code != 0 {
            failures.push(format!("{flags:?}: exit {}: {}", r.code, r.stderr));
            continue;
        }
        let info = mipfit(&[os("info"), out.as_os_str()]);
        if info.code != 0 || !info.stdout.contains("valid: yes") || !info.stdout.contains(needle) {
            failures.push(format!(
                "{flags:?}: info exit {}, no {needle:?} or not valid:\n{}{}",
                info.code, info.stdout, info.stderr
            ));
        }
    }
    for (flag, check) in [
        ("--init", init_effect as fn(&Scratch) -> Result<(), String>),
        ("--power-scale", power_scale_effect),
        ("--fix-invalid", fix_invalid_effect),
    ] {
        if let Err(e) = check(&s) {
            failures.push(format!("{flag}: {e}"));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} option cases failed:\n{}",
        failures.len(),
        OPTIONS.len() + 3,
        failures.join("\n")
    );
}

/// Per level ≥ 1, `(mean_iterations, mean e/∫T² by mipfit eval)` of `mipfit fit --init INIT`.
fn fit_with_init(s: &Scratch, init: &str) -> Result<Vec<(f64, f64)>, String> {
    let (normal, out) = (s.normal(), s.out.join(format!("init-{init}.ktx2")));
    let args = [
        os("-q"),
        os("fit"),
        normal.as_os_str(),
        os("-o"),
        out.as_os_str(),
        os("--json"),
        os("--init"),
        os(init),
    ];
    let r = mipfit(&args);
    if r.code != 0 {
        return Err(format!("--init {init}: exit {}: {}", r.code, r.stderr));
    }
    let info = mipfit(&[os("info"), out.as_os_str()]);
    if !info.stdout.contains("mipfit.method = fit") {
        return Err(format!(
            "--init {init}: chain is not a fit:\n{}",
            info.stdout
        ));
    }
    let fit = json(&r.stdout);
    let e = mipfit(&[
        os("-q"),
        os("eval"),
        os("--json"),
        normal.as_os_str(),
        out.as_os_str(),
    ]);
    if e.code != 0 {
        return Err(format!(
            "eval of --init {init}: exit {}: {}",
            e.code, e.stderr
        ));
    }
    let eval = json(&e.stdout);
    let (per_level, levels) = (fit["per_level"].as_array(), eval["levels"].as_array());
    let (Some(per_level), Some(levels)) = (per_level, levels) else {
        return Err(format!(
            "--init {init}: no per_level or levels in {fit} / {eval}"
        ));
    };
    per_level
        .iter()
        .zip(levels)
        .map(|(f, l)| {
            match (
                f["mean_iterations"].as_f64(),
                l["fit"]["mean_relative_error"].as_f64(),
            ) {
                (Some(it), Some(err)) => Ok((it, err)),
                _ => Err(format!(
                    "--init {init}: no mean_iterations or fit error: {f} / {l}"
                )),
            }
        })
        .collect()
}

/// `--init`: the table and Toksvig starts reach the answer in fewer BFGS iterations than the
/// standard (linear) start at every level, and the answer is not worse by `mipfit eval`
/// (within 1 %, the independent estimator's precision, as in `tests/quality.rs`).
fn init_effect(s: &Scratch) -> Result<(), String> {
    const ESTIMATOR_PRECISION: f64 = 0.01;
    let standard = fit_with_init(s, "standard")?;
    let mut why = Vec::new();
    for init in ["table", "toksvig"] {
        let other = fit_with_init(s, init)?;
        if other.len() != standard.len() {
            return Err(format!(
                "--init {init}: {} levels, standard {}",
                other.len(),
                standard.len()
            ));
        }
        for (level, (o, st)) in other.iter().zip(&standard).enumerate() {
            if o.0 >= st.0 {
                why.push(format!(
                    "level {}: --init {init} takes {:.2} iterations, standard {:.2}",
                    level + 1,
                    o.0,
                    st.0
                ));
            }
            if o.1 > st.1 * (1.0 + ESTIMATOR_PRECISION) {
                why.push(format!(
                    "level {}: --init {init} e/∫T² {:.4e} worse than standard {:.4e}",
                    level + 1,
                    o.1,
                    st.1
                ));
            }
        }
    }
    if why.is_empty() {
        Ok(())
    } else {
        Err(why.join("; "))
    }
}

/// `--power-scale`: the same power map at scale 400 and 100 gives level-0 powers exactly 4×
/// apart, texel by texel (`p = value × scale`, rounded once to f32; a power-of-two ratio is
/// exact under rounding, so any other arithmetic shows), and level 1 is fitted sharper.
fn power_scale_effect(s: &Scratch) -> Result<(), String> {
    let chain = |scale: &str| {
        let path = s.fit(
            &s.normal(),
            &format!("scale-{scale}.ktx2"),
            &["--power-map", "{in}/r.png", "--power-scale", scale],
        );
        mipfit_io::read_chain(&path).map_err(|e| e.to_string())
    };
    let (low, high) = (chain("100")?, chain("400")?);
    let (l0, h0) = (&low.levels[0], &high.levels[0]);
    if l0.lobes.len() != h0.lobes.len() || l0.lobes.is_empty() {
        return Err(format!(
            "level 0 sizes {} and {}",
            l0.lobes.len(),
            h0.lobes.len()
        ));
    }
    for (i, (l, h)) in l0.lobes.iter().zip(&h0.lobes).enumerate() {
        if h.p != 4.0 * l.p || l.n != h.n {
            return Err(format!(
                "level-0 texel {i}: p {} at scale 400, {} at scale 100 (not 4×), or normals differ",
                h.p, l.p
            ));
        }
    }
    // The fit sees the sharper lobes: level 1's mean power grows too.
    let mean_p = |c: &mipfit_core::ParamChain| {
        c.levels[1].lobes.iter().map(|l| l.p as f64).sum::<f64>() / c.levels[1].lobes.len() as f64
    };
    let (ml, mh) = (mean_p(&low), mean_p(&high));
    if mh <= ml {
        return Err(format!(
            "level-1 mean power {mh} at scale 400, {ml} at scale 100"
        ));
    }
    Ok(())
}

/// `--fix-invalid`: a normal map with zero-length normals is refused (exit 3, one line naming
/// the file and the count); with the flag it is fitted, the invalid texels are `+Z` in level 0
/// and every other texel is the decoded normal.
fn fix_invalid_effect(s: &Scratch) -> Result<(), String> {
    // An unsigned float EXR (no negative value): 0.5 in every channel decodes to N = 0.
    let holes = [(3u32, 1u32), (7, 4), (11, 9)];
    let value = |x: u32, y: u32| -> [f32; 3] {
        if holes.contains(&(x, y)) {
            [0.5, 0.5, 0.5]
        } else {
            [0.5 + 0.03 * x as f32, 0.5 - 0.02 * y as f32, 0.9]
        }
    };
    let path = s.input.join("holes.exr");
    image::Rgb32FImage::from_fn(12, 10, |x, y| image::Rgb(value(x, y)))
        .save(&path)
        .map_err(|e| e.to_string())?;
    let out = s.out.join("holes.ktx2");
    let args = |fix: bool| {
        let mut a = vec![os("fit"), path.as_os_str(), os("-o"), out.as_os_str()];
        if fix {
            a.push(os("--fix-invalid"));
        }
        a
    };
    let refused = mipfit(&args(false));
    if refused.code != 3 {
        return Err(format!(
            "without the flag: exit {} instead of 3: {}",
            refused.code, refused.stderr
        ));
    }
    one_line_error(&refused.stderr, &path.display().to_string())?;
    if !refused.stderr.contains("3 invalid normals") || out.exists() {
        return Err(format!(
            "without the flag: {:?}, output exists = {}",
            refused.stderr,
            out.exists()
        ));
    }
    let fixed = mipfit(&args(true));
    if fixed.code != 0 {
        return Err(format!(
            "with the flag: exit {}: {}",
            fixed.code, fixed.stderr
        ));
    }
    if !fixed.stderr.contains("replaced 3 invalid normals with +Z") {
        return Err(format!(
            "with the flag: no note on stderr: {:?}",
            fixed.stderr
        ));
    }
    let chain = mipfit_io::read_chain(&out).map_err(|e| e.to_string())?;
    let l0 = &chain.levels[0];
    for y in 0..10 {
        for x in 0..12 {
            let n = l0.get(x, y).n;
            let want = if holes.contains(&(x, y)) {
                [0.0, 0.0, 1.0]
            } else {
                let v = value(x, y).map(|c| 2.0 * c as f64 - 1.0);
                let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                v.map(|c| (c / len) as f32)
            };
            let close = n.iter().zip(&want).all(|(a, b)| (a - b).abs() <= 1e-6);
            if !close {
                return Err(format!(
                    "level-0 texel ({x}, {y}) is {n:?}, expected {want:?}"
                ));
            }
        }
    }
    Ok(())
}

#[test]
fn fit_ks_writes_the_k_companion() {
    let s = Scratch::new();
    let chain = s.fit(&s.normal(), "o.ktx2", &["--fit-ks"]);
    let k = s.out.join("o.k.ktx2");
    assert!(k.is_file(), "--fit-ks wrote no {}", k.display());
    let info = ok(&[os("info"), k.as_os_str()]);
    assert!(
        info.stdout.contains("valid: yes") && info.stdout.contains("mipfit.content = k"),
        "{}",
        info.stdout
    );
    // The JSON report lists both files.
    let r = ok(&s.args(&[
        "-q",
        "fit",
        "{n}",
        "-o",
        "{out}/o.ktx2",
        "--fit-ks",
        "--force",
        "--json",
    ]));
    assert_eq!(
        json(&r.stdout)["output"],
        serde_json::json!([chain.display().to_string(), k.display().to_string()])
    );
    // eval reads the companion.
    ok(&s.args(&["-q", "eval", "{n}", "{out}/o.ktx2"]));
    // A companion in the way without --force: refused, nothing written.
    let s2 = Scratch::new();
    std::fs::write(s2.out.join("c.k.ktx2"), b"old companion").unwrap();
    let before = snapshot(&s2.out);
    let r = mipfit(&s2.args(&["fit", "{n}", "-o", "{out}/c.ktx2", "--fit-ks"]));
    assert_eq!(r.code, 3, "{}", r.stderr);
    one_line_error(&r.stderr, &s2.out.join("c.k.ktx2").display().to_string()).unwrap();
    assert_eq!(
        snapshot(&s2.out),
        before,
        "a refused --fit-ks run wrote something"
    );
}

/// `&str` as an `OsStr` argument (keeps the array literals short).
fn os(s: &str) -> &std::ffi::OsStr {
    std::ffi::OsStr::new(s)
}

#[test]
fn info_accepts_a_per_texel_k_chain() {
    let s = Scratch::new();
    s.fit(&s.normal(), "o.ktx2", &["--fit-ks"]);
    let info = ok(&s.args(&["info", "{out}/o.ktx2"]));
    assert!(
        info.stdout.contains("mipfit parameter chain: yes"),
        "{}",
        info.stdout
    );
    let j = json(&ok(&s.args(&["info", "--json", "{out}/o.ktx2"])).stdout);
    assert_eq!(j["mipfit_chain"], true, "{j:#}");
}

// ---------------------------------------------------------------------------------------------
// 7. eval
// ---------------------------------------------------------------------------------------------

#[test]
fn eval_prints_a_table_against_the_baselines() {
    let s = Scratch::new();
    s.fit(&s.normal(), "o.ktx2", &[]);
    let r = ok(&s.args(&["eval", "{n}", "{out}/o.ktx2"]));
    let header = r
        .stdout
        .lines()
        .find(|l| l.starts_with("level"))
        .unwrap_or_else(|| panic!("no header:\n{}", r.stdout));
    let cols: Vec<&str> = header.split_whitespace().collect();
    for c in [
        "level",
        "size",
        "fit",
        "linear",
        "toksvig",
        "vmf",
        "÷linear",
        "÷toksvig",
        "÷vmf",
    ] {
        assert!(cols.contains(&c), "no column {c} in {header:?}");
    }
    for (level, size) in [(1, "6x5"), (2, "3x2"), (3, "1x1")] {
        let row = r.stdout.lines().find(|l| {
            l.split_whitespace()
                .take(2)
                .eq([level.to_string().as_str(), size])
        });
        let row = row.unwrap_or_else(|| panic!("no row for level {level}:\n{}", r.stdout));
        let values: Vec<f64> = row
            .split_whitespace()
            .skip(2)
            .take(4)
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(values.len(), 4, "{row}");
        assert!(values.iter().all(|v| v.is_finite() && *v >= 0.0), "{row}");
    }
    // Status lines go to stderr, and are silenced by --quiet.
    let q = ok(&s.args(&["-q", "eval", "{n}", "{out}/o.ktx2"]));
    assert!(q.stderr.is_empty(), "{}", q.stderr);
    assert_eq!(q.stdout, r.stdout);
    // Fewer texels, the other integral.
    ok(&s.args(&[
        "-q",
        "eval",
        "{n}",
        "{out}/o.ktx2",
        "--texels",
        "4",
        "--error",
        "eq3",
    ]));
    let r = mipfit(&s.args(&["eval", "{n}", "{out}/o.ktx2", "--texels", "0"]));
    assert_eq!(r.code, 1, "{}", r.stderr);
    one_line_error(&r.stderr, "--texels").unwrap();
}

/// `eval --image` adds the image measure (SPEC §8) for the chain and each baseline, in both
/// modes and storages, to the JSON report and to the text one (beside the per-texel table).
#[test]
fn eval_image_reports_the_image_measure() {
    let s = Scratch::new();
    s.fit(&s.normal(), "o.ktx2", &[]);
    let v = json(&ok(&s.args(&["-q", "eval", "--json", "--image", "{n}", "{out}/o.ktx2"])).stdout);
    assert!(v["levels"].is_array(), "{v:#}");
    let image = &v["image"];
    assert!(
        image["configurations"].as_u64().unwrap_or(0) > 0,
        "{image:#}"
    );
    assert!(image["pixel_frames"].as_u64().unwrap_or(0) > 0, "{image:#}");
    let finite = |x: &serde_json::Value, what: &str| {
        let x = x
            .as_f64()
            .unwrap_or_else(|| panic!("{what}: not a number: {x}"));
        assert!(x.is_finite() && x >= 0.0, "{what}: {x}");
    };
    for mode in ["sampled", "tsl"] {
        for storage in ["float", "8bit"] {
            let e = &image["modes"][mode][storage];
            let baselines = e["baselines"]
                .as_object()
                .unwrap_or_else(|| panic!("{mode}/{storage}: no baselines in {image:#}"));
            let names: Vec<&String> = baselines.keys().collect();
            assert_eq!(names, ["linear", "toksvig", "vmf"], "{mode}/{storage}");
            for f in ["rmse", "shimmer"] {
                finite(&e["chain"][f], &format!("{mode}/{storage}/chain/{f}"));
                for (b, figures) in baselines {
                    finite(&figures[f], &format!("{mode}/{storage}/{b}/{f}"));
                }
                let best = &e["best_baseline"][f];
                let name = best["baseline"].as_str().unwrap_or_default();
                assert!(baselines.contains_key(name), "{mode}/{storage}/{f}: {best}");
                finite(&best["ratio"], &format!("{mode}/{storage}/{f}/ratio"));
            }
        }
    }
    // Text: the per-texel table, then the image table.
    let t = ok(&s.args(&["-q", "eval", "--image", "{n}", "{out}/o.ktx2"])).stdout;
    let (texel, img) = (t.find("Mean error"), t.find("Image measure"));
    assert!(texel.is_some() && img > texel, "{t}");
    for row in [
        "sampled  float",
        "sampled  8bit",
        "tsl      float",
        "tsl      8bit",
    ] {
        assert!(t.contains(row), "no {row:?} row:\n{t}");
    }
    // Without --image, neither.
    let v = json(&ok(&s.args(&["-q", "eval", "--json", "{n}", "{out}/o.ktx2"])).stdout);
    assert!(v.get("image").is_none(), "{v:#}");
}

#[test]
fn eval_of_a_chain_of_another_size_is_invalid_input() {
    let s = Scratch::new();
    let chain = s.fit(&s.normal(), "o.ktx2", &[]);
    let chain_bytes = std::fs::read(&chain).unwrap();
    let before = snapshot(&s.out);
    let r = mipfit(&s.args(&["eval", "{in}/n24.png", "{out}/o.ktx2"]));
    assert_eq!(r.code, 3, "{}", r.stderr);
    one_line_error(&r.stderr, &chain.display().to_string()).unwrap();
    assert!(r.stdout.is_empty(), "{}", r.stdout);
    assert_eq!(snapshot(&s.out), before);
    assert_eq!(std::fs::read(&chain).unwrap(), chain_bytes);
    // A bad normal map beside a good chain: the normal map is named.
    for (normal, code) in [("{in}/missing.png", 2), ("{bad}/truncated.png", 3)] {
        let r = mipfit(&s.args(&["eval", normal, "{out}/o.ktx2"]));
        assert_eq!(r.code, code, "{}", r.stderr);
        one_line_error(&r.stderr, &s.expand(normal)).unwrap();
    }
}

/// `eval` scores against what the chain records: its level 0 (powers included) and its
/// metadata, so a p = 128 chain is scored at p = 128 without `--power`; a flag that contradicts
/// the chain is a usage error naming both values; a chain of another map is refused.
#[test]
fn eval_takes_the_material_from_the_chain() {
    let s = Scratch::new();
    s.fit(&s.normal(), "p128.ktx2", &["--power", "128"]);
    let v = json(&ok(&s.args(&["-q", "eval", "{n}", "{out}/p128.ktx2", "--json"])).stdout);
    assert_eq!(v["power"], "power=128", "{v}");
    for l in v["levels"].as_array().unwrap() {
        let fit = l["fit"]["mean_relative_error"].as_f64().unwrap();
        let toksvig = l["toksvig"]["mean_relative_error"].as_f64().unwrap();
        // At or below Toksvig within the estimator's 1 % (scored at the wrong power, the
        // fit was reported 4.1× worse than Toksvig at level 1).
        assert!(
            fit <= toksvig * 1.01 + 1e-9,
            "level {}: {fit} vs {toksvig}",
            l["level"]
        );
    }
    // Restating the chain's power is fine; contradicting it is not.
    ok(&s.args(&["-q", "eval", "{n}", "{out}/p128.ktx2", "--power", "128"]));
    for (flags, needle) in [
        (&["--power", "64"][..], "power=128"),
        (&["--normal-y", "down"][..], "normal-y=up"),
        (&["--ks", "2"][..], "k = 1"),
        (&["--roughness-map", "{in}/r.png"][..], "power=128"),
    ] {
        let mut args = vec!["eval", "{n}", "{out}/p128.ktx2"];
        args.extend_from_slice(flags);
        let r = mipfit(&s.args(&args));
        assert_eq!(r.code, 1, "{flags:?}: {}", r.stderr);
        one_line_error(&r.stderr, needle).unwrap();
        one_line_error(&r.stderr, flags[0]).unwrap();
    }
    // A chain of another map of the same size.
    let other = s.input.join("other.png");
    let pixels: Vec<u8> = (0..12 * 10)
        .flat_map(|i| [((i * 37) % 256) as u8, ((i * 11) % 256) as u8, 230])
        .collect();
    image::RgbImage::from_raw(12, 10, pixels)
        .unwrap()
        .save(&other)
        .unwrap();
    let r = mipfit(&s.args(&["eval", "{in}/other.png", "{out}/p128.ktx2"]));
    assert_eq!(r.code, 3, "{}", r.stderr);
    one_line_error(&r.stderr, "not made from this map").unwrap();
}

/// `render --chain` takes the material from the chain too: a contradicting material flag is a
/// usage error naming both values.
#[test]
fn render_refuses_flags_that_contradict_the_chain() {
    let s = Scratch::new();
    s.fit(&s.normal(), "p128.ktx2", &["--power", "128"]);
    let r = mipfit(&s.args(&[
        "render",
        "--mesh",
        "plane",
        "--chain",
        "{out}/p128.ktx2",
        "--power",
        "16",
        "--size",
        "16x16",
        "-o",
        "{out}/r.png",
    ]));
    assert_eq!(r.code, 1, "{}", r.stderr);
    one_line_error(&r.stderr, "power=128").unwrap();
    assert!(!s.out.join("r.png").exists());
    ok(&s.args(&[
        "-q",
        "render",
        "--mesh",
        "plane",
        "--chain",
        "{out}/p128.ktx2",
        "--power",
        "128",
        "--size",
        "16x16",
        "-o",
        "{out}/r.png",
    ]));
}

// ---------------------------------------------------------------------------------------------
// 8. demo
// ---------------------------------------------------------------------------------------------

#[test]
fn demo_writes_chain_tables_and_previews() {
    let s = Scratch::new();
    let dir = s.out.join("demo");
    let r = ok(&s.args(&[
        "demo",
        "--out",
        "{out}/demo",
        "--size",
        "32",
        "--image",
        "64x64",
    ]));
    for f in ["stripes.ktx2", "eval.txt", "eval.json"] {
        assert!(dir.join(f).is_file(), "demo wrote no {f}");
    }
    // The comparison reports: bunny, Spot and the GGX floor, each self-contained.
    assert!(dir.join("report-floor/close-ups.png").is_file());
    for folder in ["report", "report-spot", "report-floor"] {
        for f in [
            "report.html",
            "side-by-side.png",
            "sequence.gif",
            "metrics.json",
            "summary.txt",
        ] {
            assert!(
                dir.join(folder).join(f).is_file(),
                "demo wrote no {folder}/{f}"
            );
        }
        let html = std::fs::read_to_string(dir.join(folder).join("report.html")).unwrap();
        assert!(
            html.contains("<svg") && !html.contains("src=\"http"),
            "{folder}: not self-contained"
        );
    }
    assert!(r.stderr.contains("report written to"), "{}", r.stderr);
    floor_beats_linear_mips(&dir.join("report-floor/metrics.json"));
    let previews = dir.join("previews");
    assert!(previews.is_dir());
    // 32x32: 6 levels, two previews each.
    for l in 0..6 {
        for kind in ["normal", "power"] {
            assert!(
                previews.join(format!("level-{l:02}-{kind}.png")).is_file(),
                "no level-{l:02}-{kind}.png"
            );
        }
    }
    assert_eq!(
        std::fs::read_to_string(dir.join("eval.txt")).unwrap(),
        r.stdout
    );
    let j = json(&std::fs::read_to_string(dir.join("eval.json")).unwrap());
    assert_eq!(j["size"], 32);
    assert_eq!(j["levels"].as_array().map(Vec::len), Some(5), "{j:#}");
    let info = ok(&[os("info"), dir.join("stripes.ktx2").as_os_str()]);
    assert!(
        info.stdout.contains("valid: yes") && info.stdout.contains("32x32, 6 levels"),
        "{}",
        info.stdout
    );
    assert!(
        r.stderr.contains("demo:"),
        "no status on stderr: {}",
        r.stderr
    );

    // --quiet: nothing on stderr; the files are replaced, not refused.
    let q = ok(&s.args(&[
        "--quiet",
        "demo",
        "--out",
        "{out}/demo",
        "--size",
        "32",
        "--image",
        "64x64",
    ]));
    assert!(
        q.stderr.is_empty(),
        "--quiet printed on stderr: {:?}",
        q.stderr
    );
    // The same scores (the fit report above them carries timings).
    assert_eq!(scores(&q.stdout), scores(&r.stdout));
    assert!(
        !scores(&r.stdout).is_empty(),
        "no score table:\n{}",
        r.stdout
    );
}

/// The demo's GGX floor: mipfit's chain, sampled as engines sample (`screen-fitted`, ×16
/// anisotropic), is closer to the supersampled reference than linear mips and shimmers less;
/// with anisotropic lobes it is closer still.
/// Measured fit ÷ linear (demo `--size` 32 / 64 / 128): RMSE 0.943 / 0.943 / 0.880, shimmer
/// 0.690 / 0.695 / 0.768 (and fit ÷ vMF 0.98–1.01 on both). The bounds leave a margin of
/// about half the measured gain.
fn floor_beats_linear_mips(metrics: &Path) {
    let m = json(&std::fs::read_to_string(metrics).unwrap());
    let stop = m["stops"][0].as_array().expect("one stop");
    let get = |label: &str, key: &str| {
        stop.iter()
            .find(|r| r["label"] == label)
            .and_then(|r| r[key].as_f64())
            .unwrap_or_else(|| panic!("no {label} {key} in {m:#}"))
    };
    let (rmse, shimmer) = (
        get("mipfit", "rmse") / get("linear", "rmse"),
        get("mipfit", "shimmer") / get("linear", "shimmer"),
    );
    assert!(rmse < 0.97, "floor RMSE mipfit / linear = {rmse}");
    assert!(shimmer < 0.85, "floor shimmer mipfit / linear = {shimmer}");
    // The same chain with anisotropic lobes holds the stripes' spread along the view: closer
    // to the reference than the isotropic chain, and no more shimmer. Measured mipfit-aniso ÷
    // mipfit (demo --size 32, --image 64x64 / --size 128, --image 128x128): RMSE 0.602 / 0.511,
    // shimmer 0.856 / 0.976.
    let (rmse, shimmer) = (
        get("mipfit-aniso", "rmse") / get("mipfit", "rmse"),
        get("mipfit-aniso", "shimmer") / get("mipfit", "shimmer"),
    );
    assert!(rmse < 0.8, "floor RMSE mipfit-aniso / mipfit = {rmse}");
    assert!(
        shimmer < 1.0,
        "floor shimmer mipfit-aniso / mipfit = {shimmer}"
    );
}

/// The independent-estimator table of a demo report, from its title line on.
fn scores(report: &str) -> Vec<&str> {
    report
        .lines()
        .skip_while(|l| !l.starts_with("Mean error"))
        .collect()
}

#[test]
fn demo_into_a_file_is_an_io_error() {
    let s = Scratch::new();
    let before = snapshot(&s.out);
    let r = mipfit(&s.args(&["-q", "demo", "--out", "{out}/existing.ktx2", "--size", "8"]));
    assert_eq!(r.code, 2, "{}", r.stderr);
    one_line_error(
        &r.stderr,
        &s.out.join("existing.ktx2").display().to_string(),
    )
    .unwrap();
    assert_eq!(snapshot(&s.out), before);
}

// ---------------------------------------------------------------------------------------------
// 9. Broken pipe
// ---------------------------------------------------------------------------------------------

#[test]
fn closed_stdout_is_not_a_panic() {
    let s = Scratch::new();
    s.fit(&s.normal(), "o.ktx2", &[]);
    let cases: &[&[&str]] = &[
        &["info", "{out}/o.ktx2"],
        &["info", "--json", "{out}/o.ktx2"],
        &["-q", "eval", "{n}", "{out}/o.ktx2"],
        &["-q", "eval", "--json", "{n}", "{out}/o.ktx2"],
        &["-q", "fit", "{n}", "-o", "{out}/piped.ktx2", "--json"],
        &["-q", "demo", "--out", "{out}/demo", "--size", "8"],
        &["--help"],
    ];
    for args in cases {
        let mut child = Command::new(BIN)
            .args(s.args(args))
            .env_remove("RUST_BACKTRACE")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // the reader goes away at once, as `| head -c 0` would
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_no_panic(&stderr);
        assert_eq!(
            out.status.code(),
            Some(0),
            "mipfit {args:?} with stdout closed: {stderr}"
        );
        assert!(
            !stderr.contains("Broken pipe") && !stderr.contains("broken pipe"),
            "{args:?}: {stderr}"
        );
    }
    // The fit still wrote its chain.
    assert!(s.out.join("piped.ktx2").is_file());

    // `mipfit info X | head -c 1`, through a real pipe reader that reads one byte.
    let mut child = Command::new(BIN)
        .args(s.args(&["info", "{out}/o.ktx2"]))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut one = [0u8; 1];
    std::io::Read::read_exact(&mut stdout, &mut one).unwrap();
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_no_panic(&stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
}

/// The fourth channel of every texel of level `level` of a KTX2 RGBA32F chain, read from the
/// file's bytes (its level index), not through the decoder.
fn stored_values(bytes: &[u8], level: usize) -> Vec<f32> {
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap()) as usize;
    let entry = 80 + 24 * level;
    let (offset, length) = (u64_at(entry), u64_at(entry + 8));
    bytes[offset..offset + length]
        .chunks_exact(16)
        .map(|t| f32::from_le_bytes(t[12..16].try_into().unwrap()))
        .collect()
}

/// `fit --brdf ggx` writes a GGX chain (metadata `mipfit.brdf = ggx`, `α` in the fourth
/// channel); `eval` scores it beside the GGX baselines, taking the model from the chain; a
/// contradicting `--brdf` is a usage error naming both values.
#[test]
fn ggx_chain_fits_and_evaluates() {
    let s = Scratch::new();
    let chain = s.fit(
        &s.normal(),
        "g.ktx2",
        &["--brdf", "ggx", "--roughness", "0.5"],
    );
    let bytes = std::fs::read(&chain).unwrap();
    let key = b"mipfit.brdf\0ggx";
    assert!(
        bytes.windows(key.len()).any(|w| w == key),
        "no mipfit.brdf = ggx"
    );
    // Level 0: ρ = 0.5 stored as α = ρ² = 0.25.
    for a in stored_values(&bytes, 0) {
        assert!((a - 0.25).abs() < 1e-5, "level 0 stores {a}, not α = 0.25");
    }
    let level1 = stored_values(&bytes, 1);
    assert!(!level1.is_empty());
    for a in &level1 {
        assert!(
            *a > 0.0 && *a <= 1.0,
            "level 1 stores {a}, not an α in (0, 1]"
        );
    }
    // Some texel of level 1 is rougher than level 0 (the normals spread).
    assert!(level1.iter().any(|&a| a > 0.2501), "{level1:?}");
    let r = ok(&s.args(&["-q", "eval", "{n}", "{out}/g.ktx2", "--json"]));
    let v = json(&r.stdout);
    assert_eq!(v["brdf"], "ggx", "{v}");
    let levels = v["levels"].as_array().unwrap();
    assert!(!levels.is_empty());
    for l in levels {
        for m in ["fit", "linear", "vmf", "toksvig", "vmf-half", "godot", "ea"] {
            let e = l[m]["mean_relative_error"].as_f64();
            assert!(e.is_some_and(|e| e.is_finite()), "{m} missing: {l}");
        }
        let fit = l["fit"]["mean_relative_error"].as_f64().unwrap();
        let linear = l["linear"]["mean_relative_error"].as_f64().unwrap();
        assert!(
            fit <= linear * 1.01 + 1e-9,
            "level {}: {fit} vs {linear}",
            l["level"]
        );
    }
    ok(&s.args(&["-q", "eval", "{n}", "{out}/g.ktx2", "--brdf", "ggx"]));
    let r = mipfit(&s.args(&["eval", "{n}", "{out}/g.ktx2", "--brdf", "blinn-phong"]));
    assert_eq!(r.code, 1, "{}", r.stderr);
    one_line_error(&r.stderr, "--brdf blinn-phong").unwrap();
    one_line_error(&r.stderr, "brdf ggx").unwrap();
    // --roughness outside (0, 1] is a usage error.
    let r = mipfit(&s.args(&[
        "fit",
        "{n}",
        "-o",
        "{out}/x.ktx2",
        "--brdf",
        "ggx",
        "--roughness",
        "1.5",
    ]));
    assert_eq!(r.code, 1, "{}", r.stderr);
    one_line_error(&r.stderr, "--roughness").unwrap();
}
