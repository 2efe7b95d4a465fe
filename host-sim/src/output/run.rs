//! What every kind of run shares: its options, the output folder it writes into (all or nothing),
//! its figures' failure kept as a warning, its summary.json, and its progress bar.

use crate::input;
use crate::link::{qemu, LinkKind};
use crate::output::claim::Judged;
use crate::output::outdir;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Options of one `tacit run`.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub link: LinkKind,
    /// Output directory; nothing is written when `None`.
    pub out: Option<PathBuf>,
    /// Write every n-th tick to `trace.csv` (1 = every tick).
    pub trace_every: u64,
    /// `trace.csv`, `trace.parquet` or both (see [`crate::output::parquet`]).
    pub trace_format: crate::output::trace::TraceFormat,
    /// Also write the trace as `trace.mcap` (see [`crate::output::mcap`]).
    pub mcap: bool,
    pub plots: bool,
    /// Also write `animation.html` and `animation.gif` (see [`crate::output::animation`]).
    pub animate: bool,
    /// Show a progress bar once the run has taken more than a second.
    pub progress: bool,
    /// For `LinkKind::Qemu`.
    pub qemu: qemu::QemuOptions,
    /// What the run is to record of its scenario (see [`Provenance`]); `None` records nothing.
    pub provenance: Option<Provenance>,
}

/// The most trace rows per simulated second a run writes unless asked for more (`tacit run`, and
/// `tacit.run` in Python).
pub const DEFAULT_TRACE_RATE_HZ: f64 = 1000.0;

/// Without `--trace-every`: every ⌈rate / 1000⌉-th tick, at most 1,000 rows per simulated second
/// (A2–A7, 40 s at 20 kHz, would otherwise write 320 MB each).
pub fn default_trace_every(rate_hz: f64) -> u64 {
    let every = (rate_hz / DEFAULT_TRACE_RATE_HZ).ceil();
    if every.is_finite() && every >= 1.0 {
        every as u64
    } else {
        1
    }
}

/// What an output folder records so that its run can be reproduced: summary.json's `overrides`
/// (each as `--set` takes it back), and with any override, the effective scenario as `scenario.toml`.
#[derive(Clone, Debug, Default)]
pub struct Provenance {
    /// The scenario's TOML text as it ran (the overrides applied).
    pub text: String,
    pub overrides: Vec<crate::overrides::Override>,
}

/// The effective scenario's file in an output folder with overrides.
pub const EFFECTIVE_SCENARIO: &str = "scenario.toml";

impl Provenance {
    /// Into the run's folder `dir` (before it is committed): `scenario.toml` when there are
    /// overrides, and summary.json's `overrides` (and `scenario_file`).
    fn record(&self, dir: &Path, files: &mut Vec<PathBuf>) -> Result<()> {
        let summary = dir.join("summary.json");
        let text = std::fs::read_to_string(&summary).with_context(|| format!("cannot read {}", summary.display()))?;
        let mut json: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{} is not JSON", summary.display()))?;
        let m = json.as_object_mut().with_context(|| format!("{} is not a JSON object", summary.display()))?;
        let list: Vec<String> = self.overrides.iter().map(|o| o.to_string()).collect();
        m.insert("overrides".into(), serde_json::json!(list));
        if !self.overrides.is_empty() {
            let p = dir.join(EFFECTIVE_SCENARIO);
            std::fs::write(&p, &self.text).with_context(|| format!("cannot write {}", p.display()))?;
            files.push(p);
            m.insert("scenario_file".into(), serde_json::json!(EFFECTIVE_SCENARIO));
        }
        std::fs::write(&summary, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("cannot write {}", summary.display()))?;
        Ok(())
    }
}

impl RunOptions {
    /// A run in memory on `link`: no output folder, so no trace, figures or logs; what a study
    /// that only wants the metrics asks for.
    pub fn in_memory(link: LinkKind) -> Self {
        RunOptions {
            link,
            out: None,
            trace_every: 1,
            trace_format: Default::default(),
            mcap: false,
            plots: false,
            animate: false,
            progress: false,
            qemu: Default::default(),
            provenance: None,
        }
    }
}

