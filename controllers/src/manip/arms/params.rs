//! What one arm senses and commands, and the parameters its leader and follower are configured with.

use crate::manip::chain::{Joint, MAX_JOINTS};
pub use crate::manip::one_d::MassAdaptation;
use crate::manip::trajectory::{MAX_OBSTACLES, MAX_WAYPOINTS};
use crate::protocol::controller::Reply;
use crate::protocol::status::{Mode, Status};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// What one arm's own sensors report: its joints and its wrist.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmSensors<const R: usize, const N: usize> {
    /// Joint positions (m for prismatic, rad for revolute), from its encoders.
    pub q: SVector<f32, N>,
    /// Joint velocities.
    pub qd: SVector<f32, N>,
    /// The wrench the object exerts on its end effector, F_i of (3.5), in world axes (the robot
    /// rotates its wrist reading with its own kinematics): (f; m) in the task rows.
    pub wrench: SVector<f32, R>,
}

/// One arm's command: joint torques, with telemetry for the trace (its task force U_i and its own
/// desired object pose; neither ever reaches the other robot) and the status word.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmCommand<const R: usize, const N: usize> {
    /// τ_i (N or N·m per joint).
    pub torque: SVector<f32, N>,
    /// U_i of (3.10).
    pub task_force: SVector<f32, R>,
    /// p_dl, or the follower's estimate p_df.
    pub desired: SVector<f32, R>,
    /// The object mass this robot compensates with (kg): the leader's estimate M̂_o when it adapts
    /// (`ArmLeaderParams::mass_adaptation`), otherwise the configured `object.mass_kg`.
    pub object_mass_kg: f32,
    /// Mode, flags and funnel margin of this tick.
    pub status: Status,
}

impl<const R: usize, const N: usize> Reply for ArmCommand<R, N> {
    fn status(&self) -> &Status {
        &self.status
    }
    fn status_mut(&mut self) -> &mut Status {
        &mut self.status
    }
    fn idle(mode: Mode, f: u16) -> Self {
        ArmCommand {
            torque: SVector::zeros(),
            task_force: SVector::zeros(),
            desired: SVector::zeros(),
            object_mass_kg: 0.0,
            status: Status { mode, flags: f, funnel_margin: 1.0, frame_errors: 0 },
        }
    }
}

/// One DH row with its link's inertial data (principal inertia in the link frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmLink {
    /// Revolute or prismatic.
    pub joint: Joint,
    /// [a, α, d, θ] (m, rad).
    pub dh: [f32; 4],
    /// Link mass (kg).
    pub mass_kg: f32,
    /// Centre of mass in the link frame (m).
    pub com_m: [f32; 3],
    /// Principal moments about the centre of mass, link axes (kg·m²).
    pub inertia_kgm2: [f32; 3],
}

/// The robot's own model, known off-line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotModel {
    /// Frame 0 in the world: the top three rows of the homogeneous transform, row-major.
    pub base: [f32; 12],
    /// The DH table, base joints first; exactly N rows.
    pub links: heapless::Vec<ArmLink, MAX_JOINTS>,
    /// Gravity in world axes (m/s²).
    pub gravity_mps2: [f32; 3],
}

/// The object and both grasps (known off-line, Remark 3.3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectModel {
    /// M_o: the object's mass (kg).
    pub mass_kg: f32,
    /// Principal moments about the centre of mass, object axes (kg·m²).
    pub inertia_kgm2: [f32; 3],
    /// This robot's grasp point in the object frame, l_i of (3.2) (m).
    pub grasp_m: [f32; 3],
    /// This robot's end-effector orientation in the object frame, roll-pitch-yaw (rad).
    pub grasp_rpy_rad: [f32; 3],
    /// The other robot's grasp point in the object frame (m), for the grasp matrix (3.9); unused in
    /// a team (`ArmImpedance::team`), whose set points need no projection.
    pub other_grasp_m: [f32; 3],
}

/// The impedance law's gains and the load distribution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmImpedance<const R: usize> {
    /// D of (3.14) (1/s).
    pub damping_per_s: f32,
    /// K of (3.14) (1/s²).
    pub stiffness_per_s2: f32,
    /// c_i of (3.12)–(3.13).
    pub load_share: f32,
    /// This robot's internal-wrench set point in object axes; the other robot's is its negative.
    /// Projected through I − G^#G (3.9) before use, so only its internal part acts. In a team
    /// (`team`) it is used as given: the set points are internal by construction, Σ_j J_ojᵀ F_set,j = 0 (T.1).
    pub internal_wrench: SVector<f32, R>,
    /// M_t/M_o (≥ 1 recommended once the robots' task inertia exceeds twice the object's; 1 is the thesis).
    pub target_inertia_ratio: f32,
    /// `None`: the thesis's pair. `Some`: one of n robots holding the object (docs/n-followers.md §7).
    pub team: Option<ArmTeam>,
}

