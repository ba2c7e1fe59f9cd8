//! Batch cooking (`mipfit batch`): many jobs, each stored in a content-addressed cache and
//! linked to its names, so that a re-run does only what changed.
//!
//! - **Jobs** come from a JSON or TOML manifest ([`parse_manifest`]) or a folder
//!   ([`scan_folder`]). A job is a fit (a normal map with its roughness: `NAME.ktx2`) or a glTF
//!   ([`GltfJob`], `mipfit gltf`: `NAME.glb`, keyed over the glTF and every file its URIs
//!   name, [`gltf_cache_key`]).
//! - **The key** of a job is the SHA-256 of [`ALGORITHM_VERSION`], the job's normalized options
//!   ([`FitJob::options_key`]: every option that changes the output, with the sharpness map's
//!   path as the chain's metadata records it) and every byte of every file it reads, each with
//!   its role and length. Renaming the normal map keeps the key; touching a byte or an option
//!   changes it.
//! - **The cache** holds one folder per key (`CACHE/KEY/chain.ktx2` and its companions, and
//!   `entry.json` with the fitter's figures). It is written into a temporary folder and renamed
//!   into place, so an entry is complete or absent: a run killed at any moment (`kill -9`)
//!   leaves at most a temporary folder, which the next run removes. Two runs (or Dask workers)
//!   racing on one key both fit it; the first rename wins, the other is discarded.
//! - **Outputs** `OUT/NAME.ktx2` (with `NAME.k.ktx2`, `NAME.aniso.ktx2` where the chain has
//!   them) are hard links to the entry's files (copies where the file system refuses links),
//!   each made under a temporary name and renamed: complete or absent, never partial.
//! - **Failures** are per job: a job that fails reports its error and the others run.

use crate::fit::FitJob;
use mipfit_core::aniso::LobeShape;
use mipfit_core::error::ErrorIntegral;
use mipfit_core::{Brdf, FitOptions, Method, Named, Objective};
use mipfit_io::{IoError, MapChannel, NormalReadOptions, NormalY, PowerSource};
use serde_json::{json, Map, Value};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The version of everything that turns inputs into a chain's bytes. Part of every cache key:
/// bump it with any change that alters a fitted chain (the test `algorithm_version_pins_a_fit`
/// in `crates/mipfit-jobs/tests/batch.rs` fails until it is bumped).
pub const ALGORITHM_VERSION: &str = "mipfit-fit-4";

/// The cache entry's files: the chain and its companions, as named in an entry.
const ENTRY_FILES: [(&str, &str); 3] = [
    ("chain.ktx2", ".ktx2"),
    ("chain.k.ktx2", ".k.ktx2"),
    ("chain.aniso.ktx2", ".aniso.ktx2"),
];

/// One job: the name its outputs take, its work, and whether its report entry measures images.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchJob {
    pub name: String,
    pub work: Work,
    /// Report the image measure (SPEC §8) of the chain beside its baselines too (the key
    /// `image`, default `false`: it costs about 20 times a 256² fit). Not part of the cache
    /// key: the figures are stored in the entry (`image.json`) the first time a run asks.
    pub image: bool,
}

/// What a job does.
#[derive(Clone, Debug, PartialEq)]
pub enum Work {
    /// A normal map (with its roughness) fitted into `NAME.ktx2` and its companions.
    Fit(FitJob),
    /// A glTF converted as `mipfit gltf` does into `NAME.glb`.
    Gltf(GltfJob),
}

/// A glTF job (`{"gltf": "scene.gltf", …}` in a manifest): `mipfit gltf`'s options. The output
/// is one self-contained `NAME.glb`.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfJob {
    pub input: PathBuf,
    pub lobe: LobeShape,
    pub max_size: Option<u32>,
    pub no_fallback: bool,
}

impl GltfJob {
    /// Every option that changes the output, as one line (part of the cache key).
    pub fn options_key(&self) -> String {
        format!(
            "gltf lobe={} max_size={} no_fallback={}",
            self.lobe.name(),
            self.max_size.map_or("none".to_string(), |m| m.to_string()),
            self.no_fallback
        )
    }
}

/// The keys a glTF job takes (`mipfit gltf`'s flags with `_`), besides `gltf` and `name`. Keys
/// of the defaults that only fit jobs take are ignored by glTF jobs.
pub const GLTF_KEYS: &[&str] = &["lobe", "max_size", "no_fallback"];

/// The options a manifest job (or a folder's jobs) may set; the names are `mipfit fit`'s flags
/// with `_` for `-`. Absent fields take `mipfit fit`'s defaults.
pub const OPTION_KEYS: &[&str] = &[
    "brdf",
    "lobe",
    "objective",
    "error",
    "roughness",
    "power",
    "roughness_map",
    "gloss_map",
    "power_map",
    "power_scale",
    "map_channel",
    "normal_y",
    "fix_invalid",
    "ks",
    "image",
];

