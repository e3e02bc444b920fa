/* STM32F411CE (WeAct "Black Pill"): 512 KiB flash, 128 KiB SRAM. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 512K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
STACK_SIZE = 2816; /* worst case ~2.2 KiB by the call graph (make size checks it fits) */
INCLUDE cortexm.ld
