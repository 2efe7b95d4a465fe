//! `tacit run` of every kind: one run, its trace, figures, summary and verdicts in its output folder.

use crate::link::qemu;
use crate::manip_1d::{pair, team};
use crate::mobile::claims;
use crate::output::{animation, columns, mcap_log, metrics, outdir, plot};

use crate::mobile::sim::Simulation;
use crate::{arms, input, LinkKind, Scenario};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Options of one `tacit run`.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub link: LinkKind,
    /// Output directory; nothing is written when `None`.
    pub out: Option<PathBuf>,
    /// Write every n-th tick to `trace.csv` (1 = every tick).
    pub trace_every: u64,
    /// Also write the trace as `trace.mcap` (see [`mcap_log`]).
    pub mcap: bool,
    pub plots: bool,
    /// Also write `animation.html` and `animation.gif` (see [`crate::output::animation`]).
    pub animate: bool,
    /// Show a progress bar once the run has taken more than a second.
    pub progress: bool,
    /// For `LinkKind::Qemu`.
    pub qemu: qemu::QemuOptions,
}

impl RunOptions {
    /// A run in memory on `link`: no output folder, so no trace, figures or logs; what a study
    /// that only wants the metrics asks for.
    pub fn in_memory(link: LinkKind) -> Self {
        RunOptions {
            link,
            out: None,
            trace_every: 1,
            mcap: false,
            plots: false,
            animate: false,
            progress: false,
            qemu: Default::default(),
        }
    }
}

/// What one run produced.
#[derive(Debug)]
pub struct RunOutput {
    pub summary: metrics::Summary,
    pub files: Vec<PathBuf>,
}

/// Creates `dir/trace.csv` (and `dir`), noting it in `files`.
fn trace_file(dir: &Path, files: &mut Vec<PathBuf>) -> Result<std::io::BufWriter<Stopping>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let p = dir.join("trace.csv");
    let file = std::fs::File::create(&p).with_context(|| format!("cannot create {}", p.display()))?;
    files.push(p);
    Ok(std::io::BufWriter::with_capacity(1 << 20, Stopping { file, failed: false }))
}

/// A file that, after its first failed write, refuses every later one at once, without a system
/// call: the buffers above it would otherwise try their contents again at every flush and on drop.
struct Stopping {
    file: std::fs::File,
    failed: bool,
}

impl std::io::Write for Stopping {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.failed {
            return Err(std::io::Error::other("an earlier write to this file failed"));
        }
        self.file.write(buf).inspect_err(|_| self.failed = true)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.failed {
            return Err(std::io::Error::other("an earlier write to this file failed"));
        }
        self.file.flush().inspect_err(|_| self.failed = true)
    }
}

/// A run's `trace.csv` (and, with `--mcap`, `trace.mcap`) before its writing starts: the files
/// made, nothing written yet ([`Setup::start`] starts it).
struct Setup<T, M> {
    writer: Option<T>,
    log: Option<M>,
    every: u64,
    steps: u64,
}

/// How one kind of run writes a record into its trace and its MCAP log, and finishes both.
struct Ops<Rec, T, M> {
    write: fn(&mut T, &Rec) -> csv::Result<()>,
    log: fn(&mut M, &Rec) -> Result<()>,
    flush: fn(T) -> std::io::Result<()>,
    close: fn(M) -> Result<()>,
}

/// Records handed to the writing thread at a time, and batches in flight at most (so a slow disk
/// holds the run back instead of filling memory).
const BATCH: usize = 256;
const IN_FLIGHT: usize = 8;

/// A run's `trace.csv` (and, with `--mcap`, `trace.mcap`) as it is written: every `every`-th tick
/// and the last one, formatted and written on a thread of its own, so the run does not wait for
/// the CSV formatting. The first write error (a full disk) ends the run: the thread stops, and the
/// next [`Sampled::offer`] (or [`Sampled::finish`]) returns its error, saying which tick's write
/// failed and where the run stopped.
struct Sampled<Rec: Send + 'static> {
    every: u64,
    steps: u64,
    batch: Batch<Rec>,
    worker: Option<Worker<Rec>>,
}