/// A name outputs can take: letters, digits, `.`, `_`, `-`, not starting with `.`; so a name
/// from input data can never make a write land outside the output folder.
pub fn check_name(name: &str) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 200
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "name {name:?}: only letters, digits, '.', '_' and '-' (not first '.'), at most 200"
        ))
    }
}

fn refuse_network(s: &str) -> Result<(), String> {
    if s.contains("://") {
        return Err(format!("{s}: network URIs are refused; give a local file"));
    }
    Ok(())
}

fn get_str<'a>(o: &'a Map<String, Value>, k: &str) -> Result<Option<&'a str>, String> {
    match o.get(k) {
        None => Ok(None),
        Some(Value::String(s)) => Ok(Some(s)),
        Some(v) => Err(format!("{k}: a string was expected, got {v}")),
    }
}

fn get_f32(o: &Map<String, Value>, k: &str) -> Result<Option<f32>, String> {
    match o.get(k) {
        None => Ok(None),
        Some(v) => v
            .as_f64()
            .map(|x| Some(x as f32))
            .ok_or_else(|| format!("{k}: a number was expected, got {v}")),
    }
}

fn get_named<T: Named>(o: &Map<String, Value>, k: &str, default: T) -> Result<T, String> {
    match get_str(o, k)? {
        None => Ok(default),
        Some(s) => {
            T::from_name(s).ok_or_else(|| format!("{k}: {s:?} is not one of {}", T::names()))
        }
    }
}

/// Resolves one job's options (an object of [`OPTION_KEYS`], `normal` and `name`) against
/// `base`, the folder relative paths start from.
pub fn resolve_job(o: &Map<String, Value>, base: &Path) -> Result<BatchJob, String> {
    for k in o.keys() {
        if k != "normal" && k != "name" && !OPTION_KEYS.contains(&k.as_str()) {
            return Err(format!(
                "unknown key {k:?} (known: normal, name, {})",
                OPTION_KEYS.join(", ")
            ));
        }
    }
    let path = |k: &str| -> Result<Option<PathBuf>, String> {
        match get_str(o, k)? {
            None => Ok(None),
            Some(s) => {
                refuse_network(s)?;
                Ok(Some(base.join(s)))
            }
        }
    };
    let normal = path("normal")?.ok_or("a job needs \"normal\"")?;
    let name = match get_str(o, "name")? {
        Some(n) => n.to_string(),
        None => normal
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    };
    check_name(&name)?;
    let brdf: Brdf = get_named(o, "brdf", FitOptions::default().brdf)?;
    let lobe: LobeShape = get_named(o, "lobe", LobeShape::Iso)?;
    if lobe == LobeShape::Aniso && brdf != Brdf::Ggx {
        return Err("lobe \"aniso\" is a fitted GGX lobe: set brdf \"ggx\"".into());
    }
    let objective: Objective = get_named(o, "objective", FitOptions::default().objective)?;
    let error: ErrorIntegral = get_named(o, "error", FitOptions::default().error)?;
    let channel: MapChannel = get_named(o, "map_channel", MapChannel::Auto)?;
    let y: NormalY = get_named(o, "normal_y", NormalY::Up)?;
    let fix_invalid = match o.get("fix_invalid") {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(v) => return Err(format!("fix_invalid: true or false was expected, got {v}")),
    };
    let ks = get_f32(o, "ks")?.unwrap_or(1.0);
    let image = match o.get("image") {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(v) => return Err(format!("image: true or false was expected, got {v}")),
    };
    let sources = [
        o.contains_key("roughness"),
        o.contains_key("power"),
        o.contains_key("roughness_map"),
        o.contains_key("gloss_map"),
        o.contains_key("power_map"),
    ];
    if sources.iter().filter(|&&s| s).count() > 1 {
        return Err(
            "give at most one of roughness, power, roughness_map, gloss_map and power_map".into(),
        );
    }
    let power = if let Some(r) = get_f32(o, "roughness")? {
        if !(r.is_finite() && (0.0..=1.0).contains(&r)) {
            return Err(format!("roughness {r}: must be in [0, 1]"));
        }
        PowerSource::Constant(crate::fit::roughness_power(r))
    } else if let Some(p) = get_f32(o, "power")? {
        if !(p.is_finite() && p > 0.0) {
            return Err(format!("power {p}: must be finite and > 0"));
        }
        PowerSource::Constant(p)
    } else if let Some(path) = path("roughness_map")? {
        PowerSource::RoughnessMap {
            path,
            channel,
            factor: 1.0,
        }
    } else if let Some(path) = path("gloss_map")? {
        PowerSource::GlossMap { path, channel }
    } else if let Some(path) = path("power_map")? {
        PowerSource::PowerMap {
            path,
            scale: get_f32(o, "power_scale")?.unwrap_or(10000.0),
            channel,
        }
    } else {
        PowerSource::Constant(crate::fit::DEFAULT_POWER)
    };
    Ok(BatchJob {
        name,
        image,
        work: Work::Fit(FitJob {
            normal,
            read: NormalReadOptions {
                y,
                fix_invalid,
                ..NormalReadOptions::DEFAULT
            },
            power,
            ks,
            fit: FitOptions {
                brdf,
                method: Method::Fit,
                objective,
                error,
                ..FitOptions::default()
            },
            lobe,
        }),
    })
}

