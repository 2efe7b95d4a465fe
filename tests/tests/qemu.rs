//! Processor-in-the-loop: the firmware images in QEMU against the host's own controller code.
//!
//! These need `qemu-system-arm` and the images (`cargo xtask firmware`), so a plain `cargo test`
//! skips them (ignored); `cargo xtask ci` builds the images and runs them with `--include-ignored`.

use std::io::{Read, Write};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tacit_controllers::protocol::endpoint::Endpoint;
use tacit_controllers::protocol::wire::{FromRobot, MAX_FRAME};
use tacit_controllers::{
    flags, Command, Configure, Controller, Follower, FollowerParams, FollowerSensors, Leader, LeaderSensors, Mode,
};
use tacit_sim::link::qemu::{self, QemuOptions};
use tacit_sim::link::{bytes, Tap};
use tacit_sim::{Scenario, Simulation};
use tacit_tests::qemu_io::{decode_all, decode_replies, enc, read_replies};
use tacit_tests::{first_difference, load};

fn options(log_dir: Option<PathBuf>) -> QemuOptions {
    with_images(QemuOptions { log_dir, ..Default::default() })
}

/// The lockstep images on QEMU's `ast1030-evb` (16550 UART with a FIFO, `-icount shift=4`).
fn ast1030() -> QemuOptions {
    with_images(QemuOptions {
        machine: qemu::Machine::Ast1030Evb,
        images: qemu::default_ast1030_image_dir(),
        ..Default::default()
    })
}

/// The lockstep `mps2-an386` images with the link over semihosting (QEMU's standard input).
fn semihosting() -> QemuOptions {
    with_images(QemuOptions {
        channel: qemu::Channel::Semihosting,
        images: qemu::default_semihosting_image_dir(),
        ..Default::default()
    })
}

fn with_images(o: QemuOptions) -> QemuOptions {
    for img in [
        "leader",
        "follower",
        "manip-leader",
        "manip-follower",
        "arm-leader",
        "arm-follower",
        "arm6-leader",
        "arm6-follower",
    ] {
        assert!(
            o.images.join(img).is_file(),
            "firmware image {} missing: build it with `cargo xtask firmware`",
            o.images.join(img).display()
        );
    }
    o
}

/// Runs `sc` over QEMU and over `bytes` side by side: identical records every tick, and identical
/// reply bytes from the firmware and from the host's endpoint. The callers run whole scenarios
/// (A5-1khz and A8 40,000 ticks, A1-1khz 25,000).
fn pil_matches_bytes(sc: &Scenario) {
    pil_matches_bytes_on(sc, &options(None));
}

fn pil_matches_bytes_on(sc: &Scenario, opts: &QemuOptions) {
    let opts = opts.clone();
    let (ql, qf, bl, bf) = (Tap::default(), Tap::default(), Tap::default(), Tap::default());
    let mut on_chip = Simulation::with_links(
        sc,
        Box::new(qemu::link::<Leader>(&opts, "leader").unwrap().with_tap(ql.clone())),
        Box::new(qemu::link::<Follower>(&opts, "follower").unwrap().with_tap(qf.clone())),
    )
    .unwrap();
    let mut on_host = Simulation::with_links(
        sc,
        Box::new(bytes(Leader::new(), "leader").with_tap(bl.clone())),
        Box::new(bytes(Follower::new(), "follower").with_tap(bf.clone())),
    )
    .unwrap();
    assert!(sc.steps() >= 5000, "at least 5 s of simulated time at 1 kHz");
    if let Some((tick, diff)) = first_difference(&mut on_chip, &mut on_host) {
        panic!("{}: QEMU and bytes traces differ at tick {tick}:\n{diff}", sc.name);
    }
    for (robot, chip, host) in [("leader", &ql, &bl), ("follower", &qf, &bf)] {
        let (chip, host) = (chip.borrow(), host.borrow());
        let frames = chip.iter().filter(|&&b| b == 0).count() as u64;
        assert_eq!(
            frames,
            sc.steps() + 2,
            "{robot}: one reply per tick, the Identity and the Configure acknowledgement"
        );
        assert!(*chip == *host, "{robot}: command bytes from the firmware differ from the host's");
    }
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_closed_loop_is_bit_exact_with_the_host() {
    pil_matches_bytes(&load("a5-closed-loop-backward-pos-1khz"));
}

/// The same whole A5-1khz run on the `ast1030-evb` images (PIL at speed): the same controllers on
/// the same Cortex-M4 model behind another UART give the same bytes.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_on_ast1030_is_bit_exact_with_the_host() {
    pil_matches_bytes_on(&load("a5-closed-loop-backward-pos-1khz"), &ast1030());
}

