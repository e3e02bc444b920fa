/*
 * systick.c - a 32-bit tick counter from the 24-bit SysTick.
 *
 * SysTick counts down from 0xFFFFFF at the core clock; its interrupt adds
 * one to `wraps`. A reader takes VAL with interrupts off and checks the
 * pending bit: if the wrap happened but its interrupt has not run yet, it
 * re-reads VAL (now certainly after the wrap) and counts the wrap itself,
 * so the count never runs backwards. Ticks = wraps * 2^24 + (0xFFFFFF - VAL),
 * 56 bits wide; the 32-bit reading is that modulo 2^32, which is all a
 * difference of two readings needs.
 */
#include "cortexm.h"

static volatile uint32_t wraps; /* 2^32 wraps of 2^24 ticks: never, in practice */

void sr_systick_init(void)
{
    SYST_RVR = 0x00FFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CPUCLK;
    /* VAL reads 0 until the first tick loads RVR, which is no wrap: wait
     * for the load so the count starts at 0 and never steps back. */
    while (SYST_CVR == 0u) {
    }
}

void sr_systick_isr(void)
{
    wraps++;
}

uint32_t sr_systick_now(void)
{
    return (uint32_t)sr_systick_now64();
}

uint64_t sr_systick_now64(void)
{
    uint32_t w, v;
    sr_irq_disable();
    v = SYST_CVR;
    w = wraps;
    if (SCB_ICSR & SCB_ICSR_PENDSTSET) {
        v = SYST_CVR;
        w++;
    }
    sr_irq_enable();
    return ((uint64_t)w << 24) + (0x00FFFFFFu - v);
}
