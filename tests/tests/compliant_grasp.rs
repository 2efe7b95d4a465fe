//! The closed chain with compliant grasps ([plant] grasp_stiffness_n_per_m, ...): the object a free
//! body held by spring-dampers. Checked against the rigid plant it tends to, a static deflection,
//! its energy, and its refusals.

use nalgebra::{SVector, Vector3};
use tacit_sim::arms::closed_chain::{ChainState, ClosedChain, GraspCompliance};
use tacit_sim::arms::{ArmSim, PlanarScenario};
use tacit_sim::link::LinkKind;

fn b2_text() -> String {
    let p = tacit_sim::default_scenario_dir().join("manipulator").join("b2-planar-transport.toml");
    std::fs::read_to_string(p).unwrap()
}

/// B2 with `plant_lines` in `[plant]` and `substeps` substeps.
fn b2_with(plant_lines: &str, substeps: u32) -> String {
    b2_text()
        .replace("[plant]\n", &format!("[plant]\n{plant_lines}"))
        .replace("\nsubsteps = 1\n", &format!("\nsubsteps = {substeps}\n"))
}

fn grasp(k: f64, zeta: f64) -> String {
    format!(
        "grasp_stiffness_n_per_m = {k:e}\ngrasp_stiffness_nm_per_rad = {:e}\ngrasp_damping_ratio = {zeta}\n",
        k / 10.0
    )
}

/// B2 with a compliant grasp of `k` N/m at the fewest substeps (a power of two) the loader accepts.
fn compliant_b2(k: f64) -> (PlanarScenario, u32) {
    for sub in (0..10).map(|p| 1u32 << p) {
        if let Ok(sc) = PlanarScenario::parse(&b2_with(&grasp(k, 0.7), sub), "b2-compliant") {
            return (sc, sub);
        }
    }
    panic!("no substeps up to 512 accepted for k = {k}");
}

/// The torques of the rigid plant's whole closed-loop B2 run, and its object positions.
fn rigid_run(sc: &PlanarScenario) -> (Vec<[SVector<f64, 6>; 2]>, Vec<Vector3<f64>>) {
    let mut sim = ArmSim::new(sc, LinkKind::InProc).unwrap();
    let (mut torques, mut path) = (Vec::new(), Vec::new());
    while let Some(r) = sim.step().unwrap() {
        torques.push([r.cmd_l.torque.map(|v| v as f64), r.cmd_f.torque.map(|v| v as f64)]);
        path.push(sim.state().p);
    }
    (torques, path)
}

/// The object's positions under `torques` replayed open loop on `sc`'s plant.
fn replay(sc: &PlanarScenario, torques: &[[SVector<f64, 6>; 2]]) -> Vec<Vector3<f64>> {
    let h = 1.0 / sc.sim.control_rate_hz / sc.sim.substeps as f64;
    let mut s = sc.initial;
    torques
        .iter()
        .map(|tau| {
            for _ in 0..sc.sim.substeps {
                s = sc.plant.step(&s, tau, h).expect("the replay stays solvable");
            }
            s.p
        })
        .collect()
}

/// The rigid plant's 12 s of B2 torques replayed open loop on ever stiffer grasps: the object's
/// path tends to the rigid plant's, the gap falling about as 1/k (the springs' deflection under the
/// same wrenches): 1.1e-4 m at 10⁵ N/m, 1.1e-5 m at 10⁶ N/m.
#[test]
fn a_stiff_compliant_grasp_approaches_the_rigid_plant() {
    let rigid_sc = PlanarScenario::parse(&b2_text(), "b2").unwrap();
    let (torques, rigid) = rigid_run(&rigid_sc);
    assert_eq!(replay(&rigid_sc, &torques), rigid, "the replay is the run");
    let gap = |k: f64| {
        let (sc, sub) = compliant_b2(k);
        let p = replay(&sc, &torques);
        let d = p.iter().zip(&rigid).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        eprintln!("k = {k:e} N/m ({sub} substeps): max |p_o − p_o,rigid| over 12 s = {d:.3e} m");
        d
    };
    let (soft, stiff) = (gap(1.0e5), gap(1.0e6));
    assert!(stiff < 2e-5, "at 1e6 N/m the object is {stiff} m from the rigid plant's");
    assert!(stiff < soft / 8.0, "ten times stiffer closes the gap only from {soft} to {stiff}");
}

/// Each robot pushes its hand along the bar with τ = J_iᵀ u_i (a 20 N squeeze, no net force) and
/// damps its joints: the chain settles with each hand displaced from its grasp by u_i/k (F = −k e).
#[test]
fn the_static_deflection_under_a_squeeze_is_f_over_k() {
    let sc = PlanarScenario::parse(&b2_text(), "b2").unwrap();
    let k = 2.0e4;
    let cc = ClosedChain {
        compliance: Some(GraspCompliance { stiffness_n_per_m: k, stiffness_nm_per_rad: 2.0e3, damping_ratio: 0.7 }),
        ..sc.plant.clone()
    };
    let mut s = sc.initial;
    let axis = s.rot * Vector3::x();
    let u = [-20.0, 20.0].map(|f| SVector::<f64, 3>::new(f * axis.x, f * axis.y, 0.0));
    let h = 1e-4;
    assert!(cc.fastest_grasp_rate(&s).unwrap() * h < 0.5);
    for _ in 0..30_000 {
        let tau = [0, 1].map(|i| {
            let j = tacit_sim::arms::closed_chain::task_jacobian::<3, 6>(&cc.robots[i].chain.jacobian(&s.q[i]));
            j.transpose() * u[i] - s.qd[i] * 20.0
        });
        s = cc.step(&s, &tau, h).expect("solvable");
    }
    let wrists = cc.grasp_wrenches(&s).unwrap();
    for (i, (ui, w)) in u.iter().zip(&wrists).enumerate() {
        let e = cc.grasp_error(&s, i);
        let want = ui / k;
        eprintln!("robot {i}: deflection {e:?}, u/k {want:?}");
        assert!((e - want).norm() < 1e-3 * want.norm(), "robot {i}: deflection {e:?}, u/k = {want:?}");
        assert!((w + ui).norm() < 1e-3 * ui.norm(), "robot {i}: wrist {w:?} against push {ui:?}");
    }
}

