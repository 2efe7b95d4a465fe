//! The timer-driven images in QEMU: their own period (no `Tick` frames), the rate they refuse, the
//! watchdog that follows their rate, and the `OVERRUN` flag of a period they cannot keep.
//!
//! Like the other qemu_*.rs tests these need `qemu-system-arm` and the images (`cargo xtask firmware`), so a
//! plain `cargo test` skips them (ignored); `cargo xtask ci` runs them with `--include-ignored`.

use std::io::{Read, Write};
use tacit_controllers::protocol::wire::{FromRobot, ToRobot};
use tacit_controllers::{flags, Configure, Controller, Follower, FollowerParams, FollowerSensors, Mode};
use tacit_sim::link::qemu::{self, QemuOptions};
use tacit_tests::load;
use tacit_tests::qemu_io::{decode_all, decode_replies, enc, log_dir, read_frames, wait_for_log};

type Msg = ToRobot<FollowerParams, FollowerSensors>;

/// The highest rate the timer images accept (boards/mps2-an386/src/lib.rs, `TIMER_MAX_RATE_HZ`).
const MAX_RATE_HZ: f32 = 2000.0;

fn timer_options(log_dir: Option<std::path::PathBuf>) -> QemuOptions {
    let images =
        tacit_sim::default_scenario_dir().join("../boards/mps2-an386/target/timer/thumbv7em-none-eabihf/release");
    for img in ["follower-timer", "leader-timer"] {
        assert!(images.join(img).is_file(), "{} missing: build it with `cargo xtask firmware`", images.display());
    }
    QemuOptions { images, log_dir, ..Default::default() }
}

fn follower_cfg(rate_hz: f32, hold_ticks: u16) -> Configure<FollowerParams> {
    Configure { control_rate_hz: rate_hz, hold_ticks, params: load("a1-follower-manoeuvres-1khz").follower }
}

fn sensors(i: usize) -> FollowerSensors {
    FollowerSensors { force_n: 40.0 - i as f32, torque_nm: 8.0 - 0.5 * i as f32, ..Default::default() }
}

/// The timer-driven follower image (`cargo xtask firmware` builds it with `--features timer`): no
/// `Tick` frame is ever sent, and it still answers every period on its own: on the one sensor frame
/// it got (running), then holding it for `hold_ticks` periods (STALE), then braking (zero command,
/// LinkLost) for as long as no frame comes. Its first command equals the host controller's step on
/// that frame, bit for bit.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn the_timer_driven_image_runs_its_periods_without_tick_frames() {
    let opts = timer_options(None);
    let cfg = follower_cfg(1000.0, 3);
    let sensors: Vec<FollowerSensors> = (0..1).map(sensors).collect();
    let mut t = qemu::spawn(&opts, "follower-timer").unwrap();
    let s = t.stream();
    let mut stream = enc(0, &Msg::Hello);
    stream.extend(enc(1, &Msg::Configure(cfg)));
    stream.extend(enc(2, &Msg::Sensors(sensors[0])));
    s.write_all(&stream).unwrap();
    // The Identity, the Configure's acknowledgement, then 30 periods.
    let want = 2 + 30;
    let mut got = Vec::new();
    let mut buf = [0u8; 256];
    while got.iter().filter(|&&b| b == 0).count() < want {
        let n = s.read(&mut buf).expect("replies from the timer-driven image");
        assert!(n > 0, "UART closed");
        got.extend_from_slice(&buf[..n]);
    }
    drop(t);
    let cmds = decode_all(&got);
    assert!(cmds.len() >= 21, "{} commands", cmds.len());
    assert_eq!(cmds[0].status.mode, Mode::Ready, "the Configure's acknowledgement");
    // Periods that came before the sensor frame did are idle (Ready, zero command).
    let first_run = cmds[1..].iter().position(|c| c.status.mode != Mode::Ready).expect("a period that ran");
    assert!(cmds[1..=first_run].iter().all(|c| c.u_mps == 0.0 && c.r_radps == 0.0));
    let periods = &cmds[1 + first_run..];
    assert!(periods.len() > cfg.hold_ticks as usize + 2, "{} periods after the frame", periods.len());
    let mut host = Follower::new();
    host.configure(&cfg).unwrap();
    let first = host.step(&sensors[0]);
    assert_eq!(
        (periods[0].u_mps.to_bits(), periods[0].r_radps.to_bits()),
        (first.u_mps.to_bits(), first.r_radps.to_bits())
    );
    assert!(periods[0].status.mode == Mode::Running && periods[0].status.flags & flags::STALE == 0);
    let hold = cfg.hold_ticks as usize;
    for (k, c) in periods[1..=hold].iter().enumerate() {
        assert!(
            c.status.mode == Mode::Running && c.status.flags & flags::STALE != 0,
            "period {}: {:?}",
            k + 1,
            c.status
        );
    }
    for c in &periods[hold + 1..] {
        assert_eq!(c.status.mode, Mode::LinkLost, "{:?}", c.status);
        assert!(c.u_mps == 0.0 && c.r_radps == 0.0);
    }
}

