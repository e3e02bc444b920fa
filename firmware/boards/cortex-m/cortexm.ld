/*
 * cortexm.ld - sections for the bare-metal Cortex-M boards. The board's
 * linker script defines the FLASH and RAM regions and STACK_SIZE, then
 * INCLUDEs this. Flash layout: the board's boot block, if it has one (a
 * board that needs one - the RP2040's second stage - defines SR_BOOT_SIZE
 * and puts its code in section .sr_boot; it is padded to SR_BOOT_SIZE
 * bytes), then the vector table and code. RAM layout: .data, .bss, then the stack (painted at reset
 * so its high-water mark can be read), then .vpanel (NOLOAD: the virtual
 * panel's GRAM, which stands for the LCD's own memory, not the board's).
 */
ENTRY(Reset_Handler)

SECTIONS
{
    .sr_boot : {
        KEEP(*(.sr_boot .sr_boot.*))
        _sr_boot_code_end = .;
        . = DEFINED(SR_BOOT_SIZE) ? SR_BOOT_SIZE : .;
    } > FLASH

    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

    _sidata = LOADADDR(.data);
    .data : {
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > FLASH

    .bss (NOLOAD) : {
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(8);
        _ebss = .;
    } > RAM

    .stack (NOLOAD) : {
        _sstack = .;
        . += STACK_SIZE;
        . = ALIGN(8);
        _estack = .;
    } > RAM

    .vpanel (NOLOAD) : { *(.vpanel .vpanel.*) } > RAM

    /* Facts for `make size`, not loaded. */
    .sr_info 0 (INFO) : { KEEP(*(.sr_info)) }

    /DISCARD/ : { *(.ARM.attributes) *(.comment) }
}
