//! `tacit report`: run the shipped scenarios and the studies, regenerate the thesis's figures, judge
//! every claim, and write one self-contained HTML page with the PNG and SVG figures beside it.

pub mod beyond;
pub mod gallery;
pub mod studies;

use crate::output::claim::Claim;
use crate::output::figure::{self, Figure};
use anyhow::{anyhow, Context, Result};
use base64::Engine;
use gallery::{ArmRun, ManipRun, MobileRun};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use studies::Grids;

/// One row of the claims table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    pub scenario: String,
    pub claim: String,
    pub figure: String,
    pub measured: String,
    pub holds: bool,
}

fn rows(scenario: &str, figure: &str, claims: Vec<Claim>) -> Vec<Row> {
    claims
        .into_iter()
        .map(|c| Row {
            scenario: scenario.to_string(),
            claim: c.text,
            figure: figure.to_string(),
            measured: c.measured,
            holds: c.holds,
        })
        .collect()
}

/// A section of the page: a heading, some prose, and figures.
#[derive(Clone, Debug)]
pub struct Section {
    pub title: String,
    pub prose: String,
    pub figures: Vec<Figure>,
    /// Figures shown small, side by side (still frames).
    pub strip: bool,
}

fn section(title: &str, prose: &str, figures: Vec<Figure>) -> Section {
    Section { title: title.into(), prose: prose.into(), figures, strip: false }
}

/// Everything the report computed, before anything is written.
#[derive(Clone, Debug)]
pub struct Report {
    pub sections: Vec<Section>,
    pub claims: Vec<Row>,
    pub grids_name: &'static str,
    pub runs: u64,
}

impl Report {
    /// Every figure, in page order.
    pub fn figures(&self) -> impl Iterator<Item = &Figure> {
        self.sections.iter().flat_map(|s| s.figures.iter())
    }

    /// The figure that regenerates thesis figure `number`.
    pub fn thesis_figure(&self, number: &str) -> Option<&Figure> {
        self.figures().find(|f| f.thesis == Some(number))
    }
}

fn scenario_dir() -> PathBuf {
    crate::default_scenario_dir()
}

fn read(rel: &str) -> Result<(String, String)> {
    let p = scenario_dir().join(rel);
    let text = std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
    Ok((text, p.display().to_string()))
}

fn mobile(rel: &str) -> Result<MobileRun> {
    let (text, origin) = read(rel)?;
    gallery::run_mobile(&crate::Scenario::parse(&text, &origin)?)
}

fn manip(rel: &str) -> Result<ManipRun> {
    let (text, origin) = read(rel)?;
    gallery::run_manip(&crate::manip_1d::pair::ManipScenario::parse(&text, &origin)?)
}

/// The runs behind the thesis's figures.
enum Job {
    Mobile(Box<MobileRun>),
    Manip(Box<ManipRun>),
    Arm(Box<ArmRun>),
}

const MOBILE_FILES: [&str; 7] = [
    "mobile/a1-follower-manoeuvres.toml",
    "mobile/a2-open-loop-forward.toml",
    "mobile/a3-open-loop-backward.toml",
    "mobile/a4-closed-loop-forward-pos.toml",
    "mobile/a5-closed-loop-backward-pos.toml",
    "mobile/a6-closed-loop-forward-neg.toml",
    "mobile/a7-closed-loop-backward-neg.toml",
];
const MOBILE_1KHZ: [&str; 2] =
    ["mobile/a1-follower-manoeuvres-1khz.toml", "mobile/a5-closed-loop-backward-pos-1khz.toml"];
const TRACKING_FILES: [&str; 2] =
    ["mobile/a8-closed-loop-tracking.toml", "mobile/a9-closed-loop-tracking-backward.toml"];
const MANIP_FILES: [&str; 2] = ["manipulator/b1-sinusoid-1d.toml", "manipulator/b1-sinusoid-1d-baseline.toml"];
const PLANAR_FILE: &str = "manipulator/b2-planar-transport.toml";
const SPATIAL_FILE: &str = "manipulator/b3-spatial-transport.toml";

