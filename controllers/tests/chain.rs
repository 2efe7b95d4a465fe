//! The serial-chain model checked against independent computations: Lagrangian identities, finite
//! differences, and energy conservation along a simulated free motion.

use nalgebra::{Matrix3, SVector, Vector3};
use tacit_controllers::manip::chain::{Chain, Joint, Link};

const N: usize = 6;

/// One DH row `[a, α, d, θ]` with its mass, centre of mass and principal inertias.
fn link(joint: Joint, dh: [f64; 4], mass: f64, com: [f64; 3], i: [f64; 3]) -> Link<f64> {
    // A full (non-diagonal) inertia, to exercise every term.
    let inertia = Matrix3::new(i[0], 0.01, 0.002, 0.01, i[1], -0.003, 0.002, -0.003, i[2]);
    Link::from_dh(joint, dh, mass, Vector3::from(com), inertia)
}

/// A holonomic base (prismatic x, prismatic y, revolute yaw) carrying a 3-joint spatial arm.
fn robot(g: f64) -> Chain<f64, N> {
    use std::f64::consts::FRAC_PI_2;
    // Frame 0 turned so that z₀ is world x; row 1 turns z₁ onto world y; row 2 turns z₂ onto world z.
    let base = nalgebra::Matrix4::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    Chain {
        base,
        links: [
            link(Joint::Prismatic, [0.0, -FRAC_PI_2, 0.0, -FRAC_PI_2], 5.0, [0.0, 0.0, 0.0], [0.2, 0.2, 0.2]),
            link(Joint::Prismatic, [0.0, FRAC_PI_2, 0.0, -FRAC_PI_2], 5.0, [0.0, 0.0, 0.0], [0.2, 0.2, 0.2]),
            link(Joint::Revolute, [0.1, 0.0, 0.3, 0.0], 20.0, [-0.05, 0.0, -0.1], [0.6, 0.7, 0.9]),
            link(Joint::Revolute, [0.0, FRAC_PI_2, 0.2, 0.0], 3.0, [0.0, -0.02, 0.05], [0.05, 0.04, 0.03]),
            link(Joint::Revolute, [0.5, 0.0, 0.0, 0.0], 2.5, [-0.25, 0.0, 0.01], [0.02, 0.06, 0.06]),
            link(Joint::Revolute, [0.4, 0.0, 0.0, 0.0], 1.5, [-0.2, 0.01, 0.0], [0.01, 0.03, 0.03]),
        ],
        gravity: Vector3::new(0.0, 0.0, -g),
    }
}

fn sample(k: u32) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>) {
    let f = |i: usize, s: f64| ((k as f64 + 1.0) * 1.37 * (i as f64 + 1.0) * s).sin();
    (
        SVector::from_fn(|i, _| 0.8 * f(i, 1.0)),
        SVector::from_fn(|i, _| 1.5 * f(i, 2.3)),
        SVector::from_fn(|i, _| 2.0 * f(i, 0.7)),
    )
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let c = robot(9.81);
    for k in 0..50 {
        let (q, _, _) = sample(k);
        let m = c.mass_matrix(&q);
        assert!((m - m.transpose()).abs().max() < 1e-12, "not symmetric");
        assert!(m.cholesky().is_some(), "not positive definite at {q:?}");
    }
}

#[test]
fn newton_euler_agrees_with_the_jacobian_mass_matrix() {
    let c = robot(9.81);
    for k in 0..50 {
        let (q, _, qdd) = sample(k);
        let zero = SVector::zeros();
        let tau = c.inverse_dynamics(&q, &zero, &qdd, &Vector3::zeros());
        let mq = c.mass_matrix(&q) * qdd;
        assert!((tau - mq).abs().max() < 1e-9 * (1.0 + mq.abs().max()), "{tau:?} vs {mq:?}");
    }
}

