//! Outputs all-or-nothing in every command (issue 30): a refused run leaves the previous outputs as
//! they were, the default folder is named after the file, two sweeps into one folder cannot lose a
//! study, a signal cleans up and leaves `FAILED` (a sweep keeping its finished points), and a failed
//! free run leaves no earlier summary looking current.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;
mod common;
use common::{edited, said, scenarios, tacit};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("outputs", name)
}

/// The run went to its end (its claims may fail on a shortened file: exit 1).
fn completed(o: &Output) -> bool {
    matches!(o.status.code(), Some(0) | Some(1))
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// Waits (polling, at most `limit`) until `ready` holds; panics naming `what` if it never does.
fn wait_for(what: &str, limit: Duration, ready: impl Fn() -> bool) {
    let step = Duration::from_millis(20);
    let mut waited = Duration::ZERO;
    while !ready() {
        assert!(waited < limit, "{what}: not after {limit:?}");
        std::thread::sleep(step);
        waited += step;
    }
}

fn partial_of(dir: &Path) -> Option<PathBuf> {
    std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .find(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(".tacit-partial-")))
}

fn sigterm(child: &std::process::Child) {
    let ok = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success();
    assert!(ok, "kill -TERM failed");
}

#[test]
fn a_run_refused_before_it_starts_leaves_the_previous_outputs_untouched() {
    let dir = temp_dir("refused");
    let short =
        edited(&dir, "mobile/a1-follower-manoeuvres.toml", "a1.toml", &[("duration_s = 25.0", "duration_s = 0.5")]);
    let out = dir.join("out");
    let o = tacit().arg("run").arg(&short).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    assert!(completed(&o), "{}", said(&o));
    let before = names(&out);
    let summary = std::fs::read(out.join("summary.json")).unwrap();
    for (args, code) in [
        (vec!["--link", "qemu", "--images", "/nonexistent"], 2),
        (vec!["--link", "qemu", "--images", "/", "--qemu", "/nonexistent/qemu-system-arm"], 3),
    ] {
        let o = tacit().arg("run").arg(&short).args(&args).arg("--out").arg(&out).output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{args:?}: {}", said(&o));
        assert_eq!(names(&out), before, "{args:?} changed the folder");
        assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), summary);
    }
    // A file the loader refuses: the same.
    let bad =
        edited(&dir, "mobile/a1-follower-manoeuvres.toml", "bad.toml", &[("duration_s = 25.0", "duration_s = 0.0")]);
    let o = tacit().arg("run").arg(&bad).arg("--out").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    assert_eq!(names(&out), before);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `out/<file stem>` in every command: an edited copy keeps the original's `name` but not its folder.
