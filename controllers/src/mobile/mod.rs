//! Scenario A: two unicycle robots carrying a bar through a compliant contact. The follower feels
//! the bar's force and torque ([`follower`]); the leader knows the goal ([`leader`]), on the chained
//! form of [`chained`].

pub mod chained;
pub mod follower;
pub mod leader;
pub mod shaping;

use crate::protocol::status::Command;
use crate::protocol::wire::{FromRobot, ToRobot};
use follower::{FollowerParams, FollowerSensors};
use leader::{LeaderParams, LeaderSensors};

/// The largest |angle| a Scenario A image accepts from its sensors (the leader's θ_l and φ_l, the
/// follower's odometry heading), in radians: beyond it the reading is a sensor fault (zero command,
/// `SENSOR_FAULT`), as a position beyond `position_range_m` is.
///
/// 4096 rad is 652 turns, room for any unwrapped heading a robot's odometry accumulates, and it is
/// where an f32 angle still resolves 2⁻¹² rad (0.014°) and [`crate::math::sincos`] stays on its
/// accurate fast path (|x| ≤ 8192). A reading of 10³⁰ rad says nothing about the heading (f32
/// spacing there is 7·10²² rad), yet the leader used to run its law on it.
pub const ANGLE_RANGE_RAD: f32 = 4096.0;

/// Host → follower. The follower's sensor type has no field that could carry leader information.
pub type ToFollower = ToRobot<FollowerParams, FollowerSensors>;
/// Host → leader.
pub type ToLeader = ToRobot<LeaderParams, LeaderSensors>;
/// Robot → host for Scenario A's robots.
pub type FromMobile = FromRobot<Command>;
