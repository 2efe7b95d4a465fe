//! Embeds the shipped scenario files (../scenarios) in the library, so that an installed `tacit`
//! (`cargo install --path host-sim`) has them wherever it runs, checkout or not.

use std::path::{Path, PathBuf};

fn tomls(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            tomls(&p, out);
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
}

fn main() {
    let dir = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("../scenarios");
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut files = Vec::new();
    tomls(&dir, &mut files);
    files.sort();
    let mut code = String::from("/// The shipped scenario files: (path under scenarios/, text).\n");
    code += "pub static SHIPPED: &[(&str, &str)] = &[\n";
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
        let rel = f.strip_prefix(&dir).unwrap().to_string_lossy().replace('\\', "/");
        let abs = f.canonicalize().unwrap();
        code += &format!("    ({rel:?}, include_str!({:?})),\n", abs.display().to_string());
    }
    code += "];\n";
    let out = Path::new(&std::env::var("OUT_DIR").unwrap()).join("shipped.rs");
    std::fs::write(out, code).unwrap();
}
