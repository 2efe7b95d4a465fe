/* QEMU mps2-an386 (Cortex-M4F): code in SSRAM1 at 0x0, data in SSRAM2 at 0x2000_0000.
   RAM is given 64 KiB here (the board has 4 MiB) so that stack painting and the high-water scan
   stay short; the budget goal is 16 KiB of RAM including the stack. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 64K
}
