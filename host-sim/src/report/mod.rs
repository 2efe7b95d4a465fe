//! `tacit report`: run the shipped scenarios and the studies, regenerate the thesis's figures, judge
//! every claim, and write one self-contained HTML page with the PNG and SVG figures beside it.

pub mod beyond;
mod beyond_sections;
pub mod discretisation;
pub mod gallery;
mod html;
pub mod mujoco;
pub mod mujoco_grid;
pub mod robot_study;
pub mod studies;
mod study_sections;
pub mod thesis;

pub use html::write;

use crate::output::claim::Claim;
use crate::output::figure::Figure;
use anyhow::{Context, Result};
use gallery::{ManipRun, MobileRun};
use std::path::PathBuf;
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
    /// Runs in motion, each written beside index.html as `animation-<slug>.html` and `.gif` and shown
    /// at the top of the page: (slug, caption, scene).
    pub animations: Vec<(String, String, crate::output::animation::Scene)>,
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

/// The runs [`build`] makes before the studies: the thesis scenarios, the beyond-thesis sections' runs.
pub const THESIS_RUNS: u64 = (thesis::MOBILE_FILES.len()
    + thesis::MOBILE_1KHZ.len()
    + thesis::TRACKING_FILES.len()
    + thesis::MANIP_FILES.len()
    + 2
    + beyond_sections::ARM_TEAM_RUNS) as u64
    + beyond::RUNS;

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
    gallery::run_mobile(&crate::dispatch::parse_as::<crate::Scenario>(&text, &origin)?)
}

fn manip(rel: &str) -> Result<ManipRun> {
    let (text, origin) = read(rel)?;
    gallery::run_manip(&crate::dispatch::parse_as::<crate::one_d::pair::ManipScenario>(&text, &origin)?)
}

/// Runs everything and builds the figures and the claims table; `tick` is called after each run.
pub fn build(grids: &Grids, tick: &(dyn Fn() + Sync)) -> Result<Report> {
    build_with(grids, None, tick)
}

/// [`build`], with the MuJoCo comparison of [`mujoco`] when `mujoco_runs` names the folder
/// `sims/mujoco/compare.py` wrote (its claims are a comparison, not rows of the claims table).
pub fn build_with(grids: &Grids, mujoco_runs: Option<&std::path::Path>, tick: &(dyn Fn() + Sync)) -> Result<Report> {
    let runs = thesis::run_all(tick)?;
    let mut claims = Vec::new();
    let mut sections = thesis::sections(&runs, &mut claims);
    sections.push(beyond_sections::tracking(&runs, &mut claims, tick)?);
    sections.push(beyond_sections::teams(&mut claims, tick)?);
    sections.push(beyond_sections::arm_team(&mut claims, tick)?);
    sections.push(study_sections::studies(&runs, grids, &mut claims, tick)?);
    sections.push(mujoco::section_for(mujoco_runs, tick)?);
    let a5 = (
        "a5".to_string(),
        format!(
            "{}: the closed-loop leader (blue) reverses the bar and the follower (red) to the origin; below, the \
             follower's force and torque errors inside their shrinking funnels.",
            runs.a5.sc.name
        ),
        gallery::animation(&runs.a5),
    );
    Ok(Report {
        sections,
        claims,
        grids_name: if grids.k_f.len() < 3 { "quick" } else { "full" },
        runs: 0,
        animations: vec![a5],
    })
}
