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
//! The object's orientation is a rotation matrix, integrated through the exponential map.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Rotation3, SMatrix, SVector, Vector3};
use tacit_controllers::manip::arms::{
    block_diagonal_rows, object_jacobian_rows, select, select_rows, stack, task_rows,
};
use tacit_controllers::manip::chain::{Chain, Dynamics, Ldlt};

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
    /// Baumgarte rate α (1/s).
    pub baumgarte_per_s: f64,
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

/// One robot's terms of the constrained dynamics at an instant.
struct RobotTerms<const R: usize, const N: usize> {
    m: SMatrix<f64, N, N>,
    /// C q̇ + G.
    h: SVector<f64, N>,
    ji: SMatrix<f64, R, N>,
    joi: SMatrix<f64, R, R>,
    /// The grasp row's right-hand side: −J̇ q̇ + J̇_o ṗ_o − 2αė − α²e.
    c: SVector<f64, R>,
}

/// One robot's grasp row at an instant ([`ClosedChain::grasp_row`]).
struct GraspRow<const R: usize, const N: usize> {
    ji: SMatrix<f64, R, N>,
    /// l_i in world axes.
    lever: Vector3<f64>,
    /// −J̇_i q̇_i + J̇_oi ṗ_o − 2αė − α²e.
    c: SVector<f64, R>,
    /// The grasp error e_i ([`ClosedChain::grasp_error`]).
    e: SVector<f64, R>,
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

/// One robot's part of a [`Factored`] state, in the object-frame form of its grasp row: with
/// P_i = J_oi⁻¹ (J_oi with the lever reversed), Ĵ_i = P_i J_i and F̂_i = J_oiᵀ F_i the grasp rows
/// read Ĵ_i q̈_i − ẍ_o = P_i c_i, and J_iᵀF_i = Ĵ_iᵀF̂_i ([`ClosedChain::factor`]).
#[derive(Clone, Debug)]
struct FactoredRobot<const R: usize, const N: usize> {
    chol: Ldlt<f64, N>,
    /// A_i = Ĵ_i M_i⁻¹ Ĵ_iᵀ.
    own: SMatrix<f64, R, R>,
    h: SVector<f64, N>,
    /// W_i = Ĵ_i L_i⁻ᵀ (M_i = L_i D_i L_iᵀ): Ĵ_i M_i⁻¹ b = W_i D_i⁻¹ L_i⁻¹ b and
    /// M_i⁻¹ Ĵ_iᵀ F = L_i⁻ᵀ D_i⁻¹ W_iᵀ F.
    w: SMatrix<f64, R, N>,
    /// P_iᵀ, which turns F̂_i back into the wrench F_i.
    pt: SMatrix<f64, R, R>,
    /// P_i c_i + M_o⁻¹ b_o: the grasp row's right-hand side before the torques.
    r_free: SVector<f64, R>,
    /// K ≠ 2 only: the Cholesky factor of A_i, and A_i⁻¹.
    own_chol: Option<(nalgebra::Cholesky<f64, nalgebra::Const<R>>, SMatrix<f64, R, R>)>,
}

/// How the grasp system S F̂ = r̂ is solved (S_ij = δ_ij A_i + M_o⁻¹): the pair's Schur
/// complement, or Woodbury for K ≠ 2.
#[derive(Clone, Debug)]
enum Coupling<const R: usize> {
    Pair {
        s11: Ldlt<f64, R>,
        s11_inv_s12: SMatrix<f64, R, R>,
        s12: SMatrix<f64, R, R>,
        schur: Ldlt<f64, R>,
    },
    /// The capacitance matrix M_o + Σ_i A_i⁻¹, factorised.
    Team {
        cap: nalgebra::Cholesky<f64, nalgebra::Const<R>>,
    },
}

/// The constrained dynamics at one state, factorised ([`ClosedChain::factor`]): solving it for a
/// torque is then a few back-substitutions ([`Factored::solve`]).
#[derive(Clone, Debug)]
pub struct Factored<const R: usize, const N: usize, const K: usize = 2> {
    robots: [FactoredRobot<R, N>; K],
    mo_inv: SMatrix<f64, R, R>,
    xo_free: SVector<f64, R>,
    coupling: Coupling<R>,
    /// The largest grasp error |e_i| (any robot, any task row) at the state.
    grasp_error: f64,
    /// The chain's dynamics pass, one robot at a time ([`ClosedChain::factor_into`]'s work space).
    work: Dynamics<f64, N>,
}

impl<const R: usize, const N: usize, const K: usize> Factored<R, N, K> {
    /// The largest grasp error |e_i| at the factorised state, what [`ClosedChain::grasp_error`]
    /// gives there (the same kinematics, computed once).
    pub fn grasp_error(&self) -> f64 {
        self.grasp_error
    }

