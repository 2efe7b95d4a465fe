//! Scenario B2's follower image: the same arm model and impedance law, with the trajectory
//! estimator (3.18)–(3.19) in three coordinates in place of the leader's path.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use tacit_controllers::manip::arms::PlanarFollower;

#[entry]
fn main() -> ! {
    tacit_firmware::run("arm-follower", PlanarFollower::new())
}
