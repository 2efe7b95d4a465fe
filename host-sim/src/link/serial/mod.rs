//! `--link serial`: a robot's controller on a board, over a serial port (hardware in the loop, in
//! lockstep: the host's plant, the board's law). The session is [`Framed`]'s, as over QEMU's UART:
//! `Hello` and the identity check (a wrong image is refused at once), `Configure`, then per tick a
//! sensor frame and its `Tick`, the same fault injection on the wire.
//!
//! A robot without a port (`--leader-port`, `--follower-port`, or `--port` for the follower) runs
//! in-process over `bytes`, so one board can be either robot of a pair.
//!
//! [`SerialLink`] turns the port's failures into errors that say what to check: no answer to
//! `Hello` (the port and the image that was expected), bytes but no valid frame (the baud rate), the
//! port failing or closing mid-run (at which tick), no reply to a tick in time.

mod port;

pub use port::{PortFault, SerialTransport, DEFAULT_TIMEOUT};

use crate::link::{expected_identity, Framed, LinkError, RobotLink, Wire};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tacit_controllers::{Configure, Controller};

/// The NUCLEO image's baud rate (USART2 on the ST-LINK virtual COM port).
pub const DEFAULT_BAUD: u32 = 921_600;

/// Which port each robot's board is on, and how to talk to it.
#[derive(Clone, Debug)]
pub struct SerialOptions {
    /// The leader's board, if it has one.
    pub leader: Option<PathBuf>,
    /// The followers' boards, in order (`follower`, `follower 2`, ...); fewer than the followers
    /// leaves the rest in-process.
    pub followers: Vec<PathBuf>,
    pub baud: u32,
    /// How long to wait for any one reply (and for a write to go out).
    pub timeout: Duration,
}

impl Default for SerialOptions {
    fn default() -> Self {
        SerialOptions { leader: None, followers: Vec::new(), baud: DEFAULT_BAUD, timeout: DEFAULT_TIMEOUT }
    }
}

impl SerialOptions {
    /// The port of the robot named `robot` (`leader`, `follower`, `follower 2`, ...), if it has one.
    pub fn port_of(&self, robot: &str) -> Option<&Path> {
        if robot == "leader" {
            return self.leader.as_deref();
        }
        let k = match robot.strip_prefix("follower") {
            Some("") => 0,
            Some(n) => n.trim().parse::<usize>().ok()?.checked_sub(1)?,
            None => return None,
        };
        self.followers.get(k).map(PathBuf::as_path)
    }

    /// Refuses more follower ports than the scenario has followers (one would go unused).
    pub fn check_followers(&self, followers: usize) -> Result<(), LinkError> {
        match self.followers.get(followers) {
            Some(p) => Err(LinkError::Unsupported {
                robot: "follower",
                detail: format!(
                    "{} follower ports given, but the scenario has {followers} follower{}: {} would go unused",
                    self.followers.len(),
                    if followers == 1 { "" } else { "s" },
                    p.display()
                ),
            }),
            None => Ok(()),
        }
    }

    /// Every port, leader first.
    pub fn ports(&self) -> impl Iterator<Item = &Path> {
        self.leader.iter().chain(&self.followers).map(PathBuf::as_path)
    }
}

/// Where the session is, for the errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Hello,
    Configure,
    /// Ticks completed so far (the failing one's index).
    Tick(u64),
}

/// A robot's controller on a board, over its serial port.
pub struct SerialLink<C> {
    framed: Framed<C, SerialTransport>,
    robot: &'static str,
    baud: u32,
    timeout: Duration,
    ticks: u64,
}

impl<C> std::fmt::Debug for SerialLink<C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialLink").field("robot", &self.robot).field("port", self.framed.transport()).finish()
    }
}

/// A `serial` link to `robot`'s board on `port`.
pub fn link<C>(opts: &SerialOptions, port: &Path, robot: &'static str) -> Result<SerialLink<C>, LinkError> {
    let t = SerialTransport::open(opts, port, robot)?;
    Ok(SerialLink { framed: Framed::new(t, robot), robot, baud: opts.baud, timeout: opts.timeout, ticks: 0 })
}

