//! The board's serial port: the CMSDK APB UART of mps2-an386, or (feature `ast1030`) the 16550 of
//! the AST1030's UART5. Each driver has the same byte-level methods; the `embedded-io` traits
//! over them are here, once.
#[cfg(not(feature = "ast1030"))]
#[path = "uart_cmsdk.rs"]
mod imp;
#[cfg(feature = "ast1030")]
#[path = "uart_16550.rs"]
mod imp;
pub use imp::*;

use core::convert::Infallible;

impl embedded_io::ErrorType for Uart {
    type Error = Infallible;
}

impl embedded_io::Read for Uart {
    /// Blocks for the first byte, then takes whatever else is already waiting.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let Some((first, rest)) = buf.split_first_mut() else { return Ok(0) };
        *first = self.read_byte();
        let mut n = 1;
        for slot in rest {
            match self.try_read_byte() {
                Some(b) => {
                    *slot = b;
                    n += 1;
                }
                None => break,
            }
        }
        Ok(n)
    }
}

impl embedded_io::Write for Uart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        for &b in buf {
            self.write_byte(b);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        self.flush_tx();
        Ok(())
    }
}
