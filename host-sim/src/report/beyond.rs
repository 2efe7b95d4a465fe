//! The report's studies of the beyond-thesis features, each cell judged against every claim its
//! scenario kind makes (issue 17): the tracking leader (A8/A9) over its reference and its start, the
//! N-robot team over N × c_l, and the adaptive object mass over M̂_o(0) × c_l.

use crate::commands::sweep;
use crate::mobile::claims;
use crate::one_d::team::{self, TeamMetrics, TeamScenario};
use crate::output::claim::Judged;
use crate::output::claim::{sig, Claim};
use crate::output::figure::{Figure, Panel, Series, Style};
use anyhow::{Context, Result};
use rayon::prelude::*;

/// How far the reference travels in every tracking cell (m): twice the shipped files' 8 m (40 s at
/// 0.2 m/s), so that the last half, where the tracking claim is judged, starts after 8 m at any speed.
pub const TRACKING_TRAVEL_M: f64 = 16.0;

/// One parameter of the tracking study, varied alone from the shipped file's point.
#[derive(Clone, Copy, Debug)]
pub struct TrackingParam {
    /// The dotted key in the scenario file.
    pub key: &'static str,
    /// Its name and unit, for labels.
    pub name: &'static str,
    pub unit: &'static str,
    pub values: &'static [f64],
}

/// The tracking study's parameters: the reference's amplitude, wavelength and speed, and the start.
pub const TRACKING_PARAMS: [TrackingParam; 5] = [
    TrackingParam {
        key: "leader.amplitude_m",
        name: "amplitude A",
        unit: "m",
        values: &[0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0],
    },
    TrackingParam {
        key: "leader.wavelength_m",
        name: "wavelength λ",
        unit: "m",
        values: &[2.0, 2.5, 3.0, 4.0, 6.0, 10.0, 20.0, 40.0],
    },
    TrackingParam {
        key: "leader.speed_x_mps",
        name: "speed ẋ_d",
        unit: "m/s",
        values: &[0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2],
    },
    TrackingParam { key: "initial.y_l_m", name: "start y_l", unit: "m", values: &[-2.0, -1.0, 0.0, 1.0, 2.0, 3.0] },
    TrackingParam {
        key: "initial.theta_rad",
        name: "start θ",
        unit: "rad",
        values: &[-1.5, -1.0, -0.5, 0.0, 0.3, 0.5, 1.0, 1.5],
    },
];

/// The range over which the guide (book/src/scenario-a.md) states that every claim of the tracking leader holds, per file
/// and parameter (the other parameters at the file's own values): `(file, key, lo, hi)`.
pub const TRACKING_RANGES: [(&str, &str, f64, f64); 10] = [
    ("A8", "leader.amplitude_m", 0.0, 2.0),
    ("A8", "leader.wavelength_m", 2.5, 40.0),
    ("A8", "leader.speed_x_mps", 0.05, 0.8),
    ("A8", "initial.y_l_m", -2.0, 3.0),
    ("A8", "initial.theta_rad", -1.0, 1.0),
    ("A9", "leader.amplitude_m", 0.0, 3.0),
    ("A9", "leader.wavelength_m", 2.5, 40.0),
    ("A9", "leader.speed_x_mps", 0.05, 0.8),
    ("A9", "initial.y_l_m", -2.0, 3.0),
    ("A9", "initial.theta_rad", -1.0, 1.0),
];

/// The guide's table of [`TRACKING_RANGES`], one line per parameter (a test checks the guide
/// carries it verbatim).
pub fn tracking_ranges_table() -> String {
    let mut out = String::from(
        "| varied alone (the rest as shipped) | grid tried | A8 (forward): every claim holds for | A9 (backward): every claim holds for |\n|---|---|---|---|\n",
    );
    for p in TRACKING_PARAMS {
        let grid: Vec<String> = p.values.iter().map(|v| v.to_string()).collect();
        let range = |file: &str| match tracking_range(file, p.key) {
            Some((lo, hi)) => format!("{lo} to {hi} {}", p.unit),
            None => "not stated".into(),
        };
        out.push_str(&format!(
            "| {} (`{}`) | {} {} | {} | {} |\n",
            p.name,
            p.key,
            grid.join(", "),
            p.unit,
            range("A8"),
            range("A9")
        ));
    }
    out
}

/// The stated range of `key` on `file`.
pub fn tracking_range(file: &str, key: &str) -> Option<(f64, f64)> {
    TRACKING_RANGES.iter().find(|r| r.0 == file && r.1 == key).map(|r| (r.2, r.3))
}

/// One cell of the tracking study.
#[derive(Clone, Debug)]
pub struct TrackingCell {
    /// "A8" or "A9".
    pub file: &'static str,
    pub param: TrackingParam,
    pub value: f64,
    pub duration_s: f64,
    /// Every claim of the run ([`claims::all`]).
    pub claims: Vec<Claim>,
    /// The tracking error over the last half (m, rad) and the follower's least funnel margin.
    pub tail_position_error_m: f64,
    pub tail_heading_error_rad: f64,
    pub min_funnel_margin: f64,
    pub max_abs_phi_l_rad: f64,
}

