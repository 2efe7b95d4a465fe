//! A scenario's controller tables as Python values: its `[leader]` and `[follower]` as their
//! controllers' `configure` takes them, and the arms' initial joints.

use super::Any;
use crate::params::leader_dict;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The arms' initial joint positions and velocities, by robot (B2 and B3 files).
pub(crate) fn initial_joints<'py>(py: Python<'py>, sc: &Any) -> PyResult<Bound<'py, PyAny>> {
    fn robots<'py, const N: usize>(
        py: Python<'py>,
        s: &tacit_sim::arms::closed_chain::ChainState<N>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let d = PyDict::new(py);
        for (i, who) in ["leader", "follower"].into_iter().enumerate() {
            let r = PyDict::new(py);
            r.set_item("q", s.q[i].iter().copied().collect::<Vec<f64>>())?;
            r.set_item("qd", s.qd[i].iter().copied().collect::<Vec<f64>>())?;
            d.set_item(who, r)?;
        }
        Ok(d.into_any())
    }
    match sc {
        Any::Planar(s) => robots(py, &s.initial),
        Any::Spatial(s) => robots(py, &s.initial),
        _ => Err(PyValueError::new_err(
            "initial_joints: only manipulator-planar and manipulator-spatial files have arms",
        )),
    }
}

/// The `[follower]` table of a Scenario A, B1, B2 or B3 scenario, as its controller's `configure` takes it.
pub(crate) fn follower_params<'py>(py: Python<'py>, sc: &Any) -> PyResult<Bound<'py, PyAny>> {
    let v = match sc {
        Any::Mobile(s) => pythonize::pythonize(py, &s.follower),
        Any::Pair(s) => pythonize::pythonize(py, &s.follower),
        Any::Planar(s) => pythonize::pythonize(py, &s.follower),
        Any::Spatial(s) => pythonize::pythonize(py, &s.follower),
        Any::Team(_) | Any::TeamArms(_) => {
            return Err(PyValueError::new_err("follower_params: a team file has one per follower"))
        }
    };
    v.map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The `[leader]` table of a Scenario A, B1, B2 or B3 scenario, as its controller's `configure` takes it.
pub(crate) fn leader_params<'py>(py: Python<'py>, sc: &Any) -> PyResult<Bound<'py, PyAny>> {
    let v = match sc {
        Any::Mobile(s) => return leader_dict(py, &s.leader),
        Any::Pair(s) => pythonize::pythonize(py, &s.leader),
        Any::Planar(s) => pythonize::pythonize(py, &s.leader),
        Any::Spatial(s) => pythonize::pythonize(py, &s.leader),
        Any::Team(_) | Any::TeamArms(_) => {
            return Err(PyValueError::new_err("leader_params: the team's controllers are not exposed"))
        }
    };
    v.map_err(|e| PyValueError::new_err(e.to_string()))
}
