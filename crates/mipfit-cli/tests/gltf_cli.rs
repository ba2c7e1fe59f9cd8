//! `mipfit gltf`: converting the sample models' normal-mapped materials to fitted UASTC KTX2
//! (`KHR_texture_basisu`), the JSON left as it was elsewhere, the refusals, and the Khronos
//! validator on the outputs (tools/web).

mod common;

use common::{fails, ok, run_with_timeout};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn data(model: &str) -> PathBuf {
    mipfit_cli::quality::data_dir().join(format!("gltf-sample-models/{model}/glTF/{model}.gltf"))
}

/// The sample model, or `None` with a SKIP line when the shared data is absent.
fn model(name: &str) -> Option<PathBuf> {
    let p = data(name);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("SKIP: {} not found (shared data absent)", p.display());
        None
    }
}

/// The JSON and BIN chunk of a GLB, or the JSON of a .gltf.
fn read_out(path: &Path) -> (Value, Option<Vec<u8>>) {
    let bytes = std::fs::read(path).unwrap();
    if path.extension().is_some_and(|e| e == "glb") {
        let glb = gltf::binary::Glb::from_slice(&bytes).expect("a valid GLB");
        (
            serde_json::from_slice(&glb.json).unwrap(),
            glb.bin.map(|b| b.into_owned()),
        )
    } else {
        (serde_json::from_slice(&bytes).unwrap(), None)
    }
}

/// The bytes of image `i` of an output.
fn image_bytes(out: &Path, json: &Value, bin: &Option<Vec<u8>>, i: usize) -> Vec<u8> {
    let img = &json["images"][i];
    if let Some(uri) = img["uri"].as_str() {
        return std::fs::read(out.parent().unwrap().join(uri)).unwrap();
    }
    let v = &json["bufferViews"][img["bufferView"].as_u64().unwrap() as usize];
    let off = v["byteOffset"].as_u64().unwrap_or(0) as usize;
    let len = v["byteLength"].as_u64().unwrap() as usize;
    bin.as_ref().unwrap()[off..off + len].to_vec()
}

/// KTX2 level count and level-0 size.
fn ktx2_levels(bytes: &[u8]) -> (u32, u32, u32) {
    assert_eq!(&bytes[..7], b"\xABKTX 20", "a KTX2 file");
    let r = ktx2::Reader::new(bytes).expect("ktx2 parses");
    let h = r.header();
    (h.level_count, h.pixel_width, h.pixel_height)
}

fn full_chain(w: u32, h: u32) -> u32 {
    32 - w.max(h).leading_zeros()
}

/// Checks a converted material: basisu textures with full chains (and a fallback unless
/// `no_fallback`), roughnessFactor 1.
fn check_material(out: &Path, json: &Value, bin: &Option<Vec<u8>>, m: usize, no_fallback: bool) {
    let mat = &json["materials"][m];
    let pbr = &mat["pbrMetallicRoughness"];
    if let Some(f) = pbr.get("roughnessFactor") {
        assert_eq!(f.as_f64(), Some(1.0));
    }
    if let Some(s) = mat["normalTexture"].get("scale") {
        assert_eq!(s.as_f64(), Some(1.0));
    }
    for info in [&mat["normalTexture"], &pbr["metallicRoughnessTexture"]] {
        let t = &json["textures"][info["index"].as_u64().unwrap() as usize];
        let src = t["extensions"]["KHR_texture_basisu"]["source"]
            .as_u64()
            .expect("KHR_texture_basisu source") as usize;
        assert_eq!(json["images"][src]["mimeType"], "image/ktx2");
        let (levels, w, h) = ktx2_levels(&image_bytes(out, json, bin, src));
        assert_eq!(levels, full_chain(w, h), "a full chain of {w}x{h}");
        if no_fallback {
            assert!(t.get("source").is_none());
        } else {
            let fb = t["source"].as_u64().expect("fallback source") as usize;
            let b = image_bytes(out, json, bin, fb);
            assert!(b.starts_with(b"\x89PNG") || b.starts_with(&[0xFF, 0xD8]));
        }
    }
    assert!(json["extensionsUsed"]
        .as_array()
        .unwrap()
        .iter()
        .any(|e| e == "KHR_texture_basisu"));
    let required = json
        .get("extensionsRequired")
        .and_then(|r| r.as_array())
        .is_some_and(|r| r.iter().any(|e| e == "KHR_texture_basisu"));
    assert_eq!(required, no_fallback);
}

