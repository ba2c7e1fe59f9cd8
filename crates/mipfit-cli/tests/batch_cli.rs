//! `mipfit batch`: outputs byte-identical to `mipfit fit`, a content-addressed cache that makes
//! re-runs hits, per-job failures that leave the other jobs done, names that cannot escape the
//! output folder, and a run killed with SIGKILL that leaves nothing partial.
mod common;

use common::{mipfit, save_normal_map, BIN};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// An RGB8 normal map of bumps whose phase is `seed` (so that maps differ).
fn write_normal_map(path: &Path, w: u32, h: u32, seed: f32) {
    save_normal_map(path, w, h, |x, y| {
        (
            0.4 * (x as f32 * 0.7 + seed).sin(),
            0.3 * (y as f32 * 0.5 + x as f32 * 0.1 + seed).cos(),
        )
    });
}

fn write_grey_map(path: &Path, w: u32, h: u32) {
    let img = image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([(60 + 3 * x + 2 * y).min(200) as u8])
    });
    img.save(path).unwrap();
}

/// `mipfit --quiet batch INPUT -o OUT EXTRA…`.
fn batch(input: &Path, out: &Path, extra: &[&str]) -> common::Run {
    let mut a: Vec<std::ffi::OsString> = vec![
        "--quiet".into(),
        "batch".into(),
        input.into(),
        "-o".into(),
        out.into(),
    ];
    a.extend(extra.iter().map(|s| s.into()));
    mipfit(&a)
}

fn report(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("batch-report.json")).unwrap()).unwrap()
}

/// The files of `dir` but the cache, sorted.
fn outputs(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != ".mipfit-cache")
        .collect();
    v.sort();
    v
}

/// What the manifest of `batch_outputs_equal_fit_and_a_rerun_is_all_cache_hits` leaves in its
/// output folder: the three good jobs' chains and the report.
const GOOD_OUTPUTS: [&str; 5] = [
    "a.ktx2",
    "b-phong.ktx2",
    "b_normal.aniso.ktx2",
    "b_normal.ktx2",
    "batch-report.json",
];

