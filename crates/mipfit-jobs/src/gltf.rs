//! The glTF job (`mipfit gltf IN.gltf|IN.glb -o OUT.glb|OUT.gltf`, `mipfit.gltf` in Python):
//! every material with a `normalTexture` gets the GGX chain fitted from its normal map and roughness, written as UASTC KTX2
//! (`KHR_texture_basisu`) with all of mipfit's levels; everything else is kept as it was.
//!
//! The document is worked on as `serde_json::Value`, not a typed model: a typed glTF model
//! (gltf-json) drops the fields and extensions it does not know, and this command must leave
//! every material, mesh, animation and extension it does not convert byte-equal. Only the
//! `.glb` container is read with the `gltf` crate (`gltf::binary::Glb`).
//!
//! Per converted material (SPEC §7, GGX): normals are the normal map's RGB `·2 − 1` with the
//! XY scaled by `normalTexture.scale` and renormalized (`mipfit_io::scaled_normal`; the scale
//! is then 1); perceptual roughness is `roughnessFactor × G` of `metallicRoughnessTexture`
//! (resampled to the normal map's size first when it differs, three.js #20138, by
//! `mipfit_io::resample`: the renderers read a glTF material with the same two functions), or
//! the factor alone (then `roughnessFactor` is 1). The metallic-roughness KTX2 keeps R
//! (occlusion, when shared) and B (metallic) of the original image, resized to each level, with
//! G = the fitted roughness. A normal texture used by several materials with the same
//! roughness input is fitted once.
//!
//! Safety: URIs are relative paths inside the input's directory (no scheme but `data:`, no
//! `..`, no absolute path); new file names come from image and buffer indices, never from
//! input strings; every file is written to a temporary file and renamed
//! (`mipfit_io::write_files_atomic`), nothing is left on error, the input is never overwritten.

use crate::fit::roughness_power;
use crate::JobError as Fail;
use image::imageops::FilterType;
use image::RgbaImage;
use mipfit_core::aniso::LobeShape;
use mipfit_core::{Brdf, FitOptions, Lobe, LobeMap, Named, ParamChain};
use mipfit_export::{EngineLevel, ExportOptions, Role};
use mipfit_io::{ErrorKind, IoError};
use mipfit_mesh::gltf::percent_decode;
use serde_json::{json, Value};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Component, Path, PathBuf};

/// What the job reads and writes, and how (`mipfit gltf`'s flags).
#[derive(Clone, Debug)]
pub struct GltfOptions {
    /// Input glTF (.gltf with its files, or .glb).
    pub input: PathBuf,
    /// Output glTF: .glb embeds everything; .gltf writes files beside it.
    pub output: PathBuf,
    /// Overwrite existing outputs.
    pub force: bool,
    /// Drop the PNG/JPEG fallback `source`: KHR_texture_basisu becomes required.
    pub no_fallback: bool,
    /// Downsize each normal map (and its roughness) so that its larger side is at most this
    /// before fitting (halving, so that a power of two keeps UASTC's multiple-of-4 rule).
    pub max_size: Option<u32>,
    /// `Aniso` also fits anisotropic GGX lobes and writes them as KHR_materials_anisotropy.
    pub lobe: LobeShape,
    /// The memory budget, checked per fit before it starts.
    pub max_memory: u64,
}

/// How the job fits one normal map's level 0: the front end's own progress around
/// [`crate::fit::fit_level0`].
pub type FitFn<'a> = dyn Fn(LobeMap, &FitOptions, LobeShape) -> ParamChain + 'a;

/// What the job did.
#[derive(Clone, Debug)]
pub struct GltfReport {
    /// Materials that got a fitted chain.
    pub materials_handled: usize,
    /// Normal maps fitted (one per normal map and roughness input, shared by materials).
    pub textures_fitted: usize,
    /// Texture objects given a KHR_texture_basisu source.
    pub textures_converted: usize,
    /// Per fit: its images, factors, materials and size.
    pub fits: Vec<Value>,
    pub files_written: Vec<PathBuf>,
    /// What was kept rather than refused (an image the job did not need that is missing
    /// keeps its URI), one line each.
    pub warnings: Vec<String>,
}

impl GltfReport {
    /// `mipfit gltf --json`'s object.
    pub fn to_json(&self, o: &GltfOptions) -> Value {
        json!({
            "input": o.input.display().to_string(),
            "output": o.output.display().to_string(),
            "materials_handled": self.materials_handled,
            "textures_fitted": self.textures_fitted,
            "textures_converted": self.textures_converted,
            "fits": self.fits,
            "files_written": self.files_written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        })
    }

    /// `N materials handled, M normal maps fitted (GGX), F files written`.
    pub fn summary_line(&self) -> String {
        format!(
            "{} materials handled, {} normal maps fitted (GGX), {} files written",
            self.materials_handled,
            self.textures_fitted,
            self.files_written.len()
        )
    }
}

/// The glTF extension that carries anisotropic lobes.
pub const ANISOTROPY: &str = "KHR_materials_anisotropy";

