//! Closed-form MIP filters that engines use today; each maps a footprint's moments to a lobe.
//! `mipfit eval` scores them on the same error as the fit.
pub mod clean;
pub mod ggx;
pub mod linear;
pub mod toksvig;
pub mod vmf;
