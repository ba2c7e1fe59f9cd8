//! `mipfit demo`'s web page (`OUT/web/`): the three floors' files, and the page itself opened in
//! headless Chromium by `tools/web/demo-check.mjs` (three.js from node_modules in place of the
//! CDN), judged by its screenshot.

mod common;

use common::{ok, run_with_timeout};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// The JSON and BIN chunk of a GLB.
fn read_glb(path: &Path) -> (Value, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    let glb = gltf::binary::Glb::from_slice(&bytes).expect("a valid GLB");
    (
        serde_json::from_slice(&glb.json).unwrap(),
        glb.bin.expect("a BIN chunk").into_owned(),
    )
}

/// The KTX2 file behind texture `t` of a GLB (through `KHR_texture_basisu`).
fn ktx2_of(json: &Value, bin: &[u8], t: usize) -> Vec<u8> {
    let image = json["textures"][t]["extensions"]["KHR_texture_basisu"]["source"]
        .as_u64()
        .expect("a KHR_texture_basisu source") as usize;
    let v = &json["bufferViews"][json["images"][image]["bufferView"].as_u64().unwrap() as usize];
    let off = v["byteOffset"].as_u64().unwrap_or(0) as usize;
    let len = v["byteLength"].as_u64().unwrap() as usize;
    bin[off..off + len].to_vec()
}

/// The demo into `dir` with `args` after `--out DIR`; returns `DIR/web`.
fn demo(dir: &Path, args: &[&str]) -> PathBuf {
    let mut a = vec!["-q", "demo", "--out", dir.to_str().unwrap(), "--no-render"];
    a.extend_from_slice(args);
    ok(&a);
    dir.join("web")
}

/// The files: the linear and mipfit floors carry the same JSON (but the material's name) and
/// UASTC KTX2 textures with the full chain, whose level 0 (the demo's map) decodes identically
/// and whose coarser levels differ: only the levels differ. The mipfit-aniso floor is the
/// mipfit floor (the same normal texture, byte for byte) with its own roughness levels and an
/// anisotropy texture of every level under KHR_materials_anisotropy, isotropic at level 0
/// and anisotropic above it. Returns the level count.
fn check_files(web: &Path, size: u32) -> u32 {
    for f in ["index.html", "linear.glb", "mipfit.glb", "mipfit-aniso.glb"] {
        assert!(web.join(f).is_file(), "demo wrote no web/{f}");
    }
    let (mut lj, lb) = read_glb(&web.join("linear.glb"));
    let (mut fj, fb) = read_glb(&web.join("mipfit.glb"));
    let full = 32 - size.leading_zeros();
    for t in 0..2 {
        let (l, f) = (ktx2_of(&lj, &lb, t), ktx2_of(&fj, &fb, t));
        let (lw, lh, ll) = mipfit_export::uastc::decode_rgba8(&l).expect("libktx decodes it");
        let (fw, fh, fl) = mipfit_export::uastc::decode_rgba8(&f).expect("libktx decodes it");
        assert_eq!((lw, lh, fw, fh), (size, size, size, size));
        assert_eq!(
            (ll.len() as u32, fl.len() as u32),
            (full, full),
            "texture {t}"
        );
        assert_eq!(
            ll[0], fl[0],
            "texture {t}: level 0 differs between the halves"
        );
        if t == 0 {
            // The normal texture: the default objective (`sampled`) holds every coarse texel's
            // normal at the box-filtered normal, which is the linear filter's.
            assert_eq!(ll, fl, "normal texture: the halves' levels differ");
        } else {
            assert!(
                (1..ll.len()).any(|i| ll[i] != fl[i]),
                "texture {t}: the halves' levels are the same"
            );
        }
    }
    for j in [&mut lj, &mut fj] {
        j["materials"][0]["name"] = Value::Null;
        j["bufferViews"] = Value::Null;
        j["buffers"] = Value::Null;
    }
    assert_eq!(lj, fj, "the halves differ in more than their textures");
    let (aj, ab) = read_glb(&web.join("mipfit-aniso.glb"));
    let (fj, fb) = read_glb(&web.join("mipfit.glb"));
    assert_eq!(
        ktx2_of(&aj, &ab, 0),
        ktx2_of(&fj, &fb, 0),
        "the anisotropic fit holds the normals: the normal textures differ"
    );
    assert_ne!(ktx2_of(&aj, &ab, 1), ktx2_of(&fj, &fb, 1));
    let ext = &aj["materials"][0]["extensions"]["KHR_materials_anisotropy"];
    assert_eq!(ext["anisotropyTexture"]["index"], 2, "{aj:#}");
    assert_eq!(ext["anisotropyStrength"], 1.0);
    assert!(aj["extensionsUsed"]
        .as_array()
        .unwrap()
        .contains(&Value::from("KHR_materials_anisotropy")));
    let (w, h, levels) = mipfit_export::uastc::decode_rgba8(&ktx2_of(&aj, &ab, 2)).unwrap();
    assert_eq!((w, h, levels.len() as u32), (size, size, full));
    // B is the strength: 0 at level 0 (UASTC may move it by a step or two), well above it
    // on the stripes' coarse texels.
    assert!(
        levels[0].chunks(4).all(|t| t[2] <= 4),
        "level 0 is not isotropic"
    );
    assert!(
        levels[1..].iter().any(|l| l.chunks(4).any(|t| t[2] > 128)),
        "no strongly anisotropic coarse texel"
    );
    assert_eq!(lj["samplers"][0]["wrapS"], 10497, "REPEAT");
    assert_eq!(lj["samplers"][0]["minFilter"], 9987, "trilinear");
    let html = std::fs::read_to_string(web.join("index.html")).unwrap();
    assert!(
        html.contains("python3 -m http.server"),
        "no note on serving"
    );
    assert!(html.contains("https://unpkg.com/three@0.187.0/"));
    full
}

