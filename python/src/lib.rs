//! `tacit._tacit`: the native half of the `tacit` Python package.
//!
//! - [`scenario`]: loading (a path, a shipped name, TOML text or a dict, with overrides), reading and
//!   setting parameters by dotted key, checking, listing and running scenarios of every kind `tacit run` takes;
//! - [`controllers`]: the Scenario A leader and follower and the Scenario B1 pair, stepped from Python;
//! - [`params`]: controller parameters as Python dicts, both ways (the controllers and the scenarios' tables use them).
//!
//! The Python half (`tacit/__init__.py`) wraps the run's columns in a `Trace` and its summary in a
//! `Run`; everything that can fail here raises one of the exceptions below, never panics.

mod controllers;
mod params;
mod scenario;

use pyo3::prelude::*;

pyo3::create_exception!(
    _tacit,
    ScenarioError,
    pyo3::exceptions::PyValueError,
    "A scenario was refused: the message is the one `tacit check` prints; `key` names the dotted key (None when the refusal is about no one key), `reason` is the refusal alone, `assumption` the thesis assumption violated when the loader names one."
);
pyo3::create_exception!(
    _tacit,
    ConfigError,
    pyo3::exceptions::PyValueError,
    "A controller refused its configuration; `param` names the offending key (None for a missing key)."
);
pyo3::create_exception!(
    _tacit,
    RunError,
    pyo3::exceptions::PyRuntimeError,
    "A run could not be carried out (a link error, an output that could not be written)."
);

/// The native module.
#[pymodule]
fn _tacit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    scenario::register(m)?;
    controllers::register(m)?;
    Ok(())
}
