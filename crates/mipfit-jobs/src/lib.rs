//! What mipfit's front ends run, shared by the `mipfit` binary (crates/mipfit-cli) and the
//! Python package (crates/mipfit-py) so that both give the same figures and bytes: chains
//! scored beside their baselines ([`scores`]), the one formatter of such tables ([`table`]),
//! the report of `mipfit eval` ([`eval`]), the fit job ([`fit`]), batch cooking with its cache
//! ([`batch`]) and the glTF job ([`gltf`]). No exit codes and no flag names: the front ends
//! add those ([`JobError`] says which kind of failure each is).
pub mod batch;
pub mod eval;
pub mod fit;
pub mod gltf;
pub mod memory;
pub mod scores;
pub mod table;

use mipfit_io::IoError;

/// Why a job failed, by kind: the CLI maps each to an exit code, the Python package to an
/// exception class.
#[derive(Debug)]
pub enum JobError {
    /// Options that cannot work (an output extension the job does not write).
    Usage(String),
    /// Input that cannot be converted (corrupt, unsupported, a refused URI).
    Invalid(String),
    /// A bug.
    Internal(String),
    /// Reading or writing files, or a resource limit ([`IoError`] keeps its kind).
    File(IoError),
}

impl From<IoError> for JobError {
    fn from(e: IoError) -> Self {
        JobError::File(e)
    }
}

impl std::fmt::Display for JobError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JobError::Usage(m) | JobError::Invalid(m) | JobError::Internal(m) => f.write_str(m),
            JobError::File(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for JobError {}