#[test]
fn gravity_torque_is_the_gradient_of_potential_energy() {
    let c = robot(9.81);
    let h = 1e-6;
    for k in 0..30 {
        let (q, _, _) = sample(k);
        let g = c.gravity_torque(&q);
        for i in 0..N {
            let mut qp = q;
            let mut qm = q;
            qp[i] += h;
            qm[i] -= h;
            let fd = (c.potential_energy(&qp) - c.potential_energy(&qm)) / (2.0 * h);
            assert!((g[i] - fd).abs() < 1e-5 * (1.0 + fd.abs()), "joint {i}: G = {} vs dV/dq = {fd}", g[i]);
        }
    }
}

/// q̇ᵀ(Ṁ − 2C)q̇ = 0: the skew-symmetry identity of Lagrangian mechanics, with Ṁ by finite differences.
#[test]
fn coriolis_term_satisfies_the_skew_symmetry_identity() {
    let c = robot(0.0);
    let h = 1e-6;
    for k in 0..30 {
        let (q, qd, _) = sample(k);
        let m_dot = (c.mass_matrix(&(q + qd * h)) - c.mass_matrix(&(q - qd * h))) / (2.0 * h);
        let lhs = qd.dot(&(m_dot * qd));
        let rhs = 2.0 * qd.dot(&c.coriolis(&q, &qd));
        assert!((lhs - rhs).abs() < 1e-5 * (1.0 + lhs.abs()), "q̇ᵀṀq̇ = {lhs} vs 2q̇ᵀCq̇ = {rhs}");
    }
}

#[test]
fn jacobian_matches_finite_differences_of_forward_kinematics() {
    let c = robot(9.81);
    let h = 1e-7;
    for k in 0..30 {
        let (q, qd, _) = sample(k);
        let j = c.jacobian(&q);
        let p = |q: &SVector<f64, N>| c.forward(q).fixed_view::<3, 1>(0, 3).into_owned();
        let fd = (p(&(q + qd * h)) - p(&(q - qd * h))) / (2.0 * h);
        let jv = j.fixed_view::<3, N>(0, 0) * qd;
        assert!((fd - jv).abs().max() < 1e-6, "{fd:?} vs {jv:?}");
    }
}

/// Free motion without gravity conserves kinetic energy; with gravity, kinetic + potential.
#[test]
fn free_motion_conserves_energy() {
    for g in [0.0, 9.81] {
        let c = robot(g);
        let (mut q, mut qd, _) = sample(3);
        let energy =
            |q: &SVector<f64, N>, qd: &SVector<f64, N>| 0.5 * qd.dot(&(c.mass_matrix(q) * qd)) + c.potential_energy(q);
        let accel = |q: &SVector<f64, N>, qd: &SVector<f64, N>| {
            let rhs = -(c.coriolis(q, qd) + c.gravity_torque(q));
            c.mass_matrix(q).cholesky().unwrap().solve(&rhs)
        };
        let e0 = energy(&q, &qd);
        let dt = 1e-3;
        for _ in 0..1000 {
            let k1 = (qd, accel(&q, &qd));
            let k2 = (qd + k1.1 * (dt / 2.0), accel(&(q + k1.0 * (dt / 2.0)), &(qd + k1.1 * (dt / 2.0))));
            let k3 = (qd + k2.1 * (dt / 2.0), accel(&(q + k2.0 * (dt / 2.0)), &(qd + k2.1 * (dt / 2.0))));
            let k4 = (qd + k3.1 * dt, accel(&(q + k3.0 * dt), &(qd + k3.1 * dt)));
            q += (k1.0 + k2.0 * 2.0 + k3.0 * 2.0 + k4.0) * (dt / 6.0);
            qd += (k1.1 + k2.1 * 2.0 + k3.1 * 2.0 + k4.1) * (dt / 6.0);
        }
        let e1 = energy(&q, &qd);
        assert!((e1 - e0).abs() < 1e-6 * e0.abs().max(1.0), "g = {g}: energy {e0} → {e1}");
    }
}

