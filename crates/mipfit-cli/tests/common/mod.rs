//! The test runner shared by the black-box test files of `mipfit` (`mod common;`): running the
//! binary or a tool with no standard input and a hard time limit, and the error contract
//! (one line on stderr, `mipfit: ...`, naming the file).
//!
//! Every child gets `Stdio::null()` as its standard input: a tool that waits for input (or a
//! terminal) must fail, not hang the test run. [`run_with_timeout`] kills a child that runs
//! past its limit and fails with the command line.
//!
//! Also the small test maps several files write ([`save_normal_map`], [`write_normal_map`],
//! [`write_grey_map`]).

#![allow(dead_code)]

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_mipfit");

/// Text that must never reach stderr: a panic (the hook turns it into "internal error").
pub const PANIC_TEXT: &[&str] = &[
    "panicked",
    "RUST_BACKTRACE",
    "stack backtrace",
    "internal error",
];

/// What a finished child left.
#[derive(Debug)]
pub struct Run {
    /// Exit code; -1 for a signal.
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `cmd` with no standard input, its output captured, for at most `limit`; a child still
/// running then is killed and the test fails naming `what`.
pub fn run_with_timeout(mut cmd: Command, what: &str, limit: Duration) -> Run {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
    // Drain the pipes on threads so that a chatty child cannot block on a full pipe.
    let mut out = child.stdout.take().expect("piped");
    let mut err = child.stderr.take().expect("piped");
    let t_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = std::io::Read::read_to_end(&mut out, &mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = std::io::Read::read_to_end(&mut err, &mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if start.elapsed() < limit => std::thread::sleep(Duration::from_millis(20)),
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "{what} ran for more than {} s and was killed",
                    limit.as_secs()
                );
            }
            Err(e) => panic!("waiting for {what}: {e}"),
        }
    };
    Run {
        code: status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&t_out.join().unwrap_or_default()).into_owned(),
        stderr: String::from_utf8_lossy(&t_err.join().unwrap_or_default()).into_owned(),
    }
}

/// Runs `mipfit ARGS` (at most 300 s).
pub fn mipfit<S: AsRef<OsStr>>(args: &[S]) -> Run {
    let mut cmd = Command::new(BIN);
    cmd.args(args).env_remove("RUST_BACKTRACE");
    run_with_timeout(
        cmd,
        &format!("mipfit {}", shown(args)),
        Duration::from_secs(300),
    )
}

/// The arguments as one line, for messages.
pub fn shown<S: AsRef<OsStr>>(args: &[S]) -> String {
    args.iter()
        .map(|a| a.as_ref().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Runs and requires exit 0 and no panic text.
pub fn ok<S: AsRef<OsStr>>(args: &[S]) -> Run {
    let r = mipfit(args);
    assert_eq!(r.code, 0, "mipfit {} failed:\n{}", shown(args), r.stderr);
    assert_no_panic(&r.stderr);
    r
}

pub fn assert_no_panic(stderr: &str) {
    for t in PANIC_TEXT {
        assert!(!stderr.contains(t), "panic text {t:?} on stderr:\n{stderr}");
    }
}

/// The error contract: exactly one line on stderr, `mipfit: ...`, naming `needle`.
pub fn one_line_error(stderr: &str, needle: &str) -> Result<(), String> {
    let lines: Vec<&str> = stderr.lines().collect();
    if lines.len() != 1 {
        return Err(format!(
            "stderr is {} lines, not one: {stderr:?}",
            lines.len()
        ));
    }
    if !stderr.ends_with('\n') || stderr.ends_with("\n\n") {
        return Err(format!("stderr is not one terminated line: {stderr:?}"));
    }
    if !lines[0].starts_with("mipfit: ") {
        return Err(format!("stderr does not start with 'mipfit: ': {stderr:?}"));
    }
    if !lines[0].contains(needle) {
        return Err(format!("stderr does not name {needle:?}: {stderr:?}"));
    }
    Ok(())
}

/// Runs `mipfit ARGS`, requires exit `code` and a one-line error naming `needle`.
pub fn fails<S: AsRef<OsStr>>(args: &[S], code: i32, needle: &str) -> Run {
    let r = mipfit(args);
    assert_eq!(
        r.code,
        code,
        "mipfit {}: exit {} (stderr {:?})",
        shown(args),
        r.code,
        r.stderr
    );
    assert_no_panic(&r.stderr);
    if let Err(e) = one_line_error(&r.stderr, needle) {
        panic!("mipfit {}: {e}", shown(args));
    }
    r
}

/// The names of the entries of `dir`, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Where a `tools/web` browser script (`script`, e.g. `three-check.mjs`) can run: node_modules
/// (three, puppeteer-core) and a chromium (`CHROMIUM`, or /usr/bin/chromium[-browser] as the
/// scripts look for it). `None` with a SKIP line naming `what` when one is absent; a failure
/// under MIPFIT_REQUIRE_VALIDATORS=1 (CI).
pub fn browser_script(script: &str, what: &str) -> Option<std::path::PathBuf> {
    use std::path::PathBuf;
    let web = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/web");
    let required = std::env::var("MIPFIT_REQUIRE_VALIDATORS").is_ok_and(|v| v == "1");
    let modules = ["three/build/three.module.js", "puppeteer-core/package.json"]
        .iter()
        .all(|m| web.join("node_modules").join(m).exists());
    let chromium = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .into_iter()
        .chain(["/usr/bin/chromium", "/usr/bin/chromium-browser"].map(PathBuf::from))
        .any(|p| p.exists());
    let missing = match (modules, chromium) {
        (true, true) => return Some(web.join(script)),
        (false, _) => {
            "tools/web/node_modules (three, puppeteer-core): run (cd tools/web && npm ci)"
        }
        (true, false) => "chromium: apt-get install chromium (or set CHROMIUM)",
    };
    assert!(!required, "{missing} (MIPFIT_REQUIRE_VALIDATORS=1)");
    eprintln!("SKIP: {what}: {missing}");
    None
}

/// Saves an RGB8 tangent-space normal map (PNG, ...) whose texel `(x, y)` has the slopes
/// `xy(x, y)` = (n_x, n_y); n_z makes it unit (0 where the slopes are too steep).
pub fn save_normal_map(path: &Path, w: u32, h: u32, xy: impl Fn(u32, u32) -> (f32, f32)) {
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let (a, b) = xy(x, y);
        let z = (1.0 - a * a - b * b).max(0.0).sqrt();
        let q = |v: f32| ((v * 0.5 + 0.5) * 255.0).round().clamp(0.0, 255.0) as u8;
        image::Rgb([q(a), q(b), q(z)])
    });
    img.save(path).unwrap();
}

/// An RGB8 tangent-space normal map with a mild, non-separable pattern (so that every level
/// has something to fit).
pub fn write_normal_map(path: &Path, w: u32, h: u32) {
    save_normal_map(path, w, h, |x, y| {
        (
            0.4 * (x as f32 * 1.3).sin() + 0.1 * y as f32 / h as f32,
            0.3 * (y as f32 * 0.9 + x as f32 * 0.2).cos(),
        )
    });
}

/// A grey 8-bit map (roughness, gloss or power), values in about [0.2, 0.75].
pub fn write_grey_map(path: &Path, w: u32, h: u32) {
    let img = image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([(50 + 7 * x + 5 * y).min(190) as u8])
    });
    img.save(path).unwrap();
}
