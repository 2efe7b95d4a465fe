//! Scenario B in R task coordinates (`manip::arms`), on a planar 4-joint arm (R = 3, N = 4, so the
//! null space of (3.6) is not empty): the object seen through the robot's own kinematics and grasp
//! (3.1)–(3.2) against the arm's closed-form forward kinematics; J_oi of (3.3) against ω × l; the
//! rotation vector against the axis–angle it came from; the error factors κ of the pair and of a team
//! (`docs/n-followers.md` (N.5), (T.5)); and, at rest, the task force of (3.10)–(3.11) (with the
//! designed target inertia M_t = ratio·M_o) against its closed form from an analytic Jacobian, and
//! the torque (3.6): τ = JᵀU at the rest posture, and otherwise a posture torque that the end
//! effector does not feel (J M⁻¹(τ − JᵀU) = 0, J̄ᵀτ = U). No test of tacit-tests was a unit test of
//! these laws alone, so none moved here.

use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Unit, Vector3};
use tacit_controllers::manip::arms::*;
use tacit_controllers::manip::chain::{Chain, Joint, Link};
use tacit_controllers::{flags, Configure, Controller, Mode};

const N: usize = 4;
const A: [f32; N] = [0.5, 0.4, 0.3, 0.2];
const MASS: [f32; N] = [2.0, 1.5, 1.0, 0.5];
const INERTIA: [[f32; 3]; N] = [[0.01, 0.04, 0.05], [0.01, 0.03, 0.03], [0.01, 0.02, 0.02], [0.005, 0.01, 0.01]];
const GRASP: [f32; 3] = [0.25, 0.05, 0.0];
const REST: [f32; N] = [0.3, 0.9, -0.6, 0.4];
const RATIO: f32 = 2.0;

/// A planar arm: four revolute joints about world z, DH rows `[a, 0, 0, 0]`, each link's centre of
/// mass half-way along it; no gravity in the plane.
fn arm() -> ArmParams<3, N> {
    let mut links = heapless::Vec::new();
    for i in 0..N {
        let link = ArmLink {
            joint: Joint::Revolute,
            dh: [A[i], 0.0, 0.0, 0.0],
            mass_kg: MASS[i],
            com_m: [-0.5 * A[i], 0.0, 0.0],
            inertia_kgm2: INERTIA[i],
        };
        links.push(link).unwrap();
    }
    ArmParams {
        robot: RobotModel {
            base: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            links,
            gravity_mps2: [0.0, 0.0, 0.0],
        },
        object: ObjectModel {
            mass_kg: 2.0,
            inertia_kgm2: [0.05, 0.05, 0.1],
            grasp_m: GRASP,
            grasp_rpy_rad: [0.0; 3],
            other_grasp_m: [-0.25, 0.05, 0.0],
        },
        impedance: ArmImpedance {
            damping_per_s: 2.0,
            stiffness_per_s2: 4.0,
            load_share: 0.4,
            internal_wrench: SVector::zeros(),
            target_inertia_ratio: RATIO,
            team: None,
        },
        posture: Posture { rest: SVector::from(REST), stiffness: SVector::from([3.0, 2.0, 1.5, 1.0]), damping: 0.5 },
        ranges: ArmRanges { joint_position: 10.0, joint_velocity: 10.0, wrench: 1000.0 },
    }
}

fn follower_params(arm: ArmParams<3, N>) -> ArmFollowerParams<3, N> {
    let s = SVector::<f32, 3>::repeat;
    ArmFollowerParams {
        arm,
        estimator: ArmEstimator::Ppc { rho0: s(0.5), rho_inf: s(0.01), decay_per_s: 1.0, gain: s(0.5) },
    }
}

fn follower(arm: ArmParams<3, N>) -> TransportFollower<3, N> {
    let mut f = TransportFollower::new();
    f.configure(&Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: follower_params(arm) }).unwrap();
    f
}

/// The arm's joint positions in the plane (joint i at `points[i]`, the end effector at `points[N]`)
/// and its heading, in closed form.
fn planar_fk(q: &[f64; N]) -> ([[f64; 2]; N + 1], f64) {
    let mut points = [[0.0; 2]; N + 1];
    let mut heading = 0.0;
    for i in 0..N {
        heading += q[i];
        points[i + 1] = [points[i][0] + A[i] as f64 * heading.cos(), points[i][1] + A[i] as f64 * heading.sin()];
    }
    (points, heading)
}

/// The planar task Jacobian (x, y, yaw rows) in closed form: column i is (−(y_e − y_i), x_e − x_i, 1).
fn planar_jacobian(q: &[f64; N]) -> SMatrix<f64, 3, N> {
    let (p, _) = planar_fk(q);
    SMatrix::from_fn(|r, i| match r {
        0 => -(p[N][1] - p[i][1]),
        1 => p[N][0] - p[i][0],
        _ => 1.0,
    })
}