    /// All zeros: a work space for [`ClosedChain::factor_into`], which overwrites all of it. Boxed,
    /// so that the callers that keep one move a pointer, not the few kilobytes of the factorisation.
    pub fn zeroed() -> Box<Self> {
        let robot = || FactoredRobot {
            chol: Ldlt::zeroed(),
            own: SMatrix::zeros(),
            h: SVector::zeros(),
            w: SMatrix::zeros(),
            pt: SMatrix::zeros(),
            r_free: SVector::zeros(),
            own_chol: None,
        };
        Box::new(Factored {
            robots: std::array::from_fn(|_| robot()),
            mo_inv: SMatrix::zeros(),
            xo_free: SVector::zeros(),
            coupling: Coupling::Pair {
                s11: Ldlt::zeroed(),
                s11_inv_s12: SMatrix::zeros(),
                s12: SMatrix::zeros(),
                schur: Ldlt::zeroed(),
            },
            grasp_error: 0.0,
            work: Dynamics::zeroed(),
        })
    }

    /// The accelerations and wrenches under joint torques `tau`.
    pub fn solve(&self, tau: &[SVector<f64, N>; K]) -> Option<Solved<R, N, K>> {
        let rb = &self.robots;
        // y_i = L_i⁻¹(τ_i − h_i); Ĵ_i M_i⁻¹(τ_i − h_i) = W_i D_i⁻¹ y_i.
        let y: [SVector<f64, N>; K] = std::array::from_fn(|i| rb[i].chol.forward(&(tau[i] - rb[i].h)));
        let r: [SVector<f64, R>; K] =
            std::array::from_fn(|i| rb[i].r_free - rb[i].w * y[i].component_mul(rb[i].chol.inv_d()));
        let f_hat: [SVector<f64, R>; K] = match &self.coupling {
            Coupling::Pair { s11, s11_inv_s12, s12, schur } => {
                let (r1, r2) = (r[0], r[K - 1]);
                let s11_inv_r1 = s11.solve(&r1);
                let f2 = schur.solve(&(r2 - s12.transpose() * s11_inv_r1));
                let f1 = s11_inv_r1 - s11_inv_s12 * f2;
                std::array::from_fn(|i| if i == 0 { f1 } else { f2 })
            }
            // S⁻¹r = D⁻¹r − D⁻¹U C⁻¹ Uᵀ D⁻¹ r, D = diag(A_i), U = [1; …; 1], C = M_o + Σ A_i⁻¹
            // (Woodbury).
            Coupling::Team { cap } => {
                let mut y: [SVector<f64, R>; K] = [SVector::zeros(); K];
                let mut sum_y = SVector::<f64, R>::zeros();
                for ((yi, ri), rob) in y.iter_mut().zip(&r).zip(rb) {
                    let (chol, _) = rob.own_chol.as_ref()?;
                    *yi = chol.solve(ri);
                    sum_y += *yi;
                }
                let z = cap.solve(&sum_y);
                std::array::from_fn(|i| y[i] - rb[i].own_chol.as_ref().map_or(SMatrix::zeros(), |o| o.1) * z)
            }
        };
        // q̈_i = M_i⁻¹(τ_i − h_i + Ĵ_iᵀF̂_i) = L_i⁻ᵀ D_i⁻¹ (y_i + W_iᵀF̂_i): one backward substitution
        // here costs less than keeping M_i⁻¹Ĵ_iᵀ (R of them at every factorisation).
        let qdd = std::array::from_fn(|i| rb[i].chol.backward(&(y[i] + rb[i].w.transpose() * f_hat[i])));
        let pushed = f_hat.iter().fold(SVector::<f64, R>::zeros(), |acc, f| acc + f);
        let xdd = self.xo_free - self.mo_inv * pushed;
        let wrench = std::array::from_fn(|i| rb[i].pt * f_hat[i]);
        Some(Solved { qdd, xdd, wrench })
    }
}

/// Accelerations and grasp wrenches at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solved<const R: usize, const N: usize, const K: usize = 2> {
    pub qdd: [SVector<f64, N>; K],
    /// Object acceleration in task rows.
    pub xdd: SVector<f64, R>,
    /// The wrench the object exerts on each robot's end effector, task rows, world axes.
    pub wrench: [SVector<f64, R>; K],
}

