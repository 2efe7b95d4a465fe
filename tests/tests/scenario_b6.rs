//! Scenario B6: three planar mobile manipulators (one leader, two followers, no messages) carry one
//! plate on the three-robot closed chain. The claims (funnels, tracking, realised load shares,
//! internal wrench), a sweep of the load shares, the plant's physics with three grasps, the loader's
//! typed errors, and the bytes link.

use nalgebra::{SMatrix, SVector, Vector3};
use tacit_sim::arms::closed_chain::{ChainState, KktSolver};
use tacit_sim::arms::{self, TeamArmMetrics, TeamArmScenario, TEAM_ROBOTS};
use tacit_sim::output::claim::Verdict;
use tacit_sim::LinkKind;

const K: usize = TEAM_ROBOTS;

fn path(name: &str) -> std::path::PathBuf {
    tacit_sim::default_scenario_dir().join("manipulator").join(format!("{name}.toml"))
}

fn text(name: &str) -> String {
    std::fs::read_to_string(path(name)).unwrap()
}

fn b6() -> TeamArmScenario {
    TeamArmScenario::load(&path("b6-three-arms-planar")).unwrap_or_else(|e| panic!("{e}"))
}

fn run(sc: &TeamArmScenario, link: LinkKind) -> (TeamArmMetrics, Vec<arms::TeamArmRecord>) {
    let mut recs = Vec::new();
    let m = arms::run_team_arms(sc, link, |r, _| {
        recs.push(*r);
        Ok(())
    })
    .unwrap_or_else(|e| panic!("{e:#}"));
    (m, recs)
}

fn assert_claims(sc: &TeamArmScenario, m: &TeamArmMetrics) {
    for c in arms::judge_team(sc, m) {
        assert_eq!(c.verdict, Verdict::Holds, "{}: `{}` does not hold ({})", sc.name, c.text, c.measured);
    }
}

/// The shipped B6 (vertical plane, c = 0.4/0.3/0.3) keeps every claim of its file; the numbers
/// behind them, stated here against the derivation rather than the file alone.
#[test]
fn b6_keeps_its_claims() {
    let sc = b6();
    let (m, recs) = run(&sc, LinkKind::InProc);
    eprintln!("B6: {m:#?}");
    assert_eq!(m.steps, sc.steps());
    assert_claims(&sc, &m);
    // Every claim the brief asks for is in the table: two funnels, tracking (run and last quarter),
    // the shares, the internal wrench.
    let names: Vec<String> = arms::judge_team(&sc, &m).into_iter().map(|c| c.text).collect();
    assert_eq!(names.iter().filter(|c| c.starts_with("follower")).count(), K - 1);
    assert!(names.iter().any(|c| c.contains("load shares")) && names.iter().any(|c| c.contains("internal wrench")));
    // κ = (n + r)/(1 + r c_l) = 4/1.4, and the followers compute the same in f32.
    assert!((m.kappa - 4.0 / 1.4).abs() < 1e-6, "κ = {}", m.kappa);
    assert!((sc.kappa_f32() as f64 - m.kappa).abs() < 1e-6);
    // The last quarter's tracking keeps the ultimate bound (1 − w_l) ρ_∞ of (T.8).
    let bound = m.tracking_bound.clone().expect("PPC");
    for (k, (got, b)) in m.tail_max_abs_e_track.iter().zip(&bound).enumerate() {
        assert!(got < b, "coordinate {k}: {got} ≥ {b}");
    }
    // Identical estimators from the same start stay in step (docs/n-followers.md §4): f32 rounding.
    assert!(m.max_follower_disagreement < 1e-5, "followers differ by {}", m.max_follower_disagreement);
    // The shares sum to one whatever was measured (Σ_i W_i = L), and each is within the tolerance.
    let sum: f64 = m.realised_load_shares.iter().sum();
    assert!((sum - 1.0).abs() < 1e-9, "Σ ĉ_i = {sum}");
    // The plate ends at the last waypoint.
    let last = recs.last().unwrap();
    let goal = SVector::<f64, 3>::new(2.0, 0.4, 0.0);
    assert!((last.pose - goal).abs().max() < 0.01, "ends at {:?}", last.pose);
}