/// The writing thread: where batches go, and its result once the channel is closed.
type Worker<Rec> = (std::sync::mpsc::SyncSender<Batch<Rec>>, std::thread::JoinHandle<Result<()>>);

/// Kept records with their tick and time, as handed to the writing thread.
type Batch<Rec> = Vec<(u64, f64, Rec)>;

impl<T, M> Setup<T, M> {
    /// Every `every`-th of `steps` ticks into `dir/trace.csv`, through the writer `make` puts around
    /// the file (noted in `files`), with `dir/trace.columns.json` for a `kind` trace with `header`
    /// beside it; nothing without `dir`.
    fn create(
        dir: Option<&Path>,
        files: &mut Vec<PathBuf>,
        every: u64,
        steps: u64,
        (kind, header): (columns::TraceKind, &[String]),
        make: impl FnOnce(std::io::BufWriter<Stopping>) -> Result<T>,
    ) -> Result<Self> {
        let writer = match dir {
            Some(dir) => {
                files.push(columns::write_sidecar(dir, kind, header)?);
                Some(make(trace_file(dir, files)?)?)
            }
            None => None,
        };
        Ok(Setup { writer, log: None, every: every.max(1), steps })
    }

    /// With `on` (and an output folder), also writes the kept ticks into the MCAP log `open` creates.
    fn with_mcap(
        mut self,
        on: bool,
        dir: Option<&Path>,
        files: &mut Vec<PathBuf>,
        open: impl FnOnce(&Path, &mut Vec<PathBuf>) -> Result<M>,
    ) -> Result<Self> {
        if let (true, Some(dir)) = (on, dir) {
            self.log = Some(open(dir, files)?);
        }
        Ok(self)
    }

    /// Starts the writing thread (none without an output folder), which writes and finishes with `ops`.
    fn start<Rec: Send + 'static>(self, ops: Ops<Rec, T, M>) -> Result<Sampled<Rec>>
    where
        T: Send + 'static,
        M: Send + 'static,
    {
        let (every, steps) = (self.every, self.steps);
        let Some(mut writer) = self.writer else {
            return Ok(Sampled { every, steps, batch: Vec::new(), worker: None });
        };
        let mut log = self.log;
        let (tx, rx) = std::sync::mpsc::sync_channel::<Batch<Rec>>(IN_FLIGHT);
        let failed = move |e: &dyn std::fmt::Display, file: &str, tick: u64, t: f64| {
            anyhow::anyhow!("writing {file}: {e}; the write of tick {tick} of {steps} (t = {t} s) failed")
        };
        let thread = std::thread::Builder::new()
            .name("trace".into())
            .spawn(move || -> Result<()> {
                for batch in rx {
                    for (tick, t, r) in &batch {
                        (ops.write)(&mut writer, r).map_err(|e| failed(&e, "trace.csv", *tick, *t))?;
                        if let Some(m) = log.as_mut() {
                            (ops.log)(m, r).map_err(|e| failed(&format!("{e:#}"), mcap_log::FILE, *tick, *t))?;
                        }
                    }
                }
                (ops.flush)(writer).context("writing trace.csv")?;
                if let Some(m) = log {
                    (ops.close)(m).context("writing trace.mcap")?;
                }
                Ok(())
            })
            .context("cannot start the thread that writes trace.csv")?;
        Ok(Sampled { every, steps, batch: Vec::with_capacity(BATCH), worker: Some((tx, thread)) })
    }
}