/// The whole of A5-1khz over the semihosting channel (mps2-an386, the same controllers, core and
/// endpoint; a whole chunk of bytes per host system call).
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_over_semihosting_is_bit_exact_with_the_host() {
    pil_matches_bytes_on(&load("a5-closed-loop-backward-pos-1khz"), &semihosting());
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_tracking_is_bit_exact_with_the_host() {
    pil_matches_bytes(&load("a8-closed-loop-tracking"));
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_follower_only_is_bit_exact_with_the_host() {
    pil_matches_bytes(&load("a1-follower-manoeuvres-1khz"));
}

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
    let images = tacit_sim::default_scenario_dir().join("../firmware/target/defmt/thumbv7em-none-eabihf/release");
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

/// Scenario B1 on the `manip-leader`/`manip-follower` images: identical to `bytes`, tick by tick.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b1_is_bit_exact_with_the_host() {
    use tacit_sim::manip_1d::pair::{ManipScenario, ManipSim};
    let p = tacit_sim::default_scenario_dir().join("manipulator/b1-sinusoid-1d.toml");
    let mut sc = ManipScenario::load(&p).unwrap();
    sc.sim.duration_s = 5.0;
    let opts = options(None);
    let mut on_chip = ManipSim::new_qemu(&sc, &opts).unwrap();
    let mut on_host = ManipSim::new(&sc, tacit_sim::LinkKind::Bytes).unwrap();
    let mut ticks = 0;
    loop {
        match (on_chip.step().unwrap().copied(), on_host.step().unwrap().copied()) {
            (None, None) => break,
            (Some(a), Some(b)) => {
                let bits = |r: &tacit_sim::manip_1d::pair::ManipRecord| {
                    (r.p_o.to_bits(), r.f_l.to_bits(), r.f_f.to_bits(), r.cmd_l, r.cmd_f)
                };
                assert!(
                    bits(&a) == bits(&b) && a.cmd_l.force_n.to_bits() == b.cmd_l.force_n.to_bits(),
                    "tick {}: {a:?} vs {b:?}",
                    a.tick
                );
                assert_eq!(a.cmd_f.force_n.to_bits(), b.cmd_f.force_n.to_bits(), "tick {}", a.tick);
                ticks += 1;
            }
            _ => panic!("runs of different length"),
        }
    }
    assert_eq!(ticks, 5000);
}

/// B4 (three robots, three `manip-*` images) and B5 (the leader's adaptive mass on the chip): every
/// record identical to `bytes`, tick by tick, over 2 s. B4's two followers run the same image, and
/// each keeps its own log.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_team_b4_b5_are_bit_exact_with_the_host() {
    use tacit_sim::manip_1d::team::{TeamScenario, TeamSim};
    use tacit_tests::team_record_bits;
    for name in ["b4-three-robots-1d", "b5-unknown-mass-1d"] {
        let p = tacit_sim::default_scenario_dir().join(format!("manipulator/{name}.toml"));
        let mut sc = TeamScenario::load(&p).unwrap();
        sc.sim.duration_s = 2.0;
        let logs = std::env::temp_dir().join(format!("tacit-team-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&logs);
        let mut on_chip = TeamSim::new_qemu(&sc, &options(Some(logs.clone()))).unwrap();
        let mut on_host = TeamSim::new(&sc, tacit_sim::LinkKind::Bytes).unwrap();
        let mut ticks = 0;
        loop {
            match (on_chip.step().unwrap().map(team_record_bits), on_host.step().unwrap().map(team_record_bits)) {
                (None, None) => break,
                (a, b) => assert_eq!(a, b, "{name}: tick {ticks}"),
            }
            ticks += 1;
        }
        assert_eq!(ticks, 2000, "{name}");
        drop(on_chip);
        let mut want = vec!["manip-leader", "manip-follower"];
        if sc.followers.len() == 2 {
            want.push("manip-follower-2");
        }
        let mut names: Vec<String> =
            std::fs::read_dir(&logs).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        let mut expect: Vec<String> = want.iter().map(|w| format!("{w}.log")).collect();
        expect.sort();
        assert_eq!(names, expect, "{name}: one log per robot");
        for w in want {
            let log = std::fs::read_to_string(logs.join(format!("{w}.log"))).unwrap();
            assert_eq!(log.matches("configured; ready").count(), 1, "{name}: {w}.log:\n{log}");
        }
        let _ = std::fs::remove_dir_all(&logs);
    }
}

/// Runs an arm scenario over QEMU and over `bytes` side by side for `seconds`: every record (the
/// object's pose, both wrist wrenches, both commands and status words) bit-identical, tick by tick.
/// Returns the number of ticks compared.
fn pil_arms_match_bytes<const R: usize, const N: usize>(sc: tacit_sim::arms::ArmScenario<R, N>, seconds: f64) -> u64 {
    pil_arms_match_bytes_on(sc, seconds, &options(None))
}

fn pil_arms_match_bytes_on<const R: usize, const N: usize>(
    mut sc: tacit_sim::arms::ArmScenario<R, N>,
    seconds: f64,
    opts: &QemuOptions,
) -> u64 {
    use tacit_sim::arms::{ArmRecord, ArmSim};
    sc.sim.duration_s = seconds;
    let mut on_chip = ArmSim::new_qemu(&sc, opts).unwrap();
    let mut on_host = ArmSim::new(&sc, tacit_sim::LinkKind::Bytes).unwrap();
    let bits = |r: &ArmRecord<R, N>| {
        let mut v: Vec<u64> =
            r.pose.iter().chain(r.wrench[0].iter()).chain(r.wrench[1].iter()).map(|x| x.to_bits()).collect();
        for c in [&r.cmd_l, &r.cmd_f] {
            v.extend(c.torque.iter().chain(c.task_force.iter()).chain(c.desired.iter()).map(|x| x.to_bits() as u64));
            v.push(c.status.word() as u64);
        }
        v
    };
    let mut ticks = 0;
    loop {
        match (on_chip.step().unwrap().copied(), on_host.step().unwrap().copied()) {
            (None, None) => break,
            (Some(a), Some(b)) => {
                assert!(bits(&a) == bits(&b), "tick {}: {a:?} vs {b:?}", a.tick);
                ticks += 1;
            }
            _ => panic!("runs of different length"),
        }
    }
    ticks
}

/// Scenario B2 on the `arm-leader`/`arm-follower` images (each computing its own arm dynamics from
/// the DH table in its Configure frame): every command bit-identical to `bytes`, tick by tick.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b2_is_bit_exact_with_the_host() {
    let p = tacit_sim::default_scenario_dir().join("manipulator/b2-planar-transport.toml");
    let sc = tacit_sim::arms::PlanarScenario::load(&p).unwrap();
    assert_eq!(pil_arms_match_bytes(sc, 3.0), 3000);
}

/// B2 on the `ast1030-evb` arm images for its whole 12 s: bit-identical to `bytes`.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b2_on_ast1030_is_bit_exact_with_the_host() {
    let p = tacit_sim::default_scenario_dir().join("manipulator/b2-planar-transport.toml");
    let sc = tacit_sim::arms::PlanarScenario::load(&p).unwrap();
    let whole = sc.sim.duration_s;
    assert_eq!(pil_arms_match_bytes_on(sc, whole, &ast1030()), (whole * 1000.0).round() as u64);
}

