//! The mps2-an386 board (QEMU's Cortex-M4F) for the tacit firmware core: start-up, the CMSDK UART,
//! the CMSDK watchdog on the NMI, the enable line on the FPGA LED, SysTick instruction counting,
//! stack painting, and logs over semihosting (plain text, or defmt frames with the `defmt` feature).
//!
//! Everything that decides anything lives in `tacit-firmware-core` (the loop, the enable and
//! watchdog policies) and `tacit-controllers` (the laws, the endpoint); this crate only hands the
//! core the board's parts and prints its notes.
#![no_std]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod actuator;
pub mod stack;
pub mod timing;
pub mod uart;
pub mod watchdog;

use core::panic::PanicInfo;
use cortex_m_rt::{exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hprintln};
use serde::de::DeserializeOwned;
use tacit_controllers::Controller;
use tacit_firmware_core::{mode_name, Core, Cycles, Log, Note};

#[cfg(feature = "defmt")]
use defmt_semihosting as _;

/// A log line: plain text over semihosting, or a defmt frame with the `defmt` feature.
#[macro_export]
macro_rules! log {
    ($fmt:literal $(, $arg:expr)* $(,)?) => {{
        #[cfg(feature = "defmt")]
        {
            ::defmt::info!($fmt $(, $arg)*);
        }
        #[cfg(not(feature = "defmt"))]
        {
            ::cortex_m_semihosting::hprintln!($fmt $(, $arg)*);
        }
    }};
}

/// SysTick as the core's cycle counter (instruction counts under `-icount`).
#[derive(Clone, Copy, Debug)]
pub struct SysTick;

impl Cycles for SysTick {
    #[inline(always)]
    fn now(&self) -> u32 {
        timing::now()
    }
    #[inline(always)]
    fn elapsed(&self, start: u32, end: u32) -> u32 {
        timing::elapsed(start, end)
    }
}

/// The core's notes as log lines; under `bench`, the per-tick counts and the stack high-water mark.
#[derive(Debug)]
pub struct Semihosting;

impl Log for Semihosting {
    fn note(&mut self, note: Note) {
        match note {
            Note::Configured => log!("configured; ready"),
            Note::Refused(e) => log!("configuration refused: {}", e),
            Note::Identified { protocol, schema } => log!("hello: protocol {}, schema {:#010x}", protocol, schema),
            Note::Rejected { count, error } => log!("frame rejected ({} so far): {}", count, error),
            Note::WatchdogFired { timeout_ms, line_was_high: true } => {
                log!("watchdog: no control tick for {} ms; outputs came back on before this tick", timeout_ms)
            }
            Note::WatchdogFired { timeout_ms, line_was_high: false } => {
                log!("watchdog: no control tick for {} ms; outputs were off until this one", timeout_ms)
            }
            Note::Holding => log!("no sensor frame this tick: holding the last one"),
            Note::LinkLost => log!("no sensor frame for too long: braking"),
            Note::Mode { from, to } => log!("mode: {} -> {}", mode_name(from), mode_name(to)),
            Note::Ticked { step, work, count } => {
                if cfg!(feature = "bench") {
                    hprintln!("B {} {}", step, work);
                    if count % 1000 == 0 {
                        hprintln!("S {} {}", stack::high_water(), stack::static_ram());
                    }
                }
            }
        }
    }
}

/// The lockstep image: the core on this board's parts, clocked by the host's `Tick` frames.
pub fn run<C>(role: &'static str, ctrl: C) -> !
where
    C: Controller,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: serde::Serialize,
{
    stack::paint();
    let Some(cp) = cortex_m::Peripherals::take() else { fatal("core peripherals already taken") };
    timing::start(cp.SYST);
    let overhead = SysTick.elapsed(SysTick.now(), SysTick.now());
    // SAFETY: UART0 of mps2-an386, driven only from here.
    let uart = unsafe { uart::Uart::new(uart::UART0_BASE) };
    // SAFETY: the FPGA I/O LED register of mps2-an386, driven only from here.
    let enable = unsafe { actuator::EnableLine::new() };
    let core = Core::new(ctrl, enable, watchdog::Cmsdk::new(), SysTick, Semihosting);
    log!("tacit-firmware {}: up; waiting for a Configure frame", role);
    if cfg!(feature = "bench") {
        hprintln!("C {}", overhead);
    }
    core.run_lockstep(uart)
}

fn fatal(why: &str) -> ! {
    hprintln!("tacit-firmware: fatal: {}", why);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Reports the panic over semihosting and exits QEMU with a failure status.
#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    hprintln!("tacit-firmware: panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// A fault is reported and ends the run; it never hangs silently.
#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    hprintln!("tacit-firmware: hard fault at pc {:#010x}", ef.pc());
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
