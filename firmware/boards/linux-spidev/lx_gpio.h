/*
 * lx_gpio.h - output lines through libgpiod, v1 (1.6: Debian 12, Raspberry
 * Pi OS bookworm) or v2 (Debian 13) API, chosen at build time by which of
 * lx_gpio_v1.c / lx_gpio_v2.c is linked (GPIOD_API=1|2, default from
 * pkg-config). Up to LX_GPIO_SLOTS lines, addressed by slot number.
 */
#ifndef LX_GPIO_H
#define LX_GPIO_H

#include <stddef.h>

#define LX_GPIO_SLOTS 4

typedef struct lx_gpio lx_gpio_t;

/* Open chip ("gpiochip0", "/dev/gpiochip0" or, with v1, a label). Returns
 * NULL with a sentence in err. */
lx_gpio_t *lx_gpio_open(const char *chip, const char *consumer, char *err, size_t errlen);

/* Request line `offset` as an output at `initial` in `slot` (0..3).
 * Returns 0, or -1 with a sentence in err (no such line, line busy and
 * who holds it, permission). */
int lx_gpio_output(lx_gpio_t *g, int slot, unsigned int offset, int initial, char *err,
                   size_t errlen);

/* Drive slot's line to value (0/1). Returns 0 or -1. */
int lx_gpio_set(lx_gpio_t *g, int slot, int value);

/* Release every line and the chip. */
void lx_gpio_close(lx_gpio_t *g);

/* "libgpiod v1" or "libgpiod v2". */
const char *lx_gpio_api(void);

#endif
