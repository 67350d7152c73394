//! Generates the Rust bindings of the svquad MAVLink dialect.
//!
//! Pure: no git, no network, no tools other than mavlink-bindgen. The dialect XML is
//! `../svquad.xml` (one file for Rust, pymavlink and MAVSDK). Its `<include>common.xml</include>`
//! is resolved beside the XML, so the dialect and the vendored upstream definitions
//! (`mavlink-definitions/`, unchanged copies from the released `mavlink` 0.21.0 package) are first
//! copied together into `OUT_DIR/definitions/`; the bindings are written to `OUT_DIR/mod.rs` and
//! `OUT_DIR/svquad.rs`.

use std::env;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use mavlink_bindgen::XmlDefinitions;

/// The dialect, relative to this crate's manifest directory.
const DIALECT_XML: &str = "../svquad.xml";
/// The vendored upstream definitions, relative to this crate's manifest directory.
const UPSTREAM_DIR: &str = "mavlink-definitions";
/// The files that `svquad.xml` includes, directly or through another include.
const UPSTREAM_XMLS: [&str; 3] = ["common.xml", "standard.xml", "minimal.xml"];

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("svquad-dialect build script: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let manifest_dir = PathBuf::from(env_var("CARGO_MANIFEST_DIR")?);
    let out_dir = PathBuf::from(env_var("OUT_DIR")?);
    let definitions_dir = out_dir.join("definitions");
    fs::create_dir_all(&definitions_dir)
        .map_err(|e| format!("cannot create {}: {e}", definitions_dir.display()))?;

    // Only the real inputs are watched (the copies in OUT_DIR are ours), and build.rs itself.
    println!("cargo:rerun-if-changed=build.rs");
    let dialect_src = manifest_dir.join(DIALECT_XML);
    let dialect_copy = copy_input(&dialect_src, &definitions_dir)?;
    for name in UPSTREAM_XMLS {
        copy_input(
            &manifest_dir.join(UPSTREAM_DIR).join(name),
            &definitions_dir,
        )?;
    }

    mavlink_bindgen::generate(XmlDefinitions::Files(vec![dialect_copy]), &out_dir)
        .map_err(|e| format!("mavlink-bindgen failed on {}: {e}", dialect_src.display()))?;
    Ok(())
}

/// Copies `src` into `dir` under its own file name, registers it with cargo as an input, and
/// returns the path of the copy.
fn copy_input(src: &Path, dir: &Path) -> Result<PathBuf, String> {
    println!("cargo:rerun-if-changed={}", src.display());
    let name = src
        .file_name()
        .ok_or_else(|| format!("{} has no file name", src.display()))?;
    let dst = dir.join(name);
    fs::copy(src, &dst)
        .map_err(|e| format!("cannot copy {} to {}: {e}", src.display(), dst.display()))?;
    Ok(dst)
}

fn env_var(name: &str) -> Result<String, String> {
    env::var(name).map_err(|e| format!("{name} is not set by cargo: {e}"))
}
