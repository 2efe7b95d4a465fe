//! `cargo xtask layout`: the guard that keeps the house built. It fails on
//! - a Rust or Python source file over [`MAX_LINES`] lines, and
//! - an import cycle between the top-level modules (the folders and files under `src/`) of a crate,
//!   or between the sibling modules of any module folder in it (`report/beyond_sections.rs` ⇄
//!   `report/thesis.rs`, through `crate::`, `self::` or `super::` paths),
//!
//! except for what `xtask/layout-known.txt` lists: the files and cycles that were there when the
//! guard came, each to be removed, never added to. A listed file may shrink but not grow past its
//! recorded length; a listed cycle may lose members but not gain any. So nothing new gets past it.
//!
//! Its parts: [`known`] reads the known-offenders file, [`files`] finds the sources and the long
//! ones, [`graph`] scans a crate's module graphs, [`cycles`] finds their cycles (Tarjan), and
//! `tests` holds the guard's tests.

mod cycles;
mod files;
mod graph;
mod known;
#[cfg(test)]
mod tests;

use cycles::new_cycles;
use files::long_files;
use known::parse_known;

/// The longest a source file may be (a file is split by concept well before this, at ~500).
pub(crate) const MAX_LINES: usize = 600;

/// The crates whose `src/` folder is scanned for cycles, and every folder scanned for long files.
const CRATES: [&str; 7] =
    ["controllers", "firmware-core", "host-sim", "boards/mps2-an386", "boards/nucleo-f446re", "python", "xtask"];
/// Folders of test and example sources, scanned for long files only.
const OTHER: [&str; 5] =
    ["tests", "host-sim/tests", "controllers/tests", "firmware-core/tests", "controllers/examples"];
/// Folders of Python sources (`*.py`), scanned for long files only, with the same limit.
const PYTHON: [&str; 5] = ["clients", "python", "sims", "tests/python", "tools"];

/// The guard: long files and cycles beyond `xtask/layout-known.txt`.
pub(crate) fn check() -> crate::Result {
    let root = crate::root();
    let path = root.join("xtask/layout-known.txt");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let known = parse_known(&text)?;
    let mut bad = long_files(&root, &known);
    bad.extend(new_cycles(&root, &known));
    if bad.is_empty() {
        eprintln!("layout: no source file over {MAX_LINES} lines and no import cycle beyond xtask/layout-known.txt");
        Ok(())
    } else {
        Err(format!("layout:\n  {}", bad.join("\n  ")))
    }
}
