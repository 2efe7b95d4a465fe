//! The module-graph scan: the `crate::`, `self::` and `super::` paths each file names (`use`
//! trees expanded, inline `mod`s followed), resolved into the import graph between the sibling
//! modules of every module folder of a crate.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use super::files::rust_files;

/// A module path from the crate root (`["report", "thesis"]` for `crate::report::thesis`).
pub(super) type ModPath = Vec<String>;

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
pub(super) fn paths(s: &str) -> Vec<ModPath> {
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
