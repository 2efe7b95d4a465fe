//! `cargo xtask nucleo`: the NUCLEO-F446RE images (boards/nucleo-f446re), each role timer-driven
//! and the follower in lockstep, and their sizes against the goals. There is no board here: they
//! are built and measured, never run.

use crate::size::{measure_elf, FLASH_GOAL, RAM_GOAL};
use crate::{cross_build, root, run, toolchain, Result, TARGET};
use std::path::PathBuf;

/// Each image: its name and its features.
const IMAGES: [(&str, &str); 3] = [("follower", ""), ("leader", "leader"), ("follower-lockstep", "lockstep")];

/// Where the images are copied, by name.
pub(crate) fn image_dir() -> PathBuf {
    root().join("target/nucleo")
}

pub(crate) fn build() -> Result {
    let tc = toolchain()?;
    let board = root().join("boards/nucleo-f446re");
    // One target dir for all: the features touch only the board crate, so its dependencies build once.
    let target_dir = board.join("target");
    std::fs::create_dir_all(image_dir()).map_err(|e| format!("{}: {e}", image_dir().display()))?;
    let mut sizes = Vec::new();
    for (name, features) in IMAGES {
        let mut c = cross_build(&board, tc, &target_dir);
        if !features.is_empty() {
            c.args(["--features", features]);
        }
        run(&format!("NUCLEO-F446RE image `{name}` ({tc:?} toolchain)"), c)?;
        let built = target_dir.join(TARGET).join("release/tacit-nucleo");
        let to = image_dir().join(name);
        std::fs::copy(&built, &to).map_err(|e| format!("{} -> {}: {e}", built.display(), to.display()))?;
        sizes.push((name, measure_elf(&to)?));
    }
    eprintln!("\n==> NUCLEO-F446RE image sizes (built, not run: there is no board here)");
    let mut bad = Vec::new();
    for (name, s) in &sizes {
        eprintln!(
            "  {name:<18} flash {:>6} B ({:.0}% of the 64 KiB goal)   static RAM {:>5} B ({:.0}% of 16 KiB, stack not included)",
            s.flash,
            100.0 * s.flash as f64 / FLASH_GOAL as f64,
            s.ram,
            100.0 * s.ram as f64 / RAM_GOAL as f64
        );
        if s.flash > FLASH_GOAL || s.ram > RAM_GOAL {
            bad.push(format!("{name}: {} B flash, {} B static RAM", s.flash, s.ram));
        }
    }
    eprintln!("  images in {}", image_dir().display());
    if bad.is_empty() {
        Ok(())
    } else {
        Err(format!("over the 64 KiB flash / 16 KiB RAM goal: {}", bad.join("; ")))
    }
}
