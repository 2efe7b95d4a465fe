//! The 16550 of the AST1030 (QEMU `ast1030-evb`): UART5 at 0x7E78_4000, registers 4 bytes apart,
//! receive FIFO of 16 bytes, its interrupt on external interrupt 8.

use core::ptr::{read_volatile, write_volatile};

/// UART5's base address on the AST1030.
pub const UART0_BASE: usize = 0x7E78_4000;

const RBR_THR: usize = 0x00;
const IER: usize = 0x04;
const FCR: usize = 0x08;
const LCR: usize = 0x0C;
const LSR: usize = 0x14;
const LSR_DR: u32 = 1 << 0;
const LSR_OE: u32 = 1 << 1;
const LSR_THRE: u32 = 1 << 5;
const IER_RDI: u32 = 1 << 0;
/// FIFO on, receive trigger at 14 bytes (turning the FIFO on clears both FIFOs).
const FCR_FIFO_14: u32 = 0x01 | 0xC0;

/// UART5's interrupt on the AST1030 (external interrupt 8).
#[derive(Clone, Copy, Debug)]
pub struct Uart0Rx;

// SAFETY: 8 is UART5's external interrupt number on the AST1030.
unsafe impl cortex_m::interrupt::InterruptNumber for Uart0Rx {
    fn number(self) -> u16 {
        8
    }
}

/// A polled 16550 with its FIFOs on.
#[derive(Debug)]
pub struct Uart {
    base: usize,
    rx_overruns: u32,
    /// A byte that was waiting in the receive register before the FIFO was turned on.
    early: Option<u8>,
}

impl Uart {
    /// 8N1, FIFOs on, the receive interrupt enabled so that reads can sleep in `wfi`.
    ///
    /// Turning the FIFO on empties it, so a byte that came before (the host may write as soon as
    /// QEMU connects, while this image boots) is taken out of the receive register first and
    /// handed out before the FIFO's. Without a FIFO the 16550 holds one byte and QEMU sends the
    /// next only once it is read, so at most the byte read here and the FIFO switch can cross.
    ///
    /// # Safety
    /// `base` must be UART5 of the AST1030, and no other `Uart` may drive it.
    pub unsafe fn new(base: usize) -> Self {
        let mut u = Uart { base, rx_overruns: 0, early: None };
        cortex_m::interrupt::disable();
        u.write_reg(LCR, 0x03);
        if u.read_reg(LSR) & LSR_DR != 0 {
            u.early = Some((u.read_reg(RBR_THR) & 0xFF) as u8);
        }
        u.write_reg(FCR, FCR_FIFO_14);
        u.write_reg(IER, IER_RDI);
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
        if let Some(b) = self.early.take() {
            return Some(b);
        }
        let lsr = self.read_reg(LSR);
        if lsr & LSR_OE != 0 {
            self.rx_overruns = self.rx_overruns.saturating_add(1);
        }
        if lsr & LSR_DR != 0 {
            Some((self.read_reg(RBR_THR) & 0xFF) as u8)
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
            cortex_m::peripheral::NVIC::unpend(Uart0Rx);
            if self.read_reg(LSR) & LSR_DR == 0 {
                cortex_m::asm::wfi();
            }
        }
    }

    /// Sends one byte, waiting while the transmit holding register is full.
    pub fn write_byte(&mut self, b: u8) {
        while self.read_reg(LSR) & LSR_THRE == 0 {}
        self.write_reg(RBR_THR, b as u32);
    }

    /// Nothing to acknowledge: the 16550's receive interrupt follows its FIFO.
    pub fn clear_rx_interrupt(&mut self) {}

    /// Nothing to wait for: QEMU sends each byte as it is written.
    pub fn flush_tx(&mut self) {}

    /// Receive overruns seen so far.
    pub fn rx_overruns(&self) -> u32 {
        self.rx_overruns
    }
}
