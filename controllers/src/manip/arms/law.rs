//! The law both roles run each tick, on the model of [`super::Arm`]: the impedance relation
//! (3.10)–(3.14), the internal wrench through the grasp matrix (3.9), the torques with the null
//! space (3.6), and what the adaptive leader keeps for its impedance error (A.2)–(A.4); and the
//! command a tick's result becomes.

use super::{
    block_diagonal_rows, object_jacobian_rows, select, select_rows, stack, Arm, ArmCommand, ArmSensors, ObjectView,
    Work,
};
use crate::manip::chain::Ldlt;
use crate::manip::trajectory::Desired;
use crate::protocol::controller::Reply;
use crate::protocol::status::{flags, Mode, Status};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

impl<const R: usize, const N: usize> Arm<R, N> {
    /// The impedance law (3.10)–(3.14) and the torques (3.6) for the desired object trajectory `d`.
    /// Returns (τ, U), or `None` at a singular configuration.
    /// `load_kg`: the adaptive leader's c_l M̂_l of (A.4), in place of c_i M_o in the translational
    /// rows of (3.12); with it the result also keeps what the next tick's impedance error needs.
    pub(super) fn law(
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
}

/// What the law computed for one tick: the torques and U, and, for the adaptive leader, what it
/// keeps for the next tick's impedance error (A.2).
#[derive(Clone, Copy, Debug)]
pub(super) struct LawOut<const R: usize, const N: usize> {
    tau: SVector<f32, N>,
    u: SVector<f32, R>,
    pub(super) applied: Option<Applied<R>>,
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
pub(super) struct Applied<const R: usize> {
    /// V − p̈_cmd: the impedance error the command asked for.
    dv: SVector<f32, R>,
    /// φ of the last tick ([`regressor`]).
    pub(super) phi: SVector<f32, R>,
    /// The wrist wrench the command was computed with.
    wrench: SVector<f32, R>,
    /// J_oi⁻¹ Λ⁻¹ (Λ⁻¹ = J M⁻¹ Jᵀ): the object acceleration per unit change of the wrist wrench.
    gain: SMatrix<f32, R, R>,
}

/// z = p̈_o − p̈_cmd over the last period (A.2) in R coordinates: under U_{k−1} the end effector
/// accelerated by Λ⁻¹(U_{k−1} + F_k − J̄ᵀh) + J̇q̇ (3.5), that is by the acceleration U asked for plus
/// Λ⁻¹(F_k − F_{k−1}); mapped to the object by J_oi⁻¹, z = (V − p̈_cmd) + J_oi⁻¹Λ⁻¹(F_k − F_{k−1}).
pub(super) fn impedance_error<const R: usize>(a: &Applied<R>, wrench: &SVector<f32, R>) -> SVector<f32, R> {
    a.dv + a.gain * (wrench - a.wrench)
}

pub(super) fn finish<const R: usize, const N: usize>(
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

pub(super) fn not_configured<const R: usize, const N: usize>() -> ArmCommand<R, N> {
    ArmCommand::idle(Mode::Unconfigured, flags::NOT_CONFIGURED)
}
