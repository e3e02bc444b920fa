/*
 * systick.c - a 32-bit tick counter from the 24-bit SysTick.
 *
 * SysTick counts down from 0xFFFFFF at the core clock; its interrupt adds
 * one to `wraps`. A reader takes VAL with interrupts off, away from a
 * reload (see sr_systick_now64), and counts a wrap whose interrupt is
 * still pending itself, so the count never runs backwards. Ticks = wraps *
 * 2^24 + (0xFFFFFF - VAL), 56 bits wide; the 32-bit reading is that modulo
 * 2^32, which is all a difference of two readings needs.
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

/* Reads near a reload wait until it has passed: for GUARD ticks after one,
 * the wrap's pending bit may not show yet (QEMU raises it when it next runs
 * its timers, a few instructions after VAL has reloaded: such a reading
 * came out one period low, and a STATS figure of 11 million instructions
 * a pixel), and at VAL = 0 it already shows for the period that is ending.
 * Away from a reload a wrap ISR has run or is pending, never half-done.
 * The wait is under GUARD ticks, on 2 GUARD in 2^24 readings. */
#define GUARD 64u

uint64_t sr_systick_now64(void)
{
    uint32_t w, v;
    for (;;) {
        sr_irq_disable();
        v = SYST_CVR;
        if (v >= GUARD && v <= 0x00FFFFFFu - GUARD) {
            break;
        }
        sr_irq_enable(); /* let the reload and its interrupt pass */
    }
    w = wraps;
    if (SCB_ICSR & SCB_ICSR_PENDSTSET) {
        w++; /* (a wrap pending here came GUARD ticks or more before v) */
    }
    sr_irq_enable();
    return ((uint64_t)w << 24) + (0x00FFFFFFu - v);
}