/// What a robot of an n-robot team knows off-line beyond its own grasp, the object and its share
/// (docs/n-followers.md §7): no message ever carries it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmTeam {
    /// n, the number of robots holding the object (2 ≤ n ≤ 16).
    pub robots: u8,
    /// c_l, the leader's load share: with n and r it sets κ = (n + r)/(1 + r c_l), (T.5).
    pub leader_load_share: f32,
}

/// The null-space objective τ_in = −k∇V − d q̇, V = ½ Σ k_j (q_j − q_rest,j)² (3.6).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Posture<const N: usize> {
    /// q_rest.
    pub rest: SVector<f32, N>,
    /// k_j per joint (N·m/rad or N/m; 0 leaves a joint free).
    pub stiffness: SVector<f32, N>,
    /// d (N·m·s/rad).
    pub damping: f32,
}

/// Sensor plausibility ranges: a reading outside is a fault, not clamped.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmRanges {
    /// Bound on every |q_j| (m for prismatic, rad for revolute joints).
    pub joint_position: f32,
    /// Bound on every |q̇_j| (m/s or rad/s).
    pub joint_velocity: f32,
    /// Bound on every wrench component (N or N·m).
    pub wrench: f32,
}

/// Everything both roles share.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmParams<const R: usize, const N: usize> {
    /// The robot's own model: base, DH table, gravity.
    pub robot: RobotModel,
    /// The object and both grasps.
    pub object: ObjectModel,
    /// The impedance law (3.10)–(3.14): gains and load share.
    pub impedance: ArmImpedance<R>,
    /// The null-space posture objective of (3.6).
    pub posture: Posture<N>,
    /// Sensor plausibility ranges.
    pub ranges: ArmRanges,
}

/// One rest-to-rest waypoint of the leader's path.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint<const R: usize> {
    /// Arrival time (s); the first waypoint's is the start.
    pub t_s: f32,
    /// The desired object pose p_dl there, in task coordinates (m, rad).
    pub pose: SVector<f32, R>,
}

/// A potential field that steers x and y past circular obstacles (the other coordinates follow the waypoints).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldParams {
    /// The goal (x, y) (m).
    pub goal_m: [f32; 2],
    /// (x, y, radius) per obstacle (m).
    pub obstacles: heapless::Vec<[f32; 3], MAX_OBSTACLES>,
    /// k_a: the goal's attraction gain (1/s).
    pub k_attract: f32,
    /// k_r: the obstacles' repulsion gain (m⁴/s).
    pub k_repulse: f32,
    /// ρ₀: an obstacle's reach beyond its surface (m).
    pub influence_m: f32,
    /// Speed cap of the desired point (m/s).
    pub max_speed_mps: f32,
    /// Acceleration cap of the desired point (m/s²).
    pub max_accel_mps2: f32,
}

/// The leader's on-board path: minimum-jerk waypoints, optionally with x, y from a potential field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmPath<const R: usize> {
    /// At least two waypoints, times increasing.
    pub waypoints: heapless::Vec<Waypoint<R>, MAX_WAYPOINTS>,
    /// `Some`: x and y come from this field, started at the first waypoint; `None`: waypoints only.
    pub field: Option<FieldParams>,
}

/// Leader parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmLeaderParams<const R: usize, const N: usize> {
    /// The model and the law, as the follower has them.
    pub arm: ArmParams<R, N>,
    /// The on-board path p_dl.
    pub path: ArmPath<R>,
    /// `Some`: the leader adapts the object mass M̂_o (from `arm.object.mass_kg`) by the projected
    /// gradient law (A.3) on its translational impedance error, and compensates the team's share
    /// (A.4) (`docs/adaptive-mass.md` §5). The rotational inertia stays the configured one.
    pub mass_adaptation: Option<MassAdaptation>,
}

/// The follower's estimator of the leader's desired pose, per coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ArmEstimator<const R: usize> {
    /// Prescribed performance (3.18) with the exact derivative of (3.19); one decay rate for all.
    Ppc {
        /// ρ_j(0) per coordinate (m, rad).
        rho0: SVector<f32, R>,
        /// ρ_j,∞ per coordinate (m, rad).
        rho_inf: SVector<f32, R>,
        /// Decay rate of every ρ_j (1/s).
        decay_per_s: f32,
        /// k_j of (3.18) per coordinate (m/s, rad/s).
        gain: SVector<f32, R>,
    },
    /// The **baseline** linear estimator p̈_df = K_v ė + K_p e (not the thesis's method).
    Baseline {
        /// K_p (1/s²).
        kp_per_s2: f32,
        /// K_v (1/s).
        kv_per_s: f32,
    },
}

/// Follower parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmFollowerParams<const R: usize, const N: usize> {
    /// The model and the law, as the leader has them.
    pub arm: ArmParams<R, N>,
    /// How it estimates the leader's desired pose.
    pub estimator: ArmEstimator<R>,
}
