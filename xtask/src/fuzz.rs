//! `cargo xtask fuzz`: the coverage-guided fuzz targets in `fuzz/` (cargo fuzz, libFuzzer).
//!
//! `--runs N` (default 200,000 per target) with a fixed `--seed` gives the short, repeatable pass
//! CI runs; `--seconds S` fuzzes each target for S seconds instead. A crash stops with the input
//! saved under `fuzz/artifacts/<target>/` and a non-zero exit.

use crate::{root, run, Result};
use std::process::Command;

const TARGETS: [&str; 2] = ["frames", "controllers"];

fn has_cargo_fuzz() -> bool {
    Command::new("cargo").args(["fuzz", "--version"]).output().map(|o| o.status.success()).unwrap_or(false)
}

pub(crate) fn fuzz(args: &[String]) -> Result {
    let value = |flag: &str| args.windows(2).find(|w| w[0] == flag).map(|w| w[1].clone());
    let seed = value("--seed").unwrap_or_else(|| "1".into());
    let limit = match (value("--seconds"), value("--runs")) {
        (Some(s), _) => format!("-max_total_time={s}"),
        (None, Some(n)) => format!("-runs={n}"),
        (None, None) => "-runs=200000".to_string(),
    };
    if !has_cargo_fuzz() {
        let mut c = Command::new("cargo");
        c.args(["install", "cargo-fuzz", "--locked"]);
        run("cargo install cargo-fuzz", c)?;
    }
    let dir = root().join("fuzz");
    for t in TARGETS {
        let mut c = Command::new("cargo");
        // `-s none`: libFuzzer's coverage without a sanitizer, which needs no nightly compiler; the
        // targets check their invariants with assertions. RUSTC_BOOTSTRAP lets cargo fuzz's flags
        // through a stable compiler.
        c.current_dir(&dir)
            .env("RUSTC_BOOTSTRAP", "1")
            .args(["fuzz", "run", "-s", "none", "--release", t, "--"])
            .arg(format!("-seed={seed}"))
            .arg(&limit)
            .arg("-max_len=2048");
        run(&format!("fuzz {t} (seed {seed}, {limit})"), c)?;
    }
    Ok(())
}
