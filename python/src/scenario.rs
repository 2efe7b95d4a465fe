//! Scenarios from Python: `load` (a path, a shipped name, TOML text or a dict, with overrides),
//! their parameters read and set by dotted key, `check`, `list` and `run`, through the simulator's
//! one dispatcher (`tacit_sim::dispatch`) and its overrides (`tacit_sim::overrides`), as
//! `tacit check`, `tacit list` and `tacit run --set` do.

mod errors;
mod run;
mod tables;

use errors::{frozen, overrides_of, scenario_err, toml_value};
use pyo3::exceptions::PyKeyError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use tacit_sim::dispatch::Source;
use tacit_sim::overrides::Override;
use tacit_sim::LinkKind;

/// A loaded scenario file of any family, through the simulator's one dispatcher.
pub(crate) use tacit_sim::dispatch::AnyScenario as Any;

/// Refuses a `[faults]` table the link cannot carry out, with `tacit check`'s message.
fn check_link(sc: &Any, origin: &str, link: LinkKind) -> Result<(), tacit_sim::ScenarioError> {
    match sc.facts().faults {
        Some(f) => f.check_link(origin, link),
        None => Ok(()),
    }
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

/// A validated scenario: its effective TOML text (the overrides applied), where it came from, the
/// overrides set on it, and the loaded scenario. Every set goes through the loader at once.
#[pyclass(module = "tacit._tacit", name = "Scenario")]
#[derive(Clone, Debug)]
pub(crate) struct PyScenario {
    pub(crate) sc: Any,
    /// The file it was read from (None for text or a dict).
    path: Option<PathBuf>,
    origin: String,
    text: String,
    overrides: Vec<Override>,
}

impl PyScenario {
    /// `src` with `overrides` applied, loaded.
    fn new(src: Source, path: Option<PathBuf>, overrides: Vec<Override>) -> PyResult<PyScenario> {
        let src = src.with(&overrides).map_err(|e| scenario_err(&e))?;
        let sc = src.parse_with(&overrides).map_err(|e| scenario_err(&e))?;
        Ok(PyScenario { sc, path, origin: src.origin, text: src.text, overrides })
    }

    /// The effective text as a table.
    fn table(&self) -> PyResult<toml::Table> {
        self.text.parse().map_err(|e: toml::de::Error| pyo3::exceptions::PyValueError::new_err(e.to_string()))
    }

    /// Applies `more` on top of what was set, all validated before anything changes.
    fn apply(&mut self, more: Vec<Override>) -> PyResult<()> {
        if more.is_empty() {
            return Ok(());
        }
        let src = Source::of_text(self.text.clone(), self.origin.clone()).map_err(|e| scenario_err(&e))?;
        let next = PyScenario::new(src, self.path.clone(), more.clone())?;
        self.sc = next.sc;
        self.text = next.text;
        for o in more {
            self.overrides.retain(|p| p.key != o.key);
            self.overrides.push(o);
        }
        Ok(())
    }

    /// The run's provenance: its text and overrides.
    pub(crate) fn provenance(&self) -> tacit_sim::output::run::Provenance {
        tacit_sim::output::run::Provenance { text: self.text.clone(), overrides: self.overrides.clone() }
    }
}

#[pymethods]
impl PyScenario {
    /// The file it was loaded from (None for a scenario given as text or a dict).
    #[getter]
    fn path(&self) -> Option<PathBuf> {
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

    /// The overrides set on it, each as `tacit run --set` takes it (`follower.k_f_mps=0.3`).
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.overrides.iter().map(ToString::to_string).collect()
    }

    /// The `[follower]` table as the controller takes it (Scenario A and B1 files), read-only.
    #[getter]
    fn follower_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        freeze(py, tables::follower_params(py, &self.sc)?, "follower")
    }

    /// The `[leader]` table as the controller takes it (Scenario A and B1 files), read-only.
    #[getter]
    fn leader_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        freeze(py, tables::leader_params(py, &self.sc)?, "leader")
    }

    /// The arms' initial joint positions and velocities, `{"leader": {"q": [...], "qd": [...]}, "follower": ...}`
    /// (B2 and B3 files), read-only.
    #[getter]
    fn initial_joints<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        freeze(py, tables::initial_joints(py, &self.sc)?, "initial_joints")
    }

    /// Every dotted key of the effective TOML (array elements of tables by index).
    fn keys(&self) -> PyResult<Vec<String>> {
        Ok(tacit_sim::overrides::keys(&self.table()?))
    }

    /// The effective scenario as TOML text (the file's, with the overrides applied): what a run of
    /// it runs, and what `tacit run` takes back.
    fn to_toml(&self) -> String {
        self.text.clone()
    }

    fn __contains__(&self, key: &str) -> PyResult<bool> {
        Ok(tacit_sim::overrides::get(&self.table()?, key).is_some())
    }

    /// The value at a dotted key (`sc["follower.k_f_mps"]`); tables and arrays come read-only.
    fn __getitem__<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let table = self.table()?;
        match tacit_sim::overrides::get(&table, key) {
            Some(v) => frozen(py, key, v),
            None => Err(unknown(&table, key)),
        }
    }

    /// Sets one value by dotted key, validated at once by the scenario's loader (`ScenarioError`).
    fn __setitem__(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let o = Override::new(key, toml_value(key, value)?).map_err(PyKeyError::new_err)?;
        self.apply(vec![o])
    }

    /// Sets several values at once, `sc.set({"follower.k_f_mps": 0.3})` and/or as keywords of the
    /// top-level tables' keys with `__` for the dots (`sc.set(follower__k_f_mps=0.3)`); all are
    /// validated together, and nothing changes if one is refused. Returns the scenario.
    #[pyo3(signature = (values = None, **kwargs))]
    fn set<'py>(
        mut slf: PyRefMut<'py, Self>,
        values: Option<&Bound<'py, PyAny>>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let mut all = overrides_of(values)?;
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let key = k.extract::<String>()?.replace("__", ".");
                all.push(Override::new(&key, toml_value(&key, &v)?).map_err(PyKeyError::new_err)?);
            }
        }
        slf.apply(all)?;
        Ok(slf)
    }

    fn __repr__(&self) -> String {
        let f = self.sc.facts();
        let set =
            if self.overrides.is_empty() { String::new() } else { format!(", set {}", self.overrides().join(" ")) };
        format!(
            "Scenario({:?}, kind={:?}, {} ticks at {} Hz{set})",
            f.name,
            self.sc.kind().name(),
            f.steps,
            f.sim.control_rate_hz
        )
    }
}

