/*
 * test_panel.c - the MIPI-DCS driver against the virtual panel.
 *
 * For every panel x rotation: the driver draws a synthetic image (every
 * pixel distinct in all three channels, so a colour-order, inversion,
 * mirror or offset mistake changes it) through a DMA-like bus that only
 * moves pixels when the driver waits; the glass must equal the image turned
 * r quarter turns clockwise (turned here by repeated rotation of an array,
 * not by the panel's own formulas). Then every kind of protocol misuse must
 * be reported by the decoder, and every kind of call misuse by the driver,
 * and descriptors with one wrong field must be caught.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sr_panel.h"
#include "sr_app.h" /* the progressive passes */
#include "sr_vpanel.h"
#include "sr_test.h"

#define GRAM_WORDS (240u * 320u)
static uint16_t gram[GRAM_WORDS];
static uint16_t image[320 * 320], turned[320 * 320], tmp[320 * 320];

/* A DMA-like bus: write_pixels only records the buffer; the bytes reach the
 * panel when the driver calls wait(). Starting a transfer while one is in
 * flight is recorded as an overlap. */
typedef struct {
    sr_vpanel_t vp;
    sr_bus_t inner;
    const uint16_t *px;
    uint32_t n;
    int overlaps;
} dma_bus_t;

static int d_cmd(void *c, uint8_t cmd) { dma_bus_t *d = c; return d->inner.write_cmd(d->inner.ctx, cmd); }
static int d_data(void *c, const uint8_t *p, uint32_t n) { dma_bus_t *d = c; return d->inner.write_data(d->inner.ctx, p, n); }
static int d_pixels(void *c, const uint16_t *px, uint32_t n)
{
    dma_bus_t *d = c;
    if (d->px != NULL) {
        d->overlaps++;
    }
    d->px = px;
    d->n = n;
    return 0;
}
static int d_wait(void *c)
{
    dma_bus_t *d = c;
    int err = 0;
    if (d->px != NULL) {
        err = d->inner.write_pixels(d->inner.ctx, d->px, d->n);
        d->px = NULL;
    }
    return err;
}
static int d_pin(void *c, uint8_t pin, uint8_t level) { dma_bus_t *d = c; return d->inner.set_pin(d->inner.ctx, pin, level); }
static void d_delay(void *c, uint16_t ms) { dma_bus_t *d = c; d->inner.delay_ms(d->inner.ctx, ms); }

static void dma_bus_init(dma_bus_t *d, sr_bus_t *bus, const char *model)
{
    memset(d, 0, sizeof *d);
    memset(gram, 0x5A, sizeof gram);
    if (sr_vpanel_init(&d->vp, sr_vpanel_model_find(model), gram, GRAM_WORDS) != 0) {
        printf("FAIL: no virtual panel model %s\n", model);
        exit(1);
    }
    sr_vpanel_bus(&d->vp, &d->inner);
    bus->ctx = d;
    bus->write_cmd = d_cmd;
    bus->write_data = d_data;
    bus->write_pixels = d_pixels;
    bus->wait = d_wait;
    bus->set_pin = d_pin;
    bus->delay_ms = d_delay;
}

static uint16_t pattern(uint32_t x, uint32_t y, uint32_t seed)
{
    uint32_t r = (x * 7u + y * 3u + seed) & 31u, g = (x * 5u + y * 11u + seed) & 63u;
    uint32_t b = (x * 13u + y * 17u + seed * 3u + 1u) & 31u;
    return (uint16_t)((r << 11) | (g << 5) | b);
}

/* dst = src (w x h) turned a quarter clockwise (h x w). */
static void turn_cw(uint16_t *dst, const uint16_t *src, uint32_t w, uint32_t h)
{
    uint32_t x, y;
    for (y = 0; y < h; y++) {
        for (x = 0; x < w; x++) {
            dst[x * h + (h - 1u - y)] = src[y * w + x];
        }
    }
}

/* Draw image (w x h) through the driver; returns the first error. If
 * scribble, each line buffer is overwritten as soon as the contract allows
 * (after the next line() returns). */
