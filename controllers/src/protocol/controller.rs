//! The shape every controller shares: configure once, then one `step` per control tick.

use crate::config::ConfigError;
use crate::protocol::identity::{Role, Task};
use crate::protocol::status::{Command, Mode, Status};
use serde::{Deserialize, Serialize};

/// The off-line configuration sent once, before start, in a `Configure` frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Configure<P> {
    /// The fixed control rate; one `step` is one period 1/rate.
    pub control_rate_hz: f32,
    /// Ticks without a new sensor frame on which the last one is reused, before the robot brakes
    /// to zero and reports `LinkLost` (the endpoint applies it: `endpoint.rs`).
    pub hold_ticks: u16,
    /// The controller's own parameters (its [`Controller::Params`]).
    pub params: P,
}

/// A fixed-step controller: a small state machine over plain f32 data, with no I/O.
///
/// Time inside is an integer tick count: the k-th `step` after `configure` runs at t = k / rate.
pub trait Controller {
    /// Which robot this controller drives (reported in [`crate::protocol::identity::Identity`]).
    const ROLE: Role;
    /// The task shape of its messages.
    const TASK: Task;
    /// FNV-1a of its message schema text, `docs/protocol-schema/<role>-<task>.txt`
    /// (`tests/tests/protocol_schema.rs` derives the text from the types and checks this value).
    const SCHEMA: u32;
    /// The off-line parameters [`Controller::configure`] takes, inside a [`Configure`].
    type Params;
    /// One sensor frame's payload (plain data: the endpoint holds the last one).
    type Sensors: Copy + core::fmt::Debug;
    /// What it answers each tick, carrying a [`Status`].
    type Command: Reply;
    /// Validates and applies a configuration; resets the tick count. A refusal keeps the previous state.
    fn configure(&mut self, cfg: &Configure<Self::Params>) -> Result<(), ConfigError>;
    /// One control tick. Never panics, never returns a NaN or infinite command.
    fn step(&mut self, sensors: &Self::Sensors) -> Self::Command;
    /// Frames returned after `LinkLost`; called before the next `step`. A controller whose state
    /// went stale over the outage restarts it here (the default keeps everything).
    fn resume(&mut self) {}
}

/// A command frame's payload: any value with a status word, and a zero (safe) value.
pub trait Reply: Copy + core::fmt::Debug {
    /// The status word.
    fn status(&self) -> &Status;
    /// The status word, to update (frame-error counts).
    fn status_mut(&mut self) -> &mut Status;
    /// The safe command: actuators at zero, with this mode and these flags.
    fn idle(mode: Mode, flags: u16) -> Self;
}

/// Elapsed time in seconds at `tick` for a period `dt_s`; exact for tick < 2²⁴.
pub(crate) fn tick_time(tick: u32, dt_s: f32) -> f32 {
    tick as f32 * dt_s
}

impl Reply for Command {
    fn status(&self) -> &Status {
        &self.status
    }
    fn status_mut(&mut self) -> &mut Status {
        &mut self.status
    }
    fn idle(mode: Mode, flags: u16) -> Self {
        Command::zero(mode, flags)
    }
}
