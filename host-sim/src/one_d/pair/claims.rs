//! The one-coordinate Scenario B claims (B1): Theorem 3.1 and Corollary 3.2 on a run's metrics.

use crate::output::claim::{Claim, Judged, Reach, Verdict};

/// ρ_∞ of a PPC follower's estimator; `None` for the baseline.
pub fn ppc_rho_inf(f: &tacit_controllers::manip::one_d::ManipFollowerParams) -> Option<f64> {
    match f.estimator {
        tacit_controllers::manip::one_d::Estimator::Ppc { rho_inf_m, .. } => Some(rho_inf_m as f64),
        tacit_controllers::manip::one_d::Estimator::Baseline { .. } => None,
    }
}

/// B1's tracking bound ((c_f + 1)/3)ρ_∞ of (3.17)/(3.27), where |p_o − p_dl| settles (Corollary 3.2);
/// `None` for the baseline.
pub fn b1_track_bound(f: &tacit_controllers::manip::one_d::ManipFollowerParams) -> Option<f64> {
    Some((f.impedance.load_share as f64 + 1.0) / 3.0 * ppc_rho_inf(f)?)
}

/// Theorem 3.1 and Corollary 3.2 on a one-coordinate Scenario B run (PPC estimator); a baseline run
/// only has to stay bounded. A run that stopped early (diverged) never reached the samples after it,
/// and the bounds against ρ_∞ are judged only where ρ has settled ([`Settled`]): a claim over what
/// the run did not reach is not evaluated, and so does not hold.
///
/// [`Settled`]: crate::one_d::settled::Settled
pub fn manip(sc: &crate::one_d::pair::ManipScenario, m: &crate::one_d::pair::ManipMetrics) -> Vec<Claim> {
    let reach = Reach::of(m.diverged_at_s, m.steps, sc.steps());
    let mut why = Vec::new();
    if let Some(t) = m.diverged_at_s {
        why.push(format!("diverged at t = {t:.3} s"));
    }
    why.push(match m.first_fault_s {
        Some(t) => format!("{} fault ticks, the first at t = {t:.3} s", m.fault_ticks),
        None => format!("{} fault ticks", m.fault_ticks),
    });
    let text = "the run stays bounded (no divergence, no fault)";
    let bounded = match m.diverged_at_s {
        Some(_) => Judged::new(text, Verdict::Fails, why.join("; ")),
        None => reach.every(text, m.fault_ticks == 0, why.join("; ")),
    };
    let (Some(ri), Some(track)) = (ppc_rho_inf(&sc.follower), b1_track_bound(&sc.follower)) else {
        return vec![bounded.to_claim()];
    };
    let w = m.settled.window();
    let at = |x: Option<f64>| format!("{:.5} m, {}", x.unwrap_or(f64::NAN), m.settled.describe());
    let settled = |x: Option<f64>, bound: f64| x.is_some_and(|x| x < bound);
    [
        bounded,
        reach.every(
            "|e| < ρ at every sample (Theorem 3.1)",
            m.funnel_violations == 0,
            format!("{} violations in {} samples, max |ξ| = {:.3}", m.funnel_violations, m.steps, m.max_abs_xi),
        ),
        reach.over(
            &w,
            format!("|p_dl − p_df| settles within ρ_∞ = {ri:.4} m (+5%), last quarter once ρ has settled"),
            settled(m.settled.max_abs_e_est_m, 1.05 * ri),
            at(m.settled.max_abs_e_est_m),
        ),
        reach.over(
            &w,
            format!(
                "|p_o − p_dl| settles within ((c_f+1)/3)ρ_∞ = {track:.5} m (+10%), last quarter once ρ has settled (Corollary 3.2)"
            ),
            settled(m.settled.max_abs_e_track_m, 1.1 * track),
            at(m.settled.max_abs_e_track_m),
        ),
    ]
    .iter()
    .map(Judged::to_claim)
    .collect()
}