/// Runs `body` with the folder it writes into: none without `opts.out`; else the partial folder of
/// the claimed output folder (see [`outdir`]), whose files `body` lists in its second argument. On
/// success they move into the output folder (the paths returned); on an error they are removed and
/// the folder says `FAILED`.
pub fn in_out_dir<T>(
    opts: &RunOptions,
    body: impl FnOnce(Option<&Path>, &mut Vec<PathBuf>) -> Result<T>,
) -> Result<(T, Vec<PathBuf>)> {
    let mut files = Vec::new();
    let Some(dir) = &opts.out else {
        return Ok((body(None, &mut files)?, files));
    };
    let out = outdir::OutDir::claim(dir)?;
    // The scenario and the link's setup (images, emulator) were checked by the caller: the run starts.
    if let Err(e) = out.begin() {
        out.fail(&e);
        return Err(e);
    }
    let ran = body(Some(out.path()), &mut files).and_then(|t| match &opts.provenance {
        Some(p) => p.record(out.path(), &mut files).map(|()| t),
        None => Ok(t),
    });
    match ran {
        Ok(t) => Ok((t, out.commit(&files)?)),
        Err(e) => {
            out.fail(&e);
            Err(e)
        }
    }
}

/// The figures' files into `files`, or, when they cannot be drawn (values beyond what a figure can
/// show), a warning on stderr and the reason, for summary.json. The figures drawn before the failing
/// one are kept.
pub fn figures(files: &mut Vec<PathBuf>, dir: &Path, drawn: Result<Vec<PathBuf>>) -> Option<String> {
    match drawn {
        Ok(f) => {
            files.extend(f);
            None
        }
        Err(e) => {
            let why = format!("{e:#}");
            eprintln!("warning: figures not drawn: {why}");
            if let Ok(rd) = std::fs::read_dir(dir) {
                files.extend(rd.flatten().map(|e| e.path()).filter(|p| p.extension().is_some_and(|x| x == "png")));
            }
            Some(why)
        }
    }
}

/// Why a run that stops at divergence failed: it diverged (nothing after is evaluated), and if it
/// never reached its last quarter, the last-quarter errors are not evaluated.
pub fn stop_failures(diverged_at_s: Option<f64>, tail_samples: u64, steps: u64, rate_hz: f64) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(t) = diverged_at_s {
        out.push(format!(
            "the run diverged at t = {t:.3} s and stopped there; no claim over the rest of the run is evaluated"
        ));
    }
    if tail_samples == 0 {
        let from = (steps - steps / 4) as f64 / rate_hz;
        out.push(format!(
            "the last quarter of the run (from t = {from:.3} s) was never reached: its errors are not evaluated"
        ));
    }
    out
}

/// What every Scenario B `summary.json` starts with.
pub struct RunFacts<'a> {
    name: &'a str,
    description: &'a str,
    link: LinkKind,
    sim: &'a input::SimSection,
    wall_s: f64,
    steps: u64,
    plots: bool,
}

impl<'a> RunFacts<'a> {
    /// The facts of a run of the scenario named `name` with `opts`, which took `steps` ticks.
    pub fn of(
        name: &'a str,
        description: &'a str,
        sim: &'a input::SimSection,
        opts: &RunOptions,
        wall_s: f64,
        steps: u64,
    ) -> Self {
        RunFacts { name, description, link: opts.link, sim, wall_s, steps, plots: opts.plots }
    }
}

/// Ends a Scenario B run that writes into `dir`: its figures (drawn by `draw`, when plots are asked
/// for) and its summary.json, with the judged `claims` and the kind's `metrics`.
pub fn finish_b(
    dir: Option<&Path>,
    files: &mut Vec<PathBuf>,
    run: &RunFacts<'_>,
    failures: &[String],
    claims: serde_json::Value,
    metrics: &impl serde::Serialize,
    draw: impl FnOnce(&Path) -> Result<Vec<PathBuf>>,
) -> Result<()> {
    if let Some(dir) = dir {
        let not_drawn = if run.plots { figures(files, dir, draw(dir)) } else { None };
        let extra = serde_json::json!({ "claims": claims, "metrics": metrics, "figures_not_drawn": not_drawn });
        files.push(write_summary(dir, run, failures, extra)?);
    }
    Ok(())
}

