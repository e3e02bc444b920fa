/*
 * lx_bus.c - sr_bus_t over spidev + GPIO. DC is only written when it
 * changes (a GPIO write is a system call); command bytes go with DC low,
 * parameters and pixels with DC high. Pixels are packed big-endian into
 * the 4 KiB buffer and each full buffer is one lx_spi_write (which splits
 * again if spidev's bufsiz is smaller).
 */
#include <errno.h>
#include <time.h>

#include "lx_bus.h"

static int set_dc(lx_bus_t *b, int level)
{
    if (b->dc != level) {
        if (b->pins.set(b->pins.ctx, LX_PIN_DC, level) < 0) {
            return SR_EBUS_PIN;
        }
        b->dc = level;
        b->dc_toggles++;
    }
    return 0;
}

static int bus_cmd(void *ctx, uint8_t cmd)
{
    lx_bus_t *b = ctx;
    int err = set_dc(b, 0);
    if (err) {
        return err;
    }
    return lx_spi_write(b->spi, &cmd, 1) < 0 ? SR_EBUS_IO : 0;
}

static int bus_data(void *ctx, const uint8_t *data, uint32_t n)
{
    lx_bus_t *b = ctx;
    int err = set_dc(b, 1);
    if (err) {
        return err;
    }
    return lx_spi_write(b->spi, data, n) < 0 ? SR_EBUS_IO : 0;
}

static int bus_pixels(void *ctx, const uint16_t *px, uint32_t n)
{
    lx_bus_t *b = ctx;
    uint32_t i = 0;
    int err = set_dc(b, 1);
    if (err) {
        return err;
    }
    while (i < n) {
        uint32_t k = 0;
        for (; i < n && k + 2u <= sizeof b->buf; i++) {
            b->buf[k++] = (uint8_t)(px[i] >> 8);
            b->buf[k++] = (uint8_t)(px[i] & 0xFFu);
        }
        if (lx_spi_write(b->spi, b->buf, k) < 0) {
            return SR_EBUS_IO;
        }
    }
    return 0;
}

static int bus_wait(void *ctx)
{
    (void)ctx;
    return 0;
}

static int bus_pin(void *ctx, uint8_t pin, uint8_t level)
{
    lx_bus_t *b = ctx;
    int slot = pin == SR_PIN_RESET ? LX_PIN_RESET : LX_PIN_BL;
    return b->pins.set(b->pins.ctx, slot, level) < 0 ? SR_EBUS_PIN : 0;
}

static void bus_delay(void *ctx, uint16_t ms)
{
    struct timespec ts;
    (void)ctx;
    ts.tv_sec = ms / 1000u;
    ts.tv_nsec = (long)(ms % 1000u) * 1000000L;
    while (nanosleep(&ts, &ts) < 0 && errno == EINTR) {
    }
}

void lx_bus_init(lx_bus_t *b, lx_spi_t *spi, const lx_pins_t *pins, sr_bus_t *out)
{
    b->spi = spi;
    b->pins = *pins;
    b->dc = -1;
    b->dc_toggles = 0;
    out->ctx = b;
    out->write_cmd = bus_cmd;
    out->write_data = bus_data;
    out->write_pixels = bus_pixels;
    out->wait = bus_wait;
    out->set_pin = bus_pin;
    out->delay_ms = bus_delay;
}