/// Puts task-row values back into a 6-vector (zeros elsewhere).
pub fn expand<const R: usize>(x: &SVector<f64, R>) -> SVector<f64, 6> {
    let mut full = SVector::<f64, 6>::zeros();
    for (k, &r) in task_rows::<R>().iter().enumerate() {
        full[r] = x[k];
    }
    full
}

/// The rotation vector of `m` (log map), robust at the identity, where rounding can push the
/// trace past 3 (angles near π, where the axis is ill-posed, do not occur in these scenarios).
///
/// (B3's follower starts where the inverse kinematics ([`place`]) ends from a guess far from any
/// solution, and that end moves with the last bits of this function: an atan2 form tried here put
/// the follower's base yaw at 1.53 rad instead of 3.07 rad. So it stays as it is.)
pub fn rotation_vector(m: &Matrix3<f64>) -> Vector3<f64> {
    let c = ((m.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let angle = c.acos();
    let axis2 = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]);
    // angle / (2 sin angle) → 1/2 + angle²/12 near zero.
    let k = if angle < 1e-4 { 0.5 + angle * angle / 12.0 } else { angle / (2.0 * angle.sin()) };
    axis2 * k
}

/// The task rows of a 6 × N geometric Jacobian.
pub fn task_jacobian<const R: usize, const N: usize>(full: &SMatrix<f64, 6, N>) -> SMatrix<f64, R, N> {
    select_rows(full)
}

/// J_oi of (3.3) for the world-axes lever `l`, task rows and columns.
pub fn object_jacobian<const R: usize>(l: &Vector3<f64>) -> SMatrix<f64, R, R> {
    object_jacobian_rows(l)
}

/// An end effector's pose as (position; rotation vector) in world axes.
pub fn ee_pose<const N: usize>(c: &Chain<f64, N>, q: &SVector<f64, N>) -> (Vector3<f64>, Matrix3<f64>) {
    let f = c.kinematics(q).frames[N - 1];
    (f.pos, f.rot)
}

/// The pose error (p − p_t; rotation vector of R R_tᵀ), task rows.
pub fn pose_error<const R: usize>(
    p: &Vector3<f64>,
    r: &Matrix3<f64>,
    pt: &Vector3<f64>,
    rt: &Matrix3<f64>,
) -> SVector<f64, R> {
    select(&stack(&(p - pt), &rotation_vector(&(r * rt.transpose()))))
}

impl<const R: usize, const N: usize, const K: usize> ClosedChain<R, N, K> {
    /// l_i in world axes.
    pub fn lever(&self, i: usize, s: &ChainState<N, K>) -> Vector3<f64> {
        s.rot * self.robots[i].grasp
    }

    /// Where robot i's end effector must be for the object at (p, R): (p + R l_i, R R_g).
    pub fn grasp_pose(&self, i: usize, p: &Vector3<f64>, rot: &Matrix3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        (p + rot * self.robots[i].grasp, rot * self.robots[i].grasp_rot)
    }

    /// The grasp error e_i, task rows.
    pub fn grasp_error(&self, s: &ChainState<N, K>, i: usize) -> SVector<f64, R> {
        let (p, r) = ee_pose(&self.robots[i].chain, &s.q[i]);
        self.grasp_error_at(&p, &r, s, i)
    }

    /// [`Self::grasp_error`] from robot i's end-effector position and orientation, already computed.
    fn grasp_error_at(&self, p: &Vector3<f64>, r: &Matrix3<f64>, s: &ChainState<N, K>, i: usize) -> SVector<f64, R> {
        let (pt, rt) = self.grasp_pose(i, &s.p, &s.rot);
        pose_error(p, r, &pt, &rt)
    }

