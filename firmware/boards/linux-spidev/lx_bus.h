/*
 * lx_bus.h - the panel bus seam (sr_bus.h) over spidev and three GPIO
 * lines: DC, RESET, backlight. spidev sends bytes, so pixel words are
 * turned MSB first into a buffer and written in spidev-sized transfers;
 * writes block (no DMA here), so wait() has nothing to wait for.
 */
#ifndef LX_BUS_H
#define LX_BUS_H

#include <stdint.h>
#include "lx_spi.h"
#include "sr_bus.h"

enum { LX_PIN_DC = 0, LX_PIN_RESET = 1, LX_PIN_BL = 2 };

/* Drive GPIO slot (LX_PIN_*) to value; 0 or -1. */
typedef struct {
    void *ctx;
    int (*set)(void *ctx, int slot, int value);
} lx_pins_t;

#define LX_BUS_CHUNK 4096u

typedef struct {
    lx_spi_t *spi;
    lx_pins_t pins;
    int dc;                    /* DC level now, -1 before the first write */
    uint32_t dc_toggles;       /* DC changes (each costs a GPIO write) */
    uint8_t buf[LX_BUS_CHUNK];
} lx_bus_t;

/* Join spi and pins into *out (whose ctx is b). */
void lx_bus_init(lx_bus_t *b, lx_spi_t *spi, const lx_pins_t *pins, sr_bus_t *out);

#endif
