//! The one error type of `mipfit-io`, grouped by who is at fault.
//!
//! Based on: STYLE.md §6 (errors say who is at fault; the CLI maps that to its exit codes) and
//! the grouping of image-rs/image (decode, unsupported, parameter, I/O).
//!
//! Every variant carries the path it is about, and its `Display` is one self-contained line,
//! `<path>: <problem>`. No message names a command-line option: the errors a user gets past
//! with one ([`IoError::OutputExists`], [`IoError::TooLarge`], [`IoError::MissingUvs`],
//! [`IoError::NoAlphaChannel`]) are variants of their own, carrying what the CLI needs to add
//! its hint ("(use --force to overwrite)", "(raise --max-memory)", …). Because the underlying `std::io::Error` text is already part of that
//! line, [`IoError`] reports no `source()`: printing an `anyhow` chain with `{:#}` therefore does
//! not repeat it.
//!
//! Limitations: a path that is not valid UTF-8 is shown lossily (`Path::display`).

use std::path::{Path, PathBuf};

/// Who is at fault (the CLI maps each kind to one of its documented exit codes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// The environment: a file that cannot be read or written (missing, a directory, permission,
    /// disk full).
    Io,
    /// The user's data or request: corrupt, unsupported or inconsistent input, an input too large
    /// for the memory budget, or an output that must not be overwritten.
    InvalidInput,
}

/// An error of reading or writing one file. `Display` is one line: `<path>: <problem>`.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file system refused: missing file, a directory where a file was expected, permission,
    /// disk full. `op` says what was attempted ("read", "create temporary file", ...).
    #[error("{}: cannot {op}: {error}", path.display())]
    Io {
        path: PathBuf,
        op: &'static str,
        error: std::io::Error,
    },
    /// The file was read but its content is corrupt, truncated or empty.
    #[error("{}: {message}", path.display())]
    Decode { path: PathBuf, message: String },
    /// The file is in a format, or has a pixel layout, that mipfit does not read.
    #[error("{}: unsupported: {message}", path.display())]
    Unsupported { path: PathBuf, message: String },
    /// The file decodes but its content cannot be used: zero-size image, sizes that do not match,
    /// invalid normals or powers, inconsistent KTX2 content.
    #[error("{}: {message}", path.display())]
    InvalidInput { path: PathBuf, message: String },
    /// The output exists and overwriting it was not requested. (The CLI adds how to allow it.)
    #[error("{}: output exists", path.display())]
    OutputExists { path: PathBuf },
    /// The output would overwrite one of the inputs.
    #[error("{}: output is the same file as the input {}", path.display(), input.display())]
    SameAsInput { path: PathBuf, input: PathBuf },
    /// Reading the file would take more memory than the caller allows: refused from its header,
    /// before the work starts (see [`crate::probe`]). `what` says what would need the memory
    /// ("decoding the 20000x20000 RGB 8-bit image"). (The CLI adds how to raise the limit.)
    #[error(
        "{}: {what} would need {} of memory, more than the limit of {}",
        path.display(),
        format_bytes(*needed_bytes),
        format_bytes(*limit_bytes)
    )]
    TooLarge {
        path: PathBuf,
        what: String,
        needed_bytes: u64,
        limit_bytes: u64,
    },
    /// A mesh without texture coordinates (`with_uvs: None`) or with them on only some vertices
    /// (`Some(n)`), and no UV projection was requested. (The CLI adds which option chooses one.)
    #[error("{}: {}", path.display(), match with_uvs {
        Some(n) => format!("only {n} vertices of the mesh have texture coordinates"),
        None => "mesh has no texture coordinates".to_string(),
    })]
    MissingUvs {
        path: PathBuf,
        with_uvs: Option<usize>,
    },
    /// The alpha channel of a map was requested, and the image has none. (The CLI names its
    /// option.)
    #[error("{}: map channel a: image has no alpha channel", path.display())]
    NoAlphaChannel { path: PathBuf },
}

