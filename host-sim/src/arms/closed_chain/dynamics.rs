//! The constrained dynamics of the closed chain: each robot's terms and grasp row, the factorised
//! system ([`Factored`]) and its solve for the accelerations and grasp wrenches ([`Solved`]).

use super::*;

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

impl<const R: usize, const N: usize, const K: usize> ClosedChain<R, N, K> {
    /// Solves the constrained dynamics for joint torques `tau`, with [`Self::solver`].
    pub fn solve(&self, s: &ChainState<N, K>, tau: &[SVector<f64, N>; K]) -> Option<Solved<R, N, K>> {
        self.solve_with(self.factor(s).as_deref(), s, tau)
    }

    /// [`Self::solve`] with the state's factorisation ([`Self::factor`]) at hand: only the parts that
    /// depend on `tau` are computed. Without it (or with [`KktSolver::Dense`]) the dense solve; with
    /// compliant grasps the free-body dynamics ([`GraspCompliance`]).
    pub fn solve_with(
        &self,
        factored: Option<&Factored<R, N, K>>,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
    ) -> Option<Solved<R, N, K>> {
        let sol = match (self.compliance, self.solver, factored) {
            (Some(c), _, _) => self.solve_compliant(&c, s, tau),
            (None, KktSolver::Structured, Some(f)) => f.solve(tau),
            _ => self.solve_dense(s, tau),
        }?;
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let ok = sol.qdd.iter().all(|q| finite(q.as_slice()))
            && finite(sol.xdd.as_slice())
            && sol.wrench.iter().all(|w| finite(w.as_slice()));
        ok.then_some(sol)
    }

    /// The object's mass matrix and its right-hand side −(C_o ṗ_o + G_o) (3.8), task rows.
    pub(super) fn object_terms(&self, s: &ChainState<N, K>) -> (SMatrix<f64, R, R>, SVector<f64, R>) {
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
    /// everything but the torques. `None` with [`KktSolver::Dense`] or compliant grasps, or where an LDLᵀ fails (a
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
        if self.solver == KktSolver::Dense || self.compliance.is_some() {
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
