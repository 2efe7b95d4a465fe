//! The board's parts as the firmware core wants them: the watchdog, the cycle counter and the log.
//! (The link is the HAL's USART2 halves, which implement `embedded-io` themselves; the enable
//! line is the HAL's PA5, an `embedded-hal` `StatefulOutputPin`.)

use cortex_m::peripheral::DWT;

use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::watchdog::IndependentWatchdog;
use tacit_firmware_core::{mode_name, Cycles, Log, Note, Watchdog};

/// The shortest time the loop may go without a tick before the independent watchdog resets the chip
/// (and with it every output: the enable pin returns to a floating input, pulled low on the robot).
/// The timeout in force follows the configured rate (`tacit_firmware_core::watchdog_timeout_ms`:
/// three periods, at least this; 3 s at 1 Hz, within the IWDG's 32 s reach).
pub const WATCHDOG_MS: u32 = tacit_firmware_core::WATCHDOG_FLOOR_MS;

/// The highest control rate the timer-driven NUCLEO images accept. Computed, not measured (there is
/// no board here): a follower's command frame is at most 30 bytes, 326 µs at 921,600 baud 8N1, so
/// at 2 kHz the replies take 65% of USART2's line and the law (about 3,000 instructions, under 20 µs
/// at 168 MHz) 4% of the core; at 3 kHz the replies alone would fill the line.
pub const MAX_RATE_HZ: f32 = 2000.0;

/// The independent watchdog (IWDG, on the 32 kHz LSI): once started it cannot be stopped, and its
/// timeout resets the chip, so [`Watchdog::take_fired`] never sees a firing; the next boot reports
/// it instead.
pub struct Iwdg(pub IndependentWatchdog, pub u32);

impl Watchdog for Iwdg {
    fn start(&mut self, timeout_ms: u32) {
        self.1 = timeout_ms;
        self.0.start(timeout_ms.millis());
    }
    fn kick(&mut self) {
        self.0.feed();
    }
    fn take_fired(&mut self) -> u32 {
        0
    }
    fn timeout_ms(&self) -> u32 {
        self.1
    }
}

/// The DWT cycle counter (enabled at boot).
#[derive(Clone, Copy)]
pub struct Dwt;

impl Cycles for Dwt {
    #[inline(always)]
    fn now(&self) -> u32 {
        DWT::cycle_count()
    }
    #[inline(always)]
    fn elapsed(&self, start: u32, end: u32) -> u32 {
        end.wrapping_sub(start)
    }
}

/// The core's notes as defmt lines over RTT: the session at `info`, rejected frames and a lost
/// link at `warn`, every tick's cycle counts at `debug` (`DEFMT_LOG=debug`).
pub struct Defmt;

impl Log for Defmt {
    fn note(&mut self, note: Note) {
        match note {
            Note::Configured => defmt::info!("configured; ready"),
            Note::Refused(e) => defmt::warn!("configuration refused: {}", e),
            Note::Identified { protocol, schema } => {
                defmt::info!("hello: protocol {}, schema {:#010x}", protocol, schema)
            }
            Note::Rejected { count, error } => defmt::warn!("frame rejected ({} so far): {}", count, error),
            Note::WatchdogFired { timeout_ms, .. } => defmt::error!("watchdog: no control tick for {} ms", timeout_ms),
            Note::Holding => defmt::warn!("no sensor frame this tick: holding the last one"),
            Note::Overrun => defmt::warn!("overrun: the period is not kept (commands flagged OVERRUN)"),
            Note::LinkLost => defmt::warn!("no sensor frame for too long: braking"),
            Note::Mode { from, to } => defmt::info!("mode: {} -> {}", mode_name(from), mode_name(to)),
            Note::Ticked { step, work, count, frames } => {
                defmt::debug!("tick {}: step {} cycles, endpoint {} over {} frames", count, step, work, frames)
            }
        }
    }
}
