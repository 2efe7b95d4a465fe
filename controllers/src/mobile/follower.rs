//! The follower: prescribed-performance force/torque control, thesis §2.2, laws (2.25)–(2.26).
//!
//! It feels the bar force F and torque T at its compliant joint. It never sees the leader.

use crate::config::{self, ConfigError, Reason};
use crate::mobile::ANGLE_RANGE_RAD;
use crate::ppc::{transform, Performance, PerformanceClock, TRANSFORM_LIMIT};
use crate::protocol::controller::{Configure, Controller};
use crate::protocol::status::{flags, Command, Mode, Status};
use serde::{Deserialize, Serialize};

/// The largest k_f or k_τ accepted: gain × [`TRANSFORM_LIMIT`] stays below `f32::MAX`, so no reading can
/// drive the command of (2.25)–(2.26) to ±∞ and the step needs no finiteness check of its own.
pub const GAIN_LIMIT: f32 = 2.0e37;

const _: () = assert!(GAIN_LIMIT * TRANSFORM_LIMIT < f32::MAX);

/// What the follower's own sensors report: the contact's force and torque, and its own odometry.
///
/// The law (2.25)–(2.26) uses `force_n` and `torque_nm` only. The odometry fields are checked on
/// every step (`odom_x_m`, `odom_y_m` against `position_range_m`, `odom_theta_rad` against
/// [`ANGLE_RANGE_RAD`]; a bad one is a `SENSOR_FAULT` with a zero command) but the law never reads them: they are in the
/// frame because a follower robot has odometry and a host logs it (`docs/protocol.md`).
///
/// There is deliberately no field that could carry anything of the leader's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FollowerSensors {
    /// Compression force F along the bar (N), from the contact's force sensor.
    pub force_n: f32,
    /// Torque T at the compliant joint (N·m).
    pub torque_nm: f32,
    /// Own odometry: x (m). Range-checked, not used by the law.
    pub odom_x_m: f32,
    /// Own odometry: y (m). Range-checked, not used by the law.
    pub odom_y_m: f32,
    /// Own odometry: heading (rad). Range-checked against [`ANGLE_RANGE_RAD`], not used by the law.
    pub odom_theta_rad: f32,
}

/// Follower parameters, set off-line. Field names are the scenario file's `[follower]` keys.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields)]
pub struct FollowerParams {
    /// F_d: desired compression force (N).
    pub force_desired_n: f32,
    /// F̄: the largest force the contact can bear (2.7) (N).
    pub force_max_n: f32,
    /// T̄: the largest torque allowed (2.22), below |T(±π/2)| (N·m).
    pub torque_max_nm: f32,
    /// ρ_f(0) (N).
    pub rho_f0_n: f32,
    /// ρ_f,∞ (N).
    pub rho_f_inf_n: f32,
    /// Decay rate l of ρ_f (1/s).
    pub rho_f_decay_per_s: f32,
    /// ρ_τ(0) (N·m).
    pub rho_tau0_nm: f32,
    /// ρ_τ,∞ (N·m).
    pub rho_tau_inf_nm: f32,
    /// Decay rate of ρ_τ (1/s).
    pub rho_tau_decay_per_s: f32,
    /// k_f of (2.25) (m/s).
    pub k_f_mps: f32,
    /// k_τ of (2.26) (rad/s).
    pub k_tau_radps: f32,
    /// Force-sensor full scale: |F| above it is a sensor fault (N).
    pub force_range_n: f32,
    /// Torque-sensor full scale (N·m).
    pub torque_range_nm: f32,
    /// Odometry range: |x|, |y| above it is a sensor fault (m).
    pub position_range_m: f32,
}

impl FollowerParams {
    /// ρ_f as a [`Performance`].
    pub fn rho_f(&self) -> Performance {
        Performance { initial: self.rho_f0_n, steady: self.rho_f_inf_n, decay_per_s: self.rho_f_decay_per_s }
    }

    /// ρ_τ as a [`Performance`].
    pub fn rho_tau(&self) -> Performance {
        Performance { initial: self.rho_tau0_nm, steady: self.rho_tau_inf_nm, decay_per_s: self.rho_tau_decay_per_s }
    }

    /// Checks every parameter; the error names the first offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        config::positive("force_desired_n", self.force_desired_n)?;
        config::positive("force_max_n", self.force_max_n)?;
        if self.force_max_n <= self.force_desired_n {
            return Err(ConfigError { param: "force_max_n", reason: Reason::Above("force_desired_n") });
        }
        config::positive("torque_max_nm", self.torque_max_nm)?;
        self.rho_f().validate(["rho_f0_n", "rho_f_inf_n", "rho_f_decay_per_s"])?;
        self.rho_tau().validate(["rho_tau0_nm", "rho_tau_inf_nm", "rho_tau_decay_per_s"])?;
        if self.rho_tau0_nm > self.torque_max_nm {
            // (2.22): |T| < ρ_τ(t) ≤ T̄.
            return Err(ConfigError { param: "rho_tau0_nm", reason: Reason::AtMost("torque_max_nm") });
        }
        config::positive("k_f_mps", self.k_f_mps)?;
        config::in_range("k_f_mps", self.k_f_mps, 0.0, GAIN_LIMIT)?;
        config::positive("k_tau_radps", self.k_tau_radps)?;
        config::in_range("k_tau_radps", self.k_tau_radps, 0.0, GAIN_LIMIT)?;
        config::positive("force_range_n", self.force_range_n)?;
        config::positive("torque_range_nm", self.torque_range_nm)?;
        config::positive("position_range_m", self.position_range_m)
    }
}

