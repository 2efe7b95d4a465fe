//! A serial chain from a Denavit–Hartenberg table: forward kinematics, the geometric Jacobian, the
//! joint-space inertia M(q), and inverse dynamics by recursive Newton–Euler (which gives the
//! Coriolis/centrifugal term C(q, q̇)q̇ and G(q)), for the manipulator model (3.1), (3.5).
//!
//! Fixed size (`N` joints, at most 9), no allocation, generic over the scalar: f32 on the robot, f64
//! in the simulator's plant and the tests. A holonomic mobile base is two prismatic joints and one
//! revolute joint at the head of the table.

use nalgebra::{Matrix3, Matrix4, RealField, SMatrix, SVector, Vector3};

/// The scalars a chain computes in: f32 on the robot, f64 in the simulator's plant and the tests.
///
/// Only the joint angle's sine and cosine differ: f32 uses [`crate::math::sincos`], because
/// `libm::sinf`/`cosf` work in double precision, which the Cortex-M4F emulates in software.
pub trait Scalar: RealField + Copy {
    /// (sin x, cos x).
    fn sin_cos_joint(self) -> (Self, Self);
}

impl Scalar for f32 {
    fn sin_cos_joint(self) -> (f32, f32) {
        crate::math::sincos(self)
    }
}

impl Scalar for f64 {
    fn sin_cos_joint(self) -> (f64, f64) {
        (libm::sin(self), libm::cos(self))
    }
}

/// The largest chain supported.
pub const MAX_JOINTS: usize = 9;

/// Revolute joints move θ, prismatic joints move d.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Joint {
    /// Turns about z: the joint value is θ (rad).
    Revolute,
    /// Slides along z: the joint value is d (m).
    Prismatic,
}

/// One row of the (standard) DH table, T = Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α), with the link's
/// inertial data in its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link<T: Scalar> {
    /// What the joint moves: θ or d.
    pub joint: Joint,
    /// DH a: the link length along x (m).
    pub a: T,
    /// DH α: the link twist about x (rad).
    pub alpha: T,
    /// d for a revolute joint; the offset added to q for a prismatic one.
    pub d: T,
    /// θ for a prismatic joint; the offset added to q for a revolute one.
    pub theta: T,
    /// Link mass (kg).
    pub mass: T,
    /// Centre of mass in the link frame.
    pub com: Vector3<T>,
    /// Inertia about the centre of mass, in the link frame.
    pub inertia: Matrix3<T>,
    /// sin α and cos α, computed once by [`Link::from_dh`].
    pub sin_alpha: T,
    /// cos α (see `sin_alpha`).
    pub cos_alpha: T,
}

impl<T: Scalar> Link<T> {
    /// A link from its DH row `[a, α, d, θ]` and its inertial data (centre of mass and inertia about
    /// it, both in the link frame).
    pub fn from_dh(joint: Joint, dh: [T; 4], mass: T, com: Vector3<T>, inertia: Matrix3<T>) -> Self {
        let [a, alpha, d, theta] = dh;
        let (sin_alpha, cos_alpha) = alpha.sin_cos();
        Link { joint, a, alpha, d, theta, mass, com, inertia, sin_alpha, cos_alpha }
    }
}

/// A serial chain of `N` links, its DH frame 0 placed at `base` in the world, under `gravity` (world).
///
/// DH puts joint 1's axis on z₀, so a base that slides along world x needs `base` to turn z₀ onto x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain<T: Scalar, const N: usize> {
    /// DH frame 0 in the world, as a homogeneous transform.
    pub base: Matrix4<T>,
    /// The DH table, joint 1 first.
    pub links: [Link<T>; N],
    /// Gravity in world axes (m/s²).
    pub gravity: Vector3<T>,
}

/// T · A for homogeneous transforms whose last row is (0, 0, 0, 1): the rotation and translation
/// parts only (36 multiplies where a 4 × 4 product takes 64).
fn compose<T: Scalar>(t: &Matrix4<T>, r_a: &Matrix3<T>, p_a: &Vector3<T>) -> Matrix4<T> {
    let r = rot(t);
    let rr = r * r_a;
    let p = r * p_a + pos(t);
    let mut out = Matrix4::identity();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&rr);
    out.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
    out
}

