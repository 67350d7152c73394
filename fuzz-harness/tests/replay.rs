//! Every seed of the fuzz corpus and every input in `regressions/` (crashes that fuzzing
//! found, kept after their fix) run through the harness as a test: a fix that regresses
//! panics here, in the ordinary test run, without a fuzzer.

use std::path::Path;
use svquad_fuzz_harness::{run, seeds};

#[test]
fn every_seed_keeps_the_invariants() {
    let corpus = seeds::corpus();
    assert!(corpus.len() >= 20, "{} seeds", corpus.len());
    for s in corpus {
        assert!(s.frames_decode(), "seed {} does not decode", s.name);
        run(&s.bytes);
    }
}

#[test]
fn every_web_request_seed_keeps_the_invariants() {
    for s in svquad_fuzz_harness::web::SEEDS {
        svquad_fuzz_harness::web::run(s.as_bytes());
    }
}

#[test]
fn every_past_crash_keeps_the_invariants() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("regressions");
    let mut inputs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    inputs.sort();
    assert!(!inputs.is_empty(), "no inputs in {}", dir.display());
    for path in inputs {
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if let Err(panic) = std::panic::catch_unwind(|| run(&bytes)) {
            let why = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            panic!("regressions/{name}: {why}");
        }
    }
}

#[test]
fn the_datagram_seed_decodes_only_as_datagrams() {
    let seed = seeds::corpus()
        .into_iter()
        .find(|s| s.name == "datagrams-with-false-starts")
        .expect("the datagram seed");
    let mut as_stream = seed.clone();
    as_stream.bytes[1] &= 0x7f;
    assert!(seed.frames_decode() && !as_stream.frames_decode());
}
