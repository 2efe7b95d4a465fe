//! Flash and RAM of each firmware image, against the checked-in snapshot.

use crate::{root, Result, Variant};
use object::{Object, ObjectSection};
use std::collections::BTreeMap;

/// Flash (vector table + text + rodata + data's load image) and static RAM (data + bss + uninit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Size {
    pub flash: u64,
    pub ram: u64,
}

pub(crate) const IMAGES: [&str; 8] = [
    "leader",
    "follower",
    "manip-leader",
    "manip-follower",
    "arm-leader",
    "arm-follower",
    "arm6-leader",
    "arm6-follower",
];
/// Images known to miss the 64 KiB / 16 KiB goal, with the reason (measured in boards/mps2-an386/BUDGET.md):
/// the check prints them as over the goal but does not fail on them; the 10% growth check still
/// applies. B3's 9-joint spatial arm: its law, fully unrolled for 9 joints and 6 coordinates, and
/// the endpoint's Configure handling for a 9-link DH table take 36 KB of text on their own.
const KNOWN_OVER_GOAL: [&str; 2] = ["arm6-leader", "arm6-follower"];
const GROWTH_LIMIT: f64 = 1.10;
pub(crate) const FLASH_GOAL: u64 = 64 * 1024;
pub(crate) const RAM_GOAL: u64 = 16 * 1024;

fn snapshot_path() -> std::path::PathBuf {
    root().join("boards/mps2-an386/size-snapshot.json")
}

/// Reads the section sizes of an mps2-an386 image.
pub(crate) fn measure(image: &str) -> Result<Size> {
    measure_elf(&Variant::Release.image_dir().join(image))
}

/// Reads the section sizes of an ELF file.
pub(crate) fn measure_elf(p: &std::path::Path) -> Result<Size> {
    let data = std::fs::read(p).map_err(|e| format!("{}: {e} (build with `cargo xtask firmware`)", p.display()))?;
    let file = object::File::parse(&*data).map_err(|e| format!("{}: {e}", p.display()))?;
    let mut s = Size { flash: 0, ram: 0 };
    for sec in file.sections() {
        let name = sec.name().unwrap_or("");
        match name {
            ".vector_table" | ".text" | ".rodata" => s.flash += sec.size(),
            ".data" => {
                s.flash += sec.size();
                s.ram += sec.size();
            }
            ".bss" | ".uninit" => s.ram += sec.size(),
            _ => {}
        }
    }
    Ok(s)
}

fn read_snapshot() -> Result<BTreeMap<String, (u64, u64)>> {
    let p = snapshot_path();
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?;
    let mut out = BTreeMap::new();
    for img in IMAGES {
        let get = |k: &str| v[img][k].as_u64().ok_or_else(|| format!("{}: no {img}.{k}", p.display()));
        out.insert(img.to_string(), (get("flash_bytes")?, get("static_ram_bytes")?));
    }
    Ok(out)
}

fn write_snapshot(sizes: &[(&str, Size)]) -> Result {
    let mut m = serde_json::Map::new();
    for (img, s) in sizes {
        m.insert(img.to_string(), serde_json::json!({ "flash_bytes": s.flash, "static_ram_bytes": s.ram }));
    }
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(m)).map_err(|e| e.to_string())? + "\n";
    std::fs::write(snapshot_path(), text).map_err(|e| format!("{}: {e}", snapshot_path().display()))
}

/// Prints each image's size; fails if one grew more than 10% past its snapshot (or `--update`s it).
pub(crate) fn check(update: bool) -> Result {
    let sizes: Vec<(&str, Size)> = IMAGES.iter().map(|&i| measure(i).map(|s| (i, s))).collect::<Result<_>>()?;
    eprintln!("\n==> firmware sizes");
    for (img, s) in &sizes {
        eprintln!(
            "  {img:<15} flash {:>6} B ({:.0}% of the 64 KiB goal)   static RAM {:>5} B",
            s.flash,
            100.0 * s.flash as f64 / FLASH_GOAL as f64,
            s.ram
        );
    }
    // The defmt variant logs frames instead of formatted text: no `core::fmt` (float formatting
    // above all) in the image. Its sizes are the ones a robot's image has; they must meet the goal.
    eprintln!("  the defmt variant (what a robot would flash):");
    let mut over = Vec::new();
    for img in IMAGES {
        let s = measure_elf(&Variant::Defmt.image_dir().join(img))?;
        eprintln!(
            "  {img:<15} flash {:>6} B ({:.0}% of the 64 KiB goal)   static RAM {:>5} B",
            s.flash,
            100.0 * s.flash as f64 / FLASH_GOAL as f64,
            s.ram
        );
        if s.flash > FLASH_GOAL || s.ram > RAM_GOAL {
            let what = format!("{img} (defmt): {} B flash, {} B static RAM", s.flash, s.ram);
            if KNOWN_OVER_GOAL.contains(&img) {
                eprintln!("  over the goal, known (see boards/mps2-an386/BUDGET.md): {what}");
            } else {
                over.push(what);
            }
        }
    }
    if !over.is_empty() {
        return Err(format!("over the 64 KiB flash / 16 KiB RAM goal: {}", over.join("; ")));
    }
    if update {
        write_snapshot(&sizes)?;
        eprintln!("  wrote {}", snapshot_path().display());
        return Ok(());
    }
    let snap = read_snapshot()?;
    let mut bad = Vec::new();
    for (img, s) in &sizes {
        let (flash, ram) = snap[*img];
        for (what, now, was) in [("flash", s.flash, flash), ("static RAM", s.ram, ram)] {
            if now as f64 > was as f64 * GROWTH_LIMIT {
                bad.push(format!("{img} {what} is {now} B, more than 10% over its snapshot of {was} B"));
            }
        }
    }
    if bad.is_empty() {
        eprintln!("  within 10% of {}", snapshot_path().display());
        Ok(())
    } else {
        Err(format!(
            "{}; if the growth is intended, run `cargo xtask size --update` and commit the snapshot",
            bad.join("; ")
        ))
    }
}
