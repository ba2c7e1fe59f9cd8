//! The batch cache's contract: a key changes with every byte and option that changes a chain,
//! and `ALGORITHM_VERSION` names the fitter's outputs.
use mipfit_core::aniso::LobeShape;
use mipfit_core::procedural::{lobe_map, standard_patterns};
use mipfit_core::{Brdf, FitOptions};
use mipfit_jobs::batch::{cache_key, resolve_job, ALGORITHM_VERSION};
use sha2::{Digest, Sha256};

fn hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The SHA-256 of a small GGX chain and a small Blinn-Phong chain, as fitted today. When a change
/// to the fitter moves these bytes, cached entries made before it are stale: bump
/// `ALGORITHM_VERSION` and record the new hashes here (both together, in one commit).
#[test]
fn algorithm_version_pins_a_fit() {
    let dir = tempfile::tempdir().unwrap();
    let mut hashes = Vec::new();
    for (brdf, lobe) in [
        (Brdf::Ggx, LobeShape::Aniso),
        (Brdf::BlinnPhong, LobeShape::Iso),
    ] {
        let pattern = &standard_patterns()[0];
        let level0 = lobe_map(pattern, 32, 24, 128.0, 1.0);
        let opts = FitOptions {
            brdf,
            ..FitOptions::default()
        };
        let (chain, _, _) = mipfit_jobs::fit::fit_level0(level0, &opts, lobe, &|_| {});
        let path = dir.path().join(format!("{}.ktx2", hashes.len()));
        let files = mipfit_io::write_chain(&path, &chain, false).unwrap();
        let mut all = Vec::new();
        for f in files {
            all.extend(std::fs::read(f).unwrap());
        }
        hashes.push(hex(&all));
    }
    // fit-2: the Blinn-Phong pair integrals' exp/ln in lanes (chains of real maps move in their
    // last bits; these two small fits happen not to).
    // fit-3: the polish's line search stops at the objective's resolution and starts from the
    // travel phase's inverse Hessian; Blinn-Phong's ∫T² takes each component's square in
    // closed form.
    // fit-4: under the default objective the baselines' sharpnesses are walked outwards from
    // the travelled answer instead of all scored (chains of real maps move for a few texels in
    // 10⁴; these two small fits happen not to).
    let pinned = (
        "mipfit-fit-4",
        [
            "8cae0103ed975fd65756c480ca3bba7270eeb034b4bbce87ff6bec7d4e142163",
            "c02b3c3c183f61882b2706edff48a46e4743facbe0332e0098c505569f05f0c9",
        ],
    );
    assert_eq!(
        (ALGORITHM_VERSION, [hashes[0].as_str(), hashes[1].as_str()]),
        pinned,
        "the fitter's output changed: bump ALGORITHM_VERSION (crates/mipfit-jobs/src/batch.rs) \
         and record the new hashes"
    );
}

#[test]
fn the_key_follows_bytes_and_options_not_the_normal_maps_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("n.png"), b"some bytes").unwrap();
    std::fs::write(d.join("copy.png"), b"some bytes").unwrap();
    std::fs::write(d.join("other.png"), b"some bytez").unwrap();
    let job = |json: &str| {
        let v: serde_json::Value = serde_json::from_str(json).unwrap();
        match resolve_job(v.as_object().unwrap(), d).unwrap().work {
            mipfit_jobs::batch::Work::Fit(f) => f,
            w => panic!("a fit job was expected, got {w:?}"),
        }
    };
    let k = |json: &str| cache_key(&job(json)).unwrap();
    let base = k(r#"{"normal": "n.png", "brdf": "ggx", "roughness": 0.4}"#);
    assert_eq!(base.len(), 64);
    assert_eq!(
        base,
        k(r#"{"normal": "copy.png", "brdf": "ggx", "roughness": 0.4}"#)
    );
    assert_eq!(
        base,
        k(r#"{"normal": "n.png", "brdf": "ggx", "roughness": 0.4, "name": "x"}"#)
    );
    for other in [
        r#"{"normal": "other.png", "brdf": "ggx", "roughness": 0.4}"#,
        r#"{"normal": "n.png", "brdf": "ggx", "roughness": 0.41}"#,
        r#"{"normal": "n.png", "brdf": "ggx", "roughness": 0.4, "lobe": "aniso"}"#,
        r#"{"normal": "n.png", "brdf": "ggx", "roughness": 0.4, "objective": "texel"}"#,
        r#"{"normal": "n.png", "brdf": "ggx", "roughness": 0.4, "normal_y": "down"}"#,
        r#"{"normal": "n.png", "brdf": "ggx", "roughness": 0.4, "error": "eq3"}"#,
        r#"{"normal": "n.png", "roughness": 0.4}"#,
    ] {
        assert_ne!(base, k(other), "{other}");
    }
    // A sharpness map's bytes count too.
    std::fs::write(d.join("r.png"), b"rough").unwrap();
    let a = k(r#"{"normal": "n.png", "brdf": "ggx", "roughness_map": "r.png"}"#);
    std::fs::write(d.join("r.png"), b"rougher").unwrap();
    assert_ne!(
        a,
        k(r#"{"normal": "n.png", "brdf": "ggx", "roughness_map": "r.png"}"#)
    );
}

#[test]
fn a_toml_manifest_is_the_same_jobs_as_its_json() {
    use mipfit_jobs::batch::parse_manifest;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("jobs.json"),
        r#"{"defaults": {"brdf": "ggx", "roughness": 0.4},
            "jobs": [{"normal": "rock_n.png", "name": "rock"},
                     {"normal": "metal_n.png", "lobe": "aniso", "roughness": 0.2}]}"#,
    )
    .unwrap();
    std::fs::write(
        d.join("jobs.toml"),
        r#"
[defaults]
brdf = "ggx"
roughness = 0.4

[[jobs]]
normal = "rock_n.png"
name = "rock"

[[jobs]]
normal = "metal_n.png"
lobe = "aniso"
roughness = 0.2
"#,
    )
    .unwrap();
    let json = parse_manifest(&d.join("jobs.json")).unwrap();
    let toml = parse_manifest(&d.join("jobs.toml")).unwrap();
    assert_eq!(json.len(), 2);
    assert!(json.iter().all(Result::is_ok), "{json:?}");
    assert_eq!(json, toml);
    std::fs::write(d.join("bad.toml"), "[[jobs]\nnormal = 1").unwrap();
    let e = parse_manifest(&d.join("bad.toml")).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml") && e.contains("not a TOML manifest"),
        "{e}"
    );
}
