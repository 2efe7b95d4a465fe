//! `cargo xtask layout`: the guard that keeps the house built. It fails on
//! - a Rust source file over [`MAX_LINES`] lines, and
//! - an import cycle between the top-level modules (the folders and files under `src/`) of a crate,
//!   or between the sibling modules of any module folder in it (`report/beyond_sections.rs` ⇄
//!   `report/thesis.rs`, through `crate::`, `self::` or `super::` paths),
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

/// A module path from the crate root (`["report", "thesis"]` for `crate::report::thesis`).
type ModPath = Vec<String>;

/// The import graphs of one crate: for `src/` and every module folder under it, the graph between
/// that folder's modules (its `.rs` files but `mod.rs`, and its sub-folders), keyed by the folder
/// from `src/` (`""` for `src/` itself). `src/bin/NAME/` folders are crates of their own and are
/// keyed `bin/NAME`, their sub-folders `bin/NAME/…`.
pub(crate) fn graphs(src: &Path) -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let mut out = BTreeMap::new();
    crate_graphs(src, "", true, &mut out);
    if let Ok(entries) = std::fs::read_dir(src.join("bin")) {
        let mut bins: Vec<PathBuf> = entries.flatten().map(|e| e.path()).filter(|p| p.is_dir()).collect();
        bins.sort();
        for b in bins {
            let name = b.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            crate_graphs(&b, &format!("bin/{name}/"), false, &mut out);
        }
    }
    out
}

/// The import graph between the top-level modules of the crate at `src` (the `""` entry of [`graphs`]).
#[cfg(test)]
pub(crate) fn graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    graphs(src).remove("").unwrap_or_default()
}

/// The modules of `dir`: its `.rs` files (but `mod.rs`, and `lib.rs`, `main.rs` at a crate root) and
/// its sub-folders (but `bin/` at the library root and `target/`).
fn children(dir: &Path, crate_root: bool, lib_root: bool) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let p = e.path();
            let name = p.file_stem()?.to_string_lossy().into_owned();
            (p.is_dir() || p.extension().is_some_and(|x| x == "rs")).then_some(name)
        })
        .filter(|m| m != "mod" && m != "target")
        .filter(|m| !crate_root || (m != "lib" && m != "main"))
        .filter(|m| !lib_root || m != "bin")
        .collect()
}

/// Fills `out` with the graphs of the crate rooted at `root` (`src/` or `src/bin/NAME/`), keys
/// prefixed with `key`: each file's `crate::`, `self::` and `super::` paths (`{…}` groups expanded;
/// comments and doc links count: a doc link is a dependency of the text) are resolved from the
/// file's module, and a path into a sibling of the folder module holding the file is an edge.
fn crate_graphs(
    root: &Path,
    key: &str,
    lib_root: bool,
    out: &mut BTreeMap<String, BTreeMap<String, BTreeSet<String>>>,
) {
    let mut files = Vec::new();
    rust_files(root, &mut files);
    files.sort();
    // Each file's module path and the absolute paths it names.
    let mut named: Vec<(ModPath, Vec<ModPath>)> = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(root).unwrap_or(f);
        let mut m: ModPath =
            rel.parent().into_iter().flat_map(|p| p.iter()).map(|c| c.to_string_lossy().into_owned()).collect();
        if lib_root && m.first().is_some_and(|c| c == "bin") {
            continue;
        }
        let stem = rel.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let is_root = m.is_empty() && (stem == "lib" || stem == "main");
        if stem != "mod" && !is_root {
            m.push(stem);
        }
        let text = std::fs::read_to_string(f).unwrap_or_default();
        named.push((m.clone(), mentions(&text, &m)));
    }
    let mut dirs = vec![root.to_path_buf()];
    let mut i = 0;
    while i < dirs.len() {
        let d = dirs[i].clone();
        i += 1;
        let rel: ModPath =
            d.strip_prefix(root).unwrap_or(&d).iter().map(|c| c.to_string_lossy().into_owned()).collect();
        let mods = children(&d, rel.is_empty(), lib_root && rel.is_empty());
        for m in &mods {
            if d.join(m).is_dir() {
                dirs.push(d.join(m));
            }
        }
        let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (m, paths) in &named {
            let Some(from) = m.get(rel.len()).filter(|c| m.starts_with(&rel) && mods.contains(*c)) else { continue };
            for p in paths {
                if let Some(to) = p.get(rel.len()).filter(|c| p.starts_with(&rel) && mods.contains(*c) && *c != from) {
                    g.entry(from.clone()).or_default().insert(to.clone());
                }
            }
        }
        out.insert(format!("{key}{}", rel.join("/")).trim_end_matches('/').to_string(), g);
    }
}