    /// The object's pose in task coordinates: planar (x, y, yaw), spatial (p; rotation vector).
    pub fn object_pose(&self, s: &ChainState<N, K>) -> SVector<f64, R> {
        let orient =
            if R == 3 { Vector3::new(0.0, 0.0, s.rot[(1, 0)].atan2(s.rot[(0, 0)])) } else { rotation_vector(&s.rot) };
        select(&stack(&s.p, &orient))
    }

    /// The object's twist (v; ω), task rows.
    pub fn object_twist(&self, s: &ChainState<N, K>) -> SVector<f64, R> {
        select(&stack(&s.v, &s.w))
    }

    fn object_inertia_world(&self, rot: &Matrix3<f64>) -> Matrix3<f64> {
        rot * Matrix3::from_diagonal(&self.object_inertia_kgm2) * rot.transpose()
    }

    /// Solves the constrained dynamics for joint torques `tau`, with [`Self::solver`].
    pub fn solve(&self, s: &ChainState<N, K>, tau: &[SVector<f64, N>; K]) -> Option<Solved<R, N, K>> {
        self.solve_with(self.factor(s).as_deref(), s, tau)
    }

    /// [`Self::solve`] with the state's factorisation ([`Self::factor`]) at hand: only the parts that
    /// depend on `tau` are computed. Without it (or with [`KktSolver::Dense`]) the dense solve.
    pub fn solve_with(
        &self,
        factored: Option<&Factored<R, N, K>>,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
    ) -> Option<Solved<R, N, K>> {
        let sol = match (self.solver, factored) {
            (KktSolver::Structured, Some(f)) => f.solve(tau),
            _ => self.solve_dense(s, tau),
        }?;
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let ok = sol.qdd.iter().all(|q| finite(q.as_slice()))
            && finite(sol.xdd.as_slice())
            && sol.wrench.iter().all(|w| finite(w.as_slice()));
        ok.then_some(sol)
    }

    /// The object's mass matrix and its right-hand side −(C_o ṗ_o + G_o) (3.8), task rows.
    fn object_terms(&self, s: &ChainState<N, K>) -> (SMatrix<f64, R, R>, SVector<f64, R>) {
        let i_w = self.object_inertia_world(&s.rot);
        let mo: SMatrix<f64, R, R> = block_diagonal_rows(&(Matrix3::identity() * self.object_mass_kg), &i_w);
        let bias_o = select::<f64, R>(&stack(&(-self.gravity * self.object_mass_kg), &s.w.cross(&(i_w * s.w))));
        (mo, -bias_o)
    }

    /// Robot i's grasp row from its dynamics pass `d` at `s`: J_i (task rows), the lever l_i (world
    /// axes), the right-hand side c_i = −J̇_i q̇_i + J̇_oi ṗ_o − 2αė − α²e and the grasp error e_i.
    fn grasp_row(&self, i: usize, s: &ChainState<N, K>, d: &Dynamics<f64, N>) -> GraspRow<R, N> {
        let alpha = self.baumgarte_per_s;
        let ji = task_jacobian::<R, N>(&d.jacobian);
        let l = self.lever(i, s);
        // From the Newton–Euler pass at q̈ = 0: the bias J̇ q̇ (gravity taken back out).
        let jd_qd = select::<f64, R>(&d.bias);
        let joid_xd = select::<f64, R>(&stack(&s.w.cross(&s.w.cross(&l)), &Vector3::zeros()));
        let ee = &d.kin.frames[N - 1];
        let e = self.grasp_error_at(&ee.pos, &ee.rot, s, i);
        // J_oi ṗ_o: the grasp point's velocity v + ω × l, and ω.
        let (v, w) = (s.v, s.w);
        let grasp_twist = select::<f64, R>(&stack(&(v + w.cross(&l)), &w));
        let e_dot = ji * s.qd[i] - grasp_twist;
        GraspRow { ji, lever: l, c: -jd_qd + joid_xd - e_dot * (2.0 * alpha) - e * (alpha * alpha), e }
    }

