//! N robots in one coordinate (`docs/n-followers.md`): N = 2 through the team path is B1 bit for bit,
//! B4's funnels, bound, weighted mean and load shares, the largest team, the links, and the team
//! files refused by key.

use tacit_controllers::manip::one_d::{Estimator, Integration, ManipCommand};
use tacit_sim::one_d::pair::{ManipRecord, ManipScenario, ManipSim};
use tacit_sim::one_d::team::{self, TeamRecord, TeamScenario, TeamSim};
use tacit_sim::LinkKind;
use tacit_tests::team_record_bits;

use super::{dir, load_b1, load_team, rho_inf, run, vertical};

fn fnv(h: &mut u64, x: u64) {
    for b in x.to_le_bytes() {
        *h ^= b as u64;
        *h = h.wrapping_mul(0x100_0000_01b3);
    }
}

/// FNV-1a over every bit of a two-robot run: object state, forces, and both commands.
fn fingerprint(mut next: impl FnMut() -> Option<([f64; 5], [ManipCommand; 2])>) -> (u64, u64) {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut n = 0;
    while let Some((x, cmds)) = next() {
        for v in x {
            fnv(&mut h, v.to_bits());
        }
        for c in &cmds {
            fnv(&mut h, c.force_n.to_bits() as u64);
            fnv(&mut h, c.desired_m.to_bits() as u64);
            fnv(&mut h, c.status.word() as u64);
            fnv(&mut h, c.status.funnel_margin.to_bits() as u64);
        }
        n += 1;
    }
    (h, n)
}

/// A B1 file written as a team file with one `[[follower]]` (the N-robot loader and plant).
fn b1_as_team_toml(sc: &ManipScenario) -> String {
    let imp = |i: &tacit_controllers::manip::one_d::ImpedanceParams| {
        format!(
            "robot_mass_kg = {:?}\nobject_mass_kg = {:?}\ngravity_mps2 = {:?}\nload_share = {:?}\ninternal_force_n = {:?}\n\
             damping_per_s = {:?}\nstiffness_per_s2 = {:?}\ntarget_inertia_kg = {:?}\ngrasp_offset_m = {:?}\n\
             force_range_n = {:?}\nposition_range_m = {:?}\nvelocity_range_mps = {:?}\n",
            i.robot_mass_kg,
            i.object_mass_kg,
            i.gravity_mps2,
            i.load_share,
            i.internal_force_n,
            i.damping_per_s,
            i.stiffness_per_s2,
            i.target_inertia_kg,
            i.grasp_offset_m,
            i.force_range_n,
            i.position_range_m,
            i.velocity_range_mps
        )
    };
    let est = match sc.follower.estimator {
        Estimator::Ppc { rho0_m, rho_inf_m, decay_per_s, gain_mps, integration } => {
            let form = tacit_sim::one_d::team::integration_name(integration);
            format!(
                "kind = \"ppc\"\nrho0_m = {rho0_m:?}\nrho_inf_m = {rho_inf_m:?}\ndecay_per_s = {decay_per_s:?}\ngain_mps = {gain_mps:?}\nintegration = \"{form}\"\n"
            )
        }
        Estimator::Baseline { kp_per_s2, kv_per_s } => {
            format!("kind = \"baseline\"\nkp_per_s2 = {kp_per_s2:?}\nkv_per_s = {kv_per_s:?}\n")
        }
    };
    let (p, t) = (&sc.plant, &sc.leader.trajectory);
    format!(
        "kind = \"manipulator-1d-team\"\nname = \"{}-team\"\ndescription = \"B1 through the team loader\"\n\
         [sim]\ncontrol_rate_hz = {:?}\nduration_s = {:?}\nsubsteps = {}\n\
         [plant]\nobject_mass_kg = {:?}\ngravity_mps2 = {:?}\nrobot_mass_kg = [{:?}, {:?}]\ngrasp_offset_m = [{:?}, {:?}]\n\
         [initial]\nobject_position_m = {:?}\nobject_velocity_mps = {:?}\n\
         [leader.impedance]\n{}[leader.trajectory]\noffset_m = {:?}\nvelocity_mps = {:?}\namplitude_m = {:?}\nfrequency_hz = {:?}\n\
         [[follower]]\n[follower.impedance]\n{}[follower.estimator]\n{}",
        sc.name,
        sc.sim.control_rate_hz,
        sc.sim.duration_s,
        sc.sim.substeps,
        p.object_mass_kg,
        p.gravity_mps2,
        p.leader_mass_kg,
        p.follower_mass_kg,
        p.leader_grasp_offset_m,
        p.follower_grasp_offset_m,
        sc.initial.object_position_m,
        sc.initial.object_velocity_mps,
        imp(&sc.leader.impedance),
        t.offset_m,
        t.velocity_mps,
        t.amplitude_m,
        t.frequency_hz,
        imp(&sc.follower.impedance),
        est
    )
}