static int draw(sr_mipi_t *dev, uint16_t w, uint16_t h, int scribble)
{
    static uint16_t buf[2][320];
    uint16_t y;
    int err = sr_mipi_begin(dev, w, h);
    if (err) {
        return err;
    }
    for (y = 0; y < h; y++) {
        uint16_t *b = buf[y & 1u];
        memcpy(b, &image[(uint32_t)y * w], 2u * w);
        err = sr_mipi_line(dev, y, b, w);
        if (err) {
            return err;
        }
        if (scribble) {
            memset(buf[(y + 1u) & 1u], 0xA5, sizeof buf[0]);
        }
    }
    return sr_mipi_end(dev);
}

/* Glass of d (native orientation) equals image turned r times? Returns the
 * number of differing pixels. */
static uint32_t glass_diff(dma_bus_t *d, uint16_t w, uint16_t h, uint8_t r)
{
    uint16_t line[320];
    uint32_t cw = w, ch = h, i, gx, gy, bad = 0;
    const sr_vpanel_model_t *m = d->vp.model;
    memcpy(turned, image, 2u * w * h);
    for (i = 0; i < r; i++) {
        uint32_t t;
        turn_cw(tmp, turned, cw, ch);
        memcpy(turned, tmp, 2u * cw * ch);
        t = cw; cw = ch; ch = t;
    }
    if (cw != m->glass_w || ch != m->glass_h) {
        return 0xFFFFFFFFu;
    }
    for (gy = 0; gy < ch; gy++) {
        sr_vpanel_glass_line(&d->vp, (uint16_t)gy, line);
        for (gx = 0; gx < cw; gx++) {
            bad += line[gx] != turned[gy * cw + gx];
        }
    }
    return bad;
}

static void fill_image(uint16_t w, uint16_t h, uint32_t seed)
{
    uint32_t x, y;
    for (y = 0; y < h; y++) {
        for (x = 0; x < w; x++) {
            image[y * w + x] = pattern(x, y, seed);
        }
    }
}

static void test_every_panel_and_rotation(void)
{
    size_t i;
    uint8_t r;
    for (i = 0; sr_panels[i] != NULL; i++) {
        const sr_panel_desc_t *p = sr_panels[i];
        CHECK(sr_panel_find(p->name) == p, "sr_panel_find(%s)", p->name);
        if (p->flags & SR_PANEL_SSD0323) {
            continue; /* not MIPI DCS: test_ssd0323() */
        }
        for (r = 0; r < 4; r++) {
            dma_bus_t d;
            sr_bus_t bus;
            sr_mipi_t dev;
            uint16_t line[320], y, x;
            uint32_t bad;
            int err;
            dma_bus_init(&d, &bus, p->name);
            err = sr_mipi_init(&dev, p, &bus, r);
            CHECK(err == 0, "%s rot %u: init %d (%s, panel: %s)", p->name, r, err,
                  sr_mipi_strerror(err), sr_vpanel_strerror(d.vp.err));
            CHECK(dev.width == ((r & 1u) ? p->height : p->width), "%s rot %u width", p->name, r);
            fill_image(dev.width, dev.height, (uint32_t)(i * 4u + r));
            err = draw(&dev, dev.width, dev.height, 1);
            CHECK(err == 0 && sr_vpanel_sync(&d.vp) == 0, "%s rot %u: draw %d panel %s", p->name,
                  r, err, sr_vpanel_strerror(d.vp.err));
            CHECK(d.overlaps == 0, "%s rot %u: %d transfers started before the last one ended",
                  p->name, r, d.overlaps);
            bad = glass_diff(&d, dev.width, dev.height, r);
            CHECK(bad == 0, "%s rot %u: %u glass pixels differ from the image turned %u times",
                  p->name, r, bad, r);
            for (y = 0, bad = 0; y < dev.height; y++) {
                sr_vpanel_view_line(&d.vp, r, y, line, dev.width);
                for (x = 0; x < dev.width; x++) {
                    bad += line[x] != image[(uint32_t)y * dev.width + x];
                }
            }
            CHECK(bad == 0, "%s rot %u: view_line differs in %u pixels", p->name, r, bad);
            CHECK(d.vp.pixels == (uint32_t)dev.width * dev.height, "%s rot %u: pixel count",
                  p->name, r);
            CHECK(dev.pixel_bytes == 2u * dev.width * dev.height, "%s pixel bytes", p->name);
            /* a second, smaller frame: top-left of the rotated glass */
            fill_image(17, 9, 99);
            err = draw(&dev, 17, 9, 0);
            CHECK(err == 0, "%s rot %u: small frame %d", p->name, r, err);
            for (y = 0, bad = 0; y < 9; y++) {
                sr_vpanel_view_line(&d.vp, r, y, line, 17);
                for (x = 0; x < 17; x++) {
                    bad += line[x] != image[(uint32_t)y * 17u + x];
                }
            }
            CHECK(bad == 0, "%s rot %u: small frame differs in %u pixels", p->name, r, bad);
        }
    }
}

