//! Compliant grasps: each hand holds the object through a spring-damper instead of a rigid
//! constraint (the `[plant]` keys `grasp_stiffness_n_per_m`, `grasp_stiffness_nm_per_rad`,
//! `grasp_damping_ratio`). The object is then a free body, and each grasp wrench is the spring-damper's:
//!
//! ```text
//! F_i = −K e_i − C ė_i,   ė_i = J_i q̇_i − J_oi ṗ_o            the wrench the object exerts on hand i
//! M_i q̈_i = τ_i − h_i + J_iᵀ F_i                              (3.5)
//! M_o ẍ_o = −(C_o ṗ_o + G_o) − Σ J_oiᵀ F_i                     (3.8)
//! ```
//!
//! with e_i the grasp error of [`ClosedChain::grasp_error`] (the hand's pose less the grasp frame's:
//! position, rotation vector), K = diag(k_t, k_r) on the translational and rotational task rows, and
//! C = diag(2ζ√(k_t m_h), 2ζ√(k_r I_h)) for the hand's reference mass m_h = 1 kg and inertia I_h =
//! 0.01 kg·m²: the model of `sims/mujoco/scenario_b2.py`, term for term. The force acts at the hand's
//! origin on the robot and at the grasp point on the object, as there.

use super::*;

/// A spring-damper grasp, the same at every hand ([`ClosedChain::compliance`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GraspCompliance {
    /// k_t (N/m).
    pub stiffness_n_per_m: f64,
    /// k_r (N·m/rad).
    pub stiffness_nm_per_rad: f64,
    /// ζ on the hand's reference mass and inertia ([`Self::HAND_MASS_KG`], [`Self::HAND_INERTIA_KGM2`]).
    pub damping_ratio: f64,
}

/// How far a substep may go into the grasp's fastest mode: |λ|·h at most this (RK4's own limit is
/// about 2.8 on both axes; this keeps five times inside it and the mode's phase error small).
pub const MAX_GRASP_RATE_STEP: f64 = 0.5;

impl GraspCompliance {
    /// The mass the damping ratio is taken on (kg): about the last links' mass, as in MuJoCo's B2.
    pub const HAND_MASS_KG: f64 = 1.0;
    /// The inertia the rotational damping ratio is taken on (kg·m²).
    pub const HAND_INERTIA_KGM2: f64 = 0.01;

    /// c_t = 2ζ√(k_t m_h) (N·s/m).
    pub fn damping_n_s_per_m(&self) -> f64 {
        2.0 * self.damping_ratio * (self.stiffness_n_per_m * Self::HAND_MASS_KG).sqrt()
    }

    /// c_r = 2ζ√(k_r I_h) (N·m·s/rad).
    pub fn damping_nm_s_per_rad(&self) -> f64 {
        2.0 * self.damping_ratio * (self.stiffness_nm_per_rad * Self::HAND_INERTIA_KGM2).sqrt()
    }

    /// K and C per task row.
    pub fn gains<const R: usize>(&self) -> (SVector<f64, R>, SVector<f64, R>) {
        let rows = task_rows::<R>();
        let pick = |t: f64, r: f64| SVector::<f64, R>::from_fn(|k, _| if rows[k] < 3 { t } else { r });
        (
            pick(self.stiffness_n_per_m, self.stiffness_nm_per_rad),
            pick(self.damping_n_s_per_m(), self.damping_nm_s_per_rad()),
        )
    }
}

impl<const R: usize, const N: usize, const K: usize> ClosedChain<R, N, K> {
    /// Each grasp's spring-damper wrench at `s` (what the object exerts on each hand), or `None`
    /// on a rigid plant.
    pub fn grasp_wrenches(&self, s: &ChainState<N, K>) -> Option<[SVector<f64, R>; K]> {
        let c = self.compliance?;
        Some(std::array::from_fn(|i| {
            let d = self.robots[i].chain.dynamics(&s.q[i], &s.qd[i]);
            self.spring_wrench(&c, i, s, &d)
        }))
    }