/// The same team in B2's horizontal plane: tracking, funnels and internal wrench hold; the load is
/// inertia only (at most a few N) and its realised split is the leader's, not c_i, as (T.11) says:
/// the followers' commanded accelerations lag the leader's, and the impedance terms M_t(a_i − p̈_o)
/// they leave are as large as the load itself. The file claims no share tolerance.
#[test]
fn b6_horizontal_keeps_its_claims_and_its_shares_are_the_impedance_disagreement() {
    let sc = TeamArmScenario::load(&path("b6-three-arms-horizontal")).unwrap_or_else(|e| panic!("{e}"));
    assert!(sc.claims.load_share_tolerance.is_none());
    let (m, _) = run(&sc, LinkKind::InProc);
    eprintln!("B6 horizontal: shares {:?}, max |L| = {} N", m.realised_load_shares, m.max_load_n);
    assert_claims(&sc, &m);
    assert!(m.max_load_n < 5.0, "an inertial load only: {}", m.max_load_n);
    assert!(m.realised_load_shares[0] > sc.shares()[0], "the leader carries more than c_l of the inertia");
}

/// A sweep of the load shares (the leader's from 0.2 to 0.7, the followers equal or not): at every
/// point both funnels hold, the tracking keeps the stated bound over the run and the point's own
/// (1 − w_l) ρ_∞ over the last quarter, the realised shares are within ±0.01 of c_i, and the internal
/// wrench within 2 N of its set point.
#[test]
fn b6_load_share_sweep_keeps_the_claims() {
    let base = text("b6-three-arms-planar");
    let points: [[f64; 3]; 5] =
        [[0.25, 0.375, 0.375], [0.4, 0.4, 0.2], [0.55, 0.225, 0.225], [0.7, 0.15, 0.15], [0.2, 0.6, 0.2]];
    for c in points {
        let mut parts = base.split("\nload_share = ");
        let mut t = parts.next().unwrap().to_string();
        for (k, p) in parts.enumerate() {
            let rest = p.split_once('\n').unwrap().1;
            t += &format!("\nload_share = {}\n{rest}", c[k]);
        }
        let sc = TeamArmScenario::parse(&t, "sweep").unwrap_or_else(|e| panic!("{c:?}: {e}"));
        assert_eq!(sc.shares().map(|v| (v * 1000.0).round()), c.map(|v| (v * 1000.0).round()));
        let (m, _) = run(&sc, LinkKind::InProc);
        let r = 1.0;
        let kappa = (3.0 + r) / (1.0 + r * c[0]);
        eprintln!(
            "c = {c:?}: κ = {:.3}, max |ξ| = {:.3}/{:.3}, tail |e_track| = {:.4?} (bound {:.4}), ĉ = {:.4?}, internal ≤ {:.3?} N",
            m.kappa,
            m.followers[0].max_abs_xi,
            m.followers[1].max_abs_xi,
            m.tail_max_abs_e_track,
            (1.0 - 1.0 / kappa) * 0.01,
            m.realised_load_shares,
            m.max_internal_wrench_error_n
        );
        assert!((m.kappa - kappa).abs() < 1e-6);
        assert!(m.diverged_at_s.is_none() && m.fault_ticks == 0 && m.steps == sc.steps(), "{c:?}");
        for f in &m.followers {
            assert_eq!(f.funnel_violations, 0, "{c:?}: max |ξ| = {}", f.max_abs_xi);
        }
        for (got, b) in m.max_abs_e_track.iter().zip(sc.claims.max_tracking_error.iter()) {
            assert!(got <= b, "{c:?}: {:?}", m.max_abs_e_track);
        }
        for got in &m.tail_max_abs_e_track {
            assert!(*got < (1.0 - 1.0 / kappa) * 0.01, "{c:?}: {:?}", m.tail_max_abs_e_track);
        }
        for (got, want) in m.realised_load_shares.iter().zip(c) {
            assert!((got - want).abs() <= 0.01, "{c:?}: ĉ = {:?}", m.realised_load_shares);
        }
        assert!(m.max_internal_wrench_error_n.iter().all(|e| *e <= 2.0), "{c:?}: {:?}", m.max_internal_wrench_error_n);
    }
}

/// The bytes link (each controller behind the serial codec) gives the in-process run bit for bit.
#[test]
fn b6_bytes_link_is_the_in_process_run() {
    let sc = b6();
    let (a, ra) = run(&sc, LinkKind::InProc);
    let (b, rb) = run(&sc, LinkKind::Bytes);
    assert_eq!(ra, rb);
    assert_eq!(a.realised_load_shares, b.realised_load_shares);
}

/// No firmware image runs B6: `--link qemu` is refused with a message that says which links do.
#[test]
fn b6_refuses_the_qemu_link() {
    let err = arms::TeamArmSim::new(&b6(), LinkKind::Qemu).err().expect("refused");
    assert!(err.to_string().contains("--link inproc or --link bytes"), "{err}");
}

