//! `mipfit demo`'s web page, `OUT/web/`: the demo's stripes as a GGX floor receding to the
//! horizon, drawn three times side by side by three.js with one camera — left with the linear
//! MIP levels engines make by default, in the middle with mipfit's fitted levels, right with
//! mipfit's levels and anisotropic lobes (`KHR_materials_anisotropy`, which three.js shades) —
//! so that what a viewer sees differ by is the levels.
//!
//! The panels are the same glTF floor (`linear.glb`, `mipfit.glb`, `mipfit-aniso.glb`): a large quad, its UVs
//! tiled ([`TILES`] per [`FLOOR_HALF`]·2 world units) with a `REPEAT` sampler, the same
//! normal-map and metallic-roughness textures encoded the same way (UASTC KTX2 through
//! `mipfit_export::uastc`, every level stored, under `KHR_texture_basisu`, as `mipfit gltf`
//! writes them). Only the chain differs: the GGX fit (`FitOptions { brdf: Ggx }`) in the
//! middle, the GGX `linear` baseline (box-filtered normals and perceptual roughness) on the
//! left, and on the right the fit with its anisotropic lobes, whose floor adds the anisotropy
//! texture (UASTC KTX2, every level) under `KHR_materials_anisotropy`, as `mipfit gltf --lobe
//! aniso` writes it. A
//! low directional light ahead of the camera puts a glancing highlight on the far floor, where
//! the coarse levels are read: linear levels keep the level-0 roughness on nearly flat normals
//! there (a sharp, bright, "wet" streak), the fitted levels widen the lobe by the normals'
//! spread, and the anisotropic lobes widen it across the stripes only, where the normals
//! spread, which spreads the highlight sideways as the supersampled reference of the demo's
//! CPU floor does.
//!
//! `index.html` ([`PAGE`], `demo_web.html`) loads three.js 0.187.0 from unpkg through an
//! importmap (browsers do not load modules from `file://`: the page says to serve the folder
//! over http). `tools/web/demo-check.mjs` opens it in headless Chromium, serving those URLs
//! from `tools/web/node_modules/three`, and measures its screenshot
//! (`crates/mipfit-cli/tests/web_demo.rs`).
//!
//! Limitations: UASTC needs level 0 a multiple of 4, so other `--size`s write no page (a
//! note says so); three.js samples with anisotropy 1 (its default), as the page states.

use crate::exit::Fail;
use crate::progress::note;
use crate::Context;
use mipfit_core::{build_chain, Brdf, FitOptions, Method, ParamChain};
use mipfit_export::{EngineLevel, ExportOptions, Role};
use mipfit_jobs::gltf::{
    add_extension_name, anisotropy_extension, glb_container, pad4, push, ANISOTROPY, BASISU,
};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The page's template; `{{IMPORTMAP}}` and `{{CONFIG}}` are replaced by JSON.
const PAGE: &str = include_str!("demo_web.html");

/// The three.js release the page imports (`tools/web/package.json` pins the same one, which
/// the check serves in its place).
pub const THREE_VERSION: &str = "0.187.0";

/// Half the floor's side, world units (the floor is `[-H, H]²` in the XZ plane, +Y up).
const FLOOR_HALF: f32 = 60.0;

/// Texture repeats across the floor's side: one repeat per world unit.
const TILES: f32 = 2.0 * FLOOR_HALF;

/// The panels, left to right: file name, what the page calls it.
pub const PANELS: [(&str, &str); 3] = [
    ("linear.glb", "linear mips (engine default)"),
    ("mipfit.glb", "mipfit fitted levels"),
    (
        "mipfit-aniso.glb",
        "mipfit + anisotropic lobes (KHR_materials_anisotropy)",
    ),
];

