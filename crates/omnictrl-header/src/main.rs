//! Writes the C header of `omnictrl-ffi` with cbindgen, configured by
//! `crates/omnictrl-ffi/cbindgen.toml`, as `cbindgen --config cbindgen.toml
//! --output OUT crates/omnictrl-ffi` of the same version would.
//!
//! ```text
//! cargo run -p omnictrl-header -- [OUT]     # default: crates/omnictrl-ffi/include/omnictrl.h
//! ```
//!
//! `make header` regenerates the committed header; `make header-check`
//! writes a fresh one to `target/omnictrl.h` and fails when they differ.

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let ffi = here.parent().map_or_else(|| here.join("../omnictrl-ffi"), |crates| crates.join("omnictrl-ffi"));
    let out = std::env::args_os().nth(1).map_or_else(|| ffi.join("include/omnictrl.h"), PathBuf::from);
    let config = match cbindgen::Config::from_file(ffi.join("cbindgen.toml")) {
        Ok(config) => config,
        Err(err) => {
            eprintln!("omnictrl-header: {err}");
            return ExitCode::FAILURE;
        }
    };
    match cbindgen::Builder::new().with_config(config).with_crate(&ffi).generate() {
        Ok(bindings) => {
            bindings.write_to_file(&out);
            ExitCode::SUCCESS
        }
        Err(err) => {
            eprintln!("omnictrl-header: cannot generate the header of {}: {err}", ffi.display());
            ExitCode::FAILURE
        }
    }
}