/// The initial state with every robot's joints moving so that its hand keeps its grasp on an
/// object moving with `twist` (x, y, yaw rates): q̇_i = J_i⁺ J_oi ṗ_o.
fn moving(sc: &TeamArmScenario, twist: [f64; 3]) -> ChainState<6, K> {
    let cc = &sc.plant;
    let mut s = sc.initial;
    let tw = SVector::<f64, 3>::from(twist);
    s.v = Vector3::new(twist[0], twist[1], 0.0);
    s.w = Vector3::new(0.0, 0.0, twist[2]);
    for i in 0..K {
        let j: SMatrix<f64, 3, 6> = tacit_sim::arms::closed_chain::task_jacobian(&cc.robots[i].chain.jacobian(&s.q[i]));
        let jp = j.transpose() * (j * j.transpose()).try_inverse().unwrap();
        s.qd[i] = jp * (tacit_sim::arms::closed_chain::object_jacobian::<3>(&cc.lever(i, &s)) * tw);
    }
    s
}

/// Integrates the three-robot chain under constant torques; returns the worst grasp error and the
/// energy balance E(T) − E(0) − ∫ τ·q̇ dt relative to the largest kinetic energy.
fn balance(
    sc: &TeamArmScenario,
    mut s: ChainState<6, K>,
    tau: &[SVector<f64, 6>; K],
    h: f64,
    steps: usize,
) -> (f64, f64, ChainState<6, K>) {
    let cc = &sc.plant;
    let energy = |s: &ChainState<6, K>| cc.kinetic_energy(s) + cc.potential_energy(s);
    let power = |s: &ChainState<6, K>| (0..K).map(|i| tau[i].dot(&s.qd[i])).sum::<f64>();
    let e0 = energy(&s);
    let (mut work, mut scale, mut worst) = (0.0, cc.kinetic_energy(&s).max(1e-9), 0.0f64);
    for _ in 0..steps {
        let p0 = power(&s);
        s = cc.step(&s, tau, h).expect("solvable");
        work += 0.5 * h * (p0 + power(&s));
        scale = scale.max(cc.kinetic_energy(&s));
        for i in 0..K {
            worst = worst.max(cc.grasp_error(&s, i).norm());
        }
    }
    (worst, (energy(&s) - e0 - work).abs() / scale, s)
}

/// Free motion of the three-robot chain in the horizontal plane conserves its kinetic energy, and
/// the three grasps stay closed.
#[test]
fn three_robot_chain_free_motion_conserves_energy_and_keeps_the_grasps() {
    let sc = TeamArmScenario::load(&path("b6-three-arms-horizontal")).unwrap();
    for i in 0..K {
        assert!(sc.plant.grasp_error(&sc.initial, i).norm() < 1e-9, "robot {i} starts on its grasp");
    }
    let s0 = moving(&sc, [0.2, -0.1, 0.3]);
    let (worst, err, s) = balance(&sc, s0, &[SVector::zeros(); K], 1e-3, 2000);
    eprintln!(
        "three robots, free: energy balance {err:.2e}, grasp error {worst:.2e}, moved {:.3} m",
        (s.p - s0.p).norm()
    );
    assert!(sc.plant.kinetic_energy(&s0) > 0.1);
    assert!(err < 1e-4, "energy balance off by {err} (relative)");
    assert!(worst < 1e-6, "grasp error reached {worst}");
    assert!((s.p - s0.p).norm() > 0.1, "the plate moved");
}

/// Under gravity in the vertical plane and constant joint torques, the change of kinetic plus
/// potential energy equals the work of the torques, and the grasps do not drift.
#[test]
fn three_robot_chain_energy_changes_by_the_work_of_the_torques() {
    let sc = b6();
    let s0 = moving(&sc, [0.1, 0.05, -0.2]);
    let tau: [SVector<f64, 6>; K] =
        std::array::from_fn(|i| SVector::from_fn(|k, _| 0.4 * k as f64 - 1.0 + 0.5 * i as f64));
    let (worst, err, s) = balance(&sc, s0, &tau, 5e-4, 4000);
    eprintln!(
        "three robots, gravity: energy balance {err:.2e}, grasp error {worst:.2e}, moved {:.3} m",
        (s.p - s0.p).norm()
    );
    assert!(err < 1e-4, "energy balance off by {err} (relative)");
    assert!(worst < 1e-4, "grasp error reached {worst}");
    assert!((s.p - s0.p).norm() > 0.05, "the plate moved");
}

