//! The interrupt bindings of mps2-an386 (AN386's table, as QEMU models it), for RTIC: the device
//! "crate" a PAC would be, reduced to what RTIC and cortex-m-rt need. Only with the `timer` feature.

use cortex_m::interrupt::InterruptNumber;

/// RTIC names the bindings through `device::interrupt`.
pub use self::Interrupt as interrupt;

/// Priority bits RTIC may use; QEMU's NVIC implements at least these.
pub const NVIC_PRIO_BITS: u8 = 3;

/// The external interrupts the images use, by AN386 number.
#[allow(non_camel_case_types, clippy::upper_case_acronyms)]
#[derive(Clone, Copy, Debug)]
pub enum Interrupt {
    /// UART0 receive.
    UART0RX = 0,
    /// CMSDK APB timer 0.
    TIMER0 = 8,
    /// CMSDK APB timer 1 (free: a dispatcher if software tasks are ever added).
    TIMER1 = 9,
}

// SAFETY: the numbers are AN386's external interrupt numbers.
unsafe impl InterruptNumber for Interrupt {
    fn number(self) -> u16 {
        self as u16
    }
}

extern "C" {
    fn UART0RX();
    fn TIMER0();
    fn TIMER1();
}

/// A vector table entry: a handler, or a reserved word.
#[repr(C)]
pub union Vector {
    handler: unsafe extern "C" fn(),
    reserved: u32,
}

/// The external interrupts' vector table (cortex-m-rt's `device` feature links it after the
/// exceptions); the unused entries go to `DefaultHandler` through `device.x`.
#[link_section = ".vector_table.interrupts"]
#[no_mangle]
pub static __INTERRUPTS: [Vector; 10] = [
    Vector { handler: UART0RX },
    Vector { reserved: 0 },
    Vector { reserved: 0 },
    Vector { reserved: 0 },
    Vector { reserved: 0 },
    Vector { reserved: 0 },
    Vector { reserved: 0 },
    Vector { reserved: 0 },
    Vector { handler: TIMER0 },
    Vector { handler: TIMER1 },
];