/// Resolves a glTF job (`gltf`, `name` and [`GLTF_KEYS`]) against `base`.
pub fn resolve_gltf_job(o: &Map<String, Value>, base: &Path) -> Result<BatchJob, String> {
    for k in o.keys() {
        if k != "gltf" && k != "name" && !GLTF_KEYS.contains(&k.as_str()) {
            return Err(format!(
                "unknown key {k:?} for a glTF job (known: gltf, name, {})",
                GLTF_KEYS.join(", ")
            ));
        }
    }
    let src = get_str(o, "gltf")?.ok_or("a glTF job needs \"gltf\"")?;
    refuse_network(src)?;
    let input = base.join(src);
    let name = match get_str(o, "name")? {
        Some(n) => n.to_string(),
        None => input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    };
    check_name(&name)?;
    let lobe: LobeShape = get_named(o, "lobe", LobeShape::Iso)?;
    let max_size = match o.get("max_size") {
        None => None,
        Some(v) => match v.as_u64() {
            Some(m) if (1..=u32::MAX as u64).contains(&m) => Some(m as u32),
            _ => {
                return Err(format!(
                    "max_size: a whole number >= 1 was expected, got {v}"
                ))
            }
        },
    };
    let no_fallback = match o.get("no_fallback") {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(v) => return Err(format!("no_fallback: true or false was expected, got {v}")),
    };
    Ok(BatchJob {
        name,
        image: false,
        work: Work::Gltf(GltfJob {
            input,
            lobe,
            max_size,
            no_fallback,
        }),
    })
}

/// The jobs of a manifest: JSON, `{"defaults": {OPTIONS}, "jobs": [{"normal": PATH, "name":
/// NAME, OPTIONS}, {"gltf": PATH, "name": NAME, GLTF OPTIONS}, …]}`, or the same in TOML (a `.toml` file: a `[defaults]` table and
/// `[[jobs]]` tables); paths relative to the manifest's folder, a job's options over the
/// defaults. A job that cannot be resolved is an `Err` in its place (the others still run);
/// the outer error is a manifest that cannot be read at all.
pub fn parse_manifest(path: &Path) -> Result<Vec<Result<BatchJob, String>>, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::io(path, "read", e))?;
    let is_toml = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    let v: Value = if is_toml {
        let text = std::str::from_utf8(&bytes)
            .map_err(|_| IoError::decode(path, "not a TOML manifest: not UTF-8"))?;
        let t: toml::Value = toml::from_str(text)
            .map_err(|e| IoError::decode(path, format!("not a TOML manifest: {e}")))?;
        serde_json::to_value(t)
            .map_err(|e| IoError::decode(path, format!("not a TOML manifest: {e}")))?
    } else {
        serde_json::from_slice(&bytes)
            .map_err(|e| IoError::decode(path, format!("not a JSON manifest: {e}")))?
    };
    let base = path.parent().unwrap_or(Path::new("."));
    let top = v
        .as_object()
        .ok_or_else(|| IoError::invalid(path, "a manifest is a JSON object"))?;
    for k in top.keys() {
        if k != "defaults" && k != "jobs" {
            return Err(IoError::invalid(
                path,
                format!("unknown key {k:?} (known: defaults, jobs)"),
            ));
        }
    }
    let defaults = match top.get("defaults") {
        None => Map::new(),
        Some(Value::Object(d)) => d.clone(),
        Some(_) => return Err(IoError::invalid(path, "\"defaults\" is an object")),
    };
    let jobs = top
        .get("jobs")
        .and_then(Value::as_array)
        .ok_or_else(|| IoError::invalid(path, "a manifest needs \"jobs\", an array"))?;
    let mut out: Vec<Result<BatchJob, String>> = Vec::with_capacity(jobs.len());
    for (i, j) in jobs.iter().enumerate() {
        let r = match j.as_object() {
            None => Err("a job is an object".to_string()),
            Some(o) if o.contains_key("gltf") => {
                let mut merged: Map<String, Value> = defaults
                    .iter()
                    .filter(|(k, _)| GLTF_KEYS.contains(&k.as_str()))
                    .map(|(k, v)| (k.clone(), v.clone()))
                    .collect();
                merged.extend(o.clone());
                resolve_gltf_job(&merged, base)
            }
            Some(o) => {
                let mut merged = defaults.clone();
                merged.extend(o.clone());
                resolve_job(&merged, base)
            }
        };
        out.push(r.map_err(|e| format!("{}: job {i}: {e}", path.display())));
    }
    check_unique_names(&mut out);
    Ok(out)
}

