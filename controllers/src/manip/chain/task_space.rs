//! The operational-space (task-space) model of a chain (Khatib's operational space formulation):
//! the task Jacobian, the task-space inertia Λ = (J M⁻¹ Jᵀ)⁻¹ of (3.5), the dynamically consistent
//! inverse J̄, the torques τ = Jᵀ U + (I − Jᵀ J̄ᵀ) τ_in of (3.6), and the manipulability
//! w(q) = √det(J Jᵀ) of §3.2.3.

use nalgebra::{SMatrix, SVector};

use super::{Chain, Ldlt, Scalar};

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
        let kin = self.kinematics(q);
        let full = self.jacobian_of(&kin);
        let mut j = SMatrix::<T, R, N>::zeros();
        for (k, &r) in rows.iter().enumerate() {
            if r >= 6 {
                return None;
            }
            for c in 0..N {
                j[(k, c)] = full[(r, c)];
            }
        }
        let m = self.crba(&kin, &self.bodies(&kin), &full);
        // Λ = (J M⁻¹ Jᵀ)⁻¹ and J̄ = M⁻¹ Jᵀ Λ through LDLᵀ solves of M and of J M⁻¹ Jᵀ.
        let minv_jt = Ldlt::new(&m)?.solve(&j.transpose());
        let inertia = Ldlt::new(&(j * minv_jt))?.inverse();
        let jbar = minv_jt * inertia;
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
