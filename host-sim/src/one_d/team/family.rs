//! The N-robot one-coordinate team (B4/B5) as a [`Family`]: its loader and its run as `tacit run`
//! prints it (a sweep and a robustness study do not run it).

use super::{run_team_scenario, TeamRunOutput, TeamScenario};
use crate::family::{facts_of, Facts, Family, Outcome};
use crate::output::run::RunOptions;
use crate::ScenarioError;

impl Family for TeamScenario {
    const KIND: &'static str = super::KIND;
    const TITLE: &'static str = "`manipulator-1d-team` (B4/B5)";
    const SHORT: &'static str = "B4/B5";
    const ANIMATED: bool = false;

    fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        TeamScenario::parse(text, origin)
    }

    fn facts(&self) -> Facts<'_> {
        facts_of!(self)
    }

    fn run(&self, opts: &RunOptions) -> anyhow::Result<Outcome> {
        let r = run_team_scenario(self, opts)?;
        let lines = lines(self, &r);
        Ok(Outcome { lines, claims: r.claims, failures: r.failures, files: r.files, wall_s: r.wall_s })
    }
}

/// What `tacit run` prints of a team run: the team's figures, then each follower's.
fn lines(sc: &TeamScenario, r: &TeamRunOutput) -> Vec<String> {
    let m = &r.metrics;
    let reached = m.tail_samples > 0;
    let mut out = vec![format!("{}: {} robots, {} ticks in {:.2} s", sc.name, m.robots, m.steps, r.wall_s)];
    if let Some(t) = m.diverged_at_s {
        out.push(format!("  DIVERGED at t = {t:.3} s"));
    }
    if m.fault_ticks > 0 {
        out.push(format!("  fault ticks: {} (first at {:.3} s)", m.fault_ticks, m.first_fault_s.unwrap_or(f64::NAN)));
    }
    let bound = m.track_bound_m.map_or("-".to_string(), |b| format!("{b:.4} m"));
    let tail = |text: String| if reached { text } else { "not evaluated (never reached)".to_string() };
    out.push(format!(
        "  κ = {:.4}, w_l = {:.4}; last quarter: {} (bound (1 − w_l)ρ_∞ = {bound})",
        m.kappa,
        m.leader_weight,
        tail(format!("max |p_o − p_dl| = {:.4} m", m.tail_max_abs_e_track_m))
    ));
    out.push(format!(
        "  leader: load-share residual {}; max follower disagreement |p_df,j − p_df,1| = {:.2e} m",
        tail(format!("{:.4} N", m.leader_tail_max_abs_load_residual_n)),
        m.max_follower_disagreement_m
    ));
    for (k, f) in m.followers.iter().enumerate() {
        out.push(format!(
            "  follower {}: funnel violations {} ({} after the first sample, max |ξ| = {:.3}); last quarter: {}",
            k + 1,
            f.funnel_violations,
            f.funnel_violations_after_first,
            f.max_abs_xi,
            tail(format!(
                "max |e_est| = {:.4} m, max |p_o − p_df| = {:.4} m, load-share residual {:.4} N",
                f.tail_max_abs_e_est_m, f.tail_max_abs_e_track_m, f.tail_max_abs_load_residual_n
            ))
        ));
    }
    out.push(m.mass.line(sc.leader.mass_adaptation.is_some(), reached));
    out
}
