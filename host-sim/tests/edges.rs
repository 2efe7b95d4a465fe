//! The `tacit` binary at the edges (issue 11): failed and concurrent runs, write errors, runs that
//! stop early, oversized and missing files, broken pipes, and what `check` refuses.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tacit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tacit"))
}

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacit-edges-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A shipped scenario with `from` replaced by `to` (which must occur), written into `dir`.
fn edited(dir: &Path, shipped: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(scenarios().join(shipped)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{shipped} lacks `{from}`");
        text = text.replacen(from, to, 1);
    }
    let p = dir.join(Path::new(shipped).file_name().unwrap());
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The run went to its end and wrote its outputs: it succeeded, or only its claims failed (a short
/// run has not converged yet), which exits 1 saying that summary.json records the failure.
fn completed(o: &Output) -> bool {
    o.status.success() || (o.status.code() == Some(1) && stderr(o).contains("summary.json says \"status\": \"failed\""))
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Waits for `child` at most `limit`; kills it and panics if it is still running then.
fn wait_at_most(mut child: std::process::Child, limit: Duration, what: &str) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `tacit <args>` under `sh` with the file-size limit `blocks` (512-byte blocks) and SIGXFSZ ignored,
/// so that a write past the limit fails with EFBIG, as a full disk fails with ENOSPC.
fn tacit_with_file_limit(blocks: u32, args: &[&std::ffi::OsStr]) -> Output {
    let mut c = Command::new("sh");
    c.arg("-c").arg(format!("trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\"")).arg(env!("CARGO_BIN_EXE_tacit"));
    c.args(args);
    c.output().unwrap()
}

/// One short scenario of each kind `tacit run` runs, and the figures it draws.
fn one_of_each_kind(dir: &Path) -> Vec<(PathBuf, &'static [&'static str])> {
    vec![
        (
            edited(dir, "mobile/a1-follower-manoeuvres.toml", &[("duration_s = 25.0", "duration_s = 2.0")]),
            &["trajectories.png", "funnels.png", "phi_l.png", "inputs.png"][..],
        ),
        (
            edited(dir, "manipulator/b1-sinusoid-1d.toml", &[("duration_s = 60.0", "duration_s = 2.0")]),
            &["errors.png", "forces.png"][..],
        ),
        (
            edited(dir, "manipulator/b4-three-robots-1d.toml", &[("duration_s = 60.0", "duration_s = 2.0")]),
            &["errors.png", "forces.png"][..],
        ),
        (
            edited(dir, "manipulator/b2-planar-transport.toml", &[("duration_s = 12.0", "duration_s = 2.0")]),
            &["path.png"][..],
        ),
    ]
}

/// Defect 1: a run that fails halfway (here its trace hits a file-size limit, as a full disk would)
/// leaves neither its own partial outputs nor the previous run's, and says that it failed.
#[test]
fn a_failed_run_leaves_no_stale_outputs_beside_it() {
    let dir = temp_dir("failed");
    for (sc, figures) in one_of_each_kind(&dir) {
        let out = dir.join("out");
        let _ = std::fs::remove_dir_all(&out);
        let o = tacit().arg("run").arg(&sc).arg("--out").arg(&out).output().unwrap();
        assert!(completed(&o), "{}: {}", sc.display(), stderr(&o));
        for f in figures.iter().chain(&["summary.json", "trace.csv"]) {
            assert!(out.join(f).is_file(), "{}: the first run wrote no {f}", sc.display());
        }
        let o = tacit_with_file_limit(200, &["run".as_ref(), sc.as_os_str(), "--out".as_ref(), out.as_os_str()]);
        assert!(!o.status.success(), "{}: the run past the file-size limit succeeded", sc.display());
        let err = stderr(&o);
        assert!(err.contains("trace.csv") && err.contains("File too large"), "{}: {err}", sc.display());
        for f in figures.iter().chain(&["summary.json", "trace.csv"]) {
            assert!(!out.join(f).exists(), "{}: {f} is left beside the failed run ({err})", sc.display());
        }
        let marker =
            std::fs::read_to_string(out.join("FAILED")).unwrap_or_else(|e| panic!("{}: FAILED: {e}", sc.display()));
        assert!(marker.contains("File too large"), "{}: FAILED says {marker}", sc.display());
        // The next good run clears the marker.
        let o = tacit().arg("run").arg(&sc).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
        assert!(completed(&o), "{}: {}", sc.display(), stderr(&o));
        assert!(!out.join("FAILED").exists() && out.join("summary.json").is_file(), "{}", sc.display());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 1: a run killed halfway (SIGKILL: nothing of it runs again) leaves no summary.json,
/// neither its own nor the previous run's.
#[test]
fn a_killed_run_leaves_no_summary_of_an_earlier_run() {
    let dir = temp_dir("killed");
    let out = dir.join("out");
    let short = edited(&dir, "mobile/a1-follower-manoeuvres.toml", &[("duration_s = 25.0", "duration_s = 1.0")]);
    let o = tacit().arg("run").arg(&short).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    assert!(completed(&o), "{}", stderr(&o));
    assert!(out.join("summary.json").is_file());
    // 2000 s of A5 at 20 kHz (40,000,000 ticks, several seconds of work): long enough to kill it halfway.
    let long = edited(&dir, "mobile/a5-closed-loop-backward-pos.toml", &[("duration_s = 40.0", "duration_s = 2000.0")]);
    let mut child = tacit()
        .arg("run")
        .arg(&long)
        .args(["--no-plots", "--trace-every", "1000", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // It has started once it announced itself.
    let mut line = String::new();
    let mut child_err = BufReader::new(child.stderr.take().unwrap());
    child_err.read_line(&mut line).unwrap();
    assert!(line.contains("running"), "{line}");
    std::thread::sleep(Duration::from_millis(300));
    assert!(child.try_wait().unwrap().is_none(), "the long run ended before it could be killed");
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!out.join("summary.json").exists(), "the killed run's folder holds a summary.json");
    // The lock it left behind is stale (its process is gone): the next run takes the folder.
    let o = tacit().arg("run").arg(&short).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    assert!(completed(&o), "{}", stderr(&o));
    assert!(out.join("summary.json").is_file());
    let left: Vec<_> = std::fs::read_dir(&out).unwrap().flatten().map(|e| e.file_name()).collect();
    assert!(
        left.iter().all(|n| n != ".tacit.lock" && !n.to_string_lossy().starts_with(".tacit-partial-")),
        "the killed run's lock or partial outputs are still there: {left:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 1: a second run into a folder another run is using is refused, naming the folder; the
/// first run's trace is its own.
#[test]
fn a_second_run_into_a_busy_folder_is_refused() {
    let dir = temp_dir("busy");
    let out = dir.join("out");
    let long = edited(&dir, "mobile/a5-closed-loop-backward-pos.toml", &[("duration_s = 40.0", "duration_s = 600.0")]);
    let short = edited(&dir, "mobile/a1-follower-manoeuvres.toml", &[("duration_s = 25.0", "duration_s = 1.0")]);
    let mut first = tacit()
        .arg("run")
        .arg(&long)
        .args(["--no-plots", "--trace-every", "1000", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    let mut first_err = BufReader::new(first.stderr.take().unwrap());
    first_err.read_line(&mut line).unwrap();
    assert!(line.contains("running"), "{line}");
    std::thread::sleep(Duration::from_millis(200));
    assert!(first.try_wait().unwrap().is_none(), "the long run ended before the second started");
    let second = tacit().arg("run").arg(&short).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    let mut first = wait_at_most(first, Duration::from_secs(300), "the first run");
    // Its stderr was taken to read the first line: hand the rest back to the output.
    first_err.read_to_end(&mut first.stderr).unwrap();
    assert!(completed(&first), "the first run failed: {}", stderr(&first));
    assert!(!second.status.success(), "the second run into a busy folder succeeded: {}", stdout(&second));
    let err = stderr(&second);
    assert!(err.contains(&out.display().to_string()) && err.contains("in use"), "{err}");
    // 12,000,000 ticks (about ten times the 200 ms the test waits), every 1000th and the last: 12,001
    // rows and the header, all from the first run.
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    assert_eq!(trace.lines().count(), 12_002);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 12_000_000);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 1: a lock left by a process that no longer exists does not block the folder.
#[test]
fn a_stale_lock_is_taken_over() {
    let dir = temp_dir("stale");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let mut gone = Command::new("true").spawn().unwrap();
    let pid = gone.id();
    gone.wait().unwrap();
    std::fs::write(out.join(".tacit.lock"), format!("{pid}\n")).unwrap();
    let short = edited(&dir, "mobile/a1-follower-manoeuvres.toml", &[("duration_s = 25.0", "duration_s = 1.0")]);
    let o = tacit().arg("run").arg(&short).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    assert!(completed(&o), "{}", stderr(&o));
    assert!(out.join("summary.json").is_file() && !out.join(".tacit.lock").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 3: at the first failed write the run stops and says where; it does not go on to the end.
#[test]
fn a_write_error_stops_the_run_at_once() {
    let dir = temp_dir("efbig");
    // 100 s of A5 at 20 kHz, 2,000,000 ticks; the limit is reached within the first few thousand rows.
    let sc = edited(&dir, "mobile/a5-closed-loop-backward-pos.toml", &[("duration_s = 40.0", "duration_s = 100.0")]);
    let out = dir.join("out");
    let o = tacit_with_file_limit(
        200,
        &[
            "run".as_ref(),
            sc.as_os_str(),
            "--no-plots".as_ref(),
            "--trace-every".as_ref(),
            "1".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
    );
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("trace.csv") && err.contains("File too large"), "{err}");
    let tick: u64 = err
        .split("stopped at tick ")
        .nth(1)
        .and_then(|s| s.split(|c: char| !c.is_ascii_digit()).next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("the error does not say where the run stopped: {err}"));
    assert!(tick < 20_000, "the run went on to tick {tick} after the first failed write: {err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A failed write to trace.mcap stops the run as one to trace.csv does, naming the file. (The MCAP
/// file reaches the limit first: its compressed chunks are written out while the CSV's 1 MB buffer
/// is still filling.)
#[test]
fn an_mcap_write_error_stops_the_run_and_names_the_file() {
    let dir = temp_dir("efbig-mcap");
    let sc = scenarios().join("mobile/a5-closed-loop-backward-pos.toml");
    let out = dir.join("out");
    let o = tacit_with_file_limit(
        200,
        &["run".as_ref(), sc.as_os_str(), "--mcap".as_ref(), "--no-plots".as_ref(), "--out".as_ref(), out.as_os_str()],
    );
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("writing trace.mcap: ") && err.contains("File too large"), "{err}");
    assert!(err.contains("the run stopped at tick "), "{err}");
    assert!(std::fs::read_to_string(out.join("FAILED")).unwrap().contains("trace.mcap"));
    for f in ["trace.mcap", "trace.csv", "trace.columns.json", "summary.json"] {
        assert!(!out.join(f).exists(), "{f} is left beside the failed run");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 4: a sweep grid beyond the stated size is refused before anything is allocated or run.
#[test]
fn oversized_sweep_grids_are_refused_with_the_limit() {
    let dir = temp_dir("grid");
    let sc = edited(&dir, "mobile/a1-follower-manoeuvres.toml", &[("duration_s = 25.0", "duration_s = 1.0")]);
    for params in [
        &["follower.k_f_mps=0.1..1:10000000000"][..],
        &["follower.k_f_mps=0.1..1:1000", "sim.control_rate_hz=1000..5000:1000"][..],
    ] {
        let mut c = tacit();
        c.arg("sweep").arg(&sc);
        for p in params {
            c.args(["--param", p]);
        }
        let child = c.arg("--out").arg(dir.join("out")).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        let o = wait_at_most(child, Duration::from_secs(60), &format!("sweep {params:?}"));
        let err = stderr(&o);
        // Refused with a message, not aborted by a failed allocation (a signal).
        assert!(!o.status.success() && o.status.code().is_some(), "{params:?}: {:?} {err}", o.status);
        assert!(err.contains("100000 points") || err.contains("100,000 points"), "{params:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 5: a run shorter than one control period is refused, naming the key and the period.
#[test]
fn a_run_shorter_than_one_period_is_refused() {
    let dir = temp_dir("zero");
    for (file, from) in [
        ("mobile/a1-follower-manoeuvres.toml", "duration_s = 25.0"),
        ("manipulator/b1-sinusoid-1d.toml", "duration_s = 60.0"),
    ] {
        let sc = edited(&dir, file, &[(from, "duration_s = 0.0001")]);
        let o = tacit().arg("check").arg(&sc).output().unwrap();
        assert!(!o.status.success(), "{file}: a zero-tick run passed check: {}", stdout(&o));
        let text = stdout(&o) + &stderr(&o);
        assert!(text.contains("sim.duration_s") && text.contains("control period"), "{file}: {text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 6: B3 with M_t = M_o diverges at 0.42 s; a claim over a window it never reached is not
/// evaluated (never "holds"), the tail errors are not reported as 0, and the run fails.
#[test]
fn claims_over_a_window_the_run_never_reached_are_not_evaluated() {
    let dir = temp_dir("vacuous");
    let sc = edited(
        &dir,
        "manipulator/b3-spatial-transport.toml",
        &[("target_inertia_ratio = 3.0", "target_inertia_ratio = 1.0")],
    );
    let out = dir.join("b3");
    let o = tacit().arg("run").arg(&sc).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    let text = stdout(&o);
    assert!(!o.status.success());
    assert!(text.contains("DIVERGED"), "{text}");
    assert!(!text.contains("[holds]"), "a claim holds on a run that diverged at 0.42 s:\n{text}");
    assert!(text.contains("[not evaluated] obstacle clearance"), "{text}");
    assert!(!text.contains("last quarter: max |e_est| = [0.0000"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed", "{summary:#}");
    assert!(summary["claims"].as_array().unwrap().iter().any(|c| c["verdict"] == "not evaluated"), "{summary:#}");
    assert!(summary["metrics"]["tail_max_abs_e_est"].is_null(), "{}", summary["metrics"]);

    // B1 with the leader's link silent from 1 s to 30 s diverges at 30.08 s, before the last quarter.
    let b1 = edited(&dir, "manipulator/b1-sinusoid-1d.toml", &[]);
    let mut text = std::fs::read_to_string(&b1).unwrap();
    text.push_str("\n[faults]\nseed = 1\n[faults.leader]\nsilent_s = [[1.0, 30.0]]\n");
    std::fs::write(&b1, text).unwrap();
    let out = dir.join("b1");
    let o = tacit().arg("run").arg(&b1).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    let text = stdout(&o);
    assert!(text.contains("DIVERGED"), "{text}");
    assert!(!o.status.success(), "a diverged B1 run succeeded:\n{text}");
    assert!(!text.contains("max |e_est| = 0.0000"), "{text}");
    assert!(text.contains("not evaluated"), "{text}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed", "{summary:#}");
    assert!(summary["metrics"]["tail_max_abs_e_est_m"].is_null(), "{}", summary["metrics"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 8: a scenario "file" that never ends is refused at a size cap, quickly.
#[test]
fn an_endless_scenario_file_is_refused_at_the_size_cap() {
    // Under a 2 GB address-space limit, so that an uncapped read fails instead of eating the machine.
    let child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 2000000; exec \"$0\" check /dev/zero")
        .arg(env!("CARGO_BIN_EXE_tacit"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = wait_at_most(child, Duration::from_secs(60), "tacit check /dev/zero");
    let text = stdout(&o) + &stderr(&o);
    assert_eq!(o.status.code(), Some(2), "bad input exits 2: {text}");
    assert!(text.contains("/dev/zero") && text.contains("1 MiB"), "{text}");
}

/// Defect 9: a missing file's error is printed once.
#[test]
fn a_missing_file_is_reported_once() {
    let dir = temp_dir("missing");
    for cmd in ["run", "check"] {
        let o = tacit().arg(cmd).arg(dir.join("missing.toml")).output().unwrap();
        assert!(!o.status.success());
        let text = stdout(&o) + &stderr(&o);
        assert_eq!(text.matches("no such file").count(), 1, "{cmd}: {text}");
        assert_eq!(o.status.code(), Some(2), "{cmd}: a missing path is bad input: {text}");
        assert!(text.contains("missing.toml"), "{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 9: a reader that goes away (`tacit list | head -2`) ends the command quietly.
#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    let dir = temp_dir("pipe");
    let sc = edited(&dir, "mobile/a1-follower-manoeuvres.toml", &[("duration_s = 25.0", "duration_s = 0.5")]);
    // `check` of 2,000 files writes more than a pipe holds, so its writes must meet the closed pipe.
    let mut check = vec![std::ffi::OsString::from("check")];
    check.extend(std::iter::repeat_n(sc.into_os_string(), 2000));
    for args in [vec!["list".into()], check] {
        let mut child = tacit().args(&args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        // Read one line, then close the pipe, as `head -1` does.
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let o = wait_at_most(child, Duration::from_secs(60), "list");
        let err = stderr(&o);
        assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{:?}: {err}", args[0]);
        assert_eq!(o.status.code(), Some(0), "{:?}: {err}", args[0]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 9: `check` refuses a `[faults]` table that `run` would refuse on the default link, with
/// the same message.
#[test]
fn check_refuses_what_run_refuses_on_the_default_link() {
    let dir = temp_dir("check-faults");
    let sc = edited(&dir, "mobile/a1-follower-manoeuvres.toml", &[("duration_s = 25.0", "duration_s = 0.5")]);
    let mut text = std::fs::read_to_string(&sc).unwrap();
    text.push_str("\n[faults]\nseed = 1\n[faults.follower]\nbit_flip_per_byte = 0.001\n");
    std::fs::write(&sc, text).unwrap();
    let run = tacit().arg("run").arg(&sc).args(["--no-plots", "--out"]).arg(dir.join("out")).output().unwrap();
    assert!(!run.status.success());
    let run_err = stderr(&run);
    let reason = run_err.lines().find_map(|l| l.strip_prefix("error: ")).unwrap_or_else(|| panic!("{run_err}"));
    let check = tacit().arg("check").arg(&sc).output().unwrap();
    let check_text = stdout(&check) + &stderr(&check);
    assert!(!check.status.success(), "check accepted it: {check_text}");
    assert!(check_text.contains(reason), "run says `{reason}`, check says {check_text}");
    // On a byte link the same file runs.
    let o = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "bytes", "--no-plots", "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(completed(&o), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Defect 10: the summary's `final` block is the last sample, t = (steps − 1)/rate, taken before the
/// last integration step (so not the state at t = duration_s).
#[test]
fn the_final_block_is_the_last_sample() {
    let dir = temp_dir("final");
    let sc = edited(&dir, "mobile/a1-follower-manoeuvres.toml", &[("duration_s = 25.0", "duration_s = 0.5")]);
    let out = dir.join("out");
    let o = tacit().arg("run").arg(&sc).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    assert!(completed(&o), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let last: Vec<f64> = trace.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(summary["final"]["t_s"].as_f64().unwrap(), 2499.0 / 5000.0);
    assert_eq!(summary["final"]["t_s"].as_f64().unwrap(), last[0]);
    assert_eq!(summary["final"]["x_l_m"].as_f64().unwrap(), last[1]);
    let _ = std::fs::remove_dir_all(&dir);
}