/// Ends a team or B2/B3 run: its failures (a stop, given as (diverged at, last-quarter samples, planned
/// steps), then every claim that did not hold), its figures and summary.json; returns the failures.
pub fn finish_judged(
    dir: Option<&Path>,
    files: &mut Vec<PathBuf>,
    run: &RunFacts<'_>,
    stop: (Option<f64>, u64, u64),
    claims: &[crate::output::claim::Judged],
    metrics: &impl serde::Serialize,
    draw: impl FnOnce(&Path) -> Result<Vec<PathBuf>>,
) -> Result<Vec<String>> {
    let mut failures = stop_failures(stop.0, stop.1, stop.2, run.sim.control_rate_hz);
    failures.extend(crate::output::claim::verdict_failures(claims));
    let claims_json = serde_json::to_value(crate::output::claim::verdicts_json(claims))?;
    finish_b(dir, files, run, &failures, claims_json, metrics, draw)?;
    Ok(failures)
}

/// Writes null for every `tail_*` value of an object whose `tail_samples` is 0, and of the objects
/// inside it: a run that never reached its last quarter measured nothing there (0 would read as a
/// perfect result).
fn null_unreached_tails(v: &mut serde_json::Value, unreached: bool) {
    use serde_json::Value;
    match v {
        Value::Object(m) => {
            let unreached = unreached || m.get("tail_samples").and_then(Value::as_u64) == Some(0);
            for (k, x) in m.iter_mut() {
                if unreached && k.starts_with("tail_") && k != "tail_samples" {
                    *x = Value::Null;
                } else {
                    null_unreached_tails(x, unreached);
                }
            }
        }
        Value::Array(a) => a.iter_mut().for_each(|x| null_unreached_tails(x, unreached)),
        _ => {}
    }
}

/// Writes `dir/summary.json`: the run's facts, its `status` (`"ok"`, or `"failed"` with the
/// `failures`), then the fields of `extra` (an object; last-quarter numbers a run never reached are
/// null, see [`null_unreached_tails`]).
pub fn write_summary(
    dir: &Path,
    run: &RunFacts<'_>,
    failures: &[String],
    mut extra: serde_json::Value,
) -> Result<PathBuf> {
    let mut summary = serde_json::json!({
        "scenario": run.name,
        "description": run.description,
        "link": run.link.name(),
        "control_rate_hz": run.sim.control_rate_hz,
        "steps": run.steps,
        "wall_s": run.wall_s,
        "steps_per_s": run.steps as f64 / run.wall_s.max(1e-9),
        "status": if failures.is_empty() { "ok" } else { "failed" },
        "failures": failures,
    });
    null_unreached_tails(&mut extra, false);
    if let (Some(m), serde_json::Value::Object(e)) = (summary.as_object_mut(), extra) {
        m.extend(e.into_iter().filter(|(k, v)| !(k == "figures_not_drawn" && v.is_null())));
    }
    let p = dir.join("summary.json");
    std::fs::write(&p, serde_json::to_string_pretty(&summary)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(p)
}

/// A progress bar over `steps` ticks, drawn on stderr when `show` (hidden otherwise).
pub fn progress_bar(steps: u64, name: &str, show: bool) -> indicatif::ProgressBar {
    let target = if show { indicatif::ProgressDrawTarget::stderr() } else { indicatif::ProgressDrawTarget::hidden() };
    let bar = indicatif::ProgressBar::with_draw_target(Some(steps), target);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg} [{bar:40}] {human_pos}/{human_len} ticks, {elapsed} elapsed, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(name.to_string());
    bar
}

/// What a run of a Scenario B kind gives back: its metrics `M`, each claim of its kind judged on it
/// (`C`: a [`Judged`] verdict, or B1's two-valued claim), the wall time, the files written and why
/// the run failed (it diverged, it never reached the last quarter, a claim did not hold); empty if
/// it did not.
#[derive(Debug)]
pub struct Ran<M, C = Judged> {
    pub metrics: M,
    pub claims: Vec<C>,
    pub wall_s: f64,
    pub files: Vec<PathBuf>,
    pub failures: Vec<String>,
}