#[test]
fn the_default_output_folder_is_the_file_stem() {
    let dir = temp_dir("stem");
    let copy = edited(
        &dir,
        "mobile/a1-follower-manoeuvres.toml",
        "my-copy.toml",
        &[("duration_s = 25.0", "duration_s = 0.5")],
    );
    let o = tacit().current_dir(&dir).arg("run").arg(&copy).arg("--no-plots").output().unwrap();
    assert!(completed(&o), "{}", said(&o));
    assert!(dir.join("out/my-copy/summary.json").is_file(), "{:?}", names(&dir.join("out")));
    assert!(!dir.join("out/a1-follower-manoeuvres").exists());
    let o =
        tacit().current_dir(&dir).args(["robustness", "--seed", "1"]).arg(dir.join("nothing.toml")).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The lock refuses a second sweep into a folder a sweep is writing; the first study is whole and
/// its CSV and JSON are of the same study.
#[test]
fn two_sweeps_into_one_folder_never_mix_their_studies() {
    let dir = temp_dir("two-sweeps");
    let sc =
        edited(&dir, "mobile/a1-follower-manoeuvres.toml", "a1.toml", &[("duration_s = 25.0", "duration_s = 2.0")]);
    let out = dir.join("out");
    let first = tacit()
        .arg("sweep")
        .arg(&sc)
        .args(["--param", "follower.k_f_mps=0.1..0.3:24", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for("the first sweep's lock", Duration::from_secs(60), || out.join(".tacit.lock").is_file());
    let second = tacit()
        .arg("sweep")
        .arg(&sc)
        .args(["--param", "follower.k_tau_radps=0.1,0.2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let first = first.wait_with_output().unwrap();
    assert!(first.status.success(), "{}", said(&first));
    assert!(!second.status.success(), "{}", said(&second));
    assert!(String::from_utf8_lossy(&second.stderr).contains("is in use by another tacit run"), "{}", said(&second));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let json = std::fs::read_to_string(out.join("sweep.json")).unwrap();
    assert!(csv.starts_with("index,follower.k_f_mps,"), "{csv}");
    assert_eq!(csv.lines().count(), 25);
    let json: serde_json::Value = serde_json::from_str(&json).unwrap();
    let keys: Vec<&str> =
        json["spec"]["params"].as_array().unwrap().iter().map(|p| p["key"].as_str().unwrap()).collect();
    assert_eq!(keys, ["follower.k_f_mps"], "{json}");
    assert_eq!(json["points"], 24);
    assert!(!out.join("FAILED").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A folder that cannot be made stops the sweep before its first point (nothing is run, nothing
/// printed of points), naming the path.
#[test]
fn a_sweep_into_a_folder_it_cannot_make_fails_before_the_first_point() {
    let dir = temp_dir("sweep-unwritable");
    let sc =
        edited(&dir, "mobile/a1-follower-manoeuvres.toml", "a1.toml", &[("duration_s = 25.0", "duration_s = 2.0")]);
    std::fs::write(dir.join("a-file"), b"").unwrap();
    let o = tacit()
        .arg("sweep")
        .arg(&sc)
        .args(["--param", "follower.k_f_mps=0.1..0.3:3", "--out"])
        .arg(dir.join("a-file/out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", said(&o));
    let text = said(&o);
    assert!(text.contains("cannot create") && text.contains("a-file/out"), "{text}");
    assert!(!text.contains("points:"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// SIGTERM to an in-process run removes its partial folder and lock and leaves `FAILED` (no earlier
/// run's outputs); to a sweep, it keeps the points finished so far beside `FAILED`.
#[test]
fn a_signal_cleans_up_and_leaves_failed_and_a_sweep_keeps_its_finished_points() {
    let dir = temp_dir("signal");
    let out = dir.join("run");
    let short =
        edited(&dir, "mobile/a1-follower-manoeuvres.toml", "a1.toml", &[("duration_s = 25.0", "duration_s = 0.5")]);
    let o = tacit().arg("run").arg(&short).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    assert!(completed(&o), "{}", said(&o));
    let long = edited(
        &dir,
        "mobile/a5-closed-loop-backward-pos.toml",
        "a5.toml",
        &[("duration_s = 40.0", "duration_s = 2000.0")],
    );
    let mut child = tacit()
        .arg("run")
        .arg(&long)
        .args(["--no-plots", "--trace-every", "1000", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(child.stderr.take().unwrap()).read_line(&mut line).unwrap();
    assert!(line.contains("running"), "{line}");
    wait_for("the run's trace", Duration::from_secs(60), || {
        partial_of(&out).is_some_and(|p| p.join("trace.csv").metadata().is_ok_and(|m| m.len() > 0))
    });
    sigterm(&child);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "SIGTERM exits 128 + 15");
    let left = names(&out);
    assert!(left.iter().all(|n| n != ".tacit.lock" && !n.starts_with(".tacit-partial-")), "{left:?}");
    assert!(!out.join("summary.json").exists(), "{left:?}");
    assert!(std::fs::read_to_string(out.join("FAILED")).unwrap().contains("interrupted by SIGTERM"));

    // A sweep: the points it finished are kept.
    let sw = dir.join("sweep");
    let sc = edited(
        &dir,
        "mobile/a1-follower-manoeuvres.toml",
        "a1-sweep.toml",
        &[("duration_s = 25.0", "duration_s = 4.0")],
    );
    let child = tacit()
        .arg("sweep")
        .arg(&sc)
        .args(["--param", "follower.k_f_mps=0.1..0.3:200", "--out"])
        .arg(&sw)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let rows = |p: &Path| std::fs::read_to_string(p).map(|t| t.lines().count()).unwrap_or(0);
    wait_for("two finished points", Duration::from_secs(120), || {
        partial_of(&sw).is_some_and(|p| rows(&p.join("sweep.incomplete.csv")) >= 3)
    });
    sigterm(&child);
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(143));
    let left = names(&sw);
    assert!(left.iter().all(|n| n != ".tacit.lock" && !n.starts_with(".tacit-partial-")), "{left:?}");
    assert!(rows(&sw.join("sweep.incomplete.csv")) >= 3, "{left:?}");
    let failed = std::fs::read_to_string(sw.join("FAILED")).unwrap();
    assert!(failed.contains("incomplete") && failed.contains("sweep.incomplete.csv"), "{failed}");
    assert!(!sw.join("sweep.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A free run that fails once started (here its "emulator" exits at once) replaces the previous
/// summary with `FAILED`; one too short for a tick is refused before anything, printing no verdict.
#[test]
fn a_failed_free_run_leaves_no_earlier_summary_and_a_zero_tick_one_is_refused() {
    let dir = temp_dir("free-run");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), b"{\"an\": \"earlier free run\"}").unwrap();
    let imgs = dir.join("imgs");
    std::fs::create_dir_all(&imgs).unwrap();
    for i in ["leader-timer", "follower-timer"] {
        std::fs::write(imgs.join(i), b"").unwrap();
    }
    let a1 = scenarios().join("mobile/a1-follower-manoeuvres.toml");
    let o = tacit()
        .arg("free-run")
        .arg(&a1)
        .args(["--seconds", "0.5", "--qemu", "/bin/false", "--images"])
        .arg(&imgs)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", said(&o));
    assert!(!out.join("summary.json").exists(), "{:?}", names(&out));
    assert!(out.join("FAILED").is_file(), "{:?}", names(&out));

    let o =
        tacit().arg("free-run").arg(&a1).args(["--seconds", "1e-9", "--out"]).arg(dir.join("zero")).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    let text = said(&o);
    assert!(text.contains("the run would have no tick"), "{text}");
    assert!(!text.contains("[holds]") && !text.contains("0 samples"), "{text}");
    assert!(!dir.join("zero").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
