//! Puts the board's memory map (`memory-mps2-an386.x`, or `memory-ast1030.x` with that feature) as `memory.x` where cortex-m-rt's `link.x` finds it.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::write(
        out.join("memory.x"),
        if env::var_os("CARGO_FEATURE_AST1030").is_some() {
            &include_bytes!("memory-ast1030.x")[..]
        } else {
            &include_bytes!("memory-mps2-an386.x")[..]
        },
    )
    .expect("write memory.x");
    // Read by cortex-m-rt's link.x only with its `device` feature (the `timer` images).
    fs::write(out.join("device.x"), include_bytes!("device.x")).expect("write device.x");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory-mps2-an386.x");
    println!("cargo:rerun-if-changed=memory-ast1030.x");
    println!("cargo:rerun-if-changed=device.x");
    println!("cargo:rerun-if-changed=build.rs");
}
