//! The whole inbound path of one vehicle: bytes → decoder → node → steps, from one of four
//! start states (see `svquad_fuzz_harness` for the input layout and the invariants checked).
//!
//! `inbound --gen-corpus DIR [--dict FILE]` writes the seed corpus (and the dictionary)
//! instead of fuzzing.
#![no_main]

libfuzzer_sys::fuzz_target!(
    init: {
        if let Some(code) = svquad_fuzz_harness::gen_corpus_from_args() {
            std::process::exit(code);
        }
    },
    |data: &[u8]| svquad_fuzz_harness::run(data)
);
