//! The golden-log tests: one scripted session with bad input through the text and the defmt images;
//! the replies equal the host endpoint's byte for byte and the logs equal `tests/golden/*.out`.
//!
//! These need `qemu-system-arm` and the images (`cargo xtask firmware`), so a plain `cargo test`
//! skips them (ignored); `cargo xtask ci` builds the images and runs them with `--include-ignored`.

use std::io::{Read, Write};
use std::time::{Duration, Instant};
use tacit_controllers::protocol::endpoint::Endpoint;
use tacit_controllers::protocol::wire::{FromRobot, MAX_FRAME};
use tacit_controllers::{
    flags, Command, Configure, Controller, Follower, FollowerParams, FollowerSensors, Leader, LeaderSensors, Mode,
};
use tacit_sim::link::qemu::{self, QemuOptions};
use tacit_tests::load;
use tacit_tests::qemu_io::{decode_all, decode_replies, enc};
use tacit_tests::qemu_io::{options, semihosting};

/// A scripted exchange with bad input in it, each sensor frame followed by a tick (a lone
/// delimiter, then a `Tick` frame): a refused and an accepted configuration (hold_ticks = 3), three
/// steps, then a CRC error, garbage, a truncated frame and a replayed sequence number, each with its
/// tick (held, held, held, then LinkLost), a NaN sensor, good frames again, and two bare ticks.
fn script<P: serde::Serialize + Copy, S: serde::Serialize + Copy>(
    bad_cfg: Configure<P>,
    cfg: Configure<P>,
    sensors: &[S],
    nan: S,
) -> Vec<u8>
where
    tacit_controllers::protocol::wire::ToRobot<P, S>: serde::Serialize,
{
    use tacit_controllers::protocol::wire::ToRobot;
    let mut s = Vec::new();
    let mut seq = 0;
    let frame = |m: ToRobot<P, S>, s: &mut Vec<u8>, seq: &mut u32| {
        s.extend(enc(*seq, &m));
        *seq += 1;
    };
    let tick = |s: &mut Vec<u8>, seq: &mut u32| {
        s.push(0);
        s.extend(enc(*seq, &ToRobot::<P, S>::Tick));
        *seq += 1;
    };
    frame(ToRobot::Configure(bad_cfg), &mut s, &mut seq);
    frame(ToRobot::Configure(cfg), &mut s, &mut seq);
    for x in &sensors[..3] {
        frame(ToRobot::Sensors(*x), &mut s, &mut seq);
        tick(&mut s, &mut seq);
    }
    // A CRC error: one payload byte changed.
    let mut bad = enc(100, &ToRobot::<P, S>::Sensors(sensors[3]));
    bad[3] ^= 0x40;
    s.extend(&bad);
    seq = 101;
    tick(&mut s, &mut seq);
    // Garbage with delimiters in it (two rejected frames).
    s.extend([0x13, 0x37, 0xff, 0x00, 0x42, 0x00]);
    tick(&mut s, &mut seq);
    // A truncated frame.
    let t = enc(150, &ToRobot::<P, S>::Sensors(sensors[3]));
    s.extend(&t[..t.len() / 2]);
    s.push(0);
    tick(&mut s, &mut seq);
    // A replayed sequence number (seq 2 again): the fourth tick without a frame, past hold_ticks.
    s.extend(enc(2, &ToRobot::<P, S>::Sensors(sensors[3])));
    tick(&mut s, &mut seq);
    frame(ToRobot::Sensors(nan), &mut s, &mut seq);
    tick(&mut s, &mut seq);
    seq = 200;
    for x in &sensors[3..] {
        frame(ToRobot::Sensors(*x), &mut s, &mut seq);
        tick(&mut s, &mut seq);
    }
    tick(&mut s, &mut seq);
    tick(&mut s, &mut seq);
    s
}

