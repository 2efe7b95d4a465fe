//! `cargo xtask book`: the user guide (`book/`, mdBook) built into `book/book`, then every relative
//! link and `#anchor` of the generated HTML checked (mdBook itself does not fail on a broken link),
//! and every relative link of `README.md` (into the guide's sources) checked to name a file.
//!
//! mdBook is not in Debian, so this installs the pinned version from crates.io with
//! `cargo install` when the `mdbook` found is missing or another version.

mod links;

use crate::{root, run, Result};
use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

/// The mdBook release the guide is built with (`cargo install mdbook --version` this).
pub(crate) const MDBOOK_VERSION: &str = "0.4.52";

/// The `mdbook` binary: on the PATH, else cargo's install folder (`$CARGO_HOME/bin`, `~/.cargo/bin`).
fn mdbook_candidates() -> Vec<PathBuf> {
    let mut c = vec![PathBuf::from("mdbook")];
    if let Some(home) = std::env::var_os("CARGO_HOME") {
        c.push(PathBuf::from(home).join("bin").join("mdbook"));
    }
    if let Some(home) = std::env::var_os("HOME") {
        c.push(PathBuf::from(home).join(".cargo").join("bin").join("mdbook"));
    }
    c
}

/// The first candidate that runs and says it is [`MDBOOK_VERSION`].
fn pinned_mdbook() -> Option<PathBuf> {
    let want = format!("mdbook v{MDBOOK_VERSION}");
    mdbook_candidates().into_iter().find(|bin| {
        Command::new(bin)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).trim() == want)
    })
}

fn ensure_mdbook() -> Result<PathBuf> {
    if let Some(bin) = pinned_mdbook() {
        return Ok(bin);
    }
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.args(["install", "mdbook", "--locked", "--no-default-features", "--version", MDBOOK_VERSION]);
    let start = Instant::now();
    run(&format!("cargo install mdbook --version {MDBOOK_VERSION}"), c)?;
    eprintln!("installed mdbook {MDBOOK_VERSION} in {:.0} s", start.elapsed().as_secs_f64());
    pinned_mdbook()
        .ok_or_else(|| format!("cargo install put no `mdbook` v{MDBOOK_VERSION} on the PATH or in ~/.cargo/bin"))
}

/// Builds the guide and checks its links; the error lists every broken one.
pub(crate) fn build() -> Result {
    let mdbook = ensure_mdbook()?;
    let book = root().join("book");
    let out = book.join("book");
    let mut c = Command::new(&mdbook);
    c.current_dir(root()).arg("build").arg(&book);
    run("mdbook build book", c)?;
    eprintln!("\n==> the guide's links ({})", out.display());
    let (pages, links) = links::check_dir(&out)?;
    eprintln!("{links} relative links and anchors in {pages} pages, all resolve");
    let readme = links::check_readme(&root())?;
    eprintln!("{readme} relative links in README.md, all name a file");
    Ok(())
}
