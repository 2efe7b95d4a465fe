//! Placeholder for the Cortex-M4F images. The board glue (UART, start-up, logging) and the lockstep
//! main loop land with the firmware issue; the controllers it will run already build for the target
//! (`cargo xtask thumb`).
#![no_std]
#![forbid(unsafe_code)]

pub use tacit_controllers as controllers;
