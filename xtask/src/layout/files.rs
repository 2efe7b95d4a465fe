//! The source files the guard scans for length (Rust, and Python), and the ones over their limit.

use std::path::{Path, PathBuf};

use super::known::Known;
use super::{CRATES, MAX_LINES, OTHER, PYTHON};

/// Every `.rs` file under `dir`, `target/` folders left out.
pub(super) fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "target") {
                rust_files(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Folders a Python walk does not enter: build output and virtual environments.
const NOT_PYTHON_SOURCES: [&str; 4] = ["target", ".venv", "venv", "__pycache__"];

/// Every `.py` file under `dir`, [`NOT_PYTHON_SOURCES`] folders left out.
pub(super) fn python_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| !NOT_PYTHON_SOURCES.iter().any(|x| n == *x)) {
                python_files(&p, out);
            }
        } else if p.extension().is_some_and(|x| x == "py") {
            out.push(p);
        }
    }
}

/// The files over their limit, as messages.
pub(crate) fn long_files(root: &Path, known: &Known) -> Vec<String> {
    let mut files = Vec::new();
    for d in CRATES.iter().map(|c| format!("{c}/src")).chain(OTHER.iter().map(|s| s.to_string())) {
        rust_files(&root.join(d), &mut files);
    }
    for d in PYTHON {
        python_files(&root.join(d), &mut files);
    }
    files.sort();
    files.dedup();
    let mut bad = Vec::new();
    for f in files {
        let rel = f.strip_prefix(root).unwrap_or(&f).to_string_lossy().replace('\\', "/");
        let n = std::fs::read_to_string(&f).map(|s| s.lines().count()).unwrap_or(0);
        match known.files.get(&rel) {
            Some(&max) if n > max => {
                bad.push(format!("{rel}: {n} lines, more than the {max} it had (a known long file may only shrink)"))
            }
            None if n > MAX_LINES => bad.push(format!("{rel}: {n} lines, over {MAX_LINES}: split it by concept")),
            _ => {}
        }
    }
    bad
}
