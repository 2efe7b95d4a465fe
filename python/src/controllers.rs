//! The controllers from Python: configure once, then one `step` per control period, as a robot's own
//! loop calls them (controllers/src/lib.rs, "Getting started"). The same f32 code the firmware runs:
//! Python floats are rounded to f32 on the way in (as the simulator's sensor models do), and the
//! commands come back as the f32 values widened to float.

use crate::scenario::Any;
use crate::ConfigError;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Deserialize;
use tacit_controllers::manip::arms::{
    ArmCommand, ArmFollowerParams, ArmLeaderParams, ArmSensors, TransportFollower, TransportLeader,
};
use tacit_controllers::manip::one_d::{
    ManipCommand, ManipFollower, ManipFollowerParams, ManipLeader, ManipLeaderParams, ManipSensors,
};
use tacit_controllers::mobile::leader::MAX_TURNS;
use tacit_controllers::{
    flags, ClosedLoopParams, Command, Configure, Controller, Follower, FollowerParams, FollowerSensors, Leader,
    LeaderParams, LeaderSensors, Mode, OpenLoopParams, ScriptedParams, Status, TrackingParams, Turn,
};

/// Every flag bit by its name, as `tacit_controllers::flags` spells it. `OVERRUN` (bit 12, set by
/// timer-driven images only, never by an in-process controller) has never been in `tacit.FLAGS`:
/// left out so that the package's tables stay as they were.
fn flag_table() -> impl Iterator<Item = &'static (&'static str, u16)> {
    flags::ALL.iter().filter(|(_, b)| *b != flags::OVERRUN)
}

/// A controller's refusal as the Python `ConfigError`, with `param` (None: the dict's shape was wrong).
fn config_err(message: String, param: Option<&str>) -> PyErr {
    let err = ConfigError::new_err(message);
    Python::attach(|py| {
        // As in `scenario_err`: the message is what matters.
        let _ = err.value(py).setattr("param", param);
    });
    err
}

/// `params` (a dict with the scenario file's keys) read as `P`; an unknown key or a value of the wrong
/// type is named in `param`, a missing key only in the message.
fn params_from<P: for<'de> Deserialize<'de>>(params: &Bound<'_, PyAny>) -> PyResult<P> {
    let mut de = pythonize::Depythonizer::from_object(params);
    serde_path_to_error::deserialize(&mut de).map_err(|e| match e.path().to_string().as_str() {
        "." => config_err(format!("params: {}", e.inner()), None),
        key => config_err(format!("params: `{key}`: {}", e.inner()), Some(key)),
    })
}

/// The `Configure` a controller gets, refusing a rate that is no f32 ([`Controller::configure`]
/// checks the range).
fn configure<C: Controller>(c: &mut C, control_rate_hz: f64, hold_ticks: u16, params: C::Params) -> PyResult<()> {
    let cfg = Configure { control_rate_hz: control_rate_hz as f32, hold_ticks, params };
    c.configure(&cfg).map_err(|e| config_err(e.to_string(), Some(e.param)))
}

/// The status word a command carries: mode, flags and funnel margin.
#[derive(Clone, Copy, Debug)]
struct StatusOut(Status);

impl StatusOut {
    fn flag_names(&self) -> Vec<&'static str> {
        flag_table().filter(|(_, b)| self.0.flags & b != 0).map(|(n, _)| *n).collect()
    }
}

/// A unicycle's command (Scenario A): forward speed, turn rate, status.
#[pyclass(module = "tacit._tacit", name = "Command", frozen)]
#[derive(Clone, Copy, Debug)]
struct PyCommand(Command);

#[pymethods]
impl PyCommand {
    /// Forward speed u (m/s).
    #[getter]
    fn u_mps(&self) -> f64 {
        self.0.u_mps as f64
    }
    /// Turn rate r (rad/s).
    #[getter]
    fn r_radps(&self) -> f64 {
        self.0.r_radps as f64
    }
    /// The mode's name: `Running`, `Stopped`, `Fault`, `Unconfigured` (actuators on only while `Running`).
    #[getter]
    fn mode(&self) -> &'static str {
        self.0.status.mode.name()
    }
    /// The flag bits (see `tacit.FLAGS`).
    #[getter]
    fn flags(&self) -> u16 {
        self.0.status.flags
    }
    /// The names of the flags set.
    #[getter]
    fn flag_names(&self) -> Vec<&'static str> {
        StatusOut(self.0.status).flag_names()
    }
    /// Follower: 1 − max(|ξ_f|, |ξ_τ|), ≤ 0 outside its funnels; leaders: 1.
    #[getter]
    fn funnel_margin(&self) -> f64 {
        self.0.status.funnel_margin as f64
    }
    /// `mode << 16 | flags`, as the trace's `status_l` / `status_f` columns hold it.
    #[getter]
    fn status_word(&self) -> u32 {
        self.0.status.word()
    }
    fn __repr__(&self) -> String {
        format!(
            "Command(u_mps={}, r_radps={}, mode={:?}, flags={:?})",
            self.0.u_mps,
            self.0.r_radps,
            self.mode(),
            self.flag_names()
        )
    }
}

