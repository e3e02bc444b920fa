/*
 * semihost.c - the two semihosting calls the QEMU boards need: SYS_WRITE0
 * (0x04) and SYS_EXIT (0x18) with ADP_Stopped_ApplicationExit (0x20026,
 * QEMU exits 0) or ADP_Stopped_RunTimeErrorUnknown (0x20023, QEMU exits 1),
 * made with `bkpt 0xAB` as ARMv7-M semihosting specifies.
 */
#include <stdint.h>
#include "semihost.h"

static uint32_t semihost(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void sr_sh_puts(const char *s)
{
    (void)semihost(0x04u, s);
}

void sr_sh_put_dec(const char *label, uint32_t v)
{
    char buf[48];
    char digits[12];
    uint32_t i = 0, k = 0;
    while (i < 30u && label[i] != '\0') {
        buf[i] = label[i];
        i++;
    }
    do {
        digits[k++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (k > 0u) {
        buf[i++] = digits[--k];
    }
    buf[i++] = '\n';
    buf[i] = '\0';
    sr_sh_puts(buf);
}

void sr_sh_exit(int ok)
{
    (void)semihost(0x18u, (const void *)(uintptr_t)(ok ? 0x20026u : 0x20023u));
    for (;;) {
    }
}