    /// The object's terms ([`Self::object_terms`]) and each robot's terms (3.5) with its grasp row,
    /// by value: the dense solve's.
    fn terms(&self, s: &ChainState<N, K>) -> (SMatrix<f64, R, R>, SVector<f64, R>, [RobotTerms<R, N>; K]) {
        let (mo, bo) = self.object_terms(s);
        let robot = |i: usize| {
            // One pass over the chain: its frames, J, M (composite rigid bodies), and from one
            // Newton–Euler pass h = C q̇ + G and, with q̈ = 0, the bias J̇ q̇.
            let d = self.robots[i].chain.dynamics(&s.q[i], &s.qd[i]);
            let GraspRow { ji, lever, c, .. } = self.grasp_row(i, s, &d);
            RobotTerms { m: d.mass, h: d.h, ji, joi: object_jacobian::<R>(&lever), c }
        };
        (mo, bo, std::array::from_fn(robot))
    }

    /// The structured factorisation of the constrained dynamics at `s` ([`KktSolver::Structured`]):
    /// everything but the torques. `None` with [`KktSolver::Dense`], or where an LDLᵀ fails (a
    /// singular arm; `solve` then takes the dense LU).
    ///
    /// In the object-frame form (P_i = J_oi⁻¹, Ĵ_i = P_i J_i, F̂_i = J_oiᵀF_i, see [`FactoredRobot`]),
    /// q̈_i = M_i⁻¹(τ_i − h_i + Ĵ_iᵀF̂_i) and ẍ_o = M_o⁻¹(b_o − Σ F̂_i), so the grasp rows become
    /// S F̂ = r̂ with S_ij = δ_ij Ĵ_i M_i⁻¹ Ĵ_iᵀ + M_o⁻¹ (the object couples every pair through M_o⁻¹
    /// alone) and r̂_i = P_i c_i + M_o⁻¹ b_o − Ĵ_i M_i⁻¹(τ_i − h_i); then F_i = P_iᵀ F̂_i.
    pub fn factor(&self, s: &ChainState<N, K>) -> Option<Box<Factored<R, N, K>>> {
        let mut f = Factored::zeroed();
        self.factor_into(s, &mut f).then_some(f)
    }

    /// [`Self::factor`] into `f`, all of it overwritten, with nothing built on the stack and moved:
    /// false where `factor` gives `None` (and `f` is then unusable).
    pub fn factor_into(&self, s: &ChainState<N, K>, f: &mut Factored<R, N, K>) -> bool {
        if self.solver == KktSolver::Dense {
            return false;
        }
        let (mo, bo) = self.object_terms(s);
        f.mo_inv = if R == 6 {
            // M_o is block-diagonal, m 1 and R diag(I) Rᵀ: its inverse in closed form.
            let inv_i = Matrix3::from_diagonal(&self.object_inertia_kgm2.map(|v| 1.0 / v));
            block_diagonal_rows(&(Matrix3::identity() / self.object_mass_kg), &(s.rot * inv_i * s.rot.transpose()))
        } else {
            let Some(mo_ldlt) = Ldlt::new(&mo) else { return false };
            mo_ldlt.inverse()
        };
        f.xo_free = f.mo_inv * bo;
        let Factored { robots, work, xo_free, grasp_error, .. } = f;
        *grasp_error = 0.0;
        for (i, rob) in robots.iter_mut().enumerate() {
            self.robots[i].chain.update_dynamics(&s.q[i], &s.qd[i], work);
            let GraspRow { ji, lever, c, e } = self.grasp_row(i, s, work);
            *grasp_error = grasp_error.max(e.abs().max());
            if !rob.chol.factor(&work.mass) {
                return false;
            }
            // P_i = J_oi⁻¹ is J_oi with the lever reversed.
            let p = object_jacobian::<R>(&-lever);
            let j_hat = to_object_rows(&lever, &ji);
            // A_i = Ĵ M⁻¹ Ĵᵀ = W D⁻¹ Wᵀ: one forward substitution.
            rob.w = rob.chol.forward_rows(&j_hat);
            rob.own = rob.chol.gram(&rob.w);
            rob.h = work.h;
            rob.pt = p.transpose();
            rob.r_free = p * c + *xo_free;
            if K != 2 {
                let Some(ch) = rob.own.cholesky() else { return false };
                let inv = ch.inverse();
                rob.own_chol = Some((ch, inv));
            }
        }
        let rb = &f.robots;
        if K == 2 {
            let (r0, r1) = (&rb[0], &rb[K - 1]);
            // S11 = A_1 + M_o⁻¹, S12 = M_o⁻¹, S22 = A_2 + M_o⁻¹: symmetric positive definite (M_i and
            // M_o are, and the grasp Jacobians have full row rank away from singular arms). F̂_1
            // through S11's LDLᵀ, F̂_2 from the Schur complement.
            // Factorised in place: the pair's blocks, which `Factored::zeroed` made (only K ≠ 2 sets
            // `Team`), are rewritten, not built and moved.
            let Coupling::Pair { s11, s11_inv_s12, s12, schur } = &mut f.coupling else { return false };
            *s12 = f.mo_inv;
            if !s11.factor(&(r0.own + *s12)) {
                return false;
            }
            *s11_inv_s12 = s11.solve(s12);
            if !schur.factor(&(r1.own + *s12 - *s12 * *s11_inv_s12)) {
                return false;
            }
        } else {
            // C = M_o + Σ_i A_i⁻¹: symmetric positive definite.
            let mut cap = mo;
            for r in rb {
                cap += r.own_chol.as_ref().map_or(SMatrix::zeros(), |o| o.1);
            }
            let Some(cap) = cap.cholesky() else { return false };
            f.coupling = Coupling::Team { cap };
        }
        true
    }

