/*
 * calibrate.c - checks the mps2-an385 counter's scale on QEMU: runs a loop
 * of exactly 2 x N instructions (subs + bne) between two SysTick readings
 * and reports, by semihosting, "ticks T for I instructions". Under
 * -icount shift=0 T x 40 must equal I (plus the few instructions of the
 * readings), which is what counter_scale = 40 in board.c claims. Then it
 * reads the 64-bit count back to back across two SysTick wraps and
 * reports "steps back B, jumps J": readings that ran backwards, and ones
 * more than 2^12 ticks past the one before (a wrap counted twice).
 * Built and run by tests/test_qemu_counter.py.
 */
#include <stdint.h>
#include "cortexm.h"
#include "sr_board.h"

void sr_board_fault(uint32_t exception) { (void)exception; for (;;) { } }
void sr_board_irq(uint32_t irq) { (void)irq; }

static void semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
}

static uint32_t put(char *buf, uint32_t i, uint32_t v)
{
    char tmp[12];
    uint32_t k = 0;
    do {
        tmp[k++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (k > 0u) {
        buf[i++] = tmp[--k];
    }
    return i;
}

int main(void)
{
    static char buf[64];
    static const char a[] = "ticks ", b[] = " for ", c[] = " instructions\n";
    uint32_t n = 5000000u, instr = 2u * n, t0, t1, i = 0, k;
    sr_systick_init();
    t0 = sr_systick_now();
    __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc");
    t1 = sr_systick_now();
    for (k = 0; a[k]; k++) { buf[i++] = a[k]; }
    i = put(buf, i, t1 - t0);
    for (k = 0; b[k]; k++) { buf[i++] = b[k]; }
    i = put(buf, i, instr);
    for (k = 0; c[k]; k++) { buf[i++] = c[k]; }
    buf[i] = '\0';
    semihost(0x04u, buf);
    {
        static const char d[] = "steps back ", e[] = ", jumps ";
        uint64_t prev = sr_systick_now64(), end = prev + (2u << 24) + 4096u, t;
        uint32_t back = 0, jumps = 0;
        do {
            t = sr_systick_now64();
            back += t < prev;
            jumps += t > prev + 4096u;
            prev = t;
        } while (t < end);
        i = 0;
        for (k = 0; d[k]; k++) { buf[i++] = d[k]; }
        i = put(buf, i, back);
        for (k = 0; e[k]; k++) { buf[i++] = e[k]; }
        i = put(buf, i, jumps);
        buf[i++] = '\n';
        buf[i] = '\0';
        semihost(0x04u, buf);
    }
    semihost(0x18u, (const void *)(uintptr_t)0x20026u);
    return 0;
}