/// `tacit._views.freeze` of a table read by [`tables`].
fn freeze<'py>(py: Python<'py>, v: Bound<'py, PyAny>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("tacit._views")?.getattr("freeze")?.call1((v, key))
}

/// `KeyError` for a key the scenario does not have, with the nearest keys it has.
fn unknown(table: &toml::Table, key: &str) -> PyErr {
    let near = tacit_sim::overrides::nearest(table, key);
    let hint = if near.is_empty() { String::new() } else { format!("; did you mean {}?", near.join(" or ")) };
    PyKeyError::new_err(format!("the scenario has no key `{key}`{hint} (sc.keys() lists them)"))
}

/// What `load` reads: a path, a shipped name, TOML text or a dict, as a source and its file.
fn source_of(source: &Bound<'_, PyAny>) -> PyResult<(Source, Option<PathBuf>)> {
    let err = |e: tacit_sim::ScenarioError| scenario_err(&e);
    if source.cast::<pyo3::types::PyMapping>().is_ok() {
        let table = pythonize::depythonize::<toml::Table>(source).map_err(|e| {
            pyo3::exceptions::PyTypeError::new_err(format!("the scenario dict is not a TOML document: {e}"))
        })?;
        let text = toml::to_string(&table).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
        return Ok((Source::of_text(text, "<dict>".into()).map_err(err)?, None));
    }
    if let Ok(s) = source.extract::<String>() {
        // TOML text has a `=` or a newline; a path or a shipped name has neither.
        if s.contains('=') || s.contains('\n') {
            return Ok((Source::of_text(s, "<text>".into()).map_err(err)?, None));
        }
    }
    let arg: PathBuf = source.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "load takes a path, a shipped scenario's name (tacit.list()), TOML text or a dict",
        )
    })?;
    let path = tacit_sim::resolve_scenario(&arg).map_err(err)?;
    Ok((Source::read(&path).map_err(err)?, Some(path)))
}

/// Loads and validates a scenario (a path, a shipped name, TOML text or a dict), with `overrides`
/// (`{dotted key: value}`) applied first; raises `ScenarioError` with `tacit check`'s message.
#[pyfunction]
#[pyo3(signature = (source, overrides = None))]
fn load(source: &Bound<'_, PyAny>, overrides: Option<&Bound<'_, PyAny>>) -> PyResult<PyScenario> {
    let (src, path) = source_of(source)?;
    PyScenario::new(src, path, overrides_of(overrides)?)
}

/// `tacit check` of one scenario: its `ok` line, or `ScenarioError` with the message it prints.
#[pyfunction]
#[pyo3(signature = (source, link = "inproc", overrides = None))]
fn check(source: &Bound<'_, PyAny>, link: &str, overrides: Option<&Bound<'_, PyAny>>) -> PyResult<String> {
    let kind = link_kind(link)?;
    let (src, path) = source_of(source)?;
    let sc = PyScenario::new(src, path, overrides_of(overrides)?)?;
    check_link(&sc.sc, &sc.origin, kind).map_err(|e| scenario_err(&e))?;
    let f = sc.sc.facts();
    Ok(format!("{}: ok ({}, {} ticks)", sc.origin, f.name, f.steps))
}

/// The shipped scenarios, as `tacit list` names them: (name, kind, description, path under `scenarios/`).
#[pyfunction]
fn list_scenarios() -> PyResult<Vec<(String, &'static str, String, &'static str)>> {
    tacit_sim::shipped_scenarios()
        .iter()
        .map(|(rel, text)| {
            let sc = tacit_sim::dispatch::parse(text, rel).map_err(|e| scenario_err(&e))?;
            let name = Path::new(rel).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            Ok((name, sc.kind().name(), sc.facts().description.to_string(), *rel))
        })
        .collect()
}

/// Adds this module's functions and classes.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(list_scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    Ok(())
}
