//! The leader: it knows the goal, moves, and feels only its own pose and its free joint φ_l.
//!
//! Four laws, chosen by the `Configure` frame: open-loop point stabilisation (2.53)–(2.55), closed-loop
//! car-like point stabilisation (2.59)–(2.66) with the b₁ stop (2.72), closed-loop car-like trajectory
//! tracking of an on-board reference (De Luca–Oriolo–Samson's chained-form law through the same
//! (2.59)–(2.66)), and a scripted manoeuvre (A1).

use crate::config::{self, ConfigError, Reason};
use crate::math::{sincos, wrap_angle};
use crate::mobile::chained::{design3, design4, design_tracking, Gains3, Gains4, TrackingGains};
pub use crate::mobile::chained::{CarChart, COS_MIN};
pub use crate::mobile::shaping::Shaping;
use crate::mobile::ANGLE_RANGE_RAD;
use crate::protocol::controller::{tick_time, Configure, Controller};
use crate::protocol::status::{flags, Command, Mode, Status};
use core::f32::consts::{PI, TAU};
use nalgebra::{Vector2, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// The most turns a scripted leader holds.
pub const MAX_TURNS: usize = 4;

/// What the leader's own sensors report: its pose and the angle of its free joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LeaderSensors {
    /// Own position x (m).
    pub x_m: f32,
    /// Own position y (m).
    pub y_m: f32,
    /// Own heading θ_l (rad); |θ_l| > [`ANGLE_RANGE_RAD`] is a sensor fault.
    pub theta_rad: f32,
    /// Free-joint angle φ_l = θ_l − θ (rad), from the joint encoder; |φ_l| > [`ANGLE_RANGE_RAD`] is a
    /// sensor fault.
    pub phi_l_rad: f32,
}

/// Open-loop point stabilisation, §2.3.2. Keys of the scenario's `[leader]` table with `law = "open-loop"`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields)]
pub struct OpenLoopParams {
    /// k of (2.51) (1/s).
    pub k_per_s: f32,
    /// Requested eigenvalues of Λ (n = 3), negative (1/s).
    pub eigenvalues_per_s: [f32; 2],
    /// ε: stop when |k x_l| ≤ ε (m/s).
    pub stop_epsilon_mps: f32,
    /// Localisation range: |x|, |y| above it is a sensor fault (m).
    pub position_range_m: f32,
    /// Command shaping ([`Shaping`]): off unless set.
    #[serde(default)]
    pub shaping: Shaping,
}

/// Closed-loop car-like point stabilisation, §2.3.3–2.3.4. `law = "closed-loop"`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields)]
pub struct ClosedLoopParams {
    /// k of (2.51) (1/s).
    pub k_per_s: f32,
    /// Requested eigenvalues of Λ (n = 4), negative (1/s).
    pub eigenvalues_per_s: [f32; 3],
    /// b₁: stop when |z₁| ≤ b₁ (2.72) (m).
    pub stop_bound_m: f32,
    /// L_d: inter-robot distance at F = F_d, the car's wheelbase l in (2.59)–(2.64) (m).
    pub bar_length_desired_m: f32,
    /// L₀: natural bar length, used in (2.66) (m).
    pub bar_length_natural_m: f32,
    /// Localisation range (m).
    pub position_range_m: f32,
    /// Command shaping ([`Shaping`]): off unless set.
    #[serde(default)]
    pub shaping: Shaping,
}

/// Closed-loop car-like trajectory tracking, `law = "tracking"`: the formation, seen as the car (2.58)
/// through (2.59)–(2.66), follows a reference car generated on board from these parameters.
///
/// The reference is the car's rear point (the follower's place) running along the sinusoid
/// y_d = y₀ + A sin(2π(x_d − x₀)/λ) at a constant ẋ_d = ±`speed_x_mps` from (x₀, y₀) at t = 0 (see
/// [`TrackingParams::reference`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields)]
pub struct TrackingParams {
    /// k₁ of the z̃₁ loop v₁ = u₁d − k₁z̃₁ (1/s).
    pub k1_per_s: f32,
    /// Roots μᵢ of μ³ + k₂μ² + k₃μ + k₄, negative, per metre the reference travels along x (1/m).
    pub eigenvalues_per_m: [f32; 3],
    /// |ẋ_d| = |u₁d|: the reference's constant velocity along x (m/s).
    pub speed_x_mps: f32,
    /// Drive the reference backward (ẋ_d = −`speed_x_mps`, the car reversing with θ_d near 0).
    pub reverse: bool,
    /// x₀: the reference rear point's x at t = 0 (m).
    pub start_x_m: f32,
    /// y₀: the reference rear point's y at t = 0 (m).
    pub start_y_m: f32,
    /// A: the sinusoid's amplitude (m); 0 gives a straight line.
    pub amplitude_m: f32,
    /// λ: the sinusoid's wavelength along x (m).
    pub wavelength_m: f32,
    /// L_d: inter-robot distance at F = F_d, the car's wheelbase l in (2.59)–(2.64) (m).
    pub bar_length_desired_m: f32,
    /// L₀: natural bar length, used in (2.66) (m).
    pub bar_length_natural_m: f32,
    /// Localisation range (m).
    pub position_range_m: f32,
    /// Command shaping ([`Shaping`]): off unless set.
    #[serde(default)]
    pub shaping: Shaping,
}

