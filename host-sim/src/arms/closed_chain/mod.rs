//! The closed chain of Scenarios B2, B3 and B6: K robots (two in B2/B3, three in B6), each a
//! holonomic base with an arm (N joints, from a DH table), rigidly grasping one rigid object, with
//! the task in R coordinates (planar R = 3: x, y, yaw; spatial R = 6).
//!
//! Rigid grasps are enforced as constraints. At every evaluation the constrained dynamics are
//! solved together for the joint and object accelerations and the two grasp wrenches:
//!
//! ```text
//! M_i q̈_i − J_iᵀ F_i = τ_i − h_i                       (3.5), F_i the wrench the object exerts on robot i
//! M_o ẍ_o + Σ J_oiᵀ F_i = −(C_o ṗ_o + G_o)               (3.8), the object's origin at its centre of mass
//! J_i q̈_i − J_oi ẍ_o = −J̇_i q̇_i + J̇_oi ṗ_o − 2αė − α²e   (grasp kept, with Baumgarte stabilisation)
//! ```
//!
//! J̇_i q̇_i comes from the Newton–Euler forward pass (exact), J̇_oi ṗ_o = (ω × (ω × l_i); 0).
//! With [`ClosedChain::compliance`] the grasps are spring-dampers instead and the object a free
//! body ([`GraspCompliance`]).
//! The object's orientation is a rotation matrix, integrated through the exponential map.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Rotation3, SMatrix, SVector, Vector3};
use tacit_controllers::manip::arms::{
    block_diagonal_rows, object_jacobian_rows, select, select_rows, stack, task_rows,
};
use tacit_controllers::manip::chain::{Chain, Dynamics, Ldlt};

mod compliant;
mod dynamics;
mod geometry;
mod integrate;

pub use compliant::*;
pub use dynamics::*;
pub use geometry::*;
pub use integrate::*;

/// One robot of the chain and where it holds the object.
#[derive(Clone, Debug)]
pub struct Holder<const N: usize> {
    pub chain: Chain<f64, N>,
    /// The grasp point l_i in the object's frame (m).
    pub grasp: Vector3<f64>,
    /// The end effector's orientation in the object's frame.
    pub grasp_rot: Matrix3<f64>,
}

/// The whole closed chain: K robots (two unless said) holding one object.
#[derive(Clone, Debug)]
pub struct ClosedChain<const R: usize, const N: usize, const K: usize = 2> {
    pub robots: [Holder<N>; K],
    pub object_mass_kg: f64,
    /// Principal moments about the centre of mass, object axes.
    pub object_inertia_kgm2: Vector3<f64>,
    /// Gravity in world axes (also each chain's `gravity`).
    pub gravity: Vector3<f64>,
    /// Baumgarte rate α (1/s) of the rigid grasps (unused with [`Self::compliance`]).
    pub baumgarte_per_s: f64,
    /// Spring-damper grasps instead of rigid ones ([`GraspCompliance`]); `None`: rigid.
    pub compliance: Option<GraspCompliance>,
    /// How [`ClosedChain::solve`] solves the constrained dynamics.
    pub solver: KktSolver,
    /// How [`ClosedChain::step`] integrates them.
    pub integrator: Integrator,
}

/// The explicit Runge–Kutta methods of [`ClosedChain::step`]. Each stage solves the constrained
/// dynamics once; the first stage is the solution at the step's start, which a run has at hand
/// (the wrist reading of the sample before), so a step costs one factorisation fewer than its stages.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// The classical fourth-order method: four stages, three new factorisations a step.
    #[default]
    Rk4,
    /// Ralston's third-order method (k₂ at h/2, k₃ at 3h/4 along k₂, weights 2/9, 3/9, 4/9): three
    /// stages, two new factorisations a step, and the smallest error bound of the three-stage
    /// third-order methods.
    Rk3,
}

impl Integrator {
    /// Stages a step: with the first taken from the sample, also the factorisations a control period
    /// makes per substep (the last one's is the wrist reading's at the next sample).
    pub fn stages(self) -> u32 {
        match self {
            Integrator::Rk4 => 4,
            Integrator::Rk3 => 3,
        }
    }
}

/// The two ways to solve the constrained dynamics; both solve the same equations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KktSolver {
    /// By their structure: each robot's M by LDLᵀ, the grasp wrenches from the KR × KR grasp
    /// system S (for two robots through its 2R × 2R Schur complement, two R × R blocks, by LDLᵀ; for
    /// K ≠ 2 by the Woodbury identity, S = D + B M_o⁻¹ Bᵀ with D block-diagonal), then
    /// back-substitution. Fixed-size, no allocation.
    #[default]
    Structured,
    /// The whole (KN + (K + 1)R)-square system assembled and LU-factorised: the reference the
    /// structured solve is checked and timed against.
    Dense,
}

/// Joint and object state. Object velocities outside the task rows stay zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainState<const N: usize, const K: usize = 2> {
    pub q: [SVector<f64, N>; K],
    pub qd: [SVector<f64, N>; K],
    /// Object position (centre of mass) and orientation, world.
    pub p: Vector3<f64>,
    pub rot: Matrix3<f64>,
    /// Object linear and angular velocity, world.
    pub v: Vector3<f64>,
    pub w: Vector3<f64>,
}
