//! `tacit run` of a B2/B3 file (two arms) and of a B6 file (three): the run, its trace (and MCAP
//! log), its figures and animation, its claims judged, summary.json.

use super::*;
use crate::arms::mcap::ArmMcap;
use crate::output::mcap::{nanos, McapLog};
use crate::output::run::{finish_judged, in_out_dir, progress_bar, Ran, RunFacts, RunOptions};
use crate::output::trace::{Ops, Setup};
use crate::output::{animation, plot};
use anyhow::Result;
use std::time::Instant;

/// What one B2/B3 run produced (each claim of the scenario's `[claims]` table).
pub type ArmRunOutput = Ran<ArmMetrics>;

/// Runs a B2/B3 scenario, writing `trace.csv`, `summary.json` and plots, with a progress bar.
pub fn run_arm_scenario<const R: usize, const N: usize>(
    sc: &ArmScenario<R, N>,
    opts: &RunOptions,
) -> Result<ArmRunOutput> {
    let ((metrics, claims, wall_s, failures), files) = in_out_dir(opts, |dir, files| {
        let steps = sc.steps();
        let header = trace_columns::<R>();
        let k = columns::trace_kind::<R>();
        let mut trace =
            Setup::create(dir, files, (opts.trace_every, opts.trace_format), steps, (k, &header, &sc.name), |f| {
                Ok(ArmTrace::new::<R>(f)?)
            })?
            .with_mcap(opts.mcap, dir, files, |d, f| ArmMcap::create(d, f, sc))?
            .start(Ops {
                write: |w, r| w.write(r),
                cells: trace_cells,
                log: |m, r| m.write(r),
                flush: |w| w.finish(),
                close: |m| m.finish(),
            })?;
        let plot_every = (steps / 4000).max(1);
        let mut points = Vec::new();
        let mut frames = (opts.animate && dir.is_some()).then(|| animation::Recorder::new(steps));
        let bar = progress_bar(steps, &sc.name, opts.progress);
        let start = Instant::now();
        let metrics = run_observed(sc, opts.link, &opts.qemu, |r, state| {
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
        let claims = judge(sc, &metrics);
        let run = RunFacts::of(&sc.name, &sc.description, &sc.sim, opts, wall_s, metrics.steps);
        let stop = (metrics.diverged_at_s, metrics.tail_samples, steps);
        let failures = finish_judged(dir, files, &run, stop, &claims, &metrics, |dir| {
            plot::write_arm_plots(dir, &sc.name, suffixes::<R>(), &points, &sc.obstacles())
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

/// What a B6 run gives back (each claim of the B6 kind).
pub type TeamArmRunOutput = Ran<TeamArmMetrics>;

/// Runs a B6 scenario (three arms), writing `trace.csv` and `summary.json` (no figures: B6 draws
/// none yet), with a progress bar.
pub fn run_team_arm_scenario(sc: &TeamArmScenario, opts: &RunOptions) -> Result<TeamArmRunOutput> {
    let ((metrics, claims, wall_s, failures), files) = in_out_dir(opts, |dir, files| {
        let steps = sc.steps();
        let header = team_trace_columns();
        let kind = (columns::TEAM_TRACE, &header[..]);
        let spec = (kind.0, kind.1, &sc.name[..]);
        let mut trace = Setup::create(dir, files, (opts.trace_every, opts.trace_format), steps, spec, |f| {
            Ok(TeamArmTrace::new(f)?)
        })?
        .with_mcap(opts.mcap, dir, files, |d, f| McapLog::create(d, f, kind.0, kind.1))?
        .start(Ops {
            write: |w, r| w.write(r),
            cells: team_trace_cells,
            log: |m, r: &TeamArmRecord| m.row_with(nanos(r.t), |out| team_trace_cells(r, out)),
            flush: |w| w.finish(),
            close: |m| m.finish(),
        })?;
        let bar = progress_bar(steps, &sc.name, opts.progress);
        let start = Instant::now();
        let metrics = run_team_arms(sc, opts.link, |r, _| {
            trace.offer(r.tick, r.t, r)?;
            if r.tick % 256 == 0 {
                bar.set_position(r.tick);
            }
            Ok(())
        })?;
        bar.finish_and_clear();
        let wall_s = start.elapsed().as_secs_f64();
        trace.finish()?;
        let claims = judge_team(sc, &metrics);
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
    sc: &ArmScenario<R, N>,
    r: &ArmRecord<R, N>,
    state: &closed_chain::ChainState<N>,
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
