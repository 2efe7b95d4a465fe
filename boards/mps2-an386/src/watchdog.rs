//! The CMSDK APB watchdog (Arm DDI 0479) of the mps2-an386: 0x4000_8000, clocked at 25 MHz, its
//! interrupt on the NMI.
//!
//! The control loop kicks it on every tick. If no tick comes within its timeout (a stalled loop, or
//! a link gone silent so that no tick arrives at all), the NMI handler drops the actuator-enable
//! line, so the motors are never left driven. The next tick that runs the law raises it again. The
//! timeout follows the configured rate (`tacit_firmware_core::watchdog_timeout_ms`: three periods,
//! at least 100 ms), so the line stays up between the periods of a slow loop that keeps its rate.
//!
//! The `ast1030` images (PIL at speed on QEMU's ast1030-evb) have no such block: their countdown is
//! never started, so nothing drops the line there.

use core::ptr::write_volatile;
use core::sync::atomic::{AtomicU32, Ordering};

const BASE: usize = 0x4000_8000;
const LOAD: usize = 0x000;
const CTRL: usize = 0x008;
const INTCLR: usize = 0x00C;
const LOCK: usize = 0xC00;
const UNLOCK: u32 = 0x1ACC_E551;
/// The watchdog's clock, in counts per millisecond (25 MHz).
const COUNTS_PER_MS: u32 = 25_000;

static FIRED: AtomicU32 = AtomicU32::new(0);
/// The timeout in force, for the log.
static TIMEOUT_MS: AtomicU32 = AtomicU32::new(tacit_firmware_core::WATCHDOG_FLOOR_MS);

fn write(offset: usize, v: u32) {
    // SAFETY: a register of the watchdog block, which only this module touches.
    unsafe { write_volatile((BASE + offset) as *mut u32, v) }
}

/// Starts (or restarts) the countdown at `timeout_ms` (up to 171 s, the 32-bit counter's reach at
/// 25 MHz: longer saturates there), interrupt enabled, no reset.
pub fn start(timeout_ms: u32) {
    TIMEOUT_MS.store(timeout_ms, Ordering::Relaxed);
    if cfg!(feature = "ast1030") {
        return;
    }
    write(LOCK, UNLOCK);
    write(LOAD, timeout_ms.saturating_mul(COUNTS_PER_MS));
    write(CTRL, 1);
    write(LOCK, 0);
}

/// Reloads the countdown (clearing its interrupt): one tick ran.
pub fn kick() {
    if cfg!(feature = "ast1030") {
        return;
    }
    write(LOCK, UNLOCK);
    write(INTCLR, 1);
    write(LOCK, 0);
}

/// How often it fired since the last call.
pub fn take_fired() -> u32 {
    FIRED.swap(0, Ordering::Relaxed)
}

/// The watchdog as the core sees it. Under `bench` QEMU runs with `-icount`, whose idle time warps
/// forward: the countdown is never started there.
#[derive(Debug)]
pub struct Cmsdk {
    _private: (),
}

impl Cmsdk {
    /// The board's one watchdog (its registers are touched only through this module).
    pub fn new() -> Self {
        Cmsdk { _private: () }
    }
}

impl Default for Cmsdk {
    fn default() -> Self {
        Self::new()
    }
}

impl tacit_firmware_core::Watchdog for Cmsdk {
    fn start(&mut self, timeout_ms: u32) {
        if !cfg!(feature = "bench") {
            start(timeout_ms);
        }
    }
    fn kick(&mut self) {
        kick();
    }
    fn take_fired(&mut self) -> u32 {
        take_fired()
    }
    fn timeout_ms(&self) -> u32 {
        TIMEOUT_MS.load(Ordering::Relaxed)
    }
}

/// The watchdog's interrupt: outputs off, countdown reloaded, counted.
///
/// # Safety
/// Called by the hardware only; it touches nothing the interrupted code holds a reference to (the
/// LED register by a volatile read-modify-write, an atomic counter, the watchdog's own registers).
#[cortex_m_rt::exception]
unsafe fn NonMaskableInt() {
    crate::actuator::force_low();
    kick();
    FIRED.fetch_add(1, Ordering::Relaxed);
}
