//! Scenario B in R task coordinates (planar R = 3: x, y, φ; spatial R = 6: x, y, z and a rotation
//! vector): each robot is a holonomic base with an arm, from its own Denavit–Hartenberg table, and
//! rigidly holds one object. It senses its joints and its wrist wrench, nothing else; it computes
//! the object's pose and velocity from its own kinematics and its known grasp (3.1)–(3.3).
//!
//! The law, per robot, in the object's coordinates:
//! - p̈_cmd from the impedance relation (3.14);
//! - F_d from the load share c_i and the internal-force set point projected through the grasp
//!   matrix (3.9), (3.12);
//! - V from (3.11), with the designed target inertia M_t = ratio · M_o in place of M_o (the
//!   sampled-data mitigation of [`crate::manip::one_d`]; ratio = 1 is the thesis's law);
//! - U from (3.10), in the end effector's task space (Λ, μ, G from M(q), C(q, q̇)q̇, G(q));
//! - τ = Jᵀ U + (I − Jᵀ J̄ᵀ)(τ_in + h) (3.6), with τ_in = −k∇V − d q̇ a posture potential that keeps
//!   the arm joints near a rest posture away from their limits and from the stretched (singular)
//!   arm, plus null-space damping.
//!
//! The follower runs the estimator (3.18) with the exact derivative of (3.19) per coordinate, or the
//! labelled linear baseline. With r = 1/ratio, e_j = κ(p_o,j − p_df,j), κ = (2 + r)/(1 + r c_l).
//!
//! n robots (B6, `ArmImpedance::team`): one leader and n − 1 followers, no messages. Each still knows
//! only its own grasp, the object model and its own share, plus, off-line, n and c_l (the followers'
//! κ = (n + r)/(1 + r c_l)) and its own internal-wrench set point, chosen so that the set points are
//! internal (Σ_j J_ojᵀ F_set,j = 0): docs/n-followers.md §7.
//!
//! Orientation coordinates: planar tasks use the yaw φ (exact). Spatial tasks use the rotation
//! vector of the object's orientation and treat it as Euclidean, with ω as its rate; this is exact
//! for rotations about one fixed axis and good to second order for the small rotations B3 asks for.

mod follower;
mod law;
mod leader;
mod params;
mod task;

pub use follower::TransportFollower;
pub use leader::TransportLeader;
pub use params::*;
use task::rpy;
pub use task::*;

use crate::config::{self, ConfigError, Reason};
use crate::manip::chain::{Chain, Dynamics, Joint, Ldlt, Link, MAX_JOINTS};
use nalgebra::{Matrix3, Matrix4, SVector, Vector3};

/// The planar B2 robot: a holonomic base (3 joints) with a 3-link arm.
pub type PlanarLeader = TransportLeader<3, 6>;
/// The planar B2 follower, on the same robot.
pub type PlanarFollower = TransportFollower<3, 6>;
/// The spatial B3 robot: a holonomic base with a 6-joint arm.
pub type SpatialLeader = TransportLeader<6, 9>;
/// The spatial B3 follower, on the same robot.
pub type SpatialFollower = TransportFollower<6, 9>;

/// The model and parameters shared by both roles, set at `configure`.
#[derive(Clone, Debug)]
struct Arm<const R: usize, const N: usize> {
    p: ArmParams<R, N>,
    chain: Chain<f32, N>,
    grasp_rot_t: Matrix3<f32>,
    dt: f32,
    kappa: f32,
}

/// The chain's model terms at the last reading and M's LDLᵀ factorisation, updated in place every
/// step (nothing zero-filled or copied per step). Kept beside the configuration, not in it, and
/// made once at `configure`, so that neither configuring nor moving the controller copies it.
#[derive(Clone, Debug)]
struct Work<const N: usize> {
    dy: Dynamics<f32, N>,
    mass: Ldlt<f32, N>,
}

impl<const N: usize> Work<N> {
    fn new() -> Self {
        Work { dy: Dynamics::zeroed(), mass: Ldlt::zeroed() }
    }
}

/// κ of an n-robot team in R task coordinates, (n + r)/(1 + r c_l): docs/n-followers.md (T.5).
pub fn team_kappa(robots: u8, leader_load_share: f32, r: f32) -> f32 {
    (f32::from(robots) + r) / (1.0 + r * leader_load_share)
}

fn invalid(param: &'static str, lo: f32, hi: f32) -> ConfigError {
    ConfigError { param, reason: Reason::OutOfRange { lo, hi } }
}

impl<const R: usize, const N: usize> Arm<R, N> {
    const SHAPE: () = assert!((R == 3 || R == 6) && N >= R && N <= MAX_JOINTS, "R is 3 or 6, R ≤ N ≤ 9");

