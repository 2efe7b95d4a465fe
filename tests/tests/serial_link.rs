//! `tacit run --link serial` without a board: the mps2-an386 follower image in QEMU with its UART on
//! a pseudo-terminal stands for a NUCLEO on /dev/ttyACM0 (the pty is a tty, opened, locked and
//! set raw as a USB CDC port is; its baud rate is not real). Over it a short Scenario A run is bit
//! for bit the `--link bytes` run; a wrong image is refused at its Hello; a QEMU killed mid-run (the
//! cable pulled) stops the run at the tick it happened, and the output folder holds only `FAILED`.
//! On bare ptys (no QEMU): a missing port, a busy one, one nobody answers on, and one that answers
//! garbage (what a wrong baud rate looks like) each get their own error.
//!
//! The QEMU tests need `qemu-system-arm` and the images (`cargo xtask firmware`), so a plain
//! `cargo test` skips them (ignored); `cargo xtask ci` runs them with `--include-ignored`.

#[path = "common/board.rs"]
mod board;

use board::{image, tacit, Pty, QemuBoard};
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A1 at 1 kHz; `seconds` of it (the file runs 25 s).
fn a1(seconds: f64) -> Vec<String> {
    let sc = tacit_tests::scenario_path("a1-follower-manoeuvres-1khz");
    vec![sc.display().to_string(), "--set".into(), format!("sim.duration_s={seconds}")]
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacit-serial-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `tacit run <args> --no-plots --out <out>`.
fn run(args: &[String], extra: &[&str], out: &Path) -> Output {
    Command::new(tacit())
        .arg("run")
        .args(args)
        .args(extra)
        .args(["--no-plots", "--out"])
        .arg(out)
        .stdin(Stdio::null())
        .output()
        .expect("cannot run tacit")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn port_args(port: &Path) -> Vec<String> {
    vec!["--link".into(), "serial".into(), "--port".into(), port.display().to_string()]
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn a1_over_a_qemu_pty_is_bit_exact_with_bytes() {
    let board = QemuBoard::boot(&image("follower"));
    let (serial, bytes) = (temp_dir("exact-serial"), temp_dir("exact-bytes"));
    let mut args = a1(1.0);
    args.extend(port_args(&board.port));
    let o = run(&args, &[], &serial);
    // A1 cut to 1 s fails its settling claims (not evaluated: too short), so the exit is non-zero;
    // the run itself must have gone through: a summary and every tick.
    let (err, said) = (stderr(&o), String::from_utf8_lossy(&o.stdout).into_owned());
    assert!(said.contains("1000 ticks in"), "the serial run did not finish: {said}\n{err}");
    assert!(err.contains("leader: no serial port given for it, so it runs in-process"), "{err}");
    let b = run(&a1(1.0), &["--link", "bytes"], &bytes);
    assert_eq!(b.status.code(), o.status.code(), "bytes: {}", stderr(&b));
    let (ts, tb) = (std::fs::read(serial.join("trace.csv")).unwrap(), std::fs::read(bytes.join("trace.csv")).unwrap());
    assert!(ts.len() > 100_000, "trace.csv has {} bytes", ts.len());
    assert!(ts == tb, "trace.csv over the pty differs from bytes' ({} vs {} bytes)", ts.len(), tb.len());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(serial.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["link"], "serial", "{summary}");
    for d in [serial, bytes] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn a_leader_image_on_the_followers_port_is_refused_at_hello() {
    let board = QemuBoard::boot(&image("leader"));
    let out = temp_dir("wrong-image");
    let mut args = a1(1.0);
    args.extend(port_args(&board.port));
    let start = Instant::now();
    let o = run(&args, &[], &out);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("wrong image") && err.contains("answered Hello as a mobile leader"), "{err}");
    assert!(start.elapsed() < Duration::from_secs(10), "took {:?}", start.elapsed());
    assert!(!out.join("summary.json").exists() && !out.join("trace.csv").exists());
    let _ = std::fs::remove_dir_all(out);
}

/// The tick a "stopped at tick N" message names.
fn stopped_at(err: &str) -> Option<u64> {
    let rest = err.split("the run stopped at tick ").nth(1)?;
    rest.split(|c: char| !c.is_ascii_digit()).next()?.parse().ok()
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn a_cable_pulled_mid_run_stops_the_run_at_its_tick() {
    let mut board = QemuBoard::boot(&image("follower"));
    let out = temp_dir("pulled");
    let mut args = a1(25.0);
    args.extend(port_args(&board.port));
    let mut child = Command::new(tacit())
        .arg("run")
        .args(&args)
        .args(["--no-plots", "--out"])
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Well into the run (a tick takes a few ms over QEMU's UART), then the cable.
    std::thread::sleep(Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "tacit ended before the cable was pulled");
    board.pull_the_cable();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            panic!("tacit still running 10 s after the cable was pulled");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert_eq!(status.code(), Some(3), "{err}");
    let tick = stopped_at(&err).unwrap_or_else(|| panic!("no tick named: {err}"));
    assert!(tick > 0 && tick < 25_000, "stopped at tick {tick}: {err}");
    assert!(err.contains(&format!("follower on {}", board.port.display())), "{err}");
    // All or nothing: no trace, no summary claiming a run, the error in FAILED.
    for f in ["trace.csv", "summary.json"] {
        assert!(!out.join(f).exists(), "{f} written for a run that stopped at tick {tick}");
    }
    let failed = std::fs::read_to_string(out.join("FAILED")).unwrap();
    assert!(failed.contains(&format!("stopped at tick {tick}")), "{failed}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_missing_port_is_named_and_nothing_is_written() {
    let out = temp_dir("missing");
    let port = Path::new("/dev/tacit-no-such-port");
    let mut args = a1(1.0);
    args.extend(port_args(port));
    let o = run(&args, &[], &out);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("serial port /dev/tacit-no-such-port not found"), "{err}");
    assert!(!out.exists(), "the output folder was touched");
}

#[test]
fn a_silent_port_times_out_naming_it_and_the_image_it_expected() {
    let pty = Pty::open();
    let out = temp_dir("silent");
    let mut args = a1(1.0);
    args.extend(port_args(&pty.port));
    let start = Instant::now();
    let o = run(&args, &["--reply-timeout-ms", "300"], &out);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let want =
        format!("follower on {}: no answer to Hello within 300ms: expected the mobile follower", pty.port.display());
    assert!(err.contains(&want), "{err}");
    assert!(start.elapsed() < Duration::from_secs(5), "took {:?}", start.elapsed());
    assert!(!out.join("summary.json").exists());
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn garbage_from_the_port_says_check_the_baud_rate() {
    let pty = Pty::open();
    let mut answer = pty.master.try_clone().unwrap();
    // The "board" answers every byte with three of noise (zeros among them, so frames end), as a
    // UART at another baud rate does.
    std::thread::spawn(move || {
        let mut buf = [0u8; 256];
        let mut x: u32 = 0x1234_5678;
        while let Ok(n @ 1..) = answer.read(&mut buf) {
            let noise: Vec<u8> = (0..3 * n)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 17;
                    x ^= x << 5;
                    x as u8
                })
                .collect();
            if answer.write_all(&noise).is_err() {
                break;
            }
        }
    });
    let out = temp_dir("garbage");
    let mut args = a1(1.0);
    args.extend(port_args(&pty.port));
    let o = run(&args, &["--reply-timeout-ms", "300", "--baud", "115200"], &out);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("no valid frame in the") && err.contains("check the baud rate (--baud 115200"), "{err}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_busy_port_is_refused_as_busy() {
    let pty = Pty::open();
    // Another program holding the port: an exclusive lock on it, as tacit (serialport) takes one.
    let holder = std::fs::OpenOptions::new().read(true).write(true).open(&pty.port).unwrap();
    // SAFETY: flock on a descriptor this test owns.
    assert_eq!(unsafe { libc::flock(holder.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) }, 0);
    let out = temp_dir("busy");
    let mut args = a1(1.0);
    args.extend(port_args(&pty.port));
    let o = run(&args, &["--reply-timeout-ms", "300"], &out);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains(&format!("follower on {}: the port is busy", pty.port.display())), "{err}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn ports_without_the_serial_link_are_refused() {
    let out = temp_dir("no-link");
    let o = run(&a1(1.0), &["--port", "/dev/null"], &out);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the link is inproc: add --link serial"), "{err}");
    let o = run(&a1(1.0), &["--link", "serial"], &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--link serial needs a board's port"), "{}", stderr(&o));
    assert!(!out.exists(), "the output folder was touched");
    let o = run(&a1(1.0), &["--link", "serial", "--leader-port", "/dev/null", "--port", "/dev/null"], &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("serial port /dev/null is given to two robots"), "{}", stderr(&o));
    assert!(!out.exists(), "the output folder was touched");
    // A1 has one follower: a second follower port would go unused.
    let pty = Pty::open();
    let second = pty.port.display().to_string();
    let o = run(&a1(1.0), &["--link", "serial", "--follower-port", "/dev/tty", "--follower-port", &second], &out);
    let err = stderr(&o);
    assert!(
        err.contains(&format!("2 follower ports given, but the scenario has 1 follower: {second} would go unused")),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn free_run_drives_a_timer_driven_follower_on_its_port() {
    use tacit_sim::commands::free_run;
    let timer_image = free_run::default_images().join("follower-timer");
    assert!(timer_image.is_file(), "{} missing: build it with `cargo xtask firmware`", timer_image.display());
    let board = QemuBoard::boot(&timer_image);
    let sc = tacit_tests::load("a5-closed-loop-backward-pos-robot");
    let mut opts = tacit_tests::qemu_io::options(None);
    opts.images = free_run::default_images();
    opts.serial.followers = vec![board.port.clone()];
    assert_eq!(
        free_run::describe_link(&opts),
        format!("timer-driven (free-running): leader in qemu, follower on serial {}", board.port.display())
    );
    let r = free_run::run(&sc, &opts, 2.0).unwrap();
    println!("{}", free_run::describe(&r, sc.sim.control_rate_hz));
    assert_eq!(r.ticks, 2000);
    // The follower's image ran its own periods over the port: commands on fresh frames, every
    // period's frame sent or withheld, as over QEMU's socket (tests/qemu_timer.rs). Its timing is
    // the machine's, so the claims are not judged here.
    let t = &r.follower;
    assert!(t.fresh > 0, "no command on a fresh frame over the pty: {t:?}");
    assert!(t.undecoded_frames <= 1, "{t:?}");
    assert!(t.commands >= t.fresh + t.held + t.link_lost, "{t:?}");
    assert_eq!(t.frames_sent + t.withheld_frames, r.ticks, "{t:?}");
}
