//! The CMSDK APB UART (Arm DDI 0479) of the mps2-an386: UART0 at 0x4000_4000.
//!
//! No crate exists for this board, so this is the whole driver: polled, one byte at a time,
//! implementing `embedded-io`'s `Read`/`Write` so the main loop is not tied to the board.

use core::convert::Infallible;
use core::ptr::{read_volatile, write_volatile};
use core::sync::atomic::{AtomicU32, AtomicU8, Ordering};

/// UART0's base address on mps2-an386.
pub const UART0_BASE: usize = 0x4000_4000;

const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
const BAUDDIV: usize = 0x10;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const STATE_RX_OVERRUN: u32 = 1 << 3;
const INTSTATUS: usize = 0x0C;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;
const CTRL_RX_INT_EN: u32 = 1 << 3;
const INT_RX: u32 = 1 << 1;

/// UART0's receive interrupt on mps2-an386 (external interrupt 0).
#[derive(Clone, Copy, Debug)]
pub struct Uart0Rx;

// SAFETY: 0 is UART0 RX's external interrupt number on mps2-an386.
unsafe impl cortex_m::interrupt::InterruptNumber for Uart0Rx {
    fn number(self) -> u16 {
        0
    }
}

/// A polled CMSDK APB UART.
#[derive(Debug)]
pub struct Uart {
    base: usize,
    rx_overruns: u32,
}

impl Uart {
    /// Enables transmitter and receiver (BAUDDIV = 16, the smallest the block allows), and the
    /// receive interrupt so that [`Uart::read_byte`] can sleep in `wfi` instead of spinning.
    ///
    /// Interrupts stay masked (PRIMASK): a pending receive interrupt only wakes the core from `wfi`.
    /// Spinning on the status register made QEMU deliver about one byte per millisecond; sleeping
    /// lets its I/O thread run.
    ///
    /// # Safety
    /// `base` must be UART0 of mps2-an386, and no other `Uart` may drive it.
    pub unsafe fn new(base: usize) -> Self {
        let u = Uart { base, rx_overruns: 0 };
        cortex_m::interrupt::disable();
        u.write_reg(BAUDDIV, 16);
        u.write_reg(CTRL, CTRL_TX_EN | CTRL_RX_EN | CTRL_RX_INT_EN);
        // SAFETY: PRIMASK is set, so unmasking in the NVIC only lets the interrupt wake `wfi`.
        unsafe { cortex_m::peripheral::NVIC::unmask(Uart0Rx) };
        u
    }

    fn read_reg(&self, off: usize) -> u32 {
        // SAFETY: `new`'s contract: `base + off` is a register of this UART.
        unsafe { read_volatile((self.base + off) as *const u32) }
    }

    fn write_reg(&self, off: usize, v: u32) {
        // SAFETY: as in `read_reg`.
        unsafe { write_volatile((self.base + off) as *mut u32, v) }
    }

    /// A received byte, if one is waiting.
    pub fn try_read_byte(&mut self) -> Option<u8> {
        let state = self.read_reg(STATE);
        if state & STATE_RX_OVERRUN != 0 {
            // Write-one-to-clear; a lost byte will show as a rejected frame downstream.
            self.rx_overruns = self.rx_overruns.saturating_add(1);
            self.write_reg(STATE, STATE_RX_OVERRUN);
        }
        if state & STATE_RX_FULL != 0 {
            Some((self.read_reg(DATA) & 0xFF) as u8)
        } else {
            None
        }
    }

    /// Waits (asleep) for the next received byte.
    pub fn read_byte(&mut self) -> u8 {
        loop {
            if let Some(b) = self.try_read_byte() {
                return b;
            }
            // Clear the latched receive interrupt, then sleep until the next byte raises it again.
            // A byte that lands between the check and `wfi` leaves the interrupt pending, so `wfi`
            // returns at once: no wake-up is lost.
            self.write_reg(INTSTATUS, INT_RX);
            cortex_m::peripheral::NVIC::unpend(Uart0Rx);
            if self.read_reg(STATE) & STATE_RX_FULL == 0 {
                cortex_m::asm::wfi();
            }
        }
    }

    /// Sends one byte, waiting while the transmit buffer is full.
    pub fn write_byte(&mut self, b: u8) {
        while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
        self.write_reg(DATA, b as u32);
    }