pub const BASISU: &str = "KHR_texture_basisu";

fn invalid(path: &Path, message: impl std::fmt::Display) -> Fail {
    Fail::Invalid(format!("{}: {message}", path.display()))
}

/// The file a relative URI names inside `dir`, or a refusal: network and other schemes,
/// absolute paths and `..` are refused.
pub fn resolve_uri(input: &Path, dir: &Path, uri: &str) -> Result<PathBuf, Fail> {
    let lower = uri.to_ascii_lowercase();
    if lower.starts_with("http:") || lower.starts_with("https:") {
        return Err(invalid(
            input,
            format!("refusing the network URI {uri:?}: only files beside the input are read"),
        ));
    }
    if let Some(colon) = uri.find(':') {
        if uri[..colon]
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
        {
            return Err(invalid(
                input,
                format!("refusing the URI {uri:?}: unsupported scheme"),
            ));
        }
    }
    let decoded = percent_decode(uri);
    let rel = Path::new(&decoded);
    let outside = decoded.starts_with('/')
        || decoded.starts_with('\\')
        || rel
            .components()
            .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir));
    if outside {
        return Err(invalid(
            input,
            format!("refusing the URI {uri:?}: it resolves outside the input's directory"),
        ));
    }
    Ok(dir.join(rel))
}

/// The files the job at `input` reads: `input`, then every buffer's and image's URI resolved
/// (network URIs and URIs outside its folder refused, `data:` URIs skipped), in document
/// order. They may not all exist (an image the job does not need may be missing). The batch
/// cache hashes them.
///
/// # Errors
/// As [`convert`] for an unreadable input, a bad document or a refused URI.
pub fn referenced_files(input: &Path) -> Result<Vec<PathBuf>, Fail> {
    let bytes = read_file(input)?;
    let json: Value = if bytes.starts_with(b"glTF") {
        let glb = gltf::binary::Glb::from_slice(&bytes)
            .map_err(|e| invalid(input, format!("not a valid GLB: {e}")))?;
        serde_json::from_slice(&glb.json)
            .map_err(|e| invalid(input, format!("bad JSON chunk: {e}")))?
    } else {
        serde_json::from_slice(&bytes).map_err(|e| invalid(input, format!("not glTF JSON: {e}")))?
    };
    let dir = input.parent().unwrap_or(Path::new(""));
    let mut files = vec![input.to_path_buf()];
    for key in ["buffers", "images"] {
        for item in arr(&json, key) {
            if let Some(uri) = item.get("uri").and_then(|u| u.as_str()) {
                if !uri.starts_with("data:") {
                    files.push(resolve_uri(input, dir, uri)?);
                }
            }
        }
    }
    Ok(files)
}

/// Decodes a `data:` URI's base64 payload.
fn data_uri(input: &Path, uri: &str) -> Result<Option<Vec<u8>>, Fail> {
    let Some(rest) = uri.strip_prefix("data:") else {
        return Ok(None);
    };
    let Some((_, payload)) = rest.split_once(";base64,") else {
        return Err(invalid(input, "a data: URI that is not base64"));
    };
    use base64::Engine;
    base64::engine::general_purpose::STANDARD
        .decode(payload)
        .map(Some)
        .map_err(|e| invalid(input, format!("bad base64 in a data: URI: {e}")))
}

fn read_file(path: &Path) -> Result<Vec<u8>, Fail> {
    std::fs::read(path).map_err(|error| {
        IoError::Io {
            path: path.to_path_buf(),
            op: "read",
            error,
        }
        .into()
    })
}

/// The document being converted: its JSON, its buffers' bytes and where it came from.
struct Doc {
    input: PathBuf,
    dir: PathBuf,
    json: Value,
    buffers: Vec<Option<Vec<u8>>>,
    /// The files the input references (for the output-is-an-input check).
    files: Vec<PathBuf>,
}

fn arr<'a>(v: &'a Value, key: &str) -> &'a [Value] {
    v.get(key)
        .and_then(|a| a.as_array())
        .map(|a| a.as_slice())
        .unwrap_or(&[])
}

fn idx(v: &Value, key: &str) -> Option<usize> {
    v.get(key).and_then(|i| i.as_u64()).map(|i| i as usize)
}

