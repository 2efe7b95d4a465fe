//! The commands beyond `tacit run`: list, check, the studies (robustness, rate study, sweep), compare, report.

use crate::cli::Link;
use crate::run::check_faults;
use anyhow::{bail, Result};
use std::path::{Path, PathBuf};
use tacit_sim::{default_scenario_dir, scenario_files, LinkKind, Scenario};

/// What `list` and `check` show of any scenario file.
struct Loaded {
    name: String,
    description: String,
    sim: tacit_sim::input::SimSection,
    steps: u64,
    faults: Option<tacit_sim::link::faults::Faults>,
}

/// Loads a scenario file of any kind.
fn load_any(p: &Path) -> Result<Loaded, tacit_sim::ScenarioError> {
    use tacit_sim::arms::{PlanarScenario, SpatialScenario, PLANAR_KIND, SPATIAL_KIND};
    Ok(match tacit_sim::arms::file_kind(p).as_deref() {
        Some(PLANAR_KIND) => {
            let s = PlanarScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        Some(SPATIAL_KIND) => {
            let s = SpatialScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        Some(tacit_sim::manip_1d::pair::KIND) => {
            let s = tacit_sim::manip_1d::pair::ManipScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        Some(tacit_sim::manip_1d::team::KIND) => {
            let s = tacit_sim::manip_1d::team::TeamScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        Some(tacit_sim::arms::TEAM_KIND) => {
            let s = tacit_sim::arms::TeamArmScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: None }
        }
        _ => {
            let s = Scenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
    })
}

/// `tacit list`: every scenario file under `dir`, one line each.
pub(crate) fn list(dir: Option<PathBuf>) -> Result<()> {
    let dir = dir.unwrap_or_else(default_scenario_dir);
    let files = scenario_files(&dir);
    if files.is_empty() {
        bail!("no scenario files under {}", dir.display());
    }
    let cwd = std::env::current_dir().unwrap_or_default();
    for f in files {
        let shown = f.canonicalize().unwrap_or(f.clone());
        let shown = shown.strip_prefix(&cwd).map(|p| p.to_path_buf()).unwrap_or(shown);
        let loaded = load_any(&f).map(|s| (s.sim, s.description));
        match loaded {
            Ok((sim, description)) => {
                out!("{:<56} {:>7} Hz {:>5} s  {}", shown.display(), sim.control_rate_hz, sim.duration_s, description)
            }
            Err(e) => out!("{:<56} INVALID: {e}", shown.display()),
        }
    }
    Ok(())
}

/// `tacit check`: loads each file as `tacit run` would, refusing what it would refuse.
pub(crate) fn check(scenarios: &[PathBuf], link: Link) -> Result<()> {
    let mut bad = 0;
    for p in scenarios {
        let loaded = load_any(p).and_then(|s| {
            check_faults(s.faults.as_ref(), p, link.kind())?;
            Ok((s.name, s.steps))
        });
        match loaded {
            Ok((name, steps)) => out!("{}: ok ({name}, {steps} ticks)", p.display()),
            Err(e) => {
                out!("{e}");
                bad += 1;
            }
        }
    }
    if bad > 0 {
        bail!("{bad} of {} scenario files are invalid", scenarios.len());
    }
    Ok(())
}

/// `tacit robustness`: each file's fault sweep, its table and figure.
pub(crate) fn robustness(scenarios: Vec<PathBuf>, seed: u64, out: Option<PathBuf>) -> Result<()> {
    let out = out.unwrap_or_else(|| PathBuf::from("out/robustness"));
    for scenario in scenarios {
        let subject = tacit_sim::commands::robustness::Subject::load(&scenario)?;
        let total: u64 = tacit_sim::commands::robustness::Axis::ALL.iter().map(|a| a.grid().len() as u64).sum();
        let bar = study_bar(total, &format!("{} robustness", subject.name()));
        let points = tacit_sim::commands::robustness::study(&subject, seed, || bar.inc(1));
        bar.finish_and_clear();
        for p in points.iter().filter(|p| p.error.is_some()) {
            eprintln!("warning: {:?} = {}: {}", p.axis, p.value, p.error.as_deref().unwrap_or(""));
        }
        out!("{}", tacit_sim::commands::robustness::table(&subject, &points));
        for f in tacit_sim::commands::robustness::write(&out.join(subject.name()), &subject, &points)? {
            out!("wrote {}", f.display());
        }
    }
    Ok(())
}

/// `tacit rate-study`: the funnel at each control rate.
pub(crate) fn rate_study(scenario: &Path, rates_hz: Vec<f64>) -> Result<()> {
    let sc = Scenario::load(scenario)?;
    out!("{}: funnel violations after the first sample, by control rate", sc.name);
    out!("{:>10} {:>10} {:>12} {:>10} {:>12}", "rate_hz", "ticks", "violations", "first_s", "min_margin");
    for rate in rates_hz {
        let m = tacit_sim::commands::sweep::mobile_metrics(&sc.with_control_rate(rate)?)?;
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

/// `tacit compare`: two B1 files' estimation errors in one figure.
pub(crate) fn compare(first: &Path, second: &Path, out: &Path) -> Result<()> {
    let a = tacit_sim::manip_1d::pair::ManipScenario::load(first)?;
    let b = tacit_sim::manip_1d::pair::ManipScenario::load(second)?;
    let pa = tacit_sim::manip_points(&a, LinkKind::InProc)?;
    let pb = tacit_sim::manip_points(&b, LinkKind::InProc)?;
    tacit_sim::output::plot::write_comparison(out, (&a.name, &pa), (&b.name, &pb))?;
    out!("wrote {}", out.display());
    Ok(())
}

/// `tacit report`: every thesis figure and claim, and the studies, in one HTML page.
pub(crate) fn report(out: &Path, quick: bool, mujoco: Option<&Path>) -> Result<()> {
    let grids =
        if quick { tacit_sim::report::studies::Grids::quick() } else { tacit_sim::report::studies::Grids::full() };
    let compared = if mujoco.is_some() { tacit_sim::report::mujoco::FILES.len() as u64 } else { 0 };
    let bar = study_bar(tacit_sim::report::THESIS_RUNS + grids.runs() + compared, "report");
    let start = std::time::Instant::now();
    let report = tacit_sim::report::build_with(&grids, mujoco, &|| bar.inc(1))?;
    bar.set_message("report: drawing");
    let files = tacit_sim::report::write(&report, out, start.elapsed().as_secs_f64())?;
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
        bail!("{} claims do not hold", failed.len());
    }
    Ok(())
}

/// `tacit sweep`: a parameter study of one file, or one shard of it.
pub(crate) fn sweep(
    scenario: &Path,
    params: Vec<tacit_sim::commands::sweep::Param>,
    seed: u64,
    shard: Option<tacit_sim::commands::sweep::Shard>,
    metric: Option<String>,
    out: Option<PathBuf>,
) -> Result<()> {
    use tacit_sim::commands::sweep;
    let spec = sweep::Spec::new(scenario, params, seed)?;
    let shard = shard.unwrap_or(sweep::Shard::ALL);
    let stem = scenario.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = out.unwrap_or_else(|| PathBuf::from("out/sweep").join(stem));
    let n = (0..spec.total()).filter(|i| shard.contains(*i)).count();
    let bar = study_bar(n as u64, &format!("sweep {shard}"));
    let rows = sweep::run(&spec, shard, || bar.inc(1));
    bar.finish_and_clear();
    for r in rows.iter().filter(|r| r.outcome.is_err()) {
        eprintln!("warning: point {} {:?}: {}", r.index, r.values, r.outcome.as_ref().err().map_or("", |e| e));
    }
    if shard.count > 1 {
        for f in sweep::write(&dir, &spec, shard, &rows)? {
            out!("wrote {}", f.display());
        }
        out!("shard {shard}: {n} of {} points; join the shards with `tacit sweep-merge`", spec.total());
        return Ok(());
    }
    finish_sweep(&dir, &spec, &rows, metric)
}

/// `tacit sweep-merge`: joins the shards of one sweep.
pub(crate) fn sweep_merge(shards: &[PathBuf], metric: Option<String>, out: Option<PathBuf>) -> Result<()> {
    let (spec, rows) = tacit_sim::commands::sweep::merge(shards)?;
    let dir = out.unwrap_or_else(|| shards[0].parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from(".")));
    finish_sweep(&dir, &spec, &rows, metric)
}

/// Writes the merged or unsharded study's CSV and plot, and prints where.
fn finish_sweep(
    dir: &Path,
    spec: &tacit_sim::commands::sweep::Spec,
    rows: &[tacit_sim::commands::sweep::Row],
    metric: Option<String>,
) -> Result<()> {
    use tacit_sim::commands::sweep;
    let metric = metric.unwrap_or_else(|| sweep::Kind::DEFAULT_METRIC.to_string());
    let mut files = sweep::write(dir, spec, sweep::Shard::ALL, rows)?;
    let fig = sweep::figure(spec, rows, &metric)?;
    files.extend(tacit_sim::output::figure::render(&fig, dir)?);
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

/// `tacit free-run`: a Scenario A file against the timer-driven images, and the loop's timing.
pub(crate) fn free_run(
    scenario: &Path,
    seconds: f64,
    rate_hz: Option<f64>,
    opts: &tacit_sim::link::qemu::QemuOptions,
    out: Option<PathBuf>,
) -> Result<()> {
    use tacit_sim::commands::free_run;
    if !(seconds > 0.0 && seconds.is_finite()) {
        bail!("--seconds must be a positive number of seconds, not {seconds}");
    }
    let mut sc = Scenario::load(scenario)?;
    if let Some(hz) = rate_hz {
        sc = sc.with_control_rate(hz)?;
    }
    eprintln!(
        "free-running {} at {} Hz for {seconds} s against the timer-driven images",
        sc.name, sc.sim.control_rate_hz
    );
    let r = free_run::run(&sc, opts, seconds)?;
    out!("{}: {}", sc.name, free_run::describe(&r, sc.sim.control_rate_hz));
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{}-free-run", sc.name)));
    std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("cannot create {}: {e}", dir.display()))?;
    let summary = serde_json::json!({
        "scenario": sc.name,
        "link": "qemu, timer-driven (free-running)",
        "control_rate_hz": sc.sim.control_rate_hz,
        "free_run": r,
    });
    let p = dir.join("summary.json");
    std::fs::write(&p, serde_json::to_string_pretty(&summary)?)
        .map_err(|e| anyhow::anyhow!("cannot write {}: {e}", p.display()))?;
    out!("  wrote {}", p.display());
    Ok(())
}
