//! `--link qemu` from the command line: what a run without the images or the emulator says, and
//! no QEMU outliving an interrupted run.

use std::path::PathBuf;
use std::process::Command;

mod common;
use common::{short_a1, tacit};

/// The shipped mobile scenarios (the manipulator's are `../manipulator`).
fn scenarios() -> PathBuf {
    common::scenarios().join("mobile")
}

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("qemu", name)
}

#[test]
fn qemu_link_without_images_or_emulator_says_how_to_get_them() {
    let dir = temp_dir("qemu-missing");
    let sc = short_a1(&dir);
    let o = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "qemu", "--images"])
        .arg(dir.join("no-images"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("not found") && err.contains("cargo xtask firmware"), "{err}");

    // Images present (empty stand-ins suffice: QEMU is looked for first), emulator missing.
    let imgs = dir.join("imgs");
    std::fs::create_dir_all(&imgs).unwrap();
    for i in ["leader", "follower"] {
        std::fs::write(imgs.join(i), b"").unwrap();
    }
    let o = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "qemu", "--qemu", "/nonexistent/qemu-system-arm", "--images"])
        .arg(&imgs)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/nonexistent/qemu-system-arm") && err.contains("apt-get install qemu-system-arm"), "{err}");

    // The semihosting channel on a board it has no images for: refused before anything starts,
    // with no output folder left behind.
    let o = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "qemu", "--channel", "semihosting", "--machine", "ast1030-evb", "--images"])
        .arg(&imgs)
        .arg("--out")
        .arg(dir.join("out-ast"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("semihosting channel's images are built for mps2-an386, not ast1030-evb"), "{err}");
    assert!(!dir.join("out-ast").join("trace.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// QEMU processes die with the run when it is interrupted.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn ctrl_c_stops_every_qemu() {
    let dir = temp_dir("ctrl-c");
    // A private copy of the images, so that only this test's QEMUs match the search below.
    let src = tacit_sim::link::qemu::default_image_dir();
    let imgs = dir.join("images");
    std::fs::create_dir_all(&imgs).unwrap();
    for i in ["leader", "follower"] {
        std::fs::copy(src.join(i), imgs.join(i)).expect("build the images with `cargo xtask firmware`");
    }
    let sc = scenarios().join("a5-closed-loop-backward-pos-1khz.toml");
    let mut child = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "qemu", "--no-plots", "--images"])
        .arg(&imgs)
        .arg("--out")
        .arg(dir.join("out"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let running = || {
        let o = Command::new("pgrep").arg("-f").arg(format!("kernel {}", imgs.display())).output().unwrap();
        String::from_utf8_lossy(&o.stdout).lines().count()
    };
    let start = std::time::Instant::now();
    while running() < 2 {
        assert!(start.elapsed().as_secs() < 20, "the two QEMUs never started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    Command::new("kill").arg("-INT").arg(child.id().to_string()).status().unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "an interrupted run exits 130");
    let start = std::time::Instant::now();
    while running() > 0 {
        assert!(start.elapsed().as_secs() < 5, "QEMU outlived the interrupted run");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