/// N = 2 through the N-robot path (team TOML loader, N-body plant, followers configured with N = 2
/// and c_l) is bit-identical to B1, tick by tick, and both equal the B1 runs of the code before the
/// N-robot generalisation (fingerprints taken at commit 7a72b60 with this same hash).
#[test]
fn n2_through_the_team_path_is_bit_identical_to_b1() {
    for (name, before) in
        [("b1-sinusoid-1d", 0x691b_0a22_a95f_755au64), ("b1-sinusoid-1d-baseline", 0xf730_684a_63ea_4424)]
    {
        let mut b1 = load_b1(name);
        // The fingerprints are of B1 as it shipped then, with the Euler step (study 5 later chose Taylor2).
        if let Estimator::Ppc { integration, .. } = &mut b1.follower.estimator {
            *integration = Integration::Euler;
        }
        let text = b1_as_team_toml(&b1);
        let tm = TeamScenario::parse(&text, "b1-as-team").unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(tm.robots(), 2);
        assert_eq!(tm.followers[0].team.robots, 2);
        let mut old = ManipSim::new(&b1, LinkKind::InProc).unwrap();
        let mut new = TeamSim::new(&tm, LinkKind::InProc).unwrap();
        let old_bits = |r: &ManipRecord| ([r.p_o, r.v_o, r.a_o, r.f_l, r.f_f], [r.cmd_l, r.cmd_f]);
        let new_bits =
            |r: &TeamRecord| ([r.p_o, r.v_o, r.a_o, r.forces[0], r.forces[1]], [r.commands[0], r.commands[1]]);
        let mut ticks = 0;
        loop {
            match (old.step().unwrap().map(old_bits), new.step().unwrap().map(new_bits)) {
                (None, None) => break,
                (Some(a), Some(b)) => {
                    let bits = |x: &([f64; 5], [ManipCommand; 2])| {
                        (
                            x.0.map(f64::to_bits),
                            x.1.map(|c| (c.force_n.to_bits(), c.desired_m.to_bits(), c.status.word())),
                        )
                    };
                    assert_eq!(bits(&a), bits(&b), "{name}: tick {ticks}");
                    ticks += 1;
                }
                _ => panic!("{name}: runs of different length"),
            }
        }
        assert_eq!(ticks, b1.steps());
        let mut sim = TeamSim::new(&tm, LinkKind::InProc).unwrap();
        let (h, n) = fingerprint(|| {
            sim.step()
                .unwrap()
                .map(|r| ([r.p_o, r.v_o, r.a_o, r.forces[0], r.forces[1]], [r.commands[0], r.commands[1]]))
        });
        assert_eq!(n, 60_000);
        assert_eq!(h, before, "{name}: the team path's fingerprint {h:#018x} differs from B1's before N robots");
    }
}

/// Theorem 3.1 with κ of (N.5) for three robots: every follower keeps |e| < ρ at every sample (the
/// first included), its estimation error settles within ρ_∞ (and stays a fair share of it: bounded,
/// not converging), and the two followers' estimates agree to f32 rounding (§4).
#[test]
fn b4_every_follower_keeps_its_funnel_and_settles_near_rho_inf() {
    let sc = load_team("b4-three-robots-1d");
    assert_eq!(sc.robots(), 3);
    // κ = (N + r)/(1 + r c_l) with N = 3, r = 1, c_l = 0.4.
    assert!((sc.kappa() - 4.0 / 1.4).abs() < 1e-6, "κ = {}", sc.kappa());
    let m = run(&sc);
    assert_eq!(m.steps, sc.steps());
    assert!(m.diverged_at_s.is_none() && m.fault_ticks == 0, "{m:?}");
    let ri = rho_inf(&sc);
    assert_eq!(m.followers.len(), 2);
    for (k, f) in m.followers.iter().enumerate() {
        assert_eq!(f.funnel_violations, 0, "follower {k}: max |ξ| = {}", f.max_abs_xi);
        assert!(f.max_abs_xi < 1.0);
        assert!(f.tail_max_abs_e_est_m < ri, "follower {k}: tail |e_est| = {} vs ρ_∞ = {ri}", f.tail_max_abs_e_est_m);
        assert!(f.tail_max_abs_e_est_m > 0.1 * ri, "follower {k}: tail |e_est| = {}", f.tail_max_abs_e_est_m);
    }
    assert!(m.max_follower_disagreement_m < 1e-6, "followers disagree by {} m", m.max_follower_disagreement_m);
}

