//! Scenario A: two unicycle robots carrying a bar through a compliant contact. The follower feels
//! the bar's force and torque ([`follower`]); the leader knows the goal ([`leader`]), on the chained
//! form of [`chained`].

pub mod chained;
pub mod follower;
pub mod leader;

use crate::protocol::status::Command;
use crate::protocol::wire::{FromRobot, ToRobot};
use follower::{FollowerParams, FollowerSensors};
use leader::{LeaderParams, LeaderSensors};

/// Host → follower. The follower's sensor type has no field that could carry leader information.
pub type ToFollower = ToRobot<FollowerParams, FollowerSensors>;
/// Host → leader.
pub type ToLeader = ToRobot<LeaderParams, LeaderSensors>;
/// Robot → host for Scenario A's robots.
pub type FromMobile = FromRobot<Command>;