/// A link's transform for joint value `q` (DH convention, T = Rot_z(θ) Trans_z(d) Trans_x(a)
/// Rot_x(α)), as rotation and translation.
fn dh<T: Scalar>(l: &Link<T>, q: T) -> (Matrix3<T>, Vector3<T>) {
    let (theta, d) = match l.joint {
        Joint::Revolute => (l.theta + q, l.d),
        Joint::Prismatic => (l.theta, l.d + q),
    };
    let (st, ct) = theta.sin_cos_joint();
    let (sa, ca) = (l.sin_alpha, l.cos_alpha);
    let z = T::zero();
    let r = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, z, sa, ca);
    (r, Vector3::new(l.a * ct, l.a * st, d))
}

fn rot<T: Scalar>(m: &Matrix4<T>) -> Matrix3<T> {
    m.fixed_view::<3, 3>(0, 0).into_owned()
}

fn pos<T: Scalar>(m: &Matrix4<T>) -> Vector3<T> {
    m.fixed_view::<3, 1>(0, 3).into_owned()
}

impl<T: Scalar, const N: usize> Chain<T, N> {
    const FITS: () = assert!(N >= 1 && N <= MAX_JOINTS, "a chain has 1 to 9 joints");

    /// T₀ᵢ for every link: the frame after joint i, in the base frame (3.1).
    pub fn frames(&self, q: &SVector<T, N>) -> [Matrix4<T>; N] {
        let () = Self::FITS;
        let mut out = [Matrix4::identity(); N];
        let mut t = self.base;
        for (i, l) in self.links.iter().enumerate() {
            let (r, p) = dh(l, q[i]);
            t = compose(&t, &r, &p);
            out[i] = t;
        }
        out
    }

    /// The end effector's pose, p = f(q) (3.1).
    pub fn forward(&self, q: &SVector<T, N>) -> Matrix4<T> {
        self.frames(q)[N - 1]
    }

    /// The geometric Jacobian of a point `p` (base frame) on link `upto`: rows (v; ω), ṗ = J q̇ (3.1).
    fn point_jacobian(&self, frames: &[Matrix4<T>; N], upto: usize, p: &Vector3<T>) -> SMatrix<T, 6, N> {
        let mut j = SMatrix::<T, 6, N>::zeros();
        for i in 0..=upto.min(N - 1) {
            // Joint i moves about/along z of frame i−1.
            let (z, o) = if i == 0 {
                (rot(&self.base).column(2).into_owned(), pos(&self.base))
            } else {
                (rot(&frames[i - 1]).column(2).into_owned(), pos(&frames[i - 1]))
            };
            let (v, w) = match self.links[i].joint {
                Joint::Revolute => (z.cross(&(p - o)), z),
                Joint::Prismatic => (z, Vector3::zeros()),
            };
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
        }
        j
    }

    /// The end effector's geometric Jacobian J(q) (3.1).
    pub fn jacobian(&self, q: &SVector<T, N>) -> SMatrix<T, 6, N> {
        self.jacobian_at(&self.frames(q))
    }

    /// [`Self::jacobian`] from frames already computed by [`Self::frames`].
    pub fn jacobian_at(&self, f: &[Matrix4<T>; N]) -> SMatrix<T, 6, N> {
        self.point_jacobian(f, N - 1, &pos(&f[N - 1]))
    }

    /// M(q) = Σᵢ mᵢ J_vᵢᵀ J_vᵢ + J_ωᵢᵀ Rᵢ Iᵢ Rᵢᵀ J_ωᵢ, from each link's centre-of-mass Jacobian (3.5).
    pub fn mass_matrix(&self, q: &SVector<T, N>) -> SMatrix<T, N, N> {
        self.mass_matrix_at(&self.frames(q))
    }

    /// [`Self::mass_matrix`] from frames already computed by [`Self::frames`]. Link i's centre-of-mass
    /// Jacobian has columns only for joints 0..=i, so only that block of the symmetric sum is formed.
    pub fn mass_matrix_at(&self, f: &[Matrix4<T>; N]) -> SMatrix<T, N, N> {
        // Joint j moves about/along z of frame j−1, through its origin.
        let mut axis = [Vector3::zeros(); N];
        let mut origin = [Vector3::zeros(); N];
        for j in 0..N {
            let prev = if j == 0 { &self.base } else { &f[j - 1] };
            axis[j] = rot(prev).column(2).into_owned();
            origin[j] = pos(prev);
        }
        let mut m = SMatrix::<T, N, N>::zeros();
        let mut jv = [Vector3::zeros(); N];
        let mut jw = [Vector3::zeros(); N];
        for (i, l) in self.links.iter().enumerate() {
            let r = rot(&f[i]);
            let c = pos(&f[i]) + r * l.com;
            let i_world = r * l.inertia * r.transpose();
            for j in 0..=i {
                match self.links[j].joint {
                    Joint::Revolute => {
                        jv[j] = axis[j].cross(&(c - origin[j]));
                        jw[j] = axis[j];
                    }
                    Joint::Prismatic => {
                        jv[j] = axis[j];
                        jw[j] = Vector3::zeros();
                    }
                }
            }
            for a in 0..=i {
                let iw_a = i_world * jw[a];
                for b in a..=i {
                    m[(a, b)] += jv[a].dot(&jv[b]) * l.mass + iw_a.dot(&jw[b]);
                }
            }
        }
        for a in 0..N {
            for b in 0..a {
                m[(a, b)] = m[(b, a)];
            }
        }
        m
    }