/// Sets every follower's integration step.
fn with_integration(mut sc: TeamScenario, step: Integration) -> TeamScenario {
    for f in &mut sc.followers {
        if let Estimator::Ppc { integration, .. } = &mut f.estimator {
            *integration = step;
        }
    }
    sc
}

/// B4's bodies and estimator with `robots` robots, the leader's share `c_l` and equal follower
/// shares (the teams of issue 17, as `tools/n_followers/make_team.py` writes them).
fn team_of(robots: usize, c_l: f32, step: Integration) -> TeamScenario {
    let b4 = load_team("b4-three-robots-1d");
    let nf = robots - 1;
    let mut sc = b4.clone();
    sc.leader.impedance.load_share = c_l;
    let c_f = (1.0 - c_l) / nf as f32;
    sc.followers = (0..nf)
        .map(|k| {
            let mut f = b4.followers[0];
            f.impedance.load_share = c_f;
            f.impedance.grasp_offset_m = -0.5 + 0.75 * k as f32 / (nf.max(2) - 1) as f32;
            f.team.robots = robots as u8;
            f.team.leader_load_share = c_l;
            f
        })
        .collect();
    sc.plant.robot_mass_kg = vec![1.5; robots];
    sc.plant.grasp_offset_m =
        std::iter::once(0.5).chain(sc.followers.iter().map(|f| f.impedance.grasp_offset_m as f64)).collect();
    with_integration(sc, step)
}

/// (N.8): over the last quarter |p_o − p_dl| stays within (1 − w_l)ρ_∞ (0.0065 m for B4). B4 advances
/// its estimate with Taylor2 (docs/n-followers.md §5), so it is at the continuous-time value
/// (1 − w_l)·|ξ|·ρ_∞ with |ξ| ≈ 0.3, under a third of the bound. The old Euler step (which the
/// loader now refuses for N ≥ 3) is three times that: the mismatch (N.9) costs κ(κ − 1)·… (N.10).
#[test]
fn b4_tracking_error_settles_within_the_derived_bound() {
    let sc = load_team("b4-three-robots-1d");
    assert!(matches!(sc.followers[0].estimator, Estimator::Ppc { integration: Integration::Taylor2, .. }));
    let bound = sc.track_bound().unwrap();
    assert!((sc.leader_weight() - 0.35).abs() < 1e-6 && (bound - 0.65 * rho_inf(&sc)).abs() < 1e-9);
    let m = run(&sc);
    assert_eq!(m.followers.iter().map(|f| f.funnel_violations).sum::<u64>(), 0);
    assert!(m.tail_max_abs_e_track_m < bound / 3.0, "tail |p_o − p_dl| = {} vs {bound}", m.tail_max_abs_e_track_m);
    let euler = run(&with_integration(sc, Integration::Euler));
    assert!(euler.tail_max_abs_e_track_m > 2.5 * m.tail_max_abs_e_track_m, "Euler: {}", euler.tail_max_abs_e_track_m);
}

