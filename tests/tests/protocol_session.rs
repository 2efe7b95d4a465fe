//! The session rules of the published protocol (`docs/protocol.md`) on a host and an endpoint:
//! host restart, sequence wrap, replayed ticks and damaged frames, the image's identity, the enable
//! line, and a `Hello` lost on the wire.

use serde::de::DeserializeOwned;
use serde::Serialize;
use tacit_controllers::protocol::endpoint::Endpoint;
use tacit_controllers::protocol::wire::{ToRobot, MAX_FRAME};
use tacit_controllers::*;
use tacit_sim::link::{Framed, Loopback, RobotLink};
use tacit_tests::wire_by_hand::enc;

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