impl<Rec: Send + 'static> Sampled<Rec> {
    /// Keeps `r`, the record of `tick` (at time `t`), when it is one to write. An error if the
    /// writing thread has stopped on a write error (nothing more is written then).
    fn offer(&mut self, tick: u64, t: f64, r: &Rec) -> Result<()>
    where
        Rec: Clone,
    {
        if self.worker.is_none() || !(tick % self.every == 0 || tick + 1 == self.steps) {
            return Ok(());
        }
        self.batch.push((tick, t, r.clone()));
        if self.batch.len() < BATCH {
            return Ok(());
        }
        let batch = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH));
        let sent = self.worker.as_ref().is_some_and(|(tx, _)| tx.send(batch).is_ok());
        if sent {
            return Ok(());
        }
        // The thread ended early: only a write error ends it.
        let e = self.join().err().unwrap_or_else(|| anyhow::anyhow!("the thread writing trace.csv ended early"));
        Err(e.context(format!("the run stopped at tick {tick} of {}", self.steps)))
    }

    /// Writes what is left and finishes the files.
    fn finish(mut self) -> Result<()> {
        if let Some((tx, _)) = self.worker.as_ref() {
            let batch = std::mem::take(&mut self.batch);
            // A send fails only when the thread has stopped on an error, which `join` returns.
            let _ = tx.send(batch);
        }
        self.join()
    }

    /// Closes the channel and waits for the thread: its result.
    fn join(&mut self) -> Result<()> {
        match self.worker.take() {
            Some((tx, thread)) => {
                drop(tx);
                thread.join().map_err(|_| anyhow::anyhow!("the thread writing trace.csv panicked"))?
            }
            None => Ok(()),
        }
    }
}

impl<Rec: Send + 'static> Drop for Sampled<Rec> {
    /// A run that ends on another error still waits for its files to be closed before the output
    /// folder is cleaned up.
    fn drop(&mut self) {
        let _ = self.join();
    }
}