impl<C> SerialLink<C>
where
    C: Controller,
    C::Params: Serialize,
    C::Sensors: Serialize,
    C::Command: DeserializeOwned,
{
    /// Damages every sensor frame's bytes with `wire` before they are written (fault injection).
    pub fn with_wire(mut self, wire: Wire) -> Self {
        self.framed = self.framed.with_wire(wire);
        self
    }

    /// `e`, told with the port, the phase and what to check.
    fn explain(&mut self, e: LinkError, phase: Phase) -> LinkError {
        if matches!(e, LinkError::WrongImage { .. } | LinkError::ConfigRejected { .. } | LinkError::Rejected { .. }) {
            return e;
        }
        let t = self.framed.transport_mut();
        let fault = t.take_fault();
        let received = t.received();
        let port = t.path().display().to_string();
        let valid_frame = self.framed.identity().is_some();
        let timeout = self.timeout;
        let detail = match (phase, fault) {
            // Bytes, but not one frame: at another baud rate every byte is garbage.
            _ if !valid_frame && received > 0 => format!(
                "no valid frame in the {received} bytes received ({}): check the baud rate (--baud {}; the \
                 NUCLEO image runs at {DEFAULT_BAUD})",
                short(&e),
                self.baud
            ),
            (Phase::Hello, Some(PortFault::TimedOut)) => format!(
                "no answer to Hello within {timeout:?}: expected the {} image to answer (is the board flashed with \
                 it, powered, and on this port?)",
                expected_identity::<C>()
            ),
            (Phase::Tick(k), Some(PortFault::TimedOut)) => {
                format!("no reply to tick {k} within {timeout:?}; the run stopped at tick {k}")
            }
            (Phase::Tick(k), Some(PortFault::Failed(why))) => {
                format!(
                    "the port failed at tick {k} ({why}; cable pulled or board reset?); the run stopped at tick {k}"
                )
            }
            (Phase::Tick(k), None) if matches!(e, LinkError::Closed { .. }) => {
                format!("the port closed at tick {k} (cable pulled or board reset?); the run stopped at tick {k}")
            }
            (Phase::Tick(k), None) => format!("{}; the run stopped at tick {k}", short(&e)),
            (p, Some(PortFault::TimedOut)) => format!("no reply to {p:?} within {timeout:?}"),
            (p, Some(PortFault::Failed(why))) => format!("the port failed during {p:?} ({why})"),
            (p, None) => format!("during {p:?}: {}", short(&e)),
        };
        LinkError::Serial { robot: self.robot, port, detail }
    }
}

/// A link error's message without its `robot: ` prefix (the serial error adds its own).
fn short(e: &LinkError) -> String {
    let s = e.to_string();
    match s.split_once(": ") {
        Some((_, rest)) => rest.to_string(),
        None => s,
    }
}

impl<C> RobotLink<C> for SerialLink<C>
where
    C: Controller,
    C::Params: Serialize + Clone,
    C::Sensors: Serialize + Copy,
    C::Command: DeserializeOwned,
{
    fn configure(&mut self, cfg: &Configure<C::Params>) -> Result<(), LinkError> {
        // `Framed::configure` says Hello first: until an identity has come back, a failure is Hello's.
        self.framed.configure(cfg).map_err(|e| {
            let phase = if self.framed.identity().is_some() { Phase::Configure } else { Phase::Hello };
            self.explain(e, phase)
        })
    }

    fn send(&mut self, sensors: &C::Sensors) -> Result<(), LinkError> {
        let k = self.ticks;
        self.framed.send(sensors).map_err(|e| self.explain(e, Phase::Tick(k)))
    }

    fn receive(&mut self) -> Result<C::Command, LinkError> {
        let k = self.ticks;
        let c = self.framed.receive().map_err(|e| self.explain(e, Phase::Tick(k)))?;
        self.ticks += 1;
        Ok(c)
    }
}