    /// Acknowledges the receive interrupt (the timer-driven images take bytes in its handler; a byte
    /// that arrives after this raises it again).
    pub fn clear_rx_interrupt(&mut self) {
        self.write_reg(INTSTATUS, INT_RX);
    }

    /// Receive overruns seen so far.
    pub fn rx_overruns(&self) -> u32 {
        self.rx_overruns
    }
}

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
        while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
        Ok(())
    }
}

/// Bytes the receive interrupt took from UART0 and [`IrqRx`] has not yet read: a single-producer
/// (the handler), single-consumer (the main loop) ring. The handler runs only while [`IrqRx::read`]
/// waits, so it never preempts a frame's work.
struct Ring {
    buf: [AtomicU8; RING],
    /// Bytes written by the handler (wrapping).
    head: AtomicU32,
    /// Bytes taken by the main loop (wrapping).
    tail: AtomicU32,
    /// Bytes the handler found no room for.
    lost: AtomicU32,
}

const RING: usize = 64;

static RX: Ring = Ring {
    buf: [const { AtomicU8::new(0) }; RING],
    head: AtomicU32::new(0),
    tail: AtomicU32::new(0),
    lost: AtomicU32::new(0),
};

/// UART0's receive interrupt for the lockstep images (through `DefaultHandler`): two register
/// accesses per byte, where polling took six. The latch is cleared before `DATA` is read: reading
/// `DATA` lets QEMU deliver the next byte, whose latch must not be cleared unseen.
pub fn on_uart0_rx() {
    let reg = |off: usize| (UART0_BASE + off) as *mut u32;
    // SAFETY: UART0's INTSTATUS and DATA registers; only this handler reads DATA while `IrqRx` is
    // in use (the lockstep image's only reader).
    let b = unsafe {
        write_volatile(reg(INTSTATUS), INT_RX);
        read_volatile(reg(DATA)) as u8
    };
    let head = RX.head.load(Ordering::Relaxed);
    if head.wrapping_sub(RX.tail.load(Ordering::Acquire)) as usize >= RING {
        RX.lost.fetch_add(1, Ordering::Relaxed);
        return;
    }
    RX.buf[head as usize % RING].store(b, Ordering::Relaxed);
    RX.head.store(head.wrapping_add(1), Ordering::Release);
}

/// The lockstep images' link: bytes from UART0's receive interrupt ([`on_uart0_rx`]), which is taken
/// only while a read waits, so a frame's work is never interrupted; bytes out through [`Uart`].
#[derive(Debug)]
pub struct IrqRx {
    uart: Uart,
}

impl IrqRx {
    /// Takes over `uart`'s receive side. Interrupts stay masked (PRIMASK) outside [`IrqRx::read`].
    pub fn new(uart: Uart) -> Self {
        IrqRx { uart }
    }

    /// Bytes lost because the ring was full (none while the main loop keeps up).
    pub fn lost(&self) -> u32 {
        RX.lost.load(Ordering::Relaxed)
    }
}

impl embedded_io::ErrorType for IrqRx {
    type Error = Infallible;
}

impl embedded_io::Read for IrqRx {
    /// Blocks (asleep) until a byte has arrived, then takes what the ring holds, up to `buf`'s length.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        if buf.is_empty() {
            return Ok(0);
        }
        loop {
            let tail = RX.tail.load(Ordering::Relaxed);
            let ready = RX.head.load(Ordering::Acquire).wrapping_sub(tail) as usize;
            if ready > 0 {
                let n = ready.min(buf.len());
                for (i, slot) in buf.iter_mut().take(n).enumerate() {
                    *slot = RX.buf[tail.wrapping_add(i as u32) as usize % RING].load(Ordering::Relaxed);
                }
                RX.tail.store(tail.wrapping_add(n as u32), Ordering::Release);
                return Ok(n);
            }
            // Masked, `wfi` returns once the receive interrupt is pending; unmasking then takes it
            // (the `isb` makes sure it is taken before the mask is set again).
            cortex_m::asm::wfi();
            // SAFETY: the only handler that can run here is `on_uart0_rx` (and the watchdog's NMI,
            // which runs regardless); neither touches state this loop holds.
            unsafe { cortex_m::interrupt::enable() };
            cortex_m::asm::isb();
            cortex_m::interrupt::disable();
        }
    }
}

impl embedded_io::Write for IrqRx {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        embedded_io::Write::write(&mut self.uart, buf)
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        embedded_io::Write::flush(&mut self.uart)
    }
}
