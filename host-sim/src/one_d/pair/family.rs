//! B1 as a [`Family`]: its loader, its run as `tacit run` prints it, what a sweep measures of it and
//! what a robustness study follows.

use super::{run_manip_scenario, ManipRunOutput, ManipScenario};
use crate::family::{facts_of, flag, fraction, judged, tail, Facts, Family, Measured, Outcome, RobustChannels};
use crate::link::faults::Faults;
use crate::link::LinkKind;
use crate::output::run::RunOptions;
use crate::ScenarioError;

impl Family for ManipScenario {
    const KIND: &'static str = super::KIND;
    const TITLE: &'static str = "`manipulator-1d` (B1)";
    const SHORT: &'static str = "B1";
    const ANIMATED: bool = false;
    const SWEEP_METRICS: &'static [&'static str] = &[
        "funnel_violations",
        "max_abs_xi",
        "tail_max_abs_e_est_m",
        "tail_max_abs_e_track_m",
        "max_abs_grasp_force_n",
        "diverged",
        "funnel_violation_fraction",
    ];

    fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        ManipScenario::parse(text, origin)
    }

    fn facts(&self) -> Facts<'_> {
        facts_of!(self)
    }

    fn run(&self, opts: &RunOptions) -> anyhow::Result<Outcome> {
        let r = run_manip_scenario(self, opts)?;
        let lines = lines(&self.name, &r);
        Ok(Outcome { lines, claims: judged(&r.claims), failures: r.failures, files: r.files, wall_s: r.wall_s })
    }

    fn measure(&self) -> anyhow::Result<Measured> {
        let m = super::run(self, LinkKind::InProc, |_| {})?;
        Ok(Measured {
            metrics: vec![
                m.funnel_violations as f64,
                m.max_abs_xi,
                // NaN when the run stopped before the last quarter: nothing was measured there.
                tail(m.tail_samples, m.tail_max_abs_e_est_m),
                tail(m.tail_samples, m.tail_max_abs_e_track_m),
                m.max_abs_grasp_force_n,
                flag(m.diverged_at_s.is_some()),
                fraction(m.funnel_violations, m.steps),
            ],
            claims_hold: crate::one_d::pair::claims::manip(self, &m).iter().all(|c| c.holds),
        })
    }

    fn robust_claims(&self) -> Vec<&'static str> {
        vec!["estimation within ρ", "bounded", "tracking converged"]
    }

    /// σ on both wrists' force.
    fn robust_channels(&self) -> RobustChannels {
        (&[("force_n", 1.0)], &[("force_n", 1.0)])
    }

    fn robust_point(&self, faults: Faults, link: LinkKind) -> anyhow::Result<Vec<bool>> {
        let mut sc = self.clone();
        sc.faults = Some(faults);
        let m = super::run(&sc, link, |_| {})?;
        let bound = crate::one_d::pair::claims::b1_track_bound(&sc.follower).unwrap_or(f64::INFINITY);
        let bounded = m.diverged_at_s.is_none() && m.fault_ticks == 0;
        // (3.17)/(3.27): |e_track| → ((c_f + 1)/3)ρ_∞; allow twice that (the baseline has no bound).
        let tracking = bounded && m.tail_max_abs_e_track_m <= 2.0 * bound;
        Ok(vec![m.funnel_violations == 0 && bounded, bounded, tracking])
    }
}

/// What `tacit run` prints of a B1 run, its first line naming it.
fn lines(name: &str, r: &ManipRunOutput) -> Vec<String> {
    let m = &r.metrics;
    let mut out = vec![format!("{name}: {} ticks in {:.2} s", m.steps, r.wall_s)];
    if let Some(t) = m.diverged_at_s {
        out.push(format!("  DIVERGED at t = {t:.3} s"));
    }
    let tail = if m.tail_samples > 0 {
        format!("max |e_est| = {:.4} m, max |e_track| = {:.4} m", m.tail_max_abs_e_est_m, m.tail_max_abs_e_track_m)
    } else {
        "not evaluated (never reached)".to_string()
    };
    out.push(format!(
        "  estimator funnel violations: {} (max |ξ| = {:.3}); last quarter: {tail}",
        m.funnel_violations, m.max_abs_xi
    ));
    out
}
