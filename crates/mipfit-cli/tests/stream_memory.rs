//! A streamed fit's memory does not grow with the map: fitted band by band, a 1024² map
//! peaks at a fraction of what the whole-map fit holds (the same chain: `stream_cli.rs`).
//!
//! Peak RSS of the children is read with `getrusage(RUSAGE_CHILDREN)`, the largest of the
//! children waited for; this file holds one test, so the children are its own, and the
//! streamed fit runs first, so that the first reading is its peak alone.

#![cfg(unix)]

mod common;

use common::{ok, write_normal_map};

/// The largest peak RSS, in KiB, of the children waited for so far.
fn children_peak_kib() -> i64 {
    let mut usage = std::mem::MaybeUninit::<libc::rusage>::zeroed();
    // SAFETY: getrusage fills the struct it is given; RUSAGE_CHILDREN is a valid `who`.
    let rc = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, usage.as_mut_ptr()) };
    assert_eq!(rc, 0, "getrusage");
    // SAFETY: filled by the successful call above.
    unsafe { usage.assume_init() }.ru_maxrss
}

#[test]
fn a_streamed_fit_peaks_below_the_whole_fit() {
    let dir = tempfile::tempdir().unwrap();
    let n = dir.path().join("n.png");
    write_normal_map(&n, 1024, 1024);
    let n = n.to_str().unwrap();
    let out = |name: &str| dir.path().join(name).display().to_string();
    // The closed form: the same bands, moments, distant level and writer as the fit, in
    // seconds. Bands of 8 rows: 8192 texels each.
    let streamed = out("streamed.ktx2");
    ok(&[
        "-q",
        "fit",
        n,
        "-o",
        &streamed,
        "--method",
        "toksvig",
        "--stream",
        "--band-rows",
        "8",
    ]);
    let streamed_kib = children_peak_kib();
    let whole = out("whole.ktx2");
    ok(&["-q", "fit", n, "-o", &whole, "--method", "toksvig"]);
    let whole_kib = children_peak_kib();
    assert_eq!(
        std::fs::read(&streamed).unwrap(),
        std::fs::read(&whole).unwrap()
    );
    // Measured: about 24 MB against 85 MB (the binary itself is most of the 24).
    assert!(
        2 * streamed_kib < whole_kib,
        "streamed peak {streamed_kib} KiB, whole-map peak {whole_kib} KiB"
    );
}
