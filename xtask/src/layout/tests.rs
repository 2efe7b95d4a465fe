//! The guard's tests: long files, cycles at the top and in module folders (and in a binary),
//! `use`-tree expansion, and the strict reading of the known-offenders file.

use std::collections::BTreeSet;
use std::path::PathBuf;

use super::cycles::{cycles, new_cycles};
use super::files::long_files;
use super::graph::{graph, graphs, paths, ModPath};
use super::known::{parse_known, Known};
use super::MAX_LINES;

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
fn a_long_python_file_fails_but_not_one_in_a_venv_or_target() {
    let long = "x = 1\n".repeat(MAX_LINES + 1);
    let root = tree(
        "python",
        &[
            ("clients/python/tacit_client/big.py", long.clone()),
            ("clients/python/tacit_client/small.py", "x = 1\n".into()),
            ("tests/python/test_big.py", long.clone()),
            ("tools/.venv/lib/site.py", long.clone()),
            ("sims/venv/lib/site.py", long.clone()),
            ("python/target/wheels/gen.py", long.clone()),
            ("clients/python/__pycache__/big.py", long.clone()),
            ("docs/far.py", long.clone()),
        ],
    );
    let mut bad = long_files(&root, &Known::default());
    bad.sort();
    assert_eq!(bad.len(), 2, "{bad:?}");
    assert!(bad[0].starts_with("clients/python/tacit_client/big.py: "), "{bad:?}");
    assert!(bad[1].starts_with("tests/python/test_big.py: "), "{bad:?}");
    let known = parse_known(&format!("file clients/python/tacit_client/big.py {}\n", MAX_LINES + 1)).unwrap();
    assert_eq!(long_files(&root, &known).len(), 1, "a known long .py file passes like a .rs one");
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
