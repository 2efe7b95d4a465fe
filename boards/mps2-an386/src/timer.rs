//! The CMSDK APB timer 0 (Arm DDI 0479) of mps2-an386: 0x4000_0000, on the 25 MHz APB clock, its
//! interrupt on AN386's external interrupt 8. The timer-driven images' control period.

use core::ptr::{read_volatile, write_volatile};

const BASE: usize = 0x4000_0000;
const CTRL: usize = 0x00;
const VALUE: usize = 0x04;
const RELOAD: usize = 0x08;
/// INTSTATUS on a read, INTCLEAR on a write.
const INTCLEAR: usize = 0x0C;
const CTRL_ENABLE: u32 = 1 << 0;
const CTRL_IRQ_ENABLE: u32 = 1 << 3;
/// The APB clock that counts it down.
pub const CLOCK_HZ: u32 = 25_000_000;

fn write(offset: usize, v: u32) {
    // SAFETY: a register of timer 0, which only this module touches.
    unsafe { write_volatile((BASE + offset) as *mut u32, v) }
}

/// Runs the period at `rate_hz` (restarting it), its interrupt enabled. A rate the timer cannot
/// make (not positive, or above the clock) is refused and the timer left as it was.
pub fn start(rate_hz: f32) -> bool {
    if !(rate_hz > 0.0 && rate_hz <= CLOCK_HZ as f32) {
        return false;
    }
    let reload = (CLOCK_HZ as f32 / rate_hz) as u32 - 1;
    write(CTRL, 0);
    write(RELOAD, reload);
    write(VALUE, reload);
    write(INTCLEAR, 1);
    write(CTRL, CTRL_ENABLE | CTRL_IRQ_ENABLE);
    true
}

/// Acknowledges the period's interrupt.
pub fn clear() {
    write(INTCLEAR, 1);
}

/// Whether the next period is already due (its interrupt raised while this one ran): the period
/// overran.
pub fn pending() -> bool {
    // SAFETY: a read of timer 0's INTSTATUS, which only this module touches.
    unsafe { read_volatile((BASE + INTCLEAR) as *const u32) & 1 != 0 }
}
