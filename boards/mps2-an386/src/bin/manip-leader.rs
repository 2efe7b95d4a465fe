//! Scenario B's leader image: impedance control (3.10)–(3.14) on its on-board trajectory.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use tacit_controllers::manip::one_d::ManipLeader;

#[entry]
fn main() -> ! {
    tacit_firmware::run("manip-leader", ManipLeader::new())
}
