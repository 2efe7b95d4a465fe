//! Instruction counting with SysTick.
//!
//! QEMU has no DWT cycle counter. Under `-icount shift=N` SysTick (on the 25 MHz core clock) is
//! deterministic and advances 25·2^N/1000 counts per executed instruction, so deltas are exact
//! instruction counts once divided by that factor (the host does the division).

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

const MASK: u32 = 0x00FF_FFFF;

/// Starts SysTick free-running over its full 24-bit range, on the core clock, without interrupts.
pub fn start(mut syst: SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(MASK);
    syst.clear_current();
    syst.disable_interrupt();
    // On ast1030-evb (run under `-icount ...,sleep=off` for speed) a running SysTick is a timer
    // deadline that an idle core warps to, wrap after wrap: it is left stopped there.
    if !cfg!(feature = "ast1030") {
        syst.enable_counter();
    }
}

/// The current SysTick count (it counts down).
#[inline(always)]
pub fn now() -> u32 {
    SYST::get_current()
}

/// SysTick counts from `start` to `end`, across one wrap at most.
#[inline(always)]
pub fn elapsed(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & MASK
}