/// Runs `body` with the folder it writes into: none without `opts.out`; else the partial folder of
/// the claimed output folder (see [`outdir`]), whose files `body` lists in its second argument. On
/// success they move into the output folder (the paths returned); on an error they are removed and
/// the folder says `FAILED`.
fn in_out_dir<T>(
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
    match body(Some(out.path()), &mut files) {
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
fn figures(files: &mut Vec<PathBuf>, dir: &Path, drawn: Result<Vec<PathBuf>>) -> Option<String> {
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

/// Runs a scenario to the end, writing what `opts` asks for.
pub fn run_scenario(sc: &Scenario, opts: &RunOptions) -> Result<RunOutput> {
    let (summary, files) = in_out_dir(opts, |dir, files| run_mobile(sc, opts, dir, files))?;
    Ok(RunOutput { summary, files })
}

fn run_mobile(
    sc: &Scenario,
    opts: &RunOptions,
    dir: Option<&Path>,
    files: &mut Vec<PathBuf>,
) -> Result<metrics::Summary> {
    let mut sim = Simulation::open(sc, opts.link, &opts.qemu)?;
    let steps = sim.steps();
    let mut metrics = metrics::Metrics::new(sc);
    let header = metrics::TRACE_COLUMNS.map(String::from);
    let kind = (columns::TraceKind::Mobile, &header[..]);
    let mut trace = Setup::create(dir, files, opts.trace_every, steps, kind, |f| Ok(metrics::TraceWriter::new(f)?))?
        .with_mcap(opts.mcap, dir, files, |d, f| mcap_log::MobileMcap::create(d, f, sc))?
        .start(Ops {
            write: |w, r| w.write(r),
            log: |m, r| m.write(r),
            flush: |w| w.finish(),
            close: |m| m.finish(),
        })?;
    let mut plot = plot::PlotData::new(steps, 4000, sc.follower.force_desired_n as f64)
        .with_reference(metrics::TrackingReference::of(sc));
    let mut frames = (opts.animate && dir.is_some()).then(|| animation::Recorder::new(steps));
    let bar = progress_bar(steps, &sc.name, false);
    let start = Instant::now();
    let mut shown = false;
    while let Some(r) = sim.step()? {
        metrics.add(r);
        trace.offer(r.tick, r.t, r)?;
        if let Some(a) = frames.as_mut() {
            a.offer(r.tick, || animation::mobile_frame(r, sc.follower.force_desired_n as f64));
        }
        if opts.plots && dir.is_some() {
            plot.add(r, r.tick + 1 == steps);
        }
        if r.tick % 8192 == 0 {
            if opts.progress && !shown && start.elapsed().as_secs_f64() > 1.0 {
                bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                shown = true;
            }
            bar.set_position(r.tick);
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    if let Some(last) = sim.last_record() {
        metrics.finish(last);
    }
    bar.finish_and_clear();
    trace.finish()?;
    let claims = claims::all(sc, &metrics);
    let mut summary = metrics::Summary::new(sc, opts.link.name(), wall_s, metrics);
    summary.fault_counts = sim.fault_counts();
    summary.failures = crate::output::claim::failures(&claims);
    summary.status = if summary.failures.is_empty() { "ok" } else { "failed" };
    summary.claims = claims;
    if let Some(dir) = dir {
        if opts.plots {
            summary.figures_not_drawn = figures(files, dir, plot::write_plots(dir, &sc.name, &plot.points));
        }
        if let Some(a) = frames {
            let dt = a.frame_dt_s(sc.sim.control_rate_hz);
            files.extend(animation::write(&animation::mobile_scene(sc, a.frames, dt), dir)?);
        }
        let p = dir.join("summary.json");
        std::fs::write(&p, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("cannot write {}", p.display()))?;
        files.push(p);
    }
    Ok(summary)
}

/// What one manipulator run produced.
#[derive(Debug)]
pub struct ManipRunOutput {
    pub metrics: pair::ManipMetrics,
    /// Every claim of the one-coordinate kind ([`crate::manip_1d::claims::manip`]), judged on this run.
    pub claims: Vec<crate::output::claim::Claim>,
    pub wall_s: f64,
    pub files: Vec<PathBuf>,
    /// Why the run failed (it diverged, it never reached the last quarter); empty if it did not.
    pub failures: Vec<String>,
}

/// Decimated plot samples of a one-coordinate manipulator run (in memory, nothing written).
pub fn manip_points(sc: &pair::ManipScenario, link: LinkKind) -> Result<Vec<plot::ManipPoint>> {
    let every = (sc.steps() / 4000).max(1);
    let mut points = Vec::new();
    pair::run(sc, link, |r| {
        if r.tick % every == 0 {
            points.push(plot::ManipPoint::from(r));
        }
    })?;
    Ok(points)
}

/// Why a run that stops at divergence failed: it diverged (nothing after is evaluated), and if it
/// never reached its last quarter, the last-quarter errors are not evaluated.
fn stop_failures(diverged_at_s: Option<f64>, tail_samples: u64, steps: u64, rate_hz: f64) -> Vec<String> {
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

/// Runs a one-coordinate manipulator scenario, writing `trace.csv`, `summary.json` and plots.
pub fn run_manip_scenario(sc: &pair::ManipScenario, opts: &RunOptions) -> Result<ManipRunOutput> {
    let ((metrics, claims, wall_s, failures), files) = in_out_dir(opts, |dir, files| {
        let steps = sc.steps();
        let header = pair::TRACE_COLUMNS.map(String::from);
        let kind = (columns::TraceKind::Manip1d, &header[..]);
        let mut trace = Setup::create(dir, files, opts.trace_every, steps, kind, |f| Ok(pair::ManipTrace::new(f)?))?
            .with_mcap(opts.mcap, dir, files, |d, f| mcap_log::McapLog::create(d, f, kind.0, kind.1))?
            .start(Ops {
                write: |w, r| w.write(r),
                log: |m, r: &pair::ManipRecord| m.row_with(mcap_log::nanos(r.t), |out| pair::trace_cells(r, out)),
                flush: |w| w.finish(),
                close: |m| m.finish(),
            })?;
        let plot_every = (steps / 4000).max(1);
        let mut points = Vec::new();
        let start = Instant::now();
        let metrics = pair::run_checked(sc, opts.link, &opts.qemu, |r| {
            trace.offer(r.tick, r.t, r)?;
            if r.tick % plot_every == 0 {
                points.push(plot::ManipPoint::from(r));
            }
            Ok(())
        })?;
        let wall_s = start.elapsed().as_secs_f64();
        trace.finish()?;
        let claims = crate::manip_1d::claims::manip(sc, &metrics);
        let mut failures = stop_failures(metrics.diverged_at_s, metrics.tail_samples, steps, sc.sim.control_rate_hz);
        failures.extend(crate::output::claim::failures(&claims));
        let run = RunFacts::of(&sc.name, &sc.description, &sc.sim, opts, wall_s, metrics.steps);
        finish_b(dir, files, &run, &failures, serde_json::to_value(&claims)?, &metrics, |dir| {
            plot::write_manip_plots(dir, &sc.name, &points)
        })?;
        Ok((metrics, claims, wall_s, failures))
    })?;
    Ok(ManipRunOutput { metrics, claims, wall_s, files, failures })
}

/// What one N-robot manipulator run produced.
#[derive(Debug)]
pub struct TeamRunOutput {
    pub metrics: team::TeamMetrics,
    /// Every claim of the team kind ([`team::judge`]), judged on this run.
    pub claims: Vec<crate::output::claim::Judged>,
    pub wall_s: f64,
    pub files: Vec<PathBuf>,
    /// Why the run failed (it diverged, it never reached the last quarter); empty if it did not.
    pub failures: Vec<String>,
}

/// Runs an N-robot one-coordinate scenario, writing `trace.csv`, `summary.json` and plots (the
/// plots show the first follower).
pub fn run_team_scenario(sc: &team::TeamScenario, opts: &RunOptions) -> Result<TeamRunOutput> {
    let ((metrics, claims, wall_s, failures), files) = in_out_dir(opts, |dir, files| {
        let steps = sc.steps();
        let header = team::trace_columns(sc.followers.len());
        let kind = (columns::TraceKind::Team, &header[..]);
        let mut trace = Setup::create(dir, files, opts.trace_every, steps, kind, |f| Ok(team::TeamTrace::new(f, sc)?))?
            .with_mcap(opts.mcap, dir, files, |d, f| mcap_log::McapLog::create(d, f, kind.0, kind.1))?
            .start(Ops {
                write: |w, r| w.write(r),
                log: |m, r: &team::TeamRecord| m.row_with(mcap_log::nanos(r.t), |out| team::trace_cells(r, out)),
                flush: |w| w.finish(),
                close: |m| m.finish(),
            })?;
        let plot_every = (steps / 4000).max(1);
        let mut points = Vec::new();
        let start = Instant::now();
        let metrics = team::run_checked(sc, opts.link, &opts.qemu, |r| {
            trace.offer(r.tick, r.t, r)?;
            if r.tick % plot_every == 0 {
                points.push(plot::ManipPoint {
                    t: r.t,
                    e_est: r.p_dl() - r.p_df(0),
                    e_track: r.p_o - r.p_dl(),
                    rho: r.rho.unwrap_or(f64::NAN),
                    f_l: r.forces[0],
                    f_f: r.forces[1],
                });
            }
            Ok(())
        })?;
        let wall_s = start.elapsed().as_secs_f64();
        trace.finish()?;
        let claims = team::judge(sc, &metrics);
        let run = RunFacts::of(&sc.name, &sc.description, &sc.sim, opts, wall_s, metrics.steps);
        let stop = (metrics.diverged_at_s, metrics.tail_samples, steps);
        let failures = finish_judged(dir, files, &run, stop, &claims, &metrics, |dir| {
            plot::write_manip_plots(dir, &sc.name, &points)
        })?;
        Ok((metrics, claims, wall_s, failures))
    })?;
    Ok(TeamRunOutput { metrics, claims, wall_s, files, failures })
}

/// What every Scenario B `summary.json` starts with.
struct RunFacts<'a> {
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
    fn of(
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
fn finish_b(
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
fn finish_judged(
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
fn write_summary(dir: &Path, run: &RunFacts<'_>, failures: &[String], mut extra: serde_json::Value) -> Result<PathBuf> {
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

/// What one B2/B3 run produced.
#[derive(Debug)]
pub struct ArmRunOutput {
    pub metrics: arms::ArmMetrics,
    /// Each claim of the scenario's `[claims]` table, judged on this run.
    pub claims: Vec<crate::output::claim::Judged>,
    pub wall_s: f64,
    pub files: Vec<PathBuf>,
    /// Why the run failed (a claim failed or was not evaluated, the run stopped early); empty if not.
    pub failures: Vec<String>,
}

/// Runs a B2/B3 scenario, writing `trace.csv`, `summary.json` and plots, with a progress bar.
pub fn run_arm_scenario<const R: usize, const N: usize>(
    sc: &arms::ArmScenario<R, N>,
    opts: &RunOptions,
) -> Result<ArmRunOutput> {
    let ((metrics, claims, wall_s, failures), files) = in_out_dir(opts, |dir, files| {
        let steps = sc.steps();
        let header = arms::trace_columns::<R>();
        let k = if R == 3 { columns::TraceKind::ArmsPlanar } else { columns::TraceKind::ArmsSpatial };
        let mut trace =
            Setup::create(dir, files, opts.trace_every, steps, (k, &header), |f| Ok(arms::ArmTrace::new::<R>(f)?))?
                .with_mcap(opts.mcap, dir, files, |d, f| mcap_log::ArmMcap::create(d, f, sc))?
                .start(Ops {
                    write: |w, r| w.write(r),
                    log: |m, r| m.write(r),
                    flush: |w| w.finish(),
                    close: |m| m.finish(),
                })?;
        let plot_every = (steps / 4000).max(1);
        let mut points = Vec::new();
        let mut frames = (opts.animate && dir.is_some()).then(|| animation::Recorder::new(steps));
        let bar = progress_bar(steps, &sc.name, opts.progress);
        let start = Instant::now();
        let metrics = arms::run_observed(sc, opts.link, &opts.qemu, |r, state| {
            trace.offer(r.tick, r.t, r)?;
            if let Some(a) = frames.as_mut() {
                a.offer(r.tick, || arm_frame(sc, r, state));
            }
            if r.tick % plot_every == 0 || r.tick + 1 == steps {
                points.push(plot::ArmPoint::from(r));
            }
            if r.tick % 256 == 0 {
                bar.set_position(r.tick);
            }
            Ok(())
        })?;
        bar.finish_and_clear();
        let wall_s = start.elapsed().as_secs_f64();
        trace.finish()?;
        let claims = arms::judge(sc, &metrics);
        let run = RunFacts::of(&sc.name, &sc.description, &sc.sim, opts, wall_s, metrics.steps);
        let stop = (metrics.diverged_at_s, metrics.tail_samples, steps);
        let failures = finish_judged(dir, files, &run, stop, &claims, &metrics, |dir| {
            plot::write_arm_plots(dir, &sc.name, arms::suffixes::<R>(), &points, &sc.obstacles())
        })?;
        if let (Some(a), Some(dir)) = (frames, dir) {
            let dt = a.frame_dt_s(sc.sim.control_rate_hz);
            let scene = animation::arm_scene(&sc.name, &sc.description, sc.obstacles(), a.frames, dt);
            files.extend(animation::write(&scene, dir)?);
        }
        Ok((metrics, claims, wall_s, failures))
    })?;
    Ok(ArmRunOutput { metrics, claims, wall_s, files, failures })
}

/// What a B6 run gives back.
pub struct TeamArmRunOutput {
    pub metrics: arms::TeamArmMetrics,
    /// Each claim of the B6 kind, judged on this run.
    pub claims: Vec<crate::output::claim::Judged>,
    pub wall_s: f64,
    pub files: Vec<PathBuf>,
    /// Why the run failed; empty if it did not.
    pub failures: Vec<String>,
}

/// Runs a B6 scenario (three arms), writing `trace.csv` and `summary.json` (no figures: B6 draws
/// none yet), with a progress bar.
pub fn run_team_arm_scenario(sc: &arms::TeamArmScenario, opts: &RunOptions) -> Result<TeamArmRunOutput> {
    let ((metrics, claims, wall_s, failures), files) = in_out_dir(opts, |dir, files| {
        let steps = sc.steps();
        let header = arms::team_trace_columns();
        let kind = (columns::TraceKind::ArmsTeam, &header[..]);
        let mut trace = Setup::create(dir, files, opts.trace_every, steps, kind, |f| Ok(arms::TeamArmTrace::new(f)?))?
            .with_mcap(opts.mcap, dir, files, |d, f| mcap_log::McapLog::create(d, f, kind.0, kind.1))?
            .start(Ops {
                write: |w, r| w.write(r),
                log: |m, r: &arms::TeamArmRecord| {
                    m.row_with(mcap_log::nanos(r.t), |out| arms::team_trace_cells(r, out))
                },
                flush: |w| w.finish(),
                close: |m| m.finish(),
            })?;
        let bar = progress_bar(steps, &sc.name, opts.progress);
        let start = Instant::now();
        let metrics = arms::run_team_arms(sc, opts.link, |r, _| {
            trace.offer(r.tick, r.t, r)?;
            if r.tick % 256 == 0 {
                bar.set_position(r.tick);
            }
            Ok(())
        })?;
        bar.finish_and_clear();
        let wall_s = start.elapsed().as_secs_f64();
        trace.finish()?;
        let claims = arms::judge_team(sc, &metrics);
        let run = RunFacts::of(&sc.name, &sc.description, &sc.sim, opts, wall_s, metrics.steps);
        let stop = (metrics.diverged_at_s, metrics.tail_samples, steps);
        let failures = finish_judged(dir, files, &run, stop, &claims, &metrics, |_| Ok(Vec::new()))?;
        Ok((metrics, claims, wall_s, failures))
    })?;
    Ok(TeamArmRunOutput { metrics, claims, wall_s, files, failures })
}

/// A B2/B3 sample as an animation frame: each arm's joint origins from its base (the yaw joint, whose
/// heading turns the base), and κ(p_o − p_df) in x and y against ρ.
fn arm_frame<const R: usize, const N: usize>(
    sc: &arms::ArmScenario<R, N>,
    r: &arms::ArmRecord<R, N>,
    state: &arms::closed_chain::ChainState<N>,
) -> animation::Frame {
    let arm = |i: usize| -> Vec<[f64; 3]> {
        // The two prismatic frames before the yaw joint are not bodies.
        let frames = sc.plant.robots[i].chain.frames(&state.q[i]);
        frames.iter().skip(2).map(|f| [f[(0, 3)], f[(1, 3)], f[(1, 0)].atan2(f[(0, 0)])]).collect()
    };
    let (a, b) = (arm(0), arm(1));
    let kappa = sc.kappa();
    let e = (r.pose - r.p_df()) * kappa;
    let xi = [0, 1].map(|k| [e[k], r.rho.map_or(f64::NAN, |rho| rho[k])]);
    animation::arm_frame(r.t, [&a, &b], r.grasp_xy, [r.pose[0], r.pose[1]], xi)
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