    fn new(rate: f32, p: &ArmParams<R, N>) -> Result<Self, ConfigError> {
        let () = Self::SHAPE;
        config::control_rate(rate)?;
        let m = &p.robot;
        if m.links.len() != N {
            return Err(invalid("robot.links", N as f32, N as f32));
        }
        for v in m.base {
            config::finite("robot.base", v)?;
        }
        for v in m.gravity_mps2 {
            config::finite("robot.gravity_mps2", v)?;
        }
        let mut links = [Link::from_dh(Joint::Revolute, [0.0; 4], 0.0, Vector3::zeros(), Matrix3::zeros()); N];
        for (dst, l) in links.iter_mut().zip(m.links.iter()) {
            for v in l.dh.iter().chain(l.com_m.iter()) {
                config::finite("robot.links.dh", *v)?;
            }
            config::positive("robot.links.mass_kg", l.mass_kg)?;
            for v in l.inertia_kgm2 {
                config::positive("robot.links.inertia_kgm2", v)?;
            }
            let i = Matrix3::from_diagonal(&Vector3::from(l.inertia_kgm2));
            *dst = Link::from_dh(l.joint, l.dh, l.mass_kg, Vector3::from(l.com_m), i);
        }
        let b = &m.base;
        let base =
            Matrix4::new(b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8], b[9], b[10], b[11], 0.0, 0.0, 0.0, 1.0);
        let o = &p.object;
        config::positive("object.mass_kg", o.mass_kg)?;
        for v in o.inertia_kgm2 {
            config::positive("object.inertia_kgm2", v)?;
        }
        for v in o.grasp_m.iter().chain(o.grasp_rpy_rad.iter()).chain(o.other_grasp_m.iter()) {
            config::finite("object.grasp_m", *v)?;
        }
        let imp = &p.impedance;
        config::positive("impedance.damping_per_s", imp.damping_per_s)?;
        config::positive("impedance.stiffness_per_s2", imp.stiffness_per_s2)?;
        config::positive("impedance.load_share", imp.load_share)?;
        if imp.load_share >= 1.0 {
            return Err(invalid("impedance.load_share", 0.0, 1.0));
        }
        for v in imp.internal_wrench.iter() {
            config::finite("impedance.internal_wrench", *v)?;
        }
        config::in_range("impedance.target_inertia_ratio", imp.target_inertia_ratio, 0.1, 1000.0)?;
        for (r, k) in p.posture.rest.iter().zip(p.posture.stiffness.iter()) {
            config::finite("posture.rest", *r)?;
            config::finite("posture.stiffness", *k)?;
            if *k < 0.0 {
                return Err(ConfigError { param: "posture.stiffness", reason: Reason::AtLeast("0") });
            }
        }
        config::positive("posture.damping", p.posture.damping)?;
        config::positive("ranges.joint_position", p.ranges.joint_position)?;
        config::positive("ranges.joint_velocity", p.ranges.joint_velocity)?;
        config::positive("ranges.wrench", p.ranges.wrench)?;
        let r = 1.0 / imp.target_inertia_ratio;
        let kappa = match imp.team {
            // κ = (2 + r)/(1 + r c_l), the pair's w_l⁻¹ (docs/n-followers.md (N.5), N = 2), c_l = 1 − c_f.
            None => (2.0 + r) / (1.0 + r * (1.0 - imp.load_share)),
            Some(t) => {
                config::in_range("impedance.team.robots", f32::from(t.robots), 2.0, 16.0)?;
                config::positive("impedance.team.leader_load_share", t.leader_load_share)?;
                if t.leader_load_share >= 1.0 {
                    return Err(invalid("impedance.team.leader_load_share", 0.0, 1.0));
                }
                team_kappa(t.robots, t.leader_load_share, r)
            }
        };
        Ok(Arm {
            p: p.clone(),
            chain: Chain { base, links, gravity: Vector3::from(m.gravity_mps2) },
            grasp_rot_t: rpy(o.grasp_rpy_rad).transpose(),
            dt: 1.0 / rate,
            kappa,
        })
    }

    fn sensors_ok(&self, s: &ArmSensors<R, N>) -> bool {
        let rg = &self.p.ranges;
        // |v| ≤ range is false for NaN and ±∞.
        s.q.iter().all(|v| v.abs() <= rg.joint_position)
            && s.qd.iter().all(|v| v.abs() <= rg.joint_velocity)
            && s.wrench.iter().all(|v| v.abs() <= rg.wrench)
    }

    /// Object pose and velocity from this robot's kinematics: R_o = R_e R_gᵀ, p_o = p_e − R_o l_i (3.2),
    /// v_o = v_e − ω × R_o l_i (3.3).
    fn view(&self, dy: &Dynamics<f32, N>, qd: &SVector<f32, N>) -> ObjectView<R> {
        let re = &dy.kin.frames[N - 1].rot;
        let rotation = re * self.grasp_rot_t;
        let lever = rotation * Vector3::from(self.p.object.grasp_m);
        let p = dy.kin.frames[N - 1].pos - lever;
        let twist_ee = dy.jacobian * qd;
        let omega = Vector3::new(twist_ee[3], twist_ee[4], twist_ee[5]);
        let v = Vector3::new(twist_ee[0], twist_ee[1], twist_ee[2]) - omega.cross(&lever);
        let orient = if R == 3 {
            Vector3::new(0.0, 0.0, libm::atan2f(rotation[(1, 0)], rotation[(0, 0)]))
        } else {
            rotation_vector(&rotation)
        };
        ObjectView { pose: select(&stack(&p, &orient)), twist: select(&stack(&v, &omega)), rotation, omega }
    }
    /// The chain's model terms (frames, J, M, h, J̇q̇: one pass, nothing twice) and the object view
    /// for one reading (3.1)–(3.5).
    /// Also factorises M into `work`; the flag says whether M was positive definite.
    fn kinematics(&self, s: &ArmSensors<R, N>, work: &mut Work<N>) -> (ObjectView<R>, bool) {
        self.chain.update_dynamics(&s.q, &s.qd, &mut work.dy);
        let factored = work.mass.factor(&work.dy.mass);
        (self.view(&work.dy, &s.qd), factored)
    }
}
