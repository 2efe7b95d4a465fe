//! The QEMU processes behind `--link qemu`, and what the user is told when they fail: the emulators
//! die with `tacit` (on SIGINT, SIGTERM, SIGHUP and even SIGKILL), QEMU's own reason reaches the
//! error, a failed start leaves no log behind, and a missing B3 image is named.
//!
//! The signal tests run the `tacit` binary itself: they build it once (`cargo build --release -p
//! tacit-sim --bin tacit`, into this test's own target directory) unless `$TACIT_BIN` names one.
//! Like the other QEMU tests they need `qemu-system-arm` and the images, so they are ignored by a
//! plain `cargo test`; the others need neither.

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};
use tacit_sim::link::qemu::{self, QemuOptions};

/// How long a process may take to die: generous, for a loaded machine.
const DEATH_WAIT: Duration = Duration::from_secs(10);

/// The `tacit` binary (see [`tacit_tests::tacit_binary`]).
fn tacit() -> &'static Path {
    tacit_tests::tacit_binary()
}

fn images_present() -> QemuOptions {
    let o = QemuOptions::default();
    for img in ["leader", "follower"] {
        assert!(
            o.images.join(img).is_file(),
            "firmware image {} missing: build it with `cargo xtask firmware`",
            o.images.join(img).display()
        );
    }
    o
}

/// A fresh, empty temporary directory for one test.
fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacit-qemu-process-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `(pid, parent pid, state)` of every process, from /proc/<pid>/stat.
fn processes() -> Vec<(u32, u32, char)> {
    let mut v = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else { continue };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else { continue };
        // "pid (comm) state ppid ...": comm may hold spaces and parentheses, so split after the last ')'.
        let Some(rest) = stat.rfind(')').map(|i| &stat[i + 1..]) else { continue };
        let mut f = rest.split_whitespace();
        let state = f.next().and_then(|s| s.chars().next()).unwrap_or('?');
        let Some(ppid) = f.next().and_then(|s| s.parse().ok()) else { continue };
        v.push((pid, ppid, state));
    }
    v
}

/// The children of `parent` whose command line names QEMU.
fn qemu_children(parent: u32) -> Vec<u32> {
    processes()
        .into_iter()
        .filter(|&(pid, ppid, state)| ppid == parent && state != 'Z' && is_qemu(pid))
        .map(|(pid, _, _)| pid)
        .collect()
}

fn is_qemu(pid: u32) -> bool {
    std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| String::from_utf8_lossy(&c).contains("qemu-system-arm"))
}

/// True while `pid` is a live (not zombie) QEMU.
fn alive(pid: u32) -> bool {
    processes().iter().any(|&(p, _, state)| p == pid && state != 'Z') && is_qemu(pid)
}