/// What the host's endpoint answers to `stream`: the reference the firmware must match byte for byte.
fn host_replies<C>(ctrl: C, stream: &[u8]) -> Vec<u8>
where
    C: Controller,
    C::Params: serde::de::DeserializeOwned,
    C::Sensors: serde::de::DeserializeOwned,
    C::Command: serde::Serialize,
{
    let mut ep = Endpoint::new(ctrl);
    let mut out = Vec::new();
    let mut buf = [0u8; MAX_FRAME];
    let mut rest = stream;
    while !rest.is_empty() {
        let (used, r) = ep.feed(rest, &mut buf);
        if let Some(r) = r {
            out.extend_from_slice(&buf[..r.len]);
        }
        rest = &rest[used..];
    }
    out
}

/// Boots `robot`, sends `stream` over its UART, reads `replies` frames back; returns them and the
/// semihosting log as text, watchdog lines left out.
fn exchange(robot: &'static str, stream: &[u8], replies: usize, set: &str, base: QemuOptions) -> (Vec<u8>, String) {
    let (got, log) = exchange_raw(robot, stream, replies, set, base);
    (got, without_watchdog(&String::from_utf8_lossy(&log)))
}

/// Watchdog lines depend on host timing (a stall of the emulator itself), not on the bytes.
fn without_watchdog(log: &str) -> String {
    log.lines().filter(|l| !l.starts_with("watchdog:")).map(|l| format!("{l}\n")).collect()
}