/// The reference car at one instant: its chained state (2.59) and chained inputs (2.62).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarReference {
    /// z_d = (x_d, sec³θ_d tan φ_d / l, tan θ_d, y_d) (2.59).
    pub z: Vector4<f32>,
    /// u₁d = ż₁d (m/s).
    pub u1: f32,
    /// u₂d = ż₂d (1/(m·s)).
    pub u2: f32,
}

impl CarReference {
    /// The reference car's (x, y, θ, φ) for wheelbase `l`, inverting (2.59): θ = atan z₃, φ = atan(l z₂ cos³θ).
    pub fn pose(&self, l: f32) -> [f32; 4] {
        let theta = libm::atanf(self.z.z);
        let c = libm::cosf(theta);
        [self.z.x, self.z.w, theta, libm::atanf(l * self.z.y * c * c * c)]
    }
}

/// One smooth turn: r = (2·angle/D)·sin²(π(t − t₀)/D) for t ∈ [t₀, t₀ + D).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Turn {
    /// t₀: when the turn starts (s).
    pub start_s: f32,
    /// D: how long it lasts (s).
    pub duration_s: f32,
    /// The heading change over the whole turn, ∫r dt (rad).
    pub angle_rad: f32,
}

/// A scripted leader for scenario A1: constant speed and up to [`MAX_TURNS`] smooth turns.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ScriptedParams {
    /// u_l: the constant forward speed (m/s).
    pub speed_mps: f32,
    /// The first `turn_count` entries are used.
    pub turns: [Turn; MAX_TURNS],
    /// How many of `turns` are used, at most [`MAX_TURNS`].
    pub turn_count: u8,
    /// Localisation range (m).
    pub position_range_m: f32,
    /// Command shaping ([`Shaping`]): off unless set.
    #[serde(default)]
    pub shaping: Shaping,
}

/// Which leader law to run, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LeaderParams {
    /// Open-loop point stabilisation (2.53)–(2.55) with the ε stop.
    OpenLoop(OpenLoopParams),
    /// Closed-loop car-like point stabilisation (2.59)–(2.66) with the b₁ stop (2.72).
    ClosedLoop(ClosedLoopParams),
    /// The scripted A1 manoeuvre: constant speed and smooth turns, no feedback.
    Scripted(ScriptedParams),
    /// Closed-loop car-like tracking of the on-board sinusoid, through (2.59)–(2.66).
    Tracking(TrackingParams),
}

impl ScriptedParams {
    /// The turns in use.
    pub fn active_turns(&self) -> &[Turn] {
        self.turns.get(..self.turn_count as usize).unwrap_or(&[])
    }

    fn validate(&self) -> Result<(), ConfigError> {
        config::finite("speed_mps", self.speed_mps)?;
        config::positive("position_range_m", self.position_range_m)?;
        config::in_range("turns", self.turn_count as f32, 0.0, MAX_TURNS as f32)?;
        for t in self.active_turns() {
            config::finite("turns.start_s", t.start_s)?;
            config::positive("turns.duration_s", t.duration_s)?;
            config::finite("turns.angle_rad", t.angle_rad)?;
        }
        Ok(())
    }
}

/// L_d > 0, L₀ > 0 and L_d ≤ L₀, for the laws that see the formation as a car.
fn check_bar_lengths(desired_m: f32, natural_m: f32) -> Result<(), ConfigError> {
    config::positive("bar_length_desired_m", desired_m)?;
    config::positive("bar_length_natural_m", natural_m)?;
    if desired_m > natural_m {
        return Err(ConfigError { param: "bar_length_desired_m", reason: Reason::AtMost("bar_length_natural_m") });
    }
    Ok(())
}

