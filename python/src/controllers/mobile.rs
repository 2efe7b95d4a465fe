//! Scenario A's unicycles from Python: the follower, and the leader with one of its four laws.

use super::commands::PyCommand;
use crate::params::{configure, leader_params_from, params_from};
use pyo3::prelude::*;
use tacit_controllers::{Controller, Follower, FollowerParams, FollowerSensors, Leader, LeaderSensors};

/// Scenario A's follower: feels the bar's force and torque, never the leader.
#[pyclass(module = "tacit._tacit", name = "Follower")]
#[derive(Debug, Default)]
pub(super) struct PyFollower {
    c: Follower,
    configured: bool,
}

#[pymethods]
impl PyFollower {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Validates and applies `params` (the `[follower]` keys); raises `ConfigError` and keeps the
    /// previous state on a refusal. Resets the clock.
    #[pyo3(signature = (control_rate_hz, params, hold_ticks = 20))]
    fn configure(&mut self, control_rate_hz: f64, params: &Bound<'_, PyAny>, hold_ticks: u16) -> PyResult<()> {
        let p: FollowerParams = params_from(params)?;
        configure(&mut self.c, control_rate_hz, hold_ticks, p)?;
        self.configured = true;
        Ok(())
    }

    /// One control period: the readings (N, N·m, m, m, rad) in, the command out. A NaN or
    /// out-of-range reading gives mode `Fault` with `SENSOR_FAULT` and a zero command.
    #[pyo3(signature = (force_n, torque_nm, odom_x_m = 0.0, odom_y_m = 0.0, odom_theta_rad = 0.0))]
    fn step(&mut self, force_n: f64, torque_nm: f64, odom_x_m: f64, odom_y_m: f64, odom_theta_rad: f64) -> PyCommand {
        PyCommand(self.c.step(&FollowerSensors {
            force_n: force_n as f32,
            torque_nm: torque_nm as f32,
            odom_x_m: odom_x_m as f32,
            odom_y_m: odom_y_m as f32,
            odom_theta_rad: odom_theta_rad as f32,
        }))
    }

    /// Steps since the last accepted `configure`.
    #[getter]
    fn tick(&self) -> u32 {
        self.c.tick()
    }

    /// Whether a configuration has been accepted.
    #[getter]
    fn configured(&self) -> bool {
        self.configured
    }
}

/// Scenario A's leader: its own pose and the bar's joint angle φ_l, one of the four laws.
#[pyclass(module = "tacit._tacit", name = "Leader")]
#[derive(Debug, Default)]
pub(super) struct PyLeader {
    c: Leader,
    configured: bool,
    tick: u32,
}

#[pymethods]
impl PyLeader {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    /// Validates and applies `params` (the `[leader]` keys with its `law`); raises `ConfigError` and
    /// keeps the previous state on a refusal. Resets the clock.
    #[pyo3(signature = (control_rate_hz, params, hold_ticks = 20))]
    fn configure(&mut self, control_rate_hz: f64, params: &Bound<'_, PyAny>, hold_ticks: u16) -> PyResult<()> {
        let p = leader_params_from(params)?;
        configure(&mut self.c, control_rate_hz, hold_ticks, p)?;
        self.configured = true;
        self.tick = 0;
        Ok(())
    }

    /// One control period: own position (m), heading (rad) and the joint angle φ_l (rad) in, the
    /// command out. A singular state gives mode `Fault` with `SINGULAR`; a NaN, `SENSOR_FAULT`.
    fn step(&mut self, x_m: f64, y_m: f64, theta_rad: f64, phi_l_rad: f64) -> PyCommand {
        let s = LeaderSensors {
            x_m: x_m as f32,
            y_m: y_m as f32,
            theta_rad: theta_rad as f32,
            phi_l_rad: phi_l_rad as f32,
        };
        let c = self.c.step(&s);
        if self.configured {
            self.tick = self.tick.saturating_add(1);
        }
        PyCommand(c)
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