impl Doc {
    fn read(input: &Path) -> Result<Doc, Fail> {
        let bytes = read_file(input)?;
        let dir = input.parent().unwrap_or(Path::new("")).to_path_buf();
        let (json, bin) = if bytes.starts_with(b"glTF") {
            let glb = gltf::binary::Glb::from_slice(&bytes)
                .map_err(|e| invalid(input, format!("not a valid GLB: {e}")))?;
            let json: Value = serde_json::from_slice(&glb.json)
                .map_err(|e| invalid(input, format!("bad JSON chunk: {e}")))?;
            (json, glb.bin.map(|b| b.into_owned()))
        } else {
            let json: Value = serde_json::from_slice(&bytes)
                .map_err(|e| invalid(input, format!("not glTF JSON: {e}")))?;
            (json, None)
        };
        if !json.is_object() {
            return Err(invalid(input, "the glTF JSON is not an object"));
        }
        let mut doc = Doc {
            input: input.to_path_buf(),
            dir,
            json,
            buffers: Vec::new(),
            files: Vec::new(),
        };
        let buffers = arr(&doc.json, "buffers").to_vec();
        let mut bin = bin;
        for (i, b) in buffers.iter().enumerate() {
            let data = match b.get("uri").and_then(|u| u.as_str()) {
                Some(uri) => Some(doc.uri_bytes(uri)?),
                None if i == 0 => bin.take(),
                None => None,
            };
            doc.buffers.push(data);
        }
        Ok(doc)
    }

    fn uri_bytes(&mut self, uri: &str) -> Result<Vec<u8>, Fail> {
        if let Some(d) = data_uri(&self.input, uri)? {
            return Ok(d);
        }
        let path = resolve_uri(&self.input, &self.dir, uri)?;
        self.files.push(path.clone());
        read_file(&path)
    }

    /// The bytes of a buffer view.
    fn view_bytes(&self, view: usize) -> Result<Vec<u8>, Fail> {
        let v = arr(&self.json, "bufferViews")
            .get(view)
            .ok_or_else(|| invalid(&self.input, format!("bufferView {view} does not exist")))?;
        let b = idx(v, "buffer").unwrap_or(usize::MAX);
        let off = idx(v, "byteOffset").unwrap_or(0);
        let len = idx(v, "byteLength").unwrap_or(0);
        let data = self
            .buffers
            .get(b)
            .and_then(|d| d.as_ref())
            .ok_or_else(|| invalid(&self.input, format!("bufferView {view}: no buffer {b}")))?;
        data.get(off..off.saturating_add(len))
            .map(|s| s.to_vec())
            .ok_or_else(|| invalid(&self.input, format!("bufferView {view} is out of range")))
    }

    /// The encoded bytes of image `i`.
    fn image_bytes(&mut self, i: usize) -> Result<Vec<u8>, Fail> {
        let img = arr(&self.json, "images")
            .get(i)
            .cloned()
            .ok_or_else(|| invalid(&self.input, format!("image {i} does not exist")))?;
        if let Some(uri) = img.get("uri").and_then(|u| u.as_str()) {
            return self.uri_bytes(uri);
        }
        match idx(&img, "bufferView") {
            Some(v) => self.view_bytes(v),
            None => Err(invalid(
                &self.input,
                format!("image {i} has no uri or bufferView"),
            )),
        }
    }

    fn decode_image(&mut self, i: usize) -> Result<RgbaImage, Fail> {
        let bytes = self.image_bytes(i)?;
        image::load_from_memory(&bytes)
            .map(|d| d.to_rgba8())
            .map_err(|e| invalid(&self.input, format!("cannot decode image {i}: {e}")))
    }
}

/// The source image of texture `t`.
fn texture_source(doc: &Doc, t: usize) -> Result<usize, Fail> {
    arr(&doc.json, "textures")
        .get(t)
        .and_then(|tex| idx(tex, "source"))
        .ok_or_else(|| invalid(&doc.input, format!("texture {t} has no source image")))
}

/// What one fit depends on: the normal image, its scale, the roughness image and factor.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct FitKey {
    normal_image: usize,
    scale_bits: u32,
    mr_image: Option<usize>,
    factor_bits: u32,
}

/// Every texture index a material references, with the JSON path's last key.
fn texture_refs(v: &Value, key: &str, out: &mut Vec<(String, usize)>) {
    match v {
        Value::Object(m) => {
            if key.ends_with("Texture") {
                if let Some(i) = idx(v, "index") {
                    out.push((key.to_string(), i));
                }
            }
            for (k, c) in m {
                texture_refs(c, k, out);
            }
        }
        Value::Array(a) => a.iter().for_each(|c| texture_refs(c, key, out)),
        _ => {}
    }
}

/// `image` resized to `w × h` (triangle filter) unless it has that size.
fn sized(image: &RgbaImage, w: u32, h: u32) -> RgbaImage {
    if image.dimensions() == (w, h) {
        image.clone()
    } else {
        image::imageops::resize(image, w, h, FilterType::Triangle)
    }
}

/// The fitted result of one key: the two KTX2 files and level-0 PNG fallbacks.
struct Fitted {
    normal_ktx2: Vec<u8>,
    mr_ktx2: Vec<u8>,
    normal_png: Vec<u8>,
    mr_png: Vec<u8>,
    /// `--lobe aniso`: the anisotropy texture (UASTC) and its level 0 as PNG.
    aniso: Option<(Vec<u8>, Vec<u8>)>,
    width: u32,
    height: u32,
    levels: usize,
}