/// The same arm as an f64 chain, for its joint-space inertia M(q).
fn mass_matrix(q: &[f64; N]) -> SMatrix<f64, N, N> {
    let links = core::array::from_fn(|i| {
        let inertia = Matrix3::from_diagonal(&Vector3::from(INERTIA[i].map(f64::from)));
        Link::from_dh(
            Joint::Revolute,
            [A[i] as f64, 0.0, 0.0, 0.0],
            MASS[i] as f64,
            Vector3::new(-0.5 * A[i] as f64, 0.0, 0.0),
            inertia,
        )
    });
    let chain = Chain::<f64, N> { base: nalgebra::Matrix4::identity(), links, gravity: Vector3::zeros() };
    chain.mass_matrix(&SVector::from(*q))
}

fn sensors(q: [f32; N], wrench: [f32; 3]) -> ArmSensors<3, N> {
    ArmSensors { q: SVector::from(q), qd: SVector::zeros(), wrench: SVector::from(wrench) }
}

/// (3.1)–(3.2): the follower's first estimate is the object's pose as it sees it, p_o = p_e − R_o l
/// with R_o = R_e (no grasp rotation) and the object's yaw the end effector's.
#[test]
fn the_object_is_seen_through_the_own_kinematics_and_grasp() {
    for q in [REST, [0.0, 0.5, 0.5, -0.2], [-1.0, 1.2, 0.3, 0.7]] {
        let c = follower(arm()).step(&sensors(q, [0.0; 3]));
        assert_eq!(c.status.mode, Mode::Running);
        let (p, yaw) = planar_fk(&q.map(f64::from));
        let (g, (s, co)) = (GRASP.map(f64::from), yaw.sin_cos());
        let want = [p[N][0] - (co * g[0] - s * g[1]), p[N][1] - (s * g[0] + co * g[1]), yaw];
        for (k, w) in want.iter().enumerate() {
            assert!((c.desired[k] as f64 - w).abs() < 1e-5, "q = {q:?}: p_o[{k}] = {} vs {w}", c.desired[k]);
        }
    }
}

/// J_oi = [[I, −[l]×], [0, I]] (3.3): the grasp point moves with v + ω × l and turns with ω, in all six
/// rows and in the planar rows (x, y, yaw).
#[test]
fn the_object_jacobian_is_3_3() {
    let l = Vector3::new(0.3f32, -0.2, 0.1);
    let (v, w) = (Vector3::new(0.5f32, -1.0, 0.25), Vector3::new(0.2f32, 0.7, -1.5));
    let twist = stack(&v, &w);
    let moved = object_jacobian_rows::<f32, 6>(&l) * twist;
    let want = stack(&(v + w.cross(&l)), &w);
    assert!((moved - want).norm() < 1e-6, "{moved:?} vs {want:?}");
    // Planar: ω about z only, l in the plane.
    let l = Vector3::new(0.3f32, -0.2, 0.0);
    let w = Vector3::new(0.0, 0.0, 2.0);
    let v = Vector3::new(0.1, 0.4, 0.0);
    let planar = object_jacobian_rows::<f32, 3>(&l) * select::<f32, 3>(&stack(&v, &w));
    let full = v + w.cross(&l);
    assert!((planar - Vector3::new(full.x, full.y, 2.0)).norm() < 1e-6, "{planar:?}");
}

/// The rotation vector is the log map: of the rotation by angle θ about the unit axis a it gives θa,
/// on both of its branches (small angles by the series, larger ones by acos).
#[test]
fn the_rotation_vector_is_the_axis_times_the_angle() {
    for (axis, angle) in [
        (Vector3::new(0.0f32, 0.0, 1.0), 0.7f32),
        (Vector3::new(1.0, 2.0, -0.5), 1.9),
        (Vector3::new(-0.3, 0.4, 0.8), 0.004),
        (Vector3::new(0.6, -0.1, 0.2), 2.8),
    ] {
        let a = Unit::new_normalize(axis);
        let m = *Rotation3::from_axis_angle(&a, angle).matrix();
        let rv = rotation_vector(&m);
        let want = a.into_inner() * angle;
        assert!((rv - want).norm() < 2e-5 * (1.0 + angle), "θ = {angle}: {rv:?} vs {want:?}");
    }
    assert!(rotation_vector(&Matrix3::identity()).norm() == 0.0);
}

/// κ of the pair is (2 + r)/(1 + r c_l) with c_l = 1 − c_f and r = 1/ratio ((N.5) for N = 2), and a
/// team's is (n + r)/(1 + r c_l) (T.5).
#[test]
fn the_followers_kappa_is_n5_and_a_teams_t5() {
    let f = follower(arm());
    let (r, c_l) = (1.0 / RATIO as f64, 1.0 - 0.4);
    let want = (2.0 + r) / (1.0 + r * c_l);
    assert!((f.kappa().unwrap() as f64 - want).abs() < 1e-6, "{:?} vs {want}", f.kappa());
    assert!(TransportFollower::<3, N>::new().kappa().is_none());
    for (robots, c_l, r) in [(3u8, 0.3f32, 1.0f32), (5, 0.2, 0.5), (16, 0.1, 2.0)] {
        let want = (robots as f64 + r as f64) / (1.0 + r as f64 * c_l as f64);
        assert!((team_kappa(robots, c_l, r) as f64 - want).abs() < 1e-5 * want);
        let mut p = arm();
        p.impedance.team = Some(ArmTeam { robots, leader_load_share: c_l });
        p.impedance.target_inertia_ratio = 1.0 / r;
        let k = follower(p).kappa().unwrap() as f64;
        assert!((k - want).abs() < 1e-5 * want, "n = {robots}: κ = {k} vs {want}");
    }
}

