//! Scenario B in one task coordinate with N robots: one leader and N − 1 followers rigidly holding
//! one object, no messages between them (`docs/n-followers.md`).
//!
//! The plant is B1's rigid closed chain with N bodies: every body shares the object's acceleration,
//! each substep solves the constrained dynamics for it and for the N grasp forces, and each wrist
//! reports its grasp force at the sample, under the command held over the last period. The
//! two-robot `pair::ManipSim` (B1) runs on this plant, so B1 and an N = 2 team are one code path.

mod family;
mod metrics;
mod run;
mod scenario;
mod sim;

pub use metrics::*;
pub use run::*;
pub use scenario::*;
pub use sim::*;

/// The N-robot team's trace kind (B4/B5): B1's columns, each follower's numbered.
pub const TEAM_TRACE: crate::output::columns::TraceKind =
    crate::output::columns::TraceKind { name: KIND, columns: crate::one_d::columns::column };

use crate::input::{invalid, ScenarioError, SimSection};
use crate::link::faults::{Counts, FaultCounts, Faults};
use crate::link::LinkKind;
use crate::link::{LinkError, RobotLink};
use crate::one_d::input::{EstimatorToml, LeaderToml, ManipInitial};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tacit_controllers::manip::one_d::{
    error_factor, Estimator, ImpedanceParams, Integration, ManipCommand, ManipFollower, ManipFollowerParams,
    ManipLeader, ManipLeaderParams, TeamParams,
};
use tacit_controllers::{flags, Configure, Mode, Reply};
