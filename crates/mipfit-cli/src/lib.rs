//! Library side of the `mipfit` binary: the quality table (shared by its generator, the
//! `quality_table` example, and the test that checks it).
pub mod quality;
