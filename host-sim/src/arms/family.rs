//! B2/B3 (two arms, planar or spatial) and B6 (three planar arms) as [`Family`]s: their loaders,
//! their runs as `tacit run` prints them, and what a sweep measures of B2/B3.

use super::{
    run_arm_scenario, run_team_arm_scenario, ArmRunOutput, ArmScenario, TeamArmRunOutput, TeamArmScenario, PLANAR_KIND,
    SPATIAL_KIND, TEAM_KIND,
};
use crate::family::{facts_of, flag, fraction, tail, Facts, Family, Measured, Outcome};
use crate::link::LinkKind;
use crate::output::run::RunOptions;
use crate::ScenarioError;

impl<const R: usize, const N: usize> Family for ArmScenario<R, N> {
    const KIND: &'static str = if R == 3 { PLANAR_KIND } else { SPATIAL_KIND };
    const TITLE: &'static str = if R == 3 { "`manipulator-planar` (B2)" } else { "`manipulator-spatial` (B3)" };
    const SHORT: &'static str = if R == 3 { "B2" } else { "B3" };
    const ANIMATED: bool = true;
    const SWEEP_METRICS: &'static [&'static str] = &[
        "funnel_violations",
        "max_abs_xi",
        "tail_max_abs_e_track",
        "max_grasp_force_n",
        "min_obstacle_clearance_m",
        "diverged",
        "funnel_violation_fraction",
    ];

    fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        ArmScenario::parse(text, origin)
    }

    fn facts(&self) -> Facts<'_> {
        facts_of!(self)
    }

    fn run(&self, opts: &RunOptions) -> anyhow::Result<Outcome> {
        let r = run_arm_scenario(self, opts)?;
        let lines = arm_lines(self, &r);
        Ok(Outcome { lines, claims: r.claims, failures: r.failures, files: r.files, wall_s: r.wall_s })
    }

    fn measure(&self) -> anyhow::Result<Measured> {
        let m = super::run(self, LinkKind::InProc, &Default::default(), |_| {})?;
        Ok(Measured {
            metrics: vec![
                m.funnel_violations as f64,
                m.max_abs_xi,
                tail(m.tail_samples, m.tail_max_abs_e_track.iter().copied().fold(0.0, f64::max)),
                m.max_grasp_force_n,
                m.min_obstacle_clearance_m.unwrap_or(f64::NAN),
                flag(m.diverged_at_s.is_some()),
                fraction(m.funnel_violations, m.steps),
            ],
            claims_hold: super::judge(self, &m).iter().all(|c| c.holds()),
        })
    }
}

impl Family for TeamArmScenario {
    const KIND: &'static str = TEAM_KIND;
    const TITLE: &'static str = "`manipulator-planar-team` (B6)";
    const SHORT: &'static str = "B6";
    const ANIMATED: bool = false;

    fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        TeamArmScenario::parse(text, origin)
    }

    /// B6 takes no `[faults]` table.
    fn facts(&self) -> Facts<'_> {
        Facts { name: &self.name, description: &self.description, sim: &self.sim, steps: self.steps(), faults: None }
    }

    fn run(&self, opts: &RunOptions) -> anyhow::Result<Outcome> {
        let r = run_team_arm_scenario(self, opts)?;
        let lines = team_lines(self, &r);
        Ok(Outcome { lines, claims: r.claims, failures: r.failures, files: r.files, wall_s: r.wall_s })
    }
}

/// What `tacit run` prints of a B2/B3 run, its first line naming it.
fn arm_lines<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, r: &ArmRunOutput) -> Vec<String> {
    let m = &r.metrics;
    let mut out = vec![format!("{}: {} ticks in {:.2} s", sc.name, m.steps, r.wall_s)];
    if let Some(t) = m.diverged_at_s {
        out.push(format!("  DIVERGED at t = {t:.3} s"));
    }
    out.push(format!(
        "  estimator funnel violations: {} (max |ξ| = {:.3}); max |e_track| = {:.4?}",
        m.funnel_violations, m.max_abs_xi, m.max_abs_e_track
    ));
    if m.tail_samples > 0 {
        out.push(format!(
            "  last quarter: max |e_est| = {:.4?}, max |e_track| = {:.4?}",
            m.tail_max_abs_e_est, m.tail_max_abs_e_track
        ));
    } else {
        out.push("  last quarter: not evaluated (never reached)".to_string());
    }
    out.push(format!(
        "  max grasp force {:.2} N, moment {:.2} N·m; grasp constraint error ≤ {:.2e}",
        m.max_grasp_force_n, m.max_grasp_moment_nm, m.max_grasp_constraint_error
    ));
    if let Some(c) = m.min_obstacle_clearance_m {
        out.push(format!("  least obstacle clearance {c:.3} m"));
    }
    if sc.leader.mass_adaptation.is_some() || m.mass.initial_kg != m.mass.true_kg {
        out.push(m.mass.line(sc.leader.mass_adaptation.is_some(), m.tail_samples > 0));
    }
    out
}

/// What `tacit run` prints of a B6 run, its first line naming it.
fn team_lines(sc: &TeamArmScenario, r: &TeamArmRunOutput) -> Vec<String> {
    let m = &r.metrics;
    let mut out = vec![format!(
        "{}: {} ticks in {:.2} s, κ = {:.4}, w_l = {:.4}",
        sc.name, m.steps, r.wall_s, m.kappa, m.leader_weight
    )];
    if let Some(t) = m.diverged_at_s {
        out.push(format!("  DIVERGED at t = {t:.3} s"));
    }
    for (j, f) in m.followers.iter().enumerate() {
        out.push(format!(
            "  follower {}: funnel violations {} (max |ξ| = {:.3})",
            j + 1,
            f.funnel_violations,
            f.max_abs_xi
        ));
    }
    out.push(format!("  max |e_track| = {:.4?}; last quarter {:.4?}", m.max_abs_e_track, m.tail_max_abs_e_track));
    out.push(format!(
        "  load shares set {:.3?}, realised {:.4?}; internal-wrench error ≤ {:.3?} N",
        m.load_shares, m.realised_load_shares, m.max_internal_wrench_error_n
    ));
    out.push(format!(
        "  max grasp force {:.2} N, moment {:.2} N·m; grasp constraint error ≤ {:.2e}; followers differ by ≤ {:.2e}",
        m.max_grasp_force_n, m.max_grasp_moment_nm, m.max_grasp_constraint_error, m.max_follower_disagreement
    ));
    out
}