/// `node tools/web/validate.mjs FILE`: 0 errors; SKIP when node_modules is absent unless
/// MIPFIT_REQUIRE_VALIDATORS=1.
fn validate(out: &Path) {
    let web = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/web");
    let required = std::env::var("MIPFIT_REQUIRE_VALIDATORS").is_ok_and(|v| v == "1");
    if !web.join("node_modules/gltf-validator").exists() {
        assert!(
            !required,
            "tools/web/node_modules is absent (MIPFIT_REQUIRE_VALIDATORS=1)"
        );
        eprintln!(
            "SKIP: glTF validator: run (cd tools/web && npm ci) to check {}",
            out.display()
        );
        return;
    }
    let mut cmd = Command::new("node");
    cmd.arg(web.join("validate.mjs")).arg(out);
    let r = run_with_timeout(cmd, "node tools/web/validate.mjs", Duration::from_secs(120));
    eprintln!("{}", r.stdout);
    assert_eq!(r.code, 0, "validator: {}{}", r.stdout, r.stderr);
    assert!(r.stdout.contains(": 0 errors"), "{}", r.stdout);
}

fn convert(input: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "gltf".to_string(),
        input.display().to_string(),
        "-o".into(),
        out.display().to_string(),
        "--json".into(),
        "--quiet".into(),
        "--max-size".into(),
        "32".into(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let r = ok(&args);
    assert_eq!(r.stderr, "", "--quiet: nothing on stderr");
    serde_json::from_str(&r.stdout).expect("JSON summary")
}

#[test]
fn two_sided_plane_glb_and_gltf() {
    let Some(input) = model("TwoSidedPlane") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let original: Value = serde_json::from_slice(&std::fs::read(&input).unwrap()).unwrap();
    for name in ["out.glb", "out.gltf"] {
        let out = dir.path().join(name);
        let s = convert(&input, &out, &[]);
        assert_eq!(s["materials_handled"], 1);
        assert_eq!(s["textures_fitted"], 1);
        let (json, bin) = read_out(&out);
        check_material(&out, &json, &bin, 0, false);
        // Meshes, nodes, samplers as they were.
        for key in ["meshes", "nodes", "scenes", "samplers", "accessors"] {
            assert_eq!(json[key], original[key], "{key}");
        }
        // Base colour untouched.
        assert_eq!(
            json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"],
            original["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]
        );
        gltf::Gltf::from_slice(&std::fs::read(&out).unwrap()).expect("gltf crate parses it");
        validate(&out);
    }
    // Existing output without --force, then with.
    let out = dir.path().join("out.glb");
    fails(
        &[
            "gltf",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--max-size",
            "32",
        ],
        3,
        "out.glb",
    );
    convert(&input, &out, &["--force", "--no-fallback"]);
    let (json, bin) = read_out(&out);
    check_material(&out, &json, &bin, 0, true);
    validate(&out);
}

#[test]
fn normal_tangent_test_keeps_occlusion_and_metallic() {
    let Some(input) = model("NormalTangentTest") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ntt.glb");
    let s = convert(&input, &out, &[]);
    assert_eq!(s["materials_handled"], 1);
    let (json, bin) = read_out(&out);
    check_material(&out, &json, &bin, 0, false);
    // The occlusion texture is the metallic-roughness one: it points at the KTX2 too, whose
    // R is the original occlusion.
    let mat = &json["materials"][0];
    assert_eq!(
        mat["occlusionTexture"]["index"],
        mat["pbrMetallicRoughness"]["metallicRoughnessTexture"]["index"]
    );
    validate(&out);
}

#[test]
fn lantern_converts_with_max_size() {
    let Some(input) = model("Lantern") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lantern.gltf");
    let s = convert(&input, &out, &[]);
    assert_eq!(s["materials_handled"], 1);
    let (json, bin) = read_out(&out);
    check_material(&out, &json, &bin, 0, false);
}

/// A small model written here: two materials sharing a normal map and roughness, one without
/// a normal map, an unknown extension and field; images as files.
fn write_model(dir: &Path, normal_uri: &str) -> PathBuf {
    let img = image::RgbImage::from_fn(16, 16, |x, y| {
        image::Rgb([128 + (x as u8 * 7) % 60, 128 + (y as u8 * 5) % 60, 230])
    });
    img.save(dir.join("n.png")).unwrap();
    let mr = image::RgbImage::from_fn(8, 8, |x, y| image::Rgb([200, 40 + (x * y) as u8, 10]));
    mr.save(dir.join("mr.png")).unwrap();
    let json = serde_json::json!({
        "asset": { "version": "2.0", "extras": { "keep": [1, 2, 3] } },
        "extensionsUsed": ["EXT_unknown", "KHR_texture_transform"],
        "x_custom": { "a": 1 },
        "images": [ { "uri": normal_uri }, { "uri": "mr.png" } ],
        "samplers": [ { "wrapS": 33071 } ],
        "textures": [ { "source": 0, "sampler": 0 }, { "source": 1 } ],
        "materials": [
            { "name": "a", "normalTexture": { "index": 0, "texCoord": 0, "scale": 0.5,
                "extensions": { "KHR_texture_transform": { "scale": [2, 2] } } },
              "pbrMetallicRoughness": { "roughnessFactor": 0.5, "metallicRoughnessTexture": { "index": 1 } } },
            { "name": "b", "normalTexture": { "index": 0, "scale": 0.5 },
              "pbrMetallicRoughness": { "roughnessFactor": 0.5, "metallicRoughnessTexture": { "index": 1 } } },
            { "name": "plain", "pbrMetallicRoughness": { "baseColorFactor": [1, 0, 0, 1] },
              "extensions": { "EXT_unknown": { "z": true } } },
            { "name": "c", "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }
        ]
    });
    let p = dir.join("m.gltf");
    std::fs::write(&p, serde_json::to_vec_pretty(&json).unwrap()).unwrap();
    p
}

#[test]
fn shared_normal_map_is_fitted_once_and_the_rest_is_kept() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_model(dir.path(), "n.png");
    let original: Value = serde_json::from_slice(&std::fs::read(&input).unwrap()).unwrap();
    let out = dir.path().join("o").join("m.glb");
    std::fs::create_dir(dir.path().join("o")).unwrap();
    let s = convert(&input, &out, &[]);
    assert_eq!(s["materials_handled"], 2);
    assert_eq!(s["textures_fitted"], 1, "{s}");
    let (json, bin) = read_out(&out);
    for m in 0..2 {
        check_material(&out, &json, &bin, m, false);
    }
    assert_eq!(json["materials"][2], original["materials"][2]);
    // Texture 0 is also material c's base colour: it stays, a and b got a copy.
    assert_eq!(json["materials"][3], original["materials"][3]);
    assert_eq!(json["textures"][0], original["textures"][0]);
    assert_ne!(json["materials"][0]["normalTexture"]["index"], 0);
    assert_eq!(json["asset"], original["asset"]);
    assert_eq!(json["x_custom"], original["x_custom"]);
    assert_eq!(json["samplers"], original["samplers"]);
    let n = &json["materials"][0]["normalTexture"];
    assert_eq!(n["texCoord"], 0);
    assert_eq!(
        n["extensions"]["KHR_texture_transform"]["scale"],
        serde_json::json!([2, 2])
    );
    assert_eq!(
        json["textures"][n["index"].as_u64().unwrap() as usize]["sampler"],
        0
    );
    // The roughness (8x8) was resized to the normal map's 16x16.
    let t = &json["textures"][json["materials"][0]["pbrMetallicRoughness"]
        ["metallicRoughnessTexture"]["index"]
        .as_u64()
        .unwrap() as usize];
    let src = t["extensions"]["KHR_texture_basisu"]["source"]
        .as_u64()
        .unwrap() as usize;
    let (levels, w, h) = ktx2_levels(&image_bytes(&out, &json, &bin, src));
    assert_eq!((levels, w, h), (5, 16, 16));
    validate(&out);
}

#[test]
fn missing_image_is_one_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_model(dir.path(), "n.png");
    std::fs::remove_file(dir.path().join("mr.png")).unwrap();
    let out = dir.path().join("o.gltf");
    fails(
        &["gltf", input.to_str().unwrap(), "-o", out.to_str().unwrap()],
        2,
        "mr.png",
    );
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with('o'))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn network_and_outside_uris_are_refused() {
    for (uri, needle) in [
        ("http://example.com/n.png", "http://example.com/n.png"),
        ("../x.png", "../x.png"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let input = write_model(dir.path(), uri);
        let out = dir.path().join("o.glb");
        fails(
            &["gltf", input.to_str().unwrap(), "-o", out.to_str().unwrap()],
            3,
            needle,
        );
        assert!(!out.exists());
    }
}

#[test]
fn output_may_not_be_the_input() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_model(dir.path(), "n.png");
    fails(
        &[
            "gltf",
            input.to_str().unwrap(),
            "-o",
            input.to_str().unwrap(),
            "--force",
        ],
        3,
        "m.gltf",
    );
}

/// The KTX2 image of a material's texture info, decoded (RGBA8 per level).
fn decoded(out: &Path, json: &Value, bin: &Option<Vec<u8>>, info: &Value) -> Vec<Vec<u8>> {
    let t = &json["textures"][info["index"].as_u64().unwrap() as usize];
    let src = t["extensions"]["KHR_texture_basisu"]["source"]
        .as_u64()
        .unwrap() as usize;
    let (_, _, levels) =
        mipfit_export::uastc::decode_rgba8(&image_bytes(out, json, bin, src)).expect("UASTC");
    levels
}

#[test]
fn occlusion_metallic_kept_factor_and_scale_folded() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_model(dir.path(), "n.png");
    let out = dir.path().join("f.glb");
    convert(&input, &out, &[]);
    let (json, bin) = read_out(&out);
    let mat = &json["materials"][0];
    let mr = decoded(
        &out,
        &json,
        &bin,
        &mat["pbrMetallicRoughness"]["metallicRoughnessTexture"],
    );
    assert_eq!(mr.len(), 5);
    // R (200) and B (10) of the original, G = 0.5 × the original G (40..89) at level 0.
    for px in mr[0].chunks(4) {
        assert!((px[0] as i32 - 200).abs() <= 8, "R {}", px[0]);
        assert!((px[2] as i32 - 10).abs() <= 8, "B {}", px[2]);
        assert!((15..=52).contains(&px[1]), "G {}", px[1]);
    }
    // The scale (0.5) is in the normals: level 0's mean |x| is about half the original's.
    let n = decoded(&out, &json, &bin, &mat["normalTexture"]);
    let orig = image::open(dir.path().join("n.png")).unwrap().to_rgb8();
    let mean_x = |v: &mut dyn Iterator<Item = u8>| {
        let (s, c) = v.fold((0.0, 0), |(s, c), x| {
            (s + (x as f64 / 127.5 - 1.0).abs(), c + 1)
        });
        s / c as f64
    };
    let fitted = mean_x(&mut n[0].chunks(4).map(|p| p[0]));
    let original = mean_x(&mut orig.pixels().map(|p| p[0]));
    assert!(
        fitted < 0.7 * original && fitted > 0.3 * original,
        "mean |x|: fitted {fitted}, original {original}"
    );
    // The fallbacks mean what the KTX2 files mean: our level 0 as PNG (scale and factor folded).
    let t = &json["textures"][mat["normalTexture"]["index"].as_u64().unwrap() as usize];
    assert_ne!(t["source"], 0);
}

