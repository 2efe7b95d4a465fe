//! What an image is, below the codec and the controllers that both name it: its role, its task
//! shape, its [`Identity`] (the answer to `Hello`) and the schema hashes of the shipped images.

use serde::{Deserialize, Serialize};

/// Which robot an image controls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Role {
    /// Tag 0: the robot that knows the goal.
    Leader,
    /// Tag 1: the robot that feels its way.
    Follower,
}

/// The task shape an image's messages are for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Task {
    /// Tag 0: Scenario A, unicycles carrying a bar.
    Mobile,
    /// Tag 1: Scenario B in one coordinate (B1, B4, B5).
    Coordinate,
    /// Tag 2: Scenario B planar, 3-DOF task, 6-joint robots (B2).
    Planar,
    /// Tag 3: Scenario B spatial, 6-DOF task, 9-joint robots (B3).
    Spatial,
}

/// What an image is: the answer to `Hello`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Identity {
    /// The wire protocol's version, `wire::PROTOCOL_VERSION`.
    pub protocol: u16,
    /// Which robot it controls.
    pub role: Role,
    /// The task shape of its messages.
    pub task: Task,
    /// FNV-1a (32-bit) of the image's message schema text (`docs/protocol-schema/`): two sides agree
    /// on every byte layout exactly when their hashes agree.
    pub schema: u32,
    /// The largest frame payload it accepts (`wire::MAX_PAYLOAD`).
    pub max_payload: u16,
}

/// The schema hashes of the shipped controllers: FNV-1a of the schema texts in
/// `docs/protocol-schema/`, which `tests/tests/protocol_schema.rs` derives from the message types (a change
/// of any field, type or order changes the text, and the test names the new hash).
pub mod schema {
    use super::{Role, Task};
    /// Scenario A leader.
    pub const MOBILE_LEADER: u32 = 0x4E67_5F2F;
    /// Scenario A follower.
    pub const MOBILE_FOLLOWER: u32 = 0x8BB1_06DD;
    /// Scenario B, one coordinate, leader.
    pub const COORDINATE_LEADER: u32 = 0x32A5_8C66;
    /// Scenario B, one coordinate, follower.
    pub const COORDINATE_FOLLOWER: u32 = 0x7542_271F;
    /// Scenario B2 (3-DOF task, 6 joints) leader.
    pub const PLANAR_LEADER: u32 = 0x0D78_6FEA;
    /// Scenario B2 follower.
    pub const PLANAR_FOLLOWER: u32 = 0xD707_846F;
    /// Scenario B3 (6-DOF task, 9 joints) leader.
    pub const SPATIAL_LEADER: u32 = 0x4935_5CDF;
    /// Scenario B3 follower.
    pub const SPATIAL_FOLLOWER: u32 = 0x01A8_7EA5;

    /// The task shape of an arm controller with an `r`-coordinate task.
    pub const fn arm_task(r: usize) -> Task {
        if r == 6 {
            Task::Spatial
        } else {
            Task::Planar
        }
    }

    /// The schema hash of an arm controller with an `r`-coordinate task and `n` joints; 0 for a
    /// shape no image ships (the hash is defined for B2's 3 × 6 and B3's 6 × 9).
    pub const fn arm(role: Role, r: usize, n: usize) -> u32 {
        match (role, r, n) {
            (Role::Leader, 3, 6) => PLANAR_LEADER,
            (Role::Follower, 3, 6) => PLANAR_FOLLOWER,
            (Role::Leader, 6, 9) => SPATIAL_LEADER,
            (Role::Follower, 6, 9) => SPATIAL_FOLLOWER,
            _ => 0,
        }
    }
}

/// FNV-1a, 32 bits (offset basis 0x811C9DC5, prime 0x01000193), over `bytes`; `const`, so that a
/// schema hash costs the firmware nothing at run time.
pub const fn fnv1a32(bytes: &[u8]) -> u32 {
    let mut h: u32 = 0x811C_9DC5;
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u32;
        h = h.wrapping_mul(0x0100_0193);
        i += 1;
    }
    h
}