#[test]
fn batch_outputs_equal_fit_and_a_rerun_is_all_cache_hits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_normal_map(&d.join("a_normal.png"), 24, 20, 0.0);
    write_normal_map(&d.join("b_normal.png"), 16, 16, 1.0);
    write_grey_map(&d.join("a_rough.png"), 24, 20);
    std::fs::write(
        d.join("jobs.json"),
        r#"{"defaults": {"brdf": "ggx"},
            "jobs": [
              {"normal": "a_normal.png", "name": "a", "roughness_map": "a_rough.png", "image": true},
              {"normal": "b_normal.png", "roughness": 0.3, "lobe": "aniso"},
              {"normal": "b_normal.png", "name": "b-phong", "brdf": "blinn-phong", "power": 32},
              {"normal": "missing.png", "name": "gone"},
              {"normal": "a_normal.png", "name": "../escape"},
              {"normal": "https://example.com/n.png"},
              {"normal": "a_normal.png", "name": "a"},
              {"normal": "a_normal.png", "bogus": 1}
            ]}"#,
    )
    .unwrap();
    let out = d.join("out");
    let r = mipfit(&[
        "batch".as_ref(),
        d.join("jobs.json").as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--jobs".as_ref(),
        "2".as_ref(),
    ]);
    assert_eq!(r.code, 5, "{}", r.stderr);
    assert!(
        r.stdout
            .contains("8 jobs: 3 succeeded (0 from the cache), 5 failed"),
        "{}",
        r.stdout
    );
    for needle in [
        "missing.png: cannot read",
        "name \"../escape\"",
        "network URIs are refused",
        "name \"a\": another job already has it",
        "unknown key \"bogus\"",
    ] {
        assert!(r.stderr.contains(needle), "{needle}: {}", r.stderr);
    }
    assert_eq!(outputs(&out), GOOD_OUTPUTS);
    // Nothing was written outside the output folder.
    assert!(!d.join("escape.ktx2").exists() && !d.join("escape").exists());
    // Each output is what `mipfit fit` writes with the same options.
    let run_fit = |args: &[String], name: &str| {
        let mut a: Vec<String> = vec!["--quiet".into(), "fit".into()];
        a.extend(args.iter().cloned());
        a.push("-o".into());
        a.push(d.join(name).display().to_string());
        let r = mipfit(&a);
        assert_eq!(r.code, 0, "{}", r.stderr);
    };
    let p = |s: &str| d.join(s).display().to_string();
    run_fit(
        &[
            p("a_normal.png"),
            "--brdf".into(),
            "ggx".into(),
            "--roughness-map".into(),
            p("a_rough.png"),
        ],
        "ref-a.ktx2",
    );
    run_fit(
        &[
            p("b_normal.png"),
            "--brdf".into(),
            "ggx".into(),
            "--roughness".into(),
            "0.3".into(),
            "--lobe".into(),
            "aniso".into(),
        ],
        "ref-b.ktx2",
    );
    run_fit(
        &[p("b_normal.png"), "--power".into(), "32".into()],
        "ref-bp.ktx2",
    );
    let same = |a: &str, b: &Path| {
        assert_eq!(
            std::fs::read(d.join(a)).unwrap(),
            std::fs::read(b).unwrap(),
            "{a} vs {}",
            b.display()
        )
    };
    same("ref-a.ktx2", &out.join("a.ktx2"));
    same("ref-b.ktx2", &out.join("b_normal.ktx2"));
    same("ref-b.aniso.ktx2", &out.join("b_normal.aniso.ktx2"));
    same("ref-bp.ktx2", &out.join("b-phong.ktx2"));
    let rep = report(&out);
    assert_eq!(rep["summary"]["failed"], 5);
    let jobs = rep["jobs"].as_array().unwrap();
    assert_eq!(jobs.len(), 8);
    assert_eq!(jobs[0]["name"], "a");
    assert_eq!(jobs[0]["cache_hit"], false);
    assert!(jobs[0]["key"].as_str().unwrap().len() == 64);
    assert!(
        jobs[0]["figures"]["levels"][0]["mean_relative_error"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert!(jobs[1]["figures"]["aniso_levels"].as_array().unwrap().len() > 1);
    // The image figures (`"image": true`) are `mipfit eval --image`'s for the same chain;
    // without the key there are none.
    let eval = mipfit(&[
        "eval".as_ref(),
        d.join("a_normal.png").as_os_str(),
        d.join("ref-a.ktx2").as_os_str(),
        "--image".as_ref(),
        "--json".as_ref(),
    ]);
    assert_eq!(eval.code, 0, "{}", eval.stderr);
    let eval: serde_json::Value = serde_json::from_str(&eval.stdout).unwrap();
    for mode in ["sampled", "tsl"] {
        for storage in ["float", "8bit"] {
            let e = &eval["image"]["modes"][mode][storage];
            let b = &jobs[0]["figures"]["image"][mode][storage];
            assert!(e["chain"]["rmse"].as_f64().unwrap() > 0.0, "{e}");
            assert_eq!(b["rmse"], e["chain"]["rmse"], "{mode} {storage}");
            assert_eq!(b["shimmer"], e["chain"]["shimmer"], "{mode} {storage}");
            assert_eq!(
                b["rmse_to_best_baseline"],
                e["best_baseline"]["rmse"]["ratio"]
            );
        }
    }
    assert!(jobs[2]["figures"].get("image").is_none(), "{}", jobs[2]);
    assert!(jobs[3]["error"].as_str().unwrap().contains("missing.png"));

    // A re-run: every job that succeeded is a cache hit and its bytes are unchanged.
    let before: Vec<Vec<u8>> = ["a.ktx2", "b_normal.ktx2", "b-phong.ktx2"]
        .iter()
        .map(|n| std::fs::read(out.join(n)).unwrap())
        .collect();
    let r = batch(&d.join("jobs.json"), &out, &[]);
    assert_eq!(r.code, 5, "{}", r.stderr);
    assert!(
        r.stdout.contains("3 succeeded (3 from the cache)"),
        "{}",
        r.stdout
    );
    let after: Vec<Vec<u8>> = ["a.ktx2", "b_normal.ktx2", "b-phong.ktx2"]
        .iter()
        .map(|n| std::fs::read(out.join(n)).unwrap())
        .collect();
    assert_eq!(before, after);
    // The hits report the image figures the entry stored.
    assert_eq!(report(&out)["jobs"][0]["figures"], jobs[0]["figures"]);
    // Re-linking unchanged entries leaves no temporary name behind.
    assert_eq!(outputs(&out), GOOD_OUTPUTS);
    // One changed byte of an input: that job alone is fitted again.
    let img = image::GrayImage::from_fn(24, 20, |x, y| {
        image::Luma([(70 + 3 * x + 2 * y).min(200) as u8])
    });
    img.save(d.join("a_rough.png")).unwrap();
    let r = batch(&d.join("jobs.json"), &out, &[]);
    assert!(
        r.stdout.contains("3 succeeded (2 from the cache)"),
        "{}",
        r.stdout
    );
    assert_ne!(std::fs::read(out.join("a.ktx2")).unwrap(), before[0]);
}

/// What `mipfit gltf INPUT --lobe aniso -o OUT` writes.
fn gltf_aniso_reference(input: &Path, out: &Path) -> Vec<u8> {
    let r = mipfit(&[
        "--quiet".as_ref(),
        "gltf".as_ref(),
        input.as_os_str(),
        "--lobe".as_ref(),
        "aniso".as_ref(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    std::fs::read(out).unwrap()
}

#[test]
fn a_folder_is_one_job_per_normal_map_with_its_roughness_map() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_normal_map(&d.join("rock_normal.png"), 16, 16, 0.5);
    write_grey_map(&d.join("rock_roughness.png"), 16, 16);
    write_normal_map(&d.join("tile_nor.png"), 8, 8, 2.0);
    write_grey_map(&d.join("notes.png"), 8, 8);
    let out = d.join("out");
    let r = batch(d, &out, &["--options", r#"{"brdf": "ggx"}"#]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(
        outputs(&out),
        ["batch-report.json", "rock_normal.ktx2", "tile_nor.ktx2"]
    );
    let rep = report(&out);
    let info = mipfit(&["info".as_ref(), out.join("rock_normal.ktx2").as_os_str()]);
    assert!(
        info.stdout.contains("rock_roughness.png"),
        "{}",
        info.stdout
    );
    assert_eq!(rep["summary"]["succeeded"], 2);
}

/// A folder with a glTF: the glTF is one job (`NAME.glb`, as `mipfit gltf` writes it, with the
/// folder options that glTF jobs take), the normal map it uses is not fitted on its own, and a
/// normal map no glTF uses still is.
#[test]
fn a_folder_cooks_its_gltf_and_the_normal_maps_no_gltf_uses() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_normal_map(&d.join("crate_normal.png"), 16, 16, 0.3);
    write_grey_map(&d.join("crate_roughness.png"), 16, 16);
    write_normal_map(&d.join("loose_normal.png"), 8, 8, 1.0);
    let doc = serde_json::json!({
        "asset": { "version": "2.0" },
        "images": [{ "uri": "crate_normal.png" }, { "uri": "crate_roughness.png" }],
        "textures": [ { "source": 0 }, { "source": 1 } ],
        "materials": [ { "name": "m", "normalTexture": { "index": 0 },
            "pbrMetallicRoughness": { "metallicRoughnessTexture": { "index": 1 } } } ]
    });
    std::fs::write(d.join("crate.gltf"), doc.to_string()).unwrap();
    let out = d.join("out");
    let r = batch(
        d,
        &out,
        &["--options", r#"{"brdf": "ggx", "lobe": "aniso"}"#],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(
        outputs(&out),
        [
            "batch-report.json",
            "crate.glb",
            "loose_normal.aniso.ktx2",
            "loose_normal.ktx2"
        ]
    );
    assert_eq!(
        std::fs::read(out.join("crate.glb")).unwrap(),
        gltf_aniso_reference(&d.join("crate.gltf"), &d.join("ref.glb"))
    );
    assert_eq!(report(&out)["summary"]["succeeded"], 2);
}

/// A run killed with SIGKILL mid-way leaves only complete outputs; the re-run finishes the
/// rest, and every output equals a run that was never interrupted.
#[test]
fn a_killed_run_leaves_nothing_partial_and_a_rerun_finishes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let n = 6;
    let mut jobs = Vec::new();
    for i in 0..n {
        write_normal_map(&d.join(format!("m{i}_normal.png")), 192, 192, i as f32);
        jobs.push(format!(
            r#"{{"normal": "m{i}_normal.png", "brdf": "ggx", "roughness": 0.3}}"#
        ));
    }
    std::fs::write(
        d.join("jobs.json"),
        format!(r#"{{"jobs": [{}]}}"#, jobs.join(",")),
    )
    .unwrap();
    let out = d.join("out");
    let mut child = Command::new(BIN)
        .args(["--quiet", "batch"])
        .arg(d.join("jobs.json"))
        .arg("-o")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Kill once the first output exists (or after 60 s), while later jobs are running.
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(60) && !out.join("m0_normal.ktx2").exists() {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(150));
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    let finished_before_kill = status.success();
    // Only complete outputs: names of the jobs, each readable in full (a link made under its
    // temporary name and not yet renamed is removed by the next run).
    for name in outputs(&out).into_iter().filter(|n| !n.ends_with(".tmp")) {
        assert!(
            name.ends_with("_normal.ktx2"),
            "unexpected {name} after the kill"
        );
        let r = mipfit(&["info".as_ref(), out.join(&name).as_os_str()]);
        assert_eq!(r.code, 0, "{name} is not a complete chain: {}", r.stderr);
    }
    let done_before: Vec<String> = outputs(&out)
        .into_iter()
        .filter(|n| !n.ends_with(".tmp"))
        .collect();
    let r = batch(&d.join("jobs.json"), &out, &[]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let hits = report(&out)["summary"]["cache_hits"].as_u64().unwrap() as usize;
    assert!(
        hits >= done_before.len(),
        "{hits} hits, {} done before",
        done_before.len()
    );
    if !finished_before_kill {
        assert!(
            hits < n,
            "the kill came after the run had finished every job"
        );
    }
    let names: Vec<String> = (0..n).map(|i| format!("m{i}_normal.ktx2")).collect();
    let mut want = names.clone();
    want.push("batch-report.json".into());
    want.sort();
    assert_eq!(outputs(&out), want, "no temporary file is left");
    // The cache holds no temporary folder, and the outputs equal an uninterrupted run's.
    let cache: Vec<PathBuf> = std::fs::read_dir(out.join(".mipfit-cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(cache
        .iter()
        .all(|p| !p.file_name().unwrap().to_string_lossy().starts_with("tmp-")));
    assert_eq!(cache.len(), n);
    let fresh = d.join("fresh");
    let r = batch(&d.join("jobs.json"), &fresh, &["--jobs", "3"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for i in 0..n {
        let name = format!("m{i}_normal.ktx2");
        assert_eq!(
            std::fs::read(out.join(&name)).unwrap(),
            std::fs::read(fresh.join(&name)).unwrap(),
            "{name}"
        );
    }
}

/// A glTF job writes `NAME.glb`, byte-identical to `mipfit gltf`; a changed image it reads
/// (not the glTF itself) makes it fit again; fit-only defaults do not apply to it; a URI
/// outside its folder fails that job alone.
#[test]
fn a_gltf_job_is_mipfit_gltf_and_its_key_covers_the_files_it_names() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_normal_map(&d.join("n.png"), 16, 16, 0.3);
    write_grey_map(&d.join("mr.png"), 16, 16);
    let doc = |images: serde_json::Value| {
        serde_json::json!({
            "asset": { "version": "2.0" },
            "images": images,
            "textures": [ { "source": 0 }, { "source": 1 } ],
            "materials": [ { "name": "m", "normalTexture": { "index": 0 },
                "pbrMetallicRoughness": { "roughnessFactor": 0.8,
                    "metallicRoughnessTexture": { "index": 1 } } } ]
        })
        .to_string()
    };
    std::fs::write(
        d.join("scene.gltf"),
        doc(serde_json::json!([{ "uri": "n.png" }, { "uri": "mr.png" }])),
    )
    .unwrap();
    std::fs::write(
        d.join("outside.gltf"),
        doc(serde_json::json!([{ "uri": "../n.png" }, { "uri": "mr.png" }])),
    )
    .unwrap();
    std::fs::write(
        d.join("jobs.json"),
        r#"{"defaults": {"brdf": "ggx", "roughness": 0.5, "lobe": "aniso"},
            "jobs": [{"gltf": "scene.gltf"}, {"gltf": "outside.gltf"},
                     {"gltf": "scene.gltf", "name": "bad", "roughness": 0.5}]}"#,
    )
    .unwrap();
    let out = d.join("out");
    let r = batch(&d.join("jobs.json"), &out, &[]);
    assert_eq!(r.code, 5, "{}", r.stderr);
    assert!(r.stdout.contains("3 jobs: 1 succeeded"), "{}", r.stdout);
    assert!(
        r.stderr.contains("outside the input's directory"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr
            .contains("unknown key \"roughness\" for a glTF job"),
        "{}",
        r.stderr
    );
    assert_eq!(
        std::fs::read(out.join("scene.glb")).unwrap(),
        gltf_aniso_reference(&d.join("scene.gltf"), &d.join("ref.glb"))
    );
    let rep = report(&out);
    assert_eq!(rep["jobs"][0]["figures"]["materials_handled"], 1);
    let key = rep["jobs"][0]["key"].clone();
    // Unchanged: a hit. A changed byte of an image the glTF names: fitted again.
    let r = batch(&d.join("jobs.json"), &out, &[]);
    assert!(
        r.stdout.contains("1 succeeded (1 from the cache)"),
        "{}",
        r.stdout
    );
    write_grey_map(&d.join("mr.png"), 16, 8);
    let r = batch(&d.join("jobs.json"), &out, &[]);
    assert!(
        r.stdout.contains("1 succeeded (0 from the cache)"),
        "{}",
        r.stdout
    );
    assert_ne!(report(&out)["jobs"][0]["key"], key);
    assert_eq!(
        outputs(&out),
        ["batch-report.json", "scene.glb"],
        "nothing but the job's output"
    );
}
