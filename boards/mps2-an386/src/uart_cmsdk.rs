//! The CMSDK APB UART (Arm DDI 0479) of the mps2-an386: UART0 at 0x4000_4000.
//!
//! No crate exists for this board, so this is the whole driver: polled, one byte at a time,
//! implementing `embedded-io`'s `Read`/`Write` so the main loop is not tied to the board.

use core::ptr::{read_volatile, write_volatile};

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

    /// Waits until the transmit buffer has taken the last byte.
    pub fn flush_tx(&mut self) {
        while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
    }

    /// Receive overruns seen so far.
    pub fn rx_overruns(&self) -> u32 {
        self.rx_overruns
    }
}
