//! The closed-chain plant of Scenarios B2 and B3 (two holonomic bases with arms rigidly holding one
//! object), checked against physics it must obey, not against itself.

use nalgebra::{SMatrix, SVector, Vector3};
use tacit_controllers::manip::arms::task_rows;
use tacit_sim::arms::closed_chain::{ChainState, ClosedChain, Integrator};
use tacit_sim::arms::{ArmScenario, PlanarScenario, SpatialScenario};

fn path(name: &str) -> std::path::PathBuf {
    tacit_sim::default_scenario_dir().join("manipulator").join(format!("{name}.toml"))
}

fn task_jacobian<const R: usize, const N: usize>(
    cc: &ClosedChain<R, N>,
    i: usize,
    q: &SVector<f64, N>,
) -> SMatrix<f64, R, N> {
    tacit_sim::arms::closed_chain::task_jacobian(&cc.robots[i].chain.jacobian(q))
}

/// The scenario's initial configuration, set moving with an object twist `twist` and joint
/// velocities that respect the grasps: q̇_i = J_i⁺ J_oi ṗ_o (minimum norm).
fn moving<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, twist: [f64; 6]) -> ChainState<N> {
    let cc = &sc.plant;
    let mut s = sc.initial;
    let rows = task_rows::<R>();
    let tw = SVector::<f64, R>::from_fn(|k, _| twist[rows[k]]);
    let full = tacit_sim::arms::closed_chain::expand(&tw);
    s.v = Vector3::new(full[0], full[1], full[2]);
    s.w = Vector3::new(full[3], full[4], full[5]);
    for i in 0..2 {
        let j = task_jacobian(cc, i, &s.q[i]);
        let jp = j.transpose() * (j * j.transpose()).try_inverse().unwrap();
        s.qd[i] = jp * (tacit_sim::arms::closed_chain::object_jacobian::<R>(&cc.lever(i, &s)) * tw);
    }
    s
}

#[test]
fn the_robots_start_on_their_grasps() {
    let b2 = PlanarScenario::load(&path("b2-planar-transport")).unwrap();
    let b3 = SpatialScenario::load(&path("b3-spatial-transport")).unwrap();
    for i in 0..2 {
        let e2 = b2.plant.grasp_error(&b2.initial, i);
        let e3 = b3.plant.grasp_error(&b3.initial, i);
        assert!(e2.norm() < 1e-9 && e3.norm() < 1e-9, "robot {i}: {e2:?} {e3:?}");
    }
}

/// Integrates under constant torques `tau` for `steps` of `h` and returns the worst grasp error and
/// the energy balance E(T) − E(0) − ∫ τ·q̇ dt (trapezoidal), relative to the energy moved.
fn balance<const R: usize, const N: usize>(
    cc: &ClosedChain<R, N>,
    mut s: ChainState<N>,
    tau: &[SVector<f64, N>; 2],
    h: f64,
    steps: usize,
) -> (f64, f64, ChainState<N>) {
    let energy = |s: &ChainState<N>| cc.kinetic_energy(s) + cc.potential_energy(s);
    let power = |s: &ChainState<N>| tau[0].dot(&s.qd[0]) + tau[1].dot(&s.qd[1]);
    let e0 = energy(&s);
    let mut work = 0.0;
    let mut scale = cc.kinetic_energy(&s).max(1e-9);
    let mut worst = 0.0f64;
    for _ in 0..steps {
        let p0 = power(&s);
        s = cc.step(&s, tau, h).expect("solvable");
        work += 0.5 * h * (p0 + power(&s));
        scale = scale.max(cc.kinetic_energy(&s));
        worst = worst.max(cc.grasp_error(&s, 0).norm()).max(cc.grasp_error(&s, 1).norm());
    }
    (worst, (energy(&s) - e0 - work).abs() / scale, s)
}

