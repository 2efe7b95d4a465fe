//! tacit on a NUCLEO-F446RE: one robot's controller, its link on USART2 (the ST-LINK virtual COM
//! port, PA2/PA3, 921,600 baud 8N1), its actuator-enable line on PA5 (LD2, the green LED), the
//! independent watchdog, DWT cycle counts, and defmt logs over RTT (`probe-rs run`).
//!
//! Scheduling is RTIC 2: two hardware tasks, no software task, no heap.
//! - `USART2` (priority 1): each received byte into the core; a reply (Configure, Hello, a
//!   rejected frame, or a Tick's command under `lockstep`) goes out at once.
//! - `TIM2` (priority 2, timer-driven builds only): one control period at the configured rate, on
//!   the newest sensor frame; it preempts the receiver, so a frame arriving mid-period waits.
//!
//! A panic or a HardFault drops the enable line before anything else, and reports over defmt.
//!
//! Built and size-checked in CI; not run on a board here (there is none). See the guide's "Hardware in the loop".
#![no_std]
#![no_main]

mod board;

use defmt_rtt as _;

/// PA5 low through its set/reset register, whoever owns the pin: the one write a panic or a fault
/// handler can make safely.
fn enable_line_off() {
    // SAFETY: a single write to GPIOA's BSRR, which only resets PA5 (atomic in hardware; the other
    // pins are untouched).
    unsafe { (*stm32f4xx_hal::pac::GPIOA::ptr()).bsrr().write(|w| w.br5().set_bit()) };
}

/// The enable line off first, then what panic-probe does: the message over defmt, and `udf`, which
/// `probe-rs run` reports with a backtrace (panic-probe itself cannot drop the line before it halts).
#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    enable_line_off();
    defmt::error!("panic: {}", defmt::Display2Format(info));
    cortex_m::asm::udf()
}

/// A fault: the enable line off, reported over defmt; the watchdog resets the chip.
#[cortex_m_rt::exception]
unsafe fn HardFault(ef: &cortex_m_rt::ExceptionFrame) -> ! {
    enable_line_off();
    defmt::error!("hard fault at pc {:#010x}", ef.pc());
    loop {
        cortex_m::asm::wfi();
    }
}

/// Set by the idle loop each time it runs (see `app::idle`).
static IDLE_SEEN: core::sync::atomic::AtomicBool = core::sync::atomic::AtomicBool::new(true);

#[cfg(feature = "leader")]
type Robot = tacit_controllers::Leader;
#[cfg(not(feature = "leader"))]
type Robot = tacit_controllers::Follower;

#[rtic::app(device = stm32f4xx_hal::pac, peripherals = true)]
mod app {
    use super::board::{Defmt, Dwt, Iwdg};
    use super::Robot;
    use stm32f4xx_hal::gpio::{Output, PA5};
    use stm32f4xx_hal::pac::{TIM2, USART2};
    use stm32f4xx_hal::prelude::*;
    use stm32f4xx_hal::rcc::Config;
    use stm32f4xx_hal::serial::{self, Rx, Serial, Tx};
    use stm32f4xx_hal::timer::{CounterHz, Event, Flag};
    use stm32f4xx_hal::watchdog::IndependentWatchdog;
    use tacit_firmware_core::Core;

    type RobotCore = Core<Robot, PA5<Output>, Iwdg, Dwt, Defmt>;

    #[shared]
    struct Shared {
        core: RobotCore,
        tx: Tx<USART2>,
        timer: CounterHz<TIM2>,
    }

    #[local]
    struct Local {
        rx: Rx<USART2>,
        rate_hz: Option<f32>,
        overran: bool,
    }

    #[init]
    fn init(cx: init::Context) -> (Shared, Local) {
        let mut core_p = cx.core;
        core_p.DCB.enable_trace();
        core_p.DWT.enable_cycle_counter();
        let dp = cx.device;
        let by_watchdog = dp.RCC.csr().read().wdgrstf().bit_is_set();
        dp.RCC.csr().modify(|_, w| w.rmvf().set_bit());
        let mut rcc = dp.RCC.freeze(Config::hsi().sysclk(168.MHz()));
        let gpioa = dp.GPIOA.split(&mut rcc);
        let enable = gpioa.pa5.into_push_pull_output();
        let cfg = serial::Config::default().baudrate(921_600.bps());
        let Ok(mut serial) = Serial::new(dp.USART2, (gpioa.pa2, gpioa.pa3), cfg, &mut rcc) else {
            defmt::panic!("USART2 refuses 921600 baud at this clock");
        };
        serial.listen(serial::Event::RxNotEmpty);
        let (tx, rx) = serial.split();
        let mut timer = dp.TIM2.counter_hz(&mut rcc);
        timer.listen(Event::Update);
        let dog = IndependentWatchdog::new(dp.IWDG);
        if by_watchdog {
            defmt::error!("reset by the watchdog: no control tick for {} ms", super::board::WATCHDOG_MS);
        }
        let mut core = Core::new(Robot::new(), enable, Iwdg(dog, super::board::WATCHDOG_MS), Dwt, Defmt);
        if !cfg!(feature = "lockstep") {
            core = core.with_max_rate_hz(super::board::MAX_RATE_HZ);
        }
        let clock = if cfg!(feature = "lockstep") { "lockstep (Tick frames)" } else { "TIM2" };
        defmt::info!("tacit on NUCLEO-F446RE: up, period from {}; waiting for a Configure frame", clock);
        (Shared { core, tx, timer }, Local { rx, rate_hz: None, overran: false })
    }

    /// Sleeps between interrupts; each wake-up that reaches here marks an idle moment, which a
    /// period that finds none since the last one reports as `OVERRUN`.
    #[idle]
    fn idle(_: idle::Context) -> ! {
        loop {
            cortex_m::asm::wfi();
            super::IDLE_SEEN.store(true, core::sync::atomic::Ordering::Relaxed);
        }
    }

    /// Every received byte into the core; a newly configured rate restarts the period timer.
    #[task(binds = USART2, priority = 1, shared = [core, tx, timer], local = [rx, rate_hz])]
    fn usart2(mut cx: usart2::Context) {
        while let Ok(b) = cx.local.rx.read() {
            let rate = (&mut cx.shared.core, &mut cx.shared.tx).lock(|core, tx| {
                core.byte(b, tx);
                core.control_rate_hz()
            });
            if !cfg!(feature = "lockstep") && rate != *cx.local.rate_hz {
                *cx.local.rate_hz = rate;
                if let Some(hz) = rate {
                    let started = cx.shared.timer.lock(|t| t.start((hz as u32).Hz()));
                    if started.is_err() {
                        defmt::error!("TIM2 cannot run at {} Hz", hz);
                    }
                }
            }
        }
    }

    /// One control period (timer-driven builds), flagged `OVERRUN` when the previous one ran into
    /// it (TIM2's update flag set again before it ended) or no idle moment came between the two.
    #[task(binds = TIM2, priority = 2, shared = [core, tx, timer], local = [overran])]
    fn period(mut cx: period::Context) {
        cx.shared.timer.lock(|t| t.clear_flags(Flag::Update));
        if !cfg!(feature = "lockstep") {
            let saturated = !super::IDLE_SEEN.swap(false, core::sync::atomic::Ordering::Relaxed);
            let overrun = *cx.local.overran || saturated;
            (&mut cx.shared.core, &mut cx.shared.tx).lock(|core, tx| core.period(tx, overrun));
            *cx.local.overran = cx.shared.timer.lock(|t| t.flags().contains(Flag::Update));
        }
    }
}
