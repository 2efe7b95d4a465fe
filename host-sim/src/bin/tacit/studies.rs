//! The commands that run many runs or write a folder of their own: robustness, the rate study, the
//! report, the sweep and its merge, the free run. Every folder they write is claimed first (locked,
//! written in a partial folder, renamed at the end: [`OutDir`]), so a refused or failed command
//! never leaves outputs that look current, and a second command into the same folder is refused.

use anyhow::Result;
use std::path::{Path, PathBuf};
use tacit_sim::exit::{BadInput, ClaimsFailed};
use tacit_sim::output::outdir::OutDir;
use tacit_sim::overrides::Override;

/// An error of a command's input, as bad input (exit 2), its whole message kept.
fn bad(e: anyhow::Error) -> anyhow::Error {
    BadInput(format!("{e:#}")).into()
}

/// `tacit robustness`: each file's fault sweep, its table and figure, in `<out>/<file stem>/`.
pub(crate) fn robustness(scenarios: Vec<PathBuf>, seed: u64, out: Option<PathBuf>, sets: &[Override]) -> Result<()> {
    use tacit_sim::commands::robustness::{study, table, write, Axis, Subject};
    let out = out.unwrap_or_else(|| PathBuf::from("out/robustness"));
    // Every file loaded before the first study runs.
    let subjects: Vec<(Subject, String)> =
        scenarios.iter().map(|p| Ok((Subject::load_with(p, sets)?, crate::stem(p)))).collect::<Result<_>>()?;
    for (subject, stem) in subjects {
        let dir = OutDir::claim(&out.join(&stem))?;
        dir.begin()?;
        let total: u64 = Axis::ALL.iter().map(|a| a.grid().len() as u64).sum();
        let bar = study_bar(total, &format!("{} robustness", subject.name()));
        let points = study(&subject, seed, || bar.inc(1));
        bar.finish_and_clear();
        for p in points.iter().filter(|p| p.error.is_some()) {
            eprintln!("warning: {:?} = {}: {}", p.axis, p.value, p.error.as_deref().unwrap_or(""));
        }
        out!("{}", table(&subject, &points));
        let written = write(dir.path(), &subject, &points);
        for f in dir.finish(written)? {
            out!("wrote {}", f.display());
        }
    }
    Ok(())
}

/// `tacit rate-study`: the funnel at each control rate (printed; it writes no folder). Every rate is
/// checked before the first run.
pub(crate) fn rate_study(scenario: &Path, rates_hz: Vec<f64>, sets: &[Override]) -> Result<()> {
    let sc = tacit_sim::dispatch::load_as_with::<tacit_sim::Scenario>(scenario, "rate-study", sets)?;
    let runs: Vec<(f64, tacit_sim::Scenario)> =
        rates_hz.iter().map(|&r| Ok((r, sc.with_control_rate(r)?))).collect::<Result<_>>()?;
    out!("{}: funnel violations after the first sample, by control rate", sc.name);
    out!("{:>10} {:>10} {:>12} {:>10} {:>12}", "rate_hz", "ticks", "violations", "first_s", "min_margin");
    for (rate, sc) in runs {
        let m = tacit_sim::mobile::run::metrics_in_memory(&sc)?;
        out!(
            "{:>10} {:>10} {:>12} {:>10} {:>12.4}",
            rate,
            m.steps,
            m.funnel_violations_after_first,
            m.first_violation_s.map_or("-".to_string(), |t| format!("{t:.4}")),
            m.min_funnel_margin
        );
    }
    Ok(())
}

