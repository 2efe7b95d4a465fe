//! `cargo xtask layout`: the guard that keeps the house built. It fails on
//! - a Rust source file over [`MAX_LINES`] lines, and
//! - an import cycle between the top-level modules (the folders and files under `src/`) of a crate,
//!
//! except for what `xtask/layout-known.txt` lists: the files and cycles that were there when the
//! guard came, each to be removed, never added to. A listed file may shrink but not grow past its
//! recorded length; a listed cycle may lose members but not gain any. So nothing new gets past it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The longest a source file may be (a file is split by concept well before this, at ~500).
pub(crate) const MAX_LINES: usize = 600;

/// The crates whose `src/` folder is scanned for cycles, and every folder scanned for long files.
const CRATES: [&str; 7] =
    ["controllers", "firmware-core", "host-sim", "boards/mps2-an386", "boards/nucleo-f446re", "python", "xtask"];
/// Folders of test and example sources, scanned for long files only.
const OTHER: [&str; 5] =
    ["tests", "host-sim/tests", "controllers/tests", "firmware-core/tests", "controllers/examples"];

/// What the known-offenders file allows.
#[derive(Debug, Default, PartialEq)]
pub(crate) struct Known {
    /// Path (from the root) → the most lines it may have.
    pub files: BTreeMap<String, usize>,
    /// Crate → its known cycles, each as the set of its top-level modules.
    pub cycles: BTreeMap<String, Vec<BTreeSet<String>>>,
}

/// Parses `layout-known.txt`: `file PATH LINES` and `cycle CRATE MOD MOD …` lines, `#` comments.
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
                return Err(format!("layout-known.txt:{}: expected `file PATH LINES` or `cycle CRATE MOD MOD…`", i + 1))
            }
        }
    }
    Ok(k)
}

/// Every `.rs` file under `dir`, `target/` folders left out.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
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

/// The files over their limit, as messages.
pub(crate) fn long_files(root: &Path, known: &Known) -> Vec<String> {
    let mut files = Vec::new();
    for d in CRATES.iter().map(|c| format!("{c}/src")).chain(OTHER.iter().map(|s| s.to_string())) {
        rust_files(&root.join(d), &mut files);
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

/// The top-level module a `crate::` path names, from the text after `crate::`.
fn top(path: &str) -> &str {
    path.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).next().unwrap_or("")
}

/// The import graph between the top-level modules of the crate at `src`: module → the modules it
/// names through `crate::…` (comments and doc links count: a doc link is a dependency of the text).
pub(crate) fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeSet<String> = std::fs::read_dir(src)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let p = e.path();
            let name = p.file_stem()?.to_string_lossy().into_owned();
            (p.is_dir() || p.extension().is_some_and(|x| x == "rs")).then_some(name)
        })
        .filter(|m| m != "lib" && m != "main" && m != "bin")
        .collect();
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(src).unwrap_or(&f);
        let Some(first) = rel.components().next() else { continue };
        let from =
            Path::new(first.as_os_str()).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        if !modules.contains(&from) {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap_or_default();
        for (i, _) in text.match_indices("crate::") {
            let to = top(&text[i + "crate::".len()..]);
            if to != from && modules.contains(to) {
                g.entry(from.clone()).or_default().insert(to.to_string());
            }
        }
    }
    g
}

/// The strongly connected components of more than one module (Tarjan's algorithm).
pub(crate) fn cycles(g: &BTreeMap<String, BTreeSet<String>>) -> Vec<BTreeSet<String>> {
    struct T<'a> {
        g: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        next: usize,
        out: Vec<BTreeSet<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        t.index.insert(v, t.next);
        t.low.insert(v, t.next);
        t.next += 1;
        t.stack.push(v);
        t.on.insert(v);
        if let Some(ws) = t.g.get(v) {
            for w in ws {
                if !t.index.contains_key(w.as_str()) {
                    visit(t, w);
                    let lw = t.low[w.as_str()];
                    let lv = t.low[v];
                    t.low.insert(v, lv.min(lw));
                } else if t.on.contains(w.as_str()) {
                    let iw = t.index[w.as_str()];
                    let lv = t.low[v];
                    t.low.insert(v, lv.min(iw));
                }
            }
        }
        if t.low[v] == t.index[v] {
            let mut scc = BTreeSet::new();
            while let Some(w) = t.stack.pop() {
                t.on.remove(w);
                scc.insert(w.to_string());
                if w == v {
                    break;
                }
            }
            if scc.len() > 1 {
                t.out.push(scc);
            }
        }
    }
    let mut t =
        T { g, index: BTreeMap::new(), low: BTreeMap::new(), stack: vec![], on: BTreeSet::new(), next: 0, out: vec![] };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