    /// [`Self::solve`] with `scratch` as the factorisation's work space (see [`Self::factor_into`]).
    pub fn solve_in(
        &self,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
        scratch: &mut Factored<R, N, K>,
    ) -> Option<Solved<R, N, K>> {
        let ok = self.factor_into(s, scratch);
        self.solve_with(ok.then_some(&*scratch), s, tau)
    }

    /// [`KktSolver::Dense`]: the whole system, assembled and LU-factorised.
    fn solve_dense(&self, s: &ChainState<N, K>, tau: &[SVector<f64, N>; K]) -> Option<Solved<R, N, K>> {
        let (mo, bo, robots) = self.terms(s);
        let n = K * N + (K + 1) * R;
        let mut a = DMatrix::<f64>::zeros(n, n);
        let mut b = DVector::<f64>::zeros(n);
        let xo = K * N;
        a.view_mut((xo, xo), (R, R)).copy_from(&mo);
        b.rows_mut(xo, R).copy_from(&bo);
        for (i, t) in robots.iter().enumerate() {
            let (r, f) = (i * N, xo + R + R * i);
            a.view_mut((r, r), (N, N)).copy_from(&t.m);
            a.view_mut((r, f), (N, R)).copy_from(&(-t.ji.transpose()));
            a.view_mut((xo, f), (R, R)).copy_from(&t.joi.transpose());
            a.view_mut((f, r), (R, N)).copy_from(&t.ji);
            a.view_mut((f, xo), (R, R)).copy_from(&(-t.joi));
            b.rows_mut(r, N).copy_from(&(tau[i] - t.h));
            b.rows_mut(f, R).copy_from(&t.c);
        }
        let sol = a.lu().solve(&b)?;
        let part = |at: usize| SVector::<f64, N>::from_fn(|k, _| sol[at + k]);
        let task = |at: usize| SVector::<f64, R>::from_fn(|k, _| sol[at + k]);
        Some(Solved {
            qdd: std::array::from_fn(|i| part(i * N)),
            xdd: task(xo),
            wrench: std::array::from_fn(|i| task(xo + R + R * i)),
        })
    }

    /// Kinetic energy of robots and object.
    pub fn kinetic_energy(&self, s: &ChainState<N, K>) -> f64 {
        let i_w = self.object_inertia_world(&s.rot);
        let mut e = 0.5 * (self.object_mass_kg * s.v.norm_squared() + s.w.dot(&(i_w * s.w)));
        for (i, holder) in self.robots.iter().enumerate() {
            e += 0.5 * s.qd[i].dot(&(holder.chain.mass_matrix(&s.q[i]) * s.qd[i]));
        }
        e
    }

    /// Potential energy of robots and object in gravity.
    pub fn potential_energy(&self, s: &ChainState<N, K>) -> f64 {
        let mut e = -self.object_mass_kg * self.gravity.dot(&s.p);
        for (i, holder) in self.robots.iter().enumerate() {
            e += holder.chain.potential_energy(&s.q[i]);
        }
        e
    }