/* A copy of a descriptor with one field changed must not pass. */
static uint32_t draw_with(const sr_panel_desc_t *p, uint8_t r, int *err_out)
{
    dma_bus_t d;
    sr_bus_t bus;
    sr_mipi_t dev;
    int err;
    dma_bus_init(&d, &bus, "st7789-240x240");
    if (strcmp(p->name, "st7789-240x240") != 0) {
        dma_bus_init(&d, &bus, p->name);
    }
    err = sr_mipi_init(&dev, p, &bus, r);
    if (!err) {
        fill_image(dev.width, dev.height, 7);
        err = draw(&dev, dev.width, dev.height, 0);
    }
    *err_out = err ? err : sr_vpanel_sync(&d.vp);
    return *err_out ? 0 : glass_diff(&d, dev.width, dev.height, r);
}

static void test_wrong_descriptors(void)
{
    const sr_panel_desc_t *good = sr_panel_find("st7789-240x240");
    const sr_panel_desc_t *ili = sr_panel_find("ili9341-240x320");
    sr_panel_desc_t p;
    int err;
    uint32_t bad;
    static uint8_t table[256];

    p = *good; p.flags ^= SR_PANEL_BGR;
    bad = draw_with(&p, 0, &err);
    CHECK(err == 0 && bad > 0, "BGR flag flipped went unnoticed (err %d bad %u)", err, bad);
    p = *good; p.flags ^= SR_PANEL_INVERT;
    bad = draw_with(&p, 1, &err);
    CHECK(err == 0 && bad > 0, "inversion flipped went unnoticed");
    p = *good; p.y_off[2] = 0;
    bad = draw_with(&p, 2, &err);
    CHECK(err == SR_EBUS_PROTOCOL, "wrong rotation-2 offset not caught (err %d)", err);
    p = *good; p.madctl[1] = good->madctl[3]; p.x_off[1] = good->x_off[3];
    p.y_off[1] = good->y_off[3];
    bad = draw_with(&p, 1, &err);
    CHECK(err == 0 && bad > 0, "rotation 1 drawn as rotation 3 went unnoticed");
    p = *ili; p.madctl[0] = 0;
    bad = draw_with(&p, 0, &err);
    CHECK(err == 0 && bad > 0, "ILI9341 without its column mirror went unnoticed");

    /* little-endian pixels: the table must set RAMCTRL's endian bit */
    memcpy(table, good->init, good->init_len);
    table[good->init_len + 0] = 0xB0;
    table[good->init_len + 1] = 2;
    table[good->init_len + 2] = 0x00;
    table[good->init_len + 3] = 0xF8;
    p = *good; p.flags |= SR_PANEL_PIX_LE; p.init = table; p.init_len = (uint16_t)(good->init_len + 4u);
    bad = draw_with(&p, 3, &err);
    CHECK(err == 0 && bad == 0, "LE panel with RAMCTRL: err %d, %u pixels differ", err, bad);
    p.init = good->init; p.init_len = good->init_len;
    bad = draw_with(&p, 3, &err);
    CHECK(err == 0 && bad > 0, "LE pixels without RAMCTRL went unnoticed");

    /* a table without COLMOD */
    memcpy(table, good->init, 6);      /* SWRESET + SLPOUT entries */
    p = *good; p.init = table; p.init_len = 6;
    draw_with(&p, 0, &err);
    CHECK(err == SR_EBUS_PROTOCOL, "pixels without COLMOD not caught (err %d)", err);
    /* SWRESET without its delay */
    table[0] = 0x01; table[1] = 0; table[2] = 0x11; table[3] = SR_INIT_DELAY; table[4] = 120;
    p.init_len = 5;
    draw_with(&p, 0, &err);
    CHECK(err == SR_EBUS_PROTOCOL, "SLPOUT right after SWRESET not caught (err %d)", err);
    /* a truncated table */
    p.init = good->init; p.init_len = 4;
    draw_with(&p, 0, &err);
    CHECK(err == SR_EPANEL_TABLE, "truncated table not caught (err %d)", err);
}