    /// Inverse dynamics τ = M(q)q̈ + C(q, q̇)q̇ + G(q) by recursive Newton–Euler, with gravity `g`.
    pub fn inverse_dynamics(
        &self,
        q: &SVector<T, N>,
        qd: &SVector<T, N>,
        qdd: &SVector<T, N>,
        g: &Vector3<T>,
    ) -> SVector<T, N> {
        self.newton_euler_at(&self.frames(q), qd, qdd, g).0
    }

    /// Recursive Newton–Euler from frames already computed by [`Self::frames`]: the joint torques
    /// M q̈ + C q̇ + G (with gravity `g`), and the end effector's spatial acceleration (v̇; ω̇) =
    /// J q̈ + J̇ q̇ of its origin, without gravity (with q̈ = 0 this is the bias J̇ q̇ of (3.4)).
    pub fn newton_euler_at(
        &self,
        f: &[Matrix4<T>; N],
        qd: &SVector<T, N>,
        qdd: &SVector<T, N>,
        g: &Vector3<T>,
    ) -> (SVector<T, N>, SVector<T, 6>) {
        // Forward pass in the base frame: angular velocity/acceleration and the link origin's
        // linear acceleration. Gravity enters as a base acceleration of −g.
        let mut w = Vector3::zeros();
        let mut dw = Vector3::zeros();
        let mut a_o = -g;
        let mut o_prev = pos(&self.base);
        let mut z_prev = rot(&self.base).column(2).into_owned();
        let mut force = [Vector3::zeros(); N];
        let mut moment = [Vector3::zeros(); N];
        let mut origin = [Vector3::zeros(); N];
        let mut com = [Vector3::zeros(); N];
        for (i, l) in self.links.iter().enumerate() {
            let o = pos(&f[i]);
            let r = rot(&f[i]);
            let (w_new, dw_new, a_new);
            match l.joint {
                Joint::Revolute => {
                    w_new = w + z_prev * qd[i];
                    dw_new = dw + z_prev * qdd[i] + w.cross(&(z_prev * qd[i]));
                    let p = o - o_prev;
                    a_new = a_o + dw_new.cross(&p) + w_new.cross(&w_new.cross(&p));
                }
                Joint::Prismatic => {
                    w_new = w;
                    dw_new = dw;
                    let p = o - o_prev;
                    let two = T::one() + T::one();
                    a_new =
                        a_o + dw.cross(&p) + w.cross(&w.cross(&p)) + z_prev * qdd[i] + w.cross(&(z_prev * qd[i])) * two;
                }
            }
            let c = o + r * l.com;
            let pc = c - o;
            let a_c = a_new + dw_new.cross(&pc) + w_new.cross(&w_new.cross(&pc));
            let i_world = r * l.inertia * r.transpose();
            force[i] = a_c * l.mass;
            moment[i] = i_world * dw_new + w_new.cross(&(i_world * w_new));
            origin[i] = o;
            com[i] = c;
            w = w_new;
            dw = dw_new;
            a_o = a_new;
            o_prev = o;
            z_prev = r.column(2).into_owned();
        }
        // Backward pass: wrench transmitted through each joint, about the joint's origin.
        let mut tau = SVector::<T, N>::zeros();
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        let mut o_next = Vector3::zeros();
        for i in (0..N).rev() {
            // The wrench link i needs, about origin i−1 (the joint's axis point).
            let o_joint = if i == 0 { pos(&self.base) } else { origin[i - 1] };
            let f_i = force[i] + f_next;
            let n_i = moment[i] + (com[i] - o_joint).cross(&force[i]) + n_next + (o_next - o_joint).cross(&f_next);
            let z = if i == 0 { rot(&self.base).column(2).into_owned() } else { rot(&f[i - 1]).column(2).into_owned() };
            tau[i] = match self.links[i].joint {
                Joint::Revolute => z.dot(&n_i),
                Joint::Prismatic => z.dot(&f_i),
            };
            f_next = f_i;
            n_next = n_i;
            o_next = o_joint;
        }
        let mut ee = SVector::<T, 6>::zeros();
        ee.fixed_rows_mut::<3>(0).copy_from(&(a_o + g));
        ee.fixed_rows_mut::<3>(3).copy_from(&dw);
        (tau, ee)
    }