fn png_bytes(path: &Path, raw: &[u8], w: u32, h: u32) -> Result<Vec<u8>, Fail> {
    let img = RgbaImage::from_raw(w, h, raw.to_vec())
        .ok_or_else(|| Fail::Internal("level 0 has the wrong size".into()))?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| invalid(path, format!("PNG encoding failed: {e}")))?;
    Ok(out.into_inner())
}

fn fit_key(doc: &mut Doc, key: &FitKey, a: &GltfOptions, fit: &FitFn) -> Result<Fitted, Fail> {
    let normal = doc.decode_image(key.normal_image)?;
    let (mut w, mut h) = normal.dimensions();
    if let Some(m) = a.max_size {
        while w.max(h) > m && w > 1 && h > 1 {
            w /= 2;
            h /= 2;
        }
    }
    if w % 4 != 0 || h % 4 != 0 {
        return Err(invalid(
            &doc.input,
            format!("image {}: UASTC (KHR_texture_basisu) needs a size that is a multiple of 4, it is {w}x{h}", key.normal_image),
        ));
    }
    mipfit_io::check_memory(
        &doc.input,
        format!(
            "fitting the {w}x{h} normal map of image {}",
            key.normal_image
        ),
        crate::fit::fit_bytes(w, h) + 64 * w as u64 * h as u64,
        a.max_memory,
    )?;
    let normal = sized(&normal, w, h);
    let mr = match key.mr_image {
        Some(i) => Some(doc.decode_image(i)?),
        None => None,
    };
    // G (roughness) at the normal map's size: the renderers' resampling of a glTF material's
    // own roughness texture (`mipfit_io::MapSize::Resample`), the same function.
    let rough0 = mr.as_ref().map(|m| {
        let g: Vec<f32> = m.pixels().map(|p| p[1] as f32 / 255.0).collect();
        mipfit_io::resample(&g, m.width(), m.height(), w, h)
    });
    let scale = f32::from_bits(key.scale_bits);
    let factor = f32::from_bits(key.factor_bits);
    let lobes = normal
        .pixels()
        .enumerate()
        .map(|(i, p)| {
            let c = |v: u8| v as f64 / 255.0 * 2.0 - 1.0;
            // normalTexture.scale, as the renderers fold it (`NormalReadOptions::scale`).
            let n = mipfit_io::scaled_normal([c(p[0]), c(p[1]), c(p[2])], scale as f64);
            let g = rough0.as_ref().map(|r| r[i]).unwrap_or(1.0);
            let rho = (g * factor).clamp(1e-3, 1.0);
            Lobe {
                n,
                k: 1.0,
                p: roughness_power(rho),
            }
        })
        .collect();
    let level0 = LobeMap {
        width: w,
        height: h,
        lobes,
    };
    let opts = FitOptions {
        brdf: Brdf::Ggx,
        ..FitOptions::default()
    };
    let chain = fit(level0, &opts, a.lobe);
    let levels = EngineLevel::from_chain(&chain);
    // R and B of the original image per level (255 / 255 without one: occlusion 1, metallic
    // = metallicFactor).
    let orm: Vec<Vec<[u8; 2]>> = levels
        .iter()
        .map(|l| match &mr {
            Some(m) => sized(m, l.width, l.height)
                .pixels()
                .map(|p| [p[0], p[2]])
                .collect(),
            None => vec![[255, 255]; l.width as usize * l.height as usize],
        })
        .collect();
    let eopts = ExportOptions::default();
    let enc = |role: Role, orm: Option<&[Vec<[u8; 2]>]>| {
        let raw = mipfit_export::ktx2_rgba8::raw_levels(&levels, role, orm);
        let ktx = mipfit_export::uastc::encode(&levels, role, &raw, &eopts)
            .map_err(|m| invalid(&doc.input, format!("UASTC encoding failed: {m}")))?;
        let png = png_bytes(&doc.input, &raw[0], w, h)?;
        Ok::<_, Fail>((ktx, png))
    };
    let (normal_ktx2, normal_png) = enc(Role::Normal, None)?;
    let (mr_ktx2, mr_png) = enc(Role::Orm, Some(&orm))?;
    let aniso = match chain.aniso {
        Some(_) => Some(enc(Role::Anisotropy, None)?),
        None => None,
    };
    Ok(Fitted {
        normal_ktx2,
        mr_ktx2,
        normal_png,
        mr_png,
        aniso,
        width: w,
        height: h,
        levels: levels.len(),
    })
}

/// A new image in memory: its bytes and MIME type (placed in the buffer or beside the output
/// when written).
struct NewImage {
    bytes: Vec<u8>,
    mime: &'static str,
}

pub fn push(v: &mut Value, key: &str, item: Value) -> usize {
    let a = v
        .as_object_mut()
        .expect("object")
        .entry(key)
        .or_insert_with(|| Value::Array(Vec::new()));
    let a = a.as_array_mut().expect("array");
    a.push(item);
    a.len() - 1
}