/// At 5 Hz the watchdog's timeout is three periods (600 ms), so the enable line stays up between
/// periods: with a sensor frame every 100 ms, every period runs the law on a fresh frame and the
/// watchdog never fires. (With the old fixed 100 ms it dropped the line after every period.)
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn at_5_hz_the_watchdog_keeps_the_line_up_between_periods() {
    let dir = log_dir("timer-5hz");
    let mut t = qemu::spawn(&timer_options(Some(dir.clone())), "follower-timer").unwrap();
    let s = t.stream();
    let mut seq = 0;
    s.write_all(&enc(seq, &Msg::Configure(follower_cfg(5.0, 2)))).unwrap();
    let ack = decode_all(&read_frames(s, 1));
    assert_eq!(ack[0].status.mode, Mode::Ready, "{ack:?}");
    // 2.2 s of frames every 100 ms: 11 periods or so, each on a fresh frame.
    for i in 0..22 {
        seq += 1;
        s.write_all(&enc(seq, &Msg::Sensors(sensors(i % 6)))).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    s.set_nonblocking(true).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    while let Ok(n) = s.read(&mut buf) {
        if n == 0 {
            break;
        }
        got.extend_from_slice(&buf[..n]);
    }
    let cmds = decode_all(&got);
    let running = cmds.iter().filter(|c| c.status.mode == Mode::Running).count();
    assert!(running >= 8, "{} periods ran the law in 2.2 s at 5 Hz: {cmds:?}", running);
    assert!(
        cmds.iter().all(|c| c.status.flags & (flags::STALE | flags::OVERRUN) == 0),
        "a frame every 100 ms: no held frame, no overrun: {cmds:?}"
    );
    let log = wait_for_log(&dir.join("follower-timer.log"), |l| l.contains("mode: ready -> running"));
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(log.contains("mode: ready -> running"), "{log}");
    assert!(!log.contains("watchdog:"), "the watchdog fired at 5 Hz: {log}");
}

/// A rate above the image's maximum is refused at `Configure`, with the reason (on the wire and in
/// the log), and the configuration in force stays; the maximum itself is accepted. Both roles.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn a_rate_above_the_timer_images_maximum_is_refused() {
    use tacit_controllers::{LeaderParams, LeaderSensors};
    for image in ["follower-timer", "leader-timer"] {
        let dir = log_dir(&format!("timer-max-{image}"));
        let mut t = qemu::spawn(&timer_options(Some(dir.clone())), image).unwrap();
        let s = t.stream();
        let (above, at): (Vec<u8>, Vec<u8>) = if image == "follower-timer" {
            (
                enc(0, &Msg::Configure(follower_cfg(2.5 * MAX_RATE_HZ, 3))),
                enc(1, &Msg::Configure(follower_cfg(MAX_RATE_HZ, 3))),
            )
        } else {
            let p = load("a5-closed-loop-backward-pos-1khz").leader;
            let c = |hz| {
                ToRobot::<LeaderParams, LeaderSensors>::Configure(Configure {
                    control_rate_hz: hz,
                    hold_ticks: 3,
                    params: p,
                })
            };
            (enc(0, &c(MAX_RATE_HZ + 1.0)), enc(1, &c(MAX_RATE_HZ)))
        };
        s.write_all(&above).unwrap();
        let refused = decode_replies(&read_frames(s, 1));
        match &refused[0] {
            FromRobot::Refused(r) => {
                assert_eq!(r.param(), "control_rate_hz", "{image}: {r:?}");
                assert_eq!(r.hi, MAX_RATE_HZ, "{image}: {r:?}");
                assert_eq!(r.mode, Mode::Unconfigured, "{image}: the robot stays unconfigured");
            }
            other => panic!("{image}: a rate above the maximum was answered with {other:?}"),
        }
        s.write_all(&at).unwrap();
        let ack = decode_all(&read_frames(s, 1));
        assert_eq!(ack[0].status.mode, Mode::Ready, "{image}: the maximum is accepted: {ack:?}");
        let log = wait_for_log(&dir.join(format!("{image}.log")), |l| l.contains("configured; ready"));
        drop(t);
        let _ = std::fs::remove_dir_all(&dir);
        assert!(
            log.contains(&format!("configuration refused: `control_rate_hz` must be ≤ {MAX_RATE_HZ} Hz")),
            "{image}: {log}"
        );
        assert!(log.contains(&format!("up to {MAX_RATE_HZ} Hz")), "{image}: the boot line states the limit: {log}");
    }
}

