//! The images' safety under a faulty link: corrupted UART bytes, a silent host (the watchdog drops
//! the enable line), refused configurations, and the wrong image named at once.
//!
//! These need `qemu-system-arm` and the images (`cargo xtask firmware`), so a plain `cargo test`
//! skips them (ignored); `cargo xtask ci` builds the images and runs them with `--include-ignored`.

use std::io::Write;
use std::time::{Duration, Instant};
use tacit_controllers::protocol::wire::FromRobot;
use tacit_controllers::{flags, Configure, Follower, FollowerParams, FollowerSensors, Leader, Mode};
use tacit_sim::link::qemu::{self};
use tacit_sim::Scenario;
use tacit_tests::load;
use tacit_tests::qemu_io::options;
use tacit_tests::qemu_io::{decode_replies, enc, read_replies};

/// Corrupted UART bytes at 10⁻³ per byte on both robots' sensor frames, A5-1khz in full over QEMU:
/// the firmware rejects every damaged frame (none gets through: each is counted, and the run equals
/// the host's `bytes` run under the same faults bit for bit), and the claims hold at the end.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn corrupted_uart_bytes_are_rejected_and_the_claims_hold() {
    let p = tacit_tests::scenario_path("a5-closed-loop-backward-pos-1khz");
    let text = std::fs::read_to_string(&p).unwrap();
    let faults =
        "[faults]\nseed = 5\n[faults.leader]\nbit_flip_per_byte = 1e-3\n[faults.follower]\nbit_flip_per_byte = 1e-3\n";
    let sc = Scenario::parse(&format!("{text}\n{faults}"), "a5+faults").unwrap();
    let run = |link| {
        let opts = tacit_sim::RunOptions { qemu: options(None), ..tacit_sim::RunOptions::in_memory(link) };
        tacit_sim::run_scenario(&sc, &opts).unwrap().summary
    };
    let chip = run(tacit_sim::LinkKind::Qemu);
    let host = run(tacit_sim::LinkKind::Bytes);
    let m = &chip.metrics;
    for (i, robot) in ["leader", "follower"].iter().enumerate() {
        let damaged = chip.fault_counts[i].sensor_frames_damaged;
        assert!(damaged > 100, "{robot}: only {damaged} damaged frames");
        assert_eq!(chip.fault_counts[i], host.fault_counts[i]);
        // Every damaged frame is rejected (once, or twice if a flip made a delimiter inside it): its
        // tick reports FRAME_ERROR and runs on the held frame; no clean frame is ever rejected.
        let ticks = if i == 0 { &m.leader_flag_ticks } else { &m.follower_flag_ticks };
        assert_eq!(ticks.frame_error, damaged, "{robot}: ticks reporting a rejection");
        assert_eq!(ticks.stale, damaged, "{robot}: ticks on a held frame");
    }
    assert_eq!(format!("{:?}", chip.final_state), format!("{:?}", host.final_state), "QEMU and bytes differ");
    assert_eq!(m.funnel_violations_after_first, 0);
    let f = &m.final_state;
    assert!(f.theta_rad.abs() < 0.05 && f.phi_l_rad.abs() < 0.05 && m.max_abs_phi_l_rad < std::f64::consts::FRAC_PI_2);
}

/// The firmware's watchdog: with no control tick for 100 ms (the link gone silent), its NMI drops
/// the actuator-enable line; the next tick reports it and runs again, and a sensor frame that comes
/// before that tick leaves the line off.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn watchdog_stops_outputs_when_ticks_stop() {
    use tacit_controllers::protocol::wire::ToRobot;
    let sc = load("a1-follower-manoeuvres-1khz");
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: sc.follower };
    let s = FollowerSensors { force_n: 40.0, torque_nm: 1.0, ..Default::default() };
    let mut before = enc(0, &ToRobot::<_, FollowerSensors>::Configure(cfg));
    let mut seq = 1;
    for _ in 0..3 {
        before.extend(enc(seq, &ToRobot::<FollowerParams, _>::Sensors(s)));
        before.push(0);
        before.extend(enc(seq + 1, &ToRobot::<FollowerParams, FollowerSensors>::Tick));
        seq += 2;
    }
    let dir = std::env::temp_dir().join(format!("tacit-watchdog-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = options(Some(dir.clone()));
    let mut t = qemu::spawn(&opts, "follower").unwrap();
    let st = t.stream();
    st.write_all(&before).unwrap();
    let r = read_replies(st, 4);
    assert_eq!(r[3].status.mode, Mode::Running, "{r:?}");
    // Silence: no tick for 400 ms of real time (QEMU runs in real time here).
    std::thread::sleep(Duration::from_millis(400));
    let mut after = vec![0];
    after.extend(enc(seq, &ToRobot::<FollowerParams, FollowerSensors>::Tick));
    st.write_all(&after).unwrap();
    let r = read_replies(st, 1);
    assert!(r[0].status.flags & flags::STALE != 0, "the tick after the silence held the last frame: {r:?}");
    // Silence again, then a sensor frame alone: it must not raise the line the watchdog dropped. Only
    // the tick 20 ms later does (the firmware reads the line back when that tick arrives).
    std::thread::sleep(Duration::from_millis(400));
    let mut sensors = enc(seq + 1, &ToRobot::<FollowerParams, _>::Sensors(s));
    sensors.push(0);
    st.write_all(&sensors).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    st.write_all(&enc(seq + 2, &ToRobot::<FollowerParams, FollowerSensors>::Tick)).unwrap();
    let r = read_replies(st, 1);
    assert_eq!(r[0].status.mode, Mode::Running, "{r:?}");
    let log_path = dir.join("follower.log");
    let start = Instant::now();
    let mut log = String::new();
    while start.elapsed() < Duration::from_secs(10) && log.matches("watchdog:").count() < 2 {
        std::thread::sleep(Duration::from_millis(25));
        log = std::fs::read_to_string(&log_path).unwrap_or_default();
    }
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        log.matches("watchdog: no control tick for 100 ms; outputs were off until this one").count(),
        2,
        "{log}"
    );
    assert!(!log.contains("came back on"), "{log}");
}