/// The absolute module paths a file of module `m` names through `crate::`, `self::` and `super::`.
/// An inline `mod NAME {` (a `mod tests`) shifts what `self` and `super` mean inside it.
fn mentions(text: &str, m: &[String]) -> Vec<ModPath> {
    let inline = inline_modules(text);
    let b = text.as_bytes();
    let ident = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    let mut out = Vec::new();
    for start in ["crate::", "self::", "super::"] {
        for (i, _) in text.match_indices(start) {
            if i > 0 && (ident(b[i - 1]) || b[i - 1] == b':') {
                continue;
            }
            let mut here: ModPath = m.to_vec();
            here.extend(inline.iter().filter(|(a, z, _)| *a <= i && i < *z).map(|(_, _, n)| n.clone()));
            for p in paths(&text[i..]) {
                let mut abs = here.clone();
                let mut segs = p.into_iter().peekable();
                match segs.peek().map(String::as_str) {
                    Some("crate") => {
                        abs.clear();
                        segs.next();
                    }
                    Some("self") => {
                        segs.next();
                    }
                    _ => {}
                }
                while segs.peek().is_some_and(|s| s == "super") {
                    segs.next();
                    abs.pop();
                }
                abs.extend(segs.filter(|s| s != "self"));
                out.push(abs);
            }
        }
    }
    out
}

/// The inline modules of a file: (start, end, name) byte ranges of `mod NAME { … }` bodies.
/// Braces in strings, character literals and `//` comments are not counted.
fn inline_modules(text: &str) -> Vec<(usize, usize, String)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut open: Vec<(usize, usize, String)> = Vec::new(); // (depth, start, name)
    let (mut depth, mut i) = (0usize, 0usize);
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
            }
            b'\'' if b.get(i + 2) == Some(&b'\'') => i += 2,
            b'{' => {
                let before = text[..i].trim_end();
                let name: String = before
                    .chars()
                    .rev()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev()
                    .collect();
                let kw = before[..before.len() - name.len()].trim_end();
                if !name.is_empty()
                    && kw.ends_with("mod")
                    && !kw[..kw.len() - 3].ends_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
                {
                    open.push((depth, i, name));
                }
                depth += 1;
            }
            b'}' => {
                depth = depth.saturating_sub(1);
                if open.last().is_some_and(|(d, _, _)| *d == depth) {
                    let (_, a, n) = open.pop().unwrap();
                    out.push((a, i, n));
                }
            }
            _ => {}
        }
        i += 1;
    }
    out
}