/// The same model in f32, as the robot runs it, agrees with f64.
#[test]
fn f32_model_agrees_with_f64() {
    let c = robot(9.81);
    let c32 = Chain::<f32, N> {
        base: c.base.cast(),
        links: c.links.map(|l| {
            let dh = [l.a as f32, l.alpha as f32, l.d as f32, l.theta as f32];
            Link::from_dh(l.joint, dh, l.mass as f32, l.com.cast(), l.inertia.cast())
        }),
        gravity: c.gravity.cast(),
    };
    let (q, qd, qdd) = sample(7);
    let t64 = c.inverse_dynamics(&q, &qd, &qdd, &c.gravity);
    let t32 = c32.inverse_dynamics(&q.cast(), &qd.cast(), &qdd.cast(), &c32.gravity);
    assert!((t64 - t32.cast::<f64>()).abs().max() < 1e-3 * (1.0 + t64.abs().max()));
}

/// The first three joints are a holonomic base: they move the arm along world x and y and turn it
/// about world z.
#[test]
fn the_base_joints_move_along_x_y_and_turn_about_z() {
    let c = robot(9.81);
    let j = c.jacobian(&SVector::zeros());
    let col = |i: usize| j.column(i).into_owned();
    let close = |a: nalgebra::Vector6<f64>, b: [f64; 6]| (a - nalgebra::Vector6::from(b)).abs().max() < 1e-12;
    assert!(close(col(0), [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), "{:?}", col(0));
    assert!(close(col(1), [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]), "{:?}", col(1));
    let w = col(2).fixed_rows::<3>(3).into_owned();
    assert!((w - Vector3::z()).abs().max() < 1e-12, "yaw axis {w:?}");
}

const PLANAR: [usize; 3] = [0, 1, 5];

/// τ = JᵀU gives the task acceleration Λ⁻¹U at rest; the null-space torque of (3.6) gives none.
#[test]
fn task_space_inertia_and_null_space_torques() {
    let c = robot(0.0);
    for k in 0..20 {
        let (q, _, qdd) = sample(k);
        let ts = c.task_space(&q, PLANAR).expect("not singular");
        let m_inv = c.mass_matrix(&q).cholesky().unwrap().inverse();
        let u = nalgebra::Vector3::new(3.0, -2.0, 0.5);
        let tau_in = qdd * 4.0;
        let qdd_task = m_inv * ts.torques(&u, &SVector::zeros());
        let xdd = ts.jacobian * qdd_task;
        assert!((ts.inertia * xdd - u).norm() < 1e-8 * (1.0 + u.norm()), "Λẍ = {:?} vs U = {u:?}", ts.inertia * xdd);
        let qdd_null = m_inv * ts.torques(&nalgebra::Vector3::zeros(), &tau_in);
        assert!((ts.jacobian * qdd_null).norm() < 1e-8 * (1.0 + tau_in.norm()), "null-space torque moved the task");
        assert!(qdd_null.norm() > 1e-3, "the null space of a redundant chain is not empty");
        assert!(ts.inertia.cholesky().is_some(), "Λ is positive definite");
    }
}

/// Gradient ascent on manipulability (the secondary objective τ_in = −k∇V with V = −w) raises it.
#[test]
fn manipulability_gradient_ascent_raises_it() {
    let c = robot(0.0);
    let (mut q, _, _) = sample(2);
    let w0 = c.manipulability(&q, PLANAR);
    let h = 1e-6;
    for _ in 0..50 {
        let grad = SVector::<f64, N>::from_fn(|i, _| {
            let (mut a, mut b) = (q, q);
            a[i] += h;
            b[i] -= h;
            (c.manipulability(&a, PLANAR) - c.manipulability(&b, PLANAR)) / (2.0 * h)
        });
        q += grad * 0.05;
    }
    let w1 = c.manipulability(&q, PLANAR);
    assert!(w1 > 1.05 * w0, "manipulability {w0} → {w1}");
}

/// The composite-rigid-body M(q) equals the textbook sum over each link's centre-of-mass Jacobian.
#[test]
fn composite_rigid_body_mass_matrix_equals_the_jacobian_sum() {
    let c = robot(9.81);
    let mut worst = 0.0f64;
    for k in 0..50 {
        let (q, _, _) = sample(k);
        let (a, b) = (c.mass_matrix(&q), c.mass_matrix_jacobian_sum(&q));
        worst = worst.max((a - b).abs().max() / b.abs().max());
    }
    assert!(worst < 1e-13, "relative difference {worst:e}");
}

/// One pass (`Chain::dynamics`) gives what the separate entry points give.
#[test]
fn one_pass_dynamics_matches_the_separate_terms() {
    let c = robot(9.81);
    for k in 0..20 {
        let (q, qd, _) = sample(k);
        let d = c.dynamics(&q, &qd);
        let zero = SVector::zeros();
        let (_, bias) = c.newton_euler_at(&c.frames(&q), &qd, &zero, &c.gravity);
        assert!((d.mass - c.mass_matrix(&q)).abs().max() < 1e-12);
        assert!((d.h - (c.coriolis(&q, &qd) + c.gravity_torque(&q))).abs().max() < 1e-10);
        assert!((d.jacobian - c.jacobian(&q)).abs().max() < 1e-14);
        assert!((d.bias - bias).abs().max() < 1e-12);
        assert!((d.kin.frame(N - 1) - c.forward(&q)).abs().max() < 1e-15);
    }
}

/// The fixed-size LDLᵀ solves and inverts as nalgebra's Cholesky does, and refuses what is not positive definite.
#[test]
fn fixed_size_ldlt_matches_nalgebra_cholesky() {
    use tacit_controllers::manip::chain::Ldlt;
    let c = robot(9.81);
    for k in 0..20 {
        let (q, qd, qdd) = sample(k);
        let m = c.mass_matrix(&q);
        let b = nalgebra::SMatrix::<f64, N, 2>::from_columns(&[qd, qdd]);
        let ours = Ldlt::new(&m).expect("positive definite").solve(&b);
        let theirs = m.cholesky().unwrap().solve(&b);
        assert!((ours - theirs).abs().max() < 1e-9 * theirs.abs().max(), "{ours} vs {theirs}");
        let inv = Ldlt::new(&m).unwrap().inverse();
        assert!((inv * m - nalgebra::SMatrix::<f64, N, N>::identity()).abs().max() < 1e-10);
    }
    let mut bad = nalgebra::Matrix3::<f64>::identity();
    bad[(2, 2)] = -1.0;
    assert!(Ldlt::new(&bad).is_none());
    bad[(2, 2)] = f64::NAN;
    assert!(Ldlt::new(&bad).is_none());
}

/// The solve in halves: `backward(forward(b))` is `solve(b)` bit for bit, and `gram(forward_rows(B))`
/// is B M⁻¹ Bᵀ (against nalgebra's Cholesky), symmetric, for 3 and 6 rows.
#[test]
fn ldlt_halves_give_the_solve_and_b_minv_bt() {
    use tacit_controllers::manip::chain::Ldlt;
    let c = robot(9.81);
    for k in 0..20 {
        let (q, qd, qdd) = sample(k);
        let m = c.mass_matrix(&q);
        let f = Ldlt::new(&m).expect("positive definite");
        assert_eq!(f.backward(&f.forward(&qdd)), f.solve(&qdd));
        let b3 = nalgebra::SMatrix::<f64, 3, N>::from_rows(&[
            qd.transpose(),
            qdd.transpose(),
            qd.component_mul(&qdd).transpose(),
        ]);
        let b6 = nalgebra::SMatrix::<f64, 6, N>::from_fn(|r, j| ((r * N + j) as f64 * 0.7 + k as f64).sin());
        let chol = m.cholesky().unwrap();
        let want3 = b3 * chol.solve(&b3.transpose());
        let want6 = b6 * chol.solve(&b6.transpose());
        let (got3, got6) = (f.gram(&f.forward_rows(&b3)), f.gram(&f.forward_rows(&b6)));
        assert!((got3 - want3).abs().max() < 1e-9 * want3.abs().max(), "{got3} vs {want3}");
        assert!((got6 - want6).abs().max() < 1e-9 * want6.abs().max(), "{got6} vs {want6}");
        assert_eq!(got3, got3.transpose());
        assert_eq!(got6, got6.transpose());
        // B M⁻¹ b through the halves, as the plant takes it.
        let via = f.forward_rows(&b6) * f.forward(&qdd).component_mul(f.inv_d());
        let want = b6 * chol.solve(&qdd);
        assert!((via - want).abs().max() < 1e-9 * want.abs().max(), "{via} vs {want}");
    }
}