/// Polls `cond` every 20 ms for at most `limit`.
fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    loop {
        if cond() {
            return true;
        }
        if start.elapsed() > limit {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A `tacit run … --link qemu` under test, and the QEMU processes it started. Whatever the test
/// asserts, dropping it kills exactly these processes, so a failing test leaves none behind.
struct Run {
    child: Child,
    qemus: Vec<u32>,
    out: PathBuf,
}

impl Run {
    /// Starts A1 at 1 kHz (25 s of simulated time) over QEMU and waits until both emulators exist and
    /// the run is under way (the leader's log says it is configured).
    fn start(tag: &str) -> Run {
        let _ = images_present();
        let out = temp_dir(tag);
        let scenario = tacit_tests::scenario_path("a1-follower-manoeuvres-1khz");
        let mut cmd = Command::new(tacit());
        // tacit leaves a signal ignored when it started ignored (nohup), as it should; these tests
        // are about the signals it catches, so its child gets the default dispositions whatever
        // this test process inherited.
        use std::os::unix::process::CommandExt;
        // SAFETY: the closure runs in the forked child before exec and only calls signal(2), which
        // is async-signal-safe, allocating nothing.
        unsafe {
            cmd.pre_exec(|| {
                for sig in [libc::SIGHUP, libc::SIGINT, libc::SIGTERM] {
                    libc::signal(sig, libc::SIG_DFL);
                }
                Ok(())
            });
        }
        let child = cmd
            .arg("run")
            .arg(&scenario)
            .args(["--link", "qemu", "--no-plots", "--out"])
            .arg(&out)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("cannot start tacit");
        let mut run = Run { child, qemus: Vec::new(), out };
        let pid = run.child.id();
        let started = wait_until(Duration::from_secs(60), || {
            for q in qemu_children(pid) {
                if !run.qemus.contains(&q) {
                    run.qemus.push(q);
                }
            }
            run.qemus.len() == 2
                && std::fs::read_to_string(run.out.join("follower.log")).is_ok_and(|l| l.contains("configured"))
        });
        assert!(started, "tacit did not start two configured QEMUs (found {:?})", run.qemus);
        assert!(run.child.try_wait().unwrap().is_none(), "tacit ended before the signal");
        run
    }

    fn signal(&self, sig: &str) {
        let s = Command::new("kill").arg(format!("-{sig}")).arg(self.child.id().to_string()).status().unwrap();
        assert!(s.success(), "kill -{sig} failed");
    }

    /// tacit's exit status, waiting at most `DEATH_WAIT`, and its stderr.
    fn exit(&mut self) -> (ExitStatus, String) {
        let mut status = None;
        let ended = wait_until(DEATH_WAIT, || {
            status = self.child.try_wait().unwrap();
            status.is_some()
        });
        assert!(ended, "tacit still running {DEATH_WAIT:?} after the signal");
        let mut err = String::new();
        if let Some(mut e) = self.child.stderr.take() {
            use std::io::Read;
            let _ = e.read_to_string(&mut err);
        }
        (status.unwrap(), err)
    }

    /// Asserts that every QEMU this run started is gone within `DEATH_WAIT`.
    fn assert_emulators_gone(&self, after: &str) {
        let gone = wait_until(DEATH_WAIT, || self.qemus.iter().all(|&q| !alive(q)));
        let left: Vec<u32> = self.qemus.iter().copied().filter(|&q| alive(q)).collect();
        assert!(gone, "QEMU processes {left:?} still running {DEATH_WAIT:?} after {after}");
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        for &q in &self.qemus {
            if alive(q) {
                let _ = Command::new("kill").arg("-KILL").arg(q.to_string()).status();
            }
        }
        let _ = std::fs::remove_dir_all(&self.out);
    }
}

/// A catchable signal: tacit stops both emulators and exits with 128 + the signal's number, saying so.
fn stops_emulators_on(sig: &str, code: i32) {
    let mut run = Run::start(&sig.to_lowercase());
    run.signal(sig);
    let (status, err) = run.exit();
    run.assert_emulators_gone(&format!("SIG{sig}"));
    assert_eq!(status.code(), Some(code), "exit status after SIG{sig} ({status}); stderr:\n{err}");
    assert!(err.contains("QEMU processes stopped"), "stderr after SIG{sig}:\n{err}");
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn sigterm_stops_the_emulators_and_exits_143() {
    stops_emulators_on("TERM", 143);
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn sighup_stops_the_emulators_and_exits_129() {
    stops_emulators_on("HUP", 129);
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn sigint_stops_the_emulators_and_exits_130() {
    stops_emulators_on("INT", 130);
}

/// SIGKILL cannot be caught: the emulators die with their parent all the same (parent-death signal).
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn sigkill_of_tacit_takes_the_emulators_with_it() {
    let mut run = Run::start("kill");
    run.signal("KILL");
    let (status, _) = run.exit();
    assert_eq!(status.signal(), Some(9), "{status}");
    run.assert_emulators_gone("SIGKILL");
}

/// An emulator that refuses its options (here `-icount shift=99`): the error carries QEMU's own
/// message, not just "link closed before the reply".
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn qemu_refusing_its_options_reports_why() {
    let _ = images_present();
    let out = temp_dir("icount");
    let scenario = tacit_tests::scenario_path("a1-follower-manoeuvres-1khz");
    let o = Command::new(tacit())
        .arg("run")
        .arg(&scenario)
        .args(["--link", "qemu", "--no-plots", "--icount-shift", "99", "--out"])
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let empty_logs: Vec<String> = ["leader.log", "follower.log"]
        .iter()
        .filter(|l| std::fs::metadata(out.join(l)).is_ok_and(|m| m.len() == 0))
        .map(|l| l.to_string())
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(empty_logs.is_empty(), "QEMUs that never ran left empty logs {empty_logs:?}");
    assert_eq!(o.status.code(), Some(3), "an emulator failure exits 3: {}; stderr:\n{err}", o.status);
    assert!(err.contains("QEMU exited"), "stderr does not say QEMU exited:\n{err}");
    assert!(err.to_lowercase().contains("shift"), "stderr does not carry QEMU's reason (about the shift):\n{err}");
}

/// The same at the library level, for a QEMU that dies mid-run: the link error names QEMU's exit
/// status and carries what it printed on stderr.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn a_link_to_a_dead_qemu_says_it_exited() {
    use tacit_controllers::{Configure, Follower};
    use tacit_sim::link::RobotLink;
    let mut opts = images_present();
    opts.icount_shift = Some(99);
    let sc = tacit_tests::load("a1-follower-manoeuvres-1khz");
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.follower };
    // QEMU may reject the option before or after connecting; either way the error says why.
    let e = match qemu::link::<Follower>(&opts, "follower") {
        Err(e) => e.to_string(),
        Ok(mut l) => l.configure(&cfg).expect_err("a QEMU with shift=99 answered").to_string(),
    };
    assert!(e.contains("QEMU exited") && e.to_lowercase().contains("shift"), "{e}");
}

/// An emulator that cannot be started leaves no (empty) log behind, nor the log directory it made.
#[test]
fn a_missing_emulator_leaves_no_log() {
    let dir = temp_dir("missing-emulator");
    let images = dir.join("images");
    std::fs::create_dir_all(&images).unwrap();
    // Stand-in image files: the emulator never gets to read them.
    for img in ["leader", "follower"] {
        std::fs::write(images.join(img), b"not an ELF").unwrap();
    }
    let logs = dir.join("out");
    let opts = QemuOptions {
        qemu: dir.join("no-such-qemu-system-arm"),
        images,
        log_dir: Some(logs.clone()),
        ..Default::default()
    };
    let e = qemu::spawn(&opts, "leader").expect_err("a missing emulator started").to_string();
    let (log_left, dir_left) = (logs.join("leader.log").exists(), logs.exists());
    let _ = std::fs::remove_dir_all(&dir);
    assert!(e.contains("not found"), "{e}");
    assert!(!log_left, "a failed start left leader.log behind");
    assert!(!dir_left, "a failed start left the (empty) log directory it made behind");
}

/// An emulator that starts but exits at once (here `false`) leaves no empty log either, and its exit
/// status is in the error.
#[test]
fn an_emulator_that_exits_at_once_leaves_no_log() {
    let dir = temp_dir("false-emulator");
    let images = dir.join("images");
    std::fs::create_dir_all(&images).unwrap();
    std::fs::write(images.join("follower"), b"not an ELF").unwrap();
    let logs = dir.join("out");
    let opts = QemuOptions { qemu: PathBuf::from("false"), images, log_dir: Some(logs.clone()), ..Default::default() };
    let e = qemu::spawn(&opts, "follower").expect_err("`false` connected").to_string();
    let log_left = logs.join("follower.log").exists();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(e.contains("QEMU exited"), "{e}");
    assert!(!log_left, "a failed start left follower.log behind");
}

/// B3 (spatial, 9 joints) runs on its own images, `arm6-leader` and `arm6-follower`: with an image
/// folder that lacks them, `--link qemu` names the missing one and says how to build it, before any
/// emulator starts.
#[test]
fn b3_over_qemu_without_its_images_names_them() {
    use tacit_sim::arms::{ArmSim, SpatialScenario};
    let p = tacit_sim::default_scenario_dir().join("manipulator/b3-spatial-transport.toml");
    let sc = SpatialScenario::load(&p).unwrap();
    let dir = temp_dir("b3-no-images");
    std::fs::create_dir_all(&dir).unwrap();
    let opts = QemuOptions { images: dir.clone(), ..Default::default() };
    let e = ArmSim::new_qemu(&sc, &opts).err().expect("B3 ran without its images").to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(e.contains("arm6-leader") && e.contains("not found"), "{e}");
    assert!(e.contains("cargo xtask firmware"), "{e}");
}

/// `free-run` at a rate above what the timer images sustain: the image refuses the `Configure`, and
/// `tacit` says why in the image's words (the key, the rule, the limit) and exits 2 (a value it cannot
/// take), with nothing run. (It used to run and fail with a raw `os error 11`.)
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn free_run_above_the_timer_images_rate_is_refused_in_their_words() {
    let _ = images_present();
    let out = temp_dir("free-run-rate");
    let scenario = tacit_tests::scenario_path("a5-closed-loop-backward-pos-robot");
    let o = Command::new(tacit())
        .arg("free-run")
        .arg(&scenario)
        .args(["--seconds", "0.5", "--rate-hz", "5000", "--out"])
        .arg(&out)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "a refused rate is bad input: {}; stderr:\n{err}", o.status);
    assert!(err.contains("`control_rate_hz` must be ≤ 2000 Hz, the most this image sustains"), "stderr:\n{err}");
}
