//! Scenario A's limited wheel drive from a scenario file: `[plant] max_accel_mps2` and
//! `max_yaw_accel_radps2` are checked as every key is, and a limited robot cannot go faster than
//! its limit lets it: from rest, the leader's distance after t is at most ½·a·t².

use tacit_sim::{LinkKind, Scenario, Simulation};

fn a2_with(plant_lines: &str) -> Result<Scenario, tacit_sim::ScenarioError> {
    let (rel, text) =
        tacit_sim::shipped_scenarios().iter().find(|(r, _)| r.ends_with("a2-open-loop-forward.toml")).unwrap();
    Scenario::parse(&text.replacen("[plant]\n", &format!("[plant]\n{plant_lines}"), 1), rel)
}

#[test]
fn a_limit_out_of_its_range_is_refused_naming_its_key() {
    let e = a2_with("max_accel_mps2 = -2.0\n").unwrap_err();
    assert_eq!(e.key(), Some("plant.max_accel_mps2"), "{e}");
    let e = a2_with("max_yaw_accel_radps2 = inf\n").unwrap_err();
    assert_eq!(e.key(), Some("plant.max_yaw_accel_radps2"), "{e}");
    assert!(a2_with("max_accel_mps2 = 3.0\nmax_yaw_accel_radps2 = 20.0\n").is_ok());
}

/// The leader's distance from its start over the first `ticks` ticks.
fn leader_travel(sc: &Scenario, ticks: u64) -> Vec<(f64, f64)> {
    let mut sim = Simulation::new(sc, LinkKind::InProc).unwrap();
    let mut out = Vec::new();
    let mut start = None;
    while let Some(r) = sim.step().unwrap() {
        let p = (r.state.x_l, r.state.y_l);
        let s = *start.get_or_insert(p);
        out.push((r.t, ((p.0 - s.0).powi(2) + (p.1 - s.1).powi(2)).sqrt()));
        if r.tick + 1 >= ticks {
            break;
        }
    }
    out
}

#[test]
fn a_limited_leader_starts_no_faster_than_its_limit() {
    let a = 2.0;
    let limited = a2_with(&format!("max_accel_mps2 = {a}\n")).unwrap();
    let free = a2_with("").unwrap();
    let ticks = (0.2 * limited.sim.control_rate_hz) as u64;
    let lim = leader_travel(&limited, ticks);
    let unl = leader_travel(&free, ticks);
    for (t, d) in &lim {
        assert!(*d <= 0.5 * a * t * t + 1e-9, "at t = {t}: {d} m, more than ½·a·t²");
    }
    // The open-loop leader asks for more than a·t at once: unlimited, it is well ahead.
    let (t, d_free) = unl[unl.len() - 1];
    let d_lim = lim[lim.len() - 1].1;
    assert!(d_free > 2.0 * d_lim, "at t = {t}: {d_free} m free against {d_lim} m limited");
}

#[test]
fn the_bars_push_needs_a_yielding_drive_and_a_mass_in_range() {
    let e = a2_with("robot_mass_kg = 9.5\n").unwrap_err();
    assert_eq!(e.key(), Some("plant.robot_mass_kg"), "{e}");
    assert!(e.to_string().contains("motor_lag_s"), "{e}");
    let e = a2_with("motor_lag_s = 0.01\nrobot_yaw_inertia_kgm2 = -1.0\n").unwrap_err();
    assert_eq!(e.key(), Some("plant.robot_yaw_inertia_kgm2"), "{e}");
    assert!(a2_with("motor_lag_s = 0.01\nrobot_mass_kg = 9.5\nrobot_yaw_inertia_kgm2 = 0.23\n").is_ok());
}

#[test]
fn the_compressed_bar_pushes_a_leader_at_its_limit_ahead_by_f_over_m() {
    // A2's leader starts at its wheels' limit a while the bar, compressed by F ≈ F_d, pushes it along
    // its heading: with a mass m it ramps at about a + F·cos φ_l/m, not a, and the distance after t
    // is past ½·a·t² by about ½·(F/m)·t² (F falls a little as the leader pulls away).
    let (a, m) = (2.0, 9.5);
    let lines = |mass: &str| format!("motor_lag_s = 0.001\nmax_accel_mps2 = {a}\n{mass}");
    let pushed = a2_with(&lines(&format!("robot_mass_kg = {m}\n"))).unwrap();
    let unpushed = a2_with(&lines("")).unwrap();
    let ticks = (0.1 * pushed.sim.control_rate_hz) as u64;
    let (t, d_pushed) = *leader_travel(&pushed, ticks).last().unwrap();
    let (_, d_unpushed) = *leader_travel(&unpushed, ticks).last().unwrap();
    let force = pushed.initial.force_n * pushed.initial.phi_l_rad.cos();
    let gain = d_pushed - d_unpushed;
    let expected = 0.5 * force / m * t * t;
    assert!(gain > 0.5 * expected && gain < 1.05 * expected, "gain {gain} m against ½·(F/m)·t² = {expected} m");
}