/// A manipulator's command (Scenario B1): task-space force, desired position, object mass, status.
#[pyclass(module = "tacit._tacit", name = "ManipCommand", frozen)]
#[derive(Clone, Copy, Debug)]
struct PyManipCommand(ManipCommand);

#[pymethods]
impl PyManipCommand {
    /// U_i (N).
    #[getter]
    fn force_n(&self) -> f64 {
        self.0.force_n as f64
    }
    /// The leader's desired position p_dl, or the follower's estimate p_df (m).
    #[getter]
    fn desired_m(&self) -> f64 {
        self.0.desired_m as f64
    }
    /// The object mass compensated with (kg).
    #[getter]
    fn object_mass_kg(&self) -> f64 {
        self.0.object_mass_kg as f64
    }
    /// The mode's name.
    #[getter]
    fn mode(&self) -> &'static str {
        self.0.status.mode.name()
    }
    /// The flag bits (see `tacit.FLAGS`).
    #[getter]
    fn flags(&self) -> u16 {
        self.0.status.flags
    }
    /// The names of the flags set.
    #[getter]
    fn flag_names(&self) -> Vec<&'static str> {
        StatusOut(self.0.status).flag_names()
    }
    /// Follower: 1 − |ξ|, ≤ 0 outside its funnel; leader: 1.
    #[getter]
    fn funnel_margin(&self) -> f64 {
        self.0.status.funnel_margin as f64
    }
    /// `mode << 16 | flags`.
    #[getter]
    fn status_word(&self) -> u32 {
        self.0.status.word()
    }
    fn __repr__(&self) -> String {
        format!(
            "ManipCommand(force_n={}, desired_m={}, mode={:?}, flags={:?})",
            self.0.force_n,
            self.0.desired_m,
            self.mode(),
            self.flag_names()
        )
    }
}

/// Scenario A's follower: feels the bar's force and torque, never the leader.
#[pyclass(module = "tacit._tacit", name = "Follower")]
#[derive(Debug, Default)]
struct PyFollower {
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

/// `[leader] law = "scripted"` as a dict gives it: the turns as a list.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScriptedDict {
    speed_mps: f32,
    #[serde(default)]
    turns: Vec<Turn>,
    position_range_m: f32,
}

/// The laws a leader's `law` key names.
const LAWS: [&str; 4] = ["open-loop", "closed-loop", "scripted", "tracking"];

/// A `[leader]` dict (with its `law`) as [`LeaderParams`].
fn leader_params_from(params: &Bound<'_, PyAny>) -> PyResult<LeaderParams> {
    let dict = params.cast::<PyDict>().map_err(|_| config_err("params: expected a dict".into(), None))?.copy()?;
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
            })
        }
        other => {
            return Err(config_err(format!("`law` is `{other}`; it must be one of {}", LAWS.join(", ")), Some("law")))
        }
    })
}

/// [`LeaderParams`] as the dict [`leader_params_from`] reads.
fn leader_dict<'py>(py: Python<'py>, p: &LeaderParams) -> PyResult<Bound<'py, PyAny>> {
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

/// Scenario A's leader: its own pose and the bar's joint angle φ_l, one of the four laws.
#[pyclass(module = "tacit._tacit", name = "Leader")]
#[derive(Debug, Default)]
struct PyLeader {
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

/// The Scenario B1 pair share one shape: dict params, (position, velocity, force) in, a
/// [`ManipCommand`] out.
macro_rules! manip_class {
    ($py:ident, $name:literal, $ctrl:ty, $params:ty, $doc:literal) => {
        #[doc = $doc]
        #[pyclass(module = "tacit._tacit", name = $name)]
        #[derive(Debug, Default)]
        struct $py {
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
        struct $cmd(ArmCommand<$r, $n>);

        #[pymethods]
        impl $cmd {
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
            /// The mode's name.
            #[getter]
            fn mode(&self) -> &'static str {
                self.0.status.mode.name()
            }
            /// The flag bits (see `tacit.FLAGS`).
            #[getter]
            fn flags(&self) -> u16 {
                self.0.status.flags
            }
            /// The names of the flags set.
            #[getter]
            fn flag_names(&self) -> Vec<&'static str> {
                StatusOut(self.0.status).flag_names()
            }
            /// Follower: 1 − max |ξ_j|, ≤ 0 outside its funnels; leader: 1.
            #[getter]
            fn funnel_margin(&self) -> f64 {
                self.0.status.funnel_margin as f64
            }
            /// `mode << 16 | flags`.
            #[getter]
            fn status_word(&self) -> u32 {
                self.0.status.word()
            }
            fn __repr__(&self) -> String {
                format!("{}(mode={:?}, flags={:?})", $cmd_name, self.mode(), self.flag_names())
            }
        }

        $(
            #[doc = $doc]
            #[pyclass(module = "tacit._tacit", name = $name)]
            #[derive(Debug, Default)]
            struct $py {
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