/// Writes `out/web/`: `linear.glb`, `mipfit.glb`, `mipfit-aniso.glb` (the floor with each
/// chain) and `index.html`. `fitted` is the demo's GGX chain and `aniso` the same with its
/// anisotropic lobes; the GGX linear baseline is built from its level 0, and all are encoded
/// alike. Returns the files written, or none when the chain's size is not a multiple of 4.
///
/// # Errors
/// I/O errors writing the files; UASTC encoding failures (internal).
pub fn write(
    out: &Path,
    fitted: &ParamChain,
    aniso: &ParamChain,
    ctx: &Context,
) -> Result<Vec<PathBuf>, Fail> {
    let quiet = ctx.quiet;
    let size = fitted.levels[0].width;
    if !size.is_multiple_of(4) {
        note(
            quiet,
            &format!("demo: no web page: UASTC textures need a size that is a multiple of 4 (--size {size})"),
        );
        return Ok(Vec::new());
    }
    let linear = build_chain(
        &fitted.levels[0],
        &FitOptions {
            brdf: Brdf::Ggx,
            method: Method::Linear,
            ..FitOptions::default()
        },
        &|_| {},
    )
    .0;
    let dir = out.join("web");
    std::fs::create_dir_all(&dir)
        .map_err(|e| Fail::Io(format!("{}: cannot create directory: {e}", dir.display())))?;
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for ((name, label), chain) in PANELS.iter().zip([&linear, fitted, aniso]) {
        files.push((dir.join(name), floor_glb(chain, label)?));
    }
    files.push((dir.join("index.html"), page(size, linear.levels.len())?));
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    mipfit_io::write_files_atomic(&refs, true)?;
    note(
        quiet,
        &format!(
            "demo: wrote {} (three.js, linear mips beside mipfit's, isotropic and anisotropic; serve it: python3 -m http.server -d {})",
            dir.join("index.html").display(),
            dir.display()
        ),
    );
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// A floor's UASTC KTX2 files.
struct FloorTextures {
    normal: Vec<u8>,
    orm: Vec<u8>,
    /// `None` for an isotropic chain.
    aniso: Option<Vec<u8>>,
}

/// The normal and metallic-roughness UASTC KTX2 files of `chain` (every level; occlusion 1,
/// metallic 0), and its anisotropy's where it has one, as `mipfit gltf` encodes them.
fn textures(chain: &ParamChain) -> Result<FloorTextures, Fail> {
    let levels = EngineLevel::from_chain(chain);
    let orm: Vec<Vec<[u8; 2]>> = levels
        .iter()
        .map(|l| vec![[255, 0]; l.width as usize * l.height as usize])
        .collect();
    let opts = ExportOptions::default();
    let enc = |role: Role, orm: Option<&[Vec<[u8; 2]>]>| {
        let raw = mipfit_export::ktx2_rgba8::raw_levels(&levels, role, orm);
        mipfit_export::uastc::encode(&levels, role, &raw, &opts)
            .map_err(|m| Fail::Internal(format!("demo web page: UASTC encoding failed: {m}")))
    };
    let aniso = match chain.aniso {
        Some(_) => Some(enc(Role::Anisotropy, None)?),
        None => None,
    };
    Ok(FloorTextures {
        normal: enc(Role::Normal, None)?,
        orm: enc(Role::Orm, Some(&orm))?,
        aniso,
    })
}

/// Appends `bytes` (4-aligned) to `bin` as a buffer view of `json`; returns the view's index.
fn view(json: &mut Value, bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>) -> usize {
    let offset = bin.len();
    bin.extend_from_slice(bytes);
    pad4(bin, 0);
    let mut v = json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() });
    if let Some(t) = target {
        v["target"] = t.into();
    }
    push(json, "bufferViews", v)
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The floor as a GLB: one quad `[-FLOOR_HALF, FLOOR_HALF]²` at y = 0 facing +Y, UVs
/// `0..TILES` (u along +X, v along +Z; tangent +X, w = 1), a GGX material (grey, metallic 0)
/// with `chain`'s normal and metallic-roughness textures under `KHR_texture_basisu` (no
/// fallback: the extension is required), trilinear `REPEAT` sampling; a chain with
/// anisotropy adds its texture (index 2) under `KHR_materials_anisotropy` (strength 1,
/// rotation 0: the texture holds both).
fn floor_glb(chain: &ParamChain, label: &str) -> Result<Vec<u8>, Fail> {
    const FLOAT: u32 = 5126;
    const ARRAY_BUFFER: u32 = 34962;
    const ELEMENT_ARRAY_BUFFER: u32 = 34963;
    let FloorTextures {
        normal: normal_ktx2,
        orm: orm_ktx2,
        aniso: aniso_ktx2,
    } = textures(chain)?;
    let h = FLOOR_HALF;
    let t = TILES;
    let positions = [-h, 0.0, h, h, 0.0, h, h, 0.0, -h, -h, 0.0, -h];
    let normals = [0.0, 1.0, 0.0].repeat(4);
    let tangents = [1.0, 0.0, 0.0, 1.0].repeat(4);
    let uvs = [0.0, t, t, t, t, 0.0, 0.0, 0.0];
    let indices: Vec<u8> = [0u16, 1, 2, 0, 2, 3]
        .iter()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let mut json = json!({
        "asset": { "version": "2.0", "generator": concat!("mipfit ", env!("CARGO_PKG_VERSION"), " demo") },
        "extensionsUsed": [BASISU],
        "extensionsRequired": [BASISU],
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": "floor" }],
        "samplers": [{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }],
    });
    let mut bin = Vec::new();
    let accessor = |json: &mut Value, bin: &mut Vec<u8>, data: &[f32], ty: &str| {
        let v = view(json, bin, &f32_bytes(data), Some(ARRAY_BUFFER));
        let n = match ty {
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 4,
        };
        push(
            json,
            "accessors",
            json!({ "bufferView": v, "componentType": FLOAT, "count": data.len() / n, "type": ty }),
        )
    };
    let pos = accessor(&mut json, &mut bin, &positions, "VEC3");
    json["accessors"][pos]["min"] = json!([-h, 0.0, -h]);
    json["accessors"][pos]["max"] = json!([h, 0.0, h]);
    let nrm = accessor(&mut json, &mut bin, &normals, "VEC3");
    let tan = accessor(&mut json, &mut bin, &tangents, "VEC4");
    let uv = accessor(&mut json, &mut bin, &uvs, "VEC2");
    let iv = view(&mut json, &mut bin, &indices, Some(ELEMENT_ARRAY_BUFFER));
    let idx = push(
        &mut json,
        "accessors",
        json!({ "bufferView": iv, "componentType": 5123, "count": 6, "type": "SCALAR" }),
    );
    for bytes in [Some(&normal_ktx2), Some(&orm_ktx2), aniso_ktx2.as_ref()]
        .into_iter()
        .flatten()
    {
        let v = view(&mut json, &mut bin, bytes, None);
        let image = push(
            &mut json,
            "images",
            json!({ "bufferView": v, "mimeType": "image/ktx2" }),
        );
        push(
            &mut json,
            "textures",
            json!({ "sampler": 0, "extensions": { BASISU: { "source": image } } }),
        );
    }
    json["materials"] = json!([{
        "name": format!("floor: {label}"),
        "pbrMetallicRoughness": {
            "baseColorFactor": [0.18, 0.18, 0.18, 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
            "metallicRoughnessTexture": { "index": 1 },
        },
        "normalTexture": { "index": 0 },
    }]);
    if aniso_ktx2.is_some() {
        json["materials"][0]["extensions"] =
            json!({ ANISOTROPY: anisotropy_extension(json!({ "index": 2 })) });
        add_extension_name(&mut json, "extensionsUsed", ANISOTROPY);
    }
    json["meshes"] = json!([{
        "name": "floor",
        "primitives": [{
            "attributes": { "POSITION": pos, "NORMAL": nrm, "TANGENT": tan, "TEXCOORD_0": uv },
            "indices": idx,
            "material": 0,
        }],
    }]);
    json["buffers"] = json!([{ "byteLength": bin.len() }]);
    Ok(glb_container(&json, &bin)?)
}

/// JSON for a `<script>` element: `<` escaped, so that no `</script>` can end it.
fn script_json(v: &Value) -> Result<String, Fail> {
    let s = serde_json::to_string_pretty(v).map_err(|e| Fail::Internal(e.to_string()))?;
    Ok(s.replace('<', "\\u003c"))
}

/// `index.html`: [`PAGE`] with its importmap (three from unpkg, pinned) and its configuration
/// (the panels, the texture's size and level count, the floor, camera and light).
fn page(size: u32, levels: usize) -> Result<Vec<u8>, Fail> {
    let cdn = format!("https://unpkg.com/three@{THREE_VERSION}/");
    let importmap = json!({ "imports": {
        "three": format!("{cdn}build/three.module.js"),
        "three/addons/": format!("{cdn}examples/jsm/"),
    }});
    let config = json!({
        "three": THREE_VERSION,
        "transcoder": format!("{cdn}examples/jsm/libs/basis/"),
        "panels": PANELS.iter().map(|(file, label)| json!({ "file": file, "label": label })).collect::<Vec<_>>(),
        "texture": { "size": size, "levels": levels },
        "floor": { "half": FLOOR_HALF, "tiles": TILES },
    });
    Ok(PAGE
        .replace("{{IMPORTMAP}}", &script_json(&importmap)?)
        .replace("{{CONFIG}}", &script_json(&config)?)
        .into_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn page_has_its_importmap_and_config() {
        let html = String::from_utf8(page(64, 7).unwrap()).unwrap();
        assert!(!html.contains("{{"), "a placeholder is left");
        assert!(html.contains("https://unpkg.com/three@0.187.0/build/three.module.js"));
        assert!(html.contains("python3 -m http.server -d mipfit-demo/web"));
        assert!(html.contains("\"levels\": 7"));
    }
}
