//! `mipfit fit --stream`: a map fitted band by band gives the whole-map fit's files byte for
//! byte, and what cannot stream is refused with one line.

mod common;

use common::{entries, fails, ok, write_grey_map, write_normal_map};

#[test]
fn a_streamed_fit_writes_the_whole_fits_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let n = d.join("n.png");
    let r = d.join("r.png");
    write_normal_map(&n, 64, 32);
    write_grey_map(&r, 64, 32);
    let p = |s: &str| d.join(s).display().to_string();
    let cases: [&[&str]; 5] = [
        &[],
        &["--brdf", "ggx", "--roughness-map", &p("r.png")],
        &["--method", "toksvig", "--ks", "0.5"],
        // Per-texel k: the chain has a `.k.ktx2` companion.
        &["--fit-ks"],
        // Anisotropic lobes: the `.aniso.ktx2` companion.
        &["--brdf", "ggx", "--roughness", "0.3", "--lobe", "aniso"],
    ];
    for (i, extra) in cases.iter().enumerate() {
        let whole = p(&format!("whole{i}.ktx2"));
        let mut args = vec!["-q", "fit", n.to_str().unwrap(), "-o", &whole];
        args.extend_from_slice(extra);
        ok(&args);
        for band in ["1", "4", "32"] {
            let streamed = p(&format!("streamed{i}-{band}.ktx2"));
            let mut args = vec![
                "-q",
                "fit",
                n.to_str().unwrap(),
                "-o",
                &streamed,
                "--stream",
                "--band-rows",
                band,
            ];
            args.extend_from_slice(extra);
            let run = ok(&args);
            assert!(
                run.stdout.contains("level"),
                "the per-level report: {}",
                run.stdout
            );
            assert_eq!(
                std::fs::read(&whole).unwrap(),
                std::fs::read(&streamed).unwrap(),
                "fit {extra:?}: bands of {band} rows"
            );
            let k = |f: &str| std::fs::read(f.replace(".ktx2", ".k.ktx2")).ok();
            assert_eq!(k(&whole), k(&streamed), "the k companion, fit {extra:?}");
            assert_eq!(
                k(&whole).is_some(),
                i == 3,
                "a companion for per-texel k alone"
            );
        }
    }
    // The default band (one band here) and the JSON report.
    let run = ok(&[
        "-q",
        "fit",
        n.to_str().unwrap(),
        "-o",
        &p("j.ktx2"),
        "--stream",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
    assert_eq!(v["levels"], 7);
    assert_eq!(v["per_level"].as_array().unwrap().len(), 6);
    assert_eq!(
        std::fs::read(p("whole0.ktx2")).unwrap(),
        std::fs::read(p("j.ktx2")).unwrap()
    );
    // No scratch file is left.
    assert!(
        entries(d).iter().all(|e| !e.ends_with(".tmp")),
        "{:?}",
        entries(d)
    );
}

#[test]
fn what_cannot_stream_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let n = d.join("n.png");
    let odd = d.join("odd.png");
    write_normal_map(&n, 32, 32);
    write_normal_map(&odd, 24, 32);
    let (n, odd) = (n.to_str().unwrap(), odd.to_str().unwrap());
    let out = d.join("o.ktx2");
    let out = out.to_str().unwrap();
    fails(
        &["fit", odd, "-o", out, "--stream"],
        1,
        "not a power of two",
    );
    fails(
        &["fit", n, "-o", out, "--stream", "--format", "ktx2"],
        1,
        "--format",
    );
    fails(
        &["fit", n, "-o", out, "--stream", "--objective", "texel"],
        1,
        "--init table",
    );
    fails(
        &["fit", n, "-o", out, "--stream", "--band-rows", "3"],
        1,
        "power of two",
    );
    fails(
        &["fit", n, "-o", out, "--stream", "--band-rows", "64"],
        1,
        "power of two",
    );
    // Nothing was written; an existing output is kept without --force.
    assert_eq!(entries(d), ["n.png", "odd.png"]);
    std::fs::write(out, b"keep").unwrap();
    fails(&["fit", n, "-o", out, "--stream"], 3, "exists");
    assert_eq!(std::fs::read(out).unwrap(), b"keep");
    assert_eq!(entries(d), ["n.png", "o.ktx2", "odd.png"]);
}
