//! Board glue for the tacit controllers on QEMU's mps2-an386 (Cortex-M4F): start-up, the CMSDK
//! UART, SysTick instruction counting, stack painting, logs, and the lockstep main loop.
//!
//! Everything that decides anything lives in `tacit-controllers`; this crate only moves bytes:
//! UART → [`Endpoint`] (decode, step, encode) → UART.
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
use embedded_hal::digital::OutputPin;
use embedded_io::Write;
use serde::de::DeserializeOwned;
use tacit_controllers::protocol::endpoint::{Endpoint, Event, Tick};
use tacit_controllers::protocol::wire::MAX_FRAME;
use tacit_controllers::{ConfigError, Configure, Controller, Mode, Reply};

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

/// A controller whose every `step` is timed in SysTick counts: the "controller step alone" budget.
#[derive(Debug)]
pub struct Timed<C> {
    inner: C,
    last_step: u32,
}

impl<C: Controller> Controller for Timed<C> {
    const ROLE: tacit_controllers::protocol::identity::Role = C::ROLE;
    const TASK: tacit_controllers::protocol::identity::Task = C::TASK;
    const SCHEMA: u32 = C::SCHEMA;
    type Params = C::Params;
    type Sensors = C::Sensors;
    type Command = C::Command;

    fn configure(&mut self, cfg: &Configure<C::Params>) -> Result<(), ConfigError> {
        self.inner.configure(cfg)
    }

    fn resume(&mut self) {
        self.inner.resume();
    }

    fn step(&mut self, s: &C::Sensors) -> C::Command {
        let t0 = timing::now();
        let c = self.inner.step(s);
        self.last_step = timing::elapsed(t0, timing::now());
        c
    }
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Unconfigured => "unconfigured",
        Mode::Running => "running",
        Mode::Stopped => "stopped",
        Mode::Fault => "fault",
        Mode::Ready => "ready",
        Mode::LinkLost => "link lost",
    }
}

/// The lockstep loop: wait for a frame, answer it, forever.
///
/// Bytes are gathered up to each `0x00` delimiter (or a full buffer) and handed to the endpoint,
/// which answers every completed frame except a sensor frame with exactly one reply: the
/// configuration's acknowledgement, the tick's command, the image's identity for a `Hello`, or a
/// `Rejected` reply for a rejected frame (counted in the status word too). The actuator-enable line
/// follows the endpoint's policy ([`tacit_controllers::protocol::endpoint::Reply::enable`]): only a tick that
/// ran the law raises it. Nothing here can panic on bad input.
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
    let overhead = {
        let t0 = timing::now();
        timing::elapsed(t0, timing::now())
    };
    // SAFETY: UART0 of mps2-an386, driven only from here.
    let mut uart = unsafe { uart::Uart::new(uart::UART0_BASE) };
    // SAFETY: the FPGA I/O LED register of mps2-an386, driven only from here.
    let mut enable = unsafe { actuator::EnableLine::new() };
    let _ = enable.set_low();
    log!("tacit-firmware {}: up; waiting for a Configure frame", role);
    if cfg!(feature = "bench") {
        hprintln!("C {}", overhead);
    }

    let mut ep = Endpoint::new(Timed { inner: ctrl, last_step: 0 });
    let mut rx = [0u8; MAX_FRAME];
    let mut n = 0usize;
    let mut out = [0u8; MAX_FRAME];
    let mut mode = Mode::Unconfigured;
    let mut ticks: u32 = 0;
    // Endpoint work since the last tick: the sensor frame's decode, then the tick's decode, step and
    // encode (the UART's byte I/O is outside it).
    let mut tick = 0u32;
    loop {
        let b = uart.read_byte();
        if let Some(slot) = rx.get_mut(n) {
            *slot = b;
            n += 1;
        }
        if b != 0 && n < rx.len() {
            continue;
        }
        // A delimiter (or a full buffer, which the decoder reports as an oversized frame).
        let mut rest = rx.get(..n).unwrap_or(&[]);
        let mut event = None;
        let mut new_mode = mode;
        // What the enable line must do: only a tick that ran the law raises it; a refused Configure,
        // a sensor frame, a Hello, a rejected frame or a lone delimiter leaves it as it is, so once
        // the watchdog has dropped it, the next tick that runs the law is what raises it again.
        let mut enable_to = None;
        while !rest.is_empty() {
            let t0 = timing::now();
            let (used, reply) = ep.feed(rest, &mut out);
            tick = tick.wrapping_add(timing::elapsed(t0, timing::now()));
            rest = rest.get(used..).unwrap_or(&[]);
            if let Some(r) = reply {
                if r.len > 0 {
                    let _ = uart.write_all(out.get(..r.len).unwrap_or(&[]));
                }
                if matches!(r.event, Event::Configured(_) | Event::Ticked(_)) {
                    new_mode = ep.last_command().status().mode;
                }
                if r.enable.is_some() {
                    enable_to = r.enable;
                }
                event = Some(r.event);
            }
        }
        n = 0;

        // Everything below is outside the measured window.
        let line_was_high = actuator::is_high();
        match enable_to {
            Some(true) => {
                let _ = enable.set_high();
            }
            Some(false) => {
                let _ = enable.set_low();
            }
            None => {}
        }
        match event {
            Some(Event::Configured(Ok(()))) => {
                log!("configured; ready");
                // The configuration's own work is not a control tick's.
                tick = 0;
                // Under `bench` QEMU runs with -icount, whose idle time warps forward: no watchdog.
                if !cfg!(feature = "bench") {
                    watchdog::start();
                }
            }
            Some(Event::Configured(Err(e))) => {
                log!("configuration refused: {}", e);
                tick = 0;
            }
            Some(Event::Identified) => {
                let id = ep.identity();
                log!("hello: protocol {}, schema {:#010x}", id.protocol, id.schema);
            }
            Some(Event::Rejected(e)) => log!("frame rejected ({} so far): {}", ep.frame_errors(), e),
            Some(Event::Ticked(t)) => {
                watchdog::kick();
                if watchdog::take_fired() > 0 {
                    if line_was_high {
                        log!(
                            "watchdog: no control tick for {} ms; outputs came back on before this tick",
                            watchdog::TIMEOUT_MS
                        );
                    } else {
                        log!(
                            "watchdog: no control tick for {} ms; outputs were off until this one",
                            watchdog::TIMEOUT_MS
                        );
                    }
                }
                ticks = ticks.wrapping_add(1);
                match t {
                    Tick::Held(1) => log!("no sensor frame this tick: holding the last one"),
                    Tick::LinkLost if new_mode != mode => log!("no sensor frame for too long: braking"),
                    _ => {}
                }
                if cfg!(feature = "bench") && t == Tick::Fresh {
                    hprintln!("B {} {}", ep.controller().last_step, tick);
                    if ticks % 1000 == 0 {
                        hprintln!("S {} {}", stack::high_water(), stack::static_ram());
                    }
                }
                tick = 0;
            }
            Some(Event::Received) | None => {}
        }
        if new_mode != mode {
            log!("mode: {} -> {}", mode_name(mode), mode_name(new_mode));
            mode = new_mode;
        }
    }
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
