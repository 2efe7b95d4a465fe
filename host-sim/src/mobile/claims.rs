//! The thesis's Scenario A claims, judged on a run's [`Metrics`]: one place that the report, the
//! parameter sweep and the region-of-attraction study share.

use crate::mobile::metrics::Metrics;
use crate::mobile::scenario::Scenario;
use crate::output::claim::{fixed, settled_from_s, sig, Claim, Judged, Reach, Verdict, Window, SETTLED_TOLERANCE};
use std::f64::consts::FRAC_PI_2;
use tacit_controllers::LeaderParams;

/// The leader starts facing away from the goal (the origin), so it has to reverse.
pub fn backward(sc: &Scenario) -> bool {
    let i = &sc.initial;
    let heading = i.theta_rad + i.phi_l_rad;
    heading.cos() * -i.x_l_m + heading.sin() * -i.y_l_m < 0.0
}

/// The bound on the final |z₁| of a closed-loop run: the leader stops at |z₁| ≤ b₁ by its own estimate,
/// and the true z₁ differs by the bar's compression error (2.20), plus 1 mm.
pub(crate) fn z1_tolerance(sc: &Scenario, b1: f32) -> f64 {
    b1 as f64 + sc.follower.rho_f_inf_n as f64 / sc.plant.force_stiffness_n_per_m + 1e-3
}

/// The formation reached the goal with |φ_l| < π/2 throughout and the contact intact: the leader
/// within 0.1 m of the origin (open loop), or z₁ within b₁ and |θ| < 0.05 rad (closed loop). A
/// scripted leader has no goal; its runs count when the follower keeps its funnels.
pub fn reached_goal(sc: &Scenario, m: &Metrics) -> bool {
    let f = &m.final_state;
    let bounded = m.max_abs_phi_l_rad < FRAC_PI_2 && m.contact_failure_ticks == 0;
    bounded
        && match sc.leader {
            LeaderParams::OpenLoop(_) => f.leader_distance_m < 0.1,
            LeaderParams::ClosedLoop(p) => f.z1_m.abs() <= z1_tolerance(sc, p.stop_bound_m) && f.theta_rad.abs() < 0.05,
            LeaderParams::Scripted(_) => m.funnel_violations_after_first == 0,
            LeaderParams::Tracking(_) => m.tracking.as_ref().is_some_and(|t| t.settled()),
        }
}

/// [`reached_goal`], and for the closed loop φ_l settled within 0.05 rad too (the leader stops at the
/// b₁ bound (2.72), which can come before φ_l has settled).
pub fn converged(sc: &Scenario, m: &Metrics) -> bool {
    reached_goal(sc, m)
        && match sc.leader {
            LeaderParams::ClosedLoop(_) => m.final_state.phi_l_rad.abs() < 0.05,
            _ => true,
        }
}

/// What the run reached: its planned ticks (A runs never stop early, but a free run or a caller's
/// metrics may hold fewer).
fn reach(sc: &Scenario, m: &Metrics) -> Reach {
    Reach::of(None, m.steps, sc.steps().max(1))
}

/// The time ρ_f and ρ_τ (thesis (2.19), (2.22)) are within [`SETTLED_TOLERANCE`] of ρ_∞, for claims
/// on the final state against the ultimate bounds.
fn settled_s(sc: &Scenario) -> (Option<f64>, Option<f64>) {
    let f = &sc.follower;
    let t = |r0: f32, ri: f32, l: f32| settled_from_s(r0 as f64, ri as f64, l as f64, SETTLED_TOLERANCE);
    (t(f.rho_f0_n, f.rho_f_inf_n, f.rho_f_decay_per_s), t(f.rho_tau0_nm, f.rho_tau_inf_nm, f.rho_tau_decay_per_s))
}

