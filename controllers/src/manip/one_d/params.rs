//! What one manipulator senses and commands, and the parameters its leader and follower are configured with.

use crate::config::{self, ConfigError, Reason};
use crate::math::sincos;
use crate::protocol::status::Mode;
use core::f32::consts::TAU;
use serde::{Deserialize, Serialize};

/// What one manipulator's own sensors report.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ManipSensors {
    /// Its end effector's position along the task axis (m), from its own joint encoders.
    pub position_m: f32,
    /// Its end effector's velocity (m/s).
    pub velocity_mps: f32,
    /// The wrist force the object exerts on it (N), F_i in (3.5).
    pub force_n: f32,
}

/// One manipulator's command: the task-space force U_i of (3.10), its own desired position (telemetry
/// for the trace; it never reaches the other robot), and the status word.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ManipCommand {
    /// U_i (N).
    pub force_n: f32,
    /// p_di: the leader's desired position, or the follower's estimate p_df (m).
    pub desired_m: f32,
    /// The object mass this robot compensates with (kg): its configured `object_mass_kg`, or, at a
    /// leader with [`MassAdaptation`], the current estimate M̂_o of (A.3) in `docs/adaptive-mass.md`.
    pub object_mass_kg: f32,
    /// Mode, flags and funnel margin of this tick.
    pub status: crate::protocol::status::Status,
}

/// The interval of M_t/M_o a coordinate image accepts (`target_inertia_kg` must lie in
/// [0.1·M_o, 1000·M_o]), the interval of the planar and spatial images' `target_inertia_ratio`.
pub const TARGET_INERTIA_RATIO: (f32, f32) = (0.1, 1000.0);

/// The largest estimator gain a coordinate follower accepts, in its unit: `gain_mps` (k of (3.18),
/// m/s), `kp_per_s2` and `kv_per_s` of the baseline (and a planar or spatial follower: its
/// `estimator.gain`, `estimator.kp_per_s2`, `estimator.kv_per_s`); above it the refusal is `OUT_OF_RANGE` (0, 10⁶]
/// naming the key. B1 uses k = 0.5 m/s.
///
/// A gain of 10³⁰ (accepted before) overflowed p̈_df, whose slope 2k/(1 − ξ²) reaches k·2²⁰ at the
/// transform's clip, on the first tick, and the estimate never came back. 10⁶ is orders of
/// magnitude above any gain that tracks (ṗ_df ≤ 14.556·k m/s); what still overflows at accepted
/// values (extreme masses with extreme readings) is caught by the reply's own check: a `Fault` with
/// `NON_FINITE`, zero command, margin 1, and the estimate kept as it was.
pub const ESTIMATOR_GAIN_MAX: f32 = 1.0e6;

/// The impedance law's parameters, set off-line (Remark 3.3). Keys of `[leader]`/`[follower]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields)]
pub struct ImpedanceParams {
    /// M_i: this robot's task-space inertia (kg).
    pub robot_mass_kg: f32,
    /// M_o (kg).
    pub object_mass_kg: f32,
    /// Gravity along the task axis (m/s², 0 for horizontal motion).
    pub gravity_mps2: f32,
    /// c_i of (3.12)–(3.13), in (0, 1).
    pub load_share: f32,
    /// F_int,i: this robot's internal-force set point (N); the two must sum to zero.
    pub internal_force_n: f32,
    /// D of (3.14) (1/s).
    pub damping_per_s: f32,
    /// K of (3.14) (1/s²).
    pub stiffness_per_s2: f32,
    /// M_t: the inertia of the impedance relation (kg); M_o reproduces the thesis. See the module doc.
    pub target_inertia_kg: f32,
    /// l_i: the grasp offset, p_o = p_i − l_i (3.2) (m).
    pub grasp_offset_m: f32,
    /// Force-sensor full scale (N).
    pub force_range_n: f32,
    /// Position range (m).
    pub position_range_m: f32,
    /// Velocity range (m/s).
    pub velocity_range_mps: f32,
}

