//! `mipfit._mipfit`: the Python extension (PyO3) behind the `mipfit` package
//! (`python/mipfit/__init__.py` re-exports it; `__init__.pyi` types it).
//!
//! The fit runs the same code as `mipfit fit` (`mipfit_jobs::fit`: `fit_level0`, and `FitJob`
//! for files, with the CLI's defaults), writes chains with `mipfit_io::write_chain`, and
//! `batch` is `mipfit batch` (`mipfit_jobs::batch`), so a chain saved from Python
//! is byte-identical to the CLI's with the same options (tests/test_mipfit.py).
//!
//! - **The GIL** is released while the work runs: the fit runs on a worker thread and the
//!   calling thread, without the GIL, waits on it; it takes the GIL back only to call the
//!   progress callback (every 100 ms, from the calling thread, never from the fitter's threads).
//! - **Threads**: `threads=N` runs the fit in its own rayon pool of N threads. Output bytes do
//!   not depend on N (the fitter's determinism, ARCHITECTURE.md).
//! - **Errors** are exceptions with the CLI's one-line messages, subclasses of `MipfitError`:
//!   `InvalidInputError` (corrupt or inconsistent input, a bad argument, an output that
//!   exists), `MipfitIOError` (a file that cannot be read or written), `ResourceLimitError` (an
//!   input that would need more memory than the limit, refused before the work starts).
// PyO3 0.22's `#[pyfunction]` expansion converts PyErr to itself; newer clippy flags it.
#![allow(clippy::useless_conversion)]

use mipfit_core::aniso::LobeShape;
use mipfit_core::{Brdf, FitOptions, Lobe, LobeMap, Named, Objective, ParamChain};
use mipfit_io::{ErrorKind, IoError, MapChannel, NormalReadOptions, NormalY, PowerSource};
use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyOSError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

create_exception!(
    _mipfit,
    MipfitError,
    PyException,
    "Base class of mipfit's errors."
);
create_exception!(
    _mipfit,
    InvalidInputError,
    MipfitError,
    "Corrupt, unsupported or inconsistent input, or an output that must not be overwritten."
);
create_exception!(
    _mipfit,
    MipfitIOError,
    MipfitError,
    "A file that cannot be read or written (missing, a directory, permission, disk full)."
);
create_exception!(
    _mipfit,
    ResourceLimitError,
    MipfitError,
    "The work would need more memory than the limit; refused before it starts."
);

fn io_err(e: IoError) -> PyErr {
    let msg = e.to_string();
    if matches!(e, IoError::TooLarge { .. }) {
        return ResourceLimitError::new_err(msg);
    }
    match e.kind() {
        ErrorKind::Io => MipfitIOError::new_err(msg),
        ErrorKind::InvalidInput => InvalidInputError::new_err(msg),
    }
}

fn invalid(msg: impl Into<String>) -> PyErr {
    InvalidInputError::new_err(msg.into())
}

fn named<T: Named>(what: &str, v: &str) -> PyResult<T> {
    T::from_name(v).ok_or_else(|| invalid(format!("{what}={v:?}: not one of {}", T::names())))
}

/// A fitted chain: every level's parameters as numpy arrays, and the chain's metadata.
#[pyclass(module = "mipfit")]
pub struct Chain {
    inner: ParamChain,
}