/// A period the image cannot keep is flagged `OVERRUN`. Under `-icount shift=10` every instruction
/// takes 1 µs of virtual time, so a follower period (a few thousand instructions) cannot fit in
/// 500 µs at 2 kHz: every command after the first period carries the flag, and the log says so once.
/// At 20 Hz, with 50,000 instructions a period, the same image keeps up: no command is flagged.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn a_period_the_image_cannot_keep_is_flagged_overrun() {
    for (rate, overrun) in [(MAX_RATE_HZ, true), (20.0, false)] {
        let dir = log_dir(&format!("timer-overrun-{rate}"));
        let mut opts = timer_options(Some(dir.clone()));
        opts.icount_shift = Some(10);
        let mut t = qemu::spawn(&opts, "follower-timer").unwrap();
        let s = t.stream();
        let mut stream = enc(0, &Msg::Configure(follower_cfg(rate, 1000)));
        stream.extend(enc(1, &Msg::Sensors(sensors(0))));
        s.write_all(&stream).unwrap();
        let cmds = decode_all(&read_frames(s, 1 + 20));
        let log = wait_for_log(&dir.join("follower-timer.log"), |l| !overrun || l.contains("overrun:"));
        drop(t);
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(cmds[0].status.mode, Mode::Ready, "{rate} Hz: {cmds:?}");
        let periods = &cmds[2..];
        let flagged = periods.iter().filter(|c| c.status.flags & flags::OVERRUN != 0).count();
        if overrun {
            assert_eq!(flagged, periods.len(), "{rate} Hz under icount: every period overruns: {periods:?}");
            assert_eq!(log.matches("overrun:").count(), 1, "{log}");
        } else {
            assert_eq!(flagged, 0, "{rate} Hz keeps up: {periods:?}");
            assert!(!log.contains("overrun:"), "{log}");
        }
    }
}

/// Free-running SIL (`tacit free-run`): the robot-grade A5 at 1 kHz for 4 s against the
/// timer-driven images, the host pacing the plant in real time (the file's noise applied, its
/// simulated latency replaced by the link's own). Both loops must run on their own clocks (commands
/// on fresh frames from both, every reply decoded) and every period must send its frame or withhold
/// it (at most `IN_FLIGHT` unread).
///
/// The funnel (Theorem 2.1) is judged against the measured timing, not hoped for: the tuning keeps it
/// with σ = 1 N at 5 ticks of latency (`tacit robustness`, the guide's "Faults and bad input"), so when
/// both robots' median sensor age is within 5 periods the funnel must hold at every sample. A run
/// whose link was slower than that (a loaded machine) is outside what the tuning claims: it is
/// printed as not judged, with its ages. Six 25–40 s runs of A5 and A1 on an idle machine had median
/// ages of 2.0–3.2 ms and all held (the guide's "Hardware in the loop").
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn free_running_sil_reports_jitter_and_sensor_age() {
    use tacit_sim::commands::free_run;
    let sc = load("a5-closed-loop-backward-pos-robot");
    let rate = sc.sim.control_rate_hz;
    assert_eq!(rate, 1000.0);
    let mut opts = tacit_tests::qemu_io::options(None);
    opts.images = free_run::default_images();
    let r = free_run::run(&sc, &opts, 4.0).unwrap();
    println!("{}", free_run::describe(&r, rate));
    assert_eq!(r.ticks, 4000);
    assert!(r.sensor_faults.as_ref().is_some_and(|f| !f.follower.sensor.is_empty() && f.follower.latency_ticks == 0));
    for (robot, t) in [("leader", &r.leader), ("follower", &r.follower)] {
        assert!(t.fresh > 0, "{robot}: no command on a fresh frame: {t:?}");
        // At most the one partial frame the configuration's reader may have left behind.
        assert!(t.undecoded_frames <= 1, "{robot}: {t:?}");
        assert!(t.commands >= t.fresh + t.held + t.link_lost, "{robot}: {t:?}");
        assert!(t.min_age_ms.is_finite() && t.max_age_ms >= t.median_age_ms, "{robot}: {t:?}");
        assert_eq!(t.frames_sent + t.withheld_frames, r.ticks, "{robot}: {t:?}");
    }
    // The latency the tuning keeps the funnel at, in ms at this rate.
    let tolerated_ms = 5.0 * 1e3 / rate;
    let worst_median = r.leader.median_age_ms.max(r.follower.median_age_ms);
    let funnel = r.claims.iter().find(|c| c.text.contains("Theorem 2.1")).expect("the funnel claim");
    if worst_median <= tolerated_ms {
        assert!(funnel.holds, "median sensor age {worst_median:.2} ms ≤ {tolerated_ms} ms, yet: {funnel:?}");
        println!("funnel judged (median age {worst_median:.2} ms ≤ {tolerated_ms} ms): {}", funnel.measured);
    } else {
        println!(
            "funnel not judged: median sensor age {worst_median:.2} ms exceeds the {tolerated_ms} ms the tuning \
             claims (a loaded machine); {}",
            funnel.measured
        );
    }
}
