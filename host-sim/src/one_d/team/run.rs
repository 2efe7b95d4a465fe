//! `tacit run` of an N-robot one-coordinate file (B4/B5): the run, its trace, figures, claims and summary.json.

use super::*;
use crate::output::mcap::{nanos, McapLog};
use crate::output::plot;
use crate::output::run::{finish_judged, in_out_dir, Ran, RunFacts, RunOptions};
use crate::output::trace::{Ops, Setup};
use anyhow::Result;
use std::time::Instant;

/// What one N-robot manipulator run produced (the team kind's claims, [`judge`]).
pub type TeamRunOutput = Ran<TeamMetrics>;

/// Runs an N-robot one-coordinate scenario, writing `trace.csv`, `summary.json` and plots (the
/// plots show the first follower).
pub fn run_team_scenario(sc: &TeamScenario, opts: &RunOptions) -> Result<TeamRunOutput> {
    let ((metrics, claims, wall_s, failures), files) = in_out_dir(opts, |dir, files| {
        let steps = sc.steps();
        let header = trace_columns(sc.followers.len());
        let kind = (crate::one_d::team::TEAM_TRACE, &header[..]);
        let spec = (kind.0, kind.1, &sc.name[..]);
        let mut trace = Setup::create(dir, files, (opts.trace_every, opts.trace_format), steps, spec, |f| {
            Ok(TeamTrace::new(f, sc)?)
        })?
        .with_mcap(opts.mcap, dir, files, |d, f| McapLog::create(d, f, kind.0, kind.1))?
        .start(Ops {
            write: |w, r| w.write(r),
            cells: trace_cells,
            log: |m, r: &TeamRecord| m.row_with(nanos(r.t), |out| trace_cells(r, out)),
            flush: |w| w.finish(),
            close: |m| m.finish(),
        })?;
        let plot_every = (steps / 4000).max(1);
        let mut points = Vec::new();
        let start = Instant::now();
        let metrics = run_checked(sc, opts.link, &opts.qemu, |r| {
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
        let claims = judge(sc, &metrics);
        let run = RunFacts::of(&sc.name, &sc.description, &sc.sim, opts, wall_s, metrics.steps);
        let stop = (metrics.diverged_at_s, metrics.tail_samples, steps);
        let failures = finish_judged(dir, files, &run, stop, &claims, &metrics, |dir| {
            plot::write_manip_plots(dir, &sc.name, &points)
        })?;
        Ok((metrics, claims, wall_s, failures))
    })?;
    Ok(TeamRunOutput { metrics, claims, wall_s, files, failures })
}
