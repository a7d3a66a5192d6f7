/* QEMU's mps2-an386 (Cortex-M4F): code in ZBT SSRAM1 at 0, data in SSRAM2/3. A board's
   own memory map goes here instead. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