/// A second job of the same name is an error (its outputs would replace the first's).
fn check_unique_names(jobs: &mut [Result<BatchJob, String>]) {
    let mut seen = std::collections::BTreeSet::new();
    for j in jobs.iter_mut() {
        if let Ok(b) = j {
            if !seen.insert(b.name.clone()) {
                *j = Err(format!("name {:?}: another job already has it", b.name));
            }
        }
    }
}

const IMAGE_EXTENSIONS: [&str; 7] = ["png", "jpg", "jpeg", "tga", "tif", "tiff", "exr"];

/// The jobs of a folder: every glTF (`.gltf`, `.glb`: a glTF job, `mipfit gltf`, with the
/// options' [`GLTF_KEYS`]) and every image whose file name names a normal map (`normal`,
/// `_nor`, `_n.`) that no glTF of the folder uses, with `options` (an object of
/// [`OPTION_KEYS`]): an asset's folder cooks as its glTF, not its textures one by one. Where no
/// sharpness is given, a roughness map beside a normal map (the same name with `roughness`
/// for `normal`, or `rough` for `nor`) is used. Names are the files' stems with other
/// characters replaced by `_`. Sorted by file name. A glTF that cannot be read is a failed
/// job (its images are then fitted on their own).
pub fn scan_folder(
    dir: &Path,
    options: &Map<String, Value>,
) -> Result<Vec<Result<BatchJob, String>>, IoError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| IoError::io(dir, "read the folder", e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let ext_ok = |p: &Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
    };
    let gives_sharpness = [
        "roughness",
        "power",
        "roughness_map",
        "gloss_map",
        "power_map",
    ]
    .iter()
    .any(|k| options.contains_key(*k));
    let is_gltf = |p: &Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "gltf" | "glb"))
    };
    // The files a path names, as the same path whichever way it is spelled.
    let same = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let mut used_by_gltf: Vec<PathBuf> = Vec::new();
    // (file, job), sorted by file at the end.
    let mut out: Vec<(PathBuf, Result<BatchJob, String>)> = Vec::new();
    let gltf_options: Map<String, Value> = options
        .iter()
        .filter(|(k, _)| GLTF_KEYS.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    for p in files.iter().filter(|p| is_gltf(p)) {
        let job = match crate::gltf::referenced_files(p) {
            Ok(inputs) => {
                used_by_gltf.extend(inputs.iter().map(|f| same(f)));
                let mut o = gltf_options.clone();
                let file = p.file_name().unwrap_or_default().to_string_lossy();
                o.insert("gltf".into(), Value::String(file.to_string()));
                o.insert("name".into(), Value::String(job_name(&file)));
                resolve_gltf_job(&o, dir)
            }
            Err(e) => Err(e.to_string()),
        };
        out.push((p.clone(), job.map_err(|e| format!("{}: {e}", p.display()))));
    }
    for p in files.iter().filter(|p| ext_ok(p)) {
        let file = p
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let lower = file.to_ascii_lowercase();
        let stem_end = lower.rfind('.').unwrap_or(lower.len());
        let stem = &lower[..stem_end];
        let is_normal = stem.contains("normal") || stem.contains("_nor") || stem.ends_with("_n");
        if !is_normal || used_by_gltf.contains(&same(p)) {
            continue;
        }
        let mut o = options.clone();
        o.insert("normal".into(), Value::String(file.clone()));
        o.insert("name".into(), Value::String(job_name(&file)));
        if !gives_sharpness {
            let orig_stem = &file[..stem_end];
            let candidates = [
                ("normal", "roughness"),
                ("Normal", "Roughness"),
                ("nor", "rough"),
            ];
            'find: for (a, b) in candidates {
                if !orig_stem.contains(a) {
                    continue;
                }
                let rough_stem = orig_stem.replacen(a, b, 1);
                for ext in IMAGE_EXTENSIONS {
                    for e in [ext.to_string(), ext.to_ascii_uppercase()] {
                        let f = format!("{rough_stem}.{e}");
                        if dir.join(&f).is_file() {
                            o.insert("roughness_map".into(), Value::String(f));
                            break 'find;
                        }
                    }
                }
            }
        }
        out.push((
            p.clone(),
            resolve_job(&o, dir).map_err(|e| format!("{}: {e}", p.display())),
        ));
    }
    out.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out: Vec<Result<BatchJob, String>> = out.into_iter().map(|(_, j)| j).collect();
    check_unique_names(&mut out);
    Ok(out)
}

/// A folder job's name: the file's stem with characters other than ASCII letters, digits,
/// `.`, `_` and `-` replaced by `_`, and no leading `.`.
fn job_name(file: &str) -> String {
    let stem = match file.rfind('.') {
        Some(i) => &file[..i],
        None => file,
    };
    let name: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    name.trim_start_matches('.').to_string()
}