/// Free motion (no torques, no gravity in the plane) conserves B2's kinetic energy, and the grasps
/// stay closed.
#[test]
fn b2_free_motion_conserves_energy_and_keeps_the_grasps() {
    let sc = PlanarScenario::load(&path("b2-planar-transport")).unwrap();
    let s0 = moving(&sc, [0.2, -0.1, 0.0, 0.0, 0.0, 0.3]);
    let zero = [SVector::zeros(); 2];
    let (worst, err, s) = balance(&sc.plant, s0, &zero, 1e-3, 2000);
    assert!(sc.plant.kinetic_energy(&s0) > 0.1);
    assert!(err < 1e-4, "energy balance off by {err} (relative)");
    assert!(worst < 1e-6, "grasp error reached {worst}");
    assert!((s.p - s0.p).norm() > 0.1, "the object moved");
}

/// B3 under gravity and constant joint torques: the change of kinetic plus potential energy equals
/// the work the torques did, along a 2 s motion in which everything sags and swings.
#[test]
fn b3_energy_changes_by_the_work_of_the_torques() {
    let sc = SpatialScenario::load(&path("b3-spatial-transport")).unwrap();
    let s0 = moving(&sc, [0.1, 0.05, 0.0, 0.1, -0.05, 0.2]);
    let tau = [
        SVector::<f64, 9>::from_fn(|k, _| 0.5 * k as f64 - 1.0),
        SVector::<f64, 9>::from_fn(|k, _| 1.0 - 0.3 * k as f64),
    ];
    let (worst, err, s) = balance(&sc.plant, s0, &tau, 5e-4, 4000);
    eprintln!(
        "B3 energy balance: relative error {err:.2e}, worst grasp error {worst:.2e} m, box moved {:.3} m",
        (s.p - s0.p).norm()
    );
    assert!(err < 1e-4, "energy balance off by {err} (relative)");
    assert!(worst < 1e-4, "grasp error reached {worst}");
    assert!((s.p - s0.p).norm() > 0.05, "the box moved: {:?}", s.p - s0.p);
}

/// Two robots squeezing along the line through both grasps apply a purely internal force: nothing
/// accelerates, and each wrist feels exactly the opposite of what its robot pushes.
#[test]
fn a_squeeze_is_internal_and_felt_at_both_wrists() {
    let sc = PlanarScenario::load(&path("b2-planar-transport")).unwrap();
    let (cc, s) = (&sc.plant, sc.initial);
    let axis = s.rot * Vector3::x();
    let u = [
        SVector::<f64, 3>::new(-20.0 * axis.x, -20.0 * axis.y, 0.0),
        SVector::<f64, 3>::new(20.0 * axis.x, 20.0 * axis.y, 0.0),
    ];
    let tau = [0, 1].map(|i| task_jacobian(cc, i, &s.q[i]).transpose() * u[i]);
    let d = cc.solve(&s, &tau).unwrap();
    // The IK leaves ≤ 1e-12 of grasp error, which Baumgarte (α² = 1600/s²) turns into ≤ 1e-8 m/s².
    assert!(d.xdd.norm() < 1e-8, "object accelerated: {:?}", d.xdd);
    for (i, (qdd, (wrench, push))) in d.qdd.iter().zip(d.wrench.iter().zip(&u)).enumerate() {
        assert!(qdd.norm() < 1e-7, "robot {i} accelerated: {qdd:?}");
        assert!((wrench + push).norm() < 1e-8, "robot {i}: wrist {wrench:?} vs push {push:?}");
    }
}

/// Holding still under gravity: with each robot's torques G_i − J_iᵀ F_d,i (its share of the
/// weight, (3.12)), nothing moves and the wrists read exactly those shares.
#[test]
fn b3_holding_torques_hold_the_box_still() {
    let sc = SpatialScenario::load(&path("b3-spatial-transport")).unwrap();
    let tau = tacit_sim::arms::holding_torques(&sc);
    let d = sc.plant.solve(&sc.initial, &tau).unwrap();
    // Round-off of the 36 × 36 constrained solve; under zero torque the same chain falls at O(1) m/s².
    assert!(d.xdd.norm() < 1e-6 && d.qdd[0].norm() < 1e-5 && d.qdd[1].norm() < 1e-5, "{d:?}");
    let falling = sc.plant.solve(&sc.initial, &[SVector::zeros(); 2]).unwrap();
    assert!(falling.xdd.norm() > 0.1, "{:?}", falling.xdd);
    let weight = sc.plant.object_mass_kg * sc.plant.gravity.norm();
    let share = [sc.leader.arm.impedance.load_share as f64, sc.follower.arm.impedance.load_share as f64];
    assert_eq!(share.map(|c| (c * 10.0).round()), [6.0, 4.0]);
    for (i, (w, c)) in d.wrench.iter().zip(share).enumerate() {
        assert!((w[2] + c * weight).abs() < 1e-6, "robot {i}: {w:?}");
    }
}

