//! The published protocol (`docs/protocol.md`) against the code: the schema texts and their hashes
//! (`docs/protocol-schema/`), the test vectors (`docs/protocol-vectors.txt`), and the session rules
//! (host restart, sequence wrap, replayed ticks, identity).
//!
//! `TACIT_BLESS=1 cargo test --release -p tacit-tests --test protocol` rewrites the checked-in files
//! from the code; review the diff, and bump `PROTOCOL_VERSION` when a layout changed.

use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Debug;
use std::fmt::Write as _;
use std::path::PathBuf;
use tacit_controllers::manip::arms::{ArmEstimator, PlanarFollower, PlanarLeader, SpatialFollower, SpatialLeader};
use tacit_controllers::manip::one_d::{Estimator, Integration, ManipFollower, ManipLeader};
use tacit_controllers::manip::{arms, one_d};
use tacit_controllers::protocol::endpoint::{Endpoint, Event};
use tacit_controllers::protocol::refusal::rule;
use tacit_controllers::protocol::wire;
use tacit_controllers::protocol::wire::{
    encode, fnv1a32, Decoder, FrameError, FromRobot, SeqPolicy, ToRobot, MAX_FRAME, MAX_PAYLOAD, PROTOCOL_VERSION,
};
use tacit_controllers::*;
use tacit_sim::link::{Framed, Loopback, RobotLink};
use tacit_tests::schema::shape;

fn docs() -> PathBuf {
    tacit_sim::default_scenario_dir().join("../docs")
}

fn manip(name: &str) -> PathBuf {
    tacit_sim::default_scenario_dir().join("manipulator").join(format!("{name}.toml"))
}

/// Compares `actual` with the checked-in file, or rewrites it under `TACIT_BLESS`.
fn checked_in(path: PathBuf, actual: &str) {
    if std::env::var_os("TACIT_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, actual).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if want != actual {
        let line = want.lines().zip(actual.lines()).position(|(a, b)| a != b).unwrap_or(0);
        panic!(
            "{} differs from the code at line {}:\n  file: {}\n  code: {}\n(TACIT_BLESS=1 rewrites it)",
            path.display(),
            line + 1,
            want.lines().nth(line).unwrap_or(""),
            actual.lines().nth(line).unwrap_or("")
        );
    }
}

/// One image's messages: sample configurations covering every parameter variant, sensor frames, a
/// refused configuration and a NaN reading.
struct Subject<C: Controller> {
    ctrl: fn() -> C,
    cfgs: Vec<Configure<C::Params>>,
    bad: Configure<C::Params>,
    sensors: Vec<C::Sensors>,
    nan: C::Sensors,
    /// Lines for what the samples cannot show: every variant of enums inside lists, list capacities.
    extra: Vec<String>,
}

fn name<C: Controller>() -> String {
    format!("{}-{}", C::TASK.name(), C::ROLE.name())
}

