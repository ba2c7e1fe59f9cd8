//! Fuzz target for the KTX2 reader: `ktx2_info`, `validate_ktx2` and the chain decoders must
//! return (an error or a chain) for any input, never panic, hang or allocate without bound.
//!
//! Based on: STYLE.md §10 (every parser gets a fuzz target). Run with
//! `cargo +nightly fuzz run ktx2_reader` from `fuzz/`; seed the corpus with files written by
//! `cargo run -p mipfit-io --example sample_chain -- fuzz/corpus/ktx2_reader/a.ktx2 6 3` and with
//! `crates/mipfit-io/tests/bad/*.ktx2`. A crash becomes a file in `crates/mipfit-io/tests/bad/`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let info = mipfit_io::ktx2_info(data);
    let problems = mipfit_io::validate_ktx2(data);
    // A header that cannot be read is always a validation problem.
    if info.is_err() {
        assert!(!problems.is_empty());
    }
    if let Ok(chain) = mipfit_io::decode_chain_ktx2(data) {
        // Whatever decodes is a valid chain, and re-encodes to a valid file.
        assert!(problems.is_empty());
        assert!(mipfit_io::check_chain(&chain).is_ok());
        assert!(mipfit_io::validate_ktx2(&mipfit_io::encode_chain_ktx2(&chain)).is_empty());
    }
    // The input as the companion k file of a valid chain, and split into main + k.
    let mid = data.len() / 2;
    let _ = mipfit_io::decode_chain_ktx2_with_k(&data[..mid], &data[mid..]);
});
