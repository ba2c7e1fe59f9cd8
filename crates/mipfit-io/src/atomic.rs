//! Atomic file output: a reader never sees a half-written file, and no temporary file is left
//! behind, also on error.
//!
//! Based on: the usual POSIX recipe (write a temporary file in the destination's directory,
//! `fsync` it, `rename` it over the destination, `fsync` the directory). Without `force` the
//! final step is a hard link, which fails when the destination exists, so that a file appearing
//! between the check and the commit is not overwritten either; on file systems without hard
//! links it falls back to check-then-rename.
//!
//! Temporary files are named `.<name>.mipfit-<pid>-<n>.tmp` (ignored by the repository's
//! `*.tmp` rule) and removed when anything fails.
//!
//! Limitations: writing several files ([`write_files_atomic`]) is atomic per file, not for the
//! set: all are written to temporary files first and committed one after the other, so a
//! failure during the commits (rare: the data is already on disk) can leave the first files
//! committed and not the rest.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::IoError;

/// Writes `bytes` to `path` atomically.
///
/// # Errors
/// - [`IoError::OutputExists`]: `path` exists and `force` is false.
/// - [`IoError::Io`]: `path` is a directory, its directory does not exist or is not writable,
///   the disk is full, ...
pub fn write_atomic(path: &Path, bytes: &[u8], force: bool) -> Result<(), IoError> {
    write_files_atomic(&[(path, bytes)], force)
}

/// Writes several files atomically each (see the module documentation for what "atomic" covers
/// for the set). Every destination is checked before anything is written.
///
/// # Errors
/// As [`write_atomic`], for the first file that fails.
pub fn write_files_atomic(files: &[(&Path, &[u8])], force: bool) -> Result<(), IoError> {
    for (path, _) in files {
        check_destination(path, force)?;
    }
    let mut temps = Vec::with_capacity(files.len());
    for (path, bytes) in files {
        temps.push(TempFile::write(path, bytes)?);
    }
    for (temp, (path, _)) in temps.iter_mut().zip(files) {
        temp.commit(path, force)?;
    }
    Ok(())
}

/// A file written piece by piece and committed atomically: a temporary file beside the
/// destination (named as the module docs say) until [`AtomicFile::commit`], removed if dropped
/// before. For outputs too large to hold in memory (the streamed fit's chain).
pub struct AtomicFile {
    temp: TempFile,
    file: std::io::BufWriter<File>,
    dest: PathBuf,
}

impl AtomicFile {
    /// Starts writing `dest`.
    ///
    /// # Errors
    /// As [`write_atomic`]: `dest` exists without `force`, is a directory, or cannot be
    /// created.
    pub fn create(dest: &Path, force: bool) -> Result<Self, IoError> {
        check_destination(dest, force)?;
        let (temp, file) = TempFile::create(dest)?;
        Ok(AtomicFile {
            temp,
            file: std::io::BufWriter::with_capacity(1 << 20, file),
            dest: dest.to_path_buf(),
        })
    }

    /// A scratch file beside `near` that is never committed: removed when dropped.
    ///
    /// # Errors
    /// [`IoError::Io`] naming `near` when it cannot be created.
    pub fn scratch(near: &Path) -> Result<Self, IoError> {
        let (temp, file) = TempFile::create(near)?;
        Ok(AtomicFile {
            temp,
            file: std::io::BufWriter::with_capacity(1 << 20, file),
            dest: near.to_path_buf(),
        })
    }

    /// Appends `bytes`.
    ///
    /// # Errors
    /// [`IoError::Io`] naming the destination (disk full, ...).
    pub fn write(&mut self, bytes: &[u8]) -> Result<(), IoError> {
        self.file
            .write_all(bytes)
            .map_err(|e| IoError::io(&self.dest, "write", e))
    }

    /// Appends zeros up to `len` bytes written in all (`len` at least what is written).
    ///
    /// # Errors
    /// As [`AtomicFile::write`].
    pub fn pad_to(&mut self, len: u64) -> Result<(), IoError> {
        let at = self.written()?;
        assert!(len >= at, "pad_to: {len} is before {at}");
        let zeros = vec![0u8; (len - at) as usize];
        self.write(&zeros)
    }

    /// Bytes written so far.
    ///
    /// # Errors
    /// As [`AtomicFile::write`].
    pub fn written(&mut self) -> Result<u64, IoError> {
        use std::io::Seek;
        self.file
            .stream_position()
            .map_err(|e| IoError::io(&self.dest, "write", e))
    }