/// The cycles of every crate not covered by a known one, as messages.
pub(crate) fn new_cycles(root: &Path, known: &Known) -> Vec<String> {
    let mut bad = Vec::new();
    for krate in CRATES {
        let allowed = known.cycles.get(krate).cloned().unwrap_or_default();
        for c in cycles(&graph(&root.join(krate).join("src"))) {
            if !allowed.iter().any(|a| c.is_subset(a)) {
                let names: Vec<&str> = c.iter().map(String::as_str).collect();
                bad.push(format!("{krate}: an import cycle among its modules {}", names.join(" ⇄ ")));
            }
        }
    }
    bad
}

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

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(files: &[(&str, String)]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("xtask-layout-{}-{}", std::process::id(), files.len()));
        let _ = std::fs::remove_dir_all(&dir);
        for (p, text) in files {
            let p = dir.join(p);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
        dir
    }

    #[test]
    fn a_new_long_file_fails_and_a_known_one_may_only_shrink() {
        let long = "fn f() {}\n".repeat(MAX_LINES + 1);
        let root = tree(&[("host-sim/src/big.rs", long.clone()), ("host-sim/src/lib.rs", "mod big;\n".into())]);
        let none = Known::default();
        assert_eq!(long_files(&root, &none).len(), 1, "{:?}", long_files(&root, &none));
        let known = parse_known(&format!("file host-sim/src/big.rs {}\n", MAX_LINES + 1)).unwrap();
        assert!(long_files(&root, &known).is_empty());
        let shrunk = parse_known(&format!("file host-sim/src/big.rs {}\n", MAX_LINES)).unwrap();
        assert_eq!(long_files(&root, &shrunk).len(), 1, "grown past its record");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_new_import_cycle_fails_and_a_known_one_may_not_grow() {
        let root = tree(&[
            ("controllers/src/lib.rs", "pub mod a; pub mod b; pub mod c;\n".into()),
            ("controllers/src/a.rs", "use crate::b::X;\n".into()),
            ("controllers/src/b/mod.rs", "use crate::a::Y; // and a doc link [`crate::c`]\n".into()),
            ("controllers/src/c.rs", "pub struct Z;\n".into()),
        ]);
        let g = graph(&root.join("controllers/src"));
        assert_eq!(cycles(&g), vec![["a", "b"].iter().map(|s| s.to_string()).collect::<BTreeSet<_>>()]);
        assert_eq!(new_cycles(&root, &Known::default()).len(), 1);
        let known = parse_known("cycle controllers a b\n").unwrap();
        assert!(new_cycles(&root, &known).is_empty());
        // c joins the cycle: a known cycle that grows fails.
        std::fs::write(root.join("controllers/src/c.rs"), "use crate::a::Y;\n").unwrap();
        std::fs::write(root.join("controllers/src/a.rs"), "use crate::b::X; use crate::c::Z;\n").unwrap();
        assert_eq!(new_cycles(&root, &known).len(), 1, "{:?}", cycles(&graph(&root.join("controllers/src"))));
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn the_known_file_is_read_strictly() {
        assert!(parse_known("file a.rs many\n").is_err());
        assert!(parse_known("cycle host-sim output\n").is_err(), "a cycle needs two modules");
        assert!(parse_known("# a comment\n\nfile a.rs 700 # why\n").is_ok());
    }
}