/// `tacit report`: every thesis figure and claim, and the studies, in one HTML page. The MuJoCo
/// folder is read and checked before anything runs.
pub(crate) fn report(out: &Path, quick: bool, mujoco: Option<&Path>) -> Result<()> {
    if let Some(dir) = mujoco {
        tacit_sim::report::mujoco::check(dir).map_err(bad)?;
    }
    let grids =
        if quick { tacit_sim::report::studies::Grids::quick() } else { tacit_sim::report::studies::Grids::full() };
    let dir = OutDir::claim(out)?;
    dir.begin()?;
    let compared = if mujoco.is_some() { tacit_sim::report::mujoco::FILES.len() as u64 } else { 0 };
    let bar = study_bar(tacit_sim::report::THESIS_RUNS + grids.runs() + compared, "report");
    let start = std::time::Instant::now();
    let built = tacit_sim::report::build_with(&grids, mujoco, &|| bar.inc(1));
    let report = match built {
        Ok(r) => r,
        Err(e) => return Err(dir.finish(Err(e)).err().unwrap_or_else(|| anyhow::anyhow!("the report failed"))),
    };
    bar.set_message("report: drawing");
    let written = tacit_sim::report::write(&report, dir.path(), start.elapsed().as_secs_f64());
    let files = dir.finish(written)?;
    bar.finish_and_clear();
    let failed: Vec<_> = report.claims.iter().filter(|c| !c.holds).collect();
    out!(
        "{} figures, {} of {} claims hold, in {:.0} s",
        report.figures().count(),
        report.claims.len() - failed.len(),
        report.claims.len(),
        start.elapsed().as_secs_f64()
    );
    for c in &failed {
        out!("  FAILS: {}: {} ({})", c.scenario, c.claim, c.measured);
    }
    for f in files {
        out!("wrote {}", f.display());
    }
    if !failed.is_empty() {
        return Err(ClaimsFailed(format!("{} claims do not hold", failed.len())).into());
    }
    Ok(())
}

/// `tacit sweep`: a parameter study of one file, or one shard of it. The output folder is claimed
/// (locked: a second sweep into it is refused) before the first point runs; each finished point
/// goes into `sweep.incomplete.csv` as it finishes, which a signal keeps beside `FAILED`.
pub(crate) fn sweep(
    scenario: &Path,
    params: Vec<tacit_sim::commands::sweep::Param>,
    seed: u64,
    shard: Option<tacit_sim::commands::sweep::Shard>,
    metric: Option<String>,
    out: Option<PathBuf>,
    sets: &[Override],
) -> Result<()> {
    use tacit_sim::commands::sweep;
    // The overrides first, the file loaded with them (a refused one is named as `tacit run` names it);
    // the study's text is the overridden one, which sweep.json records.
    let (src, _) = tacit_sim::dispatch::load_with(scenario, sets)?;
    let spec = sweep::Spec::from_text(&src.origin, src.text, params, seed).map_err(bad)?;
    let shard = shard.unwrap_or(sweep::Shard::ALL);
    let metric = metric.unwrap_or_else(|| sweep::DEFAULT_METRIC.to_string());
    if shard.count == 1 {
        // The metric is checked against the study's kind before anything runs.
        sweep::figure(&spec, &[], &metric).map_err(bad)?;
    }
    let out = out.unwrap_or_else(|| PathBuf::from("out/sweep").join(crate::stem(scenario)));
    if shard.count > 1 {
        return sweep_shard(&spec, shard, &out);
    }
    let dir = OutDir::claim(&out)?;
    dir.begin()?;
    let rows = match run_points(&spec, shard, dir.path(), Some(&dir)) {
        Ok(rows) => rows,
        Err(e) => return Err(dir.finish(Err(e)).unwrap_err()),
    };
    finish_sweep(dir, &spec, &rows, &metric)
}

