//! Scenario files from Python: `load`, `check` and `run`, through the simulator's one dispatcher
//! (`tacit_sim::dispatch`), as `tacit check` and `tacit run` do.

mod tables;

use crate::{RunError, ScenarioError};
use anyhow::Context;
use numpy::PyArray1;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use tacit_sim::{LinkKind, RunOptions};

/// A loaded scenario file of any family, through the simulator's one dispatcher.
pub(crate) use tacit_sim::dispatch::AnyScenario as Any;

/// Refuses a `[faults]` table the link cannot carry out, with `tacit check`'s message.
fn check_link(sc: &Any, path: &Path, link: LinkKind) -> Result<(), tacit_sim::ScenarioError> {
    match sc.facts().faults {
        Some(f) => f.check_link(&path.display().to_string(), link),
        None => Ok(()),
    }
}

/// A scenario error as the Python `ScenarioError`: the message `tacit check` prints, with `path`
/// and `key` (the offending key, or None).
pub(crate) fn scenario_err(e: &tacit_sim::ScenarioError) -> PyErr {
    let err = ScenarioError::new_err(e.to_string());
    Python::attach(|py| {
        let v = err.value(py);
        let path = match e {
            tacit_sim::ScenarioError::Io { path, .. }
            | tacit_sim::ScenarioError::TooLarge { path }
            | tacit_sim::ScenarioError::Parse { path, .. }
            | tacit_sim::ScenarioError::Invalid { path, .. } => path.clone(),
        };
        // Setting attributes on a fresh exception instance cannot fail short of memory exhaustion;
        // the message is what matters, so a failure here is not worth masking it.
        let _ = v.setattr("path", path);
        let _ = v.setattr("key", e.key());
    });
    err
}

/// The link a name asks for: `inproc` or `bytes` (QEMU needs the firmware images: use `tacit run`).
fn link_kind(name: &str) -> PyResult<LinkKind> {
    match name {
        "inproc" => Ok(LinkKind::InProc),
        "bytes" => Ok(LinkKind::Bytes),
        other => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "link `{other}`: it must be `inproc` or `bytes` (QEMU runs go through `tacit run --link qemu`)"
        ))),
    }
}

/// A validated scenario file.
#[pyclass(module = "tacit._tacit", name = "Scenario", frozen)]
#[derive(Clone, Debug)]
pub(crate) struct PyScenario {
    pub(crate) sc: Any,
    path: PathBuf,
}

#[pymethods]
impl PyScenario {
    /// The file it was loaded from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// `mobile` (Scenario A), `manipulator-1d`, `manipulator-1d-team`, `manipulator-planar`,
    /// `manipulator-spatial` or `manipulator-planar-team` (B6).
    #[getter]
    fn kind(&self) -> &'static str {
        self.sc.kind().name()
    }

    /// The file's `name`.
    #[getter]
    fn name(&self) -> String {
        self.sc.facts().name.to_string()
    }

    /// The file's `description`.
    #[getter]
    fn description(&self) -> String {
        self.sc.facts().description.to_string()
    }

    /// `[sim] control_rate_hz`.
    #[getter]
    fn control_rate_hz(&self) -> f64 {
        self.sc.facts().sim.control_rate_hz
    }

    /// `[sim] duration_s`.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.sc.facts().sim.duration_s
    }

    /// `[sim] hold_ticks`.
    #[getter]
    fn hold_ticks(&self) -> u16 {
        self.sc.facts().sim.hold_ticks
    }

    /// Control ticks in the run.
    #[getter]
    fn steps(&self) -> u64 {
        self.sc.facts().steps
    }

    /// Whether the file has a `[faults]` table.
    #[getter]
    fn has_faults(&self) -> bool {
        self.sc.facts().faults.is_some()
    }

    /// The `[follower]` table as the controller takes it (Scenario A and B1 files).
    #[getter]
    fn follower_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        tables::follower_params(py, &self.sc)
    }

    /// The `[leader]` table as the controller takes it (Scenario A and B1 files).
    #[getter]
    fn leader_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        tables::leader_params(py, &self.sc)
    }

    /// The arms' initial joint positions and velocities, `{"leader": {"q": [...], "qd": [...]}, "follower": ...}`
    /// (B2 and B3 files).
    #[getter]
    fn initial_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        tables::initial_joints(py, &self.sc)
    }

    fn __repr__(&self) -> String {
        let f = self.sc.facts();
        format!(
            "Scenario({:?}, kind={:?}, {} ticks at {} Hz)",
            f.name,
            self.sc.kind().name(),
            f.steps,
            f.sim.control_rate_hz
        )
    }
}

/// Loads and validates a scenario file of any kind; raises `ScenarioError` with `tacit check`'s message.
#[pyfunction]
fn load(path: PathBuf) -> PyResult<PyScenario> {
    let sc = tacit_sim::dispatch::load(&path).map_err(|e| scenario_err(&e))?;
    Ok(PyScenario { sc, path })
}

