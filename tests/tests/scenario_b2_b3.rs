//! Scenarios B2 (planar) and B3 (spatial) on the closed-chain plant: the stated bounds, load
//! sharing and internal force, the sampled-data force loop in many coordinates, the one rule, and
//! link equivalence.

use nalgebra::{SMatrix, SVector};
use tacit_controllers::manip::arms::ArmSensors;
use tacit_sim::arms::{self, ArmMetrics, ArmRecord, ArmScenario, ArmSim, PlanarScenario, SpatialScenario};
use tacit_sim::LinkKind;

fn path(name: &str) -> std::path::PathBuf {
    tacit_sim::default_scenario_dir().join("manipulator").join(format!("{name}.toml"))
}

fn b2() -> PlanarScenario {
    PlanarScenario::load(&path("b2-planar-transport")).unwrap_or_else(|e| panic!("{e}"))
}

fn b3() -> SpatialScenario {
    SpatialScenario::load(&path("b3-spatial-transport")).unwrap_or_else(|e| panic!("{e}"))
}

fn run<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, link: LinkKind) -> (ArmMetrics, Vec<ArmRecord<R, N>>) {
    let mut recs = Vec::new();
    let m = arms::run(sc, link, &Default::default(), |r| recs.push(*r)).unwrap_or_else(|e| panic!("{e:#}"));
    (m, recs)
}

fn assert_claims<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, m: &ArmMetrics) {
    for c in arms::claims(sc, m) {
        assert!(c.holds, "{}: `{}` does not hold: {m:#?}", sc.name, c.text);
    }
}

/// B2: the bar follows the leader's waypoints within the stated bounds, grasp forces stay within
/// limits, the estimation error never leaves its funnel, and the run ends on the last waypoint.
#[test]
fn b2_tracks_the_waypoints_within_its_bounds() {
    let sc = b2();
    let (m, recs) = run(&sc, LinkKind::InProc);
    assert_eq!(m.steps, sc.steps());
    assert_claims(&sc, &m);
    assert_eq!(m.funnel_violations, 0);
    // The rigid grasps hold in the plant (Baumgarte keeps the drift at round-off).
    assert!(m.max_grasp_constraint_error < 1e-8, "grasp drift {}", m.max_grasp_constraint_error);
    let last = recs.last().unwrap();
    let goal = sc.leader.path.waypoints.last().unwrap().pose.map(|v| v as f64);
    assert!((last.pose - goal).abs().max() < 2e-3, "ended at {:?}, goal {:?}", last.pose, goal);
    // The follower's estimate converged onto the leader's desired path, well inside ρ_∞ = 0.01.
    assert!(m.tail_max_abs_e_est.iter().all(|e| *e < 0.005), "{:?}", m.tail_max_abs_e_est);
}

/// B3: the box is lifted and carried past the post within the stated bounds, and clears it.
#[test]
fn b3_lifts_the_box_past_the_obstacle_within_its_bounds() {
    let sc = b3();
    let (m, recs) = run(&sc, LinkKind::InProc);
    assert_claims(&sc, &m);
    let clearance = m.min_obstacle_clearance_m.expect("B3 has an obstacle");
    assert!(clearance >= sc.claims.min_obstacle_clearance_m, "clearance {clearance}");
    let last = recs.last().unwrap();
    // Lifted by 0.2 m, and brought to the field's goal.
    assert!((last.pose[2] - 1.0).abs() < 2e-3, "z = {}", last.pose[2]);
    assert!((last.pose[0] - 3.0).abs() < 0.05 && last.pose[1].abs() < 0.05, "ended at {:?}", last.pose);
    // The path really went round: somewhere it deviated from the straight line by more than the
    // post's offset would allow a straight carry.
    let min_y = recs.iter().map(|r| r.pose[1]).fold(f64::INFINITY, f64::min);
    assert!(min_y < -0.3, "never swerved (min y = {min_y})");
}