/// Issue 17: with the Euler step the bound fails once κ grows (N = 11, c_l = 0.2: κ = 10, measured
/// 13× the bound, with no funnel violation: the object follows the followers' shrunken estimate);
/// with the changed law (Taylor2, compensated sum) the largest team the loader accepts (16
/// followers) at the smallest leader share tried keeps it under a third, and its followers agree.
#[test]
fn the_bound_holds_for_the_largest_team_and_failed_with_the_euler_step() {
    let old = team_of(11, 0.2, Integration::Euler);
    let m = run(&old);
    let bound = old.track_bound().unwrap();
    assert!((old.kappa() - 10.0).abs() < 1e-5);
    assert_eq!(m.followers.iter().map(|f| f.funnel_violations).sum::<u64>(), 0);
    assert!(m.tail_max_abs_e_track_m > 10.0 * bound, "Euler, N = 11: {} vs {bound}", m.tail_max_abs_e_track_m);
    let fixed = run(&team_of(11, 0.2, Integration::Taylor2));
    assert!(fixed.tail_max_abs_e_track_m < bound / 3.0, "Taylor2, N = 11: {}", fixed.tail_max_abs_e_track_m);

    let sc = team_of(team::MAX_FOLLOWERS + 1, 0.2, Integration::Taylor2);
    assert_eq!(sc.robots(), 17);
    let m = run(&sc);
    let bound = sc.track_bound().unwrap();
    assert!(m.diverged_at_s.is_none() && m.fault_ticks == 0);
    assert_eq!(m.followers.iter().map(|f| f.funnel_violations).sum::<u64>(), 0);
    assert!(m.tail_max_abs_e_track_m < bound / 3.0, "N = 17: {} vs {bound}", m.tail_max_abs_e_track_m);
    assert!(m.max_follower_disagreement_m < 1e-6, "{}", m.max_follower_disagreement_m);
    let claims = team::judge(&sc, &m);
    assert!(claims.iter().all(|c| c.verdict == tacit_sim::output::claim::Verdict::Holds), "{claims:?}");
}

/// (N.3)–(N.4): the object settles at Σ w_i p_di with w_i = (1 + r c_i)/(N + r). Over the last quarter
/// the residual Δ̄ with these weights is far smaller than with the two-robot weights (1 + c_i)/3
/// misapplied to three robots.
#[test]
fn b4_object_settles_at_the_derived_weighted_mean() {
    let mut sc = load_team("b4-three-robots-1d");
    for f in &mut sc.followers {
        if let Estimator::Ppc { integration, .. } = &mut f.estimator {
            *integration = Integration::Taylor2;
        }
    }
    let w_l = sc.leader_weight();
    let c_l = sc.leader.impedance.load_share as f64;
    let from = sc.steps() * 3 / 4;
    let (mut derived, mut thesis) = (0.0f64, 0.0f64);
    team::run(&sc, LinkKind::InProc, &Default::default(), |r| {
        if r.tick >= from {
            // Both followers hold the same estimate (§4), so Σ_f w_f p_df = (1 − w_l) p_dF.
            let p_df = r.p_df(0);
            derived = derived.max((r.p_o - (w_l * r.p_dl() + (1.0 - w_l) * p_df)).abs());
            let w2 = (1.0 + c_l) / 3.0;
            thesis = thesis.max((r.p_o - (w2 * r.p_dl() + (1.0 - w2) * p_df)).abs());
        }
    })
    .unwrap();
    assert!(derived < 0.2 * thesis, "|Δ̄| = {derived} with (N.3)'s weights, {thesis} with (1 + c_l)/3");
    assert!(derived < 2e-4, "|Δ̄| = {derived}");
}

/// Each of the three wrists carries its share c_i of the object's weight and inertia (B4 lifted
/// vertically): residual under 1% of the weight, as in B1's load-sharing test.
#[test]
fn b4_each_robot_carries_its_share() {
    let sc = vertical(load_team("b4-three-robots-1d"));
    let mut last = TeamRecord::default();
    let m = team::run(&sc, LinkKind::InProc, &Default::default(), |r| last = r.clone()).unwrap();
    assert!(m.diverged_at_s.is_none());
    assert!(m.followers.iter().all(|f| f.funnel_violations == 0));
    let weight = sc.plant.object_mass_kg * 9.81;
    let residuals: Vec<f64> = std::iter::once(m.leader_tail_max_abs_load_residual_n)
        .chain(m.followers.iter().map(|f| f.tail_max_abs_load_residual_n))
        .collect();
    assert!(residuals.iter().all(|r| *r < 0.01 * weight), "residuals {residuals:?} N (weight {weight} N)");
    for (f, c) in last.forces.iter().zip([0.4, 0.3, 0.3]) {
        assert!((f + c * weight).abs() < 0.05 * weight, "F = {f} N, share {c} of {weight} N");
    }
}

