//! A serial chain from a Denavit–Hartenberg table: forward kinematics, the geometric Jacobian, the
//! joint-space inertia M(q) by the composite-rigid-body algorithm, and inverse dynamics by recursive
//! Newton–Euler (which gives the Coriolis/centrifugal term C(q, q̇)q̇ and G(q)), for the manipulator
//! model (3.1), (3.5). [`Chain::update_dynamics`] computes all of them at once from one set of
//! frames, into a work space the caller keeps; [`Ldlt`] solves with M without a square root.
//!
//! Fixed size (`N` joints, at most 9), no allocation, generic over the scalar: f32 on the robot, f64
//! in the simulator's plant and the tests. A holonomic mobile base is two prismatic joints and one
//! revolute joint at the head of the table.
//!
//! One concept a file, as Pinocchio keeps one algorithm a file:
//! - [`Chain`], [`Link`], [`Joint`], [`Dynamics`] and [`Chain::update_dynamics`] (every model term
//!   from one set of frames) here;
//! - `linalg`: the written-out 3-vector, 3 × 3 and homogeneous-transform operations;
//! - `kinematics`: the link frames R₀ᵢ, p₀ᵢ and the end effector's pose (3.1) ([`Kinematics`],
//!   [`Frame`]);
//! - `jacobian`: the geometric Jacobian J(q) (3.1);
//! - `crba`: M(q) by the composite-rigid-body algorithm, and the textbook Jacobian sum it is checked
//!   against (3.5);
//! - `rnea`: recursive Newton–Euler, τ = M q̈ + C q̇ + G and J̇ q̇ (3.4), (3.5);
//! - `ldlt`: the square-root-free LDLᵀ solves with M ([`Ldlt`]);
//! - `task_space`: the operational-space model Λ, J̄ and the torques of (3.6), and the
//!   manipulability of §3.2.3 ([`TaskSpace`]).

mod crba;
mod jacobian;
mod kinematics;
mod ldlt;
mod linalg;
mod rnea;
mod task_space;

pub use kinematics::{Frame, Kinematics};
pub use ldlt::Ldlt;
pub use task_space::TaskSpace;

use kinematics::{Bodies, Body};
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
        libm::sincos(self)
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
    /// sin θ and cos θ of a prismatic joint's fixed θ, computed once by [`Link::from_dh`].
    pub sin_theta: T,
    /// cos θ (see `sin_theta`).
    pub cos_theta: T,
    /// Whether `inertia` is diagonal (its world rotation then takes half the work).
    pub diagonal_inertia: bool,
}

impl<T: Scalar> Link<T> {
    /// A link from its DH row `[a, α, d, θ]` and its inertial data (centre of mass and inertia about
    /// it, both in the link frame).
    pub fn from_dh(joint: Joint, dh: [T; 4], mass: T, com: Vector3<T>, inertia: Matrix3<T>) -> Self {
        let [a, alpha, d, theta] = dh;
        let (sin_alpha, cos_alpha) = alpha.sin_cos();
        let (sin_theta, cos_theta) = theta.sin_cos_joint();
        let z = T::zero();
        let diagonal_inertia = inertia[(0, 1)] == z
            && inertia[(0, 2)] == z
            && inertia[(1, 0)] == z
            && inertia[(1, 2)] == z
            && inertia[(2, 0)] == z
            && inertia[(2, 1)] == z;
        Link {
            joint,
            a,
            alpha,
            d,
            theta,
            mass,
            com,
            inertia,
            sin_alpha,
            cos_alpha,
            sin_theta,
            cos_theta,
            diagonal_inertia,
        }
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

/// The model terms of a chain at (q, q̇), from one pass over its links: the controllers' and the
/// plant's (3.1), (3.4), (3.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics<T: Scalar, const N: usize> {
    /// The link frames.
    pub kin: Kinematics<T, N>,
    /// J(q): the end effector's geometric Jacobian, rows (v; ω) (3.1).
    pub jacobian: SMatrix<T, 6, N>,
    /// M(q), by the composite-rigid-body algorithm (3.5).
    pub mass: SMatrix<T, N, N>,
    /// h = C(q, q̇)q̇ + G(q), by recursive Newton–Euler (3.5).
    pub h: SVector<T, N>,
    /// J̇ q̇: the end effector's spatial acceleration at q̈ = 0, without gravity (3.4).
    pub bias: SVector<T, 6>,
    /// Work space: each link's centre of mass and world inertia, and its Newton–Euler wrench.
    bodies: Bodies<T, N>,
    wrench: [(Vector3<T>, Vector3<T>); N],
}

impl<T: Scalar, const N: usize> Dynamics<T, N> {
    /// All zeros: a work space for [`Chain::update_dynamics`], which overwrites every term.
    pub fn zeroed() -> Self {
        let body = Body { com: Vector3::zeros(), inertia: Matrix3::zeros() };
        Dynamics {
            kin: Kinematics { frames: [Frame { rot: Matrix3::zeros(), pos: Vector3::zeros() }; N] },
            jacobian: SMatrix::zeros(),
            mass: SMatrix::zeros(),
            h: SVector::zeros(),
            bias: SVector::zeros(),
            bodies: Bodies { links: [body; N] },
            wrench: [(Vector3::zeros(), Vector3::zeros()); N],
        }
    }
}

impl<T: Scalar, const N: usize> Chain<T, N> {
    /// Every model term at (q, q̇) from one set of frames (3.1), (3.4), (3.5): J, M by the
    /// composite-rigid-body algorithm, h = C q̇ + G and J̇ q̇ from one Newton–Euler pass at q̈ = 0.
    pub fn dynamics(&self, q: &SVector<T, N>, qd: &SVector<T, N>) -> Dynamics<T, N> {
        let mut d = Dynamics::zeroed();
        self.update_dynamics(q, qd, &mut d);
        d
    }

    /// [`Self::dynamics`] into `d`, every term overwritten: a caller that keeps `d` between calls
    /// builds nothing on the stack and copies nothing.
    pub fn update_dynamics(&self, q: &SVector<T, N>, qd: &SVector<T, N>, d: &mut Dynamics<T, N>) {
        self.kinematics_into(q, &mut d.kin);
        self.bodies_into(&d.kin, &mut d.bodies);
        (d.h, d.bias) = self.rnea(&d.kin, &d.bodies, &mut d.wrench, qd, &SVector::zeros(), &self.gravity);
        self.jacobian_into(&d.kin, &mut d.jacobian);
        self.crba_into(&d.kin, &d.bodies, &d.jacobian, &mut d.mass);
    }
}
