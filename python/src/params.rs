//! Controller parameters from Python and back: a dict with a scenario file's keys read as a
//! controller's params (a refusal raised as `ConfigError`, naming the key), the `Configure` a
//! controller gets, and Scenario A's `[leader]` (with its `law`) in both directions.

use crate::ConfigError;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Deserialize;
use tacit_controllers::mobile::leader::MAX_TURNS;
use tacit_controllers::{
    ClosedLoopParams, Configure, Controller, LeaderParams, OpenLoopParams, ScriptedParams, TrackingParams, Turn,
};

/// A controller's refusal as the Python `ConfigError`, with `param` (None: the dict's shape was wrong).
pub(crate) fn config_err(message: String, param: Option<&str>) -> PyErr {
    let err = ConfigError::new_err(message);
    Python::attach(|py| {
        // As in `scenario_err`: the message is what matters.
        let _ = err.value(py).setattr("param", param);
    });
    err
}

/// `params` (a dict with the scenario file's keys) read as `P`; an unknown key or a value of the wrong
/// type is named in `param`, a missing key only in the message.
pub(crate) fn params_from<P: for<'de> Deserialize<'de>>(params: &Bound<'_, PyAny>) -> PyResult<P> {
    let mut de = pythonize::Depythonizer::from_object(params);
    serde_path_to_error::deserialize(&mut de).map_err(|e| match e.path().to_string().as_str() {
        "." => config_err(format!("params: {}", e.inner()), None),
        key => config_err(format!("params: `{key}`: {}", e.inner()), Some(key)),
    })
}

/// The `Configure` a controller gets, refusing a rate that is no f32 ([`Controller::configure`]
/// checks the range).
pub(crate) fn configure<C: Controller>(
    c: &mut C,
    control_rate_hz: f64,
    hold_ticks: u16,
    params: C::Params,
) -> PyResult<()> {
    let cfg = Configure { control_rate_hz: control_rate_hz as f32, hold_ticks, params };
    c.configure(&cfg).map_err(|e| config_err(e.to_string(), Some(e.param)))
}

/// `[leader] law = "scripted"` as a dict gives it: the turns as a list.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScriptedDict {
    speed_mps: f32,
    #[serde(default)]
    turns: Vec<Turn>,
    position_range_m: f32,
    #[serde(default)]
    shaping: tacit_controllers::mobile::shaping::Shaping,
}

/// The laws a leader's `law` key names.
const LAWS: [&str; 4] = ["open-loop", "closed-loop", "scripted", "tracking"];

/// A `[leader]` dict (with its `law`) as [`LeaderParams`].
pub(crate) fn leader_params_from(params: &Bound<'_, PyAny>) -> PyResult<LeaderParams> {
    // Any mapping (a dict, or a scenario's read-only `leader_params`), copied so `law` can be taken out.
    let mapping =
        params.cast::<pyo3::types::PyMapping>().map_err(|_| config_err("params: expected a dict".into(), None))?;
    let dict = PyDict::new(params.py());
    dict.update(mapping)?;
    let law: String = match dict.get_item("law")? {
        Some(l) => l.extract().map_err(|_| config_err("params: `law` must be a string".into(), Some("law")))?,
        None => {
            return Err(config_err(
                format!("params: `law` is missing; it must be one of {}", LAWS.join(", ")),
                Some("law"),
            ))
        }
    };
    dict.del_item("law")?;
    let d = dict.as_any();
    Ok(match law.as_str() {
        "open-loop" => LeaderParams::OpenLoop(params_from::<OpenLoopParams>(d)?),
        "closed-loop" => LeaderParams::ClosedLoop(params_from::<ClosedLoopParams>(d)?),
        "tracking" => LeaderParams::Tracking(params_from::<TrackingParams>(d)?),
        "scripted" => {
            let s: ScriptedDict = params_from(d)?;
            if s.turns.len() > MAX_TURNS {
                return Err(config_err(
                    format!("`turns` has {} entries; at most {MAX_TURNS} are supported", s.turns.len()),
                    Some("turns"),
                ));
            }
            let mut turns = [Turn::default(); MAX_TURNS];
            turns[..s.turns.len()].copy_from_slice(&s.turns);
            LeaderParams::Scripted(ScriptedParams {
                speed_mps: s.speed_mps,
                turns,
                turn_count: s.turns.len() as u8,
                position_range_m: s.position_range_m,
                shaping: s.shaping,
            })
        }
        other => {
            return Err(config_err(format!("`law` is `{other}`; it must be one of {}", LAWS.join(", ")), Some("law")))
        }
    })
}

/// [`LeaderParams`] as the dict [`leader_params_from`] reads.
pub(crate) fn leader_dict<'py>(py: Python<'py>, p: &LeaderParams) -> PyResult<Bound<'py, PyAny>> {
    let to_py =
        |v: Result<Bound<'py, PyAny>, pythonize::PythonizeError>| v.map_err(|e| PyValueError::new_err(e.to_string()));
    let (law, inner) = match p {
        LeaderParams::OpenLoop(p) => ("open-loop", to_py(pythonize::pythonize(py, p))?),
        LeaderParams::ClosedLoop(p) => ("closed-loop", to_py(pythonize::pythonize(py, p))?),
        LeaderParams::Tracking(p) => ("tracking", to_py(pythonize::pythonize(py, p))?),
        LeaderParams::Scripted(p) => {
            let d = PyDict::new(py);
            d.set_item("speed_mps", p.speed_mps)?;
            d.set_item("turns", to_py(pythonize::pythonize(py, &p.active_turns().to_vec()))?)?;
            d.set_item("position_range_m", p.position_range_m)?;
            ("scripted", d.into_any())
        }
    };
    let d = PyDict::new(py);
    d.set_item("law", law)?;
    d.update(inner.cast::<pyo3::types::PyMapping>()?)?;
    Ok(d.into_any())
}
