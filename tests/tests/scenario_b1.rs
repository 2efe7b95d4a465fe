//! Scenario B in one coordinate (thesis §3.3): the estimator's claims, the baseline, the sampled-data
//! force loop, load sharing, and link equivalence.

use tacit_controllers::manip::one_d::Estimator;
use tacit_sim::one_d::pair::{self, ManipRecord, ManipScenario, ManipSim};
use tacit_sim::LinkKind;

fn load(name: &str) -> ManipScenario {
    let p = tacit_sim::default_scenario_dir().join("manipulator").join(format!("{name}.toml"));
    ManipScenario::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn run(sc: &ManipScenario) -> (pair::ManipMetrics, Vec<ManipRecord>) {
    let mut recs = Vec::new();
    let m = pair::run(sc, LinkKind::InProc, |r| recs.push(*r)).unwrap();
    (m, recs)
}

fn rho_inf(sc: &ManipScenario) -> f64 {
    match sc.follower.estimator {
        Estimator::Ppc { rho_inf_m, .. } => rho_inf_m as f64,
        Estimator::Baseline { .. } => panic!("not a PPC scenario"),
    }
}

/// Sets both robots' task-space inertia (plant and controllers) and the impedance's target inertia.
fn with_masses(mut sc: ManipScenario, robot_kg: f64, target_kg: f64) -> ManipScenario {
    sc.plant.leader_mass_kg = robot_kg;
    sc.plant.follower_mass_kg = robot_kg;
    for i in [&mut sc.leader.impedance, &mut sc.follower.impedance] {
        i.robot_mass_kg = robot_kg as f32;
        i.target_inertia_kg = target_kg as f32;
    }
    sc
}

/// Theorem 3.1 and Corollary 3.2: |e| < ρ at every sample; after the transient |e_est| ≲ ρ_∞ and
/// |e_track| ≲ ((c_f + 1)/3)·ρ_∞.
#[test]
fn b1_ppc_estimator_keeps_its_bounds() {
    let sc = load("b1-sinusoid-1d");
    let (m, _) = run(&sc);
    assert_eq!(m.steps, sc.steps());
    assert!(m.diverged_at_s.is_none() && m.fault_ticks == 0);
    assert_eq!(m.funnel_violations, 0, "max |ξ| = {}", m.max_abs_xi);
    assert!(m.max_abs_xi < 1.0);
    let ri = rho_inf(&sc);
    let c_f = sc.follower.impedance.load_share as f64;
    assert!(m.tail_max_abs_e_est_m < 1.05 * ri, "tail |e_est| = {} vs ρ_∞ = {ri}", m.tail_max_abs_e_est_m);
    // Bounded by the funnel, not converging: the sinusoid's acceleration keeps it a fair share of ρ_∞.
    assert!(m.tail_max_abs_e_est_m > 0.1 * ri, "tail |e_est| = {}", m.tail_max_abs_e_est_m);
    let track_bound = (c_f + 1.0) / 3.0 * ri;
    assert!(
        m.tail_max_abs_e_track_m < 1.1 * track_bound,
        "tail |e_track| = {} vs ((c_f+1)/3)ρ_∞ = {track_bound}",
        m.tail_max_abs_e_track_m
    );
}

/// The linear baseline keeps an error set by the desired acceleration, at least 10× the PPC's, and
/// converges only when that acceleration is zero.
#[test]
fn b1_baseline_keeps_a_non_shrinking_error_but_converges_at_constant_velocity() {
    let ppc = run(&load("b1-sinusoid-1d")).0;
    let base_sc = load("b1-sinusoid-1d-baseline");
    let (base, recs) = run(&base_sc);
    assert!(base.diverged_at_s.is_none());
    assert!(
        base.tail_max_abs_e_est_m >= 10.0 * ppc.tail_max_abs_e_est_m,
        "baseline {} vs PPC {}",
        base.tail_max_abs_e_est_m,
        ppc.tail_max_abs_e_est_m
    );
    // Non-shrinking: the error amplitude in the last quarter matches the one in the third quarter.
    let n = recs.len();
    let amp = |r: &[ManipRecord]| r.iter().map(|x| (x.p_dl() - x.p_df()).abs()).fold(0.0, f64::max);
    let (q3, q4) = (amp(&recs[n / 2..3 * n / 4]), amp(&recs[3 * n / 4..]));
    assert!((q4 / q3 - 1.0).abs() < 0.05, "third quarter {q3}, last quarter {q4}");
    // A constant-velocity reference: p̈_dl = 0, and the baseline converges.
    let mut cv = base_sc.clone();
    cv.leader.trajectory.amplitude_m = 0.0;
    cv.leader.trajectory.velocity_mps = 0.05;
    let (m, _) = run(&cv);
    assert!(m.tail_max_abs_e_est_m < 1e-3, "constant velocity: tail |e_est| = {}", m.tail_max_abs_e_est_m);
}

/// The wrist force at a sample is the constraint force under the previous command. With the thesis's
/// law (target inertia = M_o) the force loop's gain is (M_i/M_o − 1): it diverges once M_i > 2 M_o.
/// The shipped mitigation (target inertia ≥ M_i/2, here = M_i) stays stable.
#[test]
fn sampled_force_loop_diverges_as_written_and_the_mitigation_holds() {
    let base = load("b1-sinusoid-1d");
    let m_o = base.plant.object_mass_kg;
    // Unstable: the grasp force grows until it passes the wrist sensor's range (the controllers then
    // fault to zero force, a safe stop) or the state leaves the physical range.
    let diverges = |robot: f64, target: f64| {
        let m = run(&with_masses(base.clone(), robot, target)).0;
        m.fault_ticks > 0 || m.diverged_at_s.is_some()
    };
    // The measured limit of the law as written: stable at 1.9·M_o, diverging at 2.1·M_o.
    assert!(!diverges(1.9 * m_o, m_o), "the thesis's law diverged below 2·M_o");
    assert!(diverges(2.1 * m_o, m_o), "the thesis's law stayed stable above 2·M_o");
    assert!(diverges(3.0 * m_o, m_o));
    // Mitigation: target inertia = M_i, at three times the object's inertia.
    let sc = with_masses(base.clone(), 3.0 * m_o, 3.0 * m_o);
    let (m, _) = run(&sc);
    assert!(m.diverged_at_s.is_none() && m.fault_ticks == 0);
    assert_eq!(m.funnel_violations, 0);
    let ri = rho_inf(&sc);
    assert!(m.tail_max_abs_e_est_m < 1.05 * ri && m.tail_max_abs_e_track_m < ri, "{m:?}");
    // And its own limit: target inertia just above M_i/2 is stable, just below diverges.
    assert!(!diverges(3.0 * m_o, 0.55 * 3.0 * m_o));
    assert!(diverges(3.0 * m_o, 0.45 * 3.0 * m_o));
}

/// At steady state each wrist carries its share of the object's inertial and gravity load, in
/// proportion to c_i, plus its internal-force set point.
#[test]
fn load_sharing_follows_the_coefficients() {
    let mut sc = load("b1-sinusoid-1d");
    sc.plant.gravity_mps2 = 9.81;
    for (i, c, f) in [(&mut sc.leader.impedance, 0.7f32, 5.0f32), (&mut sc.follower.impedance, 0.3, -5.0)] {
        i.gravity_mps2 = 9.81;
        i.load_share = c;
        i.internal_force_n = f;
    }
    let (m, recs) = run(&sc);
    assert!(m.diverged_at_s.is_none());
    assert_eq!(m.funnel_violations, 0);
    let (res_l, res_f) = pair::load_share_residuals(&sc, &recs);
    let weight = sc.plant.object_mass_kg * 9.81;
    assert!(
        res_l < 0.01 * weight && res_f < 0.01 * weight,
        "residuals {res_l} N, {res_f} N (object weight {weight} N)"
    );
    // The shares really differ: the leader carries 0.7 of the weight, the follower 0.3.
    let last = recs.last().unwrap();
    assert!((last.f_l - (5.0 - 0.7 * weight)).abs() < 0.05 * weight, "F_l = {}", last.f_l);
    assert!((last.f_f - (-5.0 - 0.3 * weight)).abs() < 0.05 * weight, "F_f = {}", last.f_f);
}

/// `inproc` and `bytes` give bit-identical runs on every B scenario.
#[test]
fn b1_links_are_bit_identical() {
    for name in ["b1-sinusoid-1d", "b1-sinusoid-1d-baseline"] {
        let sc = load(name);
        let mut a = ManipSim::new(&sc, LinkKind::InProc).unwrap();
        let mut b = ManipSim::new(&sc, LinkKind::Bytes).unwrap();
        let bits = |r: &ManipRecord| {
            let c = |c: &tacit_controllers::manip::one_d::ManipCommand| {
                (c.force_n.to_bits(), c.desired_m.to_bits(), c.status.word(), c.status.funnel_margin.to_bits())
            };
            (r.p_o.to_bits(), r.v_o.to_bits(), r.f_l.to_bits(), r.f_f.to_bits(), c(&r.cmd_l), c(&r.cmd_f))
        };
        loop {
            match (a.step().unwrap().map(bits), b.step().unwrap().map(bits)) {
                (None, None) => break,
                (x, y) => assert_eq!(x, y, "{name}: inproc and bytes differ"),
            }
        }
    }
}

/// The follower's sensor frame holds its own position, velocity and wrist force, and nothing else.
#[test]
fn manipulator_frames_hold_only_own_sensors() {
    let tacit_controllers::manip::one_d::ManipSensors { position_m, velocity_mps, force_n } = Default::default();
    assert_eq!([position_m, velocity_mps, force_n], [0.0; 3]);
}