/// The same bytes whatever the thread count (a small map: the fit dominates).
#[test]
fn web_demo_files_are_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let one = demo(&dir.path().join("t1"), &["--size", "32", "--threads", "1"]);
    let two = demo(&dir.path().join("t2"), &["--size", "32", "--threads", "2"]);
    check_files(&one, 32);
    for f in ["index.html", "linear.glb", "mipfit.glb", "mipfit-aniso.glb"] {
        assert_eq!(
            std::fs::read(one.join(f)).unwrap(),
            std::fs::read(two.join(f)).unwrap(),
            "web/{f} depends on the thread count"
        );
    }
    // A size UASTC cannot encode: no page, no error.
    let odd = dir.path().join("odd");
    demo(&odd, &["--size", "10"]);
    assert!(!odd.join("web").exists());
    // --no-web writes none.
    let none = dir.path().join("none");
    demo(&none, &["--size", "8", "--no-web"]);
    assert!(!none.join("web").exists());
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The page in headless Chromium: every panel draws the floor, three has every stored level
/// of each panel's textures, the near floor (level 0 in both) looks the same with linear and
/// mipfit levels, and the far floor, where the coarse levels and the glancing highlight are,
/// is brighter and more contrasted with linear mips than with mipfit's wider fitted lobes;
/// with anisotropic lobes (three shades KHR_materials_anisotropy) the far highlight spreads
/// sideways: many more lit pixels, a brighter band.
#[test]
fn web_demo_page_shows_linear_brighter_than_mipfit_far_away() {
    let dir = tempfile::tempdir().unwrap();
    let web = demo(&dir.path().join("demo"), &["--size", "128"]);
    let levels = check_files(&web, 128);
    let Some(script) = common::browser_script("demo-check.mjs", "web demo check") else {
        return;
    };
    let shot = dir.path().join("demo.png");
    let mut cmd = Command::new("node");
    cmd.arg(&script)
        .arg(&web)
        .arg("--screenshot")
        .arg(&shot)
        .args(["--size", "1536x512"]);
    let r = run_with_timeout(
        cmd,
        "node tools/web/demo-check.mjs",
        Duration::from_secs(180),
    );
    assert_eq!(r.code, 0, "demo-check: {}{}", r.stdout, r.stderr);
    let got: Value = serde_json::from_str(r.stdout.trim()).expect("demo-check prints JSON");
    eprintln!("demo-check: {got}");
    let d = &got["demo"];
    assert_eq!(d["ready"], true, "{got}");
    assert_eq!(d["gl_error"], 0, "{got}");
    assert!(
        std::fs::metadata(&shot).is_ok_and(|m| m.len() > 0),
        "no screenshot"
    );
    let page_panels = d["panels"].as_array().unwrap();
    assert_eq!(page_panels.len(), 3, "{got}");
    for (i, panel) in page_panels.iter().enumerate() {
        let mut slots = vec!["normalMap", "roughnessMap"];
        if i == 2 {
            slots.push("anisotropyMap");
        }
        for slot in slots {
            let t = &panel["textures"][slot];
            assert_eq!(t["class"], "CompressedTexture", "{}: {slot}", panel["file"]);
            assert_eq!(t["mipmaps"], levels, "{}: {slot} mip count", panel["file"]);
            assert_eq!(t["generate_mipmaps"], false, "{}: {slot}", panel["file"]);
        }
        let anisotropy = if i == 2 { 1.0 } else { 0.0 };
        assert_eq!(num(&panel["anisotropy"]), anisotropy, "{}", panel["file"]);
    }
    let panels = got["panels"].as_array().expect("per-panel statistics");
    assert_eq!(panels.len(), 3);
    let (lin, fit, aniso) = (&panels[0], &panels[1], &panels[2]);
    // Each panel is 512x512 pixels; the floor covers everything below the horizon.
    for h in panels {
        assert!(
            num(&h["floor_pixels"]) > 0.5 * 512.0 * 512.0,
            "a panel did not draw the floor: {h}"
        );
    }
    eprintln!(
        "far band: linear mean {:.4} var {:.5} p99 {:.3} lit {}; mipfit mean {:.4} var {:.5} p99 {:.3} lit {}",
        num(&lin["far"]["mean"]),
        num(&lin["far"]["variance"]),
        num(&lin["far"]["p99"]),
        lin["far"]["lit"],
        num(&fit["far"]["mean"]),
        num(&fit["far"]["variance"]),
        num(&fit["far"]["p99"]),
        fit["far"]["lit"],
    );
    eprintln!(
        "far band: mipfit-aniso mean {:.4} var {:.5} p99 {:.3} lit {}",
        num(&aniso["far"]["mean"]),
        num(&aniso["far"]["variance"]),
        num(&aniso["far"]["p99"]),
        aniso["far"]["lit"],
    );
    eprintln!(
        "near band: linear mean {:.4}; mipfit mean {:.4}; mipfit-aniso mean {:.4}",
        num(&lin["near"]["mean"]),
        num(&fit["near"]["mean"]),
        num(&aniso["near"]["mean"])
    );
    // Bounds from the measurement of this test (three r187 in Chromium's swiftshader,
    // `--size 128`, 512x512 panels): far band, linear / mipfit: variance 0.0784 / 0.0266 (ratio
    // 2.95), 99th percentile 0.982 / 0.700, lit pixels 5996 / 3206 (1.87×); near band means
    // 0.1007 / 0.1014 (0.7 % apart). Each bound keeps about half of the measured gap (near:
    // 4× the measured difference) as margin; do not loosen them to make a change pass.
    let (lf, ff) = (&lin["far"], &fit["far"]);
    assert!(
        num(&lf["variance"]) > 2.0 * num(&ff["variance"]),
        "far band: linear should be more contrasted (a narrow bright streak): {lf} vs {ff}"
    );
    assert!(
        num(&lf["p99"]) > num(&ff["p99"]) + 0.15,
        "far band: linear's highlight should be brighter: {lf} vs {ff}"
    );
    assert!(
        num(&lf["lit"]) > 1.3 * num(&ff["lit"]),
        "far band: linear should have more bright pixels: {lf} vs {ff}"
    );
    let (ln, fnear) = (num(&lin["near"]["mean"]), num(&fit["near"]["mean"]));
    assert!(
        (ln - fnear).abs() <= 0.03 * ln.max(fnear),
        "near band (level 0 in both halves) should match: {ln} vs {fnear}"
    );
    // mipfit-aniso / mipfit, far band (same measurement): lit pixels 22791 / 3206 (7.1×),
    // mean 0.541 / 0.169 (3.2×). The bounds keep about half of each gap.
    let af = &aniso["far"];
    assert!(
        num(&af["lit"]) > 4.0 * num(&ff["lit"]),
        "far band: the anisotropic lobes should spread the highlight sideways: {af} vs {ff}"
    );
    assert!(
        num(&af["mean"]) > 2.0 * num(&ff["mean"]),
        "far band: the anisotropic lobes' highlight should be brighter on the whole: {af} vs {ff}"
    );
}
