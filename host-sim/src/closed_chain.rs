//! The planar closed chain of Scenario B2 (work in progress): two robots, each a holonomic base with
//! a planar arm (six joints, from a DH table), rigidly grasping one planar rigid object (x, y, φ).
//!
//! Rigid grasps are enforced as constraints. At every evaluation the constrained dynamics are
//! solved together for the joint and object accelerations and the two grasp wrenches:
//!
//! ```text
//! M_i q̈_i − J_iᵀ F_i = τ_i − h_i          (3.5), F_i the wrench the object exerts on robot i
//! M_o ẍ_o + Σ J_oiᵀ F_i = 0                (3.8), the object's origin at its centre of mass
//! J_i q̈_i − J_oi ẍ_o = −J̇_i q̇_i + J̇_oi ẋ_o − 2αė − α²e   (grasp kept, with Baumgarte stabilisation)
//! ```

use nalgebra::{SMatrix, SVector, Vector2, Vector3};
use tacit_controllers::chain::Chain;

/// Task rows of the geometric Jacobian for planar motion: x, y and yaw.
pub const PLANAR_ROWS: [usize; 3] = [0, 1, 5];
const J: usize = 6;
const UNKNOWNS: usize = 2 * J + 3 + 6;

/// One robot of the chain and where it holds the object.
#[derive(Clone, Debug)]
pub struct Holder {
    pub chain: Chain<f64, J>,
    /// The grasp point in the object's frame (m).
    pub grasp: Vector2<f64>,
    /// The end effector's yaw relative to the object's (rad).
    pub grasp_yaw: f64,
}

/// The whole closed chain.
#[derive(Clone, Debug)]
pub struct ClosedChain {
    pub robots: [Holder; 2],
    pub object_mass_kg: f64,
    pub object_inertia_kgm2: f64,
    /// Baumgarte rate α (1/s).
    pub baumgarte_per_s: f64,
}

/// Joint and object state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainState {
    pub q: [SVector<f64, J>; 2],
    pub qd: [SVector<f64, J>; 2],
    pub x: Vector3<f64>,
    pub xd: Vector3<f64>,
}

/// Accelerations and grasp wrenches at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solved {
    pub qdd: [SVector<f64, J>; 2],
    pub xdd: Vector3<f64>,
    /// The wrench (fx, fy, moment) the object exerts on each robot's end effector.
    pub wrench: [Vector3<f64>; 2],
}

fn wrap(a: f64) -> f64 {
    crate::plant::wrap(a)
}

/// An end effector's planar pose (x, y, yaw).
pub fn ee_pose(c: &Chain<f64, J>, q: &SVector<f64, J>) -> Vector3<f64> {
    let t = c.forward(q);
    Vector3::new(t[(0, 3)], t[(1, 3)], t[(1, 0)].atan2(t[(0, 0)]))
}

fn task_jacobian(c: &Chain<f64, J>, q: &SVector<f64, J>) -> SMatrix<f64, 3, J> {
    let full = c.jacobian(q);
    let mut j = SMatrix::<f64, 3, J>::zeros();
    for (k, &r) in PLANAR_ROWS.iter().enumerate() {
        j.row_mut(k).copy_from(&full.row(r));
    }
    j
}

impl ClosedChain {
    /// l_i in the world frame at object yaw φ.
    fn lever(&self, i: usize, phi: f64) -> Vector2<f64> {
        let (s, c) = phi.sin_cos();
        let g = self.robots[i].grasp;
        Vector2::new(c * g.x - s * g.y, s * g.x + c * g.y)
    }

    /// J_oi of (3.3) at object yaw φ.
    pub fn object_jacobian(&self, i: usize, phi: f64) -> SMatrix<f64, 3, 3> {
        let l = self.lever(i, phi);
        SMatrix::<f64, 3, 3>::new(1.0, 0.0, -l.y, 0.0, 1.0, l.x, 0.0, 0.0, 1.0)
    }

    /// Where robot i's end effector must be for the object at `x`.
    pub fn grasp_pose(&self, i: usize, x: &Vector3<f64>) -> Vector3<f64> {
        let l = self.lever(i, x.z);
        Vector3::new(x.x + l.x, x.y + l.y, wrap(x.z + self.robots[i].grasp_yaw))
    }

    /// The grasp error e_i = pose_i(q_i) − grasp pose (yaw wrapped).
    pub fn grasp_error(&self, s: &ChainState, i: usize) -> Vector3<f64> {
        let d = ee_pose(&self.robots[i].chain, &s.q[i]) - self.grasp_pose(i, &s.x);
        Vector3::new(d.x, d.y, wrap(d.z))
    }