/// The structured solve with three robots (Woodbury) and the dense LU of the whole
/// (3N + 4R)-square system agree on moving states under arbitrary torques, and a reused
/// factorisation gives the fresh solve exactly.
#[test]
fn three_robot_structured_and_dense_solves_agree() {
    let sc = b6();
    let mut dense = sc.plant.clone();
    dense.solver = KktSolver::Dense;
    for (k, twist) in [[0.0; 3], [0.3, -0.2, 0.4], [-0.5, 0.4, -0.6]].iter().enumerate() {
        let s = moving(&sc, *twist);
        let f = sc.plant.factor(&s).expect("a regular configuration factorises");
        for j in 0..3 {
            let tau: [SVector<f64, 6>; K] =
                std::array::from_fn(|i| SVector::from_fn(|r, _| ((r * 7 + i * 3 + j * 5 + k) % 11) as f64 - 5.0));
            let a = dense.solve(&s, &tau).unwrap();
            let b = sc.plant.solve(&s, &tau).unwrap();
            let c = f.solve(&tau).unwrap();
            let close = |x: &[f64], y: &[f64], what: &str| {
                let scale = x.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                for (u, v) in x.iter().zip(y) {
                    assert!((u - v).abs() <= 1e-9 * scale, "{what}: {u} against {v}");
                }
            };
            for i in 0..K {
                close(a.qdd[i].as_slice(), b.qdd[i].as_slice(), "q̈");
                close(a.wrench[i].as_slice(), b.wrench[i].as_slice(), "wrench");
                assert_eq!(b.wrench[i], c.wrench[i]);
            }
            close(a.xdd.as_slice(), b.xdd.as_slice(), "ẍ_o");
        }
    }
}

/// The holding torques (each robot its share of the weight plus its internal set point) hold the
/// plate still, and the wrists read the set points the loader checked to be internal: their
/// object-centre wrenches sum to zero, so the set points alone accelerate nothing.
#[test]
fn three_robot_holding_torques_hold_the_plate_and_the_set_points_are_internal() {
    let sc = b6();
    let tau = arms::team_holding_torques(&sc);
    let sol = sc.plant.solve(&sc.initial, &tau).unwrap();
    // Round-off of the constrained solve (as for B3); under zero torque the same chain falls at g.
    assert!(sol.xdd.norm() < 1e-6, "the plate accelerates: {:?}", sol.xdd);
    for q in &sol.qdd {
        assert!(q.norm() < 1e-5, "a joint accelerates: {q:?}");
    }
    let falling = sc.plant.solve(&sc.initial, &[SVector::zeros(); K]).unwrap();
    assert!(falling.xdd.norm() > 0.1, "{:?}", falling.xdd);
    let load = sc.object_load(&sc.initial, &sol.xdd);
    let (w, w_int) = sc.object_wrenches(&sc.initial, &sol.wrench);
    let resultant: SVector<f64, 3> = w_int.iter().sum();
    assert!(resultant.norm() < 1e-9, "set points not internal: {resultant:?}");
    for i in 0..K {
        let want = w_int[i] + load * sc.shares()[i];
        assert!((w[i] - want).norm() < 1e-6, "robot {i}: {:?} against {want:?}", w[i]);
    }
}

/// Bad B6 files are refused with a typed error naming the key and saying what is wrong.
#[test]
fn b6_bad_files_get_typed_errors() {
    let base = text("b6-three-arms-planar");
    let cases: [(String, &str, &str); 4] = [
        (base.replacen("load_share = 0.4\n", "load_share = 0.5\n", 1), "follower.load_share", "sum to 1"),
        (
            base.replacen("internal_wrench = [-10.0, 0.0, 0.0]", "internal_wrench = [-12.0, 0.0, 0.0]", 1),
            "leader.internal_wrench",
            "not internal",
        ),
        (
            {
                let cut = base.rfind("[[follower]]").unwrap();
                let end = base[cut..].find("# Every follower").unwrap() + cut;
                format!("{}{}", &base[..cut], &base[end..])
            },
            "follower",
            "one leader and 2",
        ),
        (base.replacen("load_share = 0.4\n", "load_share = 1.2\n", 1), "leader.load_share", "(0, 1)"),
    ];
    for (t, key, says) in cases {
        let e = TeamArmScenario::parse(&t, "bad.toml").err().unwrap_or_else(|| panic!("{key}: accepted"));
        let msg = e.to_string();
        assert!(msg.contains(key) && msg.contains(says), "{key}: {msg}");
    }
}
