//! The shipped scenarios: `tacit list` gives each its line, and an installed binary carries them.

use std::path::{Path, PathBuf};

mod common;
use common::tacit;

/// The shipped mobile scenarios (the manipulator's are `../manipulator`).
fn scenarios() -> PathBuf {
    common::scenarios().join("mobile")
}

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("shipped", name)
}

#[test]
fn list_shows_every_shipped_scenario_on_one_line() {
    let out = tacit().arg("list").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // One line per shipped file, whatever their number.
    let shipped: usize = ["mobile", "manipulator"]
        .iter()
        .map(|d| {
            std::fs::read_dir(scenarios().join("..").join(d))
                .unwrap()
                .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "toml"))
                .count()
        })
        .sum();
    assert_eq!(lines.len(), shipped, "{text}");
    assert!(shipped >= 23, "{shipped} files");
    for name in [
        "a1-follower-manoeuvres.toml",
        "a5-closed-loop-backward-pos-1khz.toml",
        "a5-closed-loop-backward-pos-robot.toml",
        "a8-closed-loop-tracking.toml",
        "a9-closed-loop-tracking-backward.toml",
        "b1-sinusoid-1d-baseline.toml",
        "b2-planar-transport.toml",
        "b3-spatial-transport.toml",
        "b4-three-robots-1d.toml",
        "b5-unknown-mass-1d.toml",
        "b2-unknown-mass-vertical.toml",
        "b6-three-arms-planar.toml",
        "b6-three-arms-horizontal.toml",
        "a1-follower-manoeuvres-robot.toml",
        "a5-closed-loop-backward-pos-robot-500hz.toml",
    ] {
        // Each line starts with the name `tacit run` takes: the file's stem.
        let stem = name.strip_suffix(".toml").unwrap();
        assert_eq!(lines.iter().filter(|l| l.split_whitespace().next() == Some(stem)).count(), 1, "{stem} in {text}");
    }
    assert!(!text.contains("INVALID"), "{text}");
}

/// An installed `tacit` whose checkout is gone (`TACIT_IGNORE_CHECKOUT=1`), run from a folder with no
/// scenarios in it: it lists the shipped scenarios from its built-in copy (unpacked into
/// `$XDG_DATA_HOME`, byte for byte the checkout's files), and runs one named by its name.
#[test]
fn an_installed_tacit_works_from_anywhere() {
    let home = temp_dir("installed");
    let data = home.join("data");
    let run = |args: &[&str]| {
        let o = tacit()
            .current_dir(&home)
            .env("TACIT_IGNORE_CHECKOUT", "1")
            .env("XDG_DATA_HOME", &data)
            .env_remove("TACIT_SCENARIO_DIR")
            .args(args)
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (ok, stdout, stderr) = run(&["list"]);
    assert!(ok, "{stderr}");
    let unpacked = data.join("tacit-0.1.0/scenarios");
    assert!(stderr.contains("unpacked"), "{stderr}");
    let shipped: Vec<PathBuf> = tacit_sim::scenario_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios"));
    assert_eq!(stdout.lines().count(), shipped.len(), "{stdout}");
    for f in &shipped {
        let rel = f.strip_prefix(Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")).unwrap();
        assert_eq!(std::fs::read(unpacked.join(rel)).unwrap(), std::fs::read(f).unwrap(), "{}", rel.display());
    }
    // A second run finds them in place and says nothing.
    let (ok, _, stderr) = run(&["list"]);
    assert!(ok && !stderr.contains("unpacked"), "{stderr}");
    // By name, and by the checkout-relative path the README and the guide use.
    for arg in ["a2-open-loop-forward", "scenarios/mobile/a2-open-loop-forward.toml"] {
        let (ok, stdout, stderr) = run(&["run", arg, "--no-plots", "--out", "o"]);
        assert!(ok, "{arg}: {stderr}");
        assert!(stderr.contains("using the shipped"), "{stderr}");
        assert!(stdout.contains("a2-open-loop-forward:"), "{stdout}");
        assert!(home.join("o/summary.json").is_file());
    }
    // A name that is nothing still gets the loader's message.
    let (ok, _, stderr) = run(&["run", "no-such-scenario"]);
    assert!(!ok && stderr.contains("no-such-scenario"), "{stderr}");
    let _ = std::fs::remove_dir_all(home);
}