/// Runs the shard's points, each finished one appended to `<partial>/sweep.incomplete.csv` (made
/// before the first point runs, so an unwritable folder stops the study there, and named to
/// `claimed` as what a signal keeps); returns the rows.
fn run_points(
    spec: &tacit_sim::commands::sweep::Spec,
    shard: tacit_sim::commands::sweep::Shard,
    partial: &Path,
    claimed: Option<&OutDir>,
) -> Result<Vec<tacit_sim::commands::sweep::Row>> {
    use tacit_sim::commands::sweep;
    let progress = partial.join("sweep.incomplete.csv");
    let mut w =
        csv::Writer::from_path(&progress).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", progress.display()))?;
    w.write_record(sweep::header(spec)?)?;
    w.flush().map_err(|e| anyhow::anyhow!("cannot write {}: {e}", progress.display()))?;
    let writer = std::sync::Mutex::new(w);
    if let Some(d) = claimed {
        d.keep_on_interrupt(&progress);
    }
    let n = (0..spec.total()).filter(|i| shard.contains(*i)).count();
    let bar = study_bar(n as u64, &format!("sweep {shard}"));
    let n_metrics = spec.metrics()?.len();
    let rows = sweep::run_each(spec, shard, |row| {
        let mut w = writer.lock().unwrap_or_else(|e| e.into_inner());
        // What a signal keeps; the study's own files are written at the end.
        let _ =
            w.write_record(sweep::record(row, n_metrics)).map_err(anyhow::Error::from).and_then(|()| Ok(w.flush()?));
        bar.inc(1);
    });
    bar.finish_and_clear();
    for r in rows.iter().filter(|r| r.outcome.is_err()) {
        eprintln!("warning: point {} {:?}: {}", r.index, r.values, r.outcome.as_ref().err().map_or("", |e| e));
    }
    Ok(rows)
}

/// One shard of a study: `sweep-i-of-N.csv` and `.json` into `out`, which other shards share (so
/// no lock): written in a hidden folder of their own (made before the first point) and renamed
/// into `out` at the end.
fn sweep_shard(
    spec: &tacit_sim::commands::sweep::Spec,
    shard: tacit_sim::commands::sweep::Shard,
    out: &Path,
) -> Result<()> {
    use tacit_sim::commands::sweep;
    let stem = sweep::shard_stem(shard);
    let tmp = out.join(format!(".tacit-partial-{stem}-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", tmp.display()))?;
    let result = run_points(spec, shard, &tmp, None).and_then(|rows| {
        let files = sweep::write(&tmp, spec, shard, &rows)?;
        files
            .iter()
            .map(|f| {
                let to = out.join(f.file_name().unwrap_or_default());
                std::fs::rename(f, &to)
                    .map_err(|e| anyhow::anyhow!("cannot move {} to {}: {e}", f.display(), to.display()))?;
                Ok(to)
            })
            .collect::<Result<Vec<_>>>()
    });
    let _ = std::fs::remove_dir_all(&tmp);
    for f in result? {
        out!("wrote {}", f.display());
    }
    let n = (0..spec.total()).filter(|i| shard.contains(*i)).count();
    out!("shard {shard}: {n} of {} points; join the shards with `tacit sweep-merge`", spec.total());
    Ok(())
}

/// `tacit sweep-merge`: joins the shards of one sweep.
pub(crate) fn sweep_merge(shards: &[PathBuf], metric: Option<String>, out: Option<PathBuf>) -> Result<()> {
    let (spec, rows) = tacit_sim::commands::sweep::merge(shards).map_err(bad)?;
    let metric = metric.unwrap_or_else(|| tacit_sim::commands::sweep::DEFAULT_METRIC.to_string());
    tacit_sim::commands::sweep::figure(&spec, &[], &metric).map_err(bad)?;
    let dir = out.unwrap_or_else(|| shards[0].parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from(".")));
    finish_sweep(OutDir::claim(&dir)?, &spec, &rows, &metric)
}