impl IoError {
    /// Who is at fault: only [`IoError::Io`] is [`ErrorKind::Io`]; everything else is
    /// [`ErrorKind::InvalidInput`].
    pub fn kind(&self) -> ErrorKind {
        match self {
            IoError::Io { .. } => ErrorKind::Io,
            IoError::Decode { .. }
            | IoError::Unsupported { .. }
            | IoError::InvalidInput { .. }
            | IoError::OutputExists { .. }
            | IoError::SameAsInput { .. }
            | IoError::TooLarge { .. }
            | IoError::MissingUvs { .. }
            | IoError::NoAlphaChannel { .. } => ErrorKind::InvalidInput,
        }
    }

    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            IoError::Io { path, .. }
            | IoError::Decode { path, .. }
            | IoError::Unsupported { path, .. }
            | IoError::InvalidInput { path, .. }
            | IoError::OutputExists { path }
            | IoError::SameAsInput { path, .. }
            | IoError::TooLarge { path, .. }
            | IoError::MissingUvs { path, .. }
            | IoError::NoAlphaChannel { path } => path,
        }
    }

    pub fn io(path: &Path, op: &'static str, error: std::io::Error) -> Self {
        IoError::Io {
            path: path.to_path_buf(),
            op,
            error,
        }
    }

    pub fn decode(path: &Path, message: impl Into<String>) -> Self {
        IoError::Decode {
            path: path.to_path_buf(),
            message: one_line(message.into()),
        }
    }

    pub(crate) fn unsupported(path: &Path, message: impl Into<String>) -> Self {
        IoError::Unsupported {
            path: path.to_path_buf(),
            message: one_line(message.into()),
        }
    }

    pub fn invalid(path: &Path, message: impl Into<String>) -> Self {
        IoError::InvalidInput {
            path: path.to_path_buf(),
            message: one_line(message.into()),
        }
    }
}

/// Refuses work that would need more than `limit_bytes` of memory: `Ok` when
/// `needed_bytes ≤ limit_bytes`, else [`IoError::TooLarge`] about `path`.
///
/// `what` completes "… would need N of memory": e.g. `decoding the 20000x20000 RGB 8-bit image`
/// (see [`crate::ImageHeader::describe`]). Use it with the estimates of the probes
/// ([`crate::probe_image`], [`crate::probe_ktx2`]), before reading the file.
///
/// # Errors
/// [`IoError::TooLarge`] naming both amounts.
pub fn check_memory(
    path: &Path,
    what: impl Into<String>,
    needed_bytes: u64,
    limit_bytes: u64,
) -> Result<(), IoError> {
    if needed_bytes <= limit_bytes {
        return Ok(());
    }
    Err(IoError::TooLarge {
        path: path.to_path_buf(),
        what: one_line(what.into()),
        needed_bytes,
        limit_bytes,
    })
}

/// A byte count for messages: `1.1 GiB` from 1 GiB up, `512.0 MiB` from 1 MiB up, else
/// `N bytes` (binary units, one decimal).
pub fn format_bytes(bytes: u64) -> String {
    const MIB: f64 = (1u64 << 20) as f64;
    const GIB: f64 = (1u64 << 30) as f64;
    let b = bytes as f64;
    if b >= GIB {
        format!("{:.1} GiB", b / GIB)
    } else if b >= MIB {
        format!("{:.1} MiB", b / MIB)
    } else {
        format!("{bytes} bytes")
    }
}

