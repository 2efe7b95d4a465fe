//! The import cycles of a graph (Tarjan's strongly connected components), and the ones of every
//! crate and module folder that the known-offenders file does not cover.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use super::graph::graphs;
use super::known::Known;
use super::CRATES;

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
