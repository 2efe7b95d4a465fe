//! Scenario B3's follower image: the same spatial arm model and impedance law, with the trajectory
//! estimator (3.18)–(3.19) in six coordinates in place of the leader's path.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use tacit_controllers::manip::arms::SpatialFollower;

#[entry]
fn main() -> ! {
    tacit_firmware::run("arm6-follower", SpatialFollower::new())
}