/// (3.12) at steady state, in B3 with gravity: each wrist carries its share c_i of the box's
/// weight, and the measured wrenches' internal part is the set squeeze.
#[test]
fn b3_each_robot_carries_its_share_and_the_set_internal_force() {
    let sc = b3();
    let (m, recs) = run(&sc, LinkKind::InProc);
    let weight = sc.plant.object_mass_kg * 9.81;
    let (cl, cf) = (sc.leader.arm.impedance.load_share as f64, sc.follower.arm.impedance.load_share as f64);
    let last = recs.last().unwrap();
    // The wrench the box exerts on each hand is downward: −c_i M_o g.
    let (fl, ff) = (last.wrench[0][2], last.wrench[1][2]);
    assert!((fl + cl * weight).abs() < 0.01 * weight, "leader carries {fl} N, share {}", -cl * weight);
    assert!((ff + cf * weight).abs() < 0.01 * weight, "follower carries {ff} N, share {}", -cf * weight);
    assert!(((fl / ff) - cl / cf).abs() < 0.03, "ratio {} vs c_l/c_f = {}", fl / ff, cl / cf);
    // Over the last quarter, every wrench matches F_d,i of (3.12) evaluated on the true state.
    for (i, r) in m.tail_load_share_residual_n.iter().enumerate() {
        assert!(*r < 0.02 * weight, "robot {i}: residual {r} N");
    }
    // The internal part: what is left of the leader's wrench once its share of the load is taken
    // out, F_l + J_ol⁻ᵀ c_l G_o (at rest the load is the weight), against the set squeeze projected
    // through I − G^#G (3.9).
    let rot = *nalgebra::Rotation3::new(last.pose.fixed_rows::<3>(3).into_owned()).matrix();
    let jo = tacit_sim::arms::closed_chain::object_jacobian::<6>;
    let (j0, j1) = (jo(&(rot * sc.plant.robots[0].grasp)), jo(&(rot * sc.plant.robots[1].grasp)));
    let load = SVector::<f64, 6>::new(0.0, 0.0, weight, 0.0, 0.0, 0.0);
    let internal0 = last.wrench[0] + j0.try_inverse().unwrap().transpose() * load * cl;
    let ggt_inv = (j0.transpose() * j0 + j1.transpose() * j1).try_inverse().unwrap();
    let set = sc.leader.arm.impedance.internal_wrench.map(|v| v as f64);
    let mut rot6 = SMatrix::<f64, 6, 6>::zeros();
    rot6.fixed_view_mut::<3, 3>(0, 0).copy_from(&rot);
    rot6.fixed_view_mut::<3, 3>(3, 3).copy_from(&rot);
    let set_w = rot6 * set;
    let want = set_w - j0 * (ggt_inv * (j0.transpose() * set_w - j1.transpose() * set_w));
    assert!(want.norm() > 5.0, "the set squeeze is internal and survives the projection");
    assert!((internal0 - want).norm() < 0.3, "internal wrench {internal0:?}, set {want:?}");
}

/// The sampled-data force loop in six coordinates: B3's bases are heavy at the hand, and the
/// thesis's law (M_t = M_o) diverges; the shipped M_t = 3 M_o holds (the last test above), as does
/// everything measured from 1.8 M_o up; 1.6 M_o does not.
#[test]
fn b3_thesis_law_diverges_and_the_mitigation_holds() {
    let mut sc = b3();
    sc.sim.duration_s = 3.0;
    for (ratio, stable) in [(1.0, false), (1.6, false), (1.8, true), (30.0, true)] {
        for arm in [&mut sc.leader.arm, &mut sc.follower.arm] {
            arm.impedance.target_inertia_ratio = ratio;
        }
        let (m, _) = run(&sc, LinkKind::InProc);
        assert_eq!(m.diverged_at_s.is_none(), stable, "M_t = {ratio} M_o: {m:#?}");
        if stable {
            assert_eq!(m.funnel_violations, 0, "M_t = {ratio} M_o");
        }
    }
}

/// The one rule, by construction: a robot's sensor frame is its own joints and its own wrist.
/// Whatever the other robot does, and whatever the leader wants, the follower's frame is the same.
#[test]
fn the_follower_frame_carries_nothing_of_the_leader() {
    let sc = b2();
    let s = sc.initial;
    let wrench = [SVector::<f64, 3>::new(1.0, 2.0, 3.0), SVector::<f64, 3>::new(-4.0, 5.0, -6.0)];
    let frame = ArmSim::<3, 6>::sample(&s, &wrench, 1);
    // The frame's type has exactly these fields: adding one fails to compile here.
    let ArmSensors { q, qd, wrench: w } = frame;
    assert_eq!(q, s.q[1].map(|v| v as f32));
    assert_eq!(qd, s.qd[1].map(|v| v as f32));
    assert_eq!(w, wrench[1].map(|v| v as f32));
    // Move the leader's joints, its wrist, and the object state it alone would see: nothing changes.
    let mut other = s;
    other.q[0] += SVector::<f64, 6>::repeat(0.3);
    other.qd[0] += SVector::<f64, 6>::repeat(-1.0);
    let wrench2 = [SVector::<f64, 3>::new(100.0, -50.0, 9.0), wrench[1]];
    assert_eq!(ArmSim::<3, 6>::sample(&other, &wrench2, 1), frame);
}

/// Every record of a run as raw bits.
fn bits<const R: usize, const N: usize>(recs: &[ArmRecord<R, N>]) -> Vec<u64> {
    let mut v = Vec::new();
    for r in recs {
        v.push(r.t.to_bits());
        for x in r.pose.iter().chain(r.twist.iter()).chain(r.wrench[0].iter()).chain(r.wrench[1].iter()) {
            v.push(x.to_bits());
        }
        for c in [&r.cmd_l, &r.cmd_f] {
            v.extend(c.torque.iter().chain(c.task_force.iter()).chain(c.desired.iter()).map(|x| x.to_bits() as u64));
            v.push(c.status.word() as u64);
        }
    }
    v
}

