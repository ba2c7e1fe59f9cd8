//! What mipfit's front ends run, shared by the `mipfit` binary (crates/mipfit-cli) and the
//! Python package (crates/mipfit-py) so that both give the same figures: chains scored beside
//! their baselines ([`scores`]), the one formatter of such tables ([`table`]), the report of
//! `mipfit eval` ([`eval`]), the fit job ([`fit`]) and batch cooking with its cache ([`batch`]). No exit codes and no flag names: the front ends add those.
pub mod batch;
pub mod eval;
pub mod fit;
pub mod scores;
pub mod table;
