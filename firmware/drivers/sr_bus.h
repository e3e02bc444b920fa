/*
 * sr_bus.h - the bus seam under the panel driver.
 *
 * A panel on a 4-wire SPI (MIPI-DBI type C option 3) bus needs exactly these
 * calls: a command byte with DC low, parameter bytes with DC high, pixel
 * words with DC high (possibly asynchronous, e.g. DMA), a wait for the bus to
 * go idle, a pin (reset, backlight) and a delay. A board, the simulator or a
 * test fills one sr_bus_t; the driver (sr_panel.h, sr_mipi.c) calls nothing
 * else.
 *
 * Every call returns 0 or a negative SR_EBUS_* code; the driver propagates
 * the code unchanged.
 */
#ifndef SR_BUS_H
#define SR_BUS_H

#include <stdint.h>

enum sr_bus_error {
    SR_EBUS_IO = -100,      /* the transfer failed (e.g. an ioctl error) */
    SR_EBUS_PIN = -101,     /* a pin could not be set */
    SR_EBUS_TIMEOUT = -102, /* the bus did not go idle in time */
    SR_EBUS_PROTOCOL = -103 /* the device on the bus rejected the stream
                              (virtual panel: see sr_vpanel_error()) */
};

/* Pins a bus may drive besides SCK/MOSI/CS/DC. A board without the pin
 * accepts the call and does nothing. level: 0 low, 1 high. */
enum sr_bus_pin {
    SR_PIN_RESET = 0,    /* panel RESX, active low */
    SR_PIN_BACKLIGHT = 1 /* backlight enable, active high */
};

typedef struct {
    void *ctx;
    /* One command byte, DC low, CS framing the byte. Blocking. */
    int (*write_cmd)(void *ctx, uint8_t cmd);
    /* n parameter bytes, DC high, in order. Blocking. */
    int (*write_data)(void *ctx, const uint8_t *data, uint32_t n);
    /* n pixel words, DC high, each word most significant byte first (what
     * SPI in 16-bit frame mode sends). May return before the transfer ends;
     * px must stay unchanged until wait() returns. Boards without DMA block. */
    int (*write_pixels)(void *ctx, const uint16_t *px, uint32_t n);
    /* Return when the last write_pixels has left the bus. */
    int (*wait)(void *ctx);
    /* Drive pin (enum sr_bus_pin) to level. */
    int (*set_pin)(void *ctx, uint8_t pin, uint8_t level);
    /* Sleep at least ms milliseconds. */
    void (*delay_ms)(void *ctx, uint16_t ms);
} sr_bus_t;

#endif /* SR_BUS_H */