    /// Appends everything written to `other` (a scratch file), from its start.
    ///
    /// # Errors
    /// As [`AtomicFile::write`], naming this file's destination.
    pub fn append(&mut self, other: &mut AtomicFile) -> Result<(), IoError> {
        use std::io::{Seek, SeekFrom};
        other
            .file
            .flush()
            .map_err(|e| IoError::io(&other.dest, "write", e))?;
        let f = other.file.get_mut();
        f.seek(SeekFrom::Start(0))
            .map_err(|e| IoError::io(&other.dest, "read back", e))?;
        std::io::copy(f, &mut self.file).map_err(|e| IoError::io(&self.dest, "write", e))?;
        f.seek(SeekFrom::End(0))
            .map_err(|e| IoError::io(&other.dest, "read back", e))?;
        Ok(())
    }

    /// Syncs the file and moves it to its destination (refusing an existing one without
    /// `force`, as [`write_atomic`]).
    ///
    /// # Errors
    /// As [`write_atomic`].
    pub fn commit(mut self, force: bool) -> Result<(), IoError> {
        self.file
            .flush()
            .map_err(|e| IoError::io(&self.dest, "write", e))?;
        self.file
            .get_ref()
            .sync_all()
            .map_err(|e| IoError::io(&self.dest, "write (fsync)", e))?;
        let dest = self.dest.clone();
        self.temp.commit(&dest, force)
    }
}

/// Refuses a directory always, and an existing file without `force`.
pub(crate) fn check_destination(path: &Path, force: bool) -> Result<(), IoError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.is_dir() => Err(IoError::io(
            path,
            "write",
            std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory"),
        )),
        Ok(_) if !force => Err(IoError::OutputExists {
            path: path.to_path_buf(),
        }),
        _ => Ok(()),
    }
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A temporary file that removes itself when dropped, unless committed.
struct TempFile {
    path: PathBuf,
    live: bool,
}

impl TempFile {
    /// Creates the temporary file beside `dest`, writes `bytes` and syncs it.
    fn write(dest: &Path, bytes: &[u8]) -> Result<Self, IoError> {
        let (temp, mut file) = TempFile::create(dest)?;
        file.write_all(bytes)
            .map_err(|e| IoError::io(dest, "write", e))?;
        file.sync_all()
            .map_err(|e| IoError::io(dest, "write (fsync)", e))?;
        Ok(temp)
    }

    /// Creates the empty temporary file beside `dest`.
    fn create(dest: &Path) -> Result<(Self, File), IoError> {
        let name = dest.file_name().ok_or_else(|| {
            IoError::io(
                dest,
                "write",
                std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"),
            )
        })?;
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp_name = format!(
            ".{}.mipfit-{}-{n}.tmp",
            name.to_string_lossy(),
            std::process::id()
        );
        let path = dir.join(temp_name);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| IoError::io(dest, "write", e))?;
        Ok((TempFile { path, live: true }, file))
    }

    /// Moves the temporary file to `dest`.
    fn commit(&mut self, dest: &Path, force: bool) -> Result<(), IoError> {
        if force {
            std::fs::rename(&self.path, dest)
                .map_err(|e| IoError::io(dest, "write (rename)", e))?;
        } else {
            match std::fs::hard_link(&self.path, dest) {
                Ok(()) => {
                    let _ = std::fs::remove_file(&self.path);
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    return Err(IoError::OutputExists {
                        path: dest.to_path_buf(),
                    });
                }
                Err(_) => {
                    // No hard links here (FAT, some network file systems): check, then rename.
                    if std::fs::symlink_metadata(dest).is_ok() {
                        return Err(IoError::OutputExists {
                            path: dest.to_path_buf(),
                        });
                    }
                    std::fs::rename(&self.path, dest)
                        .map_err(|e| IoError::io(dest, "write (rename)", e))?;
                }
            }
        }
        self.live = false;
        sync_parent(dest);
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if self.live {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Makes the rename durable (best effort: not every platform can open a directory).
fn sync_parent(path: &Path) {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_refuses_and_forces() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.bin");
        write_atomic(&p, b"one", false).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        let e = write_atomic(&p, b"two", false).unwrap_err();
        assert!(matches!(e, IoError::OutputExists { .. }), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"one");
        write_atomic(&p, b"two", true).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(entries(dir.path()), vec!["a.bin"]);
    }

    #[test]
    fn failures_leave_no_temp_files() {
        let dir = tempfile::tempdir().unwrap();
        // Destination is a directory.
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        let e = write_atomic(&sub, b"x", true).unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::Io, "{e}");
        // Missing parent directory.
        let e = write_atomic(&dir.path().join("nope/a.bin"), b"x", false).unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::Io, "{e}");
        // Second of two files exists: nothing is written.
        let b = dir.path().join("b.bin");
        std::fs::write(&b, b"old").unwrap();
        let a = dir.path().join("a.bin");
        let e = write_files_atomic(&[(&a, b"new"), (&b, b"new")], false).unwrap_err();
        assert!(matches!(e, IoError::OutputExists { .. }));
        assert_eq!(entries(dir.path()), vec!["b.bin", "sub"]);
        assert!(entries(&sub).is_empty());
    }
}
