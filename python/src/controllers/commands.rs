//! What the controllers answer, as Python sees it: the unicycle's and the B1 manipulator's commands,
//! and the status word every command carries (mode, flags by name, funnel margin).

use pyo3::prelude::*;
use tacit_controllers::manip::one_d::ManipCommand;
use tacit_controllers::{flags, Command, Status};

/// Every flag bit by its name, as `tacit_controllers::flags` spells it, `OVERRUN` (bit 12, set by
/// the timer-driven images only, never by an in-process controller) included, so that a status word
/// read from a `free-run` trace can be named.
pub(super) fn flag_table() -> impl Iterator<Item = &'static (&'static str, u16)> {
    flags::ALL.iter()
}

/// The status word a command carries: mode, flags and funnel margin.
#[derive(Clone, Copy, Debug)]
pub(super) struct StatusOut(pub(super) Status);

impl StatusOut {
    pub(super) fn flag_names(&self) -> Vec<&'static str> {
        flag_table().filter(|(_, b)| self.0.flags & b != 0).map(|(n, _)| *n).collect()
    }
}

/// A unicycle's command (Scenario A): forward speed, turn rate, status.
#[pyclass(module = "tacit._tacit", name = "Command", frozen)]
#[derive(Clone, Copy, Debug)]
pub(super) struct PyCommand(pub(super) Command);

/// The `#[pymethods]` of a command class: its own getters (`own`), then the status getters every
/// command carries (mode, flags, their names, the funnel margin described by `margin`, the status
/// word) and its `__repr__` (`repr`, of `self` bound to the name given).
macro_rules! command_methods {
    ($ty:ident, margin = $margin:literal, repr = |$me:ident| $repr:expr, { $($own:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($own)*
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
                $crate::controllers::commands::StatusOut(self.0.status).flag_names()
            }
            #[doc = $margin]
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
                let $me = self;
                $repr
            }
        }
    };
}
pub(super) use command_methods;

command_methods!(
    PyCommand,
    margin = "Follower: 1 − max(|ξ_f|, |ξ_τ|), ≤ 0 outside its funnels; leaders: 1.",
    repr = |c| format!(
        "Command(u_mps={}, r_radps={}, mode={:?}, flags={:?})",
        c.0.u_mps,
        c.0.r_radps,
        c.mode(),
        c.flag_names()
    ),
    {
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
    }
);

/// A manipulator's command (Scenario B1): task-space force, desired position, object mass, status.
#[pyclass(module = "tacit._tacit", name = "ManipCommand", frozen)]
#[derive(Clone, Copy, Debug)]
pub(super) struct PyManipCommand(pub(super) ManipCommand);

command_methods!(
    PyManipCommand,
    margin = "Follower: 1 − |ξ|, ≤ 0 outside its funnel; leader: 1.",
    repr = |c| format!(
        "ManipCommand(force_n={}, desired_m={}, mode={:?}, flags={:?})",
        c.0.force_n,
        c.0.desired_m,
        c.mode(),
        c.flag_names()
    ),
    {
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
    }
);