    /// Solves the constrained dynamics for joint torques `tau`.
    pub fn solve(&self, s: &ChainState, tau: &[SVector<f64, J>; 2]) -> Option<Solved> {
        let mut a = SMatrix::<f64, UNKNOWNS, UNKNOWNS>::zeros();
        let mut b = SVector::<f64, UNKNOWNS>::zeros();
        let alpha = self.baumgarte_per_s;
        let xo = 2 * J;
        let mo = SMatrix::<f64, 3, 3>::from_diagonal(&Vector3::new(
            self.object_mass_kg,
            self.object_mass_kg,
            self.object_inertia_kgm2,
        ));
        a.fixed_view_mut::<3, 3>(xo, xo).copy_from(&mo);
        for (i, (holder, t)) in self.robots.iter().zip(tau).enumerate() {
            let c = &holder.chain;
            let (q, qd) = (&s.q[i], &s.qd[i]);
            let m = c.mass_matrix(q);
            let h = c.coriolis(q, qd) + c.gravity_torque(q);
            let ji = task_jacobian(c, q);
            let joi = self.object_jacobian(i, s.x.z);
            let (r, f) = (i * J, xo + 3 + 3 * i);
            a.fixed_view_mut::<J, J>(r, r).copy_from(&m);
            a.fixed_view_mut::<J, 3>(r, f).copy_from(&(-ji.transpose()));
            a.fixed_view_mut::<3, 3>(xo, f).copy_from(&joi.transpose());
            a.fixed_view_mut::<3, J>(f, r).copy_from(&ji);
            a.fixed_view_mut::<3, 3>(f, xo).copy_from(&(-joi));
            b.fixed_rows_mut::<J>(r).copy_from(&(t - h));
            // J̇_i q̇_i by a central difference of J along q̇; J̇_oi ẋ_o is the grasp's centripetal term.
            let eps = 1e-6;
            let jd_qd = (task_jacobian(c, &(q + qd * eps)) - task_jacobian(c, &(q - qd * eps))) / (2.0 * eps) * qd;
            let l = self.lever(i, s.x.z);
            let w2 = s.xd.z * s.xd.z;
            let joid_xd = Vector3::new(-w2 * l.x, -w2 * l.y, 0.0);
            let e = self.grasp_error(s, i);
            let e_dot = ji * qd - joi * s.xd;
            b.fixed_rows_mut::<3>(f).copy_from(&(-jd_qd + joid_xd - e_dot * (2.0 * alpha) - e * (alpha * alpha)));
        }
        let sol = a.lu().solve(&b)?;
        let qdd = [sol.fixed_rows::<J>(0).into_owned(), sol.fixed_rows::<J>(J).into_owned()];
        Some(Solved {
            qdd,
            xdd: sol.fixed_rows::<3>(xo).into_owned(),
            wrench: [sol.fixed_rows::<3>(xo + 3).into_owned(), sol.fixed_rows::<3>(xo + 6).into_owned()],
        })
    }

    /// Kinetic energy of robots and object.
    pub fn kinetic_energy(&self, s: &ChainState) -> f64 {
        let mut e = 0.5
            * (self.object_mass_kg * (s.xd.x * s.xd.x + s.xd.y * s.xd.y) + self.object_inertia_kgm2 * s.xd.z * s.xd.z);
        for (i, holder) in self.robots.iter().enumerate() {
            e += 0.5 * s.qd[i].dot(&(holder.chain.mass_matrix(&s.q[i]) * s.qd[i]));
        }
        e
    }

    /// One RK4 step of `h` seconds under constant joint torques.
    pub fn step(&self, s: &ChainState, tau: &[SVector<f64, J>; 2], h: f64) -> Option<ChainState> {
        let deriv = |s: &ChainState| -> Option<ChainState> {
            let d = self.solve(s, tau)?;
            Some(ChainState { q: s.qd, qd: d.qdd, x: s.xd, xd: d.xdd })
        };
        let add = |s: &ChainState, d: &ChainState, k: f64| ChainState {
            q: [s.q[0] + d.q[0] * k, s.q[1] + d.q[1] * k],
            qd: [s.qd[0] + d.qd[0] * k, s.qd[1] + d.qd[1] * k],
            x: s.x + d.x * k,
            xd: s.xd + d.xd * k,
        };
        let k1 = deriv(s)?;
        let k2 = deriv(&add(s, &k1, h / 2.0))?;
        let k3 = deriv(&add(s, &k2, h / 2.0))?;
        let k4 = deriv(&add(s, &k3, h))?;
        let mut out = *s;
        for (k, w) in [(&k1, 1.0), (&k2, 2.0), (&k3, 2.0), (&k4, 1.0)] {
            out = add(&out, k, h * w / 6.0);
        }
        Some(out)
    }
}
