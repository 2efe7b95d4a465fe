//! Command shaping for the leader: a limit on how fast its commanded speeds may change.
//!
//! The leader laws command velocity steps: the open-loop law (2.55) asks for its largest speed at
//! t = 0, the scripted one for its cruise speed, and a real robot's wheels, traction- and
//! torque-limited, cannot follow. Neither can the follower, which must keep its force funnel while
//! the leader runs away from it. With shaping the leader sends
//!
//! u_k = clamp(u*_k, u_{k−1} − a·T, u_{k−1} + a·T),   r_k = clamp(r*_k, r_{k−1} − α·T, r_{k−1} + α·T),
//!
//! u*, r* the law's commands, T the control period, a and α the limits, from rest (u₋₁ = r₋₁ = 0).
//! A rate limiter rather than a reference governor: it needs no model of the follower, it is
//! inactive whenever the law's own commands change more slowly than the limits (as they do once the
//! transient is over: the laws of §2.3 converge exponentially), and then the closed loop is the
//! thesis's, so (2.55)'s and (2.72)'s convergence resumes from wherever the state is at that time.
//! A limited command is flagged `SATURATED`.

use crate::config::{self, ConfigError};
use serde::{Deserialize, Serialize};

/// The leader's command shaping, the `[leader.shaping]` table of a scenario file; 0 (the default)
/// leaves an axis unlimited.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields, default)]
pub struct Shaping {
    /// a: the largest change of the commanded forward speed per second (m/s²); 0: none.
    pub max_accel_mps2: f32,
    /// α: the largest change of the commanded yaw rate per second (rad/s²); 0: none.
    pub max_yaw_accel_radps2: f32,
}

/// The largest limit accepted (per second): beyond it a limit cannot bind at any rate a controller
/// accepts, so it is a units mistake.
pub const MAX_LIMIT: f32 = 1.0e6;

impl Shaping {
    /// Checks both limits: finite and in [0, [`MAX_LIMIT`]].
    pub fn validate(&self) -> Result<(), ConfigError> {
        config::in_range("shaping.max_accel_mps2", self.max_accel_mps2, 0.0, MAX_LIMIT)?;
        config::in_range("shaping.max_yaw_accel_radps2", self.max_yaw_accel_radps2, 0.0, MAX_LIMIT)
    }

    /// The commands sent after `last` (the previous ones) when the law asks for `want`, over a
    /// period of `dt_s`, and whether a limit bound. Inputs finite (the caller checks); no panic.
    pub fn limit(&self, dt_s: f32, last: (f32, f32), want: (f32, f32)) -> ((f32, f32), bool) {
        let axis = |max: f32, from: f32, to: f32| {
            if max > 0.0 {
                let d = max * dt_s;
                to.max(from - d).min(from + d)
            } else {
                to
            }
        };
        let out = (axis(self.max_accel_mps2, last.0, want.0), axis(self.max_yaw_accel_radps2, last.1, want.1));
        (out, out != want)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_becomes_a_ramp_and_a_slow_command_passes_unchanged() {
        let s = Shaping { max_accel_mps2: 2.0, max_yaw_accel_radps2: 0.0 };
        let mut last = (0.0, 0.0);
        for k in 1..=5 {
            let (out, limited) = s.limit(0.1, last, (1.3, -3.0));
            assert!((out.0 - 0.2 * k as f32).abs() < 1e-6 && out.1 == -3.0 && limited, "{k}: {out:?}");
            last = out;
        }
        let (out, limited) = s.limit(0.1, (1.0, 0.0), (1.1, 0.5));
        assert_eq!((out, limited), ((1.1, 0.5), false));
        assert_eq!(Shaping::default().limit(0.001, (0.0, 0.0), (5.0, 5.0)), ((5.0, 5.0), false));
    }

    #[test]
    fn limits_are_checked() {
        assert!(Shaping::default().validate().is_ok());
        let e = Shaping { max_accel_mps2: -1.0, ..Default::default() }.validate().unwrap_err();
        assert_eq!(e.param, "shaping.max_accel_mps2");
        let e = Shaping { max_yaw_accel_radps2: f32::NAN, ..Default::default() }.validate().unwrap_err();
        assert_eq!(e.param, "shaping.max_yaw_accel_radps2");
    }
}
