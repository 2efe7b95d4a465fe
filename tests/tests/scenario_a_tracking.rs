//! Scenario A with a tracking leader (A8 forward, A9 reversing): the formation follows the leader's
//! on-board reference while the follower, which feels only force and torque, keeps its funnels.
//! (`inproc` = `bytes` for A8/A9 is in `link_equivalence.rs`, which runs every shipped file.)

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
use tacit_controllers::LeaderParams;
use tacit_sim::mobile::metrics::{Metrics, TrackingMetrics};
use tacit_sim::LinkKind;
use tacit_tests::{load, run};

const TRACKING: [&str; 2] = ["a8-closed-loop-tracking", "a9-closed-loop-tracking-backward"];

/// Stated bounds, measured at the shipped 1 kHz (A8 / A9): over the last half of the run the
/// follower's true position stays within 2 cm of the reference rear point (measured 7.3 / 12.6 mm)
/// and the object's heading within 0.03 rad of the reference's (measured 0.012 / 0.018 rad).
const TAIL_POSITION_BOUND_M: f64 = 0.02;
const TAIL_HEADING_BOUND_RAD: f64 = 0.03;

fn tracking(name: &str, m: &Metrics) -> TrackingMetrics {
    m.tracking.clone().unwrap_or_else(|| panic!("{name}: no tracking metrics"))
}

#[test]
fn tracking_error_settles_below_the_stated_bound() {
    for name in TRACKING {
        let sc = load(name);
        let LeaderParams::Tracking(lp) = sc.leader else { panic!("{name} is not a tracking scenario") };
        assert_eq!(lp.reverse, name.contains("backward"), "{name}");
        let m = run(&sc, LinkKind::InProc);
        let t = tracking(name, &m);
        // The run starts well off the reference, so settling is the law's doing.
        assert!(t.initial_position_error_m > 0.5, "{name}: starts only {} m off", t.initial_position_error_m);
        assert!(t.tail_max_position_error_m < TAIL_POSITION_BOUND_M, "{name}: {t:?}");
        assert!(t.tail_rms_position_error_m < 0.5 * TAIL_POSITION_BOUND_M, "{name}: {t:?}");
        assert!(t.tail_max_abs_heading_error_rad < TAIL_HEADING_BOUND_RAD, "{name}: {t:?}");
        assert!(t.final_position_error_m < TAIL_POSITION_BOUND_M, "{name}: {t:?}");
        // The leader never stops, stalls in a singularity or faults: it tracks to the end.
        assert_eq!(m.leader_stopped_at_s, None, "{name}");
        assert_eq!(m.leader_flag_ticks.singular + m.leader_flag_ticks.sensor_fault, 0, "{name}");
    }
}

/// Theorem 2.1 while the leader tracks: 0 < F − F_d < ρ_f and |T| < ρ_τ at every sample after the
/// first, no contact failure; and |φ_l| < π/2 throughout (within π/4 even reversing, where the open
/// loop jack-knifes past π/2).
#[test]
fn follower_keeps_its_funnels_and_phi_l_stays_bounded_while_the_leader_tracks() {
    for name in TRACKING {
        let sc = load(name);
        let m = run(&sc, LinkKind::InProc);
        assert_eq!(m.steps, sc.steps());
        assert_eq!(
            m.funnel_violations_after_first, 0,
            "{name}: {} violations, first at {:?} s",
            m.funnel_violations_after_first, m.first_violation_s
        );
        assert!(m.min_funnel_margin > 0.5, "{name}: least margin {}", m.min_funnel_margin);
        assert_eq!(m.contact_failure_ticks, 0, "{name}");
        assert_eq!(m.follower_flag_ticks.funnel_exit_force + m.follower_flag_ticks.funnel_exit_torque, 0, "{name}");
        assert!(m.max_abs_phi_l_rad < FRAC_PI_2, "{name}: max |φ_l| = {}", m.max_abs_phi_l_rad);
        assert!(m.max_abs_phi_l_rad < FRAC_PI_4, "{name}: max |φ_l| = {}", m.max_abs_phi_l_rad);
    }
    let open_backward = run(&load("a3-open-loop-backward"), LinkKind::InProc);
    assert!(open_backward.max_abs_phi_l_rad > FRAC_PI_2);
}

/// The shipped rate is chosen, not lucky: the same follower sampled at 500 Hz leaves its funnel
/// (the scenario files' `tacit rate-study` note).
#[test]
fn half_the_rate_breaks_the_follower_funnel() {
    for name in TRACKING {
        let sc = load(name);
        assert_eq!(sc.sim.control_rate_hz, 1000.0, "{name}");
        let slow = run(&sc.with_control_rate(500.0).unwrap(), LinkKind::InProc);
        assert!(slow.funnel_violations_after_first > 0, "{name} held its funnel at 500 Hz");
    }
}

/// Tracking metrics exist for tracking runs only, and measure the distance to the leader's own
/// reference: a leader whose reference starts 1 m to the side ends 1 m off the shipped reference's path.
#[test]
fn tracking_metrics_belong_to_tracking_runs_and_see_the_reference() {
    let m = run(&load("a4-closed-loop-forward-pos"), LinkKind::InProc);
    assert!(m.tracking.is_none());
    let sc = load("a8-closed-loop-tracking");
    let LeaderParams::Tracking(lp) = sc.leader else { unreachable!() };
    let mut shifted = sc.clone();
    shifted.leader = LeaderParams::Tracking(tacit_controllers::TrackingParams { start_y_m: lp.start_y_m + 1.0, ..lp });
    let tracked = run(&shifted, LinkKind::InProc);
    let t = tracking("shifted a8", &tracked);
    // Against its own (shifted) reference it tracks as well as A8 does.
    assert!(t.tail_max_position_error_m < TAIL_POSITION_BOUND_M, "{t:?}");
    // And it ends 1 m from where A8's follower ends.
    let a8 = run(&sc, LinkKind::InProc);
    let (f, g) = (&tracked.final_state, &a8.final_state);
    let gap = (f.x_f_m - g.x_f_m).hypot(f.y_f_m - g.y_f_m);
    assert!((gap - 1.0).abs() < 2.0 * TAIL_POSITION_BOUND_M, "final gap {gap} m");
}