impl ImpedanceParams {
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        config::positive("robot_mass_kg", self.robot_mass_kg)?;
        config::positive("object_mass_kg", self.object_mass_kg)?;
        config::finite("gravity_mps2", self.gravity_mps2)?;
        config::positive("load_share", self.load_share)?;
        if self.load_share >= 1.0 {
            return Err(ConfigError { param: "load_share", reason: Reason::OutOfRange { lo: 0.0, hi: 1.0 } });
        }
        config::finite("internal_force_n", self.internal_force_n)?;
        config::positive("damping_per_s", self.damping_per_s)?;
        config::positive("stiffness_per_s2", self.stiffness_per_s2)?;
        config::positive("target_inertia_kg", self.target_inertia_kg)?;
        // M_t/M_o in [0.1, 1000], the interval B2/B3 give `impedance.target_inertia_ratio`: r = M_o/M_t
        // then lies in [10⁻³, 10], so κ (N.5) and (3.11)'s M_t⁻¹ stay finite (M_t = 10⁻⁴⁵ made r = ∞
        // and κ = ∞/∞ = NaN).
        let (lo, hi) = (TARGET_INERTIA_RATIO.0 * self.object_mass_kg, TARGET_INERTIA_RATIO.1 * self.object_mass_kg);
        config::in_range("target_inertia_kg", self.target_inertia_kg, lo, hi)?;
        config::finite("grasp_offset_m", self.grasp_offset_m)?;
        config::positive("force_range_n", self.force_range_n)?;
        config::positive("position_range_m", self.position_range_m)?;
        config::positive("velocity_range_mps", self.velocity_range_mps)
    }

    /// r = M_o/M_t.
    pub(super) fn ratio(&self) -> f32 {
        self.object_mass_kg / self.target_inertia_kg
    }
}

/// The leader's desired trajectory, generated on board: p_dl = p₀ + v t + A sin(2π f t).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields)]
pub struct SinusoidParams {
    /// p₀ (m).
    pub offset_m: f32,
    /// v (m/s).
    pub velocity_mps: f32,
    /// A (m).
    pub amplitude_m: f32,
    /// f (Hz), in [0, 100].
    pub frequency_hz: f32,
}

impl SinusoidParams {
    /// (p, ṗ, p̈) at `t_s`.
    pub fn at(&self, t_s: f32) -> (f32, f32, f32) {
        let w = TAU * self.frequency_hz;
        let (s, c) = sincos(w * t_s);
        let a = self.amplitude_m;
        (self.offset_m + self.velocity_mps * t_s + a * s, self.velocity_mps + a * w * c, -a * w * w * s)
    }
}

/// How the follower discretises (3.18)–(3.19) over one control period: what ė uses, and how p_df
/// advances. The report's study 5 ("the estimator's discretisation") compares every form against
/// the continuous law and chose the default from it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(rename_all = "kebab-case")]
pub enum Integration {
    /// p_df ← p_df + Δt ṗ_df, a plain f32 sum; ė = κ(ṗ_o − ṗ_df) with this sample's ṗ_df (B1 as
    /// first shipped).
    Euler,
    /// p_df ← p_df + Δt ṗ_df + ½Δt² p̈_df, consistent with the p̈_df fed forward in (3.14): the Euler
    /// step leaves a per-period mismatch whose effect on the tracking error grows like κ(κ − 1)
    /// (`docs/n-followers.md` §5). The sum is compensated (the f32 rounding of each increment is
    /// carried to the next), since κ² amplifies that rounding too (§5); a team of N ≥ 3 must use it.
    /// The default: the report's study 5 measured it closest to the continuous law of every form,
    /// on B1 and on nine unseen settings (0.74 mm worst against Euler's 46 mm).
    #[default]
    Taylor2,
    /// [`Euler`](Self::Euler) with ė from the *previous* sample's ṗ_df (the other reading of (3.19)).
    EulerPrevious,
    /// [`Euler`](Self::Euler) with a compensated sum.
    EulerCompensated,
    /// The exact zero-order-hold step of the estimator linearised at this sample, compensated: with
    /// ṗ_o held, ṗ_df relaxes towards w = ṗ_o − ξρ̇/κ at the rate h = 2κk/(ρ(1 − ξ²)), so
    /// p_df ← p_df + Δt w − (w − ṗ_df)(1 − e^{−hΔt})/h. It is Taylor2 summed to every order of hΔt,
    /// at one `expm1f` a tick.
    Exponential,
}

