//! The status word each controller returns with every command.

use serde::{Deserialize, Serialize};

/// Operating mode of a controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[repr(u8)]
pub enum Mode {
    /// No valid `Configure` frame yet: commands are zero.
    #[default]
    Unconfigured = 0,
    /// Running the configured law.
    Running = 1,
    /// Goal reached (ε stop of the open-loop leader, b₁ stop of the closed-loop leader): commands are zero.
    Stopped = 2,
    /// A fault (see the flags) forced zero commands this tick.
    Fault = 3,
    /// Configured, waiting for the first `Sensors` frame (the answer to a `Configure` frame).
    Ready = 4,
    /// No sensor frame for more than `hold_ticks` ticks: commands are zero until frames return.
    LinkLost = 5,
}

impl Mode {
    /// Every mode, in code order (`Mode::ALL[m as usize] == m`).
    pub const ALL: [Mode; 6] =
        [Mode::Unconfigured, Mode::Running, Mode::Stopped, Mode::Fault, Mode::Ready, Mode::LinkLost];

    /// The mode's name as the protocol document, the traces' `trace.columns.json` and the Python
    /// package spell it: `"Unconfigured"`, `"Running"`, `"Stopped"`, `"Fault"`, `"Ready"`, `"LinkLost"`.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Unconfigured => "Unconfigured",
            Mode::Running => "Running",
            Mode::Stopped => "Stopped",
            Mode::Fault => "Fault",
            Mode::Ready => "Ready",
            Mode::LinkLost => "LinkLost",
        }
    }

    /// The mode in lower-case words, as the firmware's logs print it (`mode: running -> link lost`,
    /// `tests/golden/*.out`): `"unconfigured"`, `"running"`, `"stopped"`, `"fault"`, `"ready"`,
    /// `"link lost"`.
    pub const fn log_name(self) -> &'static str {
        match self {
            Mode::Unconfigured => "unconfigured",
            Mode::Running => "running",
            Mode::Stopped => "stopped",
            Mode::Fault => "fault",
            Mode::Ready => "ready",
            Mode::LinkLost => "link lost",
        }
    }
}

/// Fault and event flags, one bit each.
pub mod flags {
    /// A sensor reading was NaN, infinite or outside the configured sensor range: commands are zero.
    pub const SENSOR_FAULT: u16 = 1 << 0;
    /// |ξ_f| ≥ 1: the force error left its funnel; the transform saturated.
    pub const FUNNEL_EXIT_FORCE: u16 = 1 << 1;
    /// |ξ_τ| ≥ 1: the torque error left its funnel; the transform saturated.
    pub const FUNNEL_EXIT_TORQUE: u16 = 1 << 2;
    /// A transform input was clipped to ±[`crate::ppc::XI_LIMIT`].
    pub const SATURATED: u16 = 1 << 3;
    /// The leader's law is singular at this state (cos θ or cos φ_l ≈ 0, |φ_l| ≥ π/2): commands are zero.
    pub const SINGULAR: u16 = 1 << 4;
    /// A frame addressed to this controller was rejected since the last command (see `frame_errors`).
    pub const FRAME_ERROR: u16 = 1 << 5;
    /// Protocol 2's answer to a refused `Configure`. Since protocol 3 a refusal is answered with a
    /// `Refused` reply (the key and the rule) and no command carries this bit; the bit stays
    /// reserved so that no other meaning is ever given to it.
    pub const CONFIG_REJECTED: u16 = 1 << 6;
    /// Sensors arrived before any valid configuration.
    pub const NOT_CONFIGURED: u16 = 1 << 7;
    /// This command was computed from a held (repeated) sensor frame: no new frame arrived this tick.
    pub const STALE: u16 = 1 << 8;
    /// No sensor frame for more than `hold_ticks` ticks: the command is zero (mode `LinkLost`).
    pub const LINK_LOST: u16 = 1 << 9;
    /// The law produced a non-finite value (from extreme but valid parameters or readings): commands
    /// are zero, mode `Fault`.
    pub const NON_FINITE: u16 = 1 << 10;
    /// The leader's adaptive object-mass estimate M̂_o (`docs/adaptive-mass.md` (A.3)) met its
    /// projection interval this tick: the gradient step would have left [min_kg, max_kg] and was cut
    /// to the bound. The run goes on; the host counts these ticks.
    pub const MASS_PROJECTED: u16 = 1 << 11;
    /// A timer-driven image is not keeping its rate: the previous control period ran into this one,
    /// or no idle moment came between the two (the receiver may be behind), so the frame this
    /// command rests on may be older than a period. Set by the board (`Core::period`), never by a
    /// lockstep tick. A host treats it as it treats `STALE`, and counts it.
    pub const OVERRUN: u16 = 1 << 12;

    /// Every flag with its name, in bit order (`ALL[i].1 == 1 << i`).
    pub const ALL: [(&str, u16); 13] = [
        ("SENSOR_FAULT", SENSOR_FAULT),
        ("FUNNEL_EXIT_FORCE", FUNNEL_EXIT_FORCE),
        ("FUNNEL_EXIT_TORQUE", FUNNEL_EXIT_TORQUE),
        ("SATURATED", SATURATED),
        ("SINGULAR", SINGULAR),
        ("FRAME_ERROR", FRAME_ERROR),
        ("CONFIG_REJECTED", CONFIG_REJECTED),
        ("NOT_CONFIGURED", NOT_CONFIGURED),
        ("STALE", STALE),
        ("LINK_LOST", LINK_LOST),
        ("NON_FINITE", NON_FINITE),
        ("MASS_PROJECTED", MASS_PROJECTED),
        ("OVERRUN", OVERRUN),
    ];
}

/// Mode, flags and funnel margin: the status word carried in every `Command` frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Status {
    /// Operating mode.
    pub mode: Mode,
    /// Bitwise OR of [`flags`].
    pub flags: u16,
    /// Follower: 1 − max(|ξ_f|, |ξ_τ|), in (0, 1] inside both funnels, ≤ 0 outside. Leaders: 1.
    /// Always finite. A reply in which the law did not run (every mode but `Running`: `Fault`,
    /// whatever its flags, `Stopped`, `Ready`, `LinkLost`, `Unconfigured`) carries exactly 1: no
    /// margin was measured, and the mode and flags say why.
    pub funnel_margin: f32,
    /// Rejected frames since boot (saturating).
    pub frame_errors: u16,
}

impl Status {
    /// Packs mode and flags into one integer for traces: `mode << 16 | flags`.
    pub fn word(&self) -> u32 {
        ((self.mode as u32) << 16) | self.flags as u32
    }
}

/// A velocity command for a unicycle: forward speed and turn rate, with its status.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Command {
    /// Forward speed u (m/s).
    pub u_mps: f32,
    /// Turn rate r (rad/s).
    pub r_radps: f32,
    /// Mode, flags and funnel margin of this tick.
    pub status: Status,
}

impl Command {
    /// Zero velocity with the given mode and flags.
    pub fn zero(mode: Mode, flags: u16) -> Self {
        Command { u_mps: 0.0, r_radps: 0.0, status: Status { mode, flags, funnel_margin: 1.0, frame_errors: 0 } }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tables_are_in_code_and_bit_order() {
        for (i, (_, bit)) in flags::ALL.iter().enumerate() {
            assert_eq!(*bit, 1 << i, "flags::ALL[{i}]");
        }
        for (i, m) in Mode::ALL.iter().enumerate() {
            assert_eq!(*m as usize, i, "Mode::ALL[{i}]");
        }
    }
}
