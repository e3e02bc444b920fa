/*
 * startup.c - reset handler and vector table for the bare-metal Cortex-M
 * boards: copy .data from flash, zero .bss, paint the stack (so the
 * high-water mark can be measured), call main(). Faults land in
 * sr_board_fault() (report and stop) and interrupts in sr_board_irq(n),
 * both defined by each board.
 *
 * The first thing Reset_Handler does is point VTOR at this image's vector
 * table. After a real reset VTOR is 0 and address 0 aliases the image, so
 * that changes nothing; but a ROM bootloader that jumps to the image
 * without a reset (the STM32 DFU ROM after `dfu-util ... :leave`) leaves
 * VTOR, or the memory mapped at 0, pointing at its own table, and the
 * first interrupt would run the ROM's handler. The table sits at the start
 * of the image, so it has the 512-byte alignment VTOR needs for 112
 * entries.
 */
#include <stdint.h>
#include "cortexm.h"
#include "sr_board.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _sstack, _estack;

void Reset_Handler(void);

#define STACK_PAINT 0xC0FFEE11u

/* Every exception but Reset and SysTick: IRQs go to the board's
 * sr_board_irq(n), faults to sr_board_fault(exception number). */
static void fault_handler(void)
{
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    ipsr &= 0x1FFu;
    if (ipsr >= 16u) {
        sr_board_irq(ipsr - 16u);
    } else {
        sr_board_fault(ipsr);
    }
}

/* Word-wise over [from, to): the linker symbols are only addresses, so the
 * loops run on integers (comparing pointers to different objects is not C). */
static void fill(uintptr_t from, uintptr_t to, uint32_t value)
{
    for (; from < to; from += 4u) {
        *(volatile uint32_t *)from = value;
    }
}

static void systick_handler(void)
{
    sr_systick_isr();
}

#define F fault_handler
__attribute__((section(".vectors"), used)) static const sr_vectors_t vectors = {
    &_estack,
    { Reset_Handler, F, F, F, F, F, 0, 0, 0, 0, F, F, 0, F, systick_handler,
      F, F, F, F, F, F, F, F, F, F, F, F, F, F, F, F,
      F, F, F, F, F, F, F, F, F, F, F, F, F, F, F, F,
      F, F, F, F, F, F, F, F, F, F, F, F, F, F, F, F,
      F, F, F, F, F, F, F, F, F, F, F, F, F, F, F, F,
      F, F, F, F, F, F, F, F, F, F, F, F, F, F, F, F,
      F, F, F, F, F, F, F, F, F, F, F, F, F, F, F, F }
};
#undef F

void Reset_Handler(void)
{
    uintptr_t src = (uintptr_t)&_sidata, dst = (uintptr_t)&_sdata;
    uintptr_t sp;
    SCB_VTOR = (uint32_t)(uintptr_t)&vectors;
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    for (; dst < (uintptr_t)&_edata; dst += 4u, src += 4u) {
        *(volatile uint32_t *)dst = *(const volatile uint32_t *)src;
    }
    fill((uintptr_t)&_sbss, (uintptr_t)&_ebss, 0u);
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    fill((uintptr_t)&_sstack, sp - 64u, STACK_PAINT);
    (void)main();
    sr_board_fault(0);
}

/* Bytes of stack ever used (from the paint left untouched). */
uint32_t sr_stack_high_water(void)
{
    uintptr_t p = (uintptr_t)&_sstack, top = (uintptr_t)&_estack;
    while (p < top && *(const volatile uint32_t *)p == STACK_PAINT) {
        p += 4u;
    }
    return (uint32_t)(top - p);
}

