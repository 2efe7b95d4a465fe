//! `run`: a scenario run into a folder (a temporary one unless kept) and read back for Python.

use super::{check_link, link_kind, scenario_err, PyScenario};
use crate::RunError;
use anyhow::Context;
use numpy::PyArray1;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use tacit_sim::output::trace::TraceFormat;
use tacit_sim::overrides::Override;
use tacit_sim::RunOptions;

/// What a run hands to the Python `Run`: summary.json's text, the trace's column names and columns,
/// trace.columns.json's text (units and meanings) if written, the files it kept.
type Ran<'py> = (String, Vec<String>, Vec<Bound<'py, PyArray1<f64>>>, Option<String>, Vec<PathBuf>);

/// Runs a scenario into `out` (a temporary folder when None) and reads its trace and summary back.
/// `duration_s` is an override of `sim.duration_s` (recorded as one); `trace_every` None keeps at
/// most 1,000 rows per simulated second, as `tacit run` does. `trace_format` (`csv`, `parquet`,
/// `both`) is `tacit run --trace-format`: which trace files the folder gets; the trace is read back
/// from trace.csv, or from trace.parquet when that is the only one.
///
/// The GIL is released for the run itself.
#[pyfunction]
#[pyo3(signature = (scenario, link = "inproc", duration_s = None, trace_every = None, out = None, plots = false, mcap = false, trace_format = "csv"))]
#[allow(clippy::too_many_arguments)] // each one is a keyword argument of `tacit.run`
pub(crate) fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    link: &str,
    duration_s: Option<f64>,
    trace_every: Option<u64>,
    out: Option<PathBuf>,
    plots: bool,
    mcap: bool,
    trace_format: &str,
) -> PyResult<Ran<'py>> {
    let kind = link_kind(link)?;
    let trace_format = TraceFormat::parse(trace_format)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("trace_format: {e:#}")))?;
    if trace_every == Some(0) {
        return Err(pyo3::exceptions::PyValueError::new_err("trace_every must be ≥ 1"));
    }
    let mut loaded = match scenario.cast::<PyScenario>() {
        Ok(s) => s.borrow().clone(),
        Err(_) => super::load(scenario, None)?,
    };
    if let Some(d) = duration_s {
        let o =
            Override::new("sim.duration_s", toml::Value::Float(d)).map_err(pyo3::exceptions::PyValueError::new_err)?;
        loaded.apply(vec![o])?;
    }
    let sc = loaded.sc.clone();
    check_link(&sc, &loaded.origin, kind).map_err(|e| scenario_err(&e))?;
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
    let rate = sc.facts().sim.control_rate_hz;
    let opts = RunOptions {
        link: kind,
        out: Some(dir.clone()),
        trace_every: trace_every.unwrap_or_else(|| tacit_sim::output::run::default_trace_every(rate)),
        trace_format,
        mcap,
        animate: false,
        plots,
        progress: false,
        qemu: Default::default(),
        provenance: Some(loaded.provenance()),
    };
    let read = py.detach(move || -> anyhow::Result<_> {
        let written = sc.run(&opts)?.files;
        let summary = std::fs::read_to_string(dir.join("summary.json")).context("reading summary.json back")?;
        let (names, columns) = if trace_format.csv() {
            read_trace(&dir.join("trace.csv"))?
        } else {
            tacit_sim::output::parquet::read_columns(&dir.join(tacit_sim::output::parquet::FILE))?
        };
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
