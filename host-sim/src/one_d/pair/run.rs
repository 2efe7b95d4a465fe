//! `tacit run` of a B1 file: the run, its trace (and MCAP log), its figures, claims and summary.json.

use super::*;
use crate::output::claim::Claim;
use crate::output::mcap::{nanos, McapLog};
use crate::output::plot;
use crate::output::run::{finish_b, in_out_dir, stop_failures, Ran, RunFacts, RunOptions};
use crate::output::trace::{Ops, Setup};
use anyhow::Result;
use std::time::Instant;

/// What one B1 run produced; its claims are B1's two-valued ones (a B1 run always reaches its end).
pub type ManipRunOutput = Ran<ManipMetrics, Claim>;

/// Decimated plot samples of a one-coordinate manipulator run (in memory, nothing written).
pub fn manip_points(sc: &ManipScenario, link: LinkKind) -> Result<Vec<plot::ManipPoint>> {
    let every = (sc.steps() / 4000).max(1);
    let mut points = Vec::new();
    super::run(sc, link, |r| {
        if r.tick % every == 0 {
            points.push(plot::ManipPoint::from(r));
        }
    })?;
    Ok(points)
}

/// Runs a one-coordinate manipulator scenario, writing `trace.csv`, `summary.json` and plots.
pub fn run_manip_scenario(sc: &ManipScenario, opts: &RunOptions) -> Result<ManipRunOutput> {
    let ((metrics, claims, wall_s, failures), files) = in_out_dir(opts, |dir, files| {
        let steps = sc.steps();
        let header = super::TRACE_COLUMNS.map(String::from);
        let kind = (crate::one_d::pair::PAIR_TRACE, &header[..]);
        let spec = (kind.0, kind.1, &sc.name[..]);
        let mut trace = Setup::create(dir, files, (opts.trace_every, opts.trace_format), steps, spec, |f| {
            Ok(super::ManipTrace::new(f)?)
        })?
        .with_mcap(opts.mcap, dir, files, |d, f| McapLog::create(d, f, kind.0, kind.1))?
        .start(Ops {
            write: |w, r| w.write(r),
            cells: super::trace_cells,
            log: |m, r: &super::ManipRecord| m.row_with(nanos(r.t), |out| super::trace_cells(r, out)),
            flush: |w| w.finish(),
            close: |m| m.finish(),
        })?;
        let plot_every = (steps / 4000).max(1);
        let mut points = Vec::new();
        let start = Instant::now();
        let metrics = super::run_checked(sc, opts.link, &opts.qemu, |r| {
            trace.offer(r.tick, r.t, r)?;
            if r.tick % plot_every == 0 {
                points.push(plot::ManipPoint::from(r));
            }
            Ok(())
        })?;
        let wall_s = start.elapsed().as_secs_f64();
        trace.finish()?;
        let claims = crate::one_d::pair::claims::manip(sc, &metrics);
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