#[pymethods]
impl Chain {
    /// Per level, a float32 array `H×W×4`: the unit normal (x, y, z; tangent space, +Y up) and
    /// the stored sharpness (GGX: α = ρ²; Blinn-Phong: the power), as the chain's KTX2 stores
    /// them.
    #[getter]
    fn levels<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let brdf = self.inner.info.brdf;
        self.inner
            .levels
            .iter()
            .map(|m| {
                let mut v = Vec::with_capacity(m.lobes.len() * 4);
                for l in &m.lobes {
                    v.extend_from_slice(&[l.n[0], l.n[1], l.n[2], brdf.stored_value(l.p)]);
                }
                reshape(py, v, m.height, m.width, 4)
            })
            .collect()
    }

    /// Per level, a float32 array `H×W` of the specular scale k.
    #[getter]
    fn ks<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        self.inner
            .levels
            .iter()
            .map(|m| {
                reshape(
                    py,
                    m.lobes.iter().map(|l| l.k).collect(),
                    m.height,
                    m.width,
                    1,
                )
            })
            .collect()
    }

    /// Per level, a float32 array `H×W` of perceptual roughness ρ (what glTF's
    /// metallicRoughness texture stores in G), for either lobe model (Blinn-Phong through
    /// α = sqrt(2/(p + 2))).
    #[getter]
    fn roughness<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        self.inner
            .levels
            .iter()
            .map(|m| {
                let v = m
                    .lobes
                    .iter()
                    .map(|l| Brdf::Ggx.texture_value(l.p))
                    .collect();
                reshape(py, v, m.height, m.width, 1)
            })
            .collect()
    }

    /// `None` for isotropic lobes, else per level a float32 array `H×W×3`: the anisotropy
    /// direction (d_x, d_y; tangent space, axial) and strength s (KHR_materials_anisotropy).
    #[getter]
    fn aniso<'py>(&self, py: Python<'py>) -> PyResult<Option<Vec<Bound<'py, PyAny>>>> {
        let Some(maps) = &self.inner.aniso else {
            return Ok(None);
        };
        maps.iter()
            .map(|m| {
                let mut v = Vec::with_capacity(m.texels.len() * 3);
                for a in &m.texels {
                    v.extend_from_slice(&[a.d[0], a.d[1], a.s]);
                }
                reshape(py, v, m.height, m.width, 3)
            })
            .collect::<PyResult<Vec<_>>>()
            .map(Some)
    }

    /// The chain's metadata: brdf, lobe, method, error_integral, input_convention,
    /// power_source, and the further `mipfit.*` keys (e.g. distantLevel) under their names.
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let i = &self.inner.info;
        let d = PyDict::new_bound(py);
        d.set_item("brdf", i.brdf.name())?;
        d.set_item(
            "lobe",
            if self.inner.aniso.is_some() {
                LobeShape::Aniso.name()
            } else {
                LobeShape::Iso.name()
            },
        )?;
        d.set_item("method", &i.method)?;
        d.set_item("error_integral", &i.error_integral)?;
        d.set_item("input_convention", &i.input_convention)?;
        d.set_item("power_source", &i.power_source)?;
        for (k, v) in &i.extra {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// Width and height of level 0.
    #[getter]
    fn size(&self) -> (u32, u32) {
        (self.inner.levels[0].width, self.inner.levels[0].height)
    }

    fn __len__(&self) -> usize {
        self.inner.levels.len()
    }

    fn __repr__(&self) -> String {
        let (w, h) = self.size();
        format!(
            "<mipfit.Chain {w}x{h}, {} levels, brdf={}, method={}>",
            self.inner.levels.len(),
            self.inner.info.brdf.name(),
            self.inner.info.method
        )
    }

    /// Writes the chain as KTX2 (`path`, with its companions `NAME.k.ktx2` and
    /// `NAME.aniso.ktx2` where the chain has them), each atomically. Refuses an existing output
    /// unless `force`. Returns the paths written.
    #[pyo3(signature = (path, *, force = false))]
    fn save(&self, py: Python<'_>, path: PathBuf, force: bool) -> PyResult<Vec<String>> {
        let chain = &self.inner;
        let written = py
            .allow_threads(|| mipfit_io::write_chain(&path, chain, force))
            .map_err(io_err)?;
        Ok(written.iter().map(|p| p.display().to_string()).collect())
    }

    /// Writes engine files from the chain's own levels, as `mipfit export` does: `format` is
    /// `"ktx2"` (RGBA8 normals + R8 roughness), `"ktx2-uastc"` (the same levels UASTC, libktx),
    /// `"dds"` (BC5 or BC7 normals + BC4 roughness) or `"png"` (one file per level); `path`
    /// has the format's extension and the other files are named after it. `bits` is for png
    /// (8 or 16), `bc7` for dds, `rdo` and `zstd` (1-22) for ktx2-uastc, `pack_mr` (a
    /// metallic-roughness image whose G takes the roughness) for the KTX2 formats. Every file
    /// is written atomically; existing outputs are refused unless `force`. Returns the paths
    /// written.
    #[pyo3(signature = (path, format, *, bits = 8, bc7 = false, rdo = false, zstd = None, pack_mr = None, force = false))]
    #[allow(clippy::too_many_arguments)]
    fn export(
        &self,
        py: Python<'_>,
        path: PathBuf,
        format: &str,
        bits: u8,
        bc7: bool,
        rdo: bool,
        zstd: Option<u32>,
        pack_mr: Option<PathBuf>,
        force: bool,
    ) -> PyResult<Vec<String>> {
        let format: mipfit_export::Format = named("format", format)?;
        if !matches!(bits, 8 | 16) {
            return Err(invalid(format!("bits={bits}: 8 or 16")));
        }
        if let Some(z) = zstd {
            if !(1..=22).contains(&z) {
                return Err(invalid(format!("zstd={z}: a level in 1-22")));
            }
        }
        let opts = mipfit_export::ExportOptions {
            bits,
            bc7,
            rdo,
            zstd,
            pack_mr,
            anisotropy: false,
        };
        if let Some((option, formats)) = opts.misapplied(format) {
            return Err(invalid(format!(
                "{option}= is for format {formats}, not {}",
                format.name()
            )));
        }
        if !format.is_named_by(&path) {
            return Err(invalid(format!(
                "{}: format {:?} writes .{} files",
                path.display(),
                format.name(),
                format.extension()
            )));
        }
        let chain = &self.inner;
        let written = py
            .allow_threads(|| {
                mipfit_export::export(format, chain, Path::new("<chain>"), &path, &opts, force)
            })
            .map_err(io_err)?;
        Ok(written.iter().map(|p| p.display().to_string()).collect())
    }
}

