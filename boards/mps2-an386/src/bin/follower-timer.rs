//! The follower, timer-driven: its control period is timer 0's interrupt, not the host's `Tick`.
#![no_std]
#![no_main]

tacit_firmware::timer_image!("follower", tacit_controllers::Follower);
