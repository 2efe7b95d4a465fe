//! Scenario B2's and B3's arms from Python: joint vectors in as lists or arrays, NumPy arrays out.

use crate::params::{configure, params_from};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use tacit_controllers::manip::arms::{
    ArmCommand, ArmFollowerParams, ArmLeaderParams, ArmSensors, TransportFollower, TransportLeader,
};
use tacit_controllers::Controller;

/// A vector of exactly `n` floats from Python (a list, tuple or 1-D array), named `what` in the error.
fn floats<const K: usize>(what: &str, v: Vec<f64>) -> PyResult<nalgebra::SVector<f32, K>> {
    if v.len() != K {
        return Err(PyValueError::new_err(format!("{what}: {} values given; it takes {K}", v.len())));
    }
    Ok(nalgebra::SVector::<f32, K>::from_iterator(v.into_iter().map(|x| x as f32)))
}

/// An f32 vector as a float64 NumPy array.
fn array<'py, const K: usize>(py: Python<'py>, v: &nalgebra::SVector<f32, K>) -> Bound<'py, numpy::PyArray1<f64>> {
    numpy::PyArray1::from_iter(py, v.iter().map(|&x| x as f64))
}

/// The B2 (R = 3 task coordinates, N = 6 joints) and B3 (6, 9) arms share one shape: dict params,
/// (q, q̇, wrench) in, joint torques out.
macro_rules! arm_classes {
    ($cmd:ident, $cmd_name:literal, $r:literal, $n:literal, $(($py:ident, $name:literal, $ctrl:ident, $params:ident, $doc:literal)),+) => {
        /// An arm's command: joint torques, the task force U_i and the desired object pose, and the status.
        #[pyclass(module = "tacit._tacit", name = $cmd_name, frozen)]
        #[derive(Clone, Copy, Debug)]
        pub(super) struct $cmd(ArmCommand<$r, $n>);

        super::commands::command_methods!($cmd, margin = "Follower: 1 − max |ξ_j|, ≤ 0 outside its funnels; leader: 1.",
            repr = |c| format!("{}(mode={:?}, flags={:?})", $cmd_name, c.mode(), c.flag_names()), {
            /// τ_i, one per joint (N or N·m).
            #[getter]
            fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
                array(py, &self.0.torque)
            }
            /// U_i of (3.10), one per task coordinate.
            #[getter]
            fn task_force<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
                array(py, &self.0.task_force)
            }
            /// The leader's desired object pose p_dl, or the follower's estimate p_df.
            #[getter]
            fn desired<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
                array(py, &self.0.desired)
            }
            /// The object mass compensated with (kg): the leader's estimate M̂_o, the follower's
            /// configured mass, 0 when idle.
            #[getter]
            fn object_mass_kg(&self) -> f64 {
                self.0.object_mass_kg as f64
            }
        });

        $(
            #[doc = $doc]
            #[pyclass(module = "tacit._tacit", name = $name)]
            #[derive(Debug, Default)]
            pub(super) struct $py {
                c: $ctrl<$r, $n>,
                configured: bool,
                tick: u32,
            }

            #[pymethods]
            impl $py {
                #[new]
                fn new() -> Self {
                    Self::default()
                }

                /// Validates and applies `params` (as `Scenario.leader_params` / `follower_params` of
                /// the file give them); raises `ConfigError` on a refusal. Resets the clock.
                #[pyo3(signature = (control_rate_hz, params, hold_ticks = 20))]
                fn configure(&mut self, control_rate_hz: f64, params: &Bound<'_, PyAny>, hold_ticks: u16) -> PyResult<()> {
                    let p: $params<$r, $n> = params_from(params)?;
                    configure(&mut self.c, control_rate_hz, hold_ticks, p)?;
                    self.configured = true;
                    self.tick = 0;
                    Ok(())
                }

                /// One control period: the joint positions and velocities and the wrist wrench (in
                /// world axes) in, the command out. A wrong length raises `ValueError`.
                fn step(&mut self, q: Vec<f64>, qd: Vec<f64>, wrench: Vec<f64>) -> PyResult<$cmd> {
                    let s = ArmSensors::<$r, $n> { q: floats("q", q)?, qd: floats("qd", qd)?, wrench: floats("wrench", wrench)? };
                    let c = self.c.step(&s);
                    if self.configured {
                        self.tick = self.tick.saturating_add(1);
                    }
                    Ok($cmd(c))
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
        )+
    };
}

arm_classes!(
    PyPlanarCommand,
    "PlanarArmCommand",
    3,
    6,
    (
        PyPlanarLeader,
        "PlanarArmLeader",
        TransportLeader,
        ArmLeaderParams,
        "Scenario B2's leader arm (3 task coordinates, 6 joints)."
    ),
    (
        PyPlanarFollower,
        "PlanarArmFollower",
        TransportFollower,
        ArmFollowerParams,
        "Scenario B2's follower arm (3 task coordinates, 6 joints)."
    )
);
arm_classes!(
    PySpatialCommand,
    "SpatialArmCommand",
    6,
    9,
    (
        PySpatialLeader,
        "SpatialArmLeader",
        TransportLeader,
        ArmLeaderParams,
        "Scenario B3's leader arm (6 task coordinates, 9 joints)."
    ),
    (
        PySpatialFollower,
        "SpatialArmFollower",
        TransportFollower,
        ArmFollowerParams,
        "Scenario B3's follower arm (6 task coordinates, 9 joints)."
    )
);