/// At rest on its first tick (p_df = p_o, ṗ = 0, no gravity, no internal wrench) the follower's
/// p̈_cmd (3.14) and F_d (3.12) vanish, so V = M_t⁻¹J_oiᵀF (3.11) with M_t = ratio·M_o, and
/// U = −F + Λ J_oi V (3.10), Λ = (J M⁻¹ Jᵀ)⁻¹: checked against the closed form with the analytic
/// Jacobian. The torque is (3.6): JᵀU plus a posture torque that is zero at the rest posture and
/// elsewhere lies in the dynamically consistent null space, J M⁻¹(τ − JᵀU) = 0 and J̄ᵀτ = U.
#[test]
fn at_rest_the_task_force_is_3_10_3_11_and_the_torque_3_6() {
    let p = arm();
    let (m_o, izz) = (p.object.mass_kg as f64, p.object.inertia_kgm2[2] as f64);
    let m_o_rows = Matrix3::from_diagonal(&Vector3::new(m_o, m_o, izz));
    let wrench = [3.0f32, -2.0, 0.5];
    let f = Vector3::from(wrench.map(f64::from));
    let offsets = [[0.0f32; N], [0.2, -0.3, 0.25, -0.4]];
    let mut posture_seen = false;
    for off in offsets {
        let q: [f32; N] = core::array::from_fn(|i| REST[i] + off[i]);
        let c = follower(arm()).step(&sensors(q, wrench));
        assert_eq!(c.status.mode, Mode::Running, "{c:?}");
        let qd = q.map(f64::from);
        let (_, yaw) = planar_fk(&qd);
        let g = GRASP.map(f64::from);
        let l = Vector3::new(yaw.cos() * g[0] - yaw.sin() * g[1], yaw.sin() * g[0] + yaw.cos() * g[1], 0.0);
        let j_oi = Matrix3::new(1.0, 0.0, -l.y, 0.0, 1.0, l.x, 0.0, 0.0, 1.0);
        let v = m_o_rows.try_inverse().unwrap() * j_oi.transpose() * f / RATIO as f64;
        let j = planar_jacobian(&qd);
        let m_inv = mass_matrix(&qd).try_inverse().unwrap();
        let lambda = (j * m_inv * j.transpose()).try_inverse().unwrap();
        let u = -f + lambda * j_oi * v;
        let got_u = c.task_force.map(f64::from);
        assert!((got_u - u).norm() < 1e-3 * (1.0 + u.norm()), "offset {off:?}: U {got_u:?} vs {u:?}");
        // (3.6).
        let tau = c.torque.map(f64::from);
        let rest = tau - j.transpose() * got_u;
        let jbar = m_inv * j.transpose() * lambda;
        assert!(
            (j * m_inv * rest).norm() < 1e-3 * (1.0 + tau.norm()),
            "offset {off:?}: the posture torque moves the hand"
        );
        assert!((jbar.transpose() * tau - got_u).norm() < 1e-3 * (1.0 + u.norm()), "offset {off:?}: J̄ᵀτ ≠ U");
        if off == [0.0; N] {
            assert!(rest.norm() < 1e-3 * (1.0 + tau.norm()), "at rest τ = JᵀU: {rest:?}");
        } else {
            posture_seen = rest.norm() > 0.05;
        }
    }
    assert!(posture_seen, "off the rest posture the null-space torque must act");
}

/// Unusable readings: a NaN or out-of-range reading is a `SENSOR_FAULT` with a zero torque; before
/// `configure`, `NOT_CONFIGURED`.
#[test]
fn bad_readings_and_no_configuration_command_zero() {
    let c = TransportFollower::<3, N>::new().step(&sensors(REST, [0.0; 3]));
    assert_eq!(c.status.mode, Mode::Unconfigured);
    assert_ne!(c.status.flags & flags::NOT_CONFIGURED, 0);
    let mut f = follower(arm());
    for s in [sensors(REST, [f32::NAN, 0.0, 0.0]), sensors([11.0, 0.0, 0.0, 0.0], [0.0; 3])] {
        let c = f.step(&s);
        assert_eq!(c.status.mode, Mode::Fault);
        assert_ne!(c.status.flags & flags::SENSOR_FAULT, 0);
        assert!(c.torque.iter().all(|t| *t == 0.0));
    }
    assert_eq!(f.step(&sensors(REST, [0.0; 3])).status.mode, Mode::Running);
}