    /// One step of `h` seconds under constant joint torques, with [`Self::integrator`]. The
    /// orientation is carried as a rotation vector δ relative to the step's start, R = exp(δ) R₀
    /// with δ̇ = ω (exact for a fixed rotation axis, second order otherwise).
    pub fn step(&self, s: &ChainState<N, K>, tau: &[SVector<f64, N>; K], h: f64) -> Option<ChainState<N, K>> {
        let mut scratch = Factored::zeroed();
        let start = self.solve_in(s, tau, &mut scratch)?;
        self.step_from(s, tau, h, &start, &mut scratch)
    }

    /// [`Self::step`] with the solution at its start already at hand (its accelerations are k₁), so
    /// a caller that needed it anyway does not solve the same system twice; each stage's
    /// factorisation is made in `scratch`.
    pub fn step_from(
        &self,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
        h: f64,
        start: &Solved<R, N, K>,
        scratch: &mut Factored<R, N, K>,
    ) -> Option<ChainState<N, K>> {
        #[derive(Clone, Copy)]
        struct Y<const N: usize, const K: usize> {
            q: [SVector<f64, N>; K],
            qd: [SVector<f64, N>; K],
            p: Vector3<f64>,
            delta: Vector3<f64>,
            v: Vector3<f64>,
            w: Vector3<f64>,
        }
        let r0 = s.rot;
        let to_state = |y: &Y<N, K>| ChainState {
            q: y.q,
            qd: y.qd,
            p: y.p,
            rot: *Rotation3::new(y.delta).matrix() * r0,
            v: y.v,
            w: y.w,
        };
        let rate = |y: &Y<N, K>, d: &Solved<R, N, K>| -> Y<N, K> {
            let acc = expand(&d.xdd);
            Y {
                q: y.qd,
                qd: d.qdd,
                p: y.v,
                delta: y.w,
                v: Vector3::new(acc[0], acc[1], acc[2]),
                w: Vector3::new(acc[3], acc[4], acc[5]),
            }
        };
        let mut deriv = |y: &Y<N, K>| -> Option<Y<N, K>> { Some(rate(y, &self.solve_in(&to_state(y), tau, scratch)?)) };
        let add = |y: &Y<N, K>, d: &Y<N, K>, k: f64| Y {
            q: std::array::from_fn(|i| y.q[i] + d.q[i] * k),
            qd: std::array::from_fn(|i| y.qd[i] + d.qd[i] * k),
            p: y.p + d.p * k,
            delta: y.delta + d.delta * k,
            v: y.v + d.v * k,
            w: y.w + d.w * k,
        };
        let y0 = Y { q: s.q, qd: s.qd, p: s.p, delta: Vector3::zeros(), v: s.v, w: s.w };
        // At the start δ = 0, so to_state(y0) is `s` exactly: k₁ is `start`'s.
        let k1 = rate(&y0, start);
        let k2 = deriv(&add(&y0, &k1, h / 2.0))?;
        let mut out = y0;
        match self.integrator {
            Integrator::Rk4 => {
                let k3 = deriv(&add(&y0, &k2, h / 2.0))?;
                let k4 = deriv(&add(&y0, &k3, h))?;
                for (k, w) in [(&k1, 1.0), (&k2, 2.0), (&k3, 2.0), (&k4, 1.0)] {
                    out = add(&out, k, h * w / 6.0);
                }
            }
            Integrator::Rk3 => {
                let k3 = deriv(&add(&y0, &k2, h * 0.75))?;
                for (k, w) in [(&k1, 2.0), (&k2, 3.0), (&k3, 4.0)] {
                    out = add(&out, k, h * w / 9.0);
                }
            }
        }
        Some(to_state(&out))
    }
}

/// The plant over control periods under held commands: the factorisation at the last sample (which
/// does not depend on the torques, so the period's first solve reuses it) and the work spaces of the
/// integrator's stages, kept between periods.
pub struct Periods<const R: usize, const N: usize, const K: usize = 2> {
    /// The factorisation at the sample, when it was made (else the dense solve is taken).
    at_sample: Option<Box<Factored<R, N, K>>>,
    /// The next sample's factorisation, made before it is known that the period ended well.
    spare: Box<Factored<R, N, K>>,
    stage: Box<Factored<R, N, K>>,
}