/// The structured solve (Cholesky of each M, the grasp wrenches through the Schur complement) and
/// the dense LU of the whole system solve the same equations: on moving states of B2 and B3 under
/// arbitrary torques their accelerations and wrenches agree to rounding, and a factorisation
/// reused for a second torque gives what a fresh solve gives.
#[test]
fn the_structured_and_dense_solves_agree() {
    use tacit_sim::arms::closed_chain::KktSolver;
    fn check<const R: usize, const N: usize>(sc: &ArmScenario<R, N>) {
        let mut dense = sc.plant.clone();
        dense.solver = KktSolver::Dense;
        let structured = sc.plant.clone();
        assert_eq!(structured.solver, KktSolver::Structured, "the shipped plant solves by structure");
        for (k, twist) in
            [[0.0; 6], [0.3, -0.2, 0.1, 0.2, -0.1, 0.4], [-0.5, 0.4, -0.2, 0.0, 0.3, -0.6]].iter().enumerate()
        {
            let s = moving(sc, *twist);
            let f = structured.factor(&s).expect("a regular configuration factorises");
            for j in 0..3 {
                let tau: [SVector<f64, N>; 2] =
                    std::array::from_fn(|i| SVector::from_fn(|r, _| ((r * 7 + i * 3 + j * 5 + k) % 11) as f64 - 5.0));
                let a = dense.solve(&s, &tau).unwrap();
                let b = structured.solve(&s, &tau).unwrap();
                let c = f.solve(&tau).unwrap();
                let close = |x: &[f64], y: &[f64], what: &str| {
                    let scale = x.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                    for (u, v) in x.iter().zip(y) {
                        assert!((u - v).abs() <= 1e-9 * scale, "{what}: {u} against {v} (R = {R})");
                    }
                };
                for i in 0..2 {
                    close(a.qdd[i].as_slice(), b.qdd[i].as_slice(), "q̈");
                    close(a.wrench[i].as_slice(), b.wrench[i].as_slice(), "wrench");
                    assert_eq!(b.qdd[i], c.qdd[i]);
                    assert_eq!(b.wrench[i], c.wrench[i]);
                }
                close(a.xdd.as_slice(), b.xdd.as_slice(), "ẍ_o");
            }
        }
    }
    check(&PlanarScenario::load(&path("b2-planar-transport")).unwrap());
    check(&SpatialScenario::load(&path("b3-spatial-transport")).unwrap());
}

/// The integration step of the shipped B2 and B3 files is fine enough: under the torques a
/// closed-loop run commanded, replayed open loop from the same start for `ticks`, the plant at the
/// file's integrator and substeps stays where it is at eight times as many, to far less than the run-to-run
/// spread the f32 controllers' rounding gives the closed loop (10⁻⁴ m, the guide's
/// "Budgets and benchmarks"). Returns the worst object-position and joint differences.
fn replay_against_fine<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, ticks: usize) -> (f64, f64) {
    use tacit_sim::arms::closed_chain::Periods;
    let mut sim = tacit_sim::arms::ArmSim::new(sc, tacit_sim::LinkKind::InProc).unwrap();
    let mut torques = Vec::new();
    while let Some(r) = sim.step().unwrap() {
        if torques.len() == ticks {
            break;
        }
        torques.push([r.cmd_l.torque.map(|v| v as f64), r.cmd_f.torque.map(|v| v as f64)]);
    }
    let plant = &sc.plant;
    let run = |substeps: u32| {
        let h = 1.0 / sc.sim.control_rate_hz / substeps as f64;
        let mut periods = Periods::new(plant, &sc.initial);
        let mut s = sc.initial;
        let mut path = Vec::with_capacity(torques.len());
        for tau in &torques {
            let start = periods.at_sample(plant, &s, tau).expect("the replay stays solvable");
            s = periods.advance(plant, &s, tau, (h, substeps), &start).expect("the replay stays solvable").0;
            path.push(s);
        }
        path
    };
    let (coarse, fine) = (run(sc.sim.substeps), run(8 * sc.sim.substeps));
    let mut worst = (0.0f64, 0.0f64);
    for (a, b) in coarse.iter().zip(&fine) {
        worst.0 = worst.0.max((a.p - b.p).abs().max());
        for i in 0..2 {
            worst.1 = worst.1.max((a.q[i] - b.q[i]).abs().max());
        }
    }
    worst
}