fn reshape(py: Python<'_>, v: Vec<f32>, h: u32, w: u32, c: usize) -> PyResult<Bound<'_, PyAny>> {
    let a = v.into_pyarray_bound(py);
    let shape: Vec<usize> = if c == 1 {
        vec![h as usize, w as usize]
    } else {
        vec![h as usize, w as usize, c]
    };
    Ok(a.reshape(shape)?.into_any())
}

/// Reads a chain written by `mipfit fit` or `Chain.save` (with its companions).
#[pyfunction]
fn read_chain(py: Python<'_>, path: PathBuf) -> PyResult<Chain> {
    let inner = py
        .allow_threads(|| mipfit_io::read_chain(&path))
        .map_err(io_err)?;
    Ok(Chain { inner })
}

/// Where the level-0 sharpness comes from.
enum Sharpness {
    Constant(f32),
    Source(PowerSource),
    /// Perceptual roughness per texel (a numpy array `H×W`).
    RoughnessArray(Vec<f32>, u32, u32),
}

/// A normal map given as an array: `H×W×C`, C = 2, 3 or 4 (the first three used; with 2, z is
/// reconstructed), uint8 or uint16 (encoded `v / max · 2 − 1`) or float (the vector itself).
fn normals_from_array(
    a: &Bound<'_, PyUntypedArray>,
    y: NormalY,
    fix_invalid: bool,
) -> PyResult<(Vec<[f32; 3]>, u32, u32)> {
    let shape = a.shape().to_vec();
    if shape.len() != 3 || !(2..=4).contains(&shape[2]) || shape[0] == 0 || shape[1] == 0 {
        return Err(invalid(format!(
            "normal: an array of shape HxWxC with C = 2, 3 or 4 was expected (got {shape:?})"
        )));
    }
    let (h, w, c) = (shape[0], shape[1], shape[2]);
    let dtype = a.dtype().to_string();
    // Every supported dtype is read through float64 (numpy's own conversion).
    let values: Vec<f64> = {
        let f = a.call_method1("astype", ("float64",))?;
        let flat = f.call_method0("ravel")?;
        let arr = flat.downcast::<PyArray1<f64>>()?;
        arr.to_vec()?
    };
    let scale = match dtype.as_str() {
        "uint8" => Some(255.0),
        "uint16" => Some(65535.0),
        "float16" | "float32" | "float64" => None,
        other => {
            return Err(invalid(format!(
                "normal: dtype {other} is not read (uint8, uint16 or float)"
            )))
        }
    };
    let mut out = Vec::with_capacity(h * w);
    for t in 0..h * w {
        let get = |i: usize| {
            let v = values[t * c + i];
            match scale {
                Some(s) => v / s * 2.0 - 1.0,
                None => v,
            }
        };
        let (x, mut yv) = (get(0), get(1));
        let z = if c == 2 {
            (1.0 - x * x - yv * yv).max(0.0).sqrt()
        } else {
            get(2)
        };
        if y == NormalY::Down {
            yv = -yv;
        }
        let len = (x * x + yv * yv + z * z).sqrt();
        if !(len.is_finite() && len > 1e-6) {
            if fix_invalid {
                out.push([0.0, 0.0, 1.0]);
                continue;
            }
            return Err(invalid(format!(
                "normal: texel ({}, {}) is not a valid normal ({x}, {yv}, {z}); fix_invalid=True replaces such texels with +Z",
                t % w,
                t / w
            )));
        }
        out.push([(x / len) as f32, (yv / len) as f32, (z / len) as f32]);
    }
    Ok((out, w as u32, h as u32))
}

fn sharpness_of(
    roughness: Option<f32>,
    power: Option<f32>,
    roughness_map: Option<&Bound<'_, PyAny>>,
    gloss_map: Option<PathBuf>,
    channel: MapChannel,
) -> PyResult<Sharpness> {
    let given = [
        roughness.is_some(),
        power.is_some(),
        roughness_map.is_some(),
        gloss_map.is_some(),
    ];
    if given.iter().filter(|&&g| g).count() > 1 {
        return Err(invalid(
            "give at most one of roughness, power, roughness_map and gloss_map",
        ));
    }
    if let Some(r) = roughness {
        if !(r.is_finite() && (0.0..=1.0).contains(&r)) {
            return Err(invalid(format!("roughness={r}: must be in [0, 1]")));
        }
        return Ok(Sharpness::Constant(mipfit_jobs::fit::roughness_power(r)));
    }
    if let Some(p) = power {
        if !(p.is_finite() && p > 0.0) {
            return Err(invalid(format!("power={p}: must be finite and > 0")));
        }
        return Ok(Sharpness::Constant(p));
    }
    if let Some(g) = gloss_map {
        return Ok(Sharpness::Source(PowerSource::GlossMap {
            path: g,
            channel,
        }));
    }
    if let Some(m) = roughness_map {
        if let Ok(a) = m.downcast::<PyUntypedArray>() {
            let shape = a.shape().to_vec();
            if shape.len() != 2 {
                return Err(invalid(format!(
                    "roughness_map: an array of shape HxW was expected (got {shape:?})"
                )));
            }
            let f = a.call_method1("astype", ("float32",))?;
            let flat = f.call_method0("ravel")?;
            let v = flat.downcast::<PyArray1<f32>>()?.to_vec()?;
            if let Some(bad) = v
                .iter()
                .find(|r| !(r.is_finite() && (0.0..=1.0).contains(*r)))
            {
                return Err(invalid(format!(
                    "roughness_map: values must be in [0, 1] (found {bad})"
                )));
            }
            return Ok(Sharpness::RoughnessArray(
                v,
                shape[1] as u32,
                shape[0] as u32,
            ));
        }
        let path: PathBuf = m.extract()?;
        return Ok(Sharpness::Source(PowerSource::RoughnessMap {
            path,
            channel,
            factor: 1.0,
        }));
    }
    Ok(Sharpness::Constant(mipfit_jobs::fit::DEFAULT_POWER))
}

/// Runs `work` on a worker thread (in a pool of `threads` if given) while the calling thread,
/// without the GIL, waits; `progress(done, total)` is called from the calling thread with the
/// GIL every 100 ms and once at the end.
fn run_released<T: Send + 'static>(
    py: Python<'_>,
    threads: Option<usize>,
    total: u64,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&(dyn Fn(u64) + Sync)) -> T + Send + 'static,
) -> PyResult<T> {
    run_released_growing(py, threads, Arc::new(AtomicU64::new(total)), progress, work)
}