/// The `KHR_materials_anisotropy` object of a fitted material: the texture (`texture_info`, a
/// textureInfo) holds the direction in tangent space and the strength, so the factors are
/// neutral (strength 1, rotation 0).
pub fn anisotropy_extension(texture_info: Value) -> Value {
    json!({
        "anisotropyStrength": 1.0,
        "anisotropyRotation": 0.0,
        "anisotropyTexture": texture_info,
    })
}

/// Adds `name` to the array `v[key]` (`extensionsUsed`, `extensionsRequired`) unless it is
/// there.
pub fn add_extension_name(v: &mut Value, key: &str, name: &str) {
    let a = v
        .as_object_mut()
        .expect("object")
        .entry(key)
        .or_insert_with(|| Value::Array(Vec::new()));
    if let Some(a) = a.as_array_mut() {
        if !a.iter().any(|e| e == name) {
            a.push(Value::from(name));
        }
    }
}

/// Points texture `t` (or a copy of it, when `copy`) at the KTX2 image `ktx` with `fallback`
/// as its source (none with `--no-fallback`); returns the texture's index.
fn basisu_texture(
    json: &mut Value,
    t: usize,
    copy: bool,
    ktx: usize,
    fallback: Option<usize>,
) -> usize {
    let mut tex = arr(json, "textures")
        .get(t)
        .cloned()
        .unwrap_or_else(|| json!({}));
    let obj = tex.as_object_mut().expect("texture object");
    match fallback {
        Some(f) => {
            obj.insert("source".into(), f.into());
        }
        None => {
            obj.remove("source");
        }
    }
    let extensions = obj.entry("extensions").or_insert_with(|| json!({}));
    if !extensions.is_object() {
        *extensions = json!({});
    }
    extensions[BASISU] = json!({ "source": ktx });
    if copy {
        push(json, "textures", tex)
    } else {
        json["textures"][t] = tex;
        t
    }
}