/* Decoder misuse, byte stream by hand. */
static void ready(sr_vpanel_t *vp, const char *model)
{
    static const uint8_t colmod = 0x55;
    sr_vpanel_init(vp, sr_vpanel_model_find(model), gram, GRAM_WORDS);
    sr_vpanel_delay(vp, 200);
    sr_vpanel_cmd(vp, 0x11);
    sr_vpanel_delay(vp, 10);
    sr_vpanel_cmd(vp, 0x3A);
    sr_vpanel_data(vp, &colmod, 1);
    sr_vpanel_cmd(vp, 0x29);
}

static void window(sr_vpanel_t *vp, uint16_t x0, uint16_t x1, uint16_t y0, uint16_t y1)
{
    uint8_t p[4];
    p[0] = (uint8_t)(x0 >> 8); p[1] = (uint8_t)x0; p[2] = (uint8_t)(x1 >> 8); p[3] = (uint8_t)x1;
    sr_vpanel_cmd(vp, 0x2A);
    sr_vpanel_data(vp, p, 4);
    p[0] = (uint8_t)(y0 >> 8); p[1] = (uint8_t)y0; p[2] = (uint8_t)(y1 >> 8); p[3] = (uint8_t)y1;
    sr_vpanel_cmd(vp, 0x2B);
    sr_vpanel_data(vp, p, 4);
}

