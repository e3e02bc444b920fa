/* TI Stellaris LM3S6965 (QEMU lm3s6965evb): 256 KiB flash, 64 KiB SRAM. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 64K
}
STACK_SIZE = 3072; /* worst case ~2.2 KiB by the call graph (make size) */
INCLUDE cortexm.ld
