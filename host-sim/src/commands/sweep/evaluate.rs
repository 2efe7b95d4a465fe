//! One point of a sweep run and measured: the scenario kind it is, its metrics, and whether its claims hold.

use super::*;

/// What one point produced: named numbers and whether every claim held.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub metrics: Vec<f64>,
    pub claims_hold: bool,
}

/// The scenario kinds a sweep can run, each with its metric columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Mobile,
    Manip,
    Planar,
    Spatial,
}

impl Kind {
    pub fn of_text(text: &str) -> Kind {
        let t: Option<toml::Table> = text.parse().ok();
        match t.as_ref().and_then(|t| t.get("kind")).and_then(|k| k.as_str()) {
            Some(crate::manip_1d::pair::KIND) => Kind::Manip,
            Some(crate::arms::PLANAR_KIND) => Kind::Planar,
            Some(crate::arms::SPATIAL_KIND) => Kind::Spatial,
            _ => Kind::Mobile,
        }
    }

    /// The metric columns of this kind, in [`Outcome::metrics`] order.
    pub fn metrics(self) -> &'static [&'static str] {
        match self {
            Kind::Mobile => &[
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
            ],
            Kind::Manip => &[
                "funnel_violations",
                "max_abs_xi",
                "tail_max_abs_e_est_m",
                "tail_max_abs_e_track_m",
                "max_abs_grasp_force_n",
                "diverged",
                "funnel_violation_fraction",
            ],
            Kind::Planar | Kind::Spatial => &[
                "funnel_violations",
                "max_abs_xi",
                "tail_max_abs_e_track",
                "max_grasp_force_n",
                "min_obstacle_clearance_m",
                "diverged",
                "funnel_violation_fraction",
            ],
        }
    }

    /// The metric `tacit sweep` plots unless told: the fraction of ticks outside the funnel, which
    /// (unlike a count of ticks) compares across control rates.
    pub const DEFAULT_METRIC: &'static str = "funnel_violation_fraction";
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

/// A last-quarter metric, or NaN when the run has no sample there.
fn tail(samples: u64, v: f64) -> f64 {
    if samples > 0 {
        v
    } else {
        f64::NAN
    }
}

/// `count` of `of` ticks as a fraction (0 of none).
fn fraction(count: u64, of: u64) -> f64 {
    if of == 0 {
        0.0
    } else {
        count as f64 / of as f64
    }
}

pub(super) fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Parses and validates a scenario text of any kind, without running it.
pub fn validate(text: &str, origin: &str) -> Result<()> {
    match Kind::of_text(text) {
        Kind::Mobile => crate::Scenario::parse(text, origin).map(|_| ())?,
        Kind::Manip => crate::manip_1d::pair::ManipScenario::parse(text, origin).map(|_| ())?,
        Kind::Planar => crate::arms::PlanarScenario::parse(text, origin).map(|_| ())?,
        Kind::Spatial => crate::arms::SpatialScenario::parse(text, origin).map(|_| ())?,
    }
    Ok(())
}

/// Runs one scenario text (in-process) and reduces it to its kind's metrics.
pub fn evaluate(text: &str, origin: &str) -> Result<Outcome> {
    match Kind::of_text(text) {
        Kind::Mobile => {
            let sc = crate::Scenario::parse(text, origin)?;
            let m = mobile_metrics(&sc)?;
            let f = &m.final_state;
            Ok(Outcome {
                metrics: vec![
                    m.funnel_violations_after_first as f64,
                    m.min_funnel_margin,
                    m.max_abs_phi_l_rad,
                    f.leader_distance_m,
                    f.z1_m,
                    f.theta_rad,
                    f.phi_l_rad,
                    m.contact_failure_ticks as f64,
                    flag(claims::reached_goal(&sc, &m)),
                    flag(claims::converged(&sc, &m)),
                    fraction(m.funnel_violations_after_first, m.steps),
                ],
                claims_hold: claims::all(&sc, &m).iter().all(|c| c.holds),
            })
        }
        Kind::Manip => {
            let sc = crate::manip_1d::pair::ManipScenario::parse(text, origin)?;
            let m = crate::manip_1d::pair::run(&sc, LinkKind::InProc, |_| {})?;
            Ok(Outcome {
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
                claims_hold: crate::manip_1d::claims::manip(&sc, &m).iter().all(|c| c.holds),
            })
        }
        Kind::Planar => arm_outcome(&crate::arms::PlanarScenario::parse(text, origin)?),
        Kind::Spatial => arm_outcome(&crate::arms::SpatialScenario::parse(text, origin)?),
    }
}

/// Runs a Scenario A file in-process, metrics only.
pub fn mobile_metrics(sc: &crate::Scenario) -> Result<crate::output::metrics::Metrics> {
    let opts = crate::RunOptions::in_memory(LinkKind::InProc);
    Ok(crate::run_scenario(sc, &opts)?.summary.metrics)
}

fn arm_outcome<const R: usize, const N: usize>(sc: &crate::arms::ArmScenario<R, N>) -> Result<Outcome> {
    let m = crate::arms::run(sc, LinkKind::InProc, &Default::default(), |_| {})?;
    Ok(Outcome {
        metrics: vec![
            m.funnel_violations as f64,
            m.max_abs_xi,
            tail(m.tail_samples, m.tail_max_abs_e_track.iter().copied().fold(0.0, f64::max)),
            m.max_grasp_force_n,
            m.min_obstacle_clearance_m.unwrap_or(f64::NAN),
            flag(m.diverged_at_s.is_some()),
            fraction(m.funnel_violations, m.steps),
        ],
        claims_hold: crate::arms::claims(sc, &m).iter().all(|c| c.1),
    })
}
