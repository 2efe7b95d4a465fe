//! Scenario B's follower image: impedance control with the trajectory estimator (3.18)–(3.19).
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use tacit_controllers::manip::one_d::ManipFollower;

#[entry]
fn main() -> ! {
    tacit_firmware::run("manip-follower", ManipFollower::new())
}
