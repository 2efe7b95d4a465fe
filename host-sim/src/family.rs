//! What a scenario family is: the one trait each family (Scenario A in `mobile/`, B1 and the
//! N-robot team in `one_d/`, the two-arm and three-arm kinds in `arms/`) implements once, and
//! what its run gives back. The dispatcher over every family (`dispatch.rs`, above the families)
//! is built on it; the CLI's commands, the studies, the report and the Python package reach a
//! family through them.
//!
//! A new family is one new folder that implements [`Family`] (its loader, its run with its trace
//! columns, figures and claims, and optionally what `tacit sweep` and `tacit robustness` measure of
//! it) and one line in the dispatcher's list of families.

use crate::input::{ScenarioError, SimSection};
use crate::link::faults::Faults;
use crate::link::LinkKind;
use crate::output::claim::{Claim, Judged, Verdict};
use crate::output::run::RunOptions;
use std::path::PathBuf;

/// What every scenario file says of itself, whatever its family.
#[derive(Clone, Copy, Debug)]
pub struct Facts<'a> {
    pub name: &'a str,
    pub description: &'a str,
    pub sim: &'a SimSection,
    /// The control ticks of a whole run.
    pub steps: u64,
    /// Its `[faults]` table, for a family that takes one.
    pub faults: Option<&'a Faults>,
}

/// The [`Facts`] of a scenario whose struct has the usual `name`, `description`, `sim` and `faults`
/// fields and a `steps()` method.
macro_rules! facts_of {
    ($s:expr) => {
        $crate::family::Facts {
            name: &$s.name,
            description: &$s.description,
            sim: &$s.sim,
            steps: $s.steps(),
            faults: $s.faults.as_ref(),
        }
    };
}
pub(crate) use facts_of;

/// What one `tacit run` of a file gave back, whatever its family.
#[derive(Debug)]
pub struct Outcome {
    /// What the run measured, as `tacit run` prints it: its first line names the run, its ticks and
    /// how long it took.
    pub lines: Vec<String>,
    /// Every claim of the file judged on the run, in the family's order.
    pub claims: Vec<Judged>,
    /// Why the run failed (it stopped early, a claim did not hold or was not evaluated); empty if not.
    pub failures: Vec<String>,
    /// The files it wrote, in its output folder.
    pub files: Vec<PathBuf>,
    pub wall_s: f64,
}

/// What `tacit sweep` measures of one point: numbers named by the family's
/// [`Family::SWEEP_METRICS`], and whether every claim held.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    pub metrics: Vec<f64>,
    pub claims_hold: bool,
}

/// Two-valued claims (Scenario A's and B1's: a run of theirs always reaches its end) as verdicts.
pub fn judged(claims: &[Claim]) -> Vec<Judged> {
    claims
        .iter()
        .map(|c| Judged::new(&c.text, if c.holds { Verdict::Holds } else { Verdict::Fails }, &c.measured))
        .collect()
}

/// One scenario family: what its files hold, how it runs, what it claims.
pub trait Family: Sized + Clone + std::fmt::Debug {
    /// The family's one name: the `kind` its files declare, its trace's kind in
    /// `trace.columns.json`, and the `kind` the Python package reports.
    const KIND: &'static str;
    /// Whether its files carry `kind = KIND` (Scenario A's, the first family, carry no `kind`).
    const DECLARED: bool = true;
    /// How the family is named to a user ("`manipulator-planar` (B2)").
    const TITLE: &'static str;
    /// Its scenarios' short name ("Scenario A", "B2").
    const SHORT: &'static str;
    /// Whether `tacit run --animate` draws it.
    const ANIMATED: bool;
    /// The metric columns `tacit sweep` writes for it, in [`Family::measure`]'s order; none: a
    /// sweep refuses it.
    const SWEEP_METRICS: &'static [&'static str] = &[];

    /// Parses and validates a file's text (`origin` names it in errors).
    fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError>;

    /// What the file says of itself.
    fn facts(&self) -> Facts<'_>;

    /// Runs it to the end with `opts`, writing what they ask for.
    fn run(&self, opts: &RunOptions) -> anyhow::Result<Outcome>;

    /// Runs it in process, reduced to [`Family::SWEEP_METRICS`].
    fn measure(&self) -> anyhow::Result<Measured> {
        Err(crate::exit::BadInput(format!("`tacit sweep` does not run {} files", Self::TITLE)).into())
    }

    /// The claims `tacit robustness` follows for it, in order; none: robustness refuses it.
    fn robust_claims(&self) -> Vec<&'static str> {
        Vec::new()
    }

    /// The sensor channels `tacit robustness` disturbs on each robot, leader's then follower's, as
    /// (channel, unit scale) pairs of its `[faults]` noise table.
    fn robust_channels(&self) -> RobustChannels {
        (&[], &[])
    }

    /// One robustness point: a copy with `faults`, run on `link`, its [`Family::robust_claims`] judged.
    fn robust_point(&self, _faults: Faults, _link: LinkKind) -> anyhow::Result<Vec<bool>> {
        Err(crate::exit::BadInput(format!("`tacit robustness` does not sweep {} files", Self::TITLE)).into())
    }
}

/// The sensor channels a robustness study disturbs, leader's and follower's.
pub type RobustChannels = (&'static [(&'static str, f64)], &'static [(&'static str, f64)]);

/// A last-quarter metric for a sweep, or NaN when the run has no sample there (it stopped before).
pub fn tail(samples: u64, v: f64) -> f64 {
    if samples > 0 {
        v
    } else {
        f64::NAN
    }
}

/// `count` of `of` ticks as a fraction (0 of none).
pub fn fraction(count: u64, of: u64) -> f64 {
    if of == 0 {
        0.0
    } else {
        count as f64 / of as f64
    }
}

/// A yes/no metric as 1 or 0.
pub fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}