/// A refused `Configure` never raises the actuator-enable line: after the watchdog dropped it, refused
/// configurations every 20 ms (each answered with a `Refused` reply) leave it off until a tick runs
/// the law. On the old loop they raised it again with no control tick at all.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn a_refused_configure_never_raises_the_enable_line() {
    use tacit_controllers::protocol::wire::ToRobot;
    type Msg = ToRobot<FollowerParams, FollowerSensors>;
    let sc = load("a1-follower-manoeuvres-1khz");
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: sc.follower };
    let s = FollowerSensors { force_n: 40.0, torque_nm: 1.0, ..Default::default() };
    let mut before = enc(0, &Msg::Configure(cfg));
    let mut seq = 1;
    for _ in 0..3 {
        before.extend(enc(seq, &Msg::Sensors(s)));
        before.push(0);
        before.extend(enc(seq + 1, &Msg::Tick));
        seq += 2;
    }
    let dir = std::env::temp_dir().join(format!("tacit-refused-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut t = qemu::spawn(&options(Some(dir.clone())), "follower").unwrap();
    let st = t.stream();
    st.write_all(&before).unwrap();
    let r = read_replies(st, 4);
    assert_eq!(r[3].status.mode, Mode::Running, "{r:?}");
    // Silence long enough for the watchdog to drop the line, then refused configurations only.
    std::thread::sleep(Duration::from_millis(300));
    let mut refused = cfg;
    refused.control_rate_hz = f32::NAN;
    for _ in 0..15 {
        st.write_all(&enc(seq, &Msg::Configure(refused))).unwrap();
        seq += 1;
        let r = decode_replies(&tacit_tests::qemu_io::read_frames(st, 1));
        assert!(matches!(&r[0], FromRobot::Refused(x) if x.param() == "control_rate_hz"), "{r:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut tick = vec![0];
    tick.extend(enc(seq, &Msg::Tick));
    st.write_all(&tick).unwrap();
    let r = read_replies(st, 1);
    assert_eq!(r[0].status.mode, Mode::Running, "the configuration before the refused ones runs on: {r:?}");
    let log_path = dir.join("follower.log");
    let start = Instant::now();
    let mut log = String::new();
    while start.elapsed() < Duration::from_secs(10) && !log.contains("watchdog:") {
        std::thread::sleep(Duration::from_millis(25));
        log = std::fs::read_to_string(&log_path).unwrap_or_default();
    }
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(log.contains("watchdog: no control tick for 100 ms; outputs were off until this one"), "{log}");
    assert!(!log.contains("came back on"), "a refused Configure raised the line: {log}");
}

/// `Hello` to each shipped image is answered with its identity; a host that drives an image as the
/// other role fails at once, naming both sides (it used to fail after 20 s with "WouldBlock").
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn images_identify_themselves_and_the_wrong_role_fails_at_once() {
    use tacit_sim::link::RobotLink;
    for image in ["leader", "follower"] {
        let mut link = qemu::link::<Follower>(&options(None), image).unwrap();
        let r = link.hello();
        let id = link.identity().expect("an identity");
        assert_eq!(id.protocol, tacit_controllers::protocol::wire::PROTOCOL_VERSION);
        assert_eq!(id.role.name(), image, "{id}");
        assert_eq!(r.is_ok(), image == "follower", "{r:?}");
    }
    let mut link = qemu::link::<Leader>(&options(None), "follower").unwrap();
    let cfg =
        Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: load("a5-closed-loop-backward-pos-1khz").leader };
    let err = link.configure(&cfg).expect_err("a follower image is not a leader").to_string();
    assert!(err.contains("drives a mobile leader") && err.contains("as a mobile follower"), "{err}");
}