/// The cache key of `job` ([module doc](self)): lowercase hex SHA-256.
pub fn cache_key(job: &FitJob) -> Result<String, IoError> {
    let mut h = Sha256::new();
    h.update(ALGORITHM_VERSION.as_bytes());
    h.update([0]);
    h.update(job.options_key().as_bytes());
    for (i, p) in job.inputs().iter().enumerate() {
        let mut f = std::fs::File::open(p).map_err(|e| IoError::io(p, "read", e))?;
        let len = f.metadata().map_err(|e| IoError::io(p, "read", e))?.len();
        h.update([0, i as u8]);
        h.update(len.to_le_bytes());
        std::io::copy(&mut f, &mut h).map_err(|e| IoError::io(p, "read", e))?;
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// What became of one job (one entry of the report).
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub name: String,
    /// The normal map.
    pub input: String,
    pub key: Option<String>,
    pub cache_hit: bool,
    /// Seconds this run spent on the job (hashing, fitting or linking).
    pub seconds: f64,
    /// Seconds the fit took when the entry was made.
    pub fit_seconds: Option<f64>,
    pub outputs: Vec<PathBuf>,
    /// The entry's figures: per level, the fitter's mean relative error `e/∫T²`.
    pub figures: Value,
    pub error: Option<String>,
}

impl Outcome {
    /// A job not run yet.
    pub fn new(name: String, input: String) -> Outcome {
        Outcome {
            name,
            input,
            key: None,
            cache_hit: false,
            seconds: 0.0,
            fit_seconds: None,
            outputs: Vec::new(),
            figures: Value::Null,
            error: None,
        }
    }

    pub fn to_json(&self) -> Value {
        json!({
            "name": self.name,
            "input": self.input,
            "key": self.key,
            "cache_hit": self.cache_hit,
            "seconds": self.seconds,
            "fit_seconds": self.fit_seconds,
            "outputs": self.outputs.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
            "figures": self.figures,
            "error": self.error,
        })
    }
}

/// Where `run` keeps its entries and how hard it works.
pub struct BatchOptions {
    pub out: PathBuf,
    pub cache: PathBuf,
    /// Jobs run at once (each fit is itself parallel).
    pub jobs: usize,
    /// The memory budget of one job (checked from headers before it starts).
    pub max_memory: u64,
}

/// Whether process `pid` is gone (Linux, through /proc; elsewhere never known, so `false`).
fn process_gone(pid: &str) -> bool {
    let proc_root = Path::new("/proc");
    pid.parse::<u32>().is_ok() && proc_root.is_dir() && !proc_root.join(pid).exists()
}

/// Removes what runs that are gone (killed) left: their temporary cache folders
/// (`tmp-PID-…`) and output links not yet renamed (`.NAME.PID.tmp`).
fn clean_stale_temporaries(cache: &Path, out: &Path) {
    if let Ok(rd) = std::fs::read_dir(cache) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if let Some(rest) = name.strip_prefix("tmp-") {
                if process_gone(rest.split('-').next().unwrap_or("")) {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
    }
    if let Ok(rd) = std::fs::read_dir(out) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if let Some(rest) = name.strip_prefix('.').and_then(|n| n.strip_suffix(".tmp")) {
                if process_gone(rest.rsplit('.').next().unwrap_or("")) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

/// Runs every job (an `Err` job is reported as failed), `opts.jobs` at a time, calling
/// `on_done` as each finishes; returns the outcomes in the jobs' order.
pub fn run(
    jobs: &[Result<BatchJob, String>],
    opts: &BatchOptions,
    tick: &(dyn Fn(u64) + Sync),
    on_done: &(dyn Fn(&Outcome) + Sync),
) -> Result<Vec<Outcome>, IoError> {
    std::fs::create_dir_all(&opts.out).map_err(|e| IoError::io(&opts.out, "create", e))?;
    std::fs::create_dir_all(&opts.cache).map_err(|e| IoError::io(&opts.cache, "create", e))?;
    clean_stale_temporaries(&opts.cache, &opts.out);
    // `opts.jobs` workers take jobs in order; each job's fit runs on the global rayon pool
    // (all cores), which the concurrent fits share.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Outcome>>> =
        jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..opts.jobs.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(j) = jobs.get(i) else { break };
                let t = Instant::now();
                let mut o = match j {
                    Ok(job) => run_one(job, opts, tick),
                    Err(e) => Outcome {
                        error: Some(e.clone()),
                        ..Outcome::new(String::new(), String::new())
                    },
                };
                o.seconds = t.elapsed().as_secs_f64();
                on_done(&o);
                *slots[i].lock().unwrap_or_else(|p| p.into_inner()) = Some(o);
            });
        }
    });
    let outcomes = slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .unwrap_or_else(|p| p.into_inner())
                .expect("every job ran")
        })
        .collect();
    Ok(outcomes)
}

fn run_one(job: &BatchJob, opts: &BatchOptions, tick: &(dyn Fn(u64) + Sync)) -> Outcome {
    let input = match &job.work {
        Work::Fit(f) => &f.normal,
        Work::Gltf(g) => &g.input,
    };
    let mut o = Outcome::new(job.name.clone(), input.display().to_string());
    if let Err(e) = run_one_inner(job, opts, tick, &mut o) {
        o.error = Some(e);
    }
    o
}

