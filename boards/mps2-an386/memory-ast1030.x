/* QEMU ast1030-evb (Cortex-M4F, 768 KiB SRAM at 0x0): code in the first 512 KiB, data in 64 KiB
   from 0x8_0000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 512K
  RAM   : ORIGIN = 0x00080000, LENGTH = 64K
}
