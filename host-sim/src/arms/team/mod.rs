//! B6: three planar mobile manipulators (B2's robot), one leader and two followers, carrying one
//! object with no messages, on the n-robot closed chain of [`crate::arms::closed_chain`]
//! (`ClosedChain<3, 6, 3>`). Each robot knows its own grasp, the object model, its own share and
//! internal-wrench set point, and, off-line, n and the leader's share c_l (the followers' κ):
//! docs/n-followers.md §7.
//!
//! The claims: every follower's estimator funnel; the object's tracking; the realised load shares,
//! measured from the grasp wrenches; the internal wrench at its set point.

mod claims;
mod metrics;
mod scenario;
mod sim;
mod trace;

pub use claims::*;
pub use metrics::*;
pub use scenario::*;
pub use sim::*;
pub use trace::*;

use super::*;

/// The `kind` of a B6 file.
pub const TEAM_KIND: &str = "manipulator-planar-team";
/// How many robots B6's plant holds: one leader and two followers.
pub const TEAM_ROBOTS: usize = 3;
const K: usize = TEAM_ROBOTS;
