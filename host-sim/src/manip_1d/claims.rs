//! The one-coordinate Scenario B claims (B1): Theorem 3.1 and Corollary 3.2 on a run's metrics.

use crate::output::claim::{claim, Claim};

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
/// only has to stay bounded.
pub fn manip(sc: &crate::manip_1d::pair::ManipScenario, m: &crate::manip_1d::pair::ManipMetrics) -> Vec<Claim> {
    let bounded = claim(
        "the run stays bounded (no divergence, no fault)",
        m.diverged_at_s.is_none() && m.fault_ticks == 0,
        match m.diverged_at_s {
            Some(t) => format!("diverged at t = {t:.3} s"),
            None => format!("{} fault ticks", m.fault_ticks),
        },
    );
    let (Some(ri), Some(track)) = (ppc_rho_inf(&sc.follower), b1_track_bound(&sc.follower)) else {
        return vec![bounded];
    };
    // A run that stopped early (diverged) never reached the samples after it: a claim over them is
    // not evaluated, and so does not hold.
    let stopped = m.diverged_at_s.map(|t| format!("not evaluated: the run stopped at t = {t:.3} s"));
    let tail = |text: String, holds: bool, value: f64| match &stopped {
        Some(why) => claim(text, false, why.clone()),
        None => claim(text, holds && m.tail_samples > 0, format!("{value:.5} m")),
    };
    vec![
        bounded,
        claim(
            "|e| < ρ at every sample (Theorem 3.1)",
            m.funnel_violations == 0 && stopped.is_none(),
            match (&stopped, m.funnel_violations) {
                (Some(why), 0) => why.clone(),
                _ => format!("{} violations, max |ξ| = {:.3}", m.funnel_violations, m.max_abs_xi),
            },
        ),
        tail(
            format!("|p_dl − p_df| settles within ρ_∞ = {ri:.4} m (+5%), last quarter"),
            m.tail_max_abs_e_est_m < 1.05 * ri,
            m.tail_max_abs_e_est_m,
        ),
        tail(
            format!("|p_o − p_dl| settles within ((c_f+1)/3)ρ_∞ = {track:.5} m (+10%), last quarter (Corollary 3.2)"),
            m.tail_max_abs_e_track_m < 1.1 * track,
            m.tail_max_abs_e_track_m,
        ),
    ]
}