impl<C> Subject<C>
where
    C: Controller,
    C::Params: Serialize + DeserializeOwned + Clone + Debug,
    C::Sensors: Serialize + DeserializeOwned + Debug,
    C::Command: Serialize + DeserializeOwned + Debug,
{
    /// The schema text: one line per message shape, every variant of every enum that a sample
    /// reaches, with postcard's variant tags (`#n`).
    fn schema(&self) -> String {
        type To<C> = ToRobot<<C as Controller>::Params, <C as Controller>::Sensors>;

        let mut lines = vec![format!("tacit protocol {PROTOCOL_VERSION}: {} {}", C::TASK.name(), C::ROLE.name())];
        let mut push = |l: String| {
            if !lines.contains(&l) {
                lines.push(l);
            }
        };
        push(format!("Frame {{ seq: u32 (varint), msg }} + crc32_le, MAX_PAYLOAD {MAX_PAYLOAD}"));
        // A `None` sample adds nothing the `Some` sample of the same field does not show.
        for c in &self.cfgs {
            let l = shape(&To::<C>::Configure(c.clone()));
            if !l.contains("Option<?>") {
                push(l);
            }
        }
        push(shape(&To::<C>::Sensors(self.sensors[0])));
        push(shape(&To::<C>::Tick));
        push(shape(&To::<C>::Hello));
        let cmd = <C::Command as Reply>::idle(Mode::Running, 0);
        push(shape(&FromRobot::Command(cmd)));
        let ep = Endpoint::new((self.ctrl)());
        push(shape(&FromRobot::<C::Command>::Identity(ep.identity())));
        let rej = wire::Rejection { error: 6, seq: Some(1), last_seq: Some(2), frame_errors: 1 };
        push(shape(&FromRobot::<C::Command>::Rejected(rej)));
        let refused = wire::Refusal::new(
            &tacit_controllers::ConfigError {
                param: "k_f_mps",
                reason: tacit_controllers::config::Reason::NotPositive,
            },
            Mode::Unconfigured,
            0,
        );
        push(shape(&FromRobot::<C::Command>::Refused(refused)));
        push(format!(
            "Refusal.rule = {}",
            [
                ("NOT_FINITE", rule::NOT_FINITE),
                ("NOT_POSITIVE", rule::NOT_POSITIVE),
                ("NOT_NEGATIVE", rule::NOT_NEGATIVE),
                ("AT_LEAST", rule::AT_LEAST),
                ("AT_MOST", rule::AT_MOST),
                ("ABOVE", rule::ABOVE),
                ("OUT_OF_RANGE", rule::OUT_OF_RANGE),
                ("ABOVE_IMAGE_RATE", rule::ABOVE_IMAGE_RATE),
            ]
            .map(|(n, v)| format!("{n} {v}"))
            .join(" | ")
        ));
        // The values of the enums and bit fields, which the shapes above show one of.
        push(format!("Mode = {}", Mode::ALL.map(|m| shape(&m)).join(" | ")));
        push(format!("Role = {}", [wire::Role::Leader, wire::Role::Follower].map(|m| shape(&m)).join(" | ")));
        let tasks = [wire::Task::Mobile, wire::Task::Coordinate, wire::Task::Planar, wire::Task::Spatial];
        push(format!("Task = {}", tasks.map(|m| shape(&m)).join(" | ")));
        push(format!("flags = {}", flags::ALL.map(|(n, v)| format!("{n} {v:#06x}")).join(" | ")));
        push(format!(
            "FrameError = {}",
            (0..FrameError::KINDS as u8)
                .map(|k| format!("{}#{k}", FrameError::kind_name(k)))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
        for l in &self.extra {
            push(l.clone());
        }
        lines.join("\n") + "\n"
    }

    /// The test vectors: a session, frame by frame, with the endpoint's answers.
    fn vectors(&self) -> String {
        let mut v = Vectors::new(Endpoint::new((self.ctrl)()));
        let s = &self.sensors;
        writeln!(v.out, "section {}", name::<C>()).unwrap();
        v.send("hello", 0, &To::<C>::Hello);
        v.send("configure-refused", 1, &To::<C>::Configure(self.bad.clone()));
        v.send("configure", 2, &To::<C>::Configure(self.cfgs[0].clone()));
        v.send("tick-before-sensors (Ready: idle command)", 3, &To::<C>::Tick);
        v.send("sensors", 4, &To::<C>::Sensors(s[0]));
        v.send("tick (steps on frame 4)", 5, &To::<C>::Tick);
        v.send("tick-without-sensors (held: STALE)", 6, &To::<C>::Tick);
        v.send("sensors-nan", 7, &To::<C>::Sensors(self.nan));
        v.send("tick (SENSOR_FAULT)", 8, &To::<C>::Tick);
        v.send("sensors", 9, &To::<C>::Sensors(s[1]));
        v.send("tick", 10, &To::<C>::Tick);
        // Rejected frames, each with the error it gives. The CRC vector's payload is intact and its
        // CRC wrong (the low byte's bits inverted, before COBS), so it is a CRC error and nothing else.
        let body = postcard::to_allocvec(&wire::Frame { seq: 11, msg: To::<C>::Sensors(s[1]) }).expect("encodes");
        let mut raw = body.clone();
        raw.extend((crc32(&body) ^ 0xFF).to_le_bytes());
        v.raw("sensors-crc-corrupted (the CRC's low byte inverted)", &cobs(&raw));
        v.send("sensors-replayed (seq 4 again)", 4, &To::<C>::Sensors(s[1]));
        v.raw("unknown-tag (tag 9)", &frame_of(&[12, 9]));
        v.raw("tick-with-trailing-byte", &frame_of(&[12, wire::tag::TICK, 0x55]));
        v.raw("too-short (3 bytes, no room for a CRC)", &[0x04, 0x01, 0x02, 0x03, 0x00]);
        v.raw("invalid-cobs (code 5, delimiter after 1 byte)", &[0x05, 0x01, 0x00]);
        let mut long = vec![0x01u8; MAX_FRAME + 1];
        long.push(0);
        v.raw(&format!("oversized ({} bytes of 0x01, then 0x00)", MAX_FRAME + 1), &long);
        v.raw("lone-delimiter (not a frame: no answer)", &[0x00]);
        v.send("tick (FRAME_ERROR, frame_errors 7, still held)", 12, &To::<C>::Tick);
        v.send("tick-without-sensors (held)", 13, &To::<C>::Tick);
        v.send("tick-without-sensors (held: the third, hold_ticks = 3)", 14, &To::<C>::Tick);
        v.send("tick-without-sensors (LinkLost: zero command, seq of the held frame)", 15, &To::<C>::Tick);
        v.send("sensors (frames return)", 16, &To::<C>::Sensors(s[2]));
        v.send("tick (steps on it: Running again)", 17, &To::<C>::Tick);
        // Serial-number arithmetic: up to 2³¹ − 1 ahead follows (a gap); 2³¹ ahead counts as behind.
        // The last accepted frame is 17.
        v.send("sensors (2^31 ahead of 17: not after it, rejected)", 17 + 0x8000_0000, &To::<C>::Sensors(s[2]));
        v.send("sensors (2^31 - 1 ahead of 17: a gap, accepted)", 16 + 0x8000_0000, &To::<C>::Sensors(s[2]));
        v.send("tick", 17 + 0x8000_0000, &To::<C>::Tick);
        // Sequence numbers wrap: 0xFFFF_FFFF is followed by 0.
        v.send("sensors", 0xFFFF_FFFE, &To::<C>::Sensors(s[3]));
        v.send("tick (seq 0xFFFF_FFFF)", 0xFFFF_FFFF, &To::<C>::Tick);
        v.send("sensors (seq 0: wraps)", 0, &To::<C>::Sensors(s[3]));
        v.send("tick", 1, &To::<C>::Tick);
        // A host that restarts: Hello and Configure are accepted at any sequence number and start it.
        v.send("hello (host restarted at 0)", 0, &To::<C>::Hello);
        v.send("configure (restarts the session)", 1, &To::<C>::Configure(self.cfgs[0].clone()));
        v.send("sensors", 2, &To::<C>::Sensors(s[4]));
        v.send("tick", 3, &To::<C>::Tick);
        for (k, c) in self.cfgs.iter().enumerate().skip(1) {
            v.send(&format!("configure (variant {k})"), 4 + k as u32, &To::<C>::Configure(c.clone()));
        }
        v.out
    }
}

type To<C> = ToRobot<<C as Controller>::Params, <C as Controller>::Sensors>;

fn enc<M: Serialize>(seq: u32, m: &M) -> Vec<u8> {
    let mut b = vec![0u8; MAX_FRAME];
    let n = encode(seq, m, &mut b).expect("encodes");
    b.truncate(n);
    b
}

/// A frame around raw postcard bytes (seq varint first): COBS(body ‖ crc32_le) 0x00.
fn frame_of(body: &[u8]) -> Vec<u8> {
    let crc = crc32(body);
    let mut raw = body.to_vec();
    raw.extend(crc.to_le_bytes());
    cobs(&raw)
}

/// CRC-32/ISO-HDLC written out (reflected 0xEDB88320, init and xorout 0xFFFFFFFF), independent of
/// the `crc` crate the codec uses.
fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { (c >> 1) ^ 0xEDB8_8320 } else { c >> 1 };
        }
    }
    !c
}

