//! The known-offenders file, `xtask/layout-known.txt`: what it allows ([`Known`]) and its parser.

use std::collections::{BTreeMap, BTreeSet};

/// What the known-offenders file allows.
#[derive(Debug, Default, PartialEq)]
pub(crate) struct Known {
    /// Path (from the root) → the most lines it may have.
    pub files: BTreeMap<String, usize>,
    /// Crate (or `crate/folder`) → its known cycles, each as the set of its modules.
    pub cycles: BTreeMap<String, Vec<BTreeSet<String>>>,
}

/// Parses `layout-known.txt`: `file PATH LINES` and `cycle CRATE[/FOLDER] MOD MOD …` lines, `#` comments.
pub(crate) fn parse_known(text: &str) -> Result<Known, String> {
    let mut k = Known::default();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] => {}
            ["file", path, n] => {
                let n = n.parse().map_err(|_| format!("layout-known.txt:{}: `{n}` is not a line count", i + 1))?;
                k.files.insert(path.to_string(), n);
            }
            ["cycle", krate, mods @ ..] if mods.len() >= 2 => {
                k.cycles.entry(krate.to_string()).or_default().push(mods.iter().map(|m| m.to_string()).collect());
            }
            _ => {
                return Err(format!(
                    "layout-known.txt:{}: expected `file PATH LINES` or `cycle CRATE[/FOLDER] MOD MOD…`",
                    i + 1
                ))
            }
        }
    }
    Ok(k)
}
