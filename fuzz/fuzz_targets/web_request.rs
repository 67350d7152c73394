//! The live view's requests: bytes → the page's JSON request → its MAVLink message → a vehicle
//! (see `svquad_fuzz_harness::web`).
//!
//! `web_request --gen-corpus DIR` writes the seed requests instead of fuzzing.
#![no_main]

libfuzzer_sys::fuzz_target!(
    init: {
        let args: Vec<String> = std::env::args().collect();
        if let Some(i) = args.iter().position(|a| a == "--gen-corpus") {
            let dir = std::path::Path::new(&args[i + 1]);
            std::fs::create_dir_all(dir).expect("the corpus directory");
            for (k, s) in svquad_fuzz_harness::web::SEEDS.iter().enumerate() {
                std::fs::write(dir.join(format!("seed-{k:02}.json")), s).expect("a seed file");
            }
            std::process::exit(0);
        }
    },
    |data: &[u8]| svquad_fuzz_harness::web::run(data)
);
