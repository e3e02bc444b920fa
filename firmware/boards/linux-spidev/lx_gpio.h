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

/* Open chip: a name ("gpiochip4"), a path ("/dev/gpiochip4") or a label
 * ("pinctrl-rp1"); NULL: the default chip, lx_gpio_pick over the chips
 * there are. Returns NULL with a sentence in err (also when the chip's
 * info cannot be read). */
lx_gpio_t *lx_gpio_open(const char *chip, const char *consumer, char *err, size_t errlen);

/* What was opened, for the start-up line: "gpiochip4 [pinctrl-rp1], 54 lines". */
const char *lx_gpio_describe(const lx_gpio_t *g);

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

/* ---- shared by both APIs (lx_gpio_chips.c) ---- */

/* The default chip among n (names[i] "gpiochipN", labels[i] its label,
 * NULL if unreadable): the header's GPIOs are the SoC's pin controller,
 * so the first label of LX_GPIO_LABELS any chip has (lowest index on a
 * tie), else the chip named gpiochip0, else -1. On a Raspberry Pi 5 with
 * a kernel before ~6.6.45 the header is gpiochip4 (pinctrl-rp1), and
 * gpiochip0 (gpio-brcmstb) has lines 18, 25 and 27 too, so a fixed
 * "gpiochip0" would open without error and drive nothing on the header. */
#define LX_GPIO_LABELS { "pinctrl-rp1", "pinctrl-bcm2711", "pinctrl-bcm2835" }
int lx_gpio_pick(const char *const *names, const char *const *labels, size_t n);

/* The GPIO chips in dir (normally "/dev"): up to max names "gpiochipN"
 * into names[i] (LX_GPIO_NAME_MAX each), in order of N. Returns how many. */
#define LX_GPIO_NAME_MAX 32
#define LX_GPIO_CHIPS_MAX 32
size_t lx_gpio_list(const char *dir, char (*names)[LX_GPIO_NAME_MAX], size_t max);

#endif
