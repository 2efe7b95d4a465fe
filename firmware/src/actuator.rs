//! The actuator-enable line, as an `embedded-hal` `OutputPin`: high only while the controller is
//! `Running`, dropped on every stop, fault or loss of configuration.
//!
//! On mps2-an386 it drives LED0 of the FPGA I/O block (0x4002_8000), the board's only GPIO-like
//! output that QEMU models; on a robot it would gate the motor drivers.

use core::convert::Infallible;
use core::ptr::{read_volatile, write_volatile};
use embedded_hal::digital::{ErrorType, OutputPin};

const FPGAIO_LED: usize = 0x4002_8000;

/// LED0 of the FPGA I/O block.
#[derive(Debug)]
pub struct EnableLine {
    _private: (),
}

impl EnableLine {
    /// # Safety
    /// Only one `EnableLine` may exist; it owns bit 0 of the FPGA I/O LED register.
    pub unsafe fn new() -> Self {
        EnableLine { _private: () }
    }

    fn update(&mut self, on: bool) {
        // SAFETY: the FPGA I/O LED register of mps2-an386; `new`'s contract makes bit 0 ours.
        unsafe {
            let v = read_volatile(FPGAIO_LED as *const u32);
            write_volatile(FPGAIO_LED as *mut u32, if on { v | 1 } else { v & !1 });
        }
    }
}

/// Drops the line from an exception handler (the watchdog's), whoever owns the `EnableLine`.
pub fn force_low() {
    // SAFETY: clearing bit 0 of the FPGA I/O LED register; a read-modify-write that the owner's next
    // update overwrites, which is what the watchdog wants (the next tick decides again).
    unsafe {
        let v = read_volatile(FPGAIO_LED as *const u32);
        write_volatile(FPGAIO_LED as *mut u32, v & !1);
    }
}

impl ErrorType for EnableLine {
    type Error = Infallible;
}

impl OutputPin for EnableLine {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.update(false);
        Ok(())
    }

    fn set_high(&mut self) -> Result<(), Infallible> {
        self.update(true);
        Ok(())
    }
}