    /// Robot i's grasp wrench −K e − C ė from its dynamics pass `d` at `s`.
    fn spring_wrench(
        &self,
        c: &GraspCompliance,
        i: usize,
        s: &ChainState<N, K>,
        d: &Dynamics<f64, N>,
    ) -> SVector<f64, R> {
        let (k, damp) = c.gains::<R>();
        let ji = task_jacobian::<R, N>(&d.jacobian);
        let l = self.lever(i, s);
        let ee = &d.kin.frames[N - 1];
        let e = self.grasp_error_at(&ee.pos, &ee.rot, s, i);
        let grasp_twist = select::<f64, R>(&stack(&(s.v + s.w.cross(&l)), &s.w));
        let e_dot = ji * s.qd[i] - grasp_twist;
        -(k.component_mul(&e) + damp.component_mul(&e_dot))
    }

    /// The free-body dynamics of the compliant plant under joint torques `tau`.
    pub(super) fn solve_compliant(
        &self,
        c: &GraspCompliance,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
    ) -> Option<Solved<R, N, K>> {
        let (mo, bo) = self.object_terms(s);
        let mut pushed = SVector::<f64, R>::zeros();
        let mut qdd = [SVector::<f64, N>::zeros(); K];
        let mut wrench = [SVector::<f64, R>::zeros(); K];
        for i in 0..K {
            let d = self.robots[i].chain.dynamics(&s.q[i], &s.qd[i]);
            let f = self.spring_wrench(c, i, s, &d);
            let ji = task_jacobian::<R, N>(&d.jacobian);
            qdd[i] = d.mass.cholesky()?.solve(&(tau[i] - d.h + ji.transpose() * f));
            pushed += object_jacobian::<R>(&self.lever(i, s)).transpose() * f;
            wrench[i] = f;
        }
        let xdd = mo.cholesky()?.solve(&(bo - pushed));
        Some(Solved { qdd, xdd, wrench })
    }

    /// The energy stored in the grasp springs, ½ Σ e_iᵀ K e_i (0 on a rigid plant).
    pub fn spring_energy(&self, s: &ChainState<N, K>) -> f64 {
        let Some(c) = self.compliance else { return 0.0 };
        let (k, _) = c.gains::<R>();
        (0..K).map(|i| 0.5 * self.grasp_error(s, i).component_mul(&k).dot(&self.grasp_error(s, i))).sum()
    }

    /// The fastest rate of the grasp modes at `s` (1/s): the largest of ω = √λ_max(K^½ A K^½) and
    /// λ_max(C^½ A C^½), A the grasps' mobility (A_ij = δ_ij J_i M_i⁻¹ J_iᵀ + J_oi M_o⁻¹ J_ojᵀ, how
    /// a unit wrench at grasp j moves the relative motion at grasp i). An eigenvalue of the
    /// grasp modes, −c/2 ± √(c²/4 − ω²), is at most this in size. `None` on a rigid plant or a
    /// singular mass matrix.
    pub fn fastest_grasp_rate(&self, s: &ChainState<N, K>) -> Option<f64> {
        let c = self.compliance?;
        let (k, damp) = c.gains::<R>();
        let (mo, _) = self.object_terms(s);
        let mo_inv = mo.try_inverse()?;
        let mut a = DMatrix::<f64>::zeros(K * R, K * R);
        let jo: [SMatrix<f64, R, R>; K] = std::array::from_fn(|i| object_jacobian::<R>(&self.lever(i, s)));
        for i in 0..K {
            let d = self.robots[i].chain.dynamics(&s.q[i], &s.qd[i]);
            let ji = task_jacobian::<R, N>(&d.jacobian);
            let own = ji * d.mass.try_inverse()? * ji.transpose();
            for j in 0..K {
                let mut block = jo[i] * mo_inv * jo[j].transpose();
                if i == j {
                    block += own;
                }
                a.view_mut((i * R, j * R), (R, R)).copy_from(&block);
            }
        }
        let scaled = |g: &SVector<f64, R>| {
            let root = DVector::from_fn(K * R, |r, _| g[r % R].sqrt());
            let m = DMatrix::from_fn(K * R, K * R, |r, col| root[r] * a[(r, col)] * root[col]);
            m.symmetric_eigenvalues().max()
        };
        Some(scaled(&k).sqrt().max(scaled(&damp)))
    }
}