impl TrackingParams {
    fn validate(&self) -> Result<(), ConfigError> {
        design_tracking(self.k1_per_s, self.eigenvalues_per_m)?;
        config::positive("speed_x_mps", self.speed_x_mps)?;
        config::positive("position_range_m", self.position_range_m)?;
        let r = self.position_range_m;
        config::in_range("start_x_m", self.start_x_m, -r, r)?;
        config::in_range("start_y_m", self.start_y_m, -r, r)?;
        config::finite("amplitude_m", self.amplitude_m)?;
        config::positive("wavelength_m", self.wavelength_m)?;
        check_bar_lengths(self.bar_length_desired_m, self.bar_length_natural_m)
    }

    /// The reference at `t_s`, in closed form along y = f(x) = y₀ + A sin(ω(x − x₀)), ω = 2π/λ.
    ///
    /// In the chained form (2.59) of a car moving along y = f(x), z₃ = tan θ = f′, z₂ = dz₃/dz₁ = f″ (from
    /// ż₃ = z₂v₁ (2.62)), so: x_d = x₀ + u₁d t, z_d = (x_d, f″(x_d), f′(x_d), f(x_d)), u₂d = f‴(x_d)u₁d.
    /// The steering this asks of the car, φ_d = atan(l f″/(1 + f′²)^{3/2}) = atan(l κ_d), stays in
    /// (−π/2, π/2) for any path, and θ_d = atan f′ too: the reference never leaves the chart of (2.59).
    pub fn reference(&self, t_s: f32) -> CarReference {
        self.path().at(t_s)
    }

    /// The reference's constants, computed once (the leader does so at configure time).
    pub fn path(&self) -> SinePath {
        let u1 = if self.reverse { -self.speed_x_mps } else { self.speed_x_mps };
        let w = TAU / self.wavelength_m;
        let aw = self.amplitude_m * w;
        let aw2 = aw * w;
        SinePath { x0: self.start_x_m, y0: self.start_y_m, a: self.amplitude_m, u1, w, aw, aw2, neg_aw3: -aw2 * w }
    }
}

/// The sinusoidal reference of [`TrackingParams::reference`] with its constants precomputed:
/// u₁d, ω = 2π/λ, Aω, Aω², −Aω³.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SinePath {
    x0: f32,
    y0: f32,
    a: f32,
    u1: f32,
    w: f32,
    aw: f32,
    aw2: f32,
    neg_aw3: f32,
}

impl SinePath {
    /// The reference at `t_s`: z_d = (x_d, f″(x_d), f′(x_d), f(x_d)), u₂d = f‴(x_d)u₁d.
    pub fn at(&self, t_s: f32) -> CarReference {
        let s = self.u1 * t_s;
        let (sin_ws, cos_ws) = sincos(self.w * s);
        CarReference {
            z: Vector4::new(self.x0 + s, -self.aw2 * sin_ws, self.aw * cos_ws, self.y0 + self.a * sin_ws),
            u1: self.u1,
            u2: self.neg_aw3 * cos_ws * self.u1,
        }
    }
}

