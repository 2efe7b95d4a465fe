//! The follower's image: force/torque control (2.25)–(2.26), nothing of the leader's.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use tacit_controllers::Follower;

#[entry]
fn main() -> ! {
    tacit_firmware::run("follower", Follower::new())
}
