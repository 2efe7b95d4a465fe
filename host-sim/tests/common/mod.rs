//! Helpers shared by the CLI tests that run the `tacit` binary.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `tacit` binary this package builds.
pub fn tacit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tacit"))
}

/// The shipped scenarios.
pub fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

/// A fresh, empty folder of this test process, `tacit-<tag>-<name>-<pid>`.
pub fn temp_dir(tag: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacit-{tag}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A shipped file with each `(from, to)` replaced once, written into `dir` as `name`.
pub fn edited(dir: &Path, shipped: &str, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(scenarios().join(shipped)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{shipped} lacks `{from}`");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// What a run printed, for an assertion's message.
pub fn said(o: &Output) -> String {
    format!("stdout:\n{}\nstderr:\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A1 shortened to 2 s, so the test is quick.
pub fn short_a1(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(scenarios().join("mobile/a1-follower-manoeuvres.toml")).unwrap();
    let text = text.replace("duration_s = 25.0", "duration_s = 2.0");
    assert!(text.contains("duration_s = 2.0"));
    let p = dir.join("a1-short.toml");
    std::fs::write(&p, text).unwrap();
    p
}
