//! `tacit run` of a Scenario A file: the run, its trace (and MCAP log), its figures and animation,
//! its claims judged, summary.json.

use crate::mobile::animation::{mobile_frame, mobile_scene};
use crate::mobile::mcap::MobileMcap;
use crate::mobile::metrics::{Metrics, Summary, TrackingReference};
use crate::mobile::plot::PlotData;
use crate::mobile::scenario::Scenario;
use crate::mobile::sim::Simulation;
use crate::mobile::{claims, trace};
use crate::output::run::{figures, in_out_dir, progress_bar, RunOptions};
use crate::output::trace::{Ops, Setup};
use crate::output::{animation, plot};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What one run produced.
#[derive(Debug)]
pub struct RunOutput {
    pub summary: Summary,
    pub files: Vec<PathBuf>,
}

/// Runs a scenario to the end, writing what `opts` asks for.
pub fn run_scenario(sc: &Scenario, opts: &RunOptions) -> Result<RunOutput> {
    let (summary, files) = in_out_dir(opts, |dir, files| run_to_end(sc, opts, dir, files))?;
    Ok(RunOutput { summary, files })
}

fn run_to_end(sc: &Scenario, opts: &RunOptions, dir: Option<&Path>, files: &mut Vec<PathBuf>) -> Result<Summary> {
    let mut sim = Simulation::open(sc, opts.link, &opts.qemu)?;
    let steps = sim.steps();
    let mut metrics = Metrics::new(sc);
    let header = trace::TRACE_COLUMNS.map(String::from);
    let kind = (trace::TRACE, &header[..], &sc.name[..]);
    let mut trace = Setup::create(dir, files, (opts.trace_every, opts.trace_format), steps, kind, |f| {
        Ok(trace::TraceWriter::new(f)?)
    })?
    .with_mcap(opts.mcap, dir, files, |d, f| MobileMcap::create(d, f, sc))?
    .start(Ops {
        write: |w, r| w.write(r),
        cells: trace::trace_cells,
        log: |m, r| m.write(r),
        flush: |w| w.finish(),
        close: |m| m.finish(),
    })?;
    let mut plot =
        PlotData::new(steps, 4000, sc.follower.force_desired_n as f64).with_reference(TrackingReference::of(sc));
    let mut frames = (opts.animate && dir.is_some()).then(|| animation::Recorder::new(steps));
    let bar = progress_bar(steps, &sc.name, false);
    let start = Instant::now();
    let mut shown = false;
    while let Some(r) = sim.step()? {
        metrics.add(r);
        trace.offer(r.tick, r.t, r)?;
        if let Some(a) = frames.as_mut() {
            a.offer(r.tick, || mobile_frame(r, sc.follower.force_desired_n as f64));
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
    let mut summary = Summary::new(sc, opts.link.name(), wall_s, metrics);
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
            files.extend(animation::write(&mobile_scene(sc, a.frames, dt), dir)?);
        }
        let p = dir.join("summary.json");
        std::fs::write(&p, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("cannot write {}", p.display()))?;
        files.push(p);
    }
    Ok(summary)
}

/// Runs a Scenario A file in process, in memory: its metrics only.
pub fn metrics_in_memory(sc: &Scenario) -> Result<Metrics> {
    Ok(run_scenario(sc, &RunOptions::in_memory(crate::LinkKind::InProc))?.summary.metrics)
}
