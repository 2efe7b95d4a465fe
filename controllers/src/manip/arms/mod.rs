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

mod params;
mod task;

pub use params::*;
use task::rpy;
pub use task::*;

use crate::config::{self, ConfigError, Reason};
use crate::manip::chain::{Chain, Dynamics, Joint, Ldlt, Link, MAX_JOINTS};
use crate::manip::one_d::{ppc_estimate, ESTIMATOR_GAIN_MAX};
use crate::manip::trajectory::{Desired, Obstacle, PotentialField, Waypoints, MAX_OBSTACLES, MAX_WAYPOINTS};
use crate::ppc::Performance;
use crate::protocol::controller::{tick_time, Configure, Controller, Reply};
use crate::protocol::status::{flags, Mode, Status};
use nalgebra::{Matrix3, Matrix4, SMatrix, SVector, Vector2, Vector3};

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

    /// The impedance law (3.10)–(3.14) and the torques (3.6) for the desired object trajectory `d`.
    /// Returns (τ, U), or `None` at a singular configuration.
    /// `load_kg`: the adaptive leader's c_l M̂_l of (A.4), in place of c_i M_o in the translational
    /// rows of (3.12); with it the result also keeps what the next tick's impedance error needs.
    fn law(
        &self,
        s: &ArmSensors<R, N>,
        work: &Work<N>,
        factored: bool,
        o: &ObjectView<R>,
        d: &Desired<R>,
        load_kg: Option<f32>,
    ) -> Option<LawOut<R, N>> {
        let dy = &work.dy;
        let (imp, obj) = (&self.p.impedance, &self.p.object);
        // p̈_cmd = p̈_d − D(ṗ_o − ṗ_d) − K(p_o − p_d), thesis (3.14).
        let a_cmd = d.a - (o.twist - d.v) * imp.damping_per_s - (o.pose - d.p) * imp.stiffness_per_s2;
        // The object's model in task rows: M_o, C_o ṗ_o, G_o (3.8).
        let i_world = o.rotation * Matrix3::from_diagonal(&Vector3::from(obj.inertia_kgm2)) * o.rotation.transpose();
        let m_o = block_diagonal_rows::<f32, R>(&(Matrix3::identity() * obj.mass_kg), &i_world);
        let gravity = Vector3::from(self.p.robot.gravity_mps2);
        let bias_o = select::<f32, R>(&stack(&(-gravity * obj.mass_kg), &o.omega.cross(&(i_world * o.omega))));
        // J_oi of (3.3) for this grasp and the other; J_oi⁻¹ is J_oi with the lever reversed.
        let lever = o.rotation * Vector3::from(obj.grasp_m);
        let other = o.rotation * Vector3::from(obj.other_grasp_m);
        let j_oi = object_jacobian_rows::<f32, R>(&lever);
        let j_oi_inv = object_jacobian_rows::<f32, R>(&(-lever));
        let j_oj = object_jacobian_rows::<f32, R>(&other);
        // Internal wrench: own part of (I − G^#G)[F_set; −F_set], G = [J_oiᵀ J_ojᵀ] (3.9):
        // F_int = F_set − J_oi (GGᵀ)⁻¹ (J_oiᵀ F_set − J_ojᵀ F_set), GGᵀ = J_oiᵀJ_oi + J_ojᵀJ_oj.
        let rot_r = block_diagonal_rows::<f32, R>(&o.rotation, &o.rotation);
        let f_set = rot_r * imp.internal_wrench;
        // GGᵀ is symmetric positive definite (each J_o is invertible): solved by LDLᵀ, not inverted.
        let ggt = Ldlt::new(&(j_oi.transpose() * j_oi + j_oj.transpose() * j_oj))?;
        let f_int = f_set - j_oi * ggt.solve(&(j_oi.transpose() * f_set - j_oj.transpose() * f_set));
        // A team's set points are internal by construction (docs/n-followers.md (T.1)): used as given.
        let f_int = if imp.team.is_some() { f_set } else { f_int };
        // F_d = F_int − J_oi⁻ᵀ c_i (C_o ṗ_o + G_o + M_o p̈_cmd), thesis (3.12).
        let mut load = (bias_o + m_o * a_cmd) * imp.load_share;
        let phi = load_kg.map(|m| {
            // The translational rows with (M̂_o − (1 − c_l) M̂_F)(p̈_cmd − g) (A.4).
            let phi = regressor(&a_cmd, &gravity);
            for k in 0..translational_rows::<R>() {
                load[k] = m * phi[k];
            }
            phi
        });
        let f_d = f_int - j_oi_inv.transpose() * load;
        // V = p̈_cmd + M_t⁻¹ J_oiᵀ (F − F_d), thesis (3.11), with M_t = ratio·M_o.
        // M_o is symmetric positive definite: solved by LDLᵀ, not inverted.
        let v = a_cmd + Ldlt::new(&m_o)?.solve(&(j_oi.transpose() * (s.wrench - f_d))) / imp.target_inertia_ratio;
        // The end effector's acceleration for object acceleration V: J_oi V + J̇_oi ṗ_o (3.4).
        let lever_dot_dot = o.omega.cross(&o.omega.cross(&lever));
        let a_ee = j_oi * v + select::<f32, R>(&stack(&lever_dot_dot, &Vector3::zeros()));
        // The robot in task space (3.5): Λ, J̄, h = C q̇ + G and the bias J̇ q̇.
        let jac = select_rows::<f32, R, N>(&dy.jacobian);
        // M⁻¹Jᵀ by an LDLᵀ solve (M is symmetric positive definite), without forming M⁻¹, and
        // Λ = (J M⁻¹ Jᵀ)⁻¹ through the LDLᵀ factors of J M⁻¹ Jᵀ (also symmetric positive definite).
        if !factored {
            return None;
        }
        let m_inv_jt = work.mass.solve(&jac.transpose());
        let lambda_inv = jac * m_inv_jt;
        let lambda = Ldlt::new(&lambda_inv)?.inverse();
        let jbar = m_inv_jt * lambda;
        let h = dy.h;
        let jd_qd = select::<f32, R>(&dy.bias);
        // U = −F + Λ(a_ee − J̇q̇) + J̄ᵀh: (3.10) in the end effector's coordinates.
        let u = -s.wrench + lambda * (a_ee - jd_qd) + jbar.transpose() * h;
        // τ_in = −k∇V − d q̇ (3.6), and τ = JᵀU + (I − JᵀJ̄ᵀ)(τ_in + h).
        let post = &self.p.posture;
        let tau_in = -(s.q - post.rest).component_mul(&post.stiffness) - s.qd * post.damping;
        // (I − JᵀJ̄ᵀ)w = w − Jᵀ(J̄ᵀw), without forming the N × N projector.
        let w = tau_in + h;
        let tau = jac.transpose() * (u - jbar.transpose() * w) + w;
        let applied = phi.map(|phi| Applied { dv: v - a_cmd, phi, wrench: s.wrench, gain: j_oi_inv * lambda_inv });
        Some(LawOut { tau, u, applied })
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

/// What the law computed for one tick: the torques and U, and, for the adaptive leader, what it
/// keeps for the next tick's impedance error (A.2).
#[derive(Clone, Copy, Debug)]
struct LawOut<const R: usize, const N: usize> {
    tau: SVector<f32, N>,
    u: SVector<f32, R>,
    applied: Option<Applied<R>>,
}

/// The translational task rows: x, y of a planar task, x, y, z of a spatial one.
const fn translational_rows<const R: usize>() -> usize {
    if R == 3 {
        2
    } else {
        3
    }
}

/// The mass's regressor in (3.12), φ = p̈_cmd − g in the translational rows (0 in the rotational
/// ones): the object's translational load is M_o φ, (A.4).
fn regressor<const R: usize>(a_cmd: &SVector<f32, R>, gravity: &Vector3<f32>) -> SVector<f32, R> {
    let g = select::<f32, R>(&stack(gravity, &Vector3::zeros()));
    SVector::from_fn(|k, _| if k < translational_rows::<R>() { a_cmd[k] - g[k] } else { 0.0 })
}

/// What the adaptive leader applied over the last period, for the impedance error (A.2).
#[derive(Clone, Copy, Debug)]
struct Applied<const R: usize> {
    /// V − p̈_cmd: the impedance error the command asked for.
    dv: SVector<f32, R>,
    /// φ of the last tick ([`regressor`]).
    phi: SVector<f32, R>,
    /// The wrist wrench the command was computed with.
    wrench: SVector<f32, R>,
    /// J_oi⁻¹ Λ⁻¹ (Λ⁻¹ = J M⁻¹ Jᵀ): the object acceleration per unit change of the wrist wrench.
    gain: SMatrix<f32, R, R>,
}

/// z = p̈_o − p̈_cmd over the last period (A.2) in R coordinates: under U_{k−1} the end effector
/// accelerated by Λ⁻¹(U_{k−1} + F_k − J̄ᵀh) + J̇q̇ (3.5), that is by the acceleration U asked for plus
/// Λ⁻¹(F_k − F_{k−1}); mapped to the object by J_oi⁻¹, z = (V − p̈_cmd) + J_oi⁻¹Λ⁻¹(F_k − F_{k−1}).
fn impedance_error<const R: usize>(a: &Applied<R>, wrench: &SVector<f32, R>) -> SVector<f32, R> {
    a.dv + a.gain * (wrench - a.wrench)
}

fn finish<const R: usize, const N: usize>(
    out: Option<&LawOut<R, N>>,
    desired: &SVector<f32, R>,
    mass: f32,
    fl: u16,
    margin: f32,
) -> ArmCommand<R, N> {
    match out {
        Some(o)
            if o.tau.iter().all(|v| v.is_finite())
                && o.u.iter().all(|v| v.is_finite())
                && desired.iter().all(|v| v.is_finite())
                && mass.is_finite()
                && margin.is_finite() =>
        {
            ArmCommand {
                torque: o.tau,
                task_force: o.u,
                desired: *desired,
                object_mass_kg: mass,
                status: Status { mode: Mode::Running, flags: fl, funnel_margin: margin, frame_errors: 0 },
            }
        }
        Some(_) => ArmCommand::idle(Mode::Fault, fl | flags::NON_FINITE),
        None => ArmCommand::idle(Mode::Fault, fl | flags::SINGULAR),
    }
}

fn not_configured<const R: usize, const N: usize>() -> ArmCommand<R, N> {
    ArmCommand::idle(Mode::Unconfigured, flags::NOT_CONFIGURED)
}

/// The leader's path at run time.
#[derive(Clone, Debug)]
struct PathState<const R: usize> {
    waypoints: Waypoints<R>,
    field: Option<PotentialField>,
}

impl<const R: usize> PathState<R> {
    fn new(p: &ArmPath<R>) -> Result<Self, ConfigError> {
        let mut pts: heapless::Vec<(SVector<f32, R>, f32), MAX_WAYPOINTS> = heapless::Vec::new();
        for w in &p.waypoints {
            // Cannot overflow: both hold MAX_WAYPOINTS.
            pts.push((w.pose, w.t_s)).map_err(|_| invalid("path.waypoints", 2.0, MAX_WAYPOINTS as f32))?;
        }
        let waypoints = Waypoints::new(&pts)?;
        let field = match &p.field {
            None => None,
            Some(f) => {
                let start = p.waypoints.first().map(|w| Vector2::new(w.pose[0], w.pose[1])).unwrap_or(Vector2::zeros());
                let mut obs: heapless::Vec<Obstacle, MAX_OBSTACLES> = heapless::Vec::new();
                for o in &f.obstacles {
                    obs.push(Obstacle { center: Vector2::new(o[0], o[1]), radius: o[2] })
                        .map_err(|_| invalid("path.field.obstacles", 0.0, MAX_OBSTACLES as f32))?;
                }
                for v in f.goal_m {
                    config::finite("path.field.goal_m", v)?;
                }
                Some(PotentialField::new(
                    start,
                    Vector2::from(f.goal_m),
                    &obs,
                    (f.k_attract, f.k_repulse),
                    f.influence_m,
                    (f.max_speed_mps, f.max_accel_mps2),
                )?)
            }
        };
        Ok(PathState { waypoints, field })
    }

    /// The desired pose at tick time `t` (the field advances one period per call).
    fn next(&mut self, t: f32, dt: f32) -> Desired<R> {
        let mut d = self.waypoints.at(t);
        if let Some(f) = self.field.as_mut() {
            // The field starts at the first waypoint; the first tick holds it.
            let xy = if t > 0.0 { f.step(dt) } else { f.current() };
            for k in 0..2 {
                d.p[k] = xy.p[k];
                d.v[k] = xy.v[k];
                d.a[k] = xy.a[k];
            }
        }
        d
    }
}

/// The Scenario B leader in R coordinates: tracks its own on-board path, and optionally adapts the
/// object mass (`docs/adaptive-mass.md` §5).
#[derive(Clone, Debug)]
pub struct TransportLeader<const R: usize, const N: usize> {
    active: Option<(Arm<R, N>, PathState<R>, Option<MassAdaptation>)>,
    work: Option<Work<N>>,
    tick: u32,
    /// M̂_o (kg).
    mass: f32,
    /// What the law applied over the last period, when adapting and the last tick ran the law.
    last: Option<Applied<R>>,
}

impl<const R: usize, const N: usize> TransportLeader<R, N> {
    /// A leader that waits for its configuration.
    pub const fn new() -> Self {
        TransportLeader { active: None, work: None, tick: 0, mass: 0.0, last: None }
    }

    /// M̂_o, the object mass the leader compensates with now (kg), or `None` before `configure`.
    pub fn object_mass(&self) -> Option<f32> {
        self.active.as_ref().map(|_| self.mass)
    }
}

impl<const R: usize, const N: usize> Default for TransportLeader<R, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const R: usize, const N: usize> Controller for TransportLeader<R, N> {
    type Params = ArmLeaderParams<R, N>;
    const ROLE: crate::protocol::identity::Role = crate::protocol::identity::Role::Leader;
    const TASK: crate::protocol::identity::Task = crate::protocol::identity::schema::arm_task(R);
    const SCHEMA: u32 = crate::protocol::identity::schema::arm(crate::protocol::identity::Role::Leader, R, N);
    type Sensors = ArmSensors<R, N>;
    type Command = ArmCommand<R, N>;

    fn configure(&mut self, cfg: &Configure<Self::Params>) -> Result<(), ConfigError> {
        let arm = Arm::new(cfg.control_rate_hz, &cfg.params.arm)?;
        let path = PathState::new(&cfg.params.path)?;
        if let Some(a) = &cfg.params.mass_adaptation {
            a.validate(cfg.params.arm.object.mass_kg)?;
        }
        self.mass = cfg.params.arm.object.mass_kg;
        self.active = Some((arm, path, cfg.params.mass_adaptation));
        self.work.get_or_insert_with(Work::new);
        self.tick = 0;
        self.last = None;
        Ok(())
    }

    /// The commands during the outage were not this law's: the next impedance error is not (A.2)'s.
    fn resume(&mut self) {
        self.last = None;
    }

    fn step(&mut self, s: &ArmSensors<R, N>) -> ArmCommand<R, N> {
        let Some((arm, path, adaptation)) = self.active.as_mut() else { return not_configured() };
        let t = tick_time(self.tick, arm.dt);
        self.tick = self.tick.saturating_add(1);
        // The path advances every tick, faulty reading or not: it is a function of time only.
        let d = path.next(t, arm.dt);
        // Only an adaptive leader keeps the last tick's record; a fixed-mass one never touches it.
        let last = if adaptation.is_some() { self.last.take() } else { None };
        if !arm.sensors_ok(s) {
            return ArmCommand::idle(Mode::Fault, flags::SENSOR_FAULT);
        }
        let work = self.work.get_or_insert_with(Work::new);
        let (view, factored) = arm.kinematics(s, work);
        let mut fl = 0;
        // One call of the law whether the leader adapts or not.
        let load = adaptation.as_ref().map(|ad| {
            if let Some(a) = last {
                // M̂⁺ = Proj[M̂ − γ Δt φᵀz] (A.3), z from (A.2).
                let phi_z = a.phi.dot(&impedance_error(&a, &s.wrench));
                let (m, projected) = crate::manip::one_d::adapt_mass(ad, self.mass, arm.dt, 1.0, phi_z);
                self.mass = m;
                if projected {
                    fl |= flags::MASS_PROJECTED;
                }
            }
            // c_l M̂_l = M̂_o − (1 − c_l) M̂_F (A.4).
            self.mass - (1.0 - arm.p.impedance.load_share) * ad.followers_mass_kg
        });
        let out = arm.law(s, work, factored, &view, &d, load);
        let c = finish(out.as_ref(), &d.p, self.mass, fl, 1.0);
        if adaptation.is_some() && c.status.mode == Mode::Running {
            self.last = out.and_then(|o| o.applied);
        }
        c
    }
}

/// The Scenario B follower in R coordinates: estimates the leader's desired pose from its own motion.
#[derive(Clone, Debug)]
pub struct TransportFollower<const R: usize, const N: usize> {
    active: Option<(Arm<R, N>, ArmEstimator<R>)>,
    work: Option<Work<N>>,
    p_df: SVector<f32, R>,
    v_df: SVector<f32, R>,
    started: bool,
    tick: u32,
}

impl<const R: usize, const N: usize> TransportFollower<R, N> {
    /// A follower that waits for its configuration.
    pub const fn new() -> Self {
        TransportFollower {
            active: None,
            work: None,
            p_df: SVector::from_array_storage(nalgebra::ArrayStorage([[0.0; R]; 1])),
            v_df: SVector::from_array_storage(nalgebra::ArrayStorage([[0.0; R]; 1])),
            started: false,
            tick: 0,
        }
    }

    /// κ of the configured follower (e = κ(p_o − p_df)), or `None` before `configure`.
    pub fn kappa(&self) -> Option<f32> {
        self.active.as_ref().map(|(a, _)| a.kappa)
    }
}

impl<const R: usize, const N: usize> Default for TransportFollower<R, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const R: usize, const N: usize> Controller for TransportFollower<R, N> {
    type Params = ArmFollowerParams<R, N>;
    const ROLE: crate::protocol::identity::Role = crate::protocol::identity::Role::Follower;
    const TASK: crate::protocol::identity::Task = crate::protocol::identity::schema::arm_task(R);
    const SCHEMA: u32 = crate::protocol::identity::schema::arm(crate::protocol::identity::Role::Follower, R, N);
    type Sensors = ArmSensors<R, N>;
    type Command = ArmCommand<R, N>;

    fn configure(&mut self, cfg: &Configure<Self::Params>) -> Result<(), ConfigError> {
        let arm = Arm::new(cfg.control_rate_hz, &cfg.params.arm)?;
        match cfg.params.estimator {
            ArmEstimator::Ppc { rho0, rho_inf, decay_per_s, gain } => {
                for k in 0..R {
                    Performance { initial: rho0[k], steady: rho_inf[k], decay_per_s }.validate([
                        "estimator.rho0",
                        "estimator.rho_inf",
                        "estimator.decay_per_s",
                    ])?;
                    config::positive("estimator.gain", gain[k])?;
                    config::in_range("estimator.gain", gain[k], 0.0, ESTIMATOR_GAIN_MAX)?;
                }
            }
            ArmEstimator::Baseline { kp_per_s2, kv_per_s } => {
                config::positive("estimator.kp_per_s2", kp_per_s2)?;
                config::in_range("estimator.kp_per_s2", kp_per_s2, 0.0, ESTIMATOR_GAIN_MAX)?;
                config::positive("estimator.kv_per_s", kv_per_s)?;
                config::in_range("estimator.kv_per_s", kv_per_s, 0.0, ESTIMATOR_GAIN_MAX)?;
            }
        }
        self.active = Some((arm, cfg.params.estimator));
        self.work.get_or_insert_with(Work::new);
        self.p_df = SVector::zeros();
        self.v_df = SVector::zeros();
        self.started = false;
        self.tick = 0;
        Ok(())
    }

    /// After an outage the estimate is stale and the funnel has moved on: start both again from
    /// the object's pose, as at t = 0 (Assumption 3.1 holds again with e = 0).
    fn resume(&mut self) {
        self.started = false;
        self.tick = 0;
        self.v_df = SVector::zeros();
    }

    fn step(&mut self, s: &ArmSensors<R, N>) -> ArmCommand<R, N> {
        let Some((arm, est)) = self.active.as_ref() else { return not_configured() };
        let t = tick_time(self.tick, arm.dt);
        self.tick = self.tick.saturating_add(1);
        if !arm.sensors_ok(s) {
            return ArmCommand::idle(Mode::Fault, flags::SENSOR_FAULT);
        }
        let work = self.work.get_or_insert_with(Work::new);
        let (view, factored) = arm.kinematics(s, work);
        if !self.started {
            // p_df(0) = p_o(0): the follower knows where the object starts (§3.3).
            self.p_df = view.pose;
            self.started = true;
        }
        let e = (view.pose - self.p_df) * arm.kappa;
        let mut fl = 0;
        let mut margin = 1.0f32;
        let (v_df, a_df) = match *est {
            ArmEstimator::Ppc { rho0, rho_inf, decay_per_s, gain } => {
                let decay = libm::expf(-decay_per_s * t);
                let mut v = SVector::<f32, R>::zeros();
                let mut a = SVector::<f32, R>::zeros();
                for k in 0..R {
                    let rho = (rho0[k] - rho_inf[k]) * decay + rho_inf[k];
                    let rho_dot = -decay_per_s * (rho0[k] - rho_inf[k]) * decay;
                    let (vk, ak, xi, f) = ppc_estimate(gain[k], arm.kappa, e[k], view.twist[k], rho, rho_dot);
                    v[k] = vk;
                    a[k] = ak;
                    fl |= f;
                    margin = margin.min(1.0 - xi.abs());
                }
                (v, a)
            }
            ArmEstimator::Baseline { kp_per_s2, kv_per_s } => {
                let e_dot = (view.twist - self.v_df) * arm.kappa;
                (self.v_df, e_dot * kv_per_s + e * kp_per_s2)
            }
        };
        let d = Desired { p: self.p_df, v: v_df, a: a_df };
        let out = arm.law(s, work, factored, &view, &d, None);
        // Integrate the estimate over the period (semi-implicit Euler for the baseline's velocity).
        match est {
            ArmEstimator::Ppc { .. } => self.p_df += v_df * arm.dt,
            ArmEstimator::Baseline { .. } => {
                self.v_df += a_df * arm.dt;
                self.p_df += self.v_df * arm.dt;
            }
        }
        finish(out.as_ref(), &d.p, arm.p.object.mass_kg, fl, margin)
    }
}
