//! Black-box tests of `mipfit render` and `mipfit compare`: outputs, JSON, scene files, and bad
//! input (one line, documented exit code, nothing written).

mod common;

/// `mipfit ARGS` through the shared runner (no standard input, a hard time limit).
fn run(args: &[&str]) -> (i32, String, String) {
    let r = common::mipfit(args);
    (r.code, r.stdout, r.stderr)
}

/// A small fitted chain for the tests (the demo's stripes, 32×32).
fn chain(dir: &std::path::Path) -> String {
    let (code, _, err) = run(&[
        "--quiet",
        "demo",
        "--out",
        dir.to_str().unwrap(),
        "--size",
        "32",
        "--no-render",
    ]);
    assert_eq!(code, 0, "{err}");
    dir.join("stripes.ktx2").display().to_string()
}

#[test]
fn render_writes_the_image_and_reports_the_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let c = chain(tmp.path());
    let out = tmp.path().join("f.png");
    let (code, stdout, err) = run(&[
        "--quiet",
        "render",
        "--mesh",
        "sphere",
        "--chain",
        &c,
        "--mode",
        "tsl",
        "--distance",
        "6",
        "--size",
        "48x32",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    for key in [
        "mode",
        "level_m",
        "distant_level",
        "texels_shaded",
        "pixels_covered",
        "seconds",
    ] {
        assert!(j.get(key).is_some(), "missing {key} in {stdout}");
    }
    assert_eq!(j["mode"], "tsl");
    assert!(j["pixels_covered"].as_u64().unwrap() > 0);
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (48, 32));
    // The same frame from a scene file.
    let scene = tmp.path().join("scene.json");
    std::fs::write(
        &scene,
        r#"{"mesh": "sphere", "distance": 6, "size": [48, 32], "mode": "tsl"}"#,
    )
    .unwrap();
    let out2 = tmp.path().join("g.png");
    let (code, _, err) = run(&[
        "--quiet",
        "render",
        "--scene",
        scene.to_str().unwrap(),
        "--chain",
        &c,
        "-o",
        out2.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&out2).unwrap());
}

#[test]
fn compare_writes_images_metrics_and_report() {
    let tmp = tempfile::tempdir().unwrap();
    let c = chain(tmp.path());
    let dir = tmp.path().join("cmp");
    let (code, stdout, err) = run(&[
        "--quiet",
        "compare",
        "--mesh",
        "torus",
        "--chain",
        &c,
        "--size",
        "40x40",
        "--spp",
        "4",
        "--near",
        "3",
        "--far",
        "9",
        "--stops",
        "2",
        "--frames",
        "2",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("screen-linear") && stdout.contains("tsl-full"));
    for f in [
        "side-by-side.png",
        "sequence.gif",
        "metrics.json",
        "report.html",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["stops"].as_array().unwrap().len(), 2);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("data:image/gif;base64,"));
    // APNG instead of GIF: one stop, two frames.
    let apng = tmp.path().join("cmp-apng");
    let (code, _, err) = run(&[
        "--quiet",
        "compare",
        "--mesh",
        "sphere",
        "--chain",
        &c,
        "--size",
        "24x24",
        "--spp",
        "4",
        "--stops",
        "1",
        "--distance",
        "4",
        "--frames",
        "2",
        "--apng",
        "-o",
        apng.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(apng.join("sequence.apng")).unwrap();
    let decoder = image::codecs::png::PngDecoder::new(std::io::Cursor::new(bytes)).unwrap();
    assert!(decoder.is_apng().unwrap());
    assert!(!apng.join("sequence.gif").exists());
    let html = std::fs::read_to_string(apng.join("report.html")).unwrap();
    assert!(html.contains("data:image/apng;base64,"));
}

/// `compare` replaces the files of an earlier run only with `--force`.
#[test]
fn compare_keeps_an_earlier_run_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let c = chain(tmp.path());
    let dir = tmp.path().join("cmp");
    let d = dir.to_str().unwrap();
    let args = |force: bool| {
        let mut v = vec![
            "--quiet",
            "compare",
            "--mesh",
            "plane",
            "--chain",
            &c,
            "--size",
            "16x16",
            "--spp",
            "1",
            "--stops",
            "1",
            "--distance",
            "3",
            "--frames",
            "1",
            "-o",
            d,
        ];
        if force {
            v.push("--force");
        }
        v
    };
    let (code, _, err) = run(&args(false));
    assert_eq!(code, 0, "{err}");
    let report = std::fs::read(dir.join("report.html")).unwrap();
    let (code, _, err) = run(&args(false));
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(dir.join("report.html")).unwrap(), report);
    let (code, _, err) = run(&args(true));
    assert_eq!(code, 0, "{err}");
}