/// COBS with a trailing 0x00, written out independently of `corncobs`: each block is a code byte n
/// (1..=255) and n − 1 data bytes; a block with n < 255 stands for its bytes and a zero, the last
/// zero dropped; a block of 255 has no zero after it, and the frame ends with it (no empty block).
fn cobs(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut block: Vec<u8> = Vec::new();
    let mut ended_full = false;
    for &b in data {
        ended_full = false;
        if b == 0 {
            out.push(block.len() as u8 + 1);
            out.append(&mut block);
        } else {
            block.push(b);
            if block.len() == 254 {
                out.push(0xFF);
                out.append(&mut block);
                ended_full = true;
            }
        }
    }
    if !ended_full || data.is_empty() {
        out.push(block.len() as u8 + 1);
        out.append(&mut block);
    }
    out.push(0);
    out
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

struct Vectors<C: Controller> {
    ep: Endpoint<C>,
    out: String,
}

impl<C> Vectors<C>
where
    C: Controller,
    C::Params: DeserializeOwned + Debug,
    C::Sensors: DeserializeOwned + Debug,
    C::Command: Serialize + DeserializeOwned + Debug,
{
    fn new(ep: Endpoint<C>) -> Self {
        Vectors { ep, out: String::new() }
    }

    fn send<M: Serialize + Debug>(&mut self, what: &str, seq: u32, m: &M) {
        let bytes = enc(seq, m);
        self.exchange(what, &bytes, &format!("seq={seq} {m:?}"));
    }

    fn raw(&mut self, what: &str, bytes: &[u8]) {
        self.exchange(what, bytes, "(not a valid frame)");
    }

    fn exchange(&mut self, what: &str, bytes: &[u8], means: &str) {
        writeln!(self.out, "send {what}\n  hex {}\n  means {means}", hex(bytes)).unwrap();
        let mut buf = vec![0u8; MAX_FRAME];
        let mut rest = bytes;
        let mut answered = false;
        let mut rejected = Vec::new();
        while !rest.is_empty() {
            let (used, r) = self.ep.feed(rest, &mut buf);
            rest = &rest[used..];
            let Some(r) = r else { continue };
            if r.len == 0 {
                continue;
            }
            answered = true;
            let reply = &buf[..r.len];
            let mut d = Decoder::new(SeqPolicy::Any);
            let f = d.feed::<FromRobot<C::Command>>(reply).1.expect("one frame").expect("a valid reply");
            let note = match (&f.msg, r.event) {
                (FromRobot::Rejected(x), Event::Rejected(e)) => {
                    rejected.push(x.error);
                    format!(" [{}: {e}]", FrameError::kind_name(x.error))
                }
                (FromRobot::Refused(x), Event::Configured(Err(e))) => {
                    assert_eq!(x.to_string(), e.to_string(), "{what}: the wire's refusal reads as the image's");
                    format!(" [{x}]")
                }
                _ => String::new(),
            };
            writeln!(self.out, "reply\n  hex {}\n  means seq={} {:?}{note}", hex(reply), f.seq, f.msg).unwrap();
        }
        if !answered {
            writeln!(self.out, "reply none").unwrap();
        }
        // A vector says what happens to it: its label is checked against the endpoint's answer.
        if what.contains("rejected") {
            assert_eq!(rejected.len(), 1, "{what}: labelled rejected, answered {rejected:?}");
        } else if what.contains("accepted") {
            assert!(rejected.is_empty(), "{what}: labelled accepted, rejected as {rejected:?}");
        }
        if let Some(n) = what.split("frame_errors ").nth(1).and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next())
        {
            assert_eq!(
                self.ep.frame_errors().to_string(),
                n,
                "{what}: labelled frame_errors {n}, the endpoint counts {}",
                self.ep.frame_errors()
            );
        }
        if what.contains("crc-corrupted") {
            assert_eq!(rejected, [3], "{what}: a CRC error and nothing else");
        }
    }
}