impl<const R: usize, const N: usize, const K: usize> Periods<R, N, K> {
    /// From the sample state `s`.
    pub fn new(plant: &ClosedChain<R, N, K>, s: &ChainState<N, K>) -> Self {
        Periods { at_sample: plant.factor(s), spare: Factored::zeroed(), stage: Factored::zeroed() }
    }

    /// The largest grasp error |e_i| at the sample `s` (any robot, any task row): the sample's
    /// factorisation has it, else it is computed.
    pub fn grasp_error(&self, plant: &ClosedChain<R, N, K>, s: &ChainState<N, K>) -> f64 {
        match &self.at_sample {
            Some(f) => f.grasp_error(),
            None => (0..K).map(|i| plant.grasp_error(s, i).abs().max()).fold(0.0, f64::max),
        }
    }

    /// The solution at the sample `s` under `tau`, from the sample's factorisation.
    pub fn at_sample(
        &self,
        plant: &ClosedChain<R, N, K>,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
    ) -> Option<Solved<R, N, K>> {
        plant.solve_with(self.at_sample.as_deref(), s, tau)
    }

    /// One period from the sample `s` under `tau` held, in `substeps` steps of `h`, from the
    /// solution at the sample `start` ([`Self::at_sample`]): the next sample's state and its
    /// solution under the same `tau` (what the wrists read there), whose factorisation the next
    /// period's [`Self::at_sample`] reuses. `None` where a solve has no finite solution.
    pub fn advance(
        &mut self,
        plant: &ClosedChain<R, N, K>,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
        (h, substeps): (f64, u32),
        start: &Solved<R, N, K>,
    ) -> Option<(ChainState<N, K>, Solved<R, N, K>)> {
        let mut next = plant.step_from(s, tau, h, start, &mut self.stage)?;
        for _ in 1..substeps {
            let first = plant.solve_in(&next, tau, &mut self.stage)?;
            next = plant.step_from(&next, tau, h, &first, &mut self.stage)?;
        }
        let ok = plant.factor_into(&next, &mut self.spare);
        let read = plant.solve_with(ok.then_some(&*self.spare), &next, tau)?;
        if ok {
            match self.at_sample.as_mut() {
                Some(f) => std::mem::swap(f, &mut self.spare),
                None => self.at_sample = Some(std::mem::replace(&mut self.spare, Factored::zeroed())),
            }
        } else {
            self.at_sample = None;
        }
        Some((next, read))
    }
}

/// P J for P = J_oi⁻¹ (J_oi of the reversed lever, (3.3)): each column's translational rows gain
/// l × ω of its angular rows, and nothing else changes.
fn to_object_rows<const R: usize, const N: usize>(lever: &Vector3<f64>, j: &SMatrix<f64, R, N>) -> SMatrix<f64, R, N> {
    let mut out = *j;
    for c in 0..N {
        let full = expand(&j.fixed_view::<R, 1>(0, c).into_owned());
        let (v, w) = (Vector3::new(full[0], full[1], full[2]), Vector3::new(full[3], full[4], full[5]));
        out.set_column(c, &select(&stack(&(v + lever.cross(&w)), &w)));
    }
    out
}

/// Solves a chain's joints for an end-effector pose by damped least squares from `guess`, in the
/// task rows. `None` if it does not converge to 1e-12.
pub fn place<const R: usize, const N: usize>(
    c: &Chain<f64, N>,
    target: &(Vector3<f64>, Matrix3<f64>),
    guess: &SVector<f64, N>,
) -> Option<SVector<f64, N>> {
    let mut q = *guess;
    for _ in 0..500 {
        let (p, r) = ee_pose(c, &q);
        let e = pose_error::<R>(&p, &r, &target.0, &target.1);
        if e.norm() < 1e-12 {
            return Some(q);
        }
        let j = task_jacobian::<R, N>(&c.jacobian(&q));
        let jjt = j * j.transpose() + SMatrix::<f64, R, R>::identity() * 1e-6;
        q -= j.transpose() * jjt.try_inverse()? * e;
    }
    None
}

/// The homogeneous transform from its top three rows (row-major).
pub fn base_transform(b: &[f32; 12]) -> Matrix4<f64> {
    let v = |k: usize| b[k] as f64;
    Matrix4::new(v(0), v(1), v(2), v(3), v(4), v(5), v(6), v(7), v(8), v(9), v(10), v(11), 0.0, 0.0, 0.0, 1.0)
}