static void test_protocol_misuse(void)
{
    sr_vpanel_t vp;
    const uint8_t px[4] = { 0xF8, 0x00, 0x07, 0xE0 };
    uint16_t line[240];

    ready(&vp, "st7789-240x240");
    CHECK(sr_vpanel_sync(&vp) == 0, "clean start: %s", sr_vpanel_strerror(vp.err));
    window(&vp, 0, 9, 0, 9);
    sr_vpanel_data(&vp, px, 4);
    CHECK(sr_vpanel_error(&vp) == SR_EVP_DATA, "pixels before RAMWR: %d", vp.err);
    CHECK(vp.err_cmd == 0x2B && vp.err_offset > 0, "error names command and offset");

    sr_vpanel_init(&vp, sr_vpanel_model_find("st7789-240x240"), gram, GRAM_WORDS);
    sr_vpanel_delay(&vp, 200);
    sr_vpanel_data(&vp, px, 1);
    CHECK(vp.err == SR_EVP_DATA, "data before any command: %d", vp.err);

    ready(&vp, "st7789-240x240");
    window(&vp, 0, 240, 0, 9);
    sr_vpanel_cmd(&vp, 0x2C);
    CHECK(vp.err == SR_EVP_WINDOW, "window beyond GRAM: %d", vp.err);
    ready(&vp, "st7789-240x240");
    window(&vp, 9, 0, 0, 9);
    sr_vpanel_cmd(&vp, 0x2C);
    CHECK(vp.err == SR_EVP_WINDOW, "empty window: %d", vp.err);
    ready(&vp, "st7789-240x240");
    window(&vp, 0, 239, 80, 319);
    sr_vpanel_cmd(&vp, 0x2C);
    CHECK(vp.err == SR_EVP_OFFGLASS, "window off the 240x240 glass: %d", vp.err);
    ready(&vp, "st7789-135x240");
    window(&vp, 0, 134, 0, 239);
    sr_vpanel_cmd(&vp, 0x2C);
    CHECK(vp.err == SR_EVP_OFFGLASS, "135x240 without offsets: %d", vp.err);

    sr_vpanel_init(&vp, sr_vpanel_model_find("st7789-240x240"), gram, GRAM_WORDS);
    sr_vpanel_delay(&vp, 200);
    window(&vp, 0, 9, 0, 9);
    sr_vpanel_cmd(&vp, 0x2C);
    sr_vpanel_data(&vp, px, 4);
    CHECK(vp.err == SR_EVP_COLMOD, "pixels without COLMOD: %d", vp.err);

    ready(&vp, "st7789-240x240");
    sr_vpanel_cmd(&vp, 0x99);
    CHECK(vp.err == SR_EVP_CMD, "unknown command: %d", vp.err);
    ready(&vp, "ili9341-240x320");
    sr_vpanel_cmd(&vp, 0xB0);
    CHECK(vp.err == SR_EVP_CMD, "ST7789-only RAMCTRL on an ILI9341: %d", vp.err);

    ready(&vp, "st7789-240x240");
    sr_vpanel_cmd(&vp, 0x36);
    sr_vpanel_cmd(&vp, 0x29);
    CHECK(vp.err == SR_EVP_PARAM, "MADCTL without its parameter: %d", vp.err);
    ready(&vp, "st7789-240x240");
    sr_vpanel_cmd(&vp, 0x36);
    sr_vpanel_data(&vp, px, 2);
    CHECK(vp.err == SR_EVP_DATA, "MADCTL with two parameters: %d", vp.err);
    ready(&vp, "st7789-240x240");
    window(&vp, 0, 9, 0, 9);
    sr_vpanel_cmd(&vp, 0x2C);
    sr_vpanel_data(&vp, px, 3);
    CHECK(sr_vpanel_sync(&vp) == SR_EVP_PARAM, "half a pixel: %d", vp.err);

    sr_vpanel_init(&vp, sr_vpanel_model_find("st7789-240x240"), gram, GRAM_WORDS);
    sr_vpanel_cmd(&vp, 0x11);
    CHECK(vp.err == SR_EVP_TIMING, "SLPOUT right after power-on: %d", vp.err);
    ready(&vp, "st7789-240x240");
    sr_vpanel_cmd(&vp, 0x10);
    CHECK(vp.err == SR_EVP_TIMING, "SLPIN too soon after SLPOUT: %d", vp.err);
    ready(&vp, "st7789-240x240");
    sr_vpanel_pin_reset(&vp, 0);
    sr_vpanel_cmd(&vp, 0x29);
    CHECK(vp.err == SR_EVP_RESET, "command while in reset: %d", vp.err);
    ready(&vp, "st7789-240x240");
    sr_vpanel_pin_reset(&vp, 0);
    sr_vpanel_pin_reset(&vp, 1);
    sr_vpanel_cmd(&vp, 0x29);
    CHECK(vp.err == SR_EVP_TIMING, "command 0 ms after reset: %d", vp.err);
    /* sticky */
    CHECK(sr_vpanel_cmd(&vp, 0x00) == SR_EVP_TIMING, "first error sticks");

    /* glass dark until DISPON and while asleep */
    sr_vpanel_init(&vp, sr_vpanel_model_find("st7789-240x240"), gram, GRAM_WORDS);
    memset(gram, 0x33, sizeof gram);
    sr_vpanel_glass_line(&vp, 0, line);
    CHECK(line[0] == 0 && line[239] == 0, "glass dark before DISPON");
    ready(&vp, "st7789-240x240");
    sr_vpanel_cmd(&vp, 0x21);
    sr_vpanel_glass_line(&vp, 0, line);
    CHECK(line[0] == 0x3333, "glass shows GRAM after DISPON with INVON");
    CHECK(sr_vpanel_view_line(&vp, 4, 0, line, 1) == SR_EVP_ARG, "view rotation 4 refused");
    CHECK(sr_vpanel_view_line(&vp, 1, 240, line, 1) == SR_EVP_ARG, "view y out of range");
    CHECK(sr_vpanel_init(&vp, sr_vpanel_model_find("st7789-240x240"), gram, 100) == SR_EVP_ARG,
          "GRAM too small refused");
    CHECK(sr_vpanel_model_find("st7789-1x1") == NULL, "unknown model");
}

