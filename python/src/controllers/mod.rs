//! The controllers from Python: configure once, then one `step` per control period, as a robot's own
//! loop calls them (controllers/src/lib.rs, "Getting started"). The same f32 code the firmware runs:
//! Python floats are rounded to f32 on the way in (as the simulator's sensor models do), and the
//! commands come back as the f32 values widened to float.
//!
//! - [`commands`]: the commands and the status word they carry;
//! - [`mobile`]: Scenario A's leader and follower;
//! - [`one_d`]: Scenario B1's pair;
//! - [`arms`]: Scenario B2's and B3's arms.

mod arms;
mod commands;
mod mobile;
mod one_d;

use arms::{PyPlanarCommand, PyPlanarFollower, PyPlanarLeader, PySpatialCommand, PySpatialFollower, PySpatialLeader};
use commands::{flag_table, PyCommand, PyManipCommand};
use mobile::{PyFollower, PyLeader};
use one_d::{PyManipFollower, PyManipLeader};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tacit_controllers::Mode;

/// Adds the controllers, their commands, and the `FLAGS` and `MODES` tables.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCommand>()?;
    m.add_class::<PyManipCommand>()?;
    m.add_class::<PyFollower>()?;
    m.add_class::<PyLeader>()?;
    m.add_class::<PyManipLeader>()?;
    m.add_class::<PyManipFollower>()?;
    m.add_class::<PyPlanarCommand>()?;
    m.add_class::<PyPlanarLeader>()?;
    m.add_class::<PyPlanarFollower>()?;
    m.add_class::<PySpatialCommand>()?;
    m.add_class::<PySpatialLeader>()?;
    m.add_class::<PySpatialFollower>()?;
    let f = PyDict::new(m.py());
    for &(n, b) in flag_table() {
        f.set_item(n, b)?;
    }
    m.add("FLAGS", f)?;
    let md = PyDict::new(m.py());
    for mode in Mode::ALL {
        md.set_item(mode.name(), mode as u8)?;
    }
    m.add("MODES", md)?;
    Ok(())
}