fn mobile_follower() -> Subject<Follower> {
    let sc = tacit_tests::load("a1-follower-manoeuvres-1khz");
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.follower };
    let mut bad = cfg;
    bad.params.k_f_mps = 0.0;
    let sensors = (0..5)
        .map(|i| FollowerSensors { force_n: 40.0 - i as f32, torque_nm: 8.0 - 0.5 * i as f32, ..Default::default() })
        .collect::<Vec<_>>();
    let nan = FollowerSensors { force_n: f32::NAN, ..sensors[0] };
    Subject { ctrl: Follower::new, cfgs: vec![cfg], bad, sensors, nan, extra: vec![] }
}

fn mobile_leader() -> Subject<Leader> {
    let cfg = |n: &str| Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: tacit_tests::load(n).leader };
    let cfgs = [
        "a5-closed-loop-backward-pos-1khz",
        "a1-follower-manoeuvres",
        "a2-open-loop-forward",
        "a8-closed-loop-tracking",
    ]
    .map(cfg)
    .to_vec();
    let mut bad = cfgs[0];
    if let LeaderParams::ClosedLoop(p) = &mut bad.params {
        p.k_per_s = 0.0;
    }
    let sensors = (0..5)
        .map(|i| LeaderSensors { x_m: 4.0 - 0.01 * i as f32, y_m: 1.0, theta_rad: 0.3, phi_l_rad: 0.001 * i as f32 })
        .collect::<Vec<_>>();
    let nan = LeaderSensors { theta_rad: f32::INFINITY, ..sensors[0] };
    Subject { ctrl: Leader::new, cfgs, bad, sensors, nan, extra: vec![] }
}

fn coordinate_sensors() -> (Vec<one_d::ManipSensors>, one_d::ManipSensors) {
    let s = (0..5)
        .map(|i| one_d::ManipSensors { position_m: 0.01 * i as f32, velocity_mps: 0.1, force_n: 2.0 + i as f32 })
        .collect::<Vec<_>>();
    let nan = one_d::ManipSensors { force_n: f32::NAN, ..s[0] };
    (s, nan)
}

fn coordinate_leader() -> Subject<ManipLeader> {
    let load = |n: &str| tacit_sim::manip_1d::pair::ManipScenario::load(&manip(n)).unwrap_or_else(|e| panic!("{e}"));
    let b1 = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: load("b1-sinusoid-1d").leader };
    let b5 =
        tacit_sim::manip_1d::team::TeamScenario::load(&manip("b5-unknown-mass-1d")).unwrap_or_else(|e| panic!("{e}"));
    let adaptive = Configure { params: b5.leader, ..b1 };
    let mut bad = b1;
    bad.params.impedance.damping_per_s = -1.0;
    let (sensors, nan) = coordinate_sensors();
    Subject { ctrl: ManipLeader::new, cfgs: vec![adaptive, b1], bad, sensors, nan, extra: vec![] }
}

fn coordinate_follower() -> Subject<ManipFollower> {
    let load = |n: &str| tacit_sim::manip_1d::pair::ManipScenario::load(&manip(n)).unwrap_or_else(|e| panic!("{e}"));
    let ppc = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: load("b1-sinusoid-1d").follower };
    let baseline = Configure { params: load("b1-sinusoid-1d-baseline").follower, ..ppc };
    // Every discrete form of the estimator, each a layout of its own (B1 ships the default, Taylor2).
    let forms =
        [Integration::Euler, Integration::EulerPrevious, Integration::EulerCompensated, Integration::Exponential];
    let mut cfgs = vec![ppc, baseline];
    for form in forms {
        let mut c = ppc;
        if let Estimator::Ppc { integration, .. } = &mut c.params.estimator {
            *integration = form;
        }
        cfgs.push(c);
    }
    let mut bad = ppc;
    bad.params.impedance.damping_per_s = -1.0;
    let (sensors, nan) = coordinate_sensors();
    Subject { ctrl: ManipFollower::new, cfgs, bad, sensors, nan, extra: vec![] }
}

fn arm_sensors<const R: usize, const N: usize>() -> (Vec<arms::ArmSensors<R, N>>, arms::ArmSensors<R, N>) {
    let s = (0..5)
        .map(|i| arms::ArmSensors::<R, N> {
            q: nalgebra::SVector::from_fn(|k, _| 0.1 * k as f32 + 0.001 * i as f32),
            qd: nalgebra::SVector::zeros(),
            wrench: nalgebra::SVector::from_fn(|k, _| k as f32 - 1.0),
        })
        .collect::<Vec<_>>();
    let mut nan = s[0];
    nan.wrench[0] = f32::NAN;
    (s, nan)
}

/// The arm images' lists hold one shape per element; their variants and capacities are listed here.
fn arm_extra() -> Vec<String> {
    use tacit_controllers::manip::chain::{Joint, MAX_JOINTS};
    use tacit_controllers::manip::trajectory::{MAX_OBSTACLES, MAX_WAYPOINTS};
    vec![
        format!("Joint = {}", [Joint::Revolute, Joint::Prismatic].map(|j| shape(&j)).join(" | ")),
        format!(
            "capacity: RobotModel.links <= {MAX_JOINTS}, ArmPath.waypoints <= {MAX_WAYPOINTS}, \
             FieldParams.obstacles <= {MAX_OBSTACLES}"
        ),
    ]
}