/// Converts `a.input` into `a.output`, fitting with `fit` and telling `note` which fit is in
/// progress (one line each).
///
/// # Errors
/// [`Fail::Usage`] for options that cannot work (the output's extension, `max_size` 0);
/// [`Fail::Invalid`] for a document, URI or image that cannot be converted;
/// [`Fail::File`] from reading and writing (nothing is left behind).
pub fn convert(a: &GltfOptions, fit: &FitFn, note: &dyn Fn(&str)) -> Result<GltfReport, Fail> {
    let out = a.output.as_path();
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let glb = match ext.as_deref() {
        Some("glb") => true,
        Some("gltf") => false,
        _ => {
            return Err(Fail::Usage(format!(
                "{}: output must be a .glb or .gltf file",
                out.display()
            )))
        }
    };
    if a.max_size == Some(0) {
        return Err(Fail::Usage("max size must be at least 1".into()));
    }
    mipfit_io::check_not_same_file(out, &[a.input.as_path()])?;
    if !a.force && std::fs::symlink_metadata(out).is_ok() {
        return Err(IoError::OutputExists {
            path: out.to_path_buf(),
        }
        .into());
    }
    let mut doc = Doc::read(&a.input)?;

    // The materials to convert, grouped by what their fit depends on.
    let materials = arr(&doc.json, "materials").to_vec();
    let mut groups: BTreeMap<FitKey, Vec<usize>> = BTreeMap::new();
    for (m, mat) in materials.iter().enumerate() {
        let Some(nt) = mat.get("normalTexture") else {
            continue;
        };
        let Some(t) = idx(nt, "index") else { continue };
        if a.lobe == LobeShape::Aniso && mat.pointer(&format!("/extensions/{ANISOTROPY}")).is_some()
        {
            return Err(invalid(
                &a.input,
                format!("material {m} already has {ANISOTROPY}; --lobe aniso fits isotropic materials (run without it to keep the material's own anisotropy)"),
            ));
        }
        let normal_image = texture_source(&doc, t)?;
        let scale = nt.get("scale").and_then(|s| s.as_f64()).unwrap_or(1.0) as f32;
        let pbr = mat.get("pbrMetallicRoughness");
        let factor = pbr
            .and_then(|p| p.get("roughnessFactor"))
            .and_then(|f| f.as_f64())
            .unwrap_or(1.0) as f32;
        let mr_image = match pbr
            .and_then(|p| p.get("metallicRoughnessTexture"))
            .and_then(|t| idx(t, "index"))
        {
            Some(t) => Some(texture_source(&doc, t)?),
            None => None,
        };
        groups
            .entry(FitKey {
                normal_image,
                scale_bits: scale.to_bits(),
                mr_image,
                factor_bits: factor.to_bits(),
            })
            .or_default()
            .push(m);
    }

    // Every URI is checked, and every image the job needs read, before the first fit: a
    // refusal or a missing file ends the run before any work.
    for img in arr(&doc.json, "images").to_vec() {
        if let Some(uri) = img.get("uri").and_then(|u| u.as_str()) {
            if !uri.starts_with("data:") {
                resolve_uri(&doc.input, &doc.dir, uri)?;
            }
        }
    }
    let needed: BTreeSet<usize> = groups
        .keys()
        .flat_map(|k| [Some(k.normal_image), k.mr_image])
        .flatten()
        .collect();
    for &i in &needed {
        doc.image_bytes(i)?;
    }

    // Which materials reference each texture, and under which keys.
    let mut refs: BTreeMap<usize, BTreeSet<(usize, String)>> = BTreeMap::new();
    for (m, mat) in materials.iter().enumerate() {
        let mut r = Vec::new();
        texture_refs(mat, "", &mut r);
        for (k, t) in r {
            refs.entry(t).or_default().insert((m, k));
        }
    }
    let total: usize = groups.len();
    let mut new_images: Vec<(usize, NewImage)> = Vec::new();
    let mut fits = Vec::new();
    let mut json = doc.json.clone();
    let mut textures_converted = BTreeSet::new();
    for (n, (key, mats)) in groups.iter().enumerate() {
        note(&format!(
            "fitting the normal map of image {} ({}/{total}, materials {:?})…",
            key.normal_image,
            n + 1,
            mats
        ));
        let f = fit_key(&mut doc, key, a, fit)?;
        let factor = f32::from_bits(key.factor_bits);
        let scale = f32::from_bits(key.scale_bits);
        let mut image = |bytes: Vec<u8>, mime: &'static str, json: &mut Value| {
            let i = push(json, "images", json!({}));
            new_images.push((i, NewImage { bytes, mime }));
            i
        };
        let n_ktx = image(f.normal_ktx2, "image/ktx2", &mut json);
        let mr_ktx = image(f.mr_ktx2, "image/ktx2", &mut json);
        // The anisotropy texture: a new texture with the normal texture's sampler, its level 0
        // as the PNG fallback.
        let aniso_images = f.aniso.map(|(ktx, png)| {
            let k = image(ktx, "image/ktx2", &mut json);
            let p = (!a.no_fallback).then(|| image(png, "image/png", &mut json));
            (k, p)
        });
        // The fallback: the original image where it still means the same, else our level 0.
        let n_fallback = if a.no_fallback {
            None
        } else if scale == 1.0 {
            Some(key.normal_image)
        } else {
            Some(image(f.normal_png, "image/png", &mut json))
        };
        let mr_fallback = if a.no_fallback {
            None
        } else {
            match key.mr_image {
                Some(i) if factor == 1.0 => Some(i),
                _ => Some(image(f.mr_png, "image/png", &mut json)),
            }
        };
        let mat_set: BTreeSet<usize> = mats.iter().copied().collect();
        let exclusive = |t: usize, roles: &[&str]| {
            refs.get(&t).is_some_and(|r| {
                r.iter()
                    .all(|(m, k)| mat_set.contains(m) && roles.contains(&k.as_str()))
            })
        };
        let nt = idx(&materials[mats[0]]["normalTexture"], "index").expect("grouped by it");
        let new_nt = basisu_texture(
            &mut json,
            nt,
            !exclusive(nt, &["normalTexture"]),
            n_ktx,
            n_fallback,
        );
        let mrt = materials[mats[0]]
            .get("pbrMetallicRoughness")
            .and_then(|p| p.get("metallicRoughnessTexture"))
            .and_then(|t| idx(t, "index"));
        let new_mrt = match mrt {
            Some(t) => basisu_texture(
                &mut json,
                t,
                !exclusive(t, &["metallicRoughnessTexture", "occlusionTexture"]),
                mr_ktx,
                mr_fallback,
            ),
            // A new texture with the normal texture's sampler.
            None => basisu_texture(&mut json, nt, true, mr_ktx, mr_fallback),
        };
        textures_converted.insert(new_nt);
        textures_converted.insert(new_mrt);
        let new_at = aniso_images.map(|(k, p)| basisu_texture(&mut json, nt, true, k, p));
        if let Some(t) = new_at {
            textures_converted.insert(t);
        }
        for &m in mats {
            let mat = &mut json["materials"][m];
            let normal_info = mat["normalTexture"].clone();
            let ntex = mat["normalTexture"].as_object_mut().expect("object");
            ntex.insert("index".into(), new_nt.into());
            if ntex.contains_key("scale") {
                ntex.insert("scale".into(), 1.0.into());
            }
            let pbr = mat
                .as_object_mut()
                .expect("material object")
                .entry("pbrMetallicRoughness")
                .or_insert_with(|| json!({}));
            let pbr = pbr.as_object_mut().ok_or_else(|| {
                invalid(
                    &a.input,
                    format!("material {m}: pbrMetallicRoughness is not an object"),
                )
            })?;
            if pbr.contains_key("roughnessFactor") {
                pbr.insert("roughnessFactor".into(), 1.0.into());
            }
            match pbr
                .get_mut("metallicRoughnessTexture")
                .and_then(|t| t.as_object_mut())
            {
                Some(info) => {
                    info.insert("index".into(), new_mrt.into());
                }
                None => {
                    // Same texCoord and KHR_texture_transform as the normal map it follows.
                    let mut info = normal_info.as_object().cloned().unwrap_or_default();
                    info.remove("scale");
                    info.insert("index".into(), new_mrt.into());
                    pbr.insert("metallicRoughnessTexture".into(), Value::Object(info));
                }
            }
            if let Some(at) = new_at {
                // Same texCoord and KHR_texture_transform as the normal map; the texture holds
                // the direction in tangent space and the strength, so the factors are neutral.
                let mut info = normal_info.as_object().cloned().unwrap_or_default();
                info.remove("scale");
                info.insert("index".into(), at.into());
                let mat = json["materials"][m]
                    .as_object_mut()
                    .expect("material object");
                let ext = mat.entry("extensions").or_insert_with(|| json!({}));
                if !ext.is_object() {
                    *ext = json!({});
                }
                ext[ANISOTROPY] = anisotropy_extension(Value::Object(info));
            }
        }
        fits.push(json!({
            "normal_image": key.normal_image,
            "roughness_image": key.mr_image,
            "roughness_factor": factor,
            "normal_scale": scale,
            "materials": mats,
            "width": f.width, "height": f.height, "levels": f.levels,
            "lobe": a.lobe.name(),
        }));
    }
    if !groups.is_empty() {
        add_extension_name(&mut json, "extensionsUsed", BASISU);
        if a.no_fallback {
            add_extension_name(&mut json, "extensionsRequired", BASISU);
        }
        if a.lobe == LobeShape::Aniso {
            add_extension_name(&mut json, "extensionsUsed", ANISOTROPY);
        }
    }
    let mut warnings = Vec::new();
    let files_written = write_output(&mut doc, json, new_images, a, glb, &needed, &mut warnings)?;
    Ok(GltfReport {
        materials_handled: groups.values().map(|m| m.len()).sum(),
        textures_fitted: groups.len(),
        textures_converted: textures_converted.len(),
        fits,
        files_written,
        warnings,
    })
}