/// [`run_released`] with a total that the work may raise as it learns it (the glTF job, one
/// fit per normal map).
fn run_released_growing<T: Send + 'static>(
    py: Python<'_>,
    threads: Option<usize>,
    total: Arc<AtomicU64>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(&(dyn Fn(u64) + Sync)) -> T + Send + 'static,
) -> PyResult<T> {
    let pool = match threads {
        Some(0) => return Err(invalid("threads=0: give at least 1")),
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| PyOSError::new_err(format!("cannot start {n} threads: {e}")))?,
        ),
        None => None,
    };
    let done = Arc::new(AtomicU64::new(0));
    let counter = done.clone();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let tick = move |n: u64| {
            counter.fetch_add(n, Ordering::Relaxed);
        };
        let r = match pool {
            Some(p) => p.install(|| work(&tick)),
            None => work(&tick),
        };
        let _ = tx.send(r);
    });
    let mut rx = rx;
    loop {
        let (back, r) = py.allow_threads(move || {
            let r = rx.recv_timeout(Duration::from_millis(100));
            (rx, r)
        });
        rx = back;
        let finished = match r {
            Ok(v) => Some(v),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => None,
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                return Err(MipfitError::new_err("the fit's worker thread panicked"))
            }
        };
        if let Some(cb) = progress {
            let total = total.load(Ordering::Relaxed);
            let d = if finished.is_some() {
                total
            } else {
                done.load(Ordering::Relaxed).min(total)
            };
            cb.call1((d, total))?;
        }
        if let Some(v) = finished {
            return Ok(v);
        }
    }
}

