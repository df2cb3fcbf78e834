/* QEMU mps2-an386 (Cortex-M4F): 4 MB ZBT SSRAM for code at 0, 4 MB for data at 0x20000000. */
MEMORY
{
  FLASH : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   : ORIGIN = 0x20000000, LENGTH = 4M
}