/// Writes the merged or unsharded study's CSV and plot into the claimed folder, and prints where.
/// A figure that cannot be drawn keeps the CSV and JSON, with `FAILED` saying why.
fn finish_sweep(
    dir: OutDir,
    spec: &tacit_sim::commands::sweep::Spec,
    rows: &[tacit_sim::commands::sweep::Row],
    metric: &str,
) -> Result<()> {
    use tacit_sim::commands::sweep;
    let files = match sweep::write(dir.path(), spec, sweep::Shard::ALL, rows) {
        Ok(f) => f,
        Err(e) => return Err(dir.finish(Err(e)).unwrap_err()),
    };
    let drawn = sweep::figure(spec, rows, metric).and_then(|fig| tacit_sim::output::figure::render(&fig, dir.path()));
    let (files, figure_error) = match drawn {
        Ok(figs) => (dir.commit(&[files, figs.to_vec()].concat())?, None),
        Err(e) => {
            let kept = dir.commit_incomplete(&files, &e)?;
            (kept, Some(e))
        }
    };
    let failed = rows.iter().filter(|r| r.outcome.is_err()).count();
    let held = rows.iter().filter(|r| r.outcome.as_ref().is_ok_and(|o| o.claims_hold)).count();
    out!(
        "{} points: claims hold at {held}, fail at {}, {failed} could not run",
        rows.len(),
        rows.len() - held - failed
    );
    for f in files {
        out!("wrote {}", f.display());
    }
    if let Some(e) = figure_error {
        return Err(e.context("the study's CSV and JSON are written, its figure is not"));
    }
    Ok(())
}

pub(crate) fn study_bar(len: u64, msg: &str) -> indicatif::ProgressBar {
    let bar = tacit_sim::progress_bar(len, msg, true);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

/// `tacit free-run`: a Scenario A file against the timer-driven images, and the loop's timing, in
/// `out/<file stem>-free-run/summary.json` (claimed first: a failed run leaves `FAILED` there, never
/// an earlier run's summary). A run too short for one tick is refused before anything starts.
pub(crate) fn free_run(
    scenario: &Path,
    seconds: f64,
    rate_hz: Option<f64>,
    opts: &tacit_sim::link::qemu::QemuOptions,
    out: Option<PathBuf>,
    sets: &[Override],
) -> Result<()> {
    use tacit_sim::commands::free_run;
    if !(seconds > 0.0 && seconds.is_finite()) {
        return Err(BadInput(format!(
            "--seconds must be a positive number of seconds, not {}",
            tacit_sim::input::num(seconds)
        ))
        .into());
    }
    let mut sc = tacit_sim::dispatch::load_as_with::<tacit_sim::Scenario>(scenario, "free-run", sets)?;
    if let Some(hz) = rate_hz {
        sc = sc.with_control_rate(hz)?;
    }
    free_run::check(&sc, seconds, opts)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{}-free-run", crate::stem(scenario))));
    let dir = OutDir::claim(&dir)?;
    dir.begin()?;
    eprintln!(
        "free-running {} at {} Hz for {seconds} s against the timer-driven images",
        sc.name, sc.sim.control_rate_hz
    );
    let r = match free_run::run(&sc, opts, seconds) {
        Ok(r) => r,
        Err(e) => return Err(dir.finish(Err(e)).unwrap_err()),
    };
    out!("{}: {}", sc.name, free_run::describe(&r, sc.sim.control_rate_hz));
    let failures = free_run::failures(&r);
    let summary = serde_json::json!({
        "scenario": sc.name,
        "link": if opts.serial.ports().next().is_some() {
            free_run::describe_link(opts)
        } else {
            "qemu, timer-driven (free-running)".into()
        },
        "control_rate_hz": sc.sim.control_rate_hz,
        "status": if failures.is_empty() { "ok" } else { "failed" },
        "failures": failures,
        "overrides": sets.iter().map(ToString::to_string).collect::<Vec<_>>(),
        "free_run": r,
    });
    let p = dir.path().join("summary.json");
    let written = serde_json::to_string_pretty(&summary)
        .map_err(anyhow::Error::from)
        .and_then(|text| std::fs::write(&p, text).map_err(|e| anyhow::anyhow!("cannot write {}: {e}", p.display())))
        .map(|()| vec![p.clone()]);
    for f in dir.finish(written)? {
        out!("  wrote {}", f.display());
    }
    if !failures.is_empty() {
        for f in &failures {
            out!("  FAILED: {f}");
        }
        return Err(ClaimsFailed(format!(
            "{}: the free run failed ({} reason{}; summary.json says \"status\": \"failed\")",
            sc.name,
            failures.len(),
            if failures.len() == 1 { "" } else { "s" }
        ))
        .into());
    }
    Ok(())
}
