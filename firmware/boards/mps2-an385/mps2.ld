/* QEMU mps2-an385: code in ZBT SSRAM1 (4 MiB at 0), data in SSRAM2/3. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
STACK_SIZE = 3072; /* worst case ~2.2 KiB by the call graph (make size) */
INCLUDE cortexm.ld
