/* RP2040 on the Raspberry Pi Pico: 2 MiB QSPI flash at 0x10000000 (XIP),
 * 256 KiB of striped SRAM (banks 0-3) at 0x20000000. The 4 KiB banks 4 and
 * 5 (0x20040000, 0x20041000) are left alone: bank 4 is core 1's stack
 * (CORES=2), and the bootrom copies the boot block to the top of bank 5.
 * All code runs from flash through the 16 KiB XIP cache. The first 256 bytes of flash are the second
 * stage boot block (boot2.c), so the vector table lands at 0x10000100. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x10000000, LENGTH = 2048K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 256K
}
STACK_SIZE = 3072; /* worst case ~2.7 KiB by the call graph (make size) */
SR_BOOT_SIZE = 256;
INCLUDE cortexm.ld
ASSERT(_sr_boot_code_end - ORIGIN(FLASH) <= 252, "boot2 does not fit in 252 bytes (the CRC takes the last 4)")
ASSERT(ADDR(.text) == 0x10000100, "the vector table must follow the boot block at 0x10000100")