    /// G(q): the joint torques that hold the chain still under its gravity (3.5).
    pub fn gravity_torque(&self, q: &SVector<T, N>) -> SVector<T, N> {
        let z = SVector::<T, N>::zeros();
        self.inverse_dynamics(q, &z, &z, &self.gravity)
    }

    /// C(q, q̇)q̇: the Coriolis and centrifugal torques (3.5).
    pub fn coriolis(&self, q: &SVector<T, N>, qd: &SVector<T, N>) -> SVector<T, N> {
        let z = SVector::<T, N>::zeros();
        self.inverse_dynamics(q, qd, &z, &Vector3::zeros())
    }

    /// The chain's potential energy Σ −mᵢ gᵀcᵢ (for checks of G).
    pub fn potential_energy(&self, q: &SVector<T, N>) -> T {
        let f = self.frames(q);
        let mut e = T::zero();
        for (i, l) in self.links.iter().enumerate() {
            let c = pos(&f[i]) + rot(&f[i]) * l.com;
            e -= self.gravity.dot(&c) * l.mass;
        }
        e
    }
}

/// Operational-space quantities of a chain for an `R`-coordinate task (rows of the geometric
/// Jacobian picked by `rows`: e.g. x, y, yaw = [0, 1, 5] for planar tasks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskSpace<T: Scalar, const R: usize, const N: usize> {
    /// J: the task Jacobian, ẋ = J q̇.
    pub jacobian: SMatrix<T, R, N>,
    /// Λ = (J M⁻¹ Jᵀ)⁻¹: the task-space inertia M_i of (3.5).
    pub inertia: SMatrix<T, R, R>,
    /// J̄ = M⁻¹ Jᵀ Λ: the dynamically consistent generalised inverse of J.
    pub jbar: SMatrix<T, N, R>,
}

impl<T: Scalar, const R: usize, const N: usize> TaskSpace<T, R, N> {
    /// τ = Jᵀ U + (I − Jᵀ J̄ᵀ) τ_in, thesis (3.6): the task force U and a secondary torque that
    /// produces no task acceleration.
    pub fn torques(&self, u: &SVector<T, R>, tau_in: &SVector<T, N>) -> SVector<T, N> {
        // Jᵀu + (I − JᵀJ̄ᵀ)τ_in = Jᵀ(u − J̄ᵀτ_in) + τ_in, without forming the N × N projector.
        self.jacobian.transpose() * (u - self.jbar.transpose() * tau_in) + tau_in
    }
}

impl<T: Scalar, const N: usize> Chain<T, N> {
    /// The task-space model at `q`, or `None` at a singular configuration (J M⁻¹ Jᵀ not invertible).
    pub fn task_space<const R: usize>(&self, q: &SVector<T, N>, rows: [usize; R]) -> Option<TaskSpace<T, R, N>> {
        let full = self.jacobian(q);
        let mut j = SMatrix::<T, R, N>::zeros();
        for (k, &r) in rows.iter().enumerate() {
            if r >= 6 {
                return None;
            }
            j.row_mut(k).copy_from(&full.row(r));
        }
        let m_inv = self.mass_matrix(q).cholesky()?.inverse();
        let inertia = (j * m_inv * j.transpose()).try_inverse()?;
        let jbar = m_inv * j.transpose() * inertia;
        Some(TaskSpace { jacobian: j, inertia, jbar })
    }

    /// Manipulability w(q) = √det(J Jᵀ) of an `R`-coordinate task, the quantity the secondary
    /// objective of §3.2.3 keeps large.
    pub fn manipulability<const R: usize>(&self, q: &SVector<T, N>, rows: [usize; R]) -> T {
        let full = self.jacobian(q);
        let mut j = SMatrix::<T, R, N>::zeros();
        for (k, &r) in rows.iter().enumerate() {
            if r < 6 {
                j.row_mut(k).copy_from(&full.row(r));
            }
        }
        // √det(JJᵀ) = Π Lᵢᵢ for the Cholesky factor L; a singular JJᵀ has none, and w = 0.
        match (j * j.transpose()).cholesky() {
            Some(ch) => ch.l_dirty().diagonal().iter().fold(T::one(), |acc, &d| acc * d),
            None => T::zero(),
        }
    }
}