/// Refuses an output path that names the same file as one of the inputs (also through symbolic
/// links or `..`), before anything is written.
///
/// The output need not exist; when its parent directory does not exist either, it cannot be an
/// input and the check passes.
///
/// # Errors
/// [`IoError::SameAsInput`] naming the output and the input.
pub fn check_not_same_file(output: &Path, inputs: &[&Path]) -> Result<(), IoError> {
    let Some(out) = resolve(output) else {
        return Ok(());
    };
    for input in inputs {
        if resolve(input).is_some_and(|i| i == out) {
            return Err(IoError::SameAsInput {
                path: output.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// Canonical form of a path whose parent exists (the file itself may not).
fn resolve(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(p);
    }
    let name = path.file_name()?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(std::fs::canonicalize(parent).ok()?.join(name))
}

/// Messages from decoders sometimes span lines; keep the error one line.
fn one_line(s: String) -> String {
    if s.contains(['\n', '\r']) {
        s.split(['\n', '\r'])
            .filter(|l| !l.trim().is_empty())
            .collect::<Vec<_>>()
            .join("; ")
    } else {
        s
    }
}

/// Maps an `image` error raised while decoding bytes already in memory. An `IoError` there means
/// the data ended early, so it is a decode error, not a file-system one.
pub(crate) fn from_image_error(path: &Path, e: image::ImageError) -> IoError {
    use image::ImageError as E;
    match e {
        E::Unsupported(u) => IoError::unsupported(path, u.to_string()),
        E::Limits(l) => IoError::invalid(path, format!("image too large: {l}")),
        E::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            IoError::decode(path, "truncated image data (unexpected end of file)")
        }
        E::IoError(io) => IoError::decode(path, format!("corrupt image data: {io}")),
        E::Decoding(d) => IoError::decode(path, format!("cannot decode image: {d}")),
        other => IoError::decode(path, format!("cannot decode image: {other}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_is_one_line_with_path() {
        let e = IoError::decode(Path::new("a/b.png"), "line one\nline two");
        assert_eq!(e.to_string(), "a/b.png: line one; line two");
        assert_eq!(e.kind(), ErrorKind::InvalidInput);
        let e = IoError::io(
            Path::new("x.png"),
            "read",
            std::io::Error::new(std::io::ErrorKind::NotFound, "gone"),
        );
        assert_eq!(e.to_string(), "x.png: cannot read: gone");
        assert_eq!(e.kind(), ErrorKind::Io);
        assert!(std::error::Error::source(&e).is_none());
    }

    #[test]
    fn too_large_names_both_amounts_in_binary_units() {
        let p = Path::new("big.png");
        check_memory(p, "x", 10, 10).unwrap();
        let e = check_memory(p, "decoding it", 1_200_000_000, 512 << 20).unwrap_err();
        assert_eq!(
            e.to_string(),
            "big.png: decoding it would need 1.1 GiB of memory, more than the limit of 512.0 MiB"
        );
        assert_eq!(e.kind(), ErrorKind::InvalidInput);
        assert_eq!(format_bytes(1023), "1023 bytes");
        assert_eq!(format_bytes(3 << 20), "3.0 MiB");
    }

    #[test]
    fn remedies_are_data_not_flag_names() {
        let p = Path::new("m.obj");
        for e in [
            IoError::OutputExists { path: p.into() },
            IoError::MissingUvs {
                path: p.into(),
                with_uvs: Some(3),
            },
            IoError::NoAlphaChannel { path: p.into() },
        ] {
            assert!(!e.to_string().contains("--"), "{e}");
            assert_eq!(e.kind(), ErrorKind::InvalidInput);
            assert_eq!(e.path(), p);
        }
    }

    #[test]
    fn same_file_is_refused_through_other_spellings() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.png");
        std::fs::write(&input, b"x").unwrap();
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        let other_spelling = sub.join("../in.png");
        let e = check_not_same_file(&other_spelling, &[&input]).unwrap_err();
        assert!(matches!(e, IoError::SameAsInput { .. }), "{e}");
        assert_eq!(e.kind(), ErrorKind::InvalidInput);
        assert!(e.to_string().contains("same file as the input"), "{e}");
        check_not_same_file(&dir.path().join("out.ktx2"), &[&input]).unwrap();
        check_not_same_file(&dir.path().join("missing/out.ktx2"), &[&input]).unwrap();
    }
}
