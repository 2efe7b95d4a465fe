//! Scenario A as a [`Family`]: its loader, its run as `tacit run` prints it, what a sweep measures
//! of it and what a robustness study follows.

use crate::family::{facts_of, flag, fraction, judged, Facts, Family, Measured, Outcome, RobustChannels};
use crate::link::faults::Faults;
use crate::link::LinkKind;
use crate::mobile::claims;
use crate::mobile::run::{run_scenario, RunOutput};
use crate::mobile::scenario::Scenario;
use crate::output::run::RunOptions;
use crate::ScenarioError;
use tacit_controllers::LeaderParams;

impl Family for Scenario {
    const KIND: &'static str = crate::mobile::KIND;
    const DECLARED: bool = false;
    const TITLE: &'static str = "Scenario A (two unicycles carrying a bar)";
    const SHORT: &'static str = "Scenario A";
    const ANIMATED: bool = true;
    const SWEEP_METRICS: &'static [&'static str] = &[
        "funnel_violations_after_first",
        "min_funnel_margin",
        "max_abs_phi_l_rad",
        "final_leader_distance_m",
        "final_z1_m",
        "final_theta_rad",
        "final_phi_l_rad",
        "contact_failure_ticks",
        "reached_goal",
        "converged",
        "funnel_violation_fraction",
    ];

    fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        Scenario::parse(text, origin)
    }

    fn facts(&self) -> Facts<'_> {
        facts_of!(self)
    }

    fn run(&self, opts: &RunOptions) -> anyhow::Result<Outcome> {
        let r = run_scenario(self, opts)?;
        let lines = lines(&r);
        let s = r.summary;
        Ok(Outcome { lines, claims: judged(&s.claims), failures: s.failures, files: r.files, wall_s: s.wall_s })
    }

    fn measure(&self) -> anyhow::Result<Measured> {
        let m = crate::mobile::run::metrics_in_memory(self)?;
        let f = &m.final_state;
        Ok(Measured {
            metrics: vec![
                m.funnel_violations_after_first as f64,
                m.min_funnel_margin,
                m.max_abs_phi_l_rad,
                f.leader_distance_m,
                f.z1_m,
                f.theta_rad,
                f.phi_l_rad,
                m.contact_failure_ticks as f64,
                flag(claims::reached_goal(self, &m)),
                flag(claims::converged(self, &m)),
                fraction(m.funnel_violations_after_first, m.steps),
            ],
            claims_hold: claims::all(self, &m).iter().all(|c| c.holds),
        })
    }

    fn robust_claims(&self) -> Vec<&'static str> {
        match self.leader {
            // A scripted leader has no goal to converge to: its third claim is the contact's.
            LeaderParams::Scripted(_) => vec!["funnel kept", "φ_l bounded", "contact intact"],
            _ => vec!["funnel kept", "φ_l bounded", "converged"],
        }
    }

    /// σ on the follower's force, σ/2 on its torque (the ratio of a typical six-axis sensor's).
    fn robust_channels(&self) -> RobustChannels {
        ROBUST_CHANNELS
    }

    fn robust_point(&self, faults: Faults, link: LinkKind) -> anyhow::Result<Vec<bool>> {
        let mut sc = self.clone();
        sc.faults = Some(faults);
        let m = run_scenario(&sc, &RunOptions::in_memory(link))?.summary.metrics;
        let f = &m.final_state;
        let converged = match sc.leader {
            LeaderParams::ClosedLoop(p) => {
                let tol = claims::z1_tolerance(&sc, p.stop_bound_m);
                f.z1_m.abs() <= tol && f.theta_rad.abs() < 0.05 && f.phi_l_rad.abs() < 0.05
            }
            LeaderParams::Tracking(_) => m.tracking.as_ref().is_some_and(|t| t.settled()),
            LeaderParams::OpenLoop(_) => f.leader_distance_m < 0.1,
            // No goal: the claim is the contact's alone (see `robust_claims`).
            LeaderParams::Scripted(_) => true,
        };
        Ok(vec![
            m.funnel_violations_after_first == 0,
            m.max_abs_phi_l_rad < std::f64::consts::FRAC_PI_2,
            converged && m.contact_failure_ticks == 0,
        ])
    }
}

/// Scenario A's noise channels in a robustness study, (leader, follower).
pub const ROBUST_CHANNELS: RobustChannels = (&[], &[("force_n", 1.0), ("torque_nm", 0.5)]);

/// What `tacit run` prints of a Scenario A run, its first line naming it.
fn lines(r: &RunOutput) -> Vec<String> {
    let s = &r.summary;
    let m = &s.metrics;
    let mut out =
        vec![format!("{}: {} ticks in {:.2} s ({:.0} ticks/s)", s.scenario, s.steps, s.wall_s, s.steps_per_s)];
    out.push(format!(
        "  funnel violations: {} ({} after the first sample), min margin {:.3}",
        s.funnel_violations, s.funnel_violations_after_first, m.min_funnel_margin
    ));
    out.push(format!("  max |φ_l| = {:.3} rad, max |φ_f| = {:.3} rad", s.max_abs_phi_l, m.max_abs_phi_f_rad));
    let f = &m.final_state;
    out.push(format!(
        "  final: leader at ({:.3}, {:.3}) m, θ = {:.4} rad, φ_l = {:.4} rad, L − L_d = {:.4} m",
        f.x_l_m, f.y_l_m, f.theta_rad, f.phi_l_rad, f.length_error_m
    ));
    if let Some(t) = &m.tracking {
        out.push(format!(
            "  tracking: position error {:.4} m at t = 0, max {:.4} m; last half: max {:.4} m, rms {:.4} m, \
             max |heading error| {:.4} rad; final {:.4} m",
            t.initial_position_error_m,
            t.max_position_error_m,
            t.tail_max_position_error_m,
            t.tail_rms_position_error_m,
            t.tail_max_abs_heading_error_rad,
            t.final_position_error_m
        ));
    }
    if m.contact_failure_ticks > 0 {
        out.push(format!("  CONTACT FAILURE: compressed past its maximum on {} ticks", m.contact_failure_ticks));
    }
    out
}
