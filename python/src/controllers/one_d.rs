//! Scenario B1's manipulator pair from Python: one coordinate, (position, velocity, force) in.

use super::commands::PyManipCommand;
use crate::params::{configure, params_from};
use pyo3::prelude::*;
use tacit_controllers::manip::one_d::{
    ManipFollower, ManipFollowerParams, ManipLeader, ManipLeaderParams, ManipSensors,
};
use tacit_controllers::Controller;

/// The Scenario B1 pair share one shape: dict params, (position, velocity, force) in, a
/// [`ManipCommand`] out.
macro_rules! manip_class {
    ($py:ident, $name:literal, $ctrl:ty, $params:ty, $doc:literal) => {
        #[doc = $doc]
        #[pyclass(module = "tacit._tacit", name = $name)]
        #[derive(Debug, Default)]
        pub(super) struct $py {
            c: $ctrl,
            configured: bool,
            tick: u32,
        }

        #[pymethods]
        impl $py {
            #[new]
            fn new() -> Self {
                Self::default()
            }

            /// Validates and applies `params` (as `Scenario.leader_params` / `follower_params` of a
            /// `manipulator-1d` file give them); raises `ConfigError` on a refusal. Resets the clock.
            #[pyo3(signature = (control_rate_hz, params, hold_ticks = 20))]
            fn configure(&mut self, control_rate_hz: f64, params: &Bound<'_, PyAny>, hold_ticks: u16) -> PyResult<()> {
                let p: $params = params_from(params)?;
                configure(&mut self.c, control_rate_hz, hold_ticks, p)?;
                self.configured = true;
                self.tick = 0;
                Ok(())
            }

            /// One control period: own end-effector position (m), velocity (m/s) and wrist force (N)
            /// in, the command out.
            fn step(&mut self, position_m: f64, velocity_mps: f64, force_n: f64) -> PyManipCommand {
                let s = ManipSensors {
                    position_m: position_m as f32,
                    velocity_mps: velocity_mps as f32,
                    force_n: force_n as f32,
                };
                let c = self.c.step(&s);
                if self.configured {
                    self.tick = self.tick.saturating_add(1);
                }
                PyManipCommand(c)
            }

            /// Steps since the last accepted `configure`.
            #[getter]
            fn tick(&self) -> u32 {
                self.tick
            }

            /// Whether a configuration has been accepted.
            #[getter]
            fn configured(&self) -> bool {
                self.configured
            }
        }
    };
}

manip_class!(
    PyManipLeader,
    "ManipLeader",
    ManipLeader,
    ManipLeaderParams,
    "Scenario B1's leader: impedance control along its own trajectory."
);
manip_class!(
    PyManipFollower,
    "ManipFollower",
    ManipFollower,
    ManipFollowerParams,
    "Scenario B1's follower: estimates the leader's desired position from its own force."
);