/// `Err` if an output is one of the inputs (never write over an input).
fn check_outputs_are_not_inputs(inputs: &[PathBuf], outputs: &[PathBuf]) -> Result<(), String> {
    for input in inputs {
        let a = std::fs::canonicalize(input).ok();
        for out in outputs {
            if a.is_some() && std::fs::canonicalize(out).ok() == a {
                return Err(format!(
                    "{}: output is the same file as the input {}",
                    out.display(),
                    input.display()
                ));
            }
        }
    }
    Ok(())
}

/// The entry of `key` and its metadata (`entry.json`), made by `make` (which writes the
/// entry's files into the folder it is given and returns the metadata) unless it exists.
/// Records in `o` whether it did (a hit) and the entry's `fit_seconds`.
fn ensure_entry(
    cache: &Path,
    key: &str,
    o: &mut Outcome,
    make: impl FnOnce(&Path) -> Result<Value, String>,
) -> Result<(PathBuf, Value), String> {
    let entry = cache.join(key);
    let entry_json = entry.join("entry.json");
    o.cache_hit = entry_json.is_file();
    if !o.cache_hit {
        make_entry(cache, key, &entry, make)?;
    }
    let meta: Value = std::fs::read(&entry_json)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .ok_or_else(|| format!("{}: unreadable cache entry", entry_json.display()))?;
    o.fit_seconds = meta.get("fit_seconds").and_then(Value::as_f64);
    Ok((entry, meta))
}

