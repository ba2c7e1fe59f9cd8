//! The exit codes of `mipfit` ([`CODES`], the one definition: the README's table is checked
//! against it by `tests/docs.rs`) and the one error type of the binary, [`Fail`], into which
//! every library error converts here — the libraries know no exit codes and name no flags; the
//! hints that name a flag are added here.

use mipfit_io::{ErrorKind, IoError};

pub const OK: i32 = 0;
pub const USAGE: i32 = 1;
pub const IO: i32 = 2;
pub const INVALID: i32 = 3;
pub const INTERNAL: i32 = 4;
pub const JOBS_FAILED: i32 = 5;

/// Every exit code and what it means, as the README's table lists them.
pub const CODES: &[(i32, &str)] = &[
    (OK, "success"),
    (USAGE, "usage: bad flags or arguments"),
    (
        IO,
        "I/O or environment: a file cannot be read or written (missing, a directory, \
         permissions); `--gpu` without a GPU adapter, device lost, GPU out of memory or timeout",
    ),
    (
        INVALID,
        "invalid input: corrupt, truncated, unsupported or inconsistent data; an input that \
         would need more memory than `--max-memory`; output exists without `--force`; output \
         equals an input",
    ),
    (INTERNAL, "internal error (a bug)"),
    (
        JOBS_FAILED,
        "`mipfit batch`: one or more jobs failed (each error is in the report; the other jobs \
         completed)",
    ),
];

/// Why a command failed; `Display` is the one line printed after `mipfit: `.
#[derive(Debug)]
pub enum Fail {
    Usage(String),
    Io(String),
    Invalid(String),
    Internal(String),
    /// `mipfit batch`: some jobs failed, the others completed.
    JobsFailed(String),
    /// stdout was closed (e.g. `mipfit info x | head`): exit quietly with 0.
    BrokenPipe,
}

impl Fail {
    pub fn code(&self) -> i32 {
        match self {
            Fail::Usage(_) => USAGE,
            Fail::Io(_) => IO,
            Fail::Invalid(_) => INVALID,
            Fail::Internal(_) => INTERNAL,
            Fail::JobsFailed(_) => JOBS_FAILED,
            Fail::BrokenPipe => OK,
        }
    }
}

impl std::fmt::Display for Fail {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Fail::Usage(m)
            | Fail::Io(m)
            | Fail::Invalid(m)
            | Fail::Internal(m)
            | Fail::JobsFailed(m) => f.write_str(m),
            Fail::BrokenPipe => f.write_str("broken pipe"),
        }
    }
}

/// The library's errors name no flag; the variants the user gets past with one carry it as
/// data, and the hint is added here (the printed line is as before the libraries lost them).
impl From<IoError> for Fail {
    fn from(e: IoError) -> Self {
        let line = match &e {
            IoError::OutputExists { .. } => format!("{e} (use --force to overwrite)"),
            IoError::TooLarge { .. } => format!("{e} (raise --max-memory)"),
            IoError::MissingUvs { with_uvs: None, .. } => {
                format!("{e} (use --uv cylindrical|spherical|planar)")
            }
            IoError::MissingUvs { .. } => {
                format!("{e} (use --uv cylindrical|spherical|planar to replace them)")
            }
            IoError::NoAlphaChannel { path } => format!(
                "{}: --map-channel a: image has no alpha channel",
                path.display()
            ),
            _ => e.to_string(),
        };
        match e.kind() {
            ErrorKind::Io => Fail::Io(line),
            ErrorKind::InvalidInput => Fail::Invalid(line),
        }
    }
}

/// The shared jobs' errors (`mipfit_jobs`), with the flags' hints of [`IoError`]'s.
impl From<mipfit_jobs::JobError> for Fail {
    fn from(e: mipfit_jobs::JobError) -> Self {
        use mipfit_jobs::JobError as J;
        match e {
            J::Usage(m) => Fail::Usage(m),
            J::Invalid(m) => Fail::Invalid(m),
            J::Internal(m) => Fail::Internal(m),
            J::File(e) => Fail::from(e),
        }
    }
}

/// GPU failures: the environment (no adapter, device lost, out of memory, timeout) is exit 2,
/// the request (too large for the device, camera inside the object) exit 3, a validation or
/// internal error of the GPU stack exit 4.
impl From<mipfit_gpu::GpuError> for Fail {
    fn from(e: mipfit_gpu::GpuError) -> Self {
        use mipfit_gpu::GpuError as G;
        let text = format!("GPU: {e}");
        match e {
            G::Render(r) => match Fail::from(r) {
                Fail::Invalid(m) => Fail::Invalid(format!("GPU: {m}")),
                Fail::Usage(m) => Fail::Usage(format!("GPU: {m}")),
                other => other,
            },
            G::NoAdapter => Fail::Io(format!("{text}; run without --gpu")),
            G::TooLarge { .. } => Fail::Invalid(text),
            G::Validation(_) | G::Internal(_) => Fail::Internal(text),
            _ => Fail::Io(text),
        }
    }
}

/// The renderer's errors, with the flag that changes the outcome (the library names none).
impl From<mipfit_render::render::RenderError> for Fail {
    fn from(e: mipfit_render::render::RenderError) -> Self {
        use mipfit_render::render::RenderError as R;
        match e {
            R::CameraInside => Fail::Invalid(format!("{e}; increase --distance")),
            R::BadSpp(n) => Fail::Usage(format!(
                "--spp must be a perfect square (1, 4, 16, 64, 256, …), got {n}"
            )),
            R::EmptyImage => Fail::Usage(format!("{e} (--size)")),
        }
    }
}

impl From<std::io::Error> for Fail {
    fn from(e: std::io::Error) -> Self {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            Fail::BrokenPipe
        } else {
            Fail::Io(format!("standard output: {e}"))
        }
    }
}

/// The usage error of a flag that must be a finite number > 0, else `Ok`.
pub fn require_positive<T: Into<f64> + Copy + std::fmt::Display>(
    flag: &str,
    value: T,
) -> Result<(), Fail> {
    let v: f64 = value.into();
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Fail::Usage(format!(
            "{flag} must be a finite number > 0 (got {value})"
        )))
    }
}

/// A panic is a bug: print one line and exit with [`INTERNAL`].
pub fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        let loc = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("mipfit: internal error: {msg}{loc} (please report this)");
        std::process::exit(INTERNAL);
    }));
}