type ArmSc<const R: usize, const N: usize> = tacit_sim::arms::ArmScenario<R, N>;

fn arm_leader<const R: usize, const N: usize>(
    file: &str,
    ctrl: fn() -> arms::TransportLeader<R, N>,
) -> Subject<arms::TransportLeader<R, N>> {
    let sc = ArmSc::<R, N>::load(&manip(file)).unwrap_or_else(|e| panic!("{e}"));
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.leader.clone() };
    let mut bad = cfg.clone();
    bad.params.arm.ranges.wrench = -1.0;
    // A potential field for the schema, when the shipped file has none (B2).
    let mut with_field = cfg.clone();
    with_field.params.path.field.get_or_insert(arms::FieldParams {
        goal_m: [1.0, 0.5],
        obstacles: heapless::Vec::from_slice(&[[0.5, 0.2, 0.1]]).unwrap(),
        k_attract: 1.0,
        k_repulse: 0.1,
        influence_m: 0.3,
        max_speed_mps: 0.2,
        max_accel_mps2: 0.5,
    });
    // One of a team (B6's n and c_l), for the schema's `team` field.
    with_field.params.arm.impedance.team = Some(arms::ArmTeam { robots: 3, leader_load_share: 0.4 });
    // The adaptive object mass (docs/adaptive-mass.md §5), for the schema's `mass_adaptation` field.
    let m = with_field.params.arm.object.mass_kg;
    with_field.params.mass_adaptation =
        Some(arms::MassAdaptation { gain: 0.05, min_kg: 0.5 * m, max_kg: 2.0 * m, followers_mass_kg: m });
    let (sensors, nan) = arm_sensors::<R, N>();
    Subject { ctrl, cfgs: vec![cfg, with_field], bad, sensors, nan, extra: arm_extra() }
}

fn arm_follower<const R: usize, const N: usize>(
    file: &str,
    ctrl: fn() -> arms::TransportFollower<R, N>,
) -> Subject<arms::TransportFollower<R, N>> {
    let sc = ArmSc::<R, N>::load(&manip(file)).unwrap_or_else(|e| panic!("{e}"));
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.follower.clone() };
    // One of a team, for the schema's `team` field: the PPC estimator's line and the baseline's (a
    // sample with `team` absent shows no layout for it, and is left out of the schema).
    let team = Some(arms::ArmTeam { robots: 3, leader_load_share: 0.4 });
    let mut ppc_team = cfg.clone();
    ppc_team.params.arm.impedance.team = team;
    let mut baseline = cfg.clone();
    baseline.params.estimator = ArmEstimator::Baseline { kp_per_s2: 1.0, kv_per_s: 2.0 };
    baseline.params.arm.impedance.team = team;
    let mut bad = cfg.clone();
    bad.params.arm.ranges.wrench = -1.0;
    let (sensors, nan) = arm_sensors::<R, N>();
    Subject { ctrl, cfgs: vec![cfg, ppc_team, baseline], bad, sensors, nan, extra: arm_extra() }
}

/// Checks one image's schema text and hash, and returns its vectors.
fn check<C>(s: Subject<C>, failures: &mut Vec<String>) -> String
where
    C: Controller,
    C::Params: Serialize + DeserializeOwned + Clone + Debug,
    C::Sensors: Serialize + DeserializeOwned + Debug,
    C::Command: Serialize + DeserializeOwned + Debug,
{
    let text = s.schema();
    assert!(!text.contains('?'), "{}: a sample leaves a shape unknown:\n{text}", name::<C>());
    checked_in(docs().join("protocol-schema").join(format!("{}.txt", name::<C>())), &text);
    let h = fnv1a32(text.as_bytes());
    if h != C::SCHEMA {
        failures.push(format!("{}: SCHEMA is {:#010x}, the schema text hashes to {h:#010x}", name::<C>(), C::SCHEMA));
    }
    s.vectors()
}

/// Every shipped image's schema text is the checked-in one and hashes to the `SCHEMA` its
/// `Identity` reports; the test vectors are what the codec and the endpoint produce today.
#[test]
fn schema_hashes_and_test_vectors_match_the_code() {
    let mut failures = Vec::new();
    let mut vectors = String::from(
        "# tacit protocol test vectors, generated from the code by tests/tests/protocol.rs (docs/protocol.md).\n\
         # Each `send` block is bytes a host writes (hex, delimiter included) and what they mean; each\n\
         # `reply` block that follows is the robot's answer, in order (`reply none`: no answer).\n\
         # Each section is one continuous exchange with one freshly booted image, in order (its second\n\
         # Hello is a host restart, not a reboot). `means` is Rust's debug notation: f32 values as the\n\
         # shortest decimal that round-trips, nalgebra vectors as [[a, b, c]] (one column), enum\n\
         # variants by their Rust names (the schema files give their tags). A bracket after a reply is a\n\
         # note, not part of it: `[kind: reason]` for a `Rejected` reply, `[sentence]` (protocol.md section 3)\n\
         # for a `Refused` one; the sentence may itself hold brackets (`[0, 1]`).\n",
    );
    vectors += &check(mobile_follower(), &mut failures);
    vectors += &check(mobile_leader(), &mut failures);
    vectors += &check(coordinate_leader(), &mut failures);
    vectors += &check(coordinate_follower(), &mut failures);
    vectors += &check(arm_leader::<3, 6>("b2-planar-transport", PlanarLeader::new), &mut failures);
    vectors += &check(arm_follower::<3, 6>("b2-planar-transport", PlanarFollower::new), &mut failures);
    vectors += &check(arm_leader::<6, 9>("b3-spatial-transport", SpatialLeader::new), &mut failures);
    vectors += &check(arm_follower::<6, 9>("b3-spatial-transport", SpatialFollower::new), &mut failures);
    assert!(
        failures.is_empty(),
        "schema hashes out of date (set them in controllers/src/protocol/identity.rs):\n{}",
        failures.join("\n")
    );
    checked_in(docs().join("protocol-vectors.txt"), &vectors);
}