/// Writes a new entry into a temporary folder and renames it to `entry` (a racing run's entry,
/// if it got there first, is kept).
fn make_entry(
    cache: &Path,
    key: &str,
    entry: &Path,
    make: impl FnOnce(&Path) -> Result<Value, String>,
) -> Result<(), String> {
    let entry_json = entry.join("entry.json");
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let tmp = cache.join(format!("tmp-{}-{nanos}-{key}", std::process::id()));
    let write = || -> Result<(), String> {
        std::fs::create_dir_all(&tmp).map_err(|e| IoError::io(&tmp, "create", e).to_string())?;
        let meta = make(&tmp)?;
        let text = serde_json::to_string_pretty(&meta).unwrap_or_default();
        mipfit_io::write_atomic(&tmp.join("entry.json"), text.as_bytes(), false)
            .map_err(|e| e.to_string())
    };
    if let Err(e) = write() {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if std::fs::rename(&tmp, entry).is_err() {
        // Another run made the entry first (or a stale one is in the way): keep theirs.
        let _ = std::fs::remove_dir_all(&tmp);
        if !entry_json.is_file() {
            return Err(format!("{}: cannot store the cache entry", entry.display()));
        }
    }
    Ok(())
}

/// Links the entry's `files` to `outputs` (in reverse: companions first, the main file last,
/// so that a reader that finds it finds its companions); an output whose file the entry lacks
/// is removed (a companion left from an earlier run of this name).
fn link_outputs(
    entry: &Path,
    files: &[&str],
    outputs: &[PathBuf],
    o: &mut Outcome,
) -> Result<(), String> {
    for (file, out) in files.iter().zip(outputs).rev() {
        let src = entry.join(file);
        if src.is_file() {
            link_atomically(&src, out).map_err(|e| e.to_string())?;
            o.outputs.push(out.clone());
        } else if out.exists() {
            std::fs::remove_file(out).map_err(|e| IoError::io(out, "remove", e).to_string())?;
        }
    }
    o.outputs.reverse();
    Ok(())
}

fn run_one_inner(
    job: &BatchJob,
    opts: &BatchOptions,
    tick: &(dyn Fn(u64) + Sync),
    o: &mut Outcome,
) -> Result<(), String> {
    check_name(&job.name)?;
    match &job.work {
        Work::Fit(fit) => run_fit(job, fit, opts, tick, o),
        Work::Gltf(g) => run_gltf(job, g, opts, tick, o),
    }
}

fn run_fit(
    job: &BatchJob,
    fit: &FitJob,
    opts: &BatchOptions,
    tick: &(dyn Fn(u64) + Sync),
    o: &mut Outcome,
) -> Result<(), String> {
    let outputs: Vec<PathBuf> = ENTRY_FILES
        .iter()
        .map(|(_, suffix)| opts.out.join(format!("{}{suffix}", job.name)))
        .collect();
    let inputs: Vec<PathBuf> = fit.inputs().into_iter().map(Path::to_path_buf).collect();
    check_outputs_are_not_inputs(&inputs, &outputs)?;
    let key = cache_key(fit).map_err(|e| e.to_string())?;
    o.key = Some(key.clone());
    let (entry, meta) = ensure_entry(&opts.cache, &key, o, |tmp| {
        fit.check_memory(opts.max_memory)
            .map_err(|e| e.to_string())?;
        let t = Instant::now();
        let fitted = fit
            .run_into(&tmp.join("chain.ktx2"), tick)
            .map_err(|e| e.to_string())?;
        let fit_seconds = t.elapsed().as_secs_f64();
        let levels: Vec<Value> = fitted
            .reports
            .iter()
            .map(|r| {
                json!({"level": r.level, "mean_relative_error": r.mean_relative_error,
                            "max_relative_error": r.max_relative_error})
            })
            .collect();
        let aniso: Vec<Value> = fitted
            .aniso_reports
            .iter()
            .map(|r| {
                json!({"level": r.level, "mean_relative_error": r.mean_relative_error,
                            "anisotropic_fraction": r.anisotropic_fraction})
            })
            .collect();
        Ok(json!({
            "algorithm_version": ALGORITHM_VERSION,
            "options": fit.options_key(),
            "fit_seconds": fit_seconds,
            "width": fitted.width,
            "height": fitted.height,
            "levels": levels,
            "aniso_levels": aniso,
            "warnings": fitted.warnings,
        }))
    })?;
    o.figures = json!({
        "levels": meta.get("levels").cloned().unwrap_or(Value::Null),
        "aniso_levels": meta.get("aniso_levels").cloned().unwrap_or(Value::Null),
    });
    if job.image {
        o.figures["image"] = image_summary(&entry_image(&entry)?);
    }
    let files: Vec<&str> = ENTRY_FILES.iter().map(|(f, _)| *f).collect();
    link_outputs(&entry, &files, &outputs, o)
}

fn run_gltf(
    job: &BatchJob,
    g: &GltfJob,
    opts: &BatchOptions,
    tick: &(dyn Fn(u64) + Sync),
    o: &mut Outcome,
) -> Result<(), String> {
    let outputs = vec![opts.out.join(format!("{}.glb", job.name))];
    let inputs = crate::gltf::referenced_files(&g.input).map_err(|e| e.to_string())?;
    check_outputs_are_not_inputs(&inputs, &outputs)?;
    let key = gltf_cache_key(g, &inputs)?;
    o.key = Some(key.clone());
    let (entry, meta) = ensure_entry(&opts.cache, &key, o, |tmp| {
        let t = Instant::now();
        let report = crate::gltf::convert(
            &crate::gltf::GltfOptions {
                input: g.input.clone(),
                output: tmp.join("scene.glb"),
                force: false,
                no_fallback: g.no_fallback,
                max_size: g.max_size,
                lobe: g.lobe,
                max_memory: opts.max_memory,
            },
            &|level0, fit_opts, shape| crate::fit::fit_level0(level0, fit_opts, shape, tick).0,
            &|_| {},
        )
        .map_err(|e| e.to_string())?;
        Ok(json!({
            "algorithm_version": ALGORITHM_VERSION,
            "options": g.options_key(),
            "fit_seconds": t.elapsed().as_secs_f64(),
            "materials_handled": report.materials_handled,
            "textures_fitted": report.textures_fitted,
            "fits": report.fits,
            "warnings": report.warnings,
        }))
    })?;
    o.figures = json!({
        "materials_handled": meta.get("materials_handled").cloned().unwrap_or(Value::Null),
        "textures_fitted": meta.get("textures_fitted").cloned().unwrap_or(Value::Null),
        "fits": meta.get("fits").cloned().unwrap_or(Value::Null),
    });
    link_outputs(&entry, &["scene.glb"], &outputs, o)
}

/// The cache key of a glTF job: as [`cache_key`]'s, over its options and every file its URIs
/// name (`files`, from [`crate::gltf::referenced_files`]); a file that is absent is hashed as
/// absent, since the output then keeps its URI.
pub fn gltf_cache_key(job: &GltfJob, files: &[PathBuf]) -> Result<String, String> {
    let mut h = Sha256::new();
    h.update(ALGORITHM_VERSION.as_bytes());
    h.update([0]);
    h.update(job.options_key().as_bytes());
    for (i, p) in files.iter().enumerate() {
        let i = (i as u32).to_le_bytes();
        match std::fs::File::open(p) {
            Ok(mut f) => {
                let len = f
                    .metadata()
                    .map_err(|e| IoError::io(p, "read", e).to_string())?
                    .len();
                h.update([0]);
                h.update(i);
                h.update(len.to_le_bytes());
                std::io::copy(&mut f, &mut h).map_err(|e| IoError::io(p, "read", e).to_string())?;
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                h.update([1]);
                h.update(i);
            }
            Err(e) => return Err(IoError::io(p, "read", e).to_string()),
        }
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The entry's image measure (`mipfit eval --image --json`'s `image`), measured and stored
/// (`image.json`, atomically) the first time it is asked for.
fn entry_image(entry: &Path) -> Result<Value, String> {
    let path = entry.join("image.json");
    let stored = || -> Option<Value> { serde_json::from_slice(&std::fs::read(&path).ok()?).ok() };
    if let Some(v) = stored() {
        return Ok(v);
    }
    let chain = mipfit_io::read_chain(&entry.join("chain.ktx2")).map_err(|e| e.to_string())?;
    let baselines = crate::scores::baseline_chains(&chain.levels[0], chain.info.brdf);
    let (r, io) = crate::eval::measure_images(&chain, &baselines)?;
    let names: Vec<Method> = baselines.iter().map(|(m, _)| *m).collect();
    let v = crate::eval::image_json(&r, &io, &names);
    let text = serde_json::to_string_pretty(&v).unwrap_or_default();
    // A run racing this one may have stored it first: theirs has the same figures.
    if let Err(e) = mipfit_io::write_atomic(&path, text.as_bytes(), false) {
        if stored().is_none() {
            return Err(e.to_string());
        }
    }
    Ok(v)
}

/// The report's image figures: per mode and storage, the chain's relative RMSE and shimmer, and
/// each as a ratio to the best baseline's (below 1: the chain beats every closed form).
fn image_summary(image: &Value) -> Value {
    let mut modes = Map::new();
    if let Some(m) = image.get("modes").and_then(Value::as_object) {
        for (mode, storages) in m {
            let mut out = Map::new();
            for (storage, v) in storages.as_object().into_iter().flatten() {
                out.insert(
                    storage.clone(),
                    json!({
                        "rmse": v["chain"]["rmse"],
                        "shimmer": v["chain"]["shimmer"],
                        "rmse_to_best_baseline": v["best_baseline"]["rmse"]["ratio"],
                        "rmse_best_baseline": v["best_baseline"]["rmse"]["baseline"],
                        "shimmer_to_best_baseline": v["best_baseline"]["shimmer"]["ratio"],
                        "shimmer_best_baseline": v["best_baseline"]["shimmer"]["baseline"],
                    }),
                );
            }
            modes.insert(mode.clone(), Value::Object(out));
        }
    }
    Value::Object(modes)
}

/// `dst` becomes a hard link to `src` (a copy where links are refused), made under a
/// temporary name and renamed over `dst`.
fn link_atomically(src: &Path, dst: &Path) -> Result<(), IoError> {
    let name = dst.file_name().unwrap_or_default().to_string_lossy();
    let tmp = dst.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    if std::fs::hard_link(src, &tmp).is_err() {
        std::fs::copy(src, &tmp).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            IoError::io(&tmp, "copy the cache entry", e)
        })?;
    }
    std::fs::rename(&tmp, dst).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        IoError::io(dst, "rename into place", e)
    })?;
    // POSIX rename does nothing when both names are links to one file (a re-run linking an
    // unchanged entry): `dst` is then already right, and the temporary name is dropped.
    if tmp.exists() {
        std::fs::remove_file(&tmp).map_err(|e| IoError::io(&tmp, "remove", e))?;
    }
    Ok(())
}