static void test_driver_misuse(void)
{
    dma_bus_t d;
    sr_bus_t bus, broken;
    sr_mipi_t dev;
    const sr_panel_desc_t *p = sr_panel_find("st7789-240x240");
    uint16_t px[240];
    memset(px, 0, sizeof px);

    dma_bus_init(&d, &bus, p->name);
    CHECK(sr_mipi_init(&dev, p, &bus, 4) == SR_EPANEL_ROTATION, "rotation 4");
    CHECK(sr_mipi_init(&dev, NULL, &bus, 0) == SR_EPANEL_ARG, "NULL panel");
    broken = bus; broken.wait = NULL;
    CHECK(sr_mipi_init(&dev, p, &broken, 0) == SR_EPANEL_ARG, "bus without wait");
    CHECK(sr_mipi_init(&dev, p, &bus, 0) == 0, "init");
    CHECK(sr_mipi_line(&dev, 0, px, 240) == SR_EPANEL_STATE, "line before begin");
    CHECK(sr_mipi_end(&dev) == SR_EPANEL_STATE, "end before begin");
    CHECK(sr_mipi_begin(&dev, 241, 240) == SR_EPANEL_SIZE, "frame too wide");
    CHECK(sr_mipi_begin(&dev, 240, 0) == SR_EPANEL_SIZE, "frame of height 0");
    CHECK(sr_mipi_begin(&dev, 240, 240) == 0, "begin");
    CHECK(sr_mipi_begin(&dev, 240, 240) == SR_EPANEL_STATE, "begin twice");
    CHECK(sr_mipi_set_rotation(&dev, 1) == SR_EPANEL_STATE, "rotation mid-frame");
    CHECK(sr_mipi_line(&dev, 1, px, 240) == SR_EPANEL_LINE, "line 1 first");
    CHECK(sr_mipi_line(&dev, 0, px, 239) == SR_EPANEL_LINE, "short line");
    CHECK(sr_mipi_line(&dev, 0, NULL, 240) == SR_EPANEL_ARG, "NULL line");
    CHECK(sr_mipi_line(&dev, 0, px, 240) == 0, "line 0");
    CHECK(sr_mipi_line(&dev, 0, px, 240) == SR_EPANEL_LINE, "line 0 twice");
    CHECK(sr_mipi_end(&dev) == 0, "end");
    CHECK(sr_mipi_set_rotation(&dev, 1) == 0 && dev.width == 240, "rotation between frames");
    CHECK(sr_mipi_set_rotation(&dev, 7) == SR_EPANEL_ROTATION, "rotation 7");
    CHECK(sr_vpanel_sync(&d.vp) == 0, "stream clean after refused calls: %s",
          sr_vpanel_strerror(d.vp.err));
    CHECK(sr_mipi_frame_bytes(240, 240) == 11u + 115200u, "frame bytes");
    CHECK(strcmp(sr_mipi_strerror(SR_EPANEL_LINE), "unknown panel error") != 0, "strerror");
}

/* SSD0323: a bus that records every byte with its DC level. */
typedef struct {
    uint8_t dc[4096], byte[4096];
    uint32_t n;
} rec_bus_t;

static int r_cmd(void *c, uint8_t b)
{
    rec_bus_t *r = c;
    if (r->n < sizeof r->byte) { r->dc[r->n] = 0; r->byte[r->n++] = b; }
    return 0;
}
static int r_data(void *c, const uint8_t *p, uint32_t n)
{
    rec_bus_t *r = c;
    uint32_t i;
    for (i = 0; i < n && r->n < sizeof r->byte; i++) { r->dc[r->n] = 1; r->byte[r->n++] = p[i]; }
    return 0;
}
static int r_pixels(void *c, const uint16_t *px, uint32_t n) { (void)c; (void)px; (void)n; return SR_EBUS_IO; }
static int r_wait(void *c) { (void)c; return 0; }
static int r_pin(void *c, uint8_t pin, uint8_t level) { (void)c; (void)pin; (void)level; return 0; }
static void r_delay(void *c, uint16_t ms) { (void)c; (void)ms; }

