//! The planar closed chain (Scenario B2's plant): two holonomic bases with 3-link arms rigidly
//! holding one object. Checked against physics it must obey, not against itself.

use nalgebra::{Matrix3, Matrix4, SMatrix, SVector, Vector2, Vector3};
use std::f64::consts::{FRAC_PI_2, PI};
use tacit_controllers::chain::{Chain, Joint, Link};
use tacit_sim::closed_chain::{ee_pose, ChainState, ClosedChain, Holder, PLANAR_ROWS};

fn link(joint: Joint, dh: [f64; 4], mass: f64, com: [f64; 3], inertia: f64) -> Link<f64> {
    Link::from_dh(joint, dh, mass, Vector3::from(com), Matrix3::from_diagonal(&Vector3::new(inertia, inertia, inertia)))
}

fn planar_robot() -> Chain<f64, 6> {
    // z₀ along world x (base x), row 1 turns z₁ onto world y (base y), row 2 onto world z (yaw).
    let base = Matrix4::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    Chain {
        base,
        links: [
            link(Joint::Prismatic, [0.0, -FRAC_PI_2, 0.0, -FRAC_PI_2], 8.0, [0.0; 3], 0.3),
            link(Joint::Prismatic, [0.0, FRAC_PI_2, 0.0, -FRAC_PI_2], 8.0, [0.0; 3], 0.3),
            link(Joint::Revolute, [0.0, 0.0, 0.3, 0.0], 15.0, [0.0, 0.0, -0.1], 0.8),
            link(Joint::Revolute, [0.4, 0.0, 0.0, 0.0], 2.0, [-0.2, 0.0, 0.0], 0.03),
            link(Joint::Revolute, [0.35, 0.0, 0.0, 0.0], 1.5, [-0.17, 0.0, 0.0], 0.02),
            link(Joint::Revolute, [0.1, 0.0, 0.0, 0.0], 0.5, [-0.05, 0.0, 0.0], 0.002),
        ],
        gravity: Vector3::zeros(),
    }
}

fn task_jacobian(c: &Chain<f64, 6>, q: &SVector<f64, 6>) -> SMatrix<f64, 3, 6> {
    let full = c.jacobian(q);
    SMatrix::<f64, 3, 6>::from_rows(&[full.row(PLANAR_ROWS[0]), full.row(PLANAR_ROWS[1]), full.row(PLANAR_ROWS[2])])
}

/// Puts robot `i`'s end effector on its grasp: arm bent by `arm`, then yaw and base moved to fit.
fn place(cc: &ClosedChain, i: usize, x: &Vector3<f64>, arm: [f64; 3]) -> SVector<f64, 6> {
    let c = &cc.robots[i].chain;
    let target = cc.grasp_pose(i, x);
    let mut q = SVector::<f64, 6>::from([0.0, 0.0, 0.0, arm[0], arm[1], arm[2]]);
    q[2] += tacit_sim::plant::wrap(target.z - ee_pose(c, &q).z);
    let p = ee_pose(c, &q);
    q[0] += target.x - p.x;
    q[1] += target.y - p.y;
    q
}

fn setup() -> (ClosedChain, ChainState) {
    let cc = ClosedChain {
        robots: [
            Holder { chain: planar_robot(), grasp: Vector2::new(0.5, 0.0), grasp_yaw: PI },
            Holder { chain: planar_robot(), grasp: Vector2::new(-0.5, 0.0), grasp_yaw: 0.0 },
        ],
        object_mass_kg: 4.0,
        object_inertia_kgm2: 0.4,
        baumgarte_per_s: 20.0,
    };
    let x = Vector3::new(0.2, -0.1, 0.15);
    let q = [place(&cc, 0, &x, [0.3, -0.7, 0.4]), place(&cc, 1, &x, [-0.4, 0.8, -0.3])];
    // Velocities that respect the grasps: q̇_i = J_i⁺ J_oi ẋ_o (minimum norm).
    let xd = Vector3::new(0.2, -0.1, 0.3);
    let qd = [0, 1].map(|i| {
        let j = task_jacobian(&cc.robots[i].chain, &q[i]);
        let jp = j.transpose() * (j * j.transpose()).try_inverse().unwrap();
        jp * (cc.object_jacobian(i, x.z) * xd)
    });
    (cc, ChainState { q, qd, x, xd })
}

#[test]
fn the_robots_start_on_their_grasps() {
    let (cc, s) = setup();
    for i in 0..2 {
        assert!(cc.grasp_error(&s, i).norm() < 1e-12, "robot {i}: {:?}", cc.grasp_error(&s, i));
    }
}

/// Free motion (no torques, no gravity) conserves the closed chain's kinetic energy, and the
/// grasps stay closed.
#[test]
fn free_motion_conserves_energy_and_keeps_the_grasps() {
    let (cc, mut s) = setup();
    let zero = [SVector::zeros(), SVector::zeros()];
    let e0 = cc.kinetic_energy(&s);
    assert!(e0 > 0.1);
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        s = cc.step(&s, &zero, 1e-3).expect("solvable");
        worst = worst.max(cc.grasp_error(&s, 0).norm()).max(cc.grasp_error(&s, 1).norm());
    }
    let e1 = cc.kinetic_energy(&s);
    assert!((e1 - e0).abs() < 1e-4 * e0, "energy {e0} → {e1}");
    assert!(worst < 1e-6, "grasp error reached {worst}");
    assert!((s.x - Vector3::new(0.2, -0.1, 0.15)).norm() > 0.1, "the object moved");
}

/// Two robots squeezing along the line through both grasps apply a purely internal force: nothing
/// accelerates, and each wrist feels exactly the opposite of what its robot pushes.
#[test]
fn a_squeeze_is_internal_and_felt_at_both_wrists() {
    let (cc, mut s) = setup();
    s.qd = [SVector::zeros(), SVector::zeros()];
    s.xd = Vector3::zeros();
    // The line between the grasps, in the world.
    let (sn, cs) = s.x.z.sin_cos();
    let axis = Vector2::new(cs, sn);
    let u = [Vector3::new(-20.0 * axis.x, -20.0 * axis.y, 0.0), Vector3::new(20.0 * axis.x, 20.0 * axis.y, 0.0)];
    let tau = [0, 1].map(|i| task_jacobian(&cc.robots[i].chain, &s.q[i]).transpose() * u[i]);
    let d = cc.solve(&s, &tau).unwrap();
    assert!(d.xdd.norm() < 1e-9, "object accelerated: {:?}", d.xdd);
    for (i, (qdd, (wrench, push))) in d.qdd.iter().zip(d.wrench.iter().zip(&u)).enumerate() {
        assert!(qdd.norm() < 1e-8, "robot {i} accelerated: {qdd:?}");
        assert!((wrench + push).norm() < 1e-8, "robot {i}: wrist {wrench:?} vs push {push:?}");
    }
}