#[test]
fn the_shipped_integration_steps_match_eight_times_finer_ones() {
    let b2 = PlanarScenario::load(&path("b2-planar-transport")).unwrap();
    let b3 = SpatialScenario::load(&path("b3-spatial-transport")).unwrap();
    // B2's plane is horizontal, so the whole 12 s replay stays near the run. B3's arms hang in gravity:
    // open loop they fall apart from the run within a second or two (and 8× finer steps fall
    // differently), so its replay is its first 0.5 s.
    let (t2, t3) = (b2.steps() as usize, 500);
    for (name, (dp, dq)) in [("B2", replay_against_fine(&b2, t2)), ("B3", replay_against_fine(&b3, t3))] {
        println!("{name}: shipped step against 8× finer, open-loop replay: |Δp_o| ≤ {dp:.1e} m, |Δq| ≤ {dq:.1e}");
        assert!(dp < 1e-7 && dq < 1e-7, "{name}: |Δp_o| {dp:.1e} m, |Δq| {dq:.1e}");
    }
}

/// `[plant] integrator` is read from the file (B3 ships Ralston's RK3, the rest RK4, the default),
/// and a method the plant does not have is refused by name, with the ones it has.
#[test]
fn the_integrator_is_the_files_choice_and_an_unknown_one_is_refused() {
    let text = std::fs::read_to_string(path("b3-spatial-transport")).unwrap();
    assert_eq!(SpatialScenario::parse(&text, "b3").unwrap().plant.integrator, Integrator::Rk3);
    let b2 = PlanarScenario::load(&path("b2-planar-transport")).unwrap();
    assert_eq!(b2.plant.integrator, Integrator::Rk4, "B2 sets none: the default");
    let bad = text.replace("integrator = \"rk3\"", "integrator = \"euler\"");
    assert_ne!(bad, text);
    let Err(e) = SpatialScenario::parse(&bad, "b3") else { panic!("euler was accepted") };
    let e = e.to_string();
    assert!(e.contains("euler") && e.contains("rk4") && e.contains("rk3"), "{e}");
}

/// RK3 is a method of lower order than RK4, not RK4 under another name: on B3's replay its error
/// against 8× finer steps is larger than RK4's, and both stay within the bound the shipped test sets.
#[test]
fn rk3_and_rk4_on_b3s_replay() {
    let mut b3 = SpatialScenario::load(&path("b3-spatial-transport")).unwrap();
    let rk3 = replay_against_fine(&b3, 500);
    b3.plant.integrator = Integrator::Rk4;
    let rk4 = replay_against_fine(&b3, 500);
    println!(
        "B3 replay against 8× finer steps: RK3 |Δp_o| {:.1e} m, |Δq| {:.1e}; RK4 {:.1e} m, {:.1e}",
        rk3.0, rk3.1, rk4.0, rk4.1
    );
    assert!(rk4.0 < rk3.0 && rk4.1 < rk3.1, "RK4 {rk4:?} against RK3 {rk3:?}");
    assert!(rk3.0 < 1e-7 && rk3.1 < 1e-7, "RK3 {rk3:?}");
}