impl TrackingCell {
    pub fn holds(&self) -> bool {
        self.claims.iter().all(|c| c.holds)
    }

    /// Inside the range the guide states for this file and parameter.
    pub fn inside(&self) -> bool {
        tracking_range(self.file, self.param.key).is_some_and(|(lo, hi)| self.value >= lo && self.value <= hi)
    }

    /// The cell's row in the claims table. Inside the stated range the claim is that every claim
    /// of the run holds; outside, that one fails (the range ends where the study says it does).
    pub fn claim(&self) -> Claim {
        let p = &self.param;
        let (lo, hi) = tracking_range(self.file, p.key).unwrap_or((f64::NAN, f64::NAN));
        let failed: Vec<&str> = self.claims.iter().filter(|c| !c.holds).map(|c| c.text.as_str()).collect();
        let measured = format!(
            "last half: position within {} m, heading within {} rad; least funnel margin {}; max |φ_l| = {} rad{}",
            sig(self.tail_position_error_m, 3),
            sig(self.tail_heading_error_rad, 3),
            sig(self.min_funnel_margin, 3),
            sig(self.max_abs_phi_l_rad, 3),
            if failed.is_empty() { String::new() } else { format!("; fails: {}", failed.join("; ")) }
        );
        let at = format!("{} = {} {} ({:.0} s)", p.name, self.value, p.unit, self.duration_s);
        if self.inside() {
            Claim {
                text: format!(
                    "{at}, inside the stated range {lo} to {hi} {}: all {} claims of the run hold",
                    p.unit,
                    self.claims.len()
                ),
                holds: self.holds(),
                measured,
            }
        } else {
            Claim {
                text: format!(
                    "{at}, outside the stated range {lo} to {hi} {}: the range ends here, a claim fails",
                    p.unit
                ),
                holds: !self.holds(),
                measured,
            }
        }
    }
}

