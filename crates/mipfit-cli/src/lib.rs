//! Library side of the `mipfit` binary: the exit codes and the error type every subcommand
//! returns ([`exit`]); a chain scored beside its baselines ([`scores`]) and the one formatter of
//! such tables ([`table`]); and the quality table ([`quality`]; shared by its generator, the
//! `quality_table` example, and the test that checks it).
pub mod exit;
pub mod quality;
// Moved to mipfit-jobs (shared with the Python package); re-exported under their old paths.
pub use mipfit_jobs::{scores, table};