/// The largest difference of one channel between two RGBA8 images.
fn max_diff(a: &[u8], b: &[u8]) -> u8 {
    assert_eq!(a.len(), b.len(), "sizes differ");
    a.iter()
        .zip(b)
        .map(|(x, y)| x.abs_diff(*y))
        .max()
        .unwrap_or(0)
}

/// three.js's transcoded texels (Basis transcoder, RGBA32) and the GPU's copy of a level
/// against libktx's decode of the same KTX2 level. Both decode the same UASTC blocks, whose
/// RGBA decode is exact by the UASTC spec, so the expected difference is 0; 1 is a margin
/// for rounding in another transcoder build. Measured (three r187, swiftshader): 0 on all 44
/// compared levels (both models, cpu and gpu). If it ever shows more than 1, find out why; do
/// not raise this.
const THREE_TOLERANCE: u8 = 1;

/// A real client: three.js (GLTFLoader + KTX2Loader) in headless Chromium loads `mipfit gltf`
/// outputs (TwoSidedPlane and the varied 16x16 model written here); every KTX2 texture
/// arrives as a CompressedTexture with all of our levels, each level (all are at most 32x32:
/// TwoSidedPlane's coarse levels alone are nearly uniform, so the finer ones are compared too)
/// is transcoded and uploaded as we stored it, and a frame renders.
#[test]
fn three_js_loads_every_level_as_stored() {
    let Some(script) = common::browser_script("three-check.mjs", "three.js check") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut inputs = vec![write_model(dir.path(), "n.png")];
    inputs.extend(model("TwoSidedPlane"));
    let mut worst = 0u8;
    let mut compared = 0;
    for (k, input) in inputs.iter().enumerate() {
        let out = dir.path().join(format!("three{k}.glb"));
        convert(input, &out, &[]);
        let (json, bin) = read_out(&out);
        let mut cmd = Command::new("node");
        cmd.arg(&script).arg(&out).args(["--max-report", "32"]);
        let r = run_with_timeout(
            cmd,
            "node tools/web/three-check.mjs",
            Duration::from_secs(120),
        );
        assert_eq!(r.code, 0, "three-check: {}{}", r.stdout, r.stderr);
        let got: Value = serde_json::from_str(r.stdout.trim()).expect("three-check prints JSON");
        assert_eq!(got["webgl2"], true, "{}", got["gl_renderer"]);
        assert_eq!(got["gl_error"], 0);
        assert_eq!(got["render"]["gl_error"], 0);
        assert!(
            got["render"]["lit"].as_u64().unwrap() > 0,
            "blank frame: {}",
            got["render"]
        );
        let mat = &json["materials"][0];
        for (info, slot) in [
            (&mat["normalTexture"], "normalMap"),
            (
                &mat["pbrMetallicRoughness"]["metallicRoughnessTexture"],
                "roughnessMap",
            ),
        ] {
            let t = &json["textures"][info["index"].as_u64().unwrap() as usize];
            let src = t["extensions"]["KHR_texture_basisu"]["source"]
                .as_u64()
                .unwrap() as usize;
            let (count, w, h) = ktx2_levels(&image_bytes(&out, &json, &bin, src));
            let ours = decoded(&out, &json, &bin, info);
            let tex = got["textures"]
                .as_array()
                .unwrap()
                .iter()
                .find(|e| e["material"] == 0 && e["slot"] == slot)
                .unwrap_or_else(|| panic!("three has no {slot}: {got}"));
            assert_eq!(tex["class"], "CompressedTexture", "{slot}");
            assert_eq!(tex["mipmaps"], count, "{slot}: mip count");
            assert_eq!(
                (tex["width"].as_u64(), tex["height"].as_u64()),
                (Some(w as u64), Some(h as u64))
            );
            assert_eq!(tex["format_name"], "RGBAFormat", "{slot}: RGBA32 asked for");
            assert_eq!(tex["generate_mipmaps"], false, "{slot}");
            let levels = tex["levels"].as_array().unwrap();
            assert_eq!(levels.len() as u32, count, "{slot}: every level reported");
            for l in levels {
                let i = l["level"].as_u64().unwrap() as usize;
                let (lw, lh) = ((w >> i).max(1) as u64, (h >> i).max(1) as u64);
                assert_eq!(
                    (l["width"].as_u64(), l["height"].as_u64()),
                    (Some(lw), Some(lh))
                );
                for side in ["cpu", "gpu"] {
                    let px: Vec<u8> = l[side]
                        .as_array()
                        .unwrap_or_else(|| panic!("{slot} level {i}: no {side} texels"))
                        .iter()
                        .map(|v| v.as_u64().unwrap() as u8)
                        .collect();
                    let d = max_diff(&px, &ours[i]);
                    eprintln!(
                        "three {} {slot} level {i} ({lw}x{lh}) {side}: max difference {d}",
                        input.display()
                    );
                    assert!(
                        d <= THREE_TOLERANCE,
                        "{slot} level {i} {side}: differs by {d} from the KTX2 level"
                    );
                    worst = worst.max(d);
                    compared += 1;
                }
            }
        }
    }
    eprintln!("three.js: {compared} levels compared, max difference {worst}");
}

