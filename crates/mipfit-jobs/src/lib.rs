//! What mipfit's front ends run, shared by the `mipfit` binary (crates/mipfit-cli) and the
//! Python package (crates/mipfit-py) so that both give the same figures: chains scored beside
//! their baselines ([`scores`]), the one formatter of such tables ([`table`]) and the report of
//! `mipfit eval` ([`eval`]). No exit codes and no flag names: the front ends add those.
pub mod eval;
pub mod scores;
pub mod table;
