//! tacit-controllers: the leader and follower controllers of two robots that carry one object
//! together without ever exchanging a message, and the frame codec that feeds them sensor readings.
//!
//! `no_std`, no allocation, f32 throughout, all transcendental math through `libm` (or the
//! polynomial [`math::sincos`]), so host and Cortex-M4F produce the same bits.
//!
//! The modules, bottom up (each depends only on those above it):
//! - [`math`], [`config`] (the typed refusal of a `Configure`), [`ppc`] (the prescribed-performance
//!   funnel and its guarded transform);
//! - [`protocol`]: what goes over the wire and the robot side of a link ([`protocol::identity`],
//!   [`protocol::status`], [`protocol::controller`], [`protocol::wire`], [`protocol::endpoint`]);
//! - [`mobile`]: Scenario A, the unicycles carrying a bar;
//! - [`manip`]: Scenario B, the mobile manipulators carrying a rigid object.
//!
//! Laws, by thesis equation:
//! - prescribed performance, the guarded transform: [`ppc`];
//! - chained form, Astolfi's law (2.51), gains for (2.46)/(2.52): [`mobile::chained`];
//! - follower (2.25)–(2.26): [`mobile::follower`];
//! - leader, open loop (2.53)–(2.55), closed loop (2.59)–(2.66) and (2.72), trajectory tracking through
//!   (2.59)–(2.66) (De Luca, Oriolo, Samson 1998), scripted: [`mobile::leader`];
//! - Scenario B in one coordinate: impedance (3.10)–(3.14), estimator (3.18)–(3.19), N robots
//!   (`docs/n-followers.md` (N.1)–(N.8)), adaptive object mass (`docs/adaptive-mass.md` (A.1)–(A.4)):
//!   [`manip::one_d`];
//! - Scenario B in 3 or 6 coordinates, with the arm models (3.1)–(3.9) and the null space (3.6):
//!   [`manip::arms`], on the chain dynamics of [`manip::chain`] and the grasp maps of [`manip::grasp`];
//!   the leader's paths: [`manip::trajectory`].
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_debug_implementations)]

pub mod config;
pub mod manip;
pub mod math;
pub mod mobile;
pub mod ppc;
pub mod protocol;

pub use config::ConfigError;
pub use mobile::follower::{Follower, FollowerParams, FollowerSensors};
pub use mobile::leader::{
    ClosedLoopParams, Leader, LeaderParams, LeaderSensors, OpenLoopParams, ScriptedParams, TrackingParams, Turn,
};
pub use protocol::controller::{Configure, Controller, Reply};
pub use protocol::status::{flags, Command, Mode, Status};