/// The written-out CRC and COBS above agree with the codec: the document's description is the code's.
#[test]
fn crc_and_cobs_as_documented_are_the_codecs() {
    for seq in [0u32, 1, 127, 128, 300, 0xFFFF_FFFF] {
        let msg =
            ToRobot::<FollowerParams, FollowerSensors>::Sensors(FollowerSensors { force_n: 1.5, ..Default::default() });
        let body = postcard::to_allocvec(&wire::Frame { seq, msg }).unwrap();
        assert_eq!(frame_of(&body), enc(seq, &msg), "seq {seq}");
    }
    // A frame longer than one COBS block (a 254-byte run of non-zero bytes and more).
    let cfg = ToRobot::<LeaderParams, LeaderSensors>::Configure(Configure {
        control_rate_hz: 1000.0,
        hold_ticks: 3,
        params: tacit_tests::load("a8-closed-loop-tracking").leader,
    });
    let body = postcard::to_allocvec(&wire::Frame { seq: 0x0102_0304, msg: cfg }).unwrap();
    assert_eq!(frame_of(&body), enc(0x0102_0304, &cfg));
    for n in [253usize, 254, 255, 508, 600] {
        let data: Vec<u8> = (0..n).map(|i| (i % 255) as u8 + 1).collect();
        let mut want = vec![0u8; corncobs::max_encoded_len(n)];
        let k = corncobs::encode_buf(&data, &mut want);
        assert_eq!(cobs(&data), want[..k], "{n} non-zero bytes");
    }
    // CRC-32/ISO-HDLC's check value.
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

fn follower_link() -> Framed<Follower, Loopback<Follower>> {
    tacit_sim::link::bytes(Follower::new(), "follower")
}

fn follower_cfg() -> Configure<FollowerParams> {
    Configure {
        control_rate_hz: 1000.0,
        hold_ticks: 3,
        params: tacit_tests::load("a1-follower-manoeuvres-1khz").follower,
    }
}

const S: FollowerSensors =
    FollowerSensors { force_n: 40.0, torque_nm: 1.0, odom_x_m: 0.0, odom_y_m: 0.0, odom_theta_rad: 0.0 };

/// A host that restarts (its sequence numbers start again from 0) reconfigures a running image
/// without a reboot: `Hello` and `Configure` start a new session at any sequence number.
#[test]
fn a_restarted_host_reconfigures_a_running_robot() {
    let mut host = follower_link();
    host.configure(&follower_cfg()).unwrap();
    host.set_seq(1000);
    for _ in 0..10 {
        assert_eq!(host.step(&S).unwrap().status.mode, Mode::Running);
    }
    // The same robot, a new host whose count starts at 0 (Framed over the same endpoint).
    let robot = std::mem::replace(host.transport_mut(), Loopback::new(Follower::new()));
    let mut host2 = Framed::<Follower, _>::new(robot, "follower");
    host2.configure(&follower_cfg()).expect("a restarted host reconfigures the image");
    let c = host2.step(&S).unwrap();
    assert_eq!((c.status.mode, c.status.flags), (Mode::Running, 0), "{c:?}");
    assert_eq!(host2.transport().endpoint().frame_errors(), 0);
}

/// No single frame locks the link: after a valid frame numbered 0xFFFF_FFFF, the next (0) is accepted.
#[test]
fn sequence_numbers_wrap_around() {
    let mut host = follower_link();
    host.configure(&follower_cfg()).unwrap();
    // Up to 2³¹ − 1 ahead is a gap (frames lost), so the count can be walked to the top.
    host.set_seq(0x7FFF_FFF0);
    host.step(&S).unwrap();
    host.set_seq(0xFFFF_FFF0);
    for _ in 0..10 {
        let c = host.step(&S).unwrap();
        assert_eq!((c.status.mode, c.status.flags), (Mode::Running, 0), "{c:?}");
    }
    assert_eq!(host.transport().endpoint().frame_errors(), 0);
    // Two jumps (after Hello 0 and Configure 1): 0x7FFF_FFF0 − 2 and 0xFFFF_FFF0 − 0x7FFF_FFF2 frames skipped; none across the wrap.
    assert_eq!(host.transport().endpoint().stats().seq_gaps, (0x7FFF_FFF0 - 2) + (0xFFFF_FFF0 - 0x7FFF_FFF2));
}

/// A replayed `Tick` is answered with `Rejected` naming it, so a lockstep host fails at once with
/// the reason instead of waiting for a command that will not come.
#[test]
fn a_rejected_tick_is_answered_and_the_host_reports_it() {
    let mut host = follower_link();
    host.configure(&follower_cfg()).unwrap();
    host.step(&S).unwrap();
    host.set_seq(1);
    let err = host.receive().expect_err("a replayed tick cannot be answered with a command");
    let msg = err.to_string();
    assert!(msg.contains("rejected frame 1 (Tick): out of order"), "{msg}");
    assert!(msg.contains("last accepted frame is 3"), "{msg}");
}

/// A host that drives a follower image as the leader fails at once, naming both sides.
#[test]
fn the_wrong_image_is_named_at_once() {
    let mut host = Framed::<Leader, _>::new(Loopback::new(Follower::new()), "leader");
    let cfg = Configure {
        control_rate_hz: 1000.0,
        hold_ticks: 3,
        params: tacit_tests::load("a5-closed-loop-backward-pos-1khz").leader,
    };
    let msg = host.configure(&cfg).expect_err("a follower image is not a leader").to_string();
    assert!(
        msg.contains("this link drives a mobile leader") && msg.contains("answered Hello as a mobile follower"),
        "{msg}"
    );
}

/// Damaged sensor frames are answered with `Rejected` too; the lockstep host counts and skips those,
/// and the run goes on.
#[test]
fn rejections_of_damaged_sensor_frames_are_counted_and_skipped() {
    let mut host = follower_link().with_wire(Box::new(|b: &mut Vec<u8>| b[2] ^= 0x10));
    host.configure(&follower_cfg()).unwrap();
    for k in 1..=3u16 {
        let c = host.step(&S).unwrap();
        assert_eq!(c.status.frame_errors, k);
        assert!(c.status.flags & flags::FRAME_ERROR != 0);
    }
    assert_eq!(host.rejections(), 3);
}

/// The endpoint's enable policy: only a tick that ran the law raises the line; a refused
/// `Configure` (while running) leaves it as it is, an accepted one drops it.
#[test]
fn only_a_tick_that_ran_the_law_raises_the_enable_line() {
    let mut ep = Endpoint::new(Follower::new());
    let mut out = vec![0u8; MAX_FRAME];
    let mut feed = |ep: &mut Endpoint<Follower>, bytes: Vec<u8>| {
        let (_, r) = ep.feed(&bytes, &mut out);
        r.expect("a frame").enable
    };
    let cfg = follower_cfg();
    assert_eq!(feed(&mut ep, enc(0, &ToFollowerMsg::Configure(cfg))), Some(false));
    assert_eq!(feed(&mut ep, enc(1, &ToFollowerMsg::Tick)), Some(false), "Ready: no sensors yet");
    assert_eq!(feed(&mut ep, enc(2, &ToFollowerMsg::Sensors(S))), None);
    assert_eq!(feed(&mut ep, enc(3, &ToFollowerMsg::Tick)), Some(true));
    let mut refused = cfg;
    refused.control_rate_hz = f32::NAN;
    assert_eq!(feed(&mut ep, enc(4, &ToFollowerMsg::Configure(refused))), None, "a refused Configure");
    assert_eq!(ep.last_command().status.mode, Mode::Running);
    assert_eq!(feed(&mut ep, enc(5, &ToFollowerMsg::Hello)), None);
    let nan = FollowerSensors { force_n: f32::NAN, ..S };
    assert_eq!(feed(&mut ep, enc(6, &ToFollowerMsg::Sensors(nan))), None);
    assert_eq!(feed(&mut ep, enc(7, &ToFollowerMsg::Tick)), Some(false), "a fault drops it");
}

type ToFollowerMsg = ToRobot<FollowerParams, FollowerSensors>;

/// The varint rules of docs/protocol.md §2, on the decoder: a u16 above 65535 and a u32 varint of
/// more than 5 bytes are refused; a non-minimal encoding (`80 00` for 0) is accepted.
#[test]
fn varints_decode_as_documented() {
    let de16 = |b: &[u8]| postcard::from_bytes::<u16>(b).ok();
    let de32 = |b: &[u8]| postcard::from_bytes::<u32>(b).ok();
    assert_eq!(de32(&[0x80, 0x01]), Some(128));
    assert_eq!(de32(&[0xff, 0xff, 0xff, 0xff, 0x0f]), Some(u32::MAX));
    assert_eq!(de32(&[0xff, 0xff, 0xff, 0xff, 0x1f]), None, "above u32::MAX");
    assert_eq!(de32(&[0x80, 0x80, 0x80, 0x80, 0x80, 0x00]), None, "six bytes");
    assert_eq!(de16(&[0xff, 0xff, 0x03]), Some(u16::MAX));
    assert_eq!(de16(&[0x80, 0x80, 0x04]), None, "65536 as a u16");
    assert_eq!(de32(&[0x80, 0x00]), Some(0), "non-minimal");
}

/// The largest `Configure` any image takes, B3's spatial leader at full capacity (9 links, 8
/// waypoints, a potential field with 4 obstacles, the mass adaptation, the largest `hold_ticks` and
/// sequence number),
/// fits `MAX_PAYLOAD` and `MAX_FRAME` with room to spare, and the leader's endpoint (the code the
/// arm6-leader image runs) decodes and accepts it. The follower's, at its largest (9 links, the PPC
/// estimator, which is larger than the baseline), is smaller. The sizes are those docs/protocol.md
/// states.
#[test]
fn the_largest_spatial_configure_fits_the_frame_limit() {
    let sc = ArmSc::<6, 9>::load(&manip("b3-spatial-transport")).unwrap_or_else(|e| panic!("{e}"));
    let mut leader = sc.leader.clone();
    assert_eq!(leader.arm.robot.links.len(), 9, "B3 ships a 9-link arm");
    while !leader.path.waypoints.is_full() {
        let mut w = *leader.path.waypoints.last().unwrap();
        w.t_s += 1.0;
        leader.path.waypoints.push(w).unwrap();
    }
    let field = leader.path.field.as_mut().expect("B3 ships a potential field");
    while !field.obstacles.is_full() {
        field.obstacles.push([1.0, 2.0, 0.5]).unwrap();
    }
    let m = leader.arm.object.mass_kg;
    leader.mass_adaptation =
        Some(arms::MassAdaptation { gain: 0.05, min_kg: 0.5 * m, max_kg: 2.0 * m, followers_mass_kg: m });
    let mut out = [0u8; MAX_FRAME];
    let mut sizes = Vec::new();
    {
        let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: u16::MAX, params: leader.clone() };
        let msg = ToRobot::<_, arms::ArmSensors<6, 9>>::Configure(cfg);
        let n = encode(u32::MAX, &msg, &mut out).expect("the full B3 leader Configure encodes");
        let body = postcard::to_allocvec(&wire::Frame { seq: u32::MAX, msg }).unwrap().len();
        // The endpoint of the arm6-leader image decodes it and accepts it (the code the chip runs).
        let mut ep = Endpoint::new(SpatialLeader::new());
        let mut reply = vec![0u8; MAX_FRAME];
        let (used, r) = ep.feed(&out[..n], &mut reply);
        assert_eq!(used, n);
        let mut d = Decoder::new(SeqPolicy::Any);
        let f = d.feed::<FromRobot<arms::ArmCommand<6, 9>>>(&reply[..r.expect("a reply").len]).1;
        match f.expect("one frame").expect("a valid reply").msg {
            FromRobot::Command(c) => assert_eq!(c.status.mode, Mode::Ready, "{c:?}"),
            other => panic!("not a command: {other:?}"),
        }
        sizes.push(("leader", body + 4, n));
    }
    {
        let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: u16::MAX, params: sc.follower.clone() };
        let msg = ToRobot::<_, arms::ArmSensors<6, 9>>::Configure(cfg);
        let n = encode(u32::MAX, &msg, &mut out).expect("the B3 follower Configure encodes");
        let body = postcard::to_allocvec(&wire::Frame { seq: u32::MAX, msg }).unwrap().len();
        sizes.push(("follower", body + 4, n));
    }
    eprintln!("largest B3 Configure (body + CRC, encoded with delimiter): {sizes:?}");
    // What docs/protocol.md says: a 984-byte payload for the leader with the mass adaptation (it
    // depends only on the counts: every f32 is 4 bytes), so at most 989 bytes encoded with the
    // delimiter whatever the values (COBS adds a byte per 254), against 1024 and 1030.
    assert_eq!(sizes[0].1, 984, "{sizes:?}");
    assert_eq!(sizes[1].1, 741, "{sizes:?}");
    assert_eq!(corncobs::max_encoded_len(sizes[0].1), 989);
    for (who, payload, frame) in sizes {
        assert!(frame <= corncobs::max_encoded_len(payload), "{who}: {frame} bytes encoded");
        assert!(payload <= MAX_PAYLOAD && corncobs::max_encoded_len(payload) <= MAX_FRAME, "{who}: {payload} bytes");
    }
}

