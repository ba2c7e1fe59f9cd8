//! Fuzz target for the KTX2 reader: `ktx2_info`, `validate_ktx2` and the chain decoders must
//! return (an error or a chain) for any input, never panic, hang or allocate without bound; the
//! typed results must agree with each other.
//!
//! Based on: STYLE.md §10 (every parser gets a fuzz target). Run with
//! `cargo +nightly fuzz run ktx2_reader` from `fuzz/`; seed the corpus with files written by
//! `cargo run -p mipfit-io --example sample_chain -- fuzz/corpus/ktx2_reader/a.ktx2 6 3` and with
//! `crates/mipfit-io/tests/bad/*.ktx2`. A crash becomes a file in `crates/mipfit-io/tests/bad/`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use mipfit_io::{Ktx2ErrorKind, ProblemId};

fuzz_target!(|data: &[u8]| {
    let info = mipfit_io::ktx2_info(data);
    let problems = mipfit_io::validate_ktx2(data);
    for p in &problems {
        // Every problem is in the catalogue, one line.
        assert!(ProblemId::ALL.contains(&p.id));
        assert!(!p.message.contains('\n'));
    }
    // A header that cannot be read is exactly one validation problem, the same check.
    if let Err(e) = &info {
        assert_eq!(problems.len(), 1);
        assert_eq!(e.problem, Some(problems[0].id));
        assert!(matches!(
            e.kind,
            Ktx2ErrorKind::Truncated | Ktx2ErrorKind::NotKtx2
        ));
    }
    match mipfit_io::decode_chain_ktx2(data) {
        Ok(chain) => {
            // Whatever decodes has no validation error, is a valid chain, and re-encodes to a
            // file without problems.
            assert!(problems.iter().all(|p| !p.is_error()));
            assert!(mipfit_io::check_chain(&chain).is_ok());
            assert!(mipfit_io::validate_ktx2(&mipfit_io::encode_chain_ktx2(&chain)).is_empty());
        }
        // A structural error names the check that failed, one of those validate_ktx2 reports.
        Err(e) if matches!(e.kind, Ktx2ErrorKind::Corrupt | Ktx2ErrorKind::Truncated) => {
            if let Some(id) = e.problem {
                assert!(problems.iter().any(|p| p.id == id));
            }
        }
        Err(_) => {}
    }
    // The input as the companion k file of a valid chain, and split into main + k.
    let mid = data.len() / 2;
    let _ = mipfit_io::decode_chain_ktx2_with_k(&data[..mid], &data[mid..]);
});