impl LeaderParams {
    /// Checks every parameter; the error names the first offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self {
            LeaderParams::OpenLoop(p) => {
                design3(p.k_per_s, p.eigenvalues_per_s)?;
                config::positive("stop_epsilon_mps", p.stop_epsilon_mps)?;
                config::positive("position_range_m", p.position_range_m)
            }
            LeaderParams::ClosedLoop(p) => {
                design4(p.k_per_s, p.eigenvalues_per_s)?;
                config::positive("stop_bound_m", p.stop_bound_m)?;
                check_bar_lengths(p.bar_length_desired_m, p.bar_length_natural_m)?;
                config::positive("position_range_m", p.position_range_m)
            }
            LeaderParams::Scripted(p) => p.validate(),
            LeaderParams::Tracking(p) => p.validate(),
        }?;
        self.shaping().validate()
    }

    /// The law's command shaping.
    pub fn shaping(&self) -> Shaping {
        match self {
            LeaderParams::OpenLoop(p) => p.shaping,
            LeaderParams::ClosedLoop(p) => p.shaping,
            LeaderParams::Scripted(p) => p.shaping,
            LeaderParams::Tracking(p) => p.shaping,
        }
    }

    fn position_range_m(&self) -> f32 {
        match self {
            LeaderParams::OpenLoop(p) => p.position_range_m,
            LeaderParams::ClosedLoop(p) => p.position_range_m,
            LeaderParams::Scripted(p) => p.position_range_m,
            LeaderParams::Tracking(p) => p.position_range_m,
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Law {
    OpenLoop { p: OpenLoopParams, g: Gains3 },
    ClosedLoop { p: ClosedLoopParams, g: Gains4 },
    Scripted { p: ScriptedParams },
    Tracking { p: TrackingParams, g: TrackingGains, path: SinePath },
}

#[derive(Clone, Copy, Debug)]
struct Active {
    law: Law,
    position_range_m: f32,
    dt_s: f32,
    shaping: Shaping,
    /// The last command sent while running, from rest: what [`Shaping`] limits the next one against.
    last: (f32, f32),
}

/// The leader controller.
#[derive(Clone, Debug, Default)]
pub struct Leader {
    active: Option<Active>,
    tick: u32,
}

/// A law's output before it becomes a [`Command`].
enum Out {
    Run(f32, f32),
    Stop,
    Singular,
}

/// Open-loop inputs (2.55) from chained form (2.53)–(2.54), with the ε stop.
fn open_loop(p: &OpenLoopParams, g: &Gains3, s: &LeaderSensors) -> Out {
    if (g.k * s.x_m).abs() <= p.stop_epsilon_mps {
        return Out::Stop;
    }
    let (sin_t, cos_t) = sincos(s.theta_rad);
    if cos_t.abs() < COS_MIN {
        return Out::Singular;
    }
    // Chained form (2.53): z = (x_l, tan θ_l, y_l).
    let z = Vector3::new(s.x_m, sin_t / cos_t, s.y_m);
    let v = g.law(&z);
    // Inputs (2.54): u_l = v₁/cos θ_l, r_l = v₂ cos²θ_l; with (2.51) this is (2.55).
    Out::Run(v.x / cos_t, v.y * cos_t * cos_t)
}

/// The formation as the leader sees it: object heading θ = θ_l − φ_l, the car chart at (θ, φ_l) with
/// l = L_d, and the estimated rear point (x, y) = p_l − L_d(cos θ, sin θ) (§2.3.3). `None` if singular.
fn formation_car(l: f32, s: &LeaderSensors) -> Option<(CarChart, f32, f32)> {
    let theta = wrap_angle(s.theta_rad - s.phi_l_rad);
    let c = CarChart::new(l, theta, s.phi_l_rad)?;
    Some((c, s.x_m - l * c.cos_t, s.y_m - l * c.sin_t))
}

/// The leader's commands from chained inputs v: (u, r) by (2.63)–(2.64), then r_l = r + u_l sin φ_l / L₀ (2.66).
fn formation_inputs(c: &CarChart, v: &Vector2<f32>, natural_length_m: f32) -> Out {
    let (u, r) = c.inputs(v);
    Out::Run(u, r + u * c.sin_p / natural_length_m)
}

/// Closed-loop inputs (2.63)–(2.64) and (2.66) from chained form (2.59), with the b₁ stop (2.72).
fn closed_loop(p: &ClosedLoopParams, g: &Gains4, s: &LeaderSensors) -> Out {
    let Some((c, x, y)) = formation_car(p.bar_length_desired_m, s) else {
        return Out::Singular;
    };
    if x.abs() <= p.stop_bound_m {
        return Out::Stop;
    }
    formation_inputs(&c, &g.law(&c.z(x, y)), p.bar_length_natural_m)
}

/// Tracking inputs: De Luca–Oriolo–Samson's chained-form law on z − z_d(t), then (2.63)–(2.64) and (2.66).
fn tracking(p: &TrackingParams, g: &TrackingGains, path: &SinePath, s: &LeaderSensors, t_s: f32) -> Out {
    let Some((c, x, y)) = formation_car(p.bar_length_desired_m, s) else {
        return Out::Singular;
    };
    let d = path.at(t_s);
    formation_inputs(&c, &g.law(&(c.z(x, y) - d.z), d.u1, d.u2), p.bar_length_natural_m)
}

/// Scripted A1 manoeuvre: u = speed, r = Σ (2·angle/D)·sin²(π(t − t₀)/D) over active turns.
fn scripted(p: &ScriptedParams, t_s: f32) -> Out {
    let mut r = 0.0;
    for turn in p.active_turns() {
        let tau = t_s - turn.start_s;
        if tau >= 0.0 && tau < turn.duration_s {
            let (s, _) = sincos(PI * tau / turn.duration_s);
            r += 2.0 * turn.angle_rad / turn.duration_s * s * s;
        }
    }
    Out::Run(p.speed_mps, r)
}

impl Leader {
    /// A leader that waits for its configuration.
    pub const fn new() -> Self {
        Leader { active: None, tick: 0 }
    }

    /// The gains of the configured chained-form law, if any: (k, p₂, p₃, p₄) with p₄ = 0 for n = 3,
    /// or (k₁, k₂, k₃, k₄) for tracking.
    pub fn gains(&self) -> Option<[f32; 4]> {
        match self.active?.law {
            Law::OpenLoop { g, .. } => Some([g.k, g.p.x, g.p.y, 0.0]),
            Law::ClosedLoop { g, .. } => Some([g.k, g.p.x, g.p.y, g.p.z]),
            Law::Scripted { .. } => None,
            Law::Tracking { g, .. } => Some([g.k1, g.k.x, g.k.y, g.k.z]),
        }
    }
}

impl Controller for Leader {
    type Params = LeaderParams;
    const ROLE: crate::protocol::identity::Role = crate::protocol::identity::Role::Leader;
    const TASK: crate::protocol::identity::Task = crate::protocol::identity::Task::Mobile;
    const SCHEMA: u32 = crate::protocol::identity::schema::MOBILE_LEADER;
    type Sensors = LeaderSensors;
    type Command = Command;

    fn configure(&mut self, cfg: &Configure<LeaderParams>) -> Result<(), ConfigError> {
        config::control_rate(cfg.control_rate_hz)?;
        cfg.params.validate()?;
        let law = match cfg.params {
            LeaderParams::OpenLoop(p) => Law::OpenLoop { p, g: design3(p.k_per_s, p.eigenvalues_per_s)? },
            LeaderParams::ClosedLoop(p) => Law::ClosedLoop { p, g: design4(p.k_per_s, p.eigenvalues_per_s)? },
            LeaderParams::Scripted(p) => Law::Scripted { p },
            LeaderParams::Tracking(p) => {
                Law::Tracking { p, g: design_tracking(p.k1_per_s, p.eigenvalues_per_m)?, path: p.path() }
            }
        };
        self.active = Some(Active {
            law,
            position_range_m: cfg.params.position_range_m(),
            dt_s: 1.0 / cfg.control_rate_hz,
            shaping: cfg.params.shaping(),
            last: (0.0, 0.0),
        });
        self.tick = 0;
        Ok(())
    }

    fn step(&mut self, s: &LeaderSensors) -> Command {
        let Some(a) = &mut self.active else {
            return Command::zero(Mode::Unconfigured, flags::NOT_CONFIGURED);
        };
        let t = tick_time(self.tick, a.dt_s);
        self.tick = self.tick.saturating_add(1);
        // `|v| <= range` is false for NaN and ±∞ (the ranges are finite), so it checks finiteness too.
        let ok = s.theta_rad.abs() <= ANGLE_RANGE_RAD
            && s.phi_l_rad.abs() <= ANGLE_RANGE_RAD
            && s.x_m.abs() <= a.position_range_m
            && s.y_m.abs() <= a.position_range_m;
        if !ok {
            a.last = (0.0, 0.0);
            return Command::zero(Mode::Fault, flags::SENSOR_FAULT);
        }
        let out = match &a.law {
            Law::OpenLoop { p, g } => open_loop(p, g, s),
            Law::ClosedLoop { p, g } => closed_loop(p, g, s),
            Law::Scripted { p } => scripted(p, t),
            Law::Tracking { p, g, path } => tracking(p, g, path, s, t),
        };
        let cmd = match out {
            // Finite sensors and |cos| ≥ COS_MIN keep these finite, but a command is checked once more
            // before it leaves: a non-finite value would be a bug, and it must not reach a motor.
            Out::Run(u, r) if u.is_finite() && r.is_finite() => {
                let ((u, r), limited) = a.shaping.limit(a.dt_s, a.last, (u, r));
                let flags = if limited { flags::SATURATED } else { 0 };
                Command {
                    u_mps: u,
                    r_radps: r,
                    status: Status { mode: Mode::Running, flags, funnel_margin: 1.0, frame_errors: 0 },
                }
            }
            Out::Run(..) => Command::zero(Mode::Fault, flags::NON_FINITE),
            Out::Singular => Command::zero(Mode::Fault, flags::SINGULAR),
            Out::Stop => Command::zero(Mode::Stopped, 0),
        };
        a.last = (cmd.u_mps, cmd.r_radps);
        cmd
    }
}
