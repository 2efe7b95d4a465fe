//! The actuator-enable line, as an `embedded-hal` `OutputPin`: high only while the controller is
//! `Running`, dropped on every stop, fault or loss of configuration.
//!
//! On mps2-an386 it drives LED0 of the FPGA I/O block (0x4002_8000), the board's only GPIO-like
//! output that QEMU models; on a robot it would gate the motor drivers. The `ast1030` images (PIL at
//! speed) keep it in memory.

use core::convert::Infallible;
#[cfg(not(feature = "ast1030"))]
use core::ptr::{read_volatile, write_volatile};
use embedded_hal::digital::{ErrorType, OutputPin, StatefulOutputPin};

#[cfg(not(feature = "ast1030"))]
const FPGAIO_LED: usize = 0x4002_8000;
#[cfg(feature = "ast1030")]
static LINE: core::sync::atomic::AtomicBool = core::sync::atomic::AtomicBool::new(false);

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
        write_line(on);
    }
}

/// Drops the line from an exception handler (the watchdog's), whoever owns the `EnableLine`; the
/// owner's next update overwrites it, which is what the watchdog wants (the next tick decides again).
pub fn force_low() {
    write_line(false);
}

/// Whether the line is high now (the AST1030 image keeps it in memory: QEMU models no pin for it).
#[cfg(feature = "ast1030")]
pub fn is_high() -> bool {
    LINE.load(core::sync::atomic::Ordering::Relaxed)
}

#[cfg(feature = "ast1030")]
fn write_line(on: bool) {
    LINE.store(on, core::sync::atomic::Ordering::Relaxed)
}

/// Whether the line is high now (whoever last drove it).
#[cfg(not(feature = "ast1030"))]
pub fn is_high() -> bool {
    // SAFETY: a read of the FPGA I/O LED register of mps2-an386.
    unsafe { read_volatile(FPGAIO_LED as *const u32) & 1 != 0 }
}

/// Sets or clears bit 0 of the FPGA I/O LED register by a read-modify-write.
#[cfg(not(feature = "ast1030"))]
fn write_line(on: bool) {
    // SAFETY: the FPGA I/O LED register of mps2-an386; bit 0 is the enable line (`EnableLine::new`'s
    // contract), and the NMI's write only ever clears it.
    unsafe {
        let v = read_volatile(FPGAIO_LED as *const u32);
        write_volatile(FPGAIO_LED as *mut u32, if on { v | 1 } else { v & !1 });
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

impl StatefulOutputPin for EnableLine {
    /// Reads the register back: the watchdog's NMI may have dropped the line behind the owner's back.
    fn is_set_high(&mut self) -> Result<bool, Infallible> {
        Ok(is_high())
    }

    fn is_set_low(&mut self) -> Result<bool, Infallible> {
        Ok(!is_high())
    }
}
