//! The mps2-an386 board (QEMU's Cortex-M4F; or, with the `ast1030` feature, QEMU's ast1030-evb,
//! the same core model with a 16550 UART) for the tacit firmware core: start-up, the CMSDK UART,
//! the CMSDK watchdog on the NMI, the enable line on the FPGA LED, SysTick instruction counting,
//! stack painting, and logs over semihosting (plain text, or defmt frames with the `defmt` feature).
//!
//! Everything that decides anything lives in `tacit-firmware-core` (the loop, the enable and
//! watchdog policies) and `tacit-controllers` (the laws, the endpoint); this crate only hands the
//! core the board's parts and prints its notes.
#![no_std]
#![deny(unsafe_op_in_unsafe_fn)]

// The `ast1030` images are the lockstep ones on QEMU's ast1030-evb, for PIL at speed: SysTick is
// stopped there (no instruction counts) and the board has no timer-driven app.
#[cfg(all(feature = "ast1030", any(feature = "timer", feature = "bench")))]
compile_error!("the `ast1030` images are lockstep PIL images: build them without `timer` and `bench`");
#[cfg(all(feature = "semihosting-link", any(feature = "timer", feature = "ast1030")))]
compile_error!(
    "the `semihosting-link` images are lockstep mps2-an386 images: build them without `timer` and `ast1030`"
);

