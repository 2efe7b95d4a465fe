//! The commands beyond `tacit run`: list, check, the studies (robustness, rate study, sweep), compare, report.

use crate::cli::Link;
use crate::run::check_faults;
use anyhow::Result;
use std::path::{Path, PathBuf};
use tacit_sim::exit::BadInput;
use tacit_sim::overrides::Override;
use tacit_sim::{scenario_files, LinkKind};

/// `tacit list`: every scenario file under `dir`, one line each, by the name `tacit run` takes
/// (the file's stem; the path relative to `dir` for a file outside the shipped set).
pub(crate) fn list(dir: Option<PathBuf>) -> Result<()> {
    let dir = match dir {
        Some(d) => d,
        None => tacit_sim::input::scenario_dir()?,
    };
    let files = scenario_files(&dir);
    if files.is_empty() {
        return Err(BadInput(format!("no scenario files under {}", dir.display())).into());
    }
    for f in files {
        let shown = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let loaded = tacit_sim::dispatch::load(&f).map(|s| (s.facts().sim.clone(), s.facts().description.to_string()));
        match loaded {
            Ok((sim, description)) => {
                out!("{:<44} {:>7} Hz {:>5} s  {}", shown, sim.control_rate_hz, sim.duration_s, description)
            }
            Err(e) => out!("{:<44} INVALID: {e}", shown),
        }
    }
    Ok(())
}

/// `tacit check`: loads each file as `tacit run` would, refusing what it would refuse.
pub(crate) fn check(scenarios: &[PathBuf], link: Link, sets: &[Override]) -> Result<()> {
    let mut bad = 0;
    for p in scenarios {
        let loaded = tacit_sim::dispatch::load_with(p, sets).and_then(|(_, s)| {
            let facts = s.facts();
            check_faults(facts.faults, p, link.kind())?;
            Ok((facts.name.to_string(), facts.steps))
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
        return Err(BadInput(format!("{bad} of {} scenario files are invalid", scenarios.len())).into());
    }
    Ok(())
}

/// `tacit compare`: two B1 files' estimation errors in one figure.
/// `sets` apply to both files.
pub(crate) fn compare(first: &Path, second: &Path, out: &Path, sets: &[Override]) -> Result<()> {
    use tacit_sim::one_d::pair::ManipScenario;
    let a: ManipScenario = tacit_sim::dispatch::load_as_with(first, "compare", sets)?;
    let b: ManipScenario = tacit_sim::dispatch::load_as_with(second, "compare", sets)?;
    let pa = tacit_sim::manip_points(&a, LinkKind::InProc)?;
    let pb = tacit_sim::manip_points(&b, LinkKind::InProc)?;
    tacit_sim::output::plot::write_comparison(out, (&a.name, &pa), (&b.name, &pb))?;
    out!("wrote {}", out.display());
    Ok(())
}