static uint8_t grey_ref(uint16_t px)
{
    /* the documented formula, spelled out independently */
    uint32_t r5 = px >> 11, g6 = (px >> 5) & 63u, b5 = px & 31u;
    uint32_t r = (r5 * 255u + 15u) / 31u, g = (g6 * 255u + 31u) / 63u, b = (b5 * 255u + 15u) / 31u;
    uint32_t y = (r * 77u + g * 150u + b * 29u + 128u) / 256u;
    return (uint8_t)((y * 15u + 127u) / 255u);
}

static void test_ssd0323(void)
{
    static rec_bus_t rb;
    const sr_panel_desc_t *p = sr_panel_find("ssd0323-128x64");
    sr_bus_t bus = { &rb, r_cmd, r_data, r_pixels, r_wait, r_pin, r_delay };
    sr_mipi_t dev;
    uint16_t px[128];
    uint32_t i, k, start;
    static const uint8_t window[] = { 0x15, 0x00, 0x3F, 0x75, 0x00, 0x3F };
    int dc_high = 0;
    CHECK(p != NULL, "ssd0323-128x64 is a panel");
    if (p == NULL) {
        return;
    }
    CHECK(sr_mipi_init(&dev, p, &bus, 1) == SR_EPANEL_ROTATION, "SSD0323 has rotation 0 only");
    rb.n = 0;
    CHECK(sr_mipi_init(&dev, p, &bus, 0) == 0 && dev.width == 128 && dev.height == 64, "init");
    for (i = 0; i < rb.n; i++) {
        dc_high += rb.dc[i];
    }
    CHECK(dc_high == 0, "SSD0323 init sends every byte with DC low (%d high)", dc_high);
    CHECK(rb.n > 20 && rb.byte[0] == 0xAE && rb.byte[rb.n - 1] == 0xAF, "init: off ... on");
    CHECK(sr_mipi_begin(&dev, 127, 64) == SR_EPANEL_SIZE, "odd width refused");
    start = rb.n;
    CHECK(sr_mipi_begin(&dev, 128, 64) == 0, "begin");
    CHECK(rb.n - start == sizeof window && memcmp(rb.byte + start, window, sizeof window) == 0 &&
          !rb.dc[start] && !rb.dc[rb.n - 1], "window 0x15 0 63, 0x75 0 63 with DC low");
    for (i = 0; i < 128; i++) {
        px[i] = pattern(i, 3, 11);
    }
    px[0] = 0xFFFF;
    px[1] = 0x0000;
    start = rb.n;
    CHECK(sr_mipi_line(&dev, 0, px, 128) == 0, "line");
    CHECK(rb.n - start == 64, "a 128-pixel line is 64 bytes (%u)", rb.n - start);
    for (k = 0, i = 0; i < 64; i++) {
        uint8_t want = (uint8_t)((grey_ref(px[2 * i]) << 4) | grey_ref(px[2 * i + 1]));
        k += rb.byte[start + i] != want || !rb.dc[start + i];
    }
    CHECK(k == 0, "%u packed grey bytes wrong", k);
    CHECK(rb.byte[start] == 0xF0, "white then black is 0xF0 (%02X)", rb.byte[start]);
    CHECK(sr_mipi_grey4(0xF800) == 5 && sr_mipi_grey4(0x07E0) == 9 && sr_mipi_grey4(0x001F) == 2,
          "grey of red, green, blue: %u %u %u", sr_mipi_grey4(0xF800), sr_mipi_grey4(0x07E0),
          sr_mipi_grey4(0x001F));
}

/* Draw image progressively (the app's passes, sr_mipi_rows), scribbling
 * over each buffer as soon as the contract allows. Returns the first error;
 * *lines gets the lines of pixels sent. */
static int draw_progressive(sr_mipi_t *dev, uint16_t w, uint16_t h, uint32_t *lines)
{
    static uint16_t buf[2][320];
    uint16_t y, k;
    int err = sr_mipi_begin(dev, w, h);
    *lines = 0;
    for (y = 0, k = 0; !err && y < h; k++) {
        uint16_t *b = buf[k & 1u], n = sr_app_row_span(y, h);
        memcpy(b, &image[(uint32_t)y * w], 2u * w);
        err = sr_mipi_rows(dev, y, n, b, w);
        memset(buf[(k + 1u) & 1u], 0xA5, sizeof buf[0]);
        *lines += n;
        y = sr_app_row_after(y, h, 1);
    }
    return err ? err : sr_mipi_end(dev);
}