pub mod actuator;
#[cfg(feature = "timer")]
pub mod device;
#[cfg(feature = "semihosting-link")]
pub mod semihosting_link;
pub mod stack;
#[cfg(feature = "timer")]
pub mod timer;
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
            Note::Overrun => log!("overrun: the period is not kept (commands flagged OVERRUN)"),
            Note::LinkLost => log!("no sensor frame for too long: braking"),
            Note::Mode { from, to } => log!("mode: {} -> {}", mode_name(from), mode_name(to)),
            Note::Ticked { step, work, count, frames } => {
                if cfg!(feature = "bench") {
                    hprintln!("B {} {} {}", step, work, frames);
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
    #[cfg(not(feature = "semihosting-link"))]
    let link = unsafe { uart::Uart::new(uart::UART0_BASE) };
    #[cfg(feature = "semihosting-link")]
    let Some(link) = semihosting_link::Link::open() else {
        fatal("the emulator refused the semihosting link")
    };
    // SAFETY: the FPGA I/O LED register of mps2-an386, driven only from here.
    let enable = unsafe { actuator::EnableLine::new() };
    let core = Core::new(ctrl, enable, watchdog::Cmsdk::new(), SysTick, Semihosting);
    log!("tacit-firmware {}: up; waiting for a Hello or a Configure frame", role);
    if cfg!(feature = "bench") {
        hprintln!("C {}", overhead);
    }
    // Over semihosting a read takes what has arrived, up to 512 bytes (a tick's sensor frame and
    // `Tick` in one read; a longer `Configure` in two or three); a UART hands over what its FIFO
    // holds.
    #[cfg(feature = "semihosting-link")]
    {
        core.run_lockstep_chunked::<_, 512>(link)
    }
    #[cfg(not(feature = "semihosting-link"))]
    {
        core.run_lockstep(link)
    }
}

/// The highest control rate the timer-driven images accept ([`Core::with_max_rate_hz`]): a
/// `Configure` above it is refused (`control_rate_hz`, rule `ABOVE_IMAGE_RATE`, on the wire).
/// Measured in QEMU (mps2-an386, 2-core host, a concurrent build running) with `tacit free-run` of
/// the robot-grade A5 file on images built without the limit (the guide, "The rate a timer image
/// accepts"): the share of periods flagged `OVERRUN` is at most 1% up to 1 kHz, 1–4% at 2 kHz, 7–9%
/// at 4 kHz and 18–25% at 6 kHz, and the emulated UART carries about 2,000 fresh sensor frames a
/// second per robot whatever the rate, so above 2 kHz the added periods only step on held frames.
/// The robot-grade files run at 1 kHz, half of this limit.
pub const TIMER_MAX_RATE_HZ: f32 = 2000.0;

/// Set by the idle loop each time it runs: a period that finds it unset had no idle moment since
/// the previous one, so the image is saturated (the receiver may be behind).
#[cfg(feature = "timer")]
pub static IDLE_SEEN: core::sync::atomic::AtomicBool = core::sync::atomic::AtomicBool::new(true);

/// The timer-driven image of one role: an RTIC 2 app with two hardware tasks over the same core.
/// - `UART0RX` (priority 1): every received byte into the core; the first accepted `Configure`
///   (and any later one with another rate) starts timer 0 at its control rate.
/// - `TIMER0` (priority 2): one control period on the newest sensor frame ([`Core::period`]);
///   it preempts the receiver, which holds the core only for one byte at a time.
///
/// A period is flagged `OVERRUN` when the previous one ran into it (timer 0's interrupt was raised
/// again before that period ended) or when no idle moment came between the two ([`IDLE_SEEN`]).
/// Rates above [`TIMER_MAX_RATE_HZ`] are refused at `Configure`.
///
/// The host sends sensor frames when it has them and no `Tick` frames.
#[cfg(feature = "timer")]
#[macro_export]
macro_rules! timer_image {
    ($role:literal, $ctrl:ty) => {
        #[rtic::app(device = tacit_firmware::device, peripherals = false)]
        mod app {
            use tacit_firmware::{actuator, timer, uart, watchdog, Semihosting, SysTick};
            use tacit_firmware_core::Core;

            #[shared]
            struct Shared {
                core: Core<$ctrl, actuator::EnableLine, watchdog::Cmsdk, SysTick, Semihosting>,
                uart: uart::Uart,
            }

            #[local]
            struct Local {
                rate_hz: Option<f32>,
                overran: bool,
            }

            #[init]
            fn init(cx: init::Context) -> (Shared, Local) {
                tacit_firmware::stack::paint();
                tacit_firmware::timing::start(cx.core.SYST);
                // SAFETY: UART0 of mps2-an386, driven only through this shared resource.
                let uart = unsafe { uart::Uart::new(uart::UART0_BASE) };
                // SAFETY: the FPGA I/O LED register of mps2-an386, driven only by the core.
                let enable = unsafe { actuator::EnableLine::new() };
                let core = Core::new(<$ctrl>::new(), enable, watchdog::Cmsdk::new(), SysTick, Semihosting)
                    .with_max_rate_hz(tacit_firmware::TIMER_MAX_RATE_HZ);
                tacit_firmware::log!(
                    "tacit-firmware {} (timer-driven, up to {} Hz): up; waiting for a Hello or a Configure frame",
                    $role,
                    tacit_firmware::TIMER_MAX_RATE_HZ
                );
                if cfg!(feature = "bench") {
                    use tacit_firmware_core::Cycles;
                    let t = SysTick;
                    cortex_m_semihosting::hprintln!("C {}", t.elapsed(t.now(), t.now()));
                }
                (Shared { core, uart }, Local { rate_hz: None, overran: false })
            }

            #[idle]
            fn idle(_: idle::Context) -> ! {
                loop {
                    cortex_m::asm::wfi();
                    tacit_firmware::IDLE_SEEN.store(true, core::sync::atomic::Ordering::Relaxed);
                }
            }

            #[task(binds = UART0RX, priority = 1, shared = [core, uart], local = [rate_hz])]
            fn receive(mut cx: receive::Context) {
                loop {
                    let got = cx.shared.uart.lock(|u| {
                        u.clear_rx_interrupt();
                        u.try_read_byte()
                    });
                    let Some(b) = got else { break };
                    let rate = (&mut cx.shared.core, &mut cx.shared.uart).lock(|c, u| {
                        c.byte(b, u);
                        c.control_rate_hz()
                    });
                    if rate != *cx.local.rate_hz {
                        *cx.local.rate_hz = rate;
                        if let Some(hz) = rate {
                            if !timer::start(hz) {
                                tacit_firmware::log!("timer 0 cannot run at {} Hz", hz);
                            }
                        }
                    }
                }
            }

            #[task(binds = TIMER0, priority = 2, shared = [core, uart], local = [overran])]
            fn period(mut cx: period::Context) {
                timer::clear();
                let saturated = !tacit_firmware::IDLE_SEEN.swap(false, core::sync::atomic::Ordering::Relaxed);
                let overrun = *cx.local.overran || saturated;
                (&mut cx.shared.core, &mut cx.shared.uart).lock(|c, u| c.period(u, overrun));
                *cx.local.overran = timer::pending();
            }
        }
    };
}

fn fatal(why: &str) -> ! {
    actuator::force_low();
    log!("tacit-firmware: fatal: {}", why);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// Drops the enable line, reports the panic on the log's channel (text or defmt) and exits QEMU
/// with a failure status.
#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    actuator::force_low();
    #[cfg(feature = "defmt")]
    defmt::error!("tacit-firmware: panic: {}", defmt::Display2Format(info));
    #[cfg(not(feature = "defmt"))]
    hprintln!("tacit-firmware: panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}

/// A fault drops the enable line, is reported on the log's channel and ends the run; it never hangs
/// silently.
#[exception]
unsafe fn HardFault(ef: &ExceptionFrame) -> ! {
    actuator::force_low();
    log!("tacit-firmware: hard fault at pc {:#010x}", ef.pc());
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::wfi();
    }
}
