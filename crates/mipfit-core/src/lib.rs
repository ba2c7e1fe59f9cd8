//! mipfit-core: the maths of non-linearly optimized MIP chains (US 7,973,799 B2). No I/O.
#![forbid(unsafe_code)]
// Small fixed-size vector maths indexes parallel arrays; index loops read like the formulas.
#![allow(clippy::needless_range_loop)]

pub mod baseline;
pub mod chain;
pub mod error;
pub mod eval;
pub mod fit;
pub mod footprint;
pub mod lobe;
pub mod procedural;
pub mod target;

pub use chain::{level_count, level_size, ChainInfo, LobeMap, ParamChain};
pub use fit::{build_chain, FitOptions, InitMode, LevelReport, Method};
pub use lobe::Lobe;