/// Scenario B3 on the `arm6-leader`/`arm6-follower` images (9 joints, 6 task coordinates, each image
/// computing its own spatial arm dynamics from its Configure frame's DH table) for its first 2.5 s,
/// the lift under way: every command bit-identical to `bytes`, tick by tick.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b3_is_bit_exact_with_the_host() {
    let p = tacit_sim::default_scenario_dir().join("manipulator/b3-spatial-transport.toml");
    let sc = tacit_sim::arms::SpatialScenario::load(&p).unwrap();
    assert_eq!(sc.sim.control_rate_hz, 1000.0);
    assert_eq!(pil_arms_match_bytes(sc, 2.5), 2500);
}

/// B3 on the `ast1030-evb` `arm6-*` images for its whole 20 s (the lift, the obstacle, the goal):
/// every command bit-identical to `bytes`.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b3_on_ast1030_is_bit_exact_with_the_host() {
    let p = tacit_sim::default_scenario_dir().join("manipulator/b3-spatial-transport.toml");
    let sc = tacit_sim::arms::SpatialScenario::load(&p).unwrap();
    let whole = sc.sim.duration_s;
    assert_eq!(pil_arms_match_bytes_on(sc, whole, &ast1030()), (whole * 1000.0).round() as u64);
}

/// Images and channel mismatched, either way, are named: a UART image never answers on the
/// semihosting channel (the timeout says where the semihosting images are), and a semihosting
/// image on the UART channel stops at once, its log saying why.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn images_on_the_wrong_channel_are_named() {
    let hello = |opts: &QemuOptions| {
        let opts = QemuOptions { timeout: Duration::from_secs(2), ..opts.clone() };
        // QEMU may stop before or after the host connects: the error says so either way.
        match qemu::link::<Follower>(&opts, "follower") {
            Ok(mut link) => link.hello().unwrap_err().to_string(),
            Err(e) => e.to_string(),
        }
    };
    let uart_images = QemuOptions { channel: qemu::Channel::Semihosting, ..options(None) };
    let e = hello(&uart_images);
    assert!(e.contains("over the semihosting channel") && e.contains("firmware/target/semihosting"), "{e}");
    let dir = std::env::temp_dir().join(format!("tacit-wrong-channel-{}", std::process::id()));
    let semihosting_images = QemuOptions { channel: qemu::Channel::Uart, log_dir: Some(dir.clone()), ..semihosting() };
    let e = hello(&semihosting_images);
    assert!(e.contains("QEMU exited") && e.contains("the semihosting link closed"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// B2 and B3, whole (12,000 and 20,000 ticks), on the semihosting channel's `arm-*` and `arm6-*`
/// images: every command bit-identical to `bytes`.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b2_b3_over_semihosting_are_bit_exact_with_the_host() {
    let dir = tacit_sim::default_scenario_dir().join("manipulator");
    let b2 = tacit_sim::arms::PlanarScenario::load(&dir.join("b2-planar-transport.toml")).unwrap();
    let whole = b2.sim.duration_s;
    assert_eq!(pil_arms_match_bytes_on(b2, whole, &semihosting()), (whole * 1000.0).round() as u64);
    let b3 = tacit_sim::arms::SpatialScenario::load(&dir.join("b3-spatial-transport.toml")).unwrap();
    let whole = b3.sim.duration_s;
    assert_eq!(pil_arms_match_bytes_on(b3, whole, &semihosting()), (whole * 1000.0).round() as u64);
}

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

/// Free-running SIL (`tacit free-run`): the robot-grade A5 at 1 kHz for 4 s against the
/// timer-driven images, the host pacing the plant in real time (the file's noise applied, its
/// simulated latency replaced by the link's own). Both loops must run on their own clocks (commands
/// on fresh frames from both, every reply decoded) and every period must send its frame or withhold
/// it (at most `IN_FLIGHT` unread).
///
/// The funnel (Theorem 2.1) is judged against the measured timing, not hoped for: the tuning keeps it
/// with σ = 1 N at 5 ticks of latency (`tacit robustness`, README "How much it survives"), so when
/// both robots' median sensor age is within 5 periods the funnel must hold at every sample. A run
/// whose link was slower than that (a loaded machine) is outside what the tuning claims: it is
/// printed as not judged, with its ages. Six 25–40 s runs of A5 and A1 on an idle machine had median
/// ages of 2.0–3.2 ms and all held (README, "Free-running SIL").
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn free_running_sil_reports_jitter_and_sensor_age() {
    use tacit_sim::commands::free_run;
    let sc = load("a5-closed-loop-backward-pos-robot");
    let rate = sc.sim.control_rate_hz;
    assert_eq!(rate, 1000.0);
    let mut opts = options(None);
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