/// The MIME type and file extension of encoded image bytes.
fn image_kind(bytes: &[u8]) -> (&'static str, &'static str) {
    if bytes.starts_with(&[0x89, b'P', b'N', b'G']) {
        ("image/png", "png")
    } else if bytes.starts_with(&[0xFF, 0xD8]) {
        ("image/jpeg", "jpg")
    } else if bytes.starts_with(&[0xAB, b'K', b'T', b'X', b' ', b'2', b'0']) {
        ("image/ktx2", "ktx2")
    } else if bytes.starts_with(b"RIFF") {
        ("image/webp", "webp")
    } else {
        ("application/octet-stream", "bin")
    }
}

/// A file-name stem from the output's name: ASCII letters, digits, `-` and `_` only.
fn sanitized_stem(out: &Path) -> String {
    let s: String = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "out".into()
    } else {
        s
    }
}

pub fn pad4(v: &mut Vec<u8>, byte: u8) {
    while v.len() % 4 != 0 {
        v.push(byte);
    }
}

/// A GLB file (glTF 2.0 binary container): the JSON chunk (`json`, padded with spaces) and,
/// when `bin` is not empty, the BIN chunk (`bin`, which the caller has padded to 4 bytes).
pub fn glb_container(json: &Value, bin: &[u8]) -> Result<Vec<u8>, Fail> {
    let mut text = serde_json::to_vec(json).map_err(|e| Fail::Internal(e.to_string()))?;
    pad4(&mut text, b' ');
    let has_buffer = !bin.is_empty();
    let total = 12 + 8 + text.len() + if has_buffer { 8 + bin.len() } else { 0 };
    let mut g = Vec::with_capacity(total);
    g.extend_from_slice(b"glTF");
    g.extend_from_slice(&2u32.to_le_bytes());
    g.extend_from_slice(&(total as u32).to_le_bytes());
    g.extend_from_slice(&(text.len() as u32).to_le_bytes());
    g.extend_from_slice(b"JSON");
    g.extend_from_slice(&text);
    if has_buffer {
        g.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        g.extend_from_slice(b"BIN\0");
        g.extend_from_slice(bin);
    }
    Ok(g)
}

