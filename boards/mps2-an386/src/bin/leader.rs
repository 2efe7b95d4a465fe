//! The leader's image: the law (open loop, closed loop or scripted) is chosen by its Configure frame.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use tacit_controllers::Leader;

#[entry]
fn main() -> ! {
    tacit_firmware::run("leader", Leader::new())
}
