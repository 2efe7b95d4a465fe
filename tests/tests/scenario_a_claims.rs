//! The thesis's Scenario A claims on the simulated system, at the shipped control rates.

use std::f64::consts::FRAC_PI_2;
use tacit_controllers::LeaderParams;
use tacit_sim::LinkKind;
use tacit_tests::{load, run, MOBILE};

/// Theorem 2.1 on every shipped scenario: 0 < F − F_d < ρ_f and |T| < ρ_τ at every sample after the
/// first; the follower aligns (|φ_f| small) and keeps L near L_d.
#[test]
fn follower_keeps_its_funnels_on_every_shipped_scenario() {
    for name in MOBILE {
        let sc = load(name);
        let m = run(&sc, LinkKind::InProc);
        assert_eq!(m.steps, sc.steps());
        assert_eq!(
            m.funnel_violations_after_first, 0,
            "{name}: {} funnel violations, first at t = {:?} s",
            m.funnel_violations_after_first, m.first_violation_s
        );
        assert!(m.min_funnel_margin > 0.0, "{name}: min margin {}", m.min_funnel_margin);
        assert_eq!(m.contact_failure_ticks, 0, "{name}: contact failure");
        let f = &m.final_state;
        // |φ_f| < T⁻¹(ρ_τ∞) (2.23); with T = 40 sin φ_f and ρ_τ∞ ≤ 0.5 N·m that is < 0.0125 rad.
        let phi_f_bound = (sc.follower.rho_tau_inf_nm as f64 / sc.plant.torque_stiffness_nm).asin();
        assert!(f.phi_f_rad.abs() < phi_f_bound, "{name}: final φ_f = {}", f.phi_f_rad);
        // (2.20): 0 < L_d − L < ρ_f∞/K_F at steady state.
        let l_bound = sc.follower.rho_f_inf_n as f64 / sc.plant.force_stiffness_n_per_m;
        assert!(
            f.length_error_m < 0.0 && f.length_error_m > -l_bound,
            "{name}: final L − L_d = {} (bound {l_bound})",
            f.length_error_m
        );
        assert_eq!(m.follower_flag_ticks.funnel_exit_force + m.follower_flag_ticks.funnel_exit_torque, 0, "{name}");
    }
}

#[test]
fn open_loop_forward_reaches_the_origin_with_phi_l_bounded() {
    let m = run(&load("a2-open-loop-forward"), LinkKind::InProc);
    assert!(m.final_state.leader_distance_m < 0.1, "leader ends {} m from the origin", m.final_state.leader_distance_m);
    assert!(m.max_abs_phi_l_rad < FRAC_PI_2, "max |φ_l| = {}", m.max_abs_phi_l_rad);
    assert!(m.leader_stopped_at_s.is_some(), "the ε stop never engaged");
}

#[test]
fn open_loop_backward_reaches_the_origin_but_jack_knifes() {
    let m = run(&load("a3-open-loop-backward"), LinkKind::InProc);
    assert!(m.final_state.leader_distance_m < 0.1, "leader ends {} m from the origin", m.final_state.leader_distance_m);
    assert!(m.max_abs_phi_l_rad > FRAC_PI_2, "max |φ_l| = {} stayed inside π/2", m.max_abs_phi_l_rad);
}

#[test]
fn closed_loop_converges_with_phi_l_bounded_in_all_four_cases() {
    for name in [
        "a4-closed-loop-forward-pos",
        "a5-closed-loop-backward-pos",
        "a6-closed-loop-forward-neg",
        "a7-closed-loop-backward-neg",
        "a5-closed-loop-backward-pos-1khz",
    ] {
        let sc = load(name);
        let LeaderParams::ClosedLoop(lp) = sc.leader else { panic!("{name} is not closed-loop") };
        let m = run(&sc, LinkKind::InProc);
        assert!(m.max_abs_phi_l_rad < FRAC_PI_2, "{name}: max |φ_l| = {}", m.max_abs_phi_l_rad);
        let f = &m.final_state;
        // The leader stops once |z₁| ≤ b₁ by its own estimate; the true z₁ differs by the bar's
        // compression error, so allow the steady-state length error on top.
        let tol = lp.stop_bound_m as f64 + sc.follower.rho_f_inf_n as f64 / sc.plant.force_stiffness_n_per_m + 1e-3;
        assert!(f.z1_m.abs() <= tol, "{name}: final |z₁| = {} > {tol}", f.z1_m.abs());
        assert!(f.theta_rad.abs() < 0.05, "{name}: final θ = {}", f.theta_rad);
        assert!(f.phi_l_rad.abs() < 0.05, "{name}: final φ_l = {}", f.phi_l_rad);
        assert!(m.leader_stopped_at_s.is_some(), "{name}: the b₁ stop never engaged");
        assert_eq!(m.leader_flag_ticks.singular, 0, "{name}");
    }
}

/// Backward motion: the closed loop keeps φ_l bounded where the open loop jack-knifes.
#[test]
fn closed_loop_fixes_backward_motion() {
    let open = run(&load("a3-open-loop-backward"), LinkKind::InProc);
    let closed = run(&load("a5-closed-loop-backward-pos"), LinkKind::InProc);
    assert!(open.max_abs_phi_l_rad > FRAC_PI_2);
    assert!(closed.max_abs_phi_l_rad < 0.5 * FRAC_PI_2, "closed-loop max |φ_l| = {}", closed.max_abs_phi_l_rad);
}

/// The thesis's laws are continuous-time: A1 with its gains breaks the funnel at 1 kHz and holds at
/// the shipped rate; the retuned 1 kHz file holds at 1 kHz.
#[test]
fn sampling_rate_matters() {
    let a1 = load("a1-follower-manoeuvres");
    assert!(a1.sim.control_rate_hz > 1000.0);
    let slow = run(&a1.with_control_rate(1000.0).unwrap(), LinkKind::InProc);
    assert!(slow.funnel_violations_after_first > 0, "thesis gains held the funnel at 1 kHz");
    assert_eq!(run(&a1, LinkKind::InProc).funnel_violations_after_first, 0);
    let tuned = load("a1-follower-manoeuvres-1khz");
    assert_eq!(tuned.sim.control_rate_hz, 1000.0);
    assert_eq!(run(&tuned, LinkKind::InProc).funnel_violations_after_first, 0);
    let a5 = load("a5-closed-loop-backward-pos-1khz");
    assert_eq!(a5.sim.control_rate_hz, 1000.0);
    // And the thesis's A5 follower at 1 kHz does break.
    let a5_thesis = load("a5-closed-loop-backward-pos").with_control_rate(1000.0).unwrap();
    assert!(run(&a5_thesis, LinkKind::InProc).funnel_violations_after_first > 0);
}
