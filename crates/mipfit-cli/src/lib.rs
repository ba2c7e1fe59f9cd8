//! Library side of the `mipfit` binary: the exit codes and the error type every subcommand
//! returns ([`exit`]); a chain scored beside its baselines ([`scores`]) and the one formatter of
//! such tables ([`table`]); and the quality table ([`quality`]; shared by its generator, the
//! `quality_table` example, and the test that checks it).
pub mod exit;
pub mod quality;
pub mod scores;
pub mod table;