#[derive(Clone, Copy, Debug)]
struct Active {
    p: FollowerParams,
    rho_f: PerformanceClock,
    rho_tau: PerformanceClock,
}

/// The follower controller.
#[derive(Clone, Debug, Default)]
pub struct Follower {
    active: Option<Active>,
    tick: u32,
}

/// The follower's law evaluated at one sample: what it commands and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerLaw {
    /// u_f of (2.25) (m/s).
    pub u_mps: f32,
    /// r_f of (2.26) (rad/s).
    pub r_radps: f32,
    /// ξ_f = 2e_f/ρ_f of (2.27), before the funnel guard.
    pub xi_f: f32,
    /// ξ_τ = T/ρ_τ of (2.28), before the funnel guard.
    pub xi_tau: f32,
    /// The [`flags`] this sample raised: `FUNNEL_EXIT_FORCE`, `FUNNEL_EXIT_TORQUE`, `SATURATED`.
    pub flags: u16,
}

/// Force/torque law (2.25)–(2.26) with normalised errors (2.27)–(2.28) and the funnel guard.
#[inline(always)]
pub fn follower_law(p: &FollowerParams, force_n: f32, torque_nm: f32, rho_f: f32, rho_tau: f32) -> FollowerLaw {
    // e_f = F − F_d − ρ_f/2 and ξ_f = 2e_f/ρ_f (2.27); ξ_τ = T/ρ_τ (2.28).
    let e_f = force_n - p.force_desired_n - 0.5 * rho_f;
    let xi_f = 2.0 * e_f / rho_f;
    let xi_tau = torque_nm / rho_tau;
    let tf = transform(xi_f);
    let tt = transform(xi_tau);
    let mut fl = 0;
    if tf.exited {
        fl |= flags::FUNNEL_EXIT_FORCE;
    }
    if tt.exited {
        fl |= flags::FUNNEL_EXIT_TORQUE;
    }
    if tf.saturated || tt.saturated {
        fl |= flags::SATURATED;
    }
    FollowerLaw {
        // u_f = −k_f ln((1+ξ_f)/(1−ξ_f)), thesis (2.25).
        u_mps: -p.k_f_mps * tf.value,
        // r_f = k_τ ln((1+ξ_τ)/(1−ξ_τ)), thesis (2.26).
        r_radps: p.k_tau_radps * tt.value,
        xi_f,
        xi_tau,
        flags: fl,
    }
}

/// The larger of two finite values, without `f32::max`'s NaN handling (ξ is finite here: the
/// sensors were checked and ρ > 0), which costs a dozen instructions on the M4F.
fn larger(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

impl Follower {
    /// A follower that waits for its configuration.
    pub const fn new() -> Self {
        Follower { active: None, tick: 0 }
    }

    /// Ticks stepped since the last configuration.
    pub fn tick(&self) -> u32 {
        self.tick
    }
}

impl Controller for Follower {
    type Params = FollowerParams;
    const ROLE: crate::protocol::identity::Role = crate::protocol::identity::Role::Follower;
    const TASK: crate::protocol::identity::Task = crate::protocol::identity::Task::Mobile;
    const SCHEMA: u32 = crate::protocol::identity::schema::MOBILE_FOLLOWER;
    type Sensors = FollowerSensors;
    type Command = Command;

    fn configure(&mut self, cfg: &Configure<FollowerParams>) -> Result<(), ConfigError> {
        config::control_rate(cfg.control_rate_hz)?;
        cfg.params.validate()?;
        let dt_s = 1.0 / cfg.control_rate_hz;
        self.active = Some(Active {
            p: cfg.params,
            rho_f: PerformanceClock::new(cfg.params.rho_f(), dt_s),
            rho_tau: PerformanceClock::new(cfg.params.rho_tau(), dt_s),
        });
        self.tick = 0;
        Ok(())
    }

    fn step(&mut self, s: &FollowerSensors) -> Command {
        let Some(a) = self.active.as_mut() else {
            return Command::zero(Mode::Unconfigured, flags::NOT_CONFIGURED);
        };
        self.tick = self.tick.saturating_add(1);
        // The funnels advance every tick, whatever the sensors say, so they stay in step with time.
        let rho_f = a.rho_f.advance();
        let rho_tau = a.rho_tau.advance();
        // `|v| <= range` is false for NaN and ±∞ (the ranges are finite), so it is the finiteness check too.
        let in_range = s.odom_theta_rad.abs() <= ANGLE_RANGE_RAD
            && s.force_n.abs() <= a.p.force_range_n
            && s.torque_nm.abs() <= a.p.torque_range_nm
            && s.odom_x_m.abs() <= a.p.position_range_m
            && s.odom_y_m.abs() <= a.p.position_range_m;
        if !in_range {
            return Command::zero(Mode::Fault, flags::SENSOR_FAULT);
        }
        // Finite by construction: |transform| ≤ TRANSFORM_LIMIT and the gains are ≤ GAIN_LIMIT.
        let law = follower_law(&a.p, s.force_n, s.torque_nm, rho_f, rho_tau);
        Command {
            u_mps: law.u_mps,
            r_radps: law.r_radps,
            status: Status {
                mode: Mode::Running,
                flags: law.flags,
                funnel_margin: 1.0 - larger(law.xi_f.abs(), law.xi_tau.abs()),
                frame_errors: 0,
            },
        }
    }
}