/// The thesis-scenario runs [`build`] makes before the studies.
pub const THESIS_RUNS: u64 =
    (MOBILE_FILES.len() + MOBILE_1KHZ.len() + TRACKING_FILES.len() + MANIP_FILES.len() + 2 + 5) as u64 + beyond::RUNS;

/// Runs everything and builds the figures and the claims table; `tick` is called after each run.
pub fn build(grids: &Grids, tick: &(dyn Fn() + Sync)) -> Result<Report> {
    let mut names: Vec<&str> =
        MOBILE_FILES.iter().chain(&MOBILE_1KHZ).chain(&TRACKING_FILES).chain(&MANIP_FILES).copied().collect();
    names.extend([PLANAR_FILE, SPATIAL_FILE]);
    let jobs: Vec<Job> = names
        .par_iter()
        .map(|&rel| {
            let job = if rel.starts_with("mobile/") {
                Job::Mobile(Box::new(mobile(rel)?))
            } else if rel == PLANAR_FILE {
                let (t, o) = read(rel)?;
                Job::Arm(Box::new(gallery::run_arm(&crate::arms::PlanarScenario::parse(&t, &o)?)?))
            } else if rel == SPATIAL_FILE {
                let (t, o) = read(rel)?;
                Job::Arm(Box::new(gallery::run_arm(&crate::arms::SpatialScenario::parse(&t, &o)?)?))
            } else {
                Job::Manip(Box::new(manip(rel)?))
            };
            tick();
            Ok(job)
        })
        .collect::<Result<Vec<Job>>>()?;
    let mut mob = Vec::new();
    let mut man = Vec::new();
    let mut arm = Vec::new();
    for j in jobs {
        match j {
            Job::Mobile(m) => mob.push(*m),
            Job::Manip(m) => man.push(*m),
            Job::Arm(a) => arm.push(*a),
        }
    }
    let [a1, a2, a3, a4, a5, a6, a7, a1k, a5k, a8, a9] =
        <[MobileRun; 11]>::try_from(mob).map_err(|_| anyhow!("runs lost"))?;
    let [b1, b1_base] = <[ManipRun; 2]>::try_from(man).map_err(|_| anyhow!("runs lost"))?;
    let [b2, b3] = <[ArmRun; 2]>::try_from(arm).map_err(|_| anyhow!("runs lost"))?;

    let mut claims = Vec::new();
    for (r, figs) in [
        (&a1, "2.6, 2.7, 2.8"),
        (&a2, "2.11, 2.12"),
        (&a3, "2.13, 2.14"),
        (&a4, "2.16, 2.17"),
        (&a5, "2.20, 2.21"),
        (&a6, "2.22"),
        (&a7, "2.23"),
        (&a1k, "—"),
        (&a5k, "frames"),
        (&a8, "tracking"),
        (&a9, "tracking"),
    ] {
        claims.extend(rows(&r.sc.name, figs, crate::mobile::claims::all(&r.sc, &r.metrics)));
    }
    let backward_fixed = a3.metrics.max_abs_phi_l_rad > std::f64::consts::FRAC_PI_2
        && a5.metrics.max_abs_phi_l_rad < std::f64::consts::FRAC_PI_2;
    claims.extend(rows(
        "A3 vs A5",
        "2.21",
        vec![Claim {
            text: "backward, the closed loop keeps φ_l inside (−π/2, π/2) where the open loop leaves it".into(),
            holds: backward_fixed,
            measured: format!(
                "max |φ_l|: open {:.3}, closed {:.3} rad",
                a3.metrics.max_abs_phi_l_rad, a5.metrics.max_abs_phi_l_rad
            ),
        }],
    ));
    claims.extend(rows(&b1.sc.name, "3.3", crate::manip_1d::claims::manip(&b1.sc, &b1.metrics)));
    let ratio = b1_base.metrics.tail_max_abs_e_est_m / b1.metrics.tail_max_abs_e_est_m.max(1e-12);
    claims.extend(rows(
        "B1 vs baseline",
        "3.4, 3.5",
        vec![Claim {
            text: "the linear baseline keeps an estimation error at least 10× the PPC estimator's".into(),
            holds: ratio >= 10.0,
            measured: format!(
                "last quarter: baseline {:.4} m, PPC {:.5} m ({ratio:.0}×)",
                b1_base.metrics.tail_max_abs_e_est_m, b1.metrics.tail_max_abs_e_est_m
            ),
        }],
    ));
    for a in [&b2, &b3] {
        for (text, holds) in &a.claims {
            claims.push(Row {
                scenario: a.name.clone(),
                claim: text.clone(),
                figure: "frames".into(),
                measured: String::new(),
                holds: *holds,
            });
        }
    }

    let mut sections = vec![
        section(
            "Scenario A, the follower (§2.2.3)",
            &format!(
                "{}: the scripted leader makes two 90° turns; the follower runs (2.25)–(2.26) with the thesis's \
                 gains k_f = k_τ = 0.1 at {} Hz.",
                a1.sc.name, a1.sc.sim.control_rate_hz
            ),
            vec![
                gallery::force_error(&a1, "2.6"),
                gallery::torque_error(&a1, "2.7"),
                gallery::paths(
                    &a1,
                    "2.8",
                    "The follower's behaviour: the robots' paths, the bar drawn every few seconds. Meeting the force and \
                     torque goals keeps the contact and aligns the follower with the object.",
                ),
                gallery::inputs(&a1, "2.9"),
            ],
        ),
        section(
            "Scenario A, the open-loop leader (§2.3.2)",
            "The leader drives to the origin with (2.55) and never measures φ_l.",
            vec![
                gallery::leader_state(&a2, "2.10"),
                gallery::paths(&a2, "2.11", "Open-loop forward motion. The leader converges to the origin with zero heading."),
                gallery::phi_l(&a2, "2.12", "φ_l may not converge to zero, but it stays bounded: the leader turns gently."),
                gallery::paths(&a3, "2.13", "Open-loop backward motion. The leader reaches the origin, but the object's heading is reversed."),
                gallery::phi_l(&a3, "2.14", "φ_l is unbounded: it leaves (−π/2, π/2), the jack-knife."),
            ],
        ),
        section(
            "Scenario A, the closed-loop leader (§2.3.5)",
            "The leader measures φ_l and runs Astolfi's law on the chained form (2.59) of the car-like formation.",
            vec![
                gallery::paths(&a4, "2.16", "Forward motion for positive initial θ."),
                gallery::state(&a4, "2.17"),
                gallery::chained_state(&a4, "2.18"),
                gallery::sigma_state(&a4, "2.19"),
                gallery::paths(&a5, "2.20", "Backward motion for positive initial θ."),
                gallery::phi_l_compare(&a3, &a5, "2.21"),
                gallery::paths(&a6, "2.22", "Forward motion for negative initial θ."),
                gallery::paths(&a7, "2.23", "Backward motion for negative initial θ."),
            ],
        ),
        Section {
            title: "The formation, to scale".into(),
            prose: format!(
                "{} (the firmware-realistic 1 kHz set): the leader (blue) reverses to the origin, pushing the bar and \
                 the follower (red) ahead of it. Then {} and {} from above: both arms (joint origins, base squares \
                 0.5 m) and the object between the grasps.",
                a5k.sc.name, b2.name, b3.name
            ),
            figures: gallery::mobile_frames(&a5k, 6)
                .into_iter()
                .chain(gallery::arm_frames(&b2, 4))
                .chain(gallery::arm_frames(&b3, 4))
                .collect(),
            strip: true,
        },
        section(
            "Scenario B, one coordinate (§3.3)",
            "B1: a sinusoidal leader trajectory, equal load shares, D = 1, K = 10. The follower estimates the \
             leader's desired trajectory from its own sensors, with the prescribed-performance estimator (3.18) or \
             the linear baseline.",
            vec![
                gallery::manip_errors(&b1, "3.3", "Variation: the prescribed-performance estimator (3.18)–(3.19)."),
                gallery::manip_errors(&b1_base, "3.4", "Original: the linear baseline estimator."),
                gallery::manip_superimposed(&b1, &b1_base, "3.5"),
            ],
        ),
    ];

    let mut tracking_figs =
        vec![gallery::tracking_paths(&a8), gallery::tracking_paths(&a9), gallery::tracking_errors(&[&a8, &a9])];
    tracking_figs.extend(gallery::mobile_frames(&a9, 3));
    // The tracking leader swept over its reference and its start (issue 17), each cell judged.
    let (a8_text, _) = read(TRACKING_FILES[0])?;
    let (a9_text, _) = read(TRACKING_FILES[1])?;
    let tracking = beyond::tracking_study(&[("A8", &a8_text), ("A9", &a9_text)], tick)?;
    for file in ["A8", "A9"] {
        tracking_figs.push(beyond::tracking_figure(&tracking, file));
        let name = if file == "A8" { &a8.sc.name } else { &a9.sc.name };
        claims.extend(rows(
            name,
            "tracking study",
            tracking.iter().filter(|c| c.file == file).map(beyond::TrackingCell::claim).collect(),
        ));
    }
    sections.push(section(
        "Beyond the thesis: trajectory tracking in Scenario A",
        "The closed-loop leader follows a path, not only a point: a sinusoid of 0.5 m amplitude and 6 m \
         wavelength, generated on board, tracked with the linear time-varying chained-form law of De Luca, Oriolo and \
         Samson (Feedback control of a nonholonomic car-like robot, in Robot Motion Planning and Control, \
         LNCIS 229, Springer 1998), on the same chained form (2.59) as the point stabiliser. A9 runs it in \
         reverse, where the open loop jack-knifes. The follower is unchanged and keeps its funnels. The study \
         varies the reference's amplitude, wavelength and speed and the start, one at a time, and judges every \
         claim in every cell (rows \"tracking study\"); the README states the ranges.",
        tracking_figs,
    ));

    // N robots and the unknown mass (one coordinate).
    let team = |rel: &str| -> Result<crate::manip_1d::team::TeamScenario> {
        let (t, o) = read(rel)?;
        Ok(crate::manip_1d::team::TeamScenario::parse(&t, &o)?)
    };
    let b4 = gallery::run_team(&team("manipulator/b4-three-robots-1d.toml")?, "B4")?;
    tick();
    let b5 = team("manipulator/b5-unknown-mass-1d.toml")?;
    let m_o = b5.plant.object_mass_kg;
    let mut variants = Vec::new();
    for (adapt, m_hat) in [(true, 0.7), (true, 1.3), (false, 0.7), (false, 1.3)] {
        let mut sc = b5.clone().with_object_mass((m_hat * m_o) as f32);
        if !adapt {
            sc.leader.mass_adaptation = None;
        }
        let label = format!("M̂_o(0) = {m_hat} M_o, {}", if adapt { "adaptive" } else { "fixed" });
        variants.push((adapt, m_hat, sc, label));
    }
    let b5_runs: Vec<gallery::TeamRun> =
        variants.par_iter().map(|(_, _, sc, label)| gallery::run_team(sc, label)).collect::<Result<_>>()?;
    for _ in &b5_runs {
        tick();
    }
    let b1_bound = 1.1
        * crate::manip_1d::claims::b1_track_bound(&b5.followers[0]).ok_or(anyhow!("B5 must run the PPC estimator"))?;
    let bm = &b4.metrics;
    let b4_bound = b4.sc.track_bound().unwrap_or(0.0);
    let b4_violations: u64 = bm.followers.iter().map(|f| f.funnel_violations).sum();
    let weight_error = bm.followers.iter().map(|f| f.tail_max_abs_e_est_m).fold(0.0, f64::max);
    claims.extend(rows(
        &b4.sc.name,
        "N robots",
        vec![
            Claim {
                text: format!("each of the {} followers keeps |e| < ρ at every sample, e = κ(p_o − p_df), κ = (N + r)/(1 + r c_l) (N.5)", bm.followers.len()),
                holds: b4_violations == 0 && bm.diverged_at_s.is_none(),
                measured: format!("{b4_violations} violations, estimation error ≤ {weight_error:.4} m over the last quarter"),
            },
            Claim {
                text: format!("|p_o − p_dl| settles within (1 − w_l)ρ_∞ = {b4_bound:.4} m (N.8), last quarter"),
                holds: bm.tail_max_abs_e_track_m < b4_bound,
                measured: format!("{:.4} m", bm.tail_max_abs_e_track_m),
            },
            Claim {
                text: "the followers, with no message between them, hold the same estimate (to 10⁻⁶ m)".into(),
                holds: bm.max_follower_disagreement_m < 1e-6,
                measured: format!("{:.1e} m apart at most", bm.max_follower_disagreement_m),
            },
        ],
    ));
    // The studies of issue 17: B4's bodies and estimator over N × c_l, and B5's adaptive mass over
    // M̂_o(0) × c_l, every team claim judged per cell.
    let teams = beyond::TEAM_SIZES
        .iter()
        .flat_map(|&n| beyond::LEADER_SHARES.map(|c| b4.sc.with_equal_followers(n, c)))
        .collect();
    let study = beyond::team_study(teams, tick)?;
    claims.extend(rows(
        &b4.sc.name,
        "N × c_l study",
        study
            .iter()
            .map(|cell| {
                let (sc, m) = (&cell.sc, &cell.metrics);
                let bound = m.track_bound_m.unwrap_or(f64::NAN);
                beyond::team_claim(
                    cell,
                    format!(
                        "N = {}, c_l = {}, equal follower shares (κ = {:.3}): all {} team claims hold, (N.8) among them",
                        sc.robots(),
                        sc.leader.impedance.load_share,
                        m.kappa,
                        cell.judged.len()
                    ),
                    format!(
                        "|p_o − p_dl| ≤ {:.4} m against {bound:.4} m ({:.2}×)",
                        m.tail_max_abs_e_track_m,
                        m.tail_max_abs_e_track_m / bound
                    ),
                )
            })
            .collect(),
    ));
    let b5_teams = beyond::mass_teams(&b5);
    let mass_study = beyond::team_study(b5_teams.iter().map(|(_, _, sc)| sc.clone()).collect(), tick)?;
    claims.extend(rows(
        &b5.name,
        "M̂_o(0) × c_l study",
        b5_teams
            .iter()
            .zip(&mass_study)
            .map(|((ratio, c_l, _), cell)| {
                let m = &cell.metrics;
                let bound = m.track_bound_m.unwrap_or(f64::NAN);
                beyond::team_claim(
                    cell,
                    format!(
                        "M̂_o(0) = {ratio} M_o, c_l = {c_l}: all {} team claims hold, M̂_o within 1% of M_o and (N.8) among them",
                        cell.judged.len()
                    ),
                    format!(
                        "M̂_o ends at {:.4} kg (true {m_o} kg), last quarter within {:.4} kg; |p_o − p_dl| ≤ {:.4} m against {bound:.4} m",
                        m.mass.final_kg, m.mass.tail_max_abs_error_kg, m.tail_max_abs_e_track_m
                    ),
                )
            })
            .collect(),
    ));
    for ((adapt, m_hat, _, _), r) in variants.iter().zip(&b5_runs) {
        let m = &r.metrics;
        let c = if *adapt {
            Claim {
                text: format!(
                    "from M̂_o(0) = {m_hat} M_o the adaptive leader settles |p_o − p_dl| within B1's bound {b1_bound:.4} m and M̂_o within 1% of M_o"
                ),
                holds: m.tail_max_abs_e_track_m < b1_bound && m.mass.tail_max_abs_error_kg < 0.01 * m_o,
                measured: format!(
                    "{:.4} m; M̂_o ends at {:.4} kg (true {m_o}), within 1% from {:?} s",
                    m.tail_max_abs_e_track_m, m.mass.final_kg, m.mass.within_1pct_from_s
                ),
            }
        } else {
            Claim {
                text: format!("without adaptation, M̂_o = {m_hat} M_o misses that bound (the compensation is needed)"),
                holds: m.tail_max_abs_e_track_m > b1_bound,
                measured: format!("{:.4} m", m.tail_max_abs_e_track_m),
            }
        };
        claims.extend(rows(&b5.name, "adaptive mass", vec![c]));
    }
    let refs: Vec<&gallery::TeamRun> = b5_runs.iter().collect();
    sections.push(section(
        "Beyond the thesis: more than one follower, and an unknown object mass",
        "Scenario B in one coordinate with N robots: (3.16)–(3.18) generalised, each follower with its own \
         estimator and load share, no messages (derivation in docs/n-followers.md). Then B1 lifted vertically \
         with every robot's object mass 30% off: the leader adapts its estimate by a projected gradient law \
         (docs/adaptive-mass.md). The followers cannot observe the mass error (their estimator absorbs it), so \
         only the motion is recovered, not the followers' load split.",
        vec![gallery::team_errors(&b4), gallery::mass_adaptation(&refs, b1_bound)],
    ));

    // The studies.
    let (a1_text, a1_origin) = read(MOBILE_FILES[0])?;
    let cells = studies::rate_study(&a1_text, &a1_origin, grids, tick)?;
    let thesis_cell = cells.iter().find(|c| c.k_f == 0.1 && c.rho_f_inf == 0.1);
    if let Some(c) = thesis_cell {
        let in_band = c.holds_hz.is_some_and(|h| h > 2000.0 && h <= 5000.0);
        claims.extend(rows(
            "study 1",
            "study 1",
            vec![Claim {
                text: "SPEC: with k_f = 0.1, ρ_∞ = 0.1 N the funnel breaks at ≤ 2 kHz and holds at 5 kHz".into(),
                holds: in_band,
                measured: format!(
                    "lowest rate that holds {:?} Hz, highest that breaks {:?} Hz",
                    c.holds_hz, c.breaks_hz
                ),
            }],
        ));
    }
    let worst = cells
        .iter()
        .filter(|c| c.breaks_hz.is_some())
        .filter_map(|c| c.holds_hz.map(|h| (h / c.estimate_hz).max(c.estimate_hz / h)))
        .fold(1.0, f64::max);
    claims.extend(rows(
        "study 1",
        "study 1",
        vec![Claim {
            text: "the estimate a/2 is within a factor 1.5 of the measured lowest rate in every bracketed cell".into(),
            holds: worst <= 1.5 && cells.iter().all(|c| c.holds_hz.is_some()),
            measured: format!("worst ratio {worst:.2}"),
        }],
    ));
    let (closed_text, _) = read("mobile/a5-closed-loop-backward-pos-1khz.toml")?;
    let (open_text, _) = read("mobile/a3-open-loop-backward.toml")?;
    let (attraction, _) = studies::attraction(&closed_text, &open_text, grids, tick)?;
    let frac = |law: &str, backward: bool| {
        attraction.iter().find(|a| a.law == law && a.backward == backward).map_or(0.0, |a| a.fraction())
    };
    claims.extend(rows(
        "study 2",
        "study 2",
        vec![Claim {
            text: "backward, the closed loop converges from more starts than the open loop".into(),
            holds: frac("closed loop", true) > frac("open loop", true),
            measured: format!(
                "closed {:.0}%, open {:.0}% of backward starts",
                100.0 * frac("closed loop", true),
                100.0 * frac("open loop", true)
            ),
        }],
    ));
    let (ppc_text, _) = read(MANIP_FILES[0])?;
    let est = studies::estimator_study(&ppc_text, grids, tick)?;
    let baseline = b1_base.metrics.tail_max_abs_e_est_m;
    // The sampled estimator is a first-order loop of gain a·T about e = 0: stable for a·T < 2. The cells
    // inside that limit (2.5% margin) must keep Theorem 3.1; the ones past it are reported.
    let fast_enough: Vec<&studies::EstimatorCell> = est.iter().filter(|c| c.a_t < 1.95).collect();
    let inside = fast_enough.iter().filter(|c| !c.diverged && c.funnel_violations == 0.0).count();
    let past: Vec<String> = est
        .iter()
        .filter(|c| c.a_t >= 1.95)
        .map(|c| {
            let broke = c.diverged || c.funnel_violations > 0.0;
            format!(
                "ρ_∞ = {}, k = {} (a·T = {:.2}): {}",
                c.rho_inf,
                c.gain,
                c.a_t,
                if broke { "broke" } else { "held" }
            )
        })
        .collect();
    claims.extend(rows(
        "study 3",
        "study 3",
        vec![
            Claim {
                text: "the PPC estimator keeps |e| < ρ at every sample (Theorem 3.1) in every cell inside the \
                       sampled-data limit a·T = 2κkT/ρ_∞ < 2"
                    .into(),
                holds: inside == fast_enough.len(),
                measured: format!(
                    "{inside} of {} cells; past the limit: {}",
                    fast_enough.len(),
                    if past.is_empty() { "none".to_string() } else { past.join("; ") }
                ),
            },
            Claim {
                text: "in every cell its error is below the linear baseline's".into(),
                holds: est.iter().all(|c| c.tail_e_est < baseline),
                measured: format!(
                    "worst PPC {:.4} m, baseline {baseline:.4} m",
                    est.iter().map(|c| c.tail_e_est).fold(0.0, f64::max)
                ),
            },
        ],
    ));
    sections.push(Section {
        title: "Studies".into(),
        prose: studies_prose(&cells, &attraction, &est, baseline),
        figures: vec![
            studies::rate_figure(&cells, &grids.rho_f_inf),
            studies::attraction_figure(&attraction),
            studies::estimator_figure(&est, &grids.gain, baseline),
        ],
        strip: false,
    });
    Ok(Report { sections, claims, grids_name: if grids.k_f.len() < 3 { "quick" } else { "full" }, runs: 0 })
}