/// `tacit check` of one file: its `ok` line, or `ScenarioError` with the message it prints.
#[pyfunction]
#[pyo3(signature = (path, link = "inproc"))]
fn check(path: PathBuf, link: &str) -> PyResult<String> {
    let kind = link_kind(link)?;
    let sc = tacit_sim::dispatch::load(&path).map_err(|e| scenario_err(&e))?;
    check_link(&sc, &path, kind).map_err(|e| scenario_err(&e))?;
    let f = sc.facts();
    Ok(format!("{}: ok ({}, {} ticks)", path.display(), f.name, f.steps))
}

/// The file's text with `[sim] duration_s` replaced, parsed again (so a duration the scenario
/// cannot take is refused as the file would be).
fn with_duration(sc: &Any, path: &Path, duration_s: f64) -> Result<Any, tacit_sim::ScenarioError> {
    let origin = format!("{} with duration_s = {duration_s}", path.display());
    let text = tacit_sim::input::read_text(path)?;
    let bad = |message: String| tacit_sim::ScenarioError::Parse { path: origin.clone(), message };
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| bad(e.message().to_string()))?;
    match table.get_mut("sim") {
        Some(toml::Value::Table(sim)) => {
            sim.insert("duration_s".into(), toml::Value::Float(duration_s));
        }
        _ => return Err(bad("has no [sim] table".into())),
    }
    let text = toml::to_string(&table).map_err(|e| bad(e.to_string()))?;
    sc.kind().parse(&text, &origin)
}

/// What a run hands to the Python `Run`: summary.json's text, the trace's column names and columns,
/// trace.columns.json's text (units and meanings) if written, the files it kept.
type Ran<'py> = (String, Vec<String>, Vec<Bound<'py, PyArray1<f64>>>, Option<String>, Vec<PathBuf>);

/// Runs a scenario into `out` (a temporary folder when None) and reads its trace and summary back.
///
/// The GIL is released for the run itself.
#[pyfunction]
#[pyo3(signature = (scenario, link = "inproc", duration_s = None, trace_every = 1, out = None, plots = false, mcap = false))]
#[allow(clippy::too_many_arguments)] // each one is a keyword argument of `tacit.run`
fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    link: &str,
    duration_s: Option<f64>,
    trace_every: u64,
    out: Option<PathBuf>,
    plots: bool,
    mcap: bool,
) -> PyResult<Ran<'py>> {
    let kind = link_kind(link)?;
    if trace_every == 0 {
        return Err(pyo3::exceptions::PyValueError::new_err("trace_every must be ≥ 1"));
    }
    let loaded = match scenario.cast::<PyScenario>() {
        Ok(s) => s.get().clone(),
        Err(_) => load(scenario.extract::<PathBuf>()?)?,
    };
    let mut sc = loaded.sc;
    if let Some(d) = duration_s {
        sc = with_duration(&sc, &loaded.path, d).map_err(|e| scenario_err(&e))?;
    }
    check_link(&sc, &loaded.path, kind).map_err(|e| scenario_err(&e))?;
    // A temporary folder, removed once read back, unless the run is to be kept in `out`.
    let (dir, tmp) = match out {
        Some(o) => (o, None),
        None => {
            let t =
                tempfile::tempdir().map_err(|e| RunError::new_err(format!("cannot create a temporary folder: {e}")))?;
            // A fixed name: the scenario's own `name` is not a path to trust.
            (t.path().join("run"), Some(t))
        }
    };
    let opts = RunOptions {
        link: kind,
        out: Some(dir.clone()),
        trace_every,
        mcap,
        animate: false,
        plots,
        progress: false,
        qemu: Default::default(),
    };
    let read = py.detach(move || -> anyhow::Result<_> {
        let written = sc.run(&opts)?.files;
        let summary = std::fs::read_to_string(dir.join("summary.json")).context("reading summary.json back")?;
        let (names, columns) = read_trace(&dir.join("trace.csv"))?;
        let sidecar = std::fs::read_to_string(dir.join("trace.columns.json")).ok();
        // The temporary folder goes with `tmp`, here: its files are not the caller's.
        let files = if tmp.is_some() { Vec::new() } else { written };
        drop(tmp);
        Ok((summary, names, columns, sidecar, files))
    });
    let (summary, names, columns, sidecar, files) = read.map_err(|e| RunError::new_err(format!("{e:#}")))?;
    let arrays = columns.into_iter().map(|c| PyArray1::from_vec(py, c)).collect();
    Ok((summary, names, arrays, sidecar, files))
}

/// `trace.csv` as columns of f64 (the status words are integers below 2²⁴, exact in f64).
fn read_trace(path: &Path) -> anyhow::Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let names: Vec<String> = r.headers()?.iter().map(str::to_string).collect();
    let mut columns = vec![Vec::new(); names.len()];
    for (row, rec) in r.records().enumerate() {
        let rec = rec.with_context(|| format!("reading {}", path.display()))?;
        for (k, field) in rec.iter().enumerate() {
            let v: f64 = match field {
                "" => f64::NAN,
                f => f.parse().with_context(|| {
                    format!("{} row {}: column `{}` is `{f}`, not a number", path.display(), row + 2, names[k])
                })?,
            };
            columns[k].push(v);
        }
    }
    Ok((names, columns))
}

/// Adds this module's functions and classes.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    Ok(())
}
