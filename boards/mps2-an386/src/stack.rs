//! Measured, not estimated: the stack is painted at boot and its high-water mark read back.

use core::ptr::{addr_of, read_volatile, write_volatile};

const PAINT: u32 = 0x5AC3_5AC3;
/// Left unpainted below the stack pointer at the time of painting.
const MARGIN: usize = 256;
#[cfg(not(feature = "ast1030"))]
const RAM_START: usize = 0x2000_0000;
#[cfg(feature = "ast1030")]
const RAM_START: usize = 0x0008_0000;

extern "C" {
    // From cortex-m-rt's link.x: the end of .bss/.uninit (the stack's floor) and the initial SP.
    static __sheap: u32;
    static _stack_start: u32;
}

fn floor() -> usize {
    // Only the symbol's address is taken (no read), which is safe.
    addr_of!(__sheap) as usize
}

fn top() -> usize {
    addr_of!(_stack_start) as usize
}

/// Fills the unused stack with a pattern. Call first thing in `main`.
#[inline(never)]
pub fn paint() {
    let marker = 0u32;
    let sp = addr_of!(marker) as usize;
    let mut p = floor();
    let end = sp.saturating_sub(MARGIN) & !3;
    while p < end {
        // SAFETY: [floor, sp − MARGIN) is RAM between the end of static data and the live stack,
        // owned by nothing else (there is no heap).
        unsafe { write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

/// The most stack ever used, in bytes: from the top down to the deepest word that lost its paint.
pub fn high_water() -> usize {
    let mut p = floor();
    let t = top();
    // SAFETY: reads of RAM between the end of static data and the stack top.
    while p < t && unsafe { read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    t - p
}

/// Static RAM: .data + .bss (+ .uninit), in bytes.
pub fn static_ram() -> usize {
    floor() - RAM_START
}