/// Fits a chain (mipfit_core's fit; module doc). See `__init__.pyi` for the arguments.
#[pyfunction]
#[pyo3(signature = (
    normal, *, roughness = None, power = None, roughness_map = None, gloss_map = None,
    map_channel = "auto", brdf = "ggx", lobe = "iso", normal_y = "up", objective = "sampled",
    method = "fit", error = "eq4", fix_invalid = false, ks = 1.0, threads = None,
    max_memory = None, progress = None
))]
#[allow(clippy::too_many_arguments)]
fn fit(
    py: Python<'_>,
    normal: &Bound<'_, PyAny>,
    roughness: Option<f32>,
    power: Option<f32>,
    roughness_map: Option<&Bound<'_, PyAny>>,
    gloss_map: Option<PathBuf>,
    map_channel: &str,
    brdf: &str,
    lobe: &str,
    normal_y: &str,
    objective: &str,
    method: &str,
    error: &str,
    fix_invalid: bool,
    ks: f32,
    threads: Option<usize>,
    max_memory: Option<u64>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Chain> {
    let brdf: Brdf = named("brdf", brdf)?;
    let lobe: LobeShape = named("lobe", lobe)?;
    let y: NormalY = named("normal_y", normal_y)?;
    let objective: Objective = named("objective", objective)?;
    let method: mipfit_core::Method = named("method", method)?;
    let error: mipfit_core::error::ErrorIntegral = named("error", error)?;
    if !brdf.supports(method) {
        return Err(invalid(format!(
            "method={:?} is not defined for brdf={:?}",
            method.name(),
            brdf.name()
        )));
    }
    if lobe == LobeShape::Aniso && method != mipfit_core::Method::Fit {
        return Err(invalid(
            "lobe=\"aniso\" is a fitted GGX lobe: use method=\"fit\"",
        ));
    }
    let channel: MapChannel = named("map_channel", map_channel)?;
    if lobe == LobeShape::Aniso && brdf != Brdf::Ggx {
        return Err(invalid(
            "lobe=\"aniso\" is a fitted GGX lobe: use brdf=\"ggx\"",
        ));
    }
    if !(ks.is_finite() && ks > 0.0) {
        return Err(invalid(format!("ks={ks}: must be finite and > 0")));
    }
    let sharp = sharpness_of(roughness, power, roughness_map, gloss_map, channel)?;
    let limit = mipfit_jobs::memory::budget(max_memory);
    let nopts = NormalReadOptions {
        y,
        fix_invalid,
        ..NormalReadOptions::DEFAULT
    };
    // Level 0 and the metadata the CLI records for the same input.
    let (level0, power_source) = if let Ok(a) = normal.downcast::<PyUntypedArray>() {
        let (normals, w, h) = normals_from_array(a, y, fix_invalid)?;
        check_fit_memory(Path::new("<array>"), w, h, limit)?;
        let (ps, described) = match &sharp {
            Sharpness::Constant(p) => (vec![*p; normals.len()], format!("power={p}")),
            Sharpness::RoughnessArray(v, rw, rh) => {
                if (*rw, *rh) != (w, h) {
                    return Err(invalid(format!(
                        "roughness_map: {rw}x{rh} does not match the normal map's {w}x{h}"
                    )));
                }
                let ps = v
                    .iter()
                    .map(|&r| mipfit_jobs::fit::roughness_power(r))
                    .collect();
                (ps, "roughness-map=<array>".to_string())
            }
            Sharpness::Source(_) => {
                return Err(invalid(
                    "a normal map given as an array takes roughness, power or roughness_map as an array",
                ))
            }
        };
        let lobes = normals
            .iter()
            .zip(ps)
            .map(|(&n, p)| Lobe { n, k: ks, p })
            .collect();
        (
            LobeMap {
                width: w,
                height: h,
                lobes,
            },
            described,
        )
    } else {
        let path: PathBuf = normal.extract().map_err(|_| {
            invalid("normal: a path (str or os.PathLike) or a numpy array was expected")
        })?;
        let source = match sharp {
            Sharpness::Constant(p) => PowerSource::Constant(p),
            Sharpness::Source(s) => s,
            Sharpness::RoughnessArray(..) => {
                return Err(invalid(
                    "a normal map given as a path takes roughness_map as a path",
                ))
            }
        };
        let job = mipfit_jobs::fit::FitJob {
            normal: path,
            read: nopts,
            power: source,
            ks,
            fit: FitOptions::default(),
            lobe,
        };
        job.check_memory(limit).map_err(io_err)?;
        let (m, _warnings) = py.allow_threads(|| job.load()).map_err(io_err)?;
        (m, job.power.describe())
    };
    let opts = FitOptions {
        brdf,
        method,
        objective,
        error,
        ..FitOptions::default()
    };
    let total = mipfit_jobs::fit::fit_units(level0.width, level0.height, lobe);
    let convention = y.as_convention().to_string();
    let mut chain = run_released(py, threads, total, progress, move |tick| {
        mipfit_jobs::fit::fit_level0(level0, &opts, lobe, tick).0
    })?;
    chain.info.input_convention = convention;
    chain.info.power_source = power_source;
    Ok(Chain { inner: chain })
}

fn check_fit_memory(what: &Path, w: u32, h: u32, limit: u64) -> PyResult<()> {
    let needed = mipfit_jobs::fit::fit_bytes(w, h);
    mipfit_io::check_memory(what, format!("fitting a {w}x{h} normal map"), needed, limit)
        .map_err(io_err)
}

/// Scores a chain against the map it was made from: `mipfit eval --json`'s figures as a dict.
/// See `__init__.pyi`.
#[pyfunction]
#[pyo3(signature = (normal, chain, *, image = false, texels = 48, error = "eq4", normal_y = None, fix_invalid = false, max_memory = None))]
#[allow(clippy::too_many_arguments)]
fn eval(
    py: Python<'_>,
    normal: &Bound<'_, PyAny>,
    chain: &Bound<'_, PyAny>,
    image: bool,
    texels: usize,
    error: &str,
    normal_y: Option<&str>,
    fix_invalid: bool,
    max_memory: Option<u64>,
) -> PyResult<PyObject> {
    if texels == 0 {
        return Err(invalid("texels must be at least 1"));
    }
    let integral: mipfit_core::error::ErrorIntegral = named("error", error)?;
    let limit = mipfit_jobs::memory::budget(max_memory);
    let read;
    let (chain, chain_name): (&ParamChain, String) = if let Ok(c) = chain.downcast::<Chain>() {
        read = c.borrow().inner.clone();
        (&read, "<chain>".to_string())
    } else {
        let path: PathBuf = chain
            .extract()
            .map_err(|_| invalid("chain: a mipfit.Chain or a path was expected"))?;
        let header = mipfit_io::probe_ktx2(&path).map_err(io_err)?;
        let factor = if image { 8 } else { 4 };
        mipfit_io::check_memory(
            &path,
            format!("scoring the {}", header.describe()),
            factor * header.read_chain_bytes(),
            limit,
        )
        .map_err(io_err)?;
        read = py
            .allow_threads(|| mipfit_io::read_chain(&path))
            .map_err(io_err)?;
        (&read, path.display().to_string())
    };
    // The chain's own convention unless restated.
    let y: NormalY = match normal_y {
        Some(v) => named("normal_y", v)?,
        None if chain.info.input_convention == "normal-y=down" => NormalY::Down,
        None => NormalY::Up,
    };
    let (normals, size, normal_name) = if let Ok(a) = normal.downcast::<PyUntypedArray>() {
        let (n, w, h) = normals_from_array(a, y, fix_invalid)?;
        (n, (w, h), "<array>".to_string())
    } else {
        let path: PathBuf = normal.extract().map_err(|_| {
            invalid("normal: a path (str or os.PathLike) or a numpy array was expected")
        })?;
        let header = mipfit_io::probe_image(&path).map_err(io_err)?;
        mipfit_io::check_memory(
            &path,
            format!("reading the {}", header.describe()),
            header.normal_map_bytes(),
            limit,
        )
        .map_err(io_err)?;
        let opts = NormalReadOptions {
            y,
            fix_invalid,
            ..NormalReadOptions::DEFAULT
        };
        let d = py
            .allow_threads(|| mipfit_io::read_normal_map(&path, &opts))
            .map_err(io_err)?;
        (d.normals, (d.width, d.height), path.display().to_string())
    };
    mipfit_jobs::eval::check_same_input(
        &chain_name,
        &chain.levels[0],
        &normal_name,
        y.as_convention(),
        size,
        &normals,
    )
    .map_err(invalid)?;
    let opts = mipfit_core::eval::EvalOptions {
        brdf: chain.info.brdf,
        integral,
        max_texels: texels,
        ..mipfit_core::eval::EvalOptions::default()
    };
    let report = py
        .allow_threads(|| mipfit_jobs::eval::evaluate(chain, &opts, image))
        .map_err(|e| invalid(format!("{chain_name}: {e}")))?;
    to_py(
        py,
        &report.to_json(&normal_name, &chain_name, chain).to_string(),
    )
}

/// A JSON text as the Python value `json.loads` makes of it (the dicts the functions return,
/// as the CLI's `--json` prints them).
fn to_py(py: Python<'_>, json_text: &str) -> PyResult<PyObject> {
    let json = py.import_bound("json")?;
    Ok(json.call_method1("loads", (json_text,))?.unbind())
}

/// A Python value (dicts, lists, numbers, strings) as JSON, through `json.dumps`; `what` names
/// it in the error.
fn from_py(py: Python<'_>, v: &Bound<'_, PyAny>, what: &str) -> PyResult<serde_json::Value> {
    let json = py.import_bound("json")?;
    let text: String = json.call_method1("dumps", (v,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| invalid(format!("{what} ({e})")))
}

/// The jobs of a manifest or folder (`options`: a folder's options, a dict).
fn batch_list(
    py: Python<'_>,
    source: &Path,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<Result<mipfit_jobs::batch::BatchJob, String>>> {
    use mipfit_jobs::batch as b;
    if source.is_dir() {
        let o = match options {
            None => serde_json::Map::new(),
            Some(d) => {
                const WHAT: &str = "options: a dict of manifest keys was expected";
                match from_py(py, d, WHAT)? {
                    serde_json::Value::Object(o) => o,
                    _ => return Err(invalid(WHAT)),
                }
            }
        };
        b::scan_folder(source, &o).map_err(io_err)
    } else {
        if options.is_some() {
            return Err(invalid(
                "options applies to a folder; a manifest sets its own \"defaults\"",
            ));
        }
        b::parse_manifest(source).map_err(io_err)
    }
}

/// The glTF job, as `mipfit gltf` (`mipfit_jobs::gltf`): every material with a normal texture
/// gets its GGX chain as UASTC KTX2. Returns the dict of `mipfit gltf --json`. See
/// `__init__.pyi`.
#[pyfunction]
#[pyo3(signature = (src, dst, *, lobe = "iso", no_fallback = false, max_size = None, force = false, threads = None, max_memory = None, progress = None))]
#[allow(clippy::too_many_arguments)]
fn gltf(
    py: Python<'_>,
    src: PathBuf,
    dst: PathBuf,
    lobe: &str,
    no_fallback: bool,
    max_size: Option<u32>,
    force: bool,
    threads: Option<usize>,
    max_memory: Option<u64>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyObject> {
    use mipfit_jobs::gltf::{convert, GltfOptions};
    if max_size == Some(0) {
        return Err(invalid("max_size=0: give at least 1"));
    }
    let o = GltfOptions {
        input: src,
        output: dst,
        force,
        no_fallback,
        max_size,
        lobe: named("lobe", lobe)?,
        max_memory: mipfit_jobs::memory::budget(max_memory),
    };
    let total = Arc::new(AtomicU64::new(0));
    let grow = total.clone();
    let opts = o.clone();
    let report = run_released_growing(py, threads, total, progress, move |tick| {
        convert(
            &opts,
            &|level0, fit_opts, shape| {
                let units = mipfit_jobs::fit::fit_units(level0.width, level0.height, shape);
                grow.fetch_add(units, Ordering::Relaxed);
                mipfit_jobs::fit::fit_level0(level0, fit_opts, shape, tick).0
            },
            // Which fit is running: the progress callback says as much.
            &|_| {},
        )
    })?
    .map_err(job_err)?;
    let warn = py.import_bound("warnings")?;
    for w in &report.warnings {
        warn.call_method1("warn", (format!("mipfit.gltf: {w}"),))?;
    }
    to_py(py, &report.to_json(&o).to_string())
}

fn job_err(e: mipfit_jobs::JobError) -> PyErr {
    use mipfit_jobs::JobError as J;
    match e {
        J::Usage(m) | J::Invalid(m) => invalid(m),
        J::Internal(m) => MipfitError::new_err(m),
        J::File(e) => io_err(e),
    }
}

/// How many jobs `source` holds (for `mipfit.batch(..., client=...)`, which sends one task per
/// job).
#[pyfunction]
#[pyo3(signature = (source, options = None))]
fn _batch_count(
    py: Python<'_>,
    source: PathBuf,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<usize> {
    Ok(batch_list(py, &source, options)?.len())
}

/// Runs job `index` of `source` (one Dask task): its outcome as a dict (the report's entry).
#[pyfunction]
#[pyo3(signature = (source, index, out, *, cache = None, options = None, max_memory = None))]
fn _batch_one(
    py: Python<'_>,
    source: PathBuf,
    index: usize,
    out: PathBuf,
    cache: Option<PathBuf>,
    options: Option<&Bound<'_, PyDict>>,
    max_memory: Option<u64>,
) -> PyResult<PyObject> {
    use mipfit_jobs::batch as b;
    let mut list = batch_list(py, &source, options)?;
    if index >= list.len() {
        return Err(invalid(format!(
            "{}: job {index} does not exist ({} jobs)",
            source.display(),
            list.len()
        )));
    }
    let job = list.swap_remove(index);
    let opts = b::BatchOptions {
        cache: cache.unwrap_or_else(|| b::default_cache(&out)),
        out,
        jobs: 1,
        max_memory: mipfit_jobs::memory::budget(max_memory),
    };
    let outcome = py
        .allow_threads(|| b::run(&[job], &opts, &|_| {}, &|_| {}))
        .map_err(io_err)?;
    to_py(py, &outcome[0].to_json().to_string())
}

/// Writes `out/batch-report.json` from the outcomes' dicts (in the jobs' order) and returns it.
#[pyfunction]
fn _batch_report(
    py: Python<'_>,
    out: PathBuf,
    jobs: &Bound<'_, PyAny>,
    seconds: f64,
) -> PyResult<PyObject> {
    use mipfit_jobs::batch as b;
    const WHAT: &str = "jobs: a list of outcome dicts was expected";
    let jobs = match from_py(py, jobs, WHAT)? {
        serde_json::Value::Array(jobs) => jobs,
        _ => return Err(invalid(WHAT)),
    };
    let (_, text) = b::write_report(&out, &b::report_of(jobs, seconds)).map_err(io_err)?;
    to_py(py, &text)
}

/// Batch cooking, as `mipfit batch` (`mipfit_jobs::batch`): a JSON manifest or a folder of
/// normal maps fitted into `out`, each cached under the hash of what it reads. Returns the
/// report (the dict of `batch-report.json`, also written to `out`). See `__init__.pyi`.
#[pyfunction]
#[pyo3(signature = (source, out, *, jobs = 1, cache = None, options = None, max_memory = None, progress = None))]
#[allow(clippy::too_many_arguments)]
fn batch(
    py: Python<'_>,
    source: PathBuf,
    out: PathBuf,
    jobs: usize,
    cache: Option<PathBuf>,
    options: Option<&Bound<'_, PyDict>>,
    max_memory: Option<u64>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyObject> {
    use mipfit_jobs::batch as b;
    if jobs == 0 {
        return Err(invalid("jobs=0: give at least 1"));
    }
    let list = batch_list(py, &source, options)?;
    let opts = b::BatchOptions {
        cache: cache.unwrap_or_else(|| b::default_cache(&out)),
        out,
        jobs,
        max_memory: mipfit_jobs::memory::budget(max_memory),
    };
    let total = list.len() as u64;
    let (_, text) = run_released(py, None, total, progress, move |tick| {
        let t = std::time::Instant::now();
        let outcomes = b::run(&list, &opts, &|_| {}, &|_| tick(1))?;
        b::write_report(
            &opts.out,
            &b::report_json(&outcomes, t.elapsed().as_secs_f64()),
        )
    })?
    .map_err(io_err)?;
    to_py(py, &text)
}

#[pymodule]
fn _mipfit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<Chain>()?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(read_chain, m)?)?;
    m.add_function(wrap_pyfunction!(eval, m)?)?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    m.add_function(wrap_pyfunction!(gltf, m)?)?;
    m.add_function(wrap_pyfunction!(_batch_count, m)?)?;
    m.add_function(wrap_pyfunction!(_batch_one, m)?)?;
    m.add_function(wrap_pyfunction!(_batch_report, m)?)?;
    m.add("MipfitError", py.get_type_bound::<MipfitError>())?;
    m.add(
        "InvalidInputError",
        py.get_type_bound::<InvalidInputError>(),
    )?;
    m.add("MipfitIOError", py.get_type_bound::<MipfitIOError>())?;
    m.add(
        "ResourceLimitError",
        py.get_type_bound::<ResourceLimitError>(),
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