fn studies_prose(
    cells: &[studies::RateCell],
    att: &[studies::Attraction],
    est: &[studies::EstimatorCell],
    baseline: f64,
) -> String {
    let mut s = String::from(
        "<h3>1. Control rate</h3><table><tr><th>k_f (m/s)</th><th>ρ_f,∞ (N)</th><th>breaks at (Hz)</th>\
         <th>holds from (Hz)</th><th>estimate a/2 (Hz)</th><th>runs</th></tr>",
    );
    let hz = |v: Option<f64>, none: &str| v.map_or(none.to_string(), |h| format!("{h:.0}"));
    for c in cells {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.0}</td><td>{}</td></tr>",
            c.k_f,
            c.rho_f_inf,
            hz(c.breaks_hz, &format!("held at {}", studies::RATE_LO)),
            hz(c.holds_hz, &format!("> {}", studies::RATE_HI)),
            c.estimate_hz,
            c.runs
        );
    }
    s.push_str(
        "</table><h3>2. Region of attraction</h3><table><tr><th>leader</th><th>direction</th><th>starts</th>\
         <th>|φ_l| &lt; π/2 throughout</th><th>reached the goal, |φ_l| &lt; π/2</th><th>and φ_l within 0.05 rad</th>\
         <th>follower funnel held</th><th>contact kept</th></tr>",
    );
    for a in att {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{} ({:.0}%)</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            a.law,
            if a.backward { "backward" } else { "forward" },
            a.starts,
            a.bounded,
            a.converged,
            100.0 * a.fraction(),
            a.settled,
            a.funnel_held,
            a.contact_kept
        );
    }
    s.push_str("</table><h3>3. B1 estimator</h3><table><tr><th>ρ_∞ (m)</th><th>k (m/s)</th><th>tail |e_est| (m)</th><th>violations</th></tr>");
    for c in est {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.5}</td><td>{}</td></tr>",
            c.rho_inf, c.gain, c.a_t, c.tail_e_est, c.funnel_violations
        );
    }
    let settled = est.iter().filter(|c| c.tail_e_est < 1.05 * c.rho_inf).count();
    let _ = write!(
        s,
        "</table><p>The linear baseline's tail error: {baseline:.5} m. The estimate settles within ρ_∞ in {settled} of \
         {} cells; Theorem 3.1 bounds κ(p_o − p_df) by ρ, and p_dl − p_df only by ρ + (3/(c_l+1))Δp̄ (3.27), so a \
         cell can keep |e| &lt; ρ and still end above ρ_∞.</p>",
        est.len()
    );
    s
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:14px}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left}\
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}figure{margin:1.5em 0}\
figure img{max-width:100%;border:1px solid #eee}figcaption{font-size:14px;color:#444}\
.strip{display:flex;flex-wrap:wrap;gap:8px}.strip figure{width:32%;margin:0}";

/// Renders every figure into `dir/figures/` and writes `dir/index.html` and `dir/claims.json`.
pub fn write(report: &Report, dir: &Path, wall_s: f64) -> Result<Vec<PathBuf>> {
    let fig_dir = dir.join("figures");
    let figs: Vec<&Figure> = report.figures().collect();
    let rendered: Vec<[PathBuf; 2]> = figs.par_iter().map(|f| figure::render(f, &fig_dir)).collect::<Result<_>>()?;
    let mut html = String::new();
    let passed = report.claims.iter().filter(|c| c.holds).count();
    let _ = write!(
        html,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>tacit report</title><style>{STYLE}</style></head><body>\
         <h1>tacit: the thesis's figures, regenerated</h1>\
         <p>Written by <code>tacit report</code> ({} grids) in {wall_s:.0} s. Every run is in-process and deterministic; \
         the figures are beside this page in <code>figures/</code> as PNG and SVG.</p>\
         <h2>Claims</h2><p>{passed} of {} claims hold.</p>\
         <table><tr><th>scenario</th><th>claim</th><th>figure</th><th>measured</th><th></th></tr>",
        report.grids_name,
        report.claims.len()
    );
    for c in &report.claims {
        let _ = write!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td></tr>",
            esc(&c.scenario),
            esc(&c.claim),
            esc(&c.figure),
            esc(&c.measured),
            if c.holds { "pass" } else { "fail" },
            if c.holds { "pass" } else { "FAIL" }
        );
    }
    html.push_str("</table>");
    let mut k = 0;
    for s in &report.sections {
        let _ = write!(html, "<h2>{}</h2><p>{}</p>", esc(&s.title), s.prose);
        if s.strip {
            html.push_str("<div class=\"strip\">");
        }
        for f in &s.figures {
            let [png, svg] = &rendered[k];
            k += 1;
            let bytes = std::fs::read(png).with_context(|| format!("cannot read {}", png.display()))?;
            let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
            let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let _ = write!(
                html,
                "<figure id=\"{}\"><img alt=\"{}\" src=\"data:image/png;base64,{b64}\"><figcaption>{} \
                 <a href=\"figures/{}\">PNG</a> · <a href=\"figures/{}\">SVG</a></figcaption></figure>",
                esc(&f.slug),
                esc(&f.title()),
                esc(&f.title()),
                name(png),
                name(svg)
            );
        }
        if s.strip {
            html.push_str("</div>");
        }
    }
    html.push_str("</body></html>\n");
    let index = dir.join("index.html");
    std::fs::write(&index, html).with_context(|| format!("cannot write {}", index.display()))?;
    let cj = dir.join("claims.json");
    std::fs::write(&cj, serde_json::to_string_pretty(&report.claims)?)?;
    Ok(vec![index, cj, fig_dir])
}