/// Theorem 2.1 and its consequences (2.20), (2.23), on any Scenario A run. The funnel claim is
/// broken by a violation or a lost contact and names each; the final-state claims against ρ_∞ are
/// not evaluated when the run ended before ρ settled.
pub fn follower(sc: &Scenario, m: &Metrics) -> Vec<Claim> {
    let f = &m.final_state;
    let phi_f_bound = (sc.follower.rho_tau_inf_nm as f64 / sc.plant.torque_stiffness_nm).clamp(-1.0, 1.0).asin();
    let l_bound = sc.follower.rho_f_inf_n as f64 / sc.plant.force_stiffness_n_per_m;
    let reach = reach(sc, m);
    let (settled_f, settled_tau) = settled_s(sc);
    let funnel_text = "0 < F − F_d < ρ_f and |T| < ρ_τ at every sample after the first (Theorem 2.1)";
    let mut funnel = format!(
        "{} violations in {} samples, min margin {:.3}",
        m.funnel_violations_after_first, m.steps, m.min_funnel_margin
    );
    if m.contact_failure_ticks > 0 {
        funnel.push_str(&format!(
            "; contact failure on {} ticks, the first at t = {} s",
            m.contact_failure_ticks,
            m.first_contact_failure_s.map_or("?".to_string(), |t| sig(t, 3))
        ));
    }
    let funnel = if m.steps == 1 {
        Judged::new(funnel_text, Verdict::NotEvaluated, "not evaluated: the run has no sample after the first")
    } else {
        reach.every(funnel_text, m.funnel_violations_after_first == 0 && m.contact_failure_ticks == 0, funnel)
    };
    [
        funnel,
        reach.over(
            &Window::final_sample(f.t_s, settled_tau),
            format!("the follower aligns: final |φ_f| < asin(ρ_τ∞/K_T) = {phi_f_bound:.4} rad (2.23)"),
            f.phi_f_rad.abs() < phi_f_bound,
            format!("final |φ_f| = {:.2e} rad", f.phi_f_rad.abs()),
        ),
        reach.over(
            &Window::final_sample(f.t_s, settled_f),
            format!("the distance settles: 0 < L_d − L < ρ_f∞/K_F = {:.4} m (2.20)", l_bound),
            f.length_error_m < 0.0 && f.length_error_m > -l_bound,
            format!("final L − L_d = {:.2e} m", f.length_error_m),
        ),
    ]
    .iter()
    .map(Judged::to_claim)
    .collect()
}

/// The leader's claims for its law and direction (§2.3.2, §2.3.5).
pub fn leader(sc: &Scenario, m: &Metrics) -> Vec<Claim> {
    let f = &m.final_state;
    let phi = format!("max |φ_l| = {:.3} rad", m.max_abs_phi_l_rad);
    let reach = reach(sc, m);
    let end = Window::reached();
    let bounded = |phi: String| reach.every("|φ_l| < π/2 throughout", m.max_abs_phi_l_rad < FRAC_PI_2, phi);
    let judged = match sc.leader {
        LeaderParams::OpenLoop(_) => {
            let reach_origin = reach.over(
                &end,
                "the leader reaches the origin (within 0.1 m)",
                f.leader_distance_m < 0.1,
                format!("ends {:.3} m from it", f.leader_distance_m),
            );
            if backward(sc) {
                let seen = m.max_abs_phi_l_rad > FRAC_PI_2;
                let text = "backward: φ_l leaves (−π/2, π/2), the jack-knife";
                // Kept by one sample past π/2, whenever it comes; a run cut short before it is not evaluated.
                let jack =
                    if seen { Judged::new(text, Verdict::Holds, phi) } else { reach.over(&end, text, false, phi) };
                vec![reach_origin, jack]
            } else {
                vec![
                    reach_origin,
                    reach.every("forward: φ_l stays inside (−π/2, π/2)", m.max_abs_phi_l_rad < FRAC_PI_2, phi),
                ]
            }
        }
        LeaderParams::ClosedLoop(p) => {
            let tol = z1_tolerance(sc, p.stop_bound_m);
            vec![
                bounded(phi),
                reach.over(
                    &end,
                    format!("z₁ converges to within b₁ (+ bar error): |z₁| ≤ {tol:.4} m (2.72)"),
                    f.z1_m.abs() <= tol,
                    format!("final |z₁| = {:.4} m", f.z1_m.abs()),
                ),
                reach.over(
                    &end,
                    "θ and φ_l converge near 0 (within 0.05 rad)",
                    f.theta_rad.abs() < 0.05 && f.phi_l_rad.abs() < 0.05,
                    format!("final θ = {}, φ_l = {} rad", fixed(f.theta_rad, 4), fixed(f.phi_l_rad, 4)),
                ),
            ]
        }
        LeaderParams::Tracking(_) => {
            let t = m.tracking.clone().unwrap_or_default();
            let half = Window::part(t.tail_samples, "last half", (sc.steps() / 2) as f64 / sc.sim.control_rate_hz);
            vec![
                bounded(phi),
                reach.over(
                    &half,
                    "over the last half the formation tracks its reference: position within 2 cm, heading within 0.03 rad",
                    t.settled(),
                    format!(
                        "from {:.3} m off at t = 0: last half max {:.4} m, {:.4} rad",
                        t.initial_position_error_m, t.tail_max_position_error_m, t.tail_max_abs_heading_error_rad
                    ),
                ),
            ]
        }
        LeaderParams::Scripted(_) => Vec::new(),
    };
    judged.iter().map(Judged::to_claim).collect()
}

/// Every claim of a Scenario A run, the follower's then the leader's.
pub fn all(sc: &Scenario, m: &Metrics) -> Vec<Claim> {
    let mut v = follower(sc, m);
    v.extend(leader(sc, m));
    v
}
