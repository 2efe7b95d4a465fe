//! `cargo xtask <task>`: the project's tasks, in plain Rust so they run wherever cargo does.
//!
//! - `ci`: the whole suite: fmt, clippy, the thumbv7em build of the controllers, the tests.
//! - `thumb`: build `tacit-controllers` for `thumbv7em-none-eabihf` (Cortex-M4F).
//! - `setup`: install what the suite needs (Debian cross toolchain pieces, fonts for plots).

use std::env;
use std::path::{Path, PathBuf};
use std::process::{exit, Command};

const TARGET: &str = "thumbv7em-none-eabihf";
const DEB_TOOLCHAIN: &str = "deb-web";
const DEB_PACKAGES: [&str; 4] = ["rustc-web", "cargo-web", "rust-web-src", "lld"];
const FONT_PACKAGE: &str = "fonts-dejavu-core";

fn main() {
    let args: Vec<String> = env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("ci") => ci(),
        Some("thumb") => thumb(),
        Some("setup") => setup(),
        _ => {
            eprintln!("usage: cargo xtask <ci|thumb|setup>");
            eprintln!(
                "  ci     fmt --check, clippy -D warnings, thumbv7em build of tacit-controllers, all tests (release)"
            );
            eprintln!("  thumb  build tacit-controllers for {TARGET}");
            eprintln!("  setup  install the Debian cross toolchain pieces and a font for plots (needs root)");
            exit(2);
        }
    };
    if let Err(e) = result {
        eprintln!("xtask: {e}");
        exit(1);
    }
}

type Result<T = ()> = std::result::Result<T, String>;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."))
}

fn cargo() -> Command {
    let mut c = Command::new(env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root());
    c
}

fn run(step: &str, mut c: Command) -> Result {
    eprintln!("\n==> {step}");
    let status = c.status().map_err(|e| format!("{step}: cannot start: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{step} failed ({status})"))
    }
}

fn ci() -> Result {
    setup_if_possible();
    let mut fmt = cargo();
    fmt.args(["fmt", "--all", "--", "--check"]);
    run("cargo fmt --check", fmt)?;
    let mut clippy = cargo();
    clippy.args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]);
    run("cargo clippy --all-targets -- -D warnings", clippy)?;
    thumb()?;
    let mut test = cargo();
    test.args(["test", "--workspace", "--release"]);
    run("cargo test --workspace --release", test)
}

fn has_rustup_target() -> bool {
    Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).lines().any(|l| l.trim() == TARGET))
        .unwrap_or(false)
}

fn deb_toolchain_ready() -> bool {
    Command::new("rustc")
        .args([&format!("+{DEB_TOOLCHAIN}"), "--version"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
        && Path::new("/usr/lib/rustlib/src/rust/library/core").is_dir()
}

fn is_root() -> bool {
    Command::new("id").arg("-u").output().map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0").unwrap_or(false)
}

fn font_present() -> bool {
    fn any_ttf(d: &Path, depth: u32) -> bool {
        let Ok(rd) = std::fs::read_dir(d) else { return false };
        rd.flatten().any(|e| {
            let p = e.path();
            p.extension().is_some_and(|x| x.eq_ignore_ascii_case("ttf"))
                || (depth > 0 && p.is_dir() && any_ttf(&p, depth - 1))
        })
    }
    any_ttf(Path::new("/usr/share/fonts"), 3)
}

/// Installs what is missing, when this is a Debian machine and we are root; otherwise says what to do.
fn setup_if_possible() {
    if let Err(e) = setup() {
        eprintln!("xtask: setup incomplete: {e}");
    }
}

fn setup() -> Result {
    let mut missing: Vec<&str> = Vec::new();
    if !has_rustup_target() && !deb_toolchain_ready() {
        missing.extend(DEB_PACKAGES);
    }
    if !font_present() {
        missing.push(FONT_PACKAGE);
    }
    if !missing.is_empty() {
        if !is_root() || !Path::new("/usr/bin/apt-get").exists() {
            return Err(format!(
                "missing {}; install them (e.g. `sudo apt-get install {}`) or `rustup target add {TARGET}`",
                missing.join(", "),
                missing.join(" ")
            ));
        }
        let mut update = Command::new("apt-get");
        update.args(["update", "-qq"]);
        run("apt-get update", update)?;
        let mut install = Command::new("apt-get");
        install.env("DEBIAN_FRONTEND", "noninteractive").args(["install", "-y", "-qq"]).args(&missing);
        run(&format!("apt-get install {}", missing.join(" ")), install)?;
    }
    if !has_rustup_target() && !deb_toolchain_ready() && Path::new("/usr/bin/rustc").exists() {
        let mut link = Command::new("rustup");
        link.args(["toolchain", "link", DEB_TOOLCHAIN, "/usr"]);
        run("rustup toolchain link deb-web /usr", link)?;
    }
    Ok(())
}

/// Builds the controllers for the Cortex-M4F with whichever toolchain this machine has.
fn thumb() -> Result {
    let target_dir = root().join("target/thumb");
    let mut c;
    let how;
    if has_rustup_target() {
        c = cargo();
        c.args(["build", "--release", "-p", "tacit-controllers", "--target", TARGET]);
        how = "rustup target";
    } else {
        if !deb_toolchain_ready() {
            setup()?;
        }
        if !deb_toolchain_ready() {
            return Err(format!(
                "no {TARGET} toolchain: `rustup target add {TARGET}`, or install Debian's {} and run \
                 `rustup toolchain link {DEB_TOOLCHAIN} /usr`",
                DEB_PACKAGES.join(" ")
            ));
        }
        // build-std of `core` alone: an `alloc` anywhere in the crate graph would fail to build here.
        c = Command::new("cargo");
        c.current_dir(root().join("controllers"))
            .env("RUSTC_BOOTSTRAP", "1")
            .env_remove("RUSTUP_TOOLCHAIN")
            .env_remove("CARGO")
            .env_remove("RUSTC")
            .args([&format!("+{DEB_TOOLCHAIN}"), "build", "--release", "-Zbuild-std=core", "--target", TARGET]);
        how = "Debian rustc-web + build-std";
    }
    c.arg("--target-dir").arg(&target_dir);
    run(&format!("tacit-controllers for {TARGET} ({how})"), c)?;
    let lib = target_dir.join(TARGET).join("release/libtacit_controllers.rlib");
    if !lib.is_file() {
        return Err(format!("build reported success but {} is missing", lib.display()));
    }
    let size = std::fs::metadata(&lib).map(|m| m.len()).unwrap_or(0);
    eprintln!("built {} ({size} bytes)", lib.display());
    Ok(())
}
