//! Links between the simulator and one robot's controller. The simulator speaks to every kind the
//! same way: one `Configure`, then per tick one sensor frame out and one command back.
//!
//! This file holds the [`RobotLink`] trait, the kinds, the errors and `inproc`; [`Framed`] (in
//! `framed.rs`) is the host side of the wire over any byte stream, [`Loopback`] (in `loopback.rs`)
//! the in-memory stream to the firmware's endpoint code that `bytes` frames over.

mod factory;
pub mod faults;
mod framed;
pub mod free;
mod loopback;
pub mod qemu;
pub mod replay;
pub mod serial;

pub use factory::make_link;
pub use framed::{Framed, Tap, Wire, HELLO_ATTEMPTS};
pub use loopback::{bytes, Bytes, Loopback};

use tacit_controllers::protocol::endpoint::FramePolicy;
use tacit_controllers::protocol::wire::{FrameError, Identity, Rejection};
use tacit_controllers::{Configure, Controller};

/// Which link carries the frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkKind {
    /// Direct calls.
    InProc,
    /// Every frame encoded and decoded, both ways.
    Bytes,
    /// Each robot's firmware image in QEMU, over an emulated UART (see [`crate::link::qemu`]).
    Qemu,
    /// Each robot's board on a serial port (see [`crate::link::serial`]); a robot without one, in-process over bytes.
    Serial,
}

impl LinkKind {
    pub fn name(self) -> &'static str {
        match self {
            LinkKind::InProc => "inproc",
            LinkKind::Bytes => "bytes",
            LinkKind::Qemu => "qemu",
            LinkKind::Serial => "serial",
        }
    }
}

/// How a link failed.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("{robot}: reply frame rejected: {err}")]
    Frame { robot: &'static str, err: FrameError },
    #[error("{robot}: could not encode a frame")]
    Encode { robot: &'static str },
    #[error("{robot}: link I/O failed: {detail}")]
    Io { robot: &'static str, detail: String },
    #[error("{robot}: link closed before the reply")]
    Closed { robot: &'static str },
    #[error("{robot}: reply answers frame {got}, expected {sent}")]
    WrongSeq { robot: &'static str, sent: u32, got: u32 },
    #[error("{robot} on {port}: {detail}")]
    Serial { robot: &'static str, port: String, detail: String },
    #[error("{robot}: {detail}")]
    Qemu { robot: &'static str, detail: String },
    #[error("{robot}: the controller refused its configuration: {detail}")]
    ConfigRejected { robot: &'static str, detail: String },
    #[error("{robot}: {detail}")]
    Unsupported { robot: &'static str, detail: String },
    #[error("{robot}: wrong image: this link drives a {expected}, but the image answered Hello as a {found}")]
    WrongImage { robot: &'static str, expected: String, found: Identity },
    #[error("{robot}: the robot rejected frame {seq} ({what}): {}{}", FrameError::kind_name(rejection.error),
        rejection.last_seq.map_or(String::new(), |l| format!(" (its last accepted frame is {l})")))]
    Rejected { robot: &'static str, seq: u32, what: &'static str, rejection: Rejection },
    #[error("{robot}: unexpected reply to frame {seq}: {got}")]
    Unexpected { robot: &'static str, seq: u32, got: String },
}

/// The identity a host expects of `C`'s image.
pub use tacit_controllers::protocol::endpoint::identity_of as expected_identity;

/// One robot's controller as the simulator sees it.
///
/// Each tick the simulator `send`s a sensor frame (unless a fault drops it) and then `receive`s:
/// that runs the robot's control period (its timer, in lockstep) and returns its command. The
/// robot applies [`FramePolicy`]: a tick without a new frame reuses the last for `hold_ticks`, then
/// answers zero with `LinkLost`.
pub trait RobotLink<C: Controller> {
    /// Sends the off-line configuration; fails if the controller refuses it.
    fn configure(&mut self, cfg: &Configure<C::Params>) -> Result<(), LinkError>;
    /// Sends one sensor frame.
    fn send(&mut self, sensors: &C::Sensors) -> Result<(), LinkError>;
    /// Runs the robot's control tick and returns its command.
    fn receive(&mut self) -> Result<C::Command, LinkError>;
    /// Sends one sensor frame, then runs the tick.
    fn step(&mut self, sensors: &C::Sensors) -> Result<C::Command, LinkError> {
        self.send(sensors)?;
        self.receive()
    }
}

/// `inproc`: direct calls into the controller, with the same missing-frame policy as the endpoint.
#[derive(Debug)]
pub struct InProc<C: Controller> {
    ctrl: C,
    robot: &'static str,
    policy: FramePolicy<C::Sensors>,
    seq: u32,
}

impl<C: Controller> InProc<C> {
    pub fn new(ctrl: C, robot: &'static str) -> Self {
        InProc { ctrl, robot, policy: FramePolicy::new(), seq: 0 }
    }
}

impl<C: Controller> RobotLink<C> for InProc<C> {
    fn configure(&mut self, cfg: &Configure<C::Params>) -> Result<(), LinkError> {
        self.ctrl.configure(cfg).map_err(|e| LinkError::ConfigRejected { robot: self.robot, detail: e.to_string() })?;
        self.policy.configured(cfg.hold_ticks);
        Ok(())
    }

    fn send(&mut self, sensors: &C::Sensors) -> Result<(), LinkError> {
        self.seq = self.seq.wrapping_add(1);
        self.policy.received(self.seq, *sensors);
        Ok(())
    }

    fn receive(&mut self) -> Result<C::Command, LinkError> {
        Ok(self.policy.tick(&mut self.ctrl).1)
    }
}