static void test_rows(void)
{
    size_t i;
    uint8_t r;
    uint16_t px[240];
    for (i = 0; sr_panels[i] != NULL; i++) {
        const sr_panel_desc_t *p = sr_panels[i];
        if (p->flags & SR_PANEL_SSD0323) {
            continue;
        }
        for (r = 0; r < 4; r++) {
            dma_bus_t d;
            sr_bus_t bus;
            sr_mipi_t dev;
            uint32_t lines, bytes0, bad;
            int err;
            dma_bus_init(&d, &bus, p->name);
            CHECK(sr_mipi_init(&dev, p, &bus, r) == 0, "%s rot %u: init", p->name, r);
            fill_image(dev.width, dev.height, (uint32_t)(i * 4u + r + 7u));
            bytes0 = dev.cmd_bytes + dev.data_bytes + dev.pixel_bytes;
            err = draw_progressive(&dev, dev.width, dev.height, &lines);
            CHECK(err == 0 && sr_vpanel_sync(&d.vp) == 0, "%s rot %u: progressive %d panel %s",
                  p->name, r, err, sr_vpanel_strerror(d.vp.err));
            CHECK(d.overlaps == 0, "%s rot %u: %d overlapping transfers", p->name, r, d.overlaps);
            bad = glass_diff(&d, dev.width, dev.height, r);
            CHECK(bad == 0, "%s rot %u: progressive glass differs in %u pixels", p->name, r, bad);
            CHECK(dev.cmd_bytes + dev.data_bytes + dev.pixel_bytes - bytes0 ==
                      11u + 6u * dev.height + 2u * dev.width * lines &&
                      (dev.height % 8u != 0u || 2u * lines == 5u * dev.height),
                  "%s rot %u: bus bytes of a progressive frame", p->name, r);
        }
    }
    {
        dma_bus_t d;
        sr_bus_t bus;
        sr_mipi_t dev;
        const sr_panel_desc_t *p = sr_panel_find("st7789-240x240");
        memset(px, 0, sizeof px);
        dma_bus_init(&d, &bus, p->name);
        CHECK(sr_mipi_init(&dev, p, &bus, 0) == 0, "init");
        CHECK(sr_mipi_rows(&dev, 0, 1, px, 240) == SR_EPANEL_STATE, "rows before begin");
        CHECK(sr_mipi_begin(&dev, 240, 20) == 0, "begin");
        CHECK(sr_mipi_rows(&dev, 0, 0, px, 240) == SR_EPANEL_LINE, "rows of 0 rows");
        CHECK(sr_mipi_rows(&dev, 16, 5, px, 240) == SR_EPANEL_LINE, "rows past the frame");
        CHECK(sr_mipi_rows(&dev, 20, 1, px, 240) == SR_EPANEL_LINE, "row past the frame");
        CHECK(sr_mipi_rows(&dev, 0, 1, px, 239) == SR_EPANEL_LINE, "short row");
        CHECK(sr_mipi_rows(&dev, 0, 1, NULL, 240) == SR_EPANEL_ARG, "NULL row");
        CHECK(sr_mipi_rows(&dev, 16, 4, px, 240) == 0, "the last rows");
        CHECK(sr_mipi_rows(&dev, 3, 1, px, 240) == 0, "any order");
        CHECK(sr_mipi_line(&dev, 0, px, 240) == SR_EPANEL_LINE, "line() after rows()");
        CHECK(sr_mipi_end(&dev) == 0 && sr_vpanel_sync(&d.vp) == 0, "end, stream clean");
    }
}

int main(void)
{
    test_every_panel_and_rotation();
    test_wrong_descriptors();
    test_protocol_misuse();
    test_driver_misuse();
    test_ssd0323();
    test_rows();
    return sr_test_done("test_panel");
}