#[test]
fn bad_render_input_fails_with_one_line_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let c = chain(tmp.path());
    let bad_obj = tmp.path().join("bad.obj");
    std::fs::write(&bad_obj, "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n").unwrap();
    let no_uv = tmp.path().join("nouv.obj");
    std::fs::write(&no_uv, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let out = tmp.path().join("o.png");
    let o = out.to_str().unwrap();
    let bad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../mipfit-io/tests/bad");
    let huge_ply = bad.join("huge-vertex-count.ply");
    let huge_ktx2 = bad.join("huge-chain.ktx2");
    let cases: Vec<(Vec<&str>, i32, &str)> = vec![
        (vec!["--mesh", bad_obj.to_str().unwrap()], 3, "bad.obj"),
        // Absurd declared sizes: refused from the headers, before allocating.
        (
            vec!["--mesh", huge_ply.to_str().unwrap()],
            3,
            "huge-vertex-count.ply",
        ),
        (
            vec!["--chain", huge_ktx2.to_str().unwrap()],
            3,
            "--max-memory",
        ),
        (vec!["--max-memory", "1K"], 3, "--max-memory"),
        (vec!["--mesh", no_uv.to_str().unwrap()], 3, "nouv.obj"),
        (vec!["--mesh", "/nonexistent/m.obj"], 2, "m.obj"),
        (vec!["--mesh", "teapot"], 1, "teapot"),
        (vec!["--distance", "0.5"], 1, "--distance"),
        (vec!["--spp", "10"], 1, "--spp"),
        (vec!["--size", "0x10"], 1, "size"),
        (vec!["--chain", "/nonexistent/c.ktx2"], 2, "c.ktx2"),
    ];
    for (extra, want, needle) in cases {
        let mut args = vec![
            "--quiet", "render", "--mesh", "sphere", "--chain", &c, "-o", o,
        ];
        args.extend(extra.iter().copied());
        let (code, _, err) = run(&args);
        assert_eq!(code, want, "{args:?}: {err}");
        // clap's usage errors add a "try --help" hint line; every other error is one line.
        let first = err.lines().next().unwrap_or("");
        if !first.starts_with("error:") {
            assert_eq!(
                err.trim_end().lines().count(),
                1,
                "{args:?}: not one line: {err}"
            );
            assert!(first.starts_with("mipfit: "), "{err}");
        }
        assert!(
            first.contains(needle),
            "{args:?}: {err} does not name {needle}"
        );
        assert!(!out.exists(), "{args:?} wrote an output");
    }
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert!(
        leftovers
            .iter()
            .all(|n| !n.to_string_lossy().contains(".tmp")),
        "{leftovers:?}"
    );
}

/// A glTF mesh names its normal texture: a chain of another size is refused (exit 3, naming
/// the chain), and without a material the mesh's own texture is fitted.
#[test]
fn gltf_material_size_is_checked_and_its_normal_texture_used() {
    let data = std::env::var_os("MIPFIT_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
        });
    let gltf = data.join("gltf-sample-models/TwoSidedPlane/glTF/TwoSidedPlane.gltf");
    if !gltf.is_file() {
        println!("SKIP: {} not found (set MIPFIT_DATA)", gltf.display());
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let c = chain(tmp.path()); // 32x32; the plane's normal texture is 256x256
    let out = tmp.path().join("o.png");
    let g = gltf.to_str().unwrap();
    let (code, _, err) = run(&[
        "--quiet",
        "render",
        "--mesh",
        g,
        "--chain",
        &c,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("stripes.ktx2") && err.contains("256x256") && err.lines().count() == 1,
        "{err}"
    );
    assert!(!out.exists());
    let (code, stdout, err) = run(&[
        "--quiet",
        "render",
        "--mesh",
        g,
        "--orbit",
        "0,60",
        "--distance",
        "2",
        "--size",
        "32x32",
        "-o",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(j["pixels_covered"].as_u64().unwrap() > 0, "{stdout}");

    // The mesh's own roughness (metallicRoughnessTexture G × roughnessFactor, here 1) is the
    // material's unless a flag gives the powers: the frame is the one the explicit flags give,
    // and not the default constant power's.
    let dir = gltf.parent().unwrap();
    let normal = dir.join("TwoSidedPlane_Normal.png");
    let rough = dir.join("TwoSidedPlane_MetallicRoughness.png");
    let frame = |extra: &[&str], name: &str| -> Vec<u8> {
        let o = tmp.path().join(name);
        let mut args = vec![
            "--quiet",
            "render",
            "--mesh",
            g,
            "--brdf",
            "ggx",
            "--orbit",
            "0,60",
            "--distance",
            "2",
            "--size",
            "32x32",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", o.to_str().unwrap()]);
        let (code, _, err) = run(&args);
        assert_eq!(code, 0, "{extra:?}: {err}");
        std::fs::read(&o).unwrap()
    };
    let own = frame(&[], "own.png");
    let explicit = frame(
        &[
            "--normal",
            normal.to_str().unwrap(),
            "--roughness-map",
            rough.to_str().unwrap(),
            "--map-channel",
            "g",
        ],
        "explicit.png",
    );
    assert_eq!(
        own, explicit,
        "the mesh's own roughness is not its material's"
    );
    assert_ne!(own, frame(&["--power", "64"], "p64.png"));
}

/// `--gpu` without an adapter: one line, exit 2, nothing written; the CPU path still works.
#[test]
fn gpu_without_an_adapter_fails_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let c = chain(tmp.path());
    let out = tmp.path().join("o.png");
    let o = out.to_str().unwrap();
    let args = [
        "--quiet", "render", "--gpu", "--mesh", "plane", "--chain", &c, "--size", "16x16", "-o", o,
    ];
    let mut cmd = std::process::Command::new(common::BIN);
    cmd.args(args)
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("WGPU_BACKEND", "vulkan");
    let res = common::run_with_timeout(
        cmd,
        "mipfit render --gpu",
        std::time::Duration::from_secs(300),
    );
    let err = res.stderr;
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| !l.contains("XDG_RUNTIME_DIR"))
        .collect();
    assert_eq!(res.code, 2, "{err}");
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].starts_with("mipfit: GPU: no GPU adapter"), "{err}");
    assert!(!out.exists());
    let (code, _, err) = run(&args
        .iter()
        .filter(|a| **a != "--gpu")
        .copied()
        .collect::<Vec<_>>());
    assert_eq!(code, 0, "{err}");
    assert!(out.exists());
}

