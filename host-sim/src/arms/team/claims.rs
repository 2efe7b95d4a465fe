//! B6's claims, each judged on a run's metrics.

use super::*;

/// The claims of a B6 file, each judged on this run, with what was measured (a claim over what the
/// run did not reach is not evaluated, and says why).
pub fn judge_team(sc: &TeamArmScenario, m: &TeamArmMetrics) -> Vec<Judged> {
    use crate::output::claim::sig;
    let c = &sc.claims;
    let reach = Reach::of(m.diverged_at_s, m.steps, sc.steps());
    let list = |v: &[f64]| format!("[{}]", v.iter().map(|x| sig(*x, 2)).collect::<Vec<_>>().join(", "));
    let within = |v: &[f64], b: &SVector<f64, 3>| v.iter().zip(b.iter()).all(|(v, b)| v <= b);
    let mut out = Vec::new();
    if matches!(sc.followers[0].estimator, ArmEstimator::Ppc { .. }) {
        for (j, f) in m.followers.iter().enumerate() {
            out.push(reach.every(
                format!(
                    "follower {}: estimation error κ(p_o − p_df) inside ρ at every sample (κ = {})",
                    j + 1,
                    sig(m.kappa, 4)
                ),
                f.funnel_violations == 0,
                format!(
                    "{} violations in {} samples, max |ξ| = {}",
                    f.funnel_violations,
                    m.steps,
                    sig(f.max_abs_xi, 3)
                ),
            ));
        }
    }
    out.push(reach.every(
        format!("tracking |p_o − p_dl| within {:?} at every sample", c.max_tracking_error.as_slice()),
        within(&m.max_abs_e_track, &c.max_tracking_error),
        format!("max |p_o − p_dl| = {} (m, m, rad)", list(&m.max_abs_e_track)),
    ));
    let bound =
        m.tracking_bound.as_ref().map_or(String::new(), |b| format!("; (T.8) bound (1 − w_l)ρ_∞ = {}", list(b)));
    let quarter = Window::last_quarter(m.tail_samples, (sc.steps() - sc.steps() / 4) as f64 / sc.sim.control_rate_hz);
    out.push(reach.over(
        &quarter,
        format!("last quarter: tracking |p_o − p_dl| within {:?}", c.tail_tracking_error.as_slice()),
        within(&m.tail_max_abs_e_track, &c.tail_tracking_error),
        format!("max {}{bound}", list(&m.tail_max_abs_e_track)),
    ));
    if let Some(tol) = c.load_share_tolerance {
        // A least-squares fit over the whole run: judged only on a run that reached its end.
        out.push(reach.over(
            &Window::reached(),
            format!("realised load shares within ±{tol} of c = {}", list(&m.load_shares)),
            m.max_load_share_error <= tol,
            format!(
                "ĉ = {} (least squares over the run, |L| up to {} N)",
                list(&m.realised_load_shares),
                sig(m.max_load_n, 3)
            ),
        ));
    }
    let worst = m.max_internal_wrench_error_n.iter().copied().fold(0.0, f64::max);
    out.push(reach.every(
        format!("internal wrench at its set point within {} N at every sample", c.internal_wrench_tolerance_n),
        worst <= c.internal_wrench_tolerance_n,
        format!(
            "max |W_i − c_i L − W_int,i| = {} N per robot (set points up to {} N)",
            list(&m.max_internal_wrench_error_n),
            sig(m.internal_wrench_set_point_n, 3)
        ),
    ));
    out.push(reach.every(
        format!("grasp forces ≤ {} N, moments ≤ {} N·m", c.max_grasp_force_n, c.max_grasp_moment_nm),
        m.max_grasp_force_n <= c.max_grasp_force_n && m.max_grasp_moment_nm <= c.max_grasp_moment_nm,
        format!("max {} N, {} N·m", sig(m.max_grasp_force_n, 3), sig(m.max_grasp_moment_nm, 3)),
    ));
    out.push(reach.every(
        format!("grasp constraint drift ≤ {}", c.max_grasp_drift),
        m.max_grasp_constraint_error <= c.max_grasp_drift,
        format!("max {}", sig(m.max_grasp_constraint_error, 2)),
    ));
    out.push(reach.every(
        "no controller fault",
        m.fault_ticks == 0,
        match m.first_fault_s {
            Some(t) => format!("{} fault ticks, the first at t = {} s", m.fault_ticks, sig(t, 3)),
            None => "0 fault ticks".into(),
        },
    ));
    out.push(reach.to_end("the closed chain of three stays bounded to the end", format!("ran all {} ticks", m.steps)));
    out
}