/// The paths of a `use` tree or a path at the start of `s` (`crate::a::{b, c::D}` gives
/// `crate::a::b` and `crate::a::c::D`), each as its segments; `as` renames and `*` are dropped.
fn paths(s: &str) -> Vec<ModPath> {
    fn tree(s: &[u8], i: &mut usize, prefix: &ModPath, out: &mut Vec<ModPath>) {
        let skip = |i: &mut usize| {
            while *i < s.len() && s[*i].is_ascii_whitespace() {
                *i += 1;
            }
        };
        let mut p = prefix.clone();
        loop {
            skip(i);
            if s.get(*i) == Some(&b'{') {
                *i += 1;
                loop {
                    tree(s, i, &p, out);
                    skip(i);
                    match s.get(*i) {
                        Some(b',') => *i += 1,
                        Some(b'}') => {
                            *i += 1;
                            return;
                        }
                        _ => return,
                    }
                    skip(i);
                    if s.get(*i) == Some(&b'}') {
                        *i += 1;
                        return;
                    }
                }
            }
            let a = *i;
            while *i < s.len() && (s[*i].is_ascii_alphanumeric() || s[*i] == b'_') {
                *i += 1;
            }
            if a == *i {
                break;
            }
            p.push(String::from_utf8_lossy(&s[a..*i]).into_owned());
            if s[*i..].starts_with(b"::") {
                *i += 2;
            } else {
                break;
            }
        }
        skip(i);
        if s[*i..].starts_with(b"as ") {
            *i += 3;
            skip(i);
            while *i < s.len() && (s[*i].is_ascii_alphanumeric() || s[*i] == b'_') {
                *i += 1;
            }
        }
        if p.len() > prefix.len() {
            out.push(p);
        }
    }
    let mut out = Vec::new();
    tree(s.as_bytes(), &mut 0, &Vec::new(), &mut out);
    out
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

/// The cycles of every crate and every module folder in it not covered by a known one, as
/// messages. A crate's top-level cycles are known under its name (`host-sim`), a folder's under the
/// crate and the folder (`host-sim/report`, `host-sim/bin/tacit`).
pub(crate) fn new_cycles(root: &Path, known: &Known) -> Vec<String> {
    let mut bad = Vec::new();
    for krate in CRATES {
        for (folder, g) in graphs(&root.join(krate).join("src")) {
            let key = if folder.is_empty() { krate.to_string() } else { format!("{krate}/{folder}") };
            let allowed = known.cycles.get(&key).cloned().unwrap_or_default();
            for c in cycles(&g) {
                if !allowed.iter().any(|a| c.is_subset(a)) {
                    let names: Vec<&str> = c.iter().map(String::as_str).collect();
                    let whose = if folder.is_empty() {
                        "its modules".to_string()
                    } else {
                        format!("the modules of {krate}/src/{folder}/")
                    };
                    bad.push(format!("{key}: an import cycle among {whose} {}", names.join(" ⇄ ")));
                }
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

    fn tree(name: &str, files: &[(&str, String)]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("xtask-layout-{}-{name}", std::process::id()));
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
        let root = tree("long", &[("host-sim/src/big.rs", long.clone()), ("host-sim/src/lib.rs", "mod big;\n".into())]);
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
        let root = tree(
            "top",
            &[
                ("controllers/src/lib.rs", "pub mod a; pub mod b; pub mod c;\n".into()),
                ("controllers/src/a.rs", "use crate::b::X;\n".into()),
                ("controllers/src/b/mod.rs", "use crate::a::Y; // and a doc link [`crate::c`]\n".into()),
                ("controllers/src/c.rs", "pub struct Z;\n".into()),
            ],
        );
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
    fn a_new_cycle_between_sibling_modules_of_a_folder_fails_and_names_the_folder() {
        let root = tree(
            "nested",
            &[
                ("host-sim/src/lib.rs", "pub mod report; pub mod output;\n".into()),
                ("host-sim/src/output.rs", "pub struct O;\n".into()),
                ("host-sim/src/report/mod.rs", "mod beyond_sections; mod thesis; mod html;\n".into()),
                ("host-sim/src/report/beyond_sections.rs", "use super::thesis::{ThesisRuns, TRACKING};\n".into()),
                // Through a brace group of the absolute path; `super::` inside `mod tests` is thesis.
                (
                    "host-sim/src/report/thesis.rs",
                    "use crate::{output::O, report::{beyond_sections::f}};\n\
                     #[cfg(test)]\nmod tests {\n    fn g() { let _ = \"}\"; }\n    use super::html;\n}\n"
                        .into(),
                ),
                ("host-sim/src/report/html.rs", "pub fn esc() {}\n".into()),
            ],
        );
        let g = &graphs(&root.join("host-sim/src"))["report"];
        let set = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<BTreeSet<_>>();
        assert_eq!(g["thesis"], set(&["beyond_sections"]), "{g:?}");
        assert_eq!(g["beyond_sections"], set(&["thesis"]));
        assert!(cycles(&graph(&root.join("host-sim/src"))).is_empty(), "report → output is no cycle at the top");
        let bad = new_cycles(&root, &Known::default());
        assert_eq!(bad.len(), 1, "{bad:?}");
        assert!(bad[0].starts_with("host-sim/report:") && bad[0].contains("host-sim/src/report/"), "{bad:?}");
        assert!(bad[0].contains("beyond_sections ⇄ thesis"), "{bad:?}");
        // Known under the folder, not under the crate.
        assert_eq!(new_cycles(&root, &parse_known("cycle host-sim beyond_sections thesis\n").unwrap()).len(), 1);
        let known = parse_known("cycle host-sim/report beyond_sections thesis\n").unwrap();
        assert!(new_cycles(&root, &known).is_empty());
        // html joins it: the known cycle grew.
        std::fs::write(root.join("host-sim/src/report/html.rs"), "use super::beyond_sections::X;\n").unwrap();
        std::fs::write(root.join("host-sim/src/report/beyond_sections.rs"), "use super::{thesis::T, html::esc};\n")
            .unwrap();
        assert_eq!(new_cycles(&root, &known).len(), 1);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_cycle_deeper_down_and_in_a_binary_is_found() {
        let root = tree(
            "deep",
            &[
                ("host-sim/src/lib.rs", "pub mod arms;\n".into()),
                ("host-sim/src/arms/mod.rs", "pub mod chain;\n".into()),
                ("host-sim/src/arms/chain/mod.rs", "mod a; mod b;\n".into()),
                ("host-sim/src/arms/chain/a.rs", "use super::b::X;\n".into()),
                ("host-sim/src/arms/chain/b.rs", "use crate::arms::chain::a::Y;\n".into()),
                ("host-sim/src/bin/tacit/main.rs", "mod cli; mod run;\n".into()),
                ("host-sim/src/bin/tacit/cli.rs", "use crate::run::R;\n".into()),
                ("host-sim/src/bin/tacit/run.rs", "use crate::cli::C;\n".into()),
            ],
        );
        let mut bad = new_cycles(&root, &Known::default());
        bad.sort();
        assert_eq!(bad.len(), 2, "{bad:?}");
        assert!(bad[0].starts_with("host-sim/arms/chain: ") && bad[0].contains("a ⇄ b"), "{bad:?}");
        assert!(bad[1].starts_with("host-sim/bin/tacit: ") && bad[1].contains("cli ⇄ run"), "{bad:?}");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn use_trees_are_expanded() {
        let p = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<ModPath>();
        assert_eq!(
            paths("crate::a::{b, c::{D as E, self}, *};"),
            vec![p(&["crate", "a", "b"]), p(&["crate", "a", "c", "D"]), p(&["crate", "a", "c", "self"])]
        );
        assert_eq!(paths("super::super::x(1)"), vec![p(&["super", "super", "x"])]);
    }

    #[test]
    fn the_known_file_is_read_strictly() {
        assert!(parse_known("file a.rs many\n").is_err());
        assert!(parse_known("cycle host-sim output\n").is_err(), "a cycle needs two modules");
        assert!(parse_known("# a comment\n\nfile a.rs 700 # why\n").is_ok());
    }
}