/// The tracking study over the A8 and A9 scenario texts: each parameter of [`TRACKING_PARAMS`]
/// varied alone, each cell run until the reference has travelled [`TRACKING_TRAVEL_M`].
pub fn tracking_study(files: &[(&'static str, &str)], tick: impl Fn() + Sync) -> Result<Vec<TrackingCell>> {
    let cells: Vec<(&'static str, &str, TrackingParam, f64)> = files
        .iter()
        .flat_map(|&(file, text)| {
            TRACKING_PARAMS.iter().flat_map(move |&p| p.values.iter().map(move |&v| (file, text, p, v)))
        })
        .collect();
    cells
        .par_iter()
        .map(|&(file, text, param, value)| {
            let origin = format!("{file} with {} = {value}", param.key);
            let mut t: toml::Table = text.parse().with_context(|| format!("{file}: not TOML"))?;
            sweep::set_key(&mut t, param.key, value)?;
            let base = crate::dispatch::parse_as::<crate::Scenario>(&toml::to_string(&t)?, &origin)?;
            let speed = match base.leader {
                tacit_controllers::LeaderParams::Tracking(p) => p.speed_x_mps as f64,
                _ => anyhow::bail!("{origin}: the tracking study needs a tracking leader"),
            };
            let duration_s = (TRACKING_TRAVEL_M / speed).round();
            sweep::set_key(&mut t, "sim.duration_s", duration_s)?;
            let sc = crate::dispatch::parse_as::<crate::Scenario>(&toml::to_string(&t)?, &origin)?;
            let m = crate::mobile::run::metrics_in_memory(&sc)?;
            tick();
            let tr = m.tracking.clone().unwrap_or_default();
            Ok(TrackingCell {
                file,
                param,
                value,
                duration_s,
                claims: claims::all(&sc, &m),
                tail_position_error_m: tr.tail_max_position_error_m,
                tail_heading_error_rad: tr.tail_max_abs_heading_error_rad,
                min_funnel_margin: m.min_funnel_margin,
                max_abs_phi_l_rad: m.max_abs_phi_l_rad,
            })
        })
        .collect()
}

/// The tracking study's figure for one file: per parameter, the last half's position error, cells
/// where every claim holds and cells where one fails apart, with the 2 cm the claim allows.
pub fn tracking_figure(cells: &[TrackingCell], file: &str) -> Figure {
    let mut panels = Vec::new();
    for p in TRACKING_PARAMS {
        let mine: Vec<&TrackingCell> = cells.iter().filter(|c| c.file == file && c.param.key == p.key).collect();
        let (lo, hi) = tracking_range(file, p.key).unwrap_or((f64::NAN, f64::NAN));
        let mut panel = Panel::new(
            &format!("{file}: {} varied alone (stated range {lo} to {hi} {})", p.name, p.unit),
            &format!("{} ({})", p.name, p.unit),
            "last-half position error (m)",
        );
        panel.log_y = true;
        // A perfect cell (0 m) cannot sit on a log axis: floor it at 0.1 mm.
        let point = |c: &&TrackingCell| (c.value, c.tail_position_error_m.clamp(1e-4, 1e3));
        let held: Vec<(f64, f64)> = mine.iter().filter(|c| c.holds()).map(point).collect();
        let broke: Vec<(f64, f64)> = mine.iter().filter(|c| !c.holds()).map(point).collect();
        // Room above the data for the legend (upper right): a decade over the largest error.
        let ys = held.iter().chain(&broke).map(|q| q.1);
        let (lo, hi) = ys.fold((0.02f64, 0.02f64), |(a, b), y| (a.min(y), b.max(y)));
        panel.y_range = Some((0.5 * lo, 30.0 * hi));
        panel.series.push(Series::new("every claim holds", Style::Markers, held));
        panel.series.push(Series::new("a claim fails", Style::Markers, broke));
        let (x0, x1) = (p.values[0], p.values[p.values.len() - 1]);
        panel.series.push(Series::new("the claim's 2 cm", Style::Bound, vec![(x0, 0.02), (x1, 0.02)]));
        panels.push(panel);
    }
    let mut f = Figure::new(
        &format!("study-tracking-{}", file.to_lowercase()),
        None,
        &format!(
            "The tracking leader's study, {file}: each parameter varied alone from the shipped file's point, every \
             cell run until the reference has travelled {TRACKING_TRAVEL_M} m, judged on every claim of the run (the \
             follower's funnels and alignment, |φ_l| < π/2, and the last half's tracking within 2 cm and 0.03 rad). \
             A failing cell can fail a claim other than the position error plotted."
        ),
        panels,
    );
    f.size = (900, 1300);
    f
}

/// One cell of a team study: the team, its run, and every team claim judged on it.
#[derive(Clone, Debug)]
pub struct TeamCell {
    pub sc: TeamScenario,
    pub metrics: TeamMetrics,
    pub judged: Vec<Judged>,
}

impl TeamCell {
    pub fn failed(&self) -> Vec<&str> {
        self.judged.iter().filter(|c| !c.holds()).map(|c| c.text.as_str()).collect()
    }
}

/// Runs every team of `teams` in-process and judges it ([`team::judge`]).
pub fn team_study(teams: Vec<TeamScenario>, tick: impl Fn() + Sync) -> Result<Vec<TeamCell>> {
    teams
        .into_par_iter()
        .map(|sc| {
            let metrics = team::run(&sc, crate::link::LinkKind::InProc, &Default::default(), |_| {})
                .with_context(|| format!("the study's team {}", sc.name))?;
            tick();
            let judged = team::judge(&sc, &metrics);
            Ok(TeamCell { sc, metrics, judged })
        })
        .collect()
}

/// The N × c_l study's teams: B4's bodies and estimator, N robots, equal follower shares.
pub const TEAM_SIZES: [usize; 6] = [2, 3, 5, 9, 13, 17];
pub const LEADER_SHARES: [f32; 3] = [0.2, 0.5, 0.8];

/// The adaptive-mass study's initial estimates M̂_o(0)/M_o: ±50% and between.
pub const MASS_RATIOS: [f32; 4] = [0.5, 0.75, 1.25, 1.5];

/// The adaptive-mass study's teams: B5 with every robot's M̂_o(0) = ratio · M_o and the leader's share c_l.
pub fn mass_teams(b5: &TeamScenario) -> Vec<(f32, f32, TeamScenario)> {
    let m_o = b5.plant.object_mass_kg as f32;
    MASS_RATIOS
        .iter()
        .flat_map(|&r| LEADER_SHARES.map(move |c| (r, c)))
        .map(|(r, c)| {
            let mut sc = b5.with_leader_share(c).with_object_mass(r * m_o);
            sc.name = format!("{}-mhat{r}-cl{c}", b5.name);
            (r, c, sc)
        })
        .collect()
}

/// A team cell's row: every team claim holds, with the named figure measured.
pub fn team_claim(cell: &TeamCell, text: String, measured: String) -> Claim {
    let failed = cell.failed();
    Claim {
        text,
        holds: failed.is_empty(),
        measured: if failed.is_empty() { measured } else { format!("{measured}; fails: {}", failed.join("; ")) },
    }
}

/// The runs these studies make (for the report's progress bar).
pub const RUNS: u64 = {
    let mut cells = 0;
    let mut i = 0;
    while i < TRACKING_PARAMS.len() {
        cells += TRACKING_PARAMS[i].values.len();
        i += 1;
    }
    (2 * cells + (TEAM_SIZES.len() + MASS_RATIOS.len()) * LEADER_SHARES.len()) as u64
};
