//! One point of a sweep run and measured: the scenario kind it is, its metrics, and whether its claims hold.

use super::*;

pub use crate::family::Measured as Outcome;

/// The metric `tacit sweep` plots unless told: the fraction of ticks outside the funnel, which
/// (unlike a count of ticks) compares across control rates.
pub const DEFAULT_METRIC: &str = "funnel_violation_fraction";

impl Spec {
    /// The family of the study's scenario (its text was loaded when the study was made).
    pub fn kind(&self) -> Result<crate::dispatch::Kind> {
        Ok(crate::dispatch::Kind::of(&self.text, &self.scenario)?)
    }

    /// The metric columns of the study's family, in [`Outcome::metrics`] order.
    pub fn metrics(&self) -> Result<&'static [&'static str]> {
        Ok(self.kind()?.sweep_metrics())
    }
}

/// A metric's name and unit for an axis label ("funnel violations (fraction of ticks)").
pub fn metric_label(metric: &str) -> String {
    let named = match metric {
        "funnel_violations_after_first" => "funnel violations after the first tick (ticks)",
        "funnel_violations" => "funnel violations (ticks)",
        "funnel_violation_fraction" => "funnel violations (fraction of ticks)",
        "min_funnel_margin" => "least funnel margin, 1 − max |ξ|",
        "max_abs_phi_l_rad" => "max |φ_l| (rad)",
        "final_leader_distance_m" => "leader's final distance to the goal (m)",
        "final_z1_m" => "final z₁ (m)",
        "final_theta_rad" => "final θ (rad)",
        "final_phi_l_rad" => "final φ_l (rad)",
        "contact_failure_ticks" => "ticks with the contact lost",
        "reached_goal" => "reached the goal (1 = yes)",
        "converged" => "converged (1 = yes)",
        "max_abs_xi" => "max |ξ| (normalised error)",
        "tail_max_abs_e_est_m" => "last-quarter max |e_est| (m)",
        "tail_max_abs_e_track_m" => "last-quarter max |e_track| (m)",
        "tail_max_abs_e_track" => "last-quarter max |e_track| (m or rad)",
        "max_abs_grasp_force_n" | "max_grasp_force_n" => "max grasp force (N)",
        "min_obstacle_clearance_m" => "least obstacle clearance (m)",
        "diverged" => "diverged (1 = yes)",
        "claims_hold" => "every claim holds (1 = yes)",
        other => other,
    };
    named.to_string()
}

/// A scenario key's name and unit for an axis: the last part of the dotted key, its unit suffix
/// written as a unit ("follower.k_f_mps" → "k_f (m/s)"); a key of no known suffix as it is.
pub fn key_label(key: &str) -> String {
    match key_name_unit(key) {
        (name, Some(u)) => format!("{name} ({u})"),
        (name, None) => name,
    }
}

/// A key at a value, for a legend: "control_rate = 1000 Hz".
pub fn key_value_label(key: &str, v: f64) -> String {
    let v = crate::output::claim::sig(v, 4);
    match key_name_unit(key) {
        (name, Some(u)) => format!("{name} = {v} {u}"),
        (name, None) => format!("{name} = {v}"),
    }
}

/// A key's name and unit (see [`key_label`]).
fn key_name_unit(key: &str) -> (String, Option<&'static str>) {
    let last = key.rsplit('.').next().unwrap_or(key);
    // A numbered key (leader.eigenvalues_per_s.0) names its element.
    let (last, index) = match last.parse::<usize>() {
        Ok(i) => (key.rsplit('.').nth(1).unwrap_or(last), Some(i)),
        Err(_) => (last, None),
    };
    const UNITS: [(&str, &str); 13] = [
        ("_per_s", "1/s"),
        ("_radps", "rad/s"),
        ("_mps", "m/s"),
        ("_hz", "Hz"),
        ("_nm", "N·m"),
        ("_kg", "kg"),
        ("_rad", "rad"),
        ("_n", "N"),
        ("_m", "m"),
        ("_s", "s"),
        ("_ticks", "ticks"),
        ("_deg", "°"),
        ("_npm", "N/m"),
    ];
    let (name, unit) = UNITS
        .iter()
        .find(|(suffix, _)| last.ends_with(suffix) && last.len() > suffix.len())
        .map_or((last, None), |(suffix, unit)| (&last[..last.len() - suffix.len()], Some(*unit)));
    let name = match index {
        Some(i) => format!("{name}[{i}]"),
        None => name.to_string(),
    };
    (name, unit)
}

pub(super) use crate::family::flag;

/// Parses and validates a scenario text of any kind, without running it.
pub fn validate(text: &str, origin: &str) -> Result<()> {
    crate::dispatch::parse(text, origin)?;
    Ok(())
}

/// Runs one scenario text (in-process) and reduces it to its family's metrics.
pub fn evaluate(text: &str, origin: &str) -> Result<Outcome> {
    crate::dispatch::parse(text, origin)?.measure()
}
