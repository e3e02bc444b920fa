/*
 * semihost.h - ARM semihosting for the boards that run under QEMU
 * (-semihosting-config enable=on): messages to the host's stdout/stderr and
 * an exit status. On hardware without a debugger a semihosting call
 * faults, so only QEMU boards use these.
 */
#ifndef SR_SEMIHOST_H
#define SR_SEMIHOST_H

#include <stdint.h>

/* Write a NUL-terminated string. */
void sr_sh_puts(const char *s);

/* Write label, then v in decimal, then a newline. */
void sr_sh_put_dec(const char *label, uint32_t v);

/* End the program: QEMU exits 0 if ok, else 1. Does not return. */
void sr_sh_exit(int ok);

#endif