/// Scene files: several lights with negative components (`--light=-1,0,0.5`), and a key that
/// is not a flag or a value that does not parse is a usage error naming the file.
#[test]
fn scene_file_keys_become_flags_and_bad_keys_name_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let c = chain(tmp.path());
    let good = tmp.path().join("good.json");
    std::fs::write(&good, r#"{"mesh": "torus", "distance": 6, "size": [24, 16], "light": [[0.3, 0.4, 1], [-1, 0, 0.5]], "no_cull": true}"#).unwrap();
    let out = tmp.path().join("o.png");
    let (code, _, err) = run(&[
        "--quiet",
        "render",
        "--scene",
        good.to_str().unwrap(),
        "--chain",
        &c,
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for (name, text) in [
        ("typo.json", r#"{"distanc": 6}"#),
        ("value.json", r#"{"distance": "far"}"#),
        ("broken.json", "{\"mesh\": "),
    ] {
        let f = tmp.path().join(name);
        std::fs::write(&f, text).unwrap();
        let o2 = tmp.path().join("o2.png");
        let (code, _, err) = run(&[
            "--quiet",
            "render",
            "--scene",
            f.to_str().unwrap(),
            "--chain",
            &c,
            "-o",
            o2.to_str().unwrap(),
        ]);
        assert!(code == 1 || code == 3, "{name}: exit {code}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(
            err.starts_with("mipfit: ") && err.contains(name),
            "{name}: {err}"
        );
        assert!(!o2.exists());
    }
}

/// The bytes of `render --mesh plane --size 32x32 EXTRA -o OUT`, which must succeed.
fn plane_frame(extra: &[&str], out: &str) -> Vec<u8> {
    let mut args = vec!["-q", "render", "--mesh", "plane", "--size", "32x32"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["-o", out]);
    let (code, _, err) = run(&args);
    assert_eq!(code, 0, "render {extra:?}: {err}");
    std::fs::read(out).unwrap()
}

/// `--brdf ggx` on `render`: a map fitted on the fly gets the GGX chain `mipfit fit --brdf ggx`
/// writes (the same frame, byte for byte), shaded with Cook–Torrance (not the Blinn-Phong
/// frame); with `--chain` the flag may only restate the chain's model; `compare` reports it.
#[test]
fn brdf_ggx_fits_on_the_fly_and_must_agree_with_a_chain() {
    let tmp = tempfile::tempdir().unwrap();
    chain(tmp.path());
    // The demo's input as an 8-bit PNG: a normal map like any other.
    let normal = tmp.path().join("previews/level-00-normal.png");
    let normal = normal.to_str().unwrap();
    let p = |name: &str| tmp.path().join(name).display().to_string();
    let (code, _, err) = run(&[
        "-q",
        "fit",
        normal,
        "--brdf",
        "ggx",
        "--roughness",
        "0.4",
        "-o",
        &p("ggx.ktx2"),
    ]);
    assert_eq!(code, 0, "{err}");
    let frame = |extra: &[&str], out: &str| plane_frame(extra, &p(out));
    let from_chain = frame(&["--chain", &p("ggx.ktx2")], "chain.png");
    let on_the_fly = frame(
        &["--normal", normal, "--brdf", "ggx", "--roughness", "0.4"],
        "fly.png",
    );
    assert_eq!(
        from_chain, on_the_fly,
        "render --brdf ggx is not the fit --brdf ggx chain's frame"
    );
    let restated = frame(
        &["--chain", &p("ggx.ktx2"), "--brdf", "ggx"],
        "restated.png",
    );
    assert_eq!(from_chain, restated);
    let blinn_phong = frame(&["--normal", normal, "--roughness", "0.4"], "bp.png");
    assert_ne!(
        from_chain, blinn_phong,
        "GGX and Blinn-Phong frames are identical"
    );

    let (code, _, err) = run(&[
        "-q",
        "render",
        "--mesh",
        "plane",
        "--chain",
        &p("ggx.ktx2"),
        "--brdf",
        "blinn-phong",
        "--size",
        "32x32",
        "-o",
        &p("no.png"),
    ]);
    assert_eq!(code, 1, "{err}");
    common::one_line_error(&err, "records brdf ggx").unwrap();
    assert!(!tmp.path().join("no.png").exists());

    let out = p("cmp");
    let (code, _, err) = run(&[
        "-q",
        "compare",
        "--mesh",
        "plane",
        "--chain",
        &p("ggx.ktx2"),
        "--size",
        "16x16",
        "--spp",
        "4",
        "--stops",
        "1",
        "--frames",
        "1",
        "-o",
        &out,
    ]);
    assert_eq!(code, 0, "{err}");
    let metrics = std::fs::read_to_string(tmp.path().join("cmp/metrics.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&metrics).unwrap();
    assert_eq!(m["scene"]["brdf"], "ggx", "{metrics}");
    assert_eq!(m["scene"]["specular"], 1.0, "GGX's default ks: {metrics}");
}

/// `--lobe aniso` on `render`: a map fitted on the fly gets the anisotropic chain `mipfit fit
/// --brdf ggx --lobe aniso` writes with its companion (the same frame, byte for byte), which
/// is not the isotropic frame on the stripes; it is refused with a chain or without GGX.
#[test]
fn lobe_aniso_fits_on_the_fly() {
    let tmp = tempfile::tempdir().unwrap();
    chain(tmp.path());
    let normal = tmp.path().join("previews/level-00-normal.png");
    let normal = normal.to_str().unwrap();
    let p = |name: &str| tmp.path().join(name).display().to_string();
    let ggx = ["--brdf", "ggx", "--roughness", "0.4"];
    let mut fit = vec!["-q", "fit", normal, "--lobe", "aniso", "-o"];
    let out = p("aniso.ktx2");
    fit.push(&out);
    fit.extend_from_slice(&ggx);
    let (code, _, err) = run(&fit);
    assert_eq!(code, 0, "{err}");
    assert!(tmp.path().join("aniso.aniso.ktx2").is_file());
    // Seen at 60°, where the lobes' stretch shows.
    let frame = |extra: &[&str], out: &str| {
        plane_frame(
            &[&["--distance", "1.5", "--orbit", "0,60"], extra].concat(),
            &p(out),
        )
    };
    let from_chain = frame(&["--chain", &p("aniso.ktx2")], "chain.png");
    let mut fly = vec!["--normal", normal, "--lobe", "aniso"];
    fly.extend_from_slice(&ggx);
    assert_eq!(
        from_chain,
        frame(&fly, "fly.png"),
        "render --lobe aniso is not the fit --lobe aniso chain's frame"
    );
    let mut iso = vec!["--normal", normal];
    iso.extend_from_slice(&ggx);
    assert_ne!(
        from_chain,
        frame(&iso, "iso.png"),
        "anisotropic and isotropic frames of the stripes are identical"
    );
    for (extra, says) in [
        (vec!["--chain", out.as_str()], "--chain brings its own"),
        (vec!["--normal", normal], "use --brdf ggx"),
    ] {
        let mut args = vec!["-q", "render", "--mesh", "plane", "--lobe", "aniso"];
        args.extend_from_slice(&extra);
        let no = p("no.png");
        args.extend_from_slice(&["-o", &no]);
        let (code, _, err) = run(&args);
        assert_eq!(code, 1, "{extra:?}: {err}");
        common::one_line_error(&err, says).unwrap();
        assert!(!tmp.path().join("no.png").exists());
    }
}

/// A one-quad glTF (`NAME.gltf` + `NAME.bin`, the quad in z = 0 facing +Z, UVs over [0, 1]²)
/// whose one material is `material`, with `images` as the image URIs (textures 0, 1, … are
/// images 0, 1, …).
fn write_quad_gltf(
    dir: &std::path::Path,
    name: &str,
    images: &[&str],
    material: serde_json::Value,
) -> std::path::PathBuf {
    let mut bin = Vec::new();
    let positions = [
        [-1.0f32, -1.0, 0.0],
        [1.0, -1.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ];
    let uvs = [[0.0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    for p in positions {
        p.iter()
            .for_each(|c| bin.extend_from_slice(&c.to_le_bytes()));
    }
    for _ in 0..4 {
        [0.0f32, 0.0, 1.0]
            .iter()
            .for_each(|c| bin.extend_from_slice(&c.to_le_bytes()));
    }
    for uv in uvs {
        uv.iter()
            .for_each(|c| bin.extend_from_slice(&c.to_le_bytes()));
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let json = serde_json::json!({
        "asset": { "version": "2.0" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0 }],
        "meshes": [{ "primitives": [{
            "attributes": { "POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2 },
            "indices": 3, "material": 0, "mode": 4 }] }],
        "buffers": [{ "uri": format!("{name}.bin"), "byteLength": bin.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 96, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 128, "byteLength": 12 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [-1, -1, 0], "max": [1, 1, 0] },
            { "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3" },
            { "bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2" },
            { "bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR" }
        ],
        "images": images.iter().map(|u| serde_json::json!({ "uri": u })).collect::<Vec<_>>(),
        "textures": (0..images.len()).map(|i| serde_json::json!({ "source": i })).collect::<Vec<_>>(),
        "materials": [material]
    });
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
    path
}

/// A glTF mesh's own normal texture is read where its KHR_texture_transform puts it: an offset
/// of half the texture renders another frame, an offset of a whole texture (REPEAT) the same
/// one within float rounding; a base colour read with other UVs than the normal texture's
/// gets a warning (the renderers read every texture at the normal texture's UVs).
#[test]
fn gltf_texture_transform_moves_where_the_normal_texture_is_read() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_tilted_normal_map(&dir.join("n.png"));
    image::RgbImage::from_pixel(4, 4, image::Rgb([200, 180, 160]))
        .save(dir.join("base.png"))
        .unwrap();
    let material = |offset: [f64; 2]| {
        serde_json::json!({
            "normalTexture": { "index": 0, "extensions": {
                "KHR_texture_transform": { "offset": offset } } },
            "pbrMetallicRoughness": { "roughnessFactor": 0.5 }
        })
    };
    let frame = |mesh: &std::path::Path, name: &str| quad_frame(dir, mesh, &GGX, name);
    let (plain, _) = frame(
        &write_quad_gltf(dir, "plain", &["n.png"], material([0.0, 0.0])),
        "plain.exr",
    );
    let (half, _) = frame(
        &write_quad_gltf(dir, "half", &["n.png"], material([0.5, 0.0])),
        "half.exr",
    );
    let (whole, err) = frame(
        &write_quad_gltf(dir, "whole", &["n.png"], material([1.0, 0.0])),
        "whole.exr",
    );
    let peak = plain.iter().fold(0.0f32, |m, &v| m.max(v));
    assert!(
        max_abs_diff(&plain, &half) > 0.05 * peak,
        "an offset of half the texture changed nothing"
    );
    assert!(
        max_abs_diff(&plain, &whole) < 1e-4 * peak,
        "a whole-texture offset should read the same texels: {}",
        max_abs_diff(&plain, &whole)
    );
    assert!(!err.contains("other UVs"), "{err}");
    let mut with_base = material([0.5, 0.0]);
    with_base["pbrMetallicRoughness"]["baseColorTexture"] = serde_json::json!({ "index": 1 });
    let (_, err) = frame(
        &write_quad_gltf(dir, "base", &["n.png", "base.png"], with_base),
        "base.exr",
    );
    assert!(
        err.contains("baseColorTexture uses other UVs than its normal texture"),
        "{err}"
    );
}

/// A 16×16 8-bit normal map with normals tilted both ways on both axes (codes 98…157).
fn write_tilted_normal_map(path: &std::path::Path) -> image::RgbImage {
    let img = image::RgbImage::from_fn(16, 16, |x, y| {
        image::Rgb([98 + (x as u8 * 7) % 60, 98 + (y as u8 * 11) % 60, 230])
    });
    img.save(path).unwrap();
    img
}

/// `render` of `mesh` (a one-quad glTF of [`write_quad_gltf`], its own material unless `extra`
/// says otherwise), `screen-fitted` from 1.6 radii, 32×32, with `extra` flags, into
/// `dir/name` (EXR): the exit code, what it said on stderr, and the output's path.
fn quad_render(
    dir: &std::path::Path,
    mesh: &std::path::Path,
    extra: &[&str],
    name: &str,
) -> (i32, String, std::path::PathBuf) {
    let o = dir.join(name);
    let mut args = vec![
        "render",
        "--mesh",
        mesh.to_str().unwrap(),
        "--mode",
        "screen-fitted",
        "--distance",
        "1.6",
        "--size",
        "32x32",
    ];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["-o", o.to_str().unwrap()]);
    let (code, _, err) = run(&args);
    (code, err, o)
}

/// The flags of a GGX render.
const GGX: [&str; 2] = ["--brdf", "ggx"];

/// [`quad_render`]'s frame, which must have rendered, and its stderr.
fn quad_frame(
    dir: &std::path::Path,
    mesh: &std::path::Path,
    extra: &[&str],
    name: &str,
) -> (Vec<f32>, String) {
    let (code, err, o) = quad_render(dir, mesh, extra, name);
    assert_eq!(code, 0, "{name}: {err}");
    (exr_frame(&o), err)
}

/// A linear float frame written by `render -o F.exr`.
fn exr_frame(path: &std::path::Path) -> Vec<f32> {
    image::open(path).unwrap().to_rgb32f().into_raw()
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// A glTF mesh's own material folds `normalTexture.scale` into its normals as glTF defines it
/// (x and y scaled, renormalized; `mipfit gltf` folds it with the same function): scale 0.5
/// renders differently from scale 1, and as the normal map pre-scaled by hand (a signed float
/// EXR) does, within float rounding.
#[test]
fn gltf_normal_scale_is_folded_into_the_rendered_normals() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let normal = write_tilted_normal_map(&dir.join("n.png"));
    let material = |scale: f64| {
        serde_json::json!({
            "normalTexture": { "index": 0, "scale": scale },
            "pbrMetallicRoughness": { "roughnessFactor": 0.5 }
        })
    };
    let half = write_quad_gltf(dir, "half", &["n.png"], material(0.5));
    let one = write_quad_gltf(dir, "one", &["n.png"], material(1.0));
    // The same normals scaled by hand: normalize((2v − 1) · (0.5, 0.5, 1)), stored signed.
    let pre = dir.join("prescaled.exr");
    image::Rgb32FImage::from_fn(16, 16, |x, y| {
        let p = normal.get_pixel(x, y);
        let c = |i: usize| p[i] as f64 / 255.0 * 2.0 - 1.0;
        let (nx, ny, nz) = (c(0) * 0.5, c(1) * 0.5, c(2));
        let len = (nx * nx + ny * ny + nz * nz).sqrt();
        image::Rgb([(nx / len) as f32, (ny / len) as f32, (nz / len) as f32])
    })
    .save(&pre)
    .unwrap();
    let frame = |mesh: &std::path::Path, extra: &[&str], name: &str| -> Vec<f32> {
        quad_frame(dir, mesh, &[&GGX[..], extra].concat(), name).0
    };
    let scaled = frame(&half, &[], "half.exr");
    let unscaled = frame(&one, &[], "one.exr");
    let by_hand = frame(
        &one,
        &["--normal", pre.to_str().unwrap(), "--roughness", "0.5"],
        "by-hand.exr",
    );
    let peak = unscaled.iter().fold(0.0f32, |m, &v| m.max(v));
    assert!(peak > 0.0, "a black frame");
    let to_hand = max_abs_diff(&scaled, &by_hand);
    let to_one = max_abs_diff(&scaled, &unscaled);
    assert!(
        to_hand <= 1e-4 * peak,
        "scale 0.5 is not the pre-scaled map's frame: max difference {to_hand} (peak {peak})"
    );
    assert!(
        to_one > 0.05 * peak,
        "scale 0.5 renders as scale 1 does: max difference {to_one} (peak {peak})"
    );
}

/// A glTF material's `metallicRoughnessTexture` of another size than its normal texture is
/// resampled to the normal texture's size (`mipfit_io::resample`, as `mipfit gltf` does), not
/// refused: the frame is the one the explicit flags give with that resampled roughness; a
/// `--roughness-map` of the wrong size given on the command line is still refused.
#[test]
fn gltf_roughness_texture_of_another_size_is_resampled() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_tilted_normal_map(&dir.join("n.png"));
    // 8×8 ORM-like: R occlusion, G roughness 0.16…0.98, B metallic.
    let mr = image::RgbImage::from_fn(8, 8, |x, y| {
        image::Rgb([200, 40 + ((x * 29 + y * 13) % 211) as u8, 10])
    });
    mr.save(dir.join("mr.png")).unwrap();
    let gltf = write_quad_gltf(
        dir,
        "m",
        &["n.png", "mr.png"],
        serde_json::json!({
            "normalTexture": { "index": 0 },
            "pbrMetallicRoughness": { "metallicRoughnessTexture": { "index": 1 } }
        }),
    );
    // The resampled roughness, stored as floats so that nothing is rounded.
    let g: Vec<f32> = mr.pixels().map(|p| p[1] as f32 / 255.0).collect();
    let r16 = mipfit_io::resample(&g, 8, 8, 16, 16);
    let rough = dir.join("rough16.exr");
    image::Rgb32FImage::from_fn(16, 16, |x, y| {
        let v = r16[(y * 16 + x) as usize];
        image::Rgb([v, v, v])
    })
    .save(&rough)
    .unwrap();
    let render =
        |extra: &[&str], name: &str| quad_render(dir, &gltf, &[&GGX[..], extra].concat(), name);
    let (code, err, own) = render(&[], "own.exr");
    assert_eq!(code, 0, "the glTF's own 8x8 roughness was refused: {err}");
    let n = dir.join("n.png");
    let (code, err, explicit) = render(
        &[
            "--normal",
            n.to_str().unwrap(),
            "--roughness-map",
            rough.to_str().unwrap(),
            "--map-channel",
            "r",
        ],
        "explicit.exr",
    );
    assert_eq!(code, 0, "{err}");
    let (own, explicit) = (exr_frame(&own), exr_frame(&explicit));
    assert_eq!(
        own, explicit,
        "the glTF's roughness is not its resampled texture"
    );
    let (code, err, constant) = render(&["--roughness", "0.5"], "constant.exr");
    assert_eq!(code, 0, "{err}");
    assert!(max_abs_diff(&own, &exr_frame(&constant)) > 0.0);
    // The user's own map of the wrong size: refused, naming it and both sizes.
    let mr_path = dir.join("mr.png");
    for extra in [
        vec![
            "--roughness-map",
            mr_path.to_str().unwrap(),
            "--map-channel",
            "g",
        ],
        vec![
            "--normal",
            n.to_str().unwrap(),
            "--roughness-map",
            mr_path.to_str().unwrap(),
            "--map-channel",
            "g",
        ],
    ] {
        let (code, err, out) = render(&extra, "refused.exr");
        assert_eq!(code, 3, "{extra:?}: {err}");
        common::one_line_error(&err, "mr.png").unwrap();
        assert!(err.contains("8x8") && err.contains("16x16"), "{err}");
        assert!(!out.exists());
    }
}

/// A glTF mesh's base colour and metallic shade it (glTF's metal/rough model, radiance grey):
/// `kd = (1 − metallic) × the linear luminance of baseColorFactor × the sRGB-decoded
/// baseColorTexture`, metallic = `metallicFactor` × B of `metallicRoughnessTexture`; an
/// explicit `--kd` wins over the base colour's.
#[test]
fn gltf_base_colour_and_metallic_set_kd_and_an_explicit_kd_wins() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    write_tilted_normal_map(&dir.join("n.png"));
    // sRGB 188 is linear 0.50289 on every channel (so the luminance too).
    image::RgbImage::from_pixel(8, 8, image::Rgb([188, 188, 188]))
        .save(dir.join("base.png"))
        .unwrap();
    // Roughness 0.5 in G, metallic 1 in B.
    image::RgbImage::from_pixel(16, 16, image::Rgb([255, 128, 255]))
        .save(dir.join("mr.png"))
        .unwrap();
    let pbr = |extra: serde_json::Value| {
        let mut m = serde_json::json!({ "normalTexture": { "index": 0 } });
        m["pbrMetallicRoughness"] = extra;
        m
    };
    let white = write_quad_gltf(
        dir,
        "white",
        &["n.png"],
        pbr(serde_json::json!({ "metallicFactor": 0.0, "roughnessFactor": 0.5 })),
    );
    let textured = write_quad_gltf(
        dir,
        "textured",
        &["n.png", "base.png"],
        pbr(
            serde_json::json!({ "metallicFactor": 0.0, "roughnessFactor": 0.5,
            "baseColorTexture": { "index": 1 } }),
        ),
    );
    let half_metal = write_quad_gltf(
        dir,
        "half",
        &["n.png", "mr.png"],
        pbr(serde_json::json!({ "metallicFactor": 0.5,
            "metallicRoughnessTexture": { "index": 1 } })),
    );
    let frame = |mesh: &std::path::Path, extra: &[&str], name: &str| -> Vec<f32> {
        quad_frame(dir, mesh, extra, name).0
    };
    let eq = |a: &[f32], b: &[f32], what: &str| {
        let d = max_abs_diff(a, b);
        assert!(d < 1e-5, "{what}: max difference {d}");
    };
    // A white dielectric: kd = 1.
    let w = frame(&white, &[], "white.exr");
    eq(
        &w,
        &frame(&white, &["--kd", "1"], "white-kd1.exr"),
        "white = kd 1",
    );
    // Its texture decoded from sRGB: kd = 0.50289, not 188/255 = 0.737.
    let t = frame(&textured, &[], "textured.exr");
    eq(
        &t,
        &frame(&textured, &["--kd", "0.502886"], "t-kd.exr"),
        "sRGB 188 = kd 0.502886",
    );
    assert!(max_abs_diff(&t, &frame(&textured, &["--kd", "0.737"], "t-raw.exr")) > 1e-3);
    // Metallic 0.5 × B = 1: kd = 0.5 (and F0 half way to white).
    let h = frame(&half_metal, &[], "half.exr");
    eq(
        &h,
        &frame(&half_metal, &["--kd", "0.5"], "half-kd.exr"),
        "metallic 0.5 = kd 0.5",
    );
    // An explicit --kd wins: with the same F0 (metallic 0), the two materials render alike.
    eq(
        &frame(&white, &["--kd", "0.1"], "w01.exr"),
        &frame(&textured, &["--kd", "0.1"], "t01.exr"),
        "--kd 0.1 on both",
    );
    assert!(
        max_abs_diff(&w, &t) > 1e-3,
        "the base colour changes nothing"
    );
    // A base colour file that is missing: a warning naming it, and the factor alone.
    let missing = write_quad_gltf(
        dir,
        "missing",
        &["n.png", "gone.png"],
        pbr(
            serde_json::json!({ "metallicFactor": 0.0, "roughnessFactor": 0.5,
            "baseColorTexture": { "index": 1 } }),
        ),
    );
    let o = dir.join("missing.exr");
    let r = common::mipfit(&[
        "render",
        "--mesh",
        missing.to_str().unwrap(),
        "--mode",
        "screen-fitted",
        "--distance",
        "1.6",
        "--size",
        "32x32",
        "-o",
        o.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr
            .lines()
            .any(|l| l.contains("gone.png") && l.contains("factor stands alone")),
        "{}",
        r.stderr
    );
    eq(&exr_frame(&o), &w, "a missing base colour = its factor");
}

/// A 32×32 8-bit normal map of ridges along v: normals tilted about the v axis by up to ±0.6
/// rad with period 6 texels, so that coarser texels (level 1 included) spread their normals
/// along u alone (anisotropic lobes, `fit --lobe aniso`).
fn write_ridges_normal_map(path: &std::path::Path) {
    let img = image::RgbImage::from_fn(32, 32, |x, _| {
        let a = 0.6 * (std::f32::consts::TAU * (x as f32 + 0.5) / 6.0).sin();
        let code = |c: f32| ((0.5 * c + 0.5) * 255.0).round() as u8;
        image::Rgb([code(a.sin()), code(0.0), code(a.cos())])
    });
    img.save(path).unwrap();
}

/// `mipfit render` shades an anisotropic chain (`fit --brdf ggx --lobe aniso`) with the
/// anisotropy of its `NAME.aniso.ktx2` companion: the frame differs from the same chain written
/// without anisotropy, and equals it to the byte when the companion's strengths are all 0
/// (strength 0 is the isotropic lobe); without its companion the chain is refused rather than
/// shaded isotropically.
#[test]
fn aniso_chain_renders_with_its_companions_anisotropy() {
    let tmp = tempfile::tempdir().unwrap();
    let normal = tmp.path().join("ridges.png");
    write_ridges_normal_map(&normal);
    let aniso = tmp.path().join("a.ktx2");
    let (code, _, err) = run(&[
        "--quiet",
        "fit",
        normal.to_str().unwrap(),
        "-o",
        aniso.to_str().unwrap(),
        "--brdf",
        "ggx",
        "--lobe",
        "aniso",
    ]);
    assert_eq!(code, 0, "{err}");
    let companion = tmp.path().join("a.aniso.ktx2");
    assert!(
        companion.exists(),
        "fit --lobe aniso writes {}",
        companion.display()
    );
    let chain = mipfit_io::read_chain(&aniso).unwrap();
    let maps = chain.aniso.clone().expect("the chain's anisotropy");
    assert!(
        maps.iter()
            .skip(1)
            .any(|m| m.texels.iter().any(|t| t.s > 0.0)),
        "the ridges fit anisotropic lobes"
    );
    // The same chain with strength 0 everywhere, and with no anisotropy at all.
    let mut zero = chain.clone();
    for m in zero.aniso.as_mut().unwrap() {
        for t in &mut m.texels {
            t.s = 0.0;
        }
    }
    let zero_path = tmp.path().join("z.ktx2");
    mipfit_io::write_chain(&zero_path, &zero, false).unwrap();
    let mut iso = chain.clone();
    iso.aniso = None;
    iso.info.extra.retain(|(k, _)| k != "lobe");
    let iso_path = tmp.path().join("i.ktx2");
    mipfit_io::write_chain(&iso_path, &iso, false).unwrap();
    assert!(!tmp.path().join("i.aniso.ktx2").exists());
    let render_of = |chain: &std::path::Path, mode: &str| -> (Vec<f32>, serde_json::Value) {
        let out = chain.with_extension(format!("{mode}.exr"));
        let (code, stdout, err) = run(&[
            "--quiet",
            "render",
            "--mesh",
            "plane",
            "--chain",
            chain.to_str().unwrap(),
            "--mode",
            mode,
            "--distance",
            "10",
            "--size",
            "64x64",
            "-o",
            out.to_str().unwrap(),
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        (exr_frame(&out), serde_json::from_str(&stdout).unwrap())
    };
    for mode in ["screen-fitted", "tsl"] {
        let (a, stats) = render_of(&aniso, mode);
        let (z, _) = render_of(&zero_path, mode);
        let (i, _) = render_of(&iso_path, mode);
        assert!(stats["pixels_covered"].as_u64().unwrap() > 100, "{stats}");
        // Minified: the anisotropic levels (level 0 is isotropic, as the fit leaves it).
        assert!(stats["finest_level_read"].as_u64().unwrap() >= 1, "{stats}");
        let differ = a
            .iter()
            .zip(&i)
            .filter(|(x, y)| (*x - *y).abs() > 1e-4)
            .count();
        assert!(
            differ > 100,
            "{mode}: only {differ} channels differ from the isotropic chain ({stats}; max {})",
            max_abs_diff(&a, &i)
        );
        assert_eq!(z, i, "{mode}: strength 0 renders as the isotropic chain");
    }
    std::fs::remove_file(&companion).unwrap();
    let out = tmp.path().join("none.png");
    let (code, _, err) = run(&[
        "--quiet",
        "render",
        "--mesh",
        "plane",
        "--chain",
        aniso.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_ne!(code, 0, "rendered without its companion");
    assert!(err.contains("a.aniso.ktx2"), "{err}");
    assert!(!out.exists());
}
