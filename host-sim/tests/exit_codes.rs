//! The exit codes, one class at a time and the same in every command (issue 30): 0 every claim
//! holds, 1 a claim failed, 2 bad input or usage, 3 a link, emulator or I/O failure during the run.

use std::path::PathBuf;
use std::process::Output;
mod common;
use common::{edited, said, scenarios, tacit};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("exit", name)
}

fn code(o: &Output) -> Option<i32> {
    o.status.code()
}

#[test]
fn help_lists_the_exit_codes() {
    let o = tacit().arg("--help").output().unwrap();
    assert_eq!(code(&o), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    for line in ["0  every claim holds", "1  a claim failed", "2  bad input or usage", "3  a link, emulator"] {
        assert!(text.contains(line), "{line} in\n{text}");
    }
}

#[test]
fn a_run_whose_claims_hold_exits_0_and_one_whose_claim_fails_exits_1() {
    let dir = temp_dir("claims");
    let ok = tacit()
        .arg("run")
        .arg(scenarios().join("manipulator/b1-sinusoid-1d.toml"))
        .args(["--no-plots", "--out"])
        .arg(dir.join("ok"))
        .output()
        .unwrap();
    assert_eq!(code(&ok), Some(0), "{}", said(&ok));
    let fast = edited(
        &dir,
        "mobile/a8-closed-loop-tracking.toml",
        "a8-fast.toml",
        &[("speed_x_mps = 0.2\n", "speed_x_mps = 1.2\n")],
    );
    let o = tacit().arg("run").arg(&fast).args(["--no-plots", "--out"]).arg(dir.join("fast")).output().unwrap();
    assert_eq!(code(&o), Some(1), "{}", said(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_and_usage_exit_2_in_every_command() {
    let dir = temp_dir("bad-input");
    let bad = edited(
        &dir,
        "mobile/a1-follower-manoeuvres.toml",
        "a1-bad.toml",
        &[("duration_s = 25.0", "duration_s = -1.0")],
    );
    let missing = dir.join("no-such-file.toml");
    let b = bad.as_os_str();
    let m = missing.as_os_str();
    let out = dir.join("out");
    let o = out.as_os_str();
    let a1 = scenarios().join("mobile/a1-follower-manoeuvres.toml");
    let a1 = a1.as_os_str();
    let cases: Vec<Vec<&std::ffi::OsStr>> = vec![
        vec!["run".as_ref(), b, "--out".as_ref(), o],
        vec!["run".as_ref(), m, "--out".as_ref(), o],
        vec!["check".as_ref(), b],
        vec!["check".as_ref(), m],
        vec!["sweep".as_ref(), b, "--param".as_ref(), "follower.k_f_mps=0.1,0.2".as_ref(), "--out".as_ref(), o],
        vec!["robustness".as_ref(), m, "--out".as_ref(), o],
        vec!["rate-study".as_ref(), b],
        vec!["free-run".as_ref(), b, "--out".as_ref(), o],
        vec!["free-run".as_ref(), a1, "--seconds=-1".as_ref()],
        vec!["compare".as_ref(), m, m],
        vec!["replay".as_ref(), "--image".as_ref(), "follower".as_ref(), m, o],
        vec!["report".as_ref(), "--mujoco".as_ref(), m, "--out".as_ref(), o],
        // clap's own usage errors.
        vec!["run".as_ref()],
        vec!["frobnicate".as_ref()],
        vec!["run".as_ref(), b, "--link".as_ref(), "carrier-pigeon".as_ref()],
    ];
    for args in cases {
        let r = tacit().args(&args).output().unwrap();
        assert_eq!(code(&r), Some(2), "tacit {args:?}: {}", said(&r));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_link_or_io_failure_during_the_run_exits_3() {
    let dir = temp_dir("run-failed");
    let short = edited(
        &dir,
        "mobile/a1-follower-manoeuvres.toml",
        "a1-short.toml",
        &[("duration_s = 25.0", "duration_s = 0.5")],
    );
    // The emulator missing: the link cannot be opened.
    let imgs = dir.join("imgs");
    std::fs::create_dir_all(&imgs).unwrap();
    for i in ["leader", "follower"] {
        std::fs::write(imgs.join(i), b"").unwrap();
    }
    let o = tacit()
        .arg("run")
        .arg(&short)
        .args(["--link", "qemu", "--qemu", "/nonexistent/qemu-system-arm", "--images"])
        .arg(&imgs)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert_eq!(code(&o), Some(3), "{}", said(&o));
    // The output folder cannot be made: a file stands where it would go.
    let file = dir.join("a-file");
    std::fs::write(&file, b"").unwrap();
    let o = tacit().arg("run").arg(&short).args(["--no-plots", "--out"]).arg(file.join("out")).output().unwrap();
    assert_eq!(code(&o), Some(3), "{}", said(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