/// `inproc` and `bytes` give bit-identical runs on B2 and B3.
#[test]
fn inproc_and_bytes_are_bit_identical_on_b2_and_b3() {
    let sc = b2();
    let (ma, a) = run(&sc, LinkKind::InProc);
    let (mb, b) = run(&sc, LinkKind::Bytes);
    assert_eq!(a.len() as u64, sc.steps());
    assert!(bits(&a) == bits(&b), "B2 differs between links");
    assert_eq!(ma.funnel_violations, mb.funnel_violations);
    let sc = b3();
    let (_, a) = run(&sc, LinkKind::InProc);
    let (_, b) = run(&sc, LinkKind::Bytes);
    assert_eq!(a.len() as u64, sc.steps());
    assert!(bits(&a) == bits(&b), "B3 differs between links");
}

/// Bad scenario parameters are refused before the run, naming the key.
#[test]
fn bad_b2_parameters_are_refused_by_name() {
    let text = std::fs::read_to_string(path("b2-planar-transport")).unwrap();
    let cases = [
        ("load_share = 0.3", "load_share = 0.4", "follower.load_share"),
        ("damping_per_s = 6.0", "damping_per_s = -1.0", "impedance.damping_per_s"),
        ("rho0 = [0.2, 0.2, 0.2]", "rho0 = [0.2, 0.005, 0.2]", "estimator.rho0"),
        ("joint_position = 20.0", "joint_position = 1.0", "initial.leader_posture"),
        ("t_s = 4.0", "t_s = -1.0", "waypoints.t_s"),
        ("mass_kg = 4.0", "mass_kg = 0.0", "object.mass_kg"),
    ];
    for (from, to, key) in cases {
        assert!(text.contains(from), "{from}");
        let bad = text.replacen(from, to, 1);
        let err = PlanarScenario::parse(&bad, "test.toml").err().unwrap_or_else(|| panic!("{to} accepted"));
        assert!(err.to_string().contains(key), "{to}: {err}");
    }
    // A vector of the wrong length names where it is and what it must be.
    let short = text.replacen("gain = [0.5, 0.5, 0.5]", "gain = [0.5, 0.5]", 1);
    let err = PlanarScenario::parse(&short, "test.toml").expect_err("a 2-vector for 3 coordinates").to_string();
    assert!(err.contains("follower.estimator") && err.contains("expected 3 values"), "{err}");
    let short = text.replacen("internal_wrench = [-10.0, 0.0, 0.0]", "internal_wrench = [-10.0, 0.0]", 1);
    let err = PlanarScenario::parse(&short, "test.toml").expect_err("a 2-vector for 3 coordinates").to_string();
    assert!(err.contains("internal_wrench") && err.contains("expected 3 values"), "{err}");
}

/// The follower's link silent for 0.2 s in B2 (past hold_ticks): it answers zero torque with
/// `LinkLost`, and when frames return it restarts its estimate from the bar's pose (`resume`): the
/// run stays bounded and ends converged. Without the restart the stale estimate, far outside its
/// funnel, saturated and blew the closed chain up at the moment the link came back.
#[test]
fn b2_follower_link_loss_recovers() {
    let text = std::fs::read_to_string(path("b2-planar-transport")).unwrap();
    let faults = "[faults]\nseed = 2\n[faults.follower]\nsilent_s = [[3.0, 3.2]]\n";
    let sc = PlanarScenario::parse(&format!("{text}\n{faults}"), "b2+faults").unwrap();
    let (m, recs) = run(&sc, LinkKind::InProc);
    assert!(m.diverged_at_s.is_none() && m.steps == sc.steps(), "{m:#?}");
    let lost: Vec<_> = recs.iter().filter(|r| r.cmd_f.status.mode == tacit_controllers::Mode::LinkLost).collect();
    // 200 silent ticks, the first hold_ticks of them on the held frame.
    assert_eq!(lost.len(), 200 - sc.sim.hold_ticks as usize);
    // And the run says so: 200 follower frames silenced, none of the leader's.
    assert_eq!(m.fault_counts[1].sensor_frames_silenced, 200, "{:?}", m.fault_counts);
    assert_eq!(m.fault_counts[0], Default::default(), "{:?}", m.fault_counts);
    assert!(lost.iter().all(|r| r.cmd_f.torque.iter().all(|t| *t == 0.0)));
    assert!(m.tail_max_abs_e_track.iter().all(|e| *e < 0.005), "{:?}", m.tail_max_abs_e_track);
    assert!(m.tail_max_abs_e_est.iter().all(|e| *e < 0.005), "{:?}", m.tail_max_abs_e_est);
}
