//! The link over semihosting (feature `semihosting-link`), for PIL at speed on QEMU: the frames go
//! through QEMU's standard input, which tacit makes one end of a Unix socket pair, in one host
//! `read`/`write` a call. QEMU's UART models hand a byte at a time across its threads; this hands
//! a whole frame in one system call. It is an emulator's channel, not a robot's: on a real debug
//! probe each semihosting call halts the core.
//!
//! The images are otherwise those of `mps2-an386` (SysTick, watchdog, enable line); the UART is
//! left unused.

use core::convert::Infallible;
use cortex_m_semihosting::{debug, nr, syscall};

/// QEMU's standard input (the semihosting console `:tt` opened for reading), read and written.
#[derive(Debug)]
pub struct Link {
    fd: usize,
}

impl Link {
    /// Opens the link; `None` if the emulator refuses it.
    pub fn open() -> Option<Link> {
        let name = b":tt\0";
        // SAFETY: SYS_OPEN with a NUL-terminated name, its length without the NUL, and a mode.
        let fd = unsafe { syscall!(OPEN, name.as_ptr(), nr::open::R, name.len() - 1) } as isize;
        (fd != -1).then_some(Link { fd: fd as usize })
    }
}

impl embedded_io::ErrorType for Link {
    type Error = Infallible;
}

impl embedded_io::Read for Link {
    /// Blocks (inside QEMU's host `read`) until bytes arrive, then returns what came, up to
    /// `buf.len()`. The end of the stream (the host closed its end) ends the emulator.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        if buf.is_empty() {
            return Ok(0);
        }
        // SAFETY: SYS_READ into `buf`, which is valid for `buf.len()` bytes; it returns how many
        // bytes were not read.
        let left = unsafe { syscall!(READ, self.fd, buf.as_mut_ptr(), buf.len()) };
        match buf.len().checked_sub(left) {
            Some(n) if n > 0 => Ok(n),
            _ => {
                crate::actuator::force_low();
                crate::log!("tacit-firmware: the semihosting link closed (QEMU's standard input ended); stopping");
                debug::exit(debug::EXIT_SUCCESS);
                Ok(0)
            }
        }
    }
}

impl embedded_io::Write for Link {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        if buf.is_empty() {
            return Ok(0);
        }
        // SAFETY: SYS_WRITE from `buf`, valid for `buf.len()` bytes; it returns how many bytes
        // were not written.
        let left = unsafe { syscall!(WRITE, self.fd, buf.as_ptr(), buf.len()) };
        Ok(buf.len().saturating_sub(left))
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}