/// Free motion with undamped grasps (no torques, no gravity in the plane): kinetic plus spring
/// energy does not grow over 2 s, while the springs do work (the free bodies would part).
#[test]
fn undamped_free_motion_does_not_gain_energy() {
    let sc = PlanarScenario::parse(&b2_text(), "b2").unwrap();
    let cc = ClosedChain {
        compliance: Some(GraspCompliance { stiffness_n_per_m: 2.0e4, stiffness_nm_per_rad: 2.0e3, damping_ratio: 0.0 }),
        ..sc.plant.clone()
    };
    // The bar slides and turns; every joint of both robots starts moving with the same velocities,
    // which the grasps do not allow, so the springs take it up.
    let mut s: ChainState<6> = sc.initial;
    s.v = Vector3::new(0.2, -0.1, 0.0);
    s.w = Vector3::new(0.0, 0.0, 0.3);
    s.qd = [SVector::from_element(0.1), SVector::from_element(-0.1)];
    let energy = |s: &ChainState<6>| cc.kinetic_energy(s) + cc.potential_energy(s) + cc.spring_energy(s);
    let e0 = energy(&s);
    let h = 1e-4;
    assert!(cc.fastest_grasp_rate(&s).unwrap() * h < 0.5);
    let (mut peak_spring, mut worst_gain) = (0.0f64, f64::NEG_INFINITY);
    for _ in 0..20_000 {
        s = cc.step(&s, &[SVector::zeros(); 2], h).expect("solvable");
        peak_spring = peak_spring.max(cc.spring_energy(&s));
        worst_gain = worst_gain.max(energy(&s) - e0);
    }
    eprintln!(
        "E0 = {e0:.4} J, largest gain {worst_gain:.2e} J, final loss {:.2e} J, peak spring energy {peak_spring:.3e} J",
        e0 - energy(&s)
    );
    assert!(peak_spring > 1e-3 * e0, "the springs did no work: {peak_spring}");
    assert!(worst_gain < 1e-9 * e0, "energy grew by {worst_gain} J from {e0} J");
    assert!(e0 - energy(&s) < 1e-3 * e0, "RK4 lost {} J of {e0} J", e0 - energy(&s));
}

#[test]
fn bad_grasp_keys_are_refused_naming_the_key() {
    let cases = [
        (
            "grasp_stiffness_n_per_m = -1.0\ngrasp_stiffness_nm_per_rad = 1e3\ngrasp_damping_ratio = 0.7\n",
            "plant.grasp_stiffness_n_per_m",
            "> 0",
        ),
        (
            "grasp_stiffness_n_per_m = 0.0\ngrasp_stiffness_nm_per_rad = 1e3\ngrasp_damping_ratio = 0.7\n",
            "plant.grasp_stiffness_n_per_m",
            "> 0",
        ),
        (
            "grasp_stiffness_n_per_m = nan\ngrasp_stiffness_nm_per_rad = 1e3\ngrasp_damping_ratio = 0.7\n",
            "plant.grasp_stiffness_n_per_m",
            "finite",
        ),
        (
            "grasp_stiffness_n_per_m = 1e4\ngrasp_stiffness_nm_per_rad = inf\ngrasp_damping_ratio = 0.7\n",
            "plant.grasp_stiffness_nm_per_rad",
            "finite",
        ),
        (
            "grasp_stiffness_n_per_m = 1e4\ngrasp_stiffness_nm_per_rad = 1e3\ngrasp_damping_ratio = -0.1\n",
            "plant.grasp_damping_ratio",
            "≥ 0",
        ),
        ("grasp_stiffness_n_per_m = 1e4\ngrasp_damping_ratio = 0.7\n", "plant.grasp_stiffness_nm_per_rad", "missing"),
        ("grasp_stiffness_n_per_m = 1e4\ngrasp_stiffness_nm_per_rad = 1e3\n", "plant.grasp_damping_ratio", "missing"),
        ("grasp_damping_ratio = 0.7\n", "plant.grasp_stiffness_n_per_m", "missing"),
    ];
    for (lines, key, why) in cases {
        let err = PlanarScenario::parse(&b2_with(lines, 64), "bad").expect_err(lines);
        assert_eq!(err.key(), Some(key), "{lines}: {err}");
        assert!(err.to_string().contains(why), "{lines}: {err}");
    }
    // Too few substeps for the grasp's fastest mode: refused, with the number that would do.
    let err = PlanarScenario::parse(&b2_with(&grasp(2.0e4, 0.7), 1), "few").expect_err("one substep");
    assert_eq!(err.key(), Some("sim.substeps"), "{err}");
    let need: u32 =
        err.to_string().split("sim.substeps = ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(PlanarScenario::parse(&b2_with(&grasp(2.0e4, 0.7), need), "enough").is_ok());
    assert!(PlanarScenario::parse(&b2_with(&grasp(2.0e4, 0.7), need - 1), "one short").is_err());
}