/// `--lobe aniso`: each fitted material gets KHR_materials_anisotropy with an
/// `anisotropyTexture` (UASTC, all levels, the normal map's texCoord and transform); the output
/// validates; three.js reads the extension (factors 1 and 0) and uploads every level of the
/// texture as stored; level 0 is isotropic (strength 0) and coarser levels are not.
#[test]
fn anisotropic_lobes_are_written_as_khr_materials_anisotropy() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_model(dir.path(), "n.png");
    let out = dir.path().join("aniso.glb");
    let summary = convert(&input, &out, &["--lobe", "aniso"]);
    assert_eq!(summary["fits"][0]["lobe"], "aniso");
    let (json, bin) = read_out(&out);
    let used = json["extensionsUsed"].as_array().unwrap();
    assert!(
        used.iter().any(|e| e == "KHR_materials_anisotropy"),
        "{used:?}"
    );
    let mut infos = Vec::new();
    for m in [0, 1] {
        let mat = &json["materials"][m];
        let ext = &mat["extensions"]["KHR_materials_anisotropy"];
        assert_eq!(ext["anisotropyStrength"], 1.0);
        assert_eq!(ext["anisotropyRotation"], 0.0);
        let info = &ext["anisotropyTexture"];
        assert_eq!(info["texCoord"], mat["normalTexture"]["texCoord"]);
        assert_eq!(
            info["extensions"]["KHR_texture_transform"],
            mat["normalTexture"]["extensions"]["KHR_texture_transform"]
        );
        infos.push(info.clone());
    }
    // The two materials share one fit, so one texture.
    assert_eq!(infos[0]["index"], infos[1]["index"]);
    assert!(json["materials"][2]
        .get("extensions")
        .unwrap()
        .get("KHR_materials_anisotropy")
        .is_none());
    let levels = decoded(&out, &json, &bin, &infos[0]);
    assert_eq!(levels.len(), 5, "16x16: every level");
    let strength = |l: &[u8]| l.chunks(4).map(|t| t[2]).max().unwrap();
    assert!(
        strength(&levels[0]) <= 4,
        "level 0 is isotropic: B up to {}",
        strength(&levels[0])
    );
    assert!(
        levels[1..].iter().any(|l| strength(l) > 20),
        "some coarse texel is anisotropic"
    );
    validate(&out);

    let Some(script) = common::browser_script("three-check.mjs", "three.js check") else {
        return;
    };
    let mut cmd = Command::new("node");
    cmd.arg(&script).arg(&out).args(["--max-report", "16"]);
    let r = run_with_timeout(
        cmd,
        "node tools/web/three-check.mjs",
        Duration::from_secs(120),
    );
    assert_eq!(r.code, 0, "three-check: {}{}", r.stdout, r.stderr);
    let got: Value = serde_json::from_str(r.stdout.trim()).expect("three-check prints JSON");
    assert_eq!(got["materials"][0]["type"], "MeshPhysicalMaterial");
    assert_eq!(got["materials"][0]["anisotropy"], 1.0);
    assert_eq!(got["materials"][0]["anisotropy_rotation"], 0.0);
    let tex = got["textures"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["material"] == 0 && e["slot"] == "anisotropyMap")
        .unwrap_or_else(|| panic!("three has no anisotropyMap: {got}"));
    assert_eq!(tex["class"], "CompressedTexture");
    assert_eq!(tex["mipmaps"], levels.len());
    let reported = tex["levels"].as_array().unwrap();
    assert_eq!(reported.len(), levels.len());
    for l in reported {
        let i = l["level"].as_u64().unwrap() as usize;
        let px: Vec<u8> = l["cpu"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as u8)
            .collect();
        let d = max_diff(&px, &levels[i]);
        assert!(
            d <= THREE_TOLERANCE,
            "anisotropyMap level {i}: differs by {d}"
        );
    }
}

/// A material that already carries anisotropy is refused under `--lobe aniso` (its own
/// anisotropy is not an input of the fit), with one line and no output.
#[test]
fn lobe_aniso_refuses_a_material_with_its_own_anisotropy() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_model(dir.path(), "n.png");
    let mut json: Value = serde_json::from_slice(&std::fs::read(&input).unwrap()).unwrap();
    json["materials"][1]["extensions"] =
        serde_json::json!({ "KHR_materials_anisotropy": { "anisotropyStrength": 0.5 } });
    std::fs::write(&input, serde_json::to_vec(&json).unwrap()).unwrap();
    let out = dir.path().join("o.glb");
    fails(
        &[
            "gltf",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--lobe",
            "aniso",
        ],
        3,
        "material 1 already has KHR_materials_anisotropy",
    );
    assert!(!out.exists());
}
