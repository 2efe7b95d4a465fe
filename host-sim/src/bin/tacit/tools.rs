//! The commands beyond `tacit run`: list, check, the studies (robustness, rate study, sweep), compare, report.

use crate::cli::Link;
use crate::run::check_faults;
use anyhow::Result;
use std::path::{Path, PathBuf};
use tacit_sim::exit::BadInput;
use tacit_sim::{scenario_files, LinkKind};

/// What `list` and `check` show of any scenario file.
struct Loaded {
    name: String,
    description: String,
    sim: tacit_sim::input::SimSection,
    steps: u64,
    faults: Option<tacit_sim::link::faults::Faults>,
}

/// Loads a scenario file of any kind: read once, its kind checked first.
fn load_any(p: &Path) -> Result<Loaded, tacit_sim::ScenarioError> {
    use tacit_sim::commands::load::AnyScenario;
    Ok(match tacit_sim::commands::load::load(p)? {
        AnyScenario::Planar(s) => {
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        AnyScenario::Spatial(s) => {
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        AnyScenario::Pair(s) => {
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        AnyScenario::Team(s) => {
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        AnyScenario::TeamArms(s) => {
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: None }
        }
        AnyScenario::Mobile(s) => {
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
    })
}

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
        let loaded = load_any(&f).map(|s| (s.sim, s.description));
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
        return Err(BadInput(format!("{bad} of {} scenario files are invalid", scenarios.len())).into());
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