impl Integration {
    /// Whether the p_df sum carries its rounding (compensated summation).
    pub const fn compensated(self) -> bool {
        matches!(self, Integration::Taylor2 | Integration::EulerCompensated | Integration::Exponential)
    }
}

/// The follower's estimator of the leader's desired trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Estimator {
    /// Prescribed performance (3.18) with the exact derivative of (3.19).
    Ppc {
        /// ρ(0) (m).
        rho0_m: f32,
        /// ρ_∞ (m).
        rho_inf_m: f32,
        /// Decay rate of ρ (1/s).
        decay_per_s: f32,
        /// k of (3.18) (m/s).
        gain_mps: f32,
        /// How p_df is advanced over one period.
        integration: Integration,
    },
    /// The **baseline**: a linear estimator p̈_df = K_v ė + K_p e (not the thesis's method); it converges
    /// only when the leader's desired acceleration is zero.
    Baseline {
        /// K_p (1/s²).
        kp_per_s2: f32,
        /// K_v (1/s).
        kv_per_s: f32,
    },
}

/// The leader's adaptive object mass (`docs/adaptive-mass.md`): a projected gradient law on M̂_o.
///
/// M̂_o starts at `impedance.object_mass_kg`. The followers keep their own off-line mass M̂_F
/// (`followers_mass_kg`, the same on every follower): their impedance error carries no steady
/// information about the mass (docs §2), so the leader compensates the team's share
/// c_l M̂_l = M̂_o − (1 − c_l) M̂_F (A.4), and M̂_o converges to the object's mass.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[serde(deny_unknown_fields)]
pub struct MassAdaptation {
    /// γ of (A.3) (kg·s³/m²).
    pub gain: f32,
    /// Lower end of the projection interval (kg), > 0.
    pub min_kg: f32,
    /// Upper end of the projection interval (kg).
    pub max_kg: f32,
    /// M̂_F: the object mass every follower compensates with (kg), set off-line.
    pub followers_mass_kg: f32,
}

impl MassAdaptation {
    pub(crate) fn validate(&self, initial_kg: f32) -> Result<(), ConfigError> {
        config::positive("gain", self.gain)?;
        config::positive("min_kg", self.min_kg)?;
        config::positive("max_kg", self.max_kg)?;
        if self.max_kg <= self.min_kg {
            return Err(ConfigError { param: "max_kg", reason: Reason::Above("min_kg") });
        }
        config::in_range("object_mass_kg", initial_kg, self.min_kg, self.max_kg)?;
        config::positive("followers_mass_kg", self.followers_mass_kg)
    }
}

/// Leader parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ManipLeaderParams {
    /// The impedance law (3.10)–(3.14) and the sensor ranges.
    pub impedance: ImpedanceParams,
    /// The on-board desired trajectory p_dl.
    pub trajectory: SinusoidParams,
    /// `None`: M̂_o is the configured `object_mass_kg` throughout (B1).
    pub mass_adaptation: Option<MassAdaptation>,
}

/// What a follower knows of its team, set off-line (Remark 3.3): how many robots hold the object and
/// the leader's load share. The error factor κ (N.5) needs nothing else.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TeamParams {
    /// N: the leader and every follower, 2 ≤ N ≤ [`MAX_TEAM`].
    pub robots: u8,
    /// c_l, in (0, 1); with N = 2 it is 1 − c_f.
    pub leader_load_share: f32,
}

/// The largest team a follower accepts.
pub const MAX_TEAM: u8 = 64;

/// Follower parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ManipFollowerParams {
    /// The impedance law (3.10)–(3.14) and the sensor ranges.
    pub impedance: ImpedanceParams,
    /// How it estimates p_dl: (3.18)–(3.19) or the baseline.
    pub estimator: Estimator,
    /// Team size and the leader's load share, for κ (N.5).
    pub team: TeamParams,
}

impl crate::protocol::controller::Reply for ManipCommand {
    fn status(&self) -> &crate::protocol::status::Status {
        &self.status
    }
    fn status_mut(&mut self) -> &mut crate::protocol::status::Status {
        &mut self.status
    }
    fn idle(mode: Mode, f: u16) -> Self {
        let c = crate::protocol::status::Command::zero(mode, f);
        ManipCommand { force_n: 0.0, desired_m: 0.0, object_mass_kg: 0.0, status: c.status }
    }
}