/// The report's file name in the output folder.
pub const REPORT: &str = "batch-report.json";

/// The cache folder when none is given: `OUT/.mipfit-cache`.
pub fn default_cache(out: &Path) -> PathBuf {
    out.join(".mipfit-cache")
}

/// Writes `report` as `out/`[`REPORT`] (atomically, over the last run's); returns its path and
/// text.
pub fn write_report(out: &Path, report: &Value) -> Result<(PathBuf, String), IoError> {
    let path = out.join(REPORT);
    let text = serde_json::to_string_pretty(report).unwrap_or_default();
    mipfit_io::write_atomic(&path, text.as_bytes(), true)?;
    Ok((path, text))
}

/// The run's report: every outcome, and a summary.
pub fn report_json(outcomes: &[Outcome], seconds: f64) -> Value {
    report_of(outcomes.iter().map(Outcome::to_json).collect(), seconds)
}

/// The report from outcomes already as JSON ([`Outcome::to_json`]; what a farm's workers send
/// back).
pub fn report_of(jobs: Vec<Value>, seconds: f64) -> Value {
    let ok = |j: &Value| j.get("error").map_or(true, Value::is_null);
    let failed = jobs.iter().filter(|j| !ok(j)).count();
    let hits = jobs
        .iter()
        .filter(|j| ok(j) && j.get("cache_hit") == Some(&Value::Bool(true)))
        .count();
    json!({
        "algorithm_version": ALGORITHM_VERSION,
        "summary": {
            "jobs": jobs.len(),
            "succeeded": jobs.len() - failed,
            "failed": failed,
            "cache_hits": hits,
            "seconds": seconds,
        },
        "jobs": jobs,
    })
}

/// `N jobs: S succeeded (H from the cache), F failed, in T s`.
pub fn summary_line(outcomes: &[Outcome], seconds: f64) -> String {
    let failed = outcomes.iter().filter(|o| o.error.is_some()).count();
    let hits = outcomes
        .iter()
        .filter(|o| o.cache_hit && o.error.is_none())
        .count();
    format!(
        "{} jobs: {} succeeded ({hits} from the cache), {failed} failed, in {seconds:.2} s",
        outcomes.len(),
        outcomes.len() - failed
    )
}