/// [`exchange`] on the images and channel of `base` (named `set`), the log as bytes.
fn exchange_raw(
    robot: &'static str,
    stream: &[u8],
    replies: usize,
    set: &str,
    base: QemuOptions,
) -> (Vec<u8>, Vec<u8>) {
    // One folder per image set: the text, defmt and semihosting tests of one robot run side by side.
    let dir = std::env::temp_dir().join(format!("tacit-golden-{robot}-{set}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = QemuOptions { log_dir: Some(dir.clone()), ..base };
    let mut t = qemu::spawn(&opts, robot).unwrap();
    let s = t.stream();
    s.write_all(stream).unwrap();
    let mut got = Vec::new();
    let mut buf = [0u8; 256];
    while got.iter().filter(|&&b| b == 0).count() < replies {
        let n = s.read(&mut buf).expect("reply from the firmware");
        assert!(n > 0, "{robot}: the link closed");
        got.extend_from_slice(&buf[..n]);
    }
    // The firmware logs an event after its reply is sent; wait until the log stops growing.
    let log_path = dir.join(format!("{robot}.log"));
    let mut log = Vec::new();
    let start = Instant::now();
    let mut stable = 0;
    while start.elapsed() < Duration::from_secs(10) && stable < 20 {
        std::thread::sleep(Duration::from_millis(25));
        let now = std::fs::read(&log_path).unwrap_or_default();
        if now == log && !now.is_empty() {
            stable += 1;
        } else {
            stable = 0;
            log = now;
        }
    }
    drop(t);
    let _ = std::fs::remove_dir_all(&dir);
    (got, log)
}

/// The log lines of a defmt image's output, decoded with the image's own defmt table.
fn defmt_lines(image: &std::path::Path, log: &[u8]) -> String {
    let elf = std::fs::read(image).unwrap_or_else(|e| panic!("{}: {e}", image.display()));
    let table = defmt_decoder::Table::parse(&elf).unwrap().expect("the image carries a defmt table");
    let mut decoder = table.new_stream_decoder();
    decoder.received(log);
    let mut out = String::new();
    loop {
        match decoder.decode() {
            Ok(frame) => out.push_str(&format!("{}\n", frame.display_message())),
            Err(defmt_decoder::DecodeError::UnexpectedEof) => break,
            Err(defmt_decoder::DecodeError::Malformed) => panic!("{}: a malformed defmt frame", image.display()),
        }
    }
    without_watchdog(&out)
}

/// The checked-in expected log; `TACIT_BLESS=1` rewrites it from `actual` (then review the diff).
fn golden(robot: &str, actual: &str) -> String {
    let p = tacit_sim::default_scenario_dir().join("../tests/golden").join(format!("{robot}.out"));
    if std::env::var_os("TACIT_BLESS").is_some() {
        std::fs::write(&p, actual).unwrap();
    }
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn check_bad_input_replies(robot: &str, bytes: &[u8]) {
    // Two configures: refused (answered with the key and the rule), then accepted; three fresh steps.
    let first = decode_replies(bytes).into_iter().next();
    assert!(
        matches!(&first, Some(FromRobot::Refused(r)) if r.mode == Mode::Unconfigured && !r.param().is_empty()),
        "{robot}: the refused Configure's answer: {first:?}"
    );
    let mut replies = vec![Command::default()];
    replies.extend(decode_all(bytes));
    let st = |k: usize| replies[k].status;
    let has = |k: usize, f: u16| st(k).flags & f == f;
    assert_eq!(st(1).mode, Mode::Ready, "{robot}");
    for k in 2..5 {
        assert!(st(k).mode == Mode::Running && st(k).flags == 0, "{robot}: tick {k}: {:?}", st(k));
    }
    // CRC error, two garbage frames, a truncated frame, a replay: five rejected frames, counted, none
    // answered; each tick without a new frame holds the last one (STALE) for hold_ticks = 3 ticks,
    // then brakes: zero command, LinkLost.
    let errors: Vec<u16> = replies.iter().map(|c| c.status.frame_errors).collect();
    assert_eq!(&errors[5..9], &[1, 3, 4, 5], "{robot}: frame error counts {errors:?}");
    for k in 5..8 {
        assert!(st(k).mode == Mode::Running && has(k, flags::STALE | flags::FRAME_ERROR), "{robot}: {:?}", st(k));
    }
    assert_eq!(st(8).mode, Mode::LinkLost, "{robot}: {:?}", st(8));
    assert!(has(8, flags::LINK_LOST | flags::FRAME_ERROR) && replies[8].u_mps == 0.0 && replies[8].r_radps == 0.0);
    // A NaN reading: a fault with zero command (frames are back, so no longer LinkLost).
    assert_eq!(st(9).mode, Mode::Fault, "{robot}: NaN sensor");
    assert!(has(9, flags::SENSOR_FAULT) && !has(9, flags::FRAME_ERROR) && replies[9].u_mps == 0.0);
    // Resynchronised: good commands again, the count kept; then two bare ticks hold the last frame.
    let n = replies.len();
    for k in 10..n - 2 {
        assert!(st(k).mode == Mode::Running && st(k).flags == 0 && st(k).frame_errors == 5, "{robot}: {:?}", st(k));
    }
    for k in n - 2..n {
        assert!(st(k).mode == Mode::Running && has(k, flags::STALE), "{robot}: {:?}", st(k));
    }
}

/// Sends the scripted exchange to `robot`'s image: its replies must equal the host endpoint's byte for
/// byte, count the bad frames, and its log must equal the golden file.
fn golden_and_bad_bytes<C>(
    robot: &'static str,
    (set, base): (&str, QemuOptions),
    ctrl: C,
    bad: Configure<C::Params>,
    cfg: Configure<C::Params>,
    sensors: &[C::Sensors],
    nan: C::Sensors,
) where
    C: Controller,
    C::Params: serde::Serialize + serde::de::DeserializeOwned + Copy,
    C::Sensors: serde::Serialize + serde::de::DeserializeOwned + Copy,
    C::Command: serde::Serialize,
{
    let stream = script::<C::Params, C::Sensors>(bad, cfg, sensors, nan);
    let host = host_replies(ctrl, &stream);
    let replies = host.iter().filter(|&&b| b == 0).count();
    let (chip, log) = exchange(robot, &stream, replies, set, base);
    assert!(chip == host, "{robot} ({set}): firmware replies differ from the host endpoint's");
    check_bad_input_replies(robot, &chip);
    assert_eq!(log, golden(robot, &log), "{robot} semihosting log differs from tests/golden/{robot}.out");
}

/// The defmt images (`cargo xtask firmware` builds them with `DEFMT_LOG=info`): the same scripted
/// session gives the same replies, byte for byte, and a log that decodes to the golden lines.
fn defmt_golden<C>(
    robot: &'static str,
    ctrl: C,
    bad: Configure<C::Params>,
    cfg: Configure<C::Params>,
    sensors: &[C::Sensors],
    nan: C::Sensors,
) where
    C: Controller,
    C::Params: serde::Serialize + serde::de::DeserializeOwned + Copy,
    C::Sensors: serde::Serialize + serde::de::DeserializeOwned + Copy,
    C::Command: serde::Serialize,
{
    let images =
        tacit_sim::default_scenario_dir().join("../boards/mps2-an386/target/defmt/thumbv7em-none-eabihf/release");
    let stream = script::<C::Params, C::Sensors>(bad, cfg, sensors, nan);
    let host = host_replies(ctrl, &stream);
    let replies = host.iter().filter(|&&b| b == 0).count();
    let base = QemuOptions { images: images.clone(), ..Default::default() };
    let (chip, log) = exchange_raw(robot, &stream, replies, "defmt", base);
    assert!(chip == host, "{robot} (defmt): firmware replies differ from the host endpoint's");
    let lines = defmt_lines(&images.join(robot), &log);
    assert!(lines.lines().count() >= 8, "{robot}: the defmt image logged only {lines:?}");
    let name = format!("{robot}.defmt");
    assert_eq!(lines, golden(&name, &lines), "{robot} defmt log differs from tests/golden/{name}.out");
}

fn follower_session() -> Session<FollowerParams, FollowerSensors> {
    let sc = load("a1-follower-manoeuvres-1khz");
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.follower };
    let mut bad = cfg;
    bad.params.k_f_mps = 0.0;
    let sensors: Vec<FollowerSensors> = (0..6)
        .map(|i| FollowerSensors { force_n: 40.0 - i as f32, torque_nm: 8.0 - 0.5 * i as f32, ..Default::default() })
        .collect();
    let nan = FollowerSensors { force_n: f32::NAN, ..sensors[0] };
    (bad, cfg, sensors, nan)
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn follower_defmt_image_logs_the_golden_lines() {
    let (bad, cfg, sensors, nan) = follower_session();
    defmt_golden("follower", Follower::new(), bad, cfg, &sensors, nan);
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn follower_golden_log_and_bad_bytes() {
    let (bad, cfg, sensors, nan) = follower_session();
    golden_and_bad_bytes("follower", ("release", options(None)), Follower::new(), bad, cfg, &sensors, nan);
}

/// The same scripted session with its bad bytes over the semihosting channel: the same replies
/// byte for byte and the same log (the channel carries the bytes and decides nothing).
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn follower_over_semihosting_golden_log_and_bad_bytes() {
    let (bad, cfg, sensors, nan) = follower_session();
    golden_and_bad_bytes("follower", ("semihosting", semihosting()), Follower::new(), bad, cfg, &sensors, nan);
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn leader_golden_log_and_bad_bytes() {
    let (bad, cfg, sensors, nan) = leader_session();
    golden_and_bad_bytes("leader", ("release", options(None)), Leader::new(), bad, cfg, &sensors, nan);
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn leader_over_semihosting_golden_log_and_bad_bytes() {
    let (bad, cfg, sensors, nan) = leader_session();
    golden_and_bad_bytes("leader", ("semihosting", semihosting()), Leader::new(), bad, cfg, &sensors, nan);
}

type Session<P, S> = (Configure<P>, Configure<P>, Vec<S>, S);

fn leader_session() -> Session<tacit_controllers::LeaderParams, LeaderSensors> {
    let sc = load("a5-closed-loop-backward-pos-1khz");
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.leader };
    let mut bad = cfg;
    if let tacit_controllers::LeaderParams::ClosedLoop(p) = &mut bad.params {
        p.k_per_s = 0.0;
    }
    let sensors: Vec<LeaderSensors> = (0..6)
        .map(|i| LeaderSensors { x_m: 4.0 - 0.01 * i as f32, y_m: 1.0, theta_rad: 0.3, phi_l_rad: 0.001 * i as f32 })
        .collect();
    let nan = LeaderSensors { theta_rad: f32::INFINITY, ..sensors[0] };
    (bad, cfg, sensors, nan)
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn leader_defmt_image_logs_the_golden_lines() {
    let (bad, cfg, sensors, nan) = leader_session();
    defmt_golden("leader", Leader::new(), bad, cfg, &sensors, nan);
}