/// Writes the output: `.glb` with every buffer and image in its BIN chunk, or `.gltf` with
/// the buffers and images as files beside it. Returns the files written.
fn write_output(
    doc: &mut Doc,
    mut json: Value,
    new_images: Vec<(usize, NewImage)>,
    a: &GltfOptions,
    glb: bool,
    needed: &BTreeSet<usize>,
    warnings: &mut Vec<String>,
) -> Result<Vec<PathBuf>, Fail> {
    let out = a.output.as_path();
    let out_dir = out.parent().unwrap_or(Path::new("")).to_path_buf();
    let stem = sanitized_stem(out);
    let n_old_images = arr(&doc.json, "images").len();
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    // Bytes of every image that must be placed: the originals with a file or data: URI (a
    // missing original the job did not need is an error too: the output must stand alone),
    // and the new ones.
    let mut placed: Vec<(usize, Vec<u8>, &'static str)> = Vec::new();
    for i in 0..n_old_images {
        let img = &doc.json["images"][i];
        let uri = img
            .get("uri")
            .and_then(|u| u.as_str())
            .map(|s| s.to_string());
        if let Some(uri) = uri {
            if !glb && uri.starts_with("data:") {
                continue;
            }
            // An image the job did not need may be missing (the sample Lantern lacks its base
            // colour): it keeps its URI, with a warning.
            let bytes = match doc.uri_bytes(&uri) {
                Ok(b) => b,
                Err(Fail::File(e)) if e.kind() == ErrorKind::Io && !needed.contains(&i) => {
                    warnings.push(format!("{e} (image {i} keeps its URI)"));
                    continue;
                }
                Err(e) => return Err(e),
            };
            let (mime, _) = image_kind(&bytes);
            placed.push((i, bytes, mime));
        }
    }
    for (i, img) in new_images {
        placed.push((i, img.bytes, img.mime));
    }
    let mut written_names = Vec::new();
    if glb {
        // One buffer: the old buffers one after another (4-aligned), then the images.
        let mut bin = Vec::new();
        let mut starts = Vec::new();
        for (i, b) in doc.buffers.iter().enumerate() {
            let data = b.as_ref().ok_or_else(|| {
                invalid(
                    &doc.input,
                    format!("buffer {i} has no data (no uri and not the GLB's BIN)"),
                )
            })?;
            starts.push(bin.len());
            bin.extend_from_slice(data);
            pad4(&mut bin, 0);
        }
        if let Some(views) = json.get_mut("bufferViews").and_then(|v| v.as_array_mut()) {
            for v in views {
                let b = idx(v, "buffer").unwrap_or(0);
                let off = idx(v, "byteOffset").unwrap_or(0) + starts.get(b).copied().unwrap_or(0);
                v["buffer"] = 0.into();
                v["byteOffset"] = off.into();
            }
        }
        for (i, bytes, mime) in placed {
            let off = bin.len();
            bin.extend_from_slice(&bytes);
            pad4(&mut bin, 0);
            let view = push(
                &mut json,
                "bufferViews",
                json!({ "buffer": 0, "byteOffset": off, "byteLength": bytes.len() }),
            );
            let img = json["images"][i].as_object_mut().expect("image object");
            img.remove("uri");
            img.insert("bufferView".into(), view.into());
            img.insert("mimeType".into(), mime.into());
        }
        let has_buffer = !bin.is_empty();
        if has_buffer {
            json["buffers"] = json!([{ "byteLength": bin.len() }]);
        } else if let Some(o) = json.as_object_mut() {
            o.remove("buffers");
        }
        files.push((out.to_path_buf(), glb_container(&json, &bin)?));
    } else {
        for (i, b) in doc.buffers.iter().enumerate() {
            let uri = doc.json["buffers"][i].get("uri").and_then(|u| u.as_str());
            if uri.is_some_and(|u| u.starts_with("data:")) {
                continue;
            }
            let data = b.as_ref().ok_or_else(|| {
                invalid(
                    &doc.input,
                    format!("buffer {i} has no data (no uri and not the GLB's BIN)"),
                )
            })?;
            let name = format!("{stem}_buffer{i}.bin");
            json["buffers"][i]["uri"] = name.clone().into();
            files.push((out_dir.join(&name), data.clone()));
        }
        for (i, bytes, mime) in placed {
            let (_, ext) = image_kind(&bytes);
            let name = format!("{stem}_image{i}.{ext}");
            let img = json["images"][i].as_object_mut().expect("image object");
            img.insert("uri".into(), name.clone().into());
            img.insert("mimeType".into(), mime.into());
            img.remove("bufferView");
            written_names.push(name.clone());
            files.push((out_dir.join(&name), bytes));
        }
        let text = serde_json::to_vec_pretty(&json).map_err(|e| Fail::Internal(e.to_string()))?;
        files.push((out.to_path_buf(), text));
    }
    let mut inputs: Vec<&Path> = vec![doc.input.as_path()];
    inputs.extend(doc.files.iter().map(|p| p.as_path()));
    for (p, _) in &files {
        mipfit_io::check_not_same_file(p, &inputs)?;
    }
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    mipfit_io::write_files_atomic(&refs, a.force)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uris_outside_the_directory_are_refused() {
        let i = Path::new("in.gltf");
        let d = Path::new("d");
        assert!(resolve_uri(i, d, "a.png").is_ok());
        assert!(resolve_uri(i, d, "sub/a%20b.png").is_ok());
        for bad in [
            "../x.png",
            "/etc/passwd",
            "http://x/a.png",
            "https://x",
            "file:///a",
            "a/../../b",
        ] {
            assert!(resolve_uri(i, d, bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn stems_are_sanitized() {
        assert_eq!(sanitized_stem(Path::new("a b/../x y.glb")), "x_y");
    }
}
