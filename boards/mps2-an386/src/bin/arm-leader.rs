//! Scenario B2's leader image: a holonomic base with a 3-link planar arm, impedance control with
//! load sharing (3.6)–(3.14), its own M(q), C(q, q̇)q̇, G(q) and J(q) from the DH table in its
//! Configure frame, and the on-board waypoint / potential-field path.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use tacit_controllers::manip::arms::PlanarLeader;

#[entry]
fn main() -> ! {
    tacit_firmware::run("arm-leader", PlanarLeader::new())
}