/// The N-robot runs are bit-identical over `inproc` and `bytes` (the new Configure fields, team and
/// mass adaptation, survive the frame codec).
#[test]
fn team_links_are_bit_identical() {
    for name in ["b4-three-robots-1d", "b5-unknown-mass-1d"] {
        let sc = load_team(name);
        let mut a = TeamSim::new(&sc, LinkKind::InProc).unwrap();
        let mut b = TeamSim::new(&sc, LinkKind::Bytes).unwrap();
        loop {
            match (a.step().unwrap().map(team_record_bits), b.step().unwrap().map(team_record_bits)) {
                (None, None) => break,
                (x, y) => assert_eq!(x, y, "{name}: inproc and bytes differ"),
            }
        }
    }
}

/// `text` with the last `from` replaced by `to` (the second follower's value, in B4).
fn replace_last(text: &str, from: &str, to: &str) -> String {
    let at = text.rfind(from).unwrap_or_else(|| panic!("no `{from}` in the file"));
    format!("{}{to}{}", &text[..at], &text[at + from.len()..])
}

/// Team files are refused before the run, naming the key.
#[test]
fn bad_team_files_are_refused_by_key() {
    let text = std::fs::read_to_string(dir().join("b4-three-robots-1d.toml")).unwrap();
    let cases: Vec<(String, &str)> = vec![
        // Shares that do not sum to 1.
        (replace_last(&text, "load_share = 0.3", "load_share = 0.4"), "follower[1].impedance.load_share"),
        // A non-positive share.
        (text.replacen("load_share = 0.3", "load_share = -0.3", 1), "follower[0].load_share"),
        (text.replace("robot_mass_kg = [1.5, 1.5, 1.5]", "robot_mass_kg = [1.5, 1.5]"), "plant.robot_mass_kg"),
        (
            text.replace("grasp_offset_m = [0.5, -0.5, 0.25]", "grasp_offset_m = [0.5, -0.5, 0.25, 1.0]"),
            "plant.grasp_offset_m",
        ),
        (text.replace("robot_mass_kg = [1.5, 1.5, 1.5]", "robot_mass_kg = [1.5, 0.0, 1.5]"), "plant.robot_mass_kg[1]"),
        (replace_last(&text, "gain_mps = 0.5", "gain_mps = 0.6"), "follower[1].estimator"),
        (
            replace_last(&text, "stiffness_per_s2 = 10.0", "stiffness_per_s2 = 12.0"),
            "follower[1].impedance.stiffness_per_s2",
        ),
        (
            text.replacen("internal_force_n = 0.0", "internal_force_n = 2.0", 1),
            "follower[1].impedance.internal_force_n",
        ),
    ];
    for (t, key) in cases {
        match TeamScenario::parse(&t, "bad.toml") {
            Err(tacit_sim::ScenarioError::Invalid { key: k, .. }) => assert_eq!(k, key),
            other => panic!("expected a refusal naming {key}, got {other:?}"),
        }
    }
    let b5 = std::fs::read_to_string(dir().join("b5-unknown-mass-1d.toml")).unwrap();
    for (t, key) in [
        (b5.replace("gain = 0.02", "gain = 0.0"), "leader.mass_adaptation.gain"),
        (b5.replace("max_kg = 4.0", "max_kg = 0.2"), "leader.mass_adaptation.max_kg"),
        (b5.replace("min_kg = 0.25", "min_kg = 0.8"), "leader.object_mass_kg"),
    ] {
        match TeamScenario::parse(&t, "bad.toml") {
            Err(tacit_sim::ScenarioError::Invalid { key: k, .. }) => assert_eq!(k, key),
            other => panic!("expected a refusal naming {key}, got {other:?}"),
        }
    }
    // An unknown key and a missing follower are refused by the parser, naming them.
    let e = TeamScenario::parse(&b5.replace("min_kg = 0.25", "min_kg = 0.25\nrate = 1.0"), "bad.toml").unwrap_err();
    assert!(e.to_string().contains("rate"), "{e}");
    let cut = text.find("\n[[follower]]\n").unwrap();
    let e = TeamScenario::parse(&text[..cut], "bad.toml").unwrap_err();
    assert!(e.to_string().contains("follower"), "{e}");
}