/// A wire that loses the first byte of each of the host's first `damaged` writes (a UART that came
/// up mid-frame), then passes everything.
struct LosesFirstBytes<C: Controller> {
    inner: Loopback<C>,
    damaged: usize,
}

impl<C: Controller> embedded_io::ErrorType for LosesFirstBytes<C> {
    type Error = core::convert::Infallible;
}

impl<C> embedded_io::Write for LosesFirstBytes<C>
where
    C: Controller,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: Serialize,
{
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        let skip = usize::from(self.damaged > 0).min(buf.len());
        self.damaged = self.damaged.saturating_sub(1);
        embedded_io::Write::write_all(&mut self.inner, &buf[skip..])?;
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

impl<C: Controller> embedded_io::Read for LosesFirstBytes<C> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        embedded_io::Read::read(&mut self.inner, buf)
    }
}

/// A `Hello` whose first byte was lost is rejected unread (no `seq`); the host sends it again,
/// counts the rejection, and the session starts. A wire that loses the start of three `Hello`s in a
/// row ends the link with the robot's rejection, named.
#[test]
fn a_hello_the_robot_could_not_read_is_sent_again_and_counted() {
    let wire = LosesFirstBytes { inner: Loopback::new(Follower::new()), damaged: 1 };
    let mut link: Framed<Follower, _> = Framed::new(wire, "follower");
    let id = link.hello().expect("the second Hello is read");
    assert_eq!(id.role.name(), "follower");
    assert_eq!(link.rejections(), 1, "the rejected first Hello is counted");
    assert_eq!(link.seq(), 2, "two Hellos sent");

    let wire = LosesFirstBytes { inner: Loopback::new(Follower::new()), damaged: 3 };
    let mut link: Framed<Follower, _> = Framed::new(wire, "follower");
    let err = link.hello().expect_err("three damaged Hellos end the link").to_string();
    assert!(err.contains("Hello") && err.contains("follower"), "{err}");
    assert_eq!(link.rejections(), 2, "the first two are counted, the third is the error");
}
