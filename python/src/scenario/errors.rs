//! A scenario refusal as the Python `ScenarioError`, and the Python values of a scenario's TOML.

use crate::ScenarioError;
use pyo3::prelude::*;
use tacit_sim::overrides::Override;

/// A scenario error as the Python `ScenarioError`: the message `tacit check` prints, with `path`,
/// `key` (the offending dotted key, or None), `reason` (the refusal without the path and key) and
/// `assumption` (the thesis assumption violated, e.g. `"2.1"`, when the loader names one).
pub(crate) fn scenario_err(e: &tacit_sim::ScenarioError) -> PyErr {
    use tacit_sim::ScenarioError as E;
    let err = ScenarioError::new_err(e.to_string());
    let (path, reason) = match e {
        E::Io { path, err } => (path.clone(), format!("cannot read: {err}")),
        E::TooLarge { path } => (path.clone(), e.to_string()),
        E::Parse { path, message } | E::Key { path, message, .. } => (path.clone(), message.clone()),
        E::Invalid { path, reason, .. } => (path.clone(), reason.clone()),
    };
    Python::attach(|py| {
        let v = err.value(py);
        // Setting attributes on a fresh exception instance cannot fail short of memory exhaustion;
        // the message is what matters, so a failure here is not worth masking it.
        let _ = v.setattr("path", path);
        let _ = v.setattr("key", e.key());
        let _ = v.setattr("assumption", assumption(&reason));
        let _ = v.setattr("reason", reason);
    });
    err
}

/// The thesis assumption a refusal names ("Assumption 2.1 violated: …" gives "2.1").
fn assumption(reason: &str) -> Option<String> {
    let (_, rest) = reason.split_once("Assumption ")?;
    let id: String = rest.chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect();
    let id = id.trim_end_matches('.');
    (!id.is_empty()).then(|| id.to_string())
}

/// A Python value as a TOML value (numbers, strings, booleans, lists, dicts of them); anything else
/// is refused naming `key`.
pub(crate) fn toml_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    pythonize::depythonize::<toml::Value>(v).map_err(|e| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "`{key}`: {} is not a TOML value ({e}); give a number, a string, a bool, or a list or dict of them",
            v.repr().map(|r| r.to_string()).unwrap_or_else(|_| "the value".into())
        ))
    })
}

/// A dict `{dotted key: value}` (or None) as overrides, in its order.
pub(crate) fn overrides_of(d: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Override>> {
    let Some(d) = d.filter(|d| !d.is_none()) else { return Ok(Vec::new()) };
    let map = d.cast::<pyo3::types::PyMapping>().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err("overrides must be a dict {\"follower.k_f_mps\": 0.3, ...}")
    })?;
    let mut out = Vec::new();
    for item in map.items()?.iter() {
        let (k, v): (String, Bound<'_, PyAny>) = item.extract()?;
        let value = toml_value(&k, &v)?;
        out.push(Override::new(&k, value).map_err(pyo3::exceptions::PyKeyError::new_err)?);
    }
    Ok(out)
}

/// A TOML value as a Python one, its tables and arrays read-only (`tacit._views.freeze`).
pub(crate) fn frozen<'py>(py: Python<'py>, key: &str, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    let plain = pythonize::pythonize(py, v).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    py.import("tacit._views")?.getattr("freeze")?.call1((plain, key))
}
