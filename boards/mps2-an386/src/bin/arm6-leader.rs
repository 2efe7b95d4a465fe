//! Scenario B3's leader image: a mobile base with a 6-joint spatial arm (9 joints in all, 6 task
//! coordinates), impedance control with load sharing (3.6)–(3.14), its own M(q), C(q, q̇)q̇, G(q)
//! and J(q) from the DH table in its Configure frame, and the on-board waypoint / potential-field
//! path.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use tacit_controllers::manip::arms::SpatialLeader;

#[entry]
fn main() -> ! {
    tacit_firmware::run("arm6-leader", SpatialLeader::new())
}
