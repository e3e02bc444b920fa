/*
 * sim/vpanel.c - the virtual panel glue of the simulator.
 *
 * One static panel: GRAM for the largest controller (240 x 320 words), the
 * decoder state, the driver state and the bus that joins them. Rendering
 * goes exactly as on a board: the driver inits the panel, sets the window
 * once, and each rendered RGB565 line is handed to it while the next one is
 * rendered into the other buffer. Any protocol misuse the decoder finds
 * fails the run with the decoder's sentence.
 *
 * "The glass" is what a viewer of the panel sees, upright as they hold it
 * for the rotation (sr_vpanel_view_line): the PNG of `--panel NAME
 * --rotation 1` is as wide as the rotated panel, exactly what CAPTURE
 * streams from the same panel on a board (QEMU's mps2-an385).
 *
 * SSD0323 panels (4-bit grey OLED, every byte with DC low) are not MIPI-DCS,
 * so the decoder above does not know them; for them a small decoder here
 * takes the driver's commands (each with its parameter count: an unknown
 * command is an error), the 0x15/0x75 window and the nibble-packed pixels
 * into a 128 x 64 grey GRAM, and shows level g as grey g * 17 - as QEMU's
 * lm3s6965evb OLED does.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_panel.h"
#include "sr_render.h"
#include "sr_vpanel.h"
#include "sim_png.h"
#include "vpanel.h"

#define VP_GRAM_WORDS (240u * 320u)

static uint16_t vp_gram[VP_GRAM_WORDS];
static sr_vpanel_t vp;
static sr_bus_t vp_bus;
static sr_mipi_t vp_dev;

/* ---- SSD0323 ---- */

#define OLED_W 128u
#define OLED_H 64u

static struct {
    uint8_t gram[OLED_H][OLED_W / 2u]; /* two pixels a byte, left in the high nibble */
    uint8_t cmd, need, got, param[8];
    uint8_t c0, c1, r0, r1, col, row;  /* window (columns in bytes) and address */
    uint8_t window, on;
    uint8_t err_cmd;
    const char *err;                   /* first error, NULL if none */
} oled;

static const uint8_t oled_cmds[][2] = { /* command, parameter bytes */
    { 0x15, 2 }, { 0x75, 2 }, { 0x81, 1 }, { 0x84, 0 }, { 0x85, 0 }, { 0x86, 0 },
    { 0xA0, 1 }, { 0xA1, 1 }, { 0xA2, 1 }, { 0xA4, 0 }, { 0xA5, 0 }, { 0xA6, 0 },
    { 0xA7, 0 }, { 0xA8, 1 }, { 0xAD, 1 }, { 0xAE, 0 }, { 0xAF, 0 }, { 0xB1, 1 },
    { 0xB2, 1 }, { 0xB3, 1 }, { 0xB8, 8 }, { 0xBC, 1 }, { 0xBE, 1 }, { 0xBF, 1 },
    { 0xE3, 0 }
};

static int oled_fail(const char *why)
{
    if (oled.err == NULL) {
        oled.err = why;
        oled.err_cmd = oled.cmd;
    }
    return SR_EBUS_PROTOCOL;
}

static void oled_apply(void)
{
    switch (oled.cmd) {
    case 0x15:
    case 0x75:
        if (oled.param[0] > oled.param[1] ||
            oled.param[1] >= (oled.cmd == 0x15 ? OLED_W / 2u : OLED_H)) {
            (void)oled_fail("window empty or beyond the GRAM");
            return;
        }
        if (oled.cmd == 0x15) {
            oled.c0 = oled.col = oled.param[0];
            oled.c1 = oled.param[1];
            oled.window |= 1u;
        } else {
            oled.r0 = oled.row = oled.param[0];
            oled.r1 = oled.param[1];
            oled.window |= 2u;
        }
        break;
    case 0xAE: oled.on = 0; break;
    case 0xAF: oled.on = 1; break;
    default: break;
    }
}

static int oled_cmd(void *ctx, uint8_t b)
{
    size_t i;
    (void)ctx;
    if (oled.err != NULL) {
        return SR_EBUS_PROTOCOL;
    }
    if (oled.need > oled.got) {
        oled.param[oled.got++] = b;
        if (oled.got == oled.need) {
            oled_apply();
        }
        return oled.err != NULL ? SR_EBUS_PROTOCOL : 0;
    }
    oled.cmd = b;
    oled.got = 0;
    for (i = 0; i < sizeof oled_cmds / sizeof oled_cmds[0]; i++) {
        if (oled_cmds[i][0] == b) {
            oled.need = oled_cmds[i][1];
            if (oled.need == 0u) {
                oled_apply();
            }
            return 0;
        }
    }
    return oled_fail("command unknown to the SSD0323");
}

static int oled_data(void *ctx, const uint8_t *data, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    if (oled.err != NULL) {
        return SR_EBUS_PROTOCOL;
    }
    if (oled.need > oled.got) {
        return oled_fail("data (DC high) where the SSD0323 takes parameters with DC low");
    }
    if (oled.window != 3u) {
        return oled_fail("pixels before the 0x15/0x75 window");
    }
    for (i = 0; i < n; i++) {
        oled.gram[oled.row][oled.col] = data[i];
        if (oled.col++ == oled.c1) {
            oled.col = oled.c0;
            oled.row = (uint8_t)(oled.row == oled.r1 ? oled.r0 : oled.row + 1u);
        }
    }
    return 0;
}

static int oled_pixels(void *ctx, const uint16_t *px, uint32_t n)
{
    (void)ctx;
    (void)px;
    (void)n;
    return oled_fail("16-bit pixels sent to a 4-bit grey panel");
}

static int oled_wait(void *ctx)
{
    (void)ctx;
    return oled.err != NULL ? SR_EBUS_PROTOCOL : 0;
}

static int oled_pin(void *ctx, uint8_t pin, uint8_t level)
{
    (void)ctx;
    (void)pin;
    (void)level;
    return 0;
}

static void oled_delay(void *ctx, uint16_t ms)
{
    (void)ctx;
    (void)ms;
}

static const sr_bus_t oled_bus = { NULL, oled_cmd, oled_data, oled_pixels, oled_wait, oled_pin,
                                   oled_delay };

/* Grey level (0..15) of glass pixel x, y; black while the display is off. */
static uint8_t oled_level(uint16_t x, uint16_t y)
{
    uint8_t b = oled.gram[y][x / 2u];
    return oled.on ? (uint8_t)((x & 1u) ? (b & 0x0Fu) : (b >> 4)) : 0u;
}

static int is_oled(const char *name)
{
    const sr_panel_desc_t *d = sr_panel_find(name);
    return d != NULL && (d->flags & SR_PANEL_SSD0323) && d->width == OLED_W &&
           d->height == OLED_H;
}

/* ---- both kinds ---- */

int sim_vpanel_known(const char *name)
{
    return sr_panel_find(name) != NULL && (sr_vpanel_model_find(name) != NULL || is_oled(name));
}

void sim_vpanel_list(void)
{
    size_t i;
    for (i = 0; sr_panels[i] != NULL; i++) {
        if (sim_vpanel_known(sr_panels[i]->name)) {
            fprintf(stderr, "  %s\n", sr_panels[i]->name);
        }
    }
}

static int report(const char *name, const char *what, int err)
{
    if (oled.err != NULL) {
        fprintf(stderr, "scanray-sim: panel %s: %s: %s (command 0x%02X)\n", name, what, oled.err,
                oled.err_cmd);
    } else if (vp.err) {
        fprintf(stderr, "scanray-sim: panel %s: %s: %s (command 0x%02X, stream byte %lu)\n", name,
                what, sr_vpanel_strerror(vp.err), vp.err_cmd, (unsigned long)vp.err_offset);
    } else {
        fprintf(stderr, "scanray-sim: panel %s: %s: %s (error %d)\n", name, what,
                sr_mipi_strerror(err), err);
    }
    return -1;
}

static int open_panel(const char *name, uint8_t rotation)
{
    const sr_panel_desc_t *desc = sr_panel_find(name);
    const sr_vpanel_model_t *model = sr_vpanel_model_find(name);
    int err;
    if (desc != NULL && is_oled(name)) {
        if (rotation != 0u) {
            fprintf(stderr, "scanray-sim: --rotation: panel %s takes rotation 0 only\n", name);
            return -1;
        }
        memset(&oled, 0, sizeof oled);
        memset(&vp, 0, sizeof vp);
        err = sr_mipi_init(&vp_dev, desc, &oled_bus, 0);
        return err ? report(name, "init", err) : 0;
    }
    if (desc == NULL || model == NULL) {
        fprintf(stderr, "scanray-sim: --panel: '%s' is not a known panel; known panels:\n", name);
        sim_vpanel_list();
        return -1;
    }
    if (rotation > 3) {
        fprintf(stderr, "scanray-sim: --rotation: %u is not 0..3\n", rotation);
        return -1;
    }
    memset(vp_gram, 0, sizeof vp_gram);
    if (sr_vpanel_init(&vp, model, vp_gram, VP_GRAM_WORDS) != 0) {
        fprintf(stderr, "scanray-sim: panel %s: GRAM too small\n", name);
        return -1;
    }
    sr_vpanel_bus(&vp, &vp_bus);
    err = sr_mipi_init(&vp_dev, desc, &vp_bus, rotation);
    if (err) {
        return report(name, "init", err);
    }
    return 0;
}

/* Row y of the glass as the viewer sees it (w pixels, RGB565). */
static int view_line(uint16_t y, uint16_t *px, uint16_t w)
{
    uint16_t x;
    if (vp_dev.desc != NULL && (vp_dev.desc->flags & SR_PANEL_SSD0323)) {
        if (y >= OLED_H || w > OLED_W) {
            return SR_EPANEL_ARG;
        }
        for (x = 0; x < w; x++) {
            uint32_t v = 17u * oled_level(x, y);
            uint32_t r5 = (v * 31u + 127u) / 255u, g6 = (v * 63u + 127u) / 255u;
            px[x] = (uint16_t)((r5 << 11) | (g6 << 5) | r5);
        }
        return 0;
    }
    return sr_vpanel_view_line(&vp, vp_dev.rotation, y, px, w) ? SR_EPANEL_ARG : 0;
}

typedef struct {
    uint16_t line[SR_MAX_SIZE];
    uint16_t width;
} glass_ctx_t;

static int glass_row(void *vctx, uint16_t y, uint8_t *rgb)
{
    glass_ctx_t *c = vctx;
    uint16_t x;
    if (vp_dev.desc->flags & SR_PANEL_SSD0323) {
        for (x = 0; x < c->width; x++) { /* the grey itself, not its RGB565 */
            rgb[3 * x] = rgb[3 * x + 1] = rgb[3 * x + 2] = (uint8_t)(17u * oled_level(x, y));
        }
        return 0;
    }
    if (view_line(y, c->line, c->width) != 0) {
        return -1;
    }
    for (x = 0; x < c->width; x++) {
        sim_rgb565_to_rgb888(c->line[x], rgb + 3 * x);
    }
    return 0;
}

/* Bytes on the bus since init: what the decoder took for a MIPI panel,
 * what the driver sent for the SSD0323 (its decoder does not count). */
static uint32_t bus_bytes(void)
{
    if (vp.model != NULL) {
        return vp.offset;
    }
    return vp_dev.cmd_bytes + vp_dev.data_bytes + vp_dev.pixel_bytes;
}

int sim_vpanel_render(const sr_scene_t *scene, const char *name, uint8_t rotation,
                      uint16_t w, uint16_t h, const sim_vpanel_opts_t *o, const char *png)
{
    static uint16_t buf[2][SR_MAX_SIZE];
    static glass_ctx_t gctx;
    sr_render_t rc;
    uint16_t y, k;
    uint32_t bytes0;
    int err;
    if (open_panel(name, rotation)) {
        return -1;
    }
    w = w ? w : vp_dev.width;
    h = h ? h : vp_dev.height;
    if (w > vp_dev.width || h > vp_dev.height) {
        fprintf(stderr, "scanray-sim: %ux%u does not fit panel %s at rotation %u (%ux%u)\n", w, h,
                name, rotation, vp_dev.width, vp_dev.height);
        return -1;
    }
    err = sr_render_begin(&rc, scene, w, h);
    if (err) {
        fprintf(stderr, "scanray-sim: cannot render this scene at %ux%u (error %d)\n", w, h, err);
        return -1;
    }
    sr_render_set_culling(&rc, !o->no_cull);
    if (scene->flags & SR_SCENE_ADAPTIVE) {
        /* every sample row of the frame, so progressive passes trace each
         * once (one frame a process: kept until it exits) */
        static void *store;
        uint32_t bytes = SR_ADAPTIVE_ROW_BYTES(w) * SR_ADAPTIVE_COLUMNS(h);
        store = store != NULL ? store : malloc(bytes);
        if (store == NULL || sr_render_set_adaptive(&rc, 1, store, bytes) != 0) {
            fprintf(stderr, "scanray-sim: out of memory\n");
            return -1;
        }
    }
    gctx.width = vp_dev.width;
    bytes0 = bus_bytes();
    err = sr_mipi_begin(&vp_dev, w, h);
    if (err) {
        return report(name, "window", err);
    }
    /* the app's row order (sr_app_row_after), each row drawn over the rows
     * its pass leaves for later */
    for (y = 0, k = 0; y < h; k++) {
        uint16_t next = sr_app_row_after(y, h, o->progressive);
        err = sr_render_line_rgb565(&rc, y, buf[k & 1u]);
        if (err) {
            fprintf(stderr, "scanray-sim: render failed at line %u (error %d)\n", y, err);
            return -1;
        }
        if (o->progressive) {
            err = sr_mipi_rows(&vp_dev, y, sr_app_row_span(y, h), buf[k & 1u], w);
        } else {
            err = sr_mipi_line(&vp_dev, y, buf[k & 1u], w);
        }
        if (err) {
            return report(name, "line", err);
        }
        if (o->first_pass != NULL && o->progressive && (y & 7u) == 0u && (next >= h || next < y)) {
            /* the end of pass 1: the glass as it stands */
            err = vp.model != NULL && sr_vpanel_sync(&vp) ? SR_EBUS_PROTOCOL : 0;
            if (err) {
                return report(name, "first pass", err);
            }
            if (sim_png_write(o->first_pass, vp_dev.width, vp_dev.height, glass_row, &gctx)) {
                return -1;
            }
        }
        y = next;
    }
    err = sr_mipi_end(&vp_dev);
    if (!err && vp.model != NULL) {
        err = sr_vpanel_sync(&vp) ? SR_EBUS_PROTOCOL : 0;
    }
    if (err) {
        return report(name, "end of frame", err);
    }
    if (o->stats) {
        fprintf(stderr, "pixels: %lu\nrays: %lu\ntests: %lu\nbus bytes: %lu\n",
                (unsigned long)w * h, (unsigned long)rc.rays, (unsigned long)rc.tests,
                (unsigned long)(bus_bytes() - bytes0));
    }
    /* the glass as the viewer sees it: the rotated panel's size */
    return sim_png_write(png, vp_dev.width, vp_dev.height, glass_row, &gctx);
}

static int seam_glass_line(void *ctx, uint16_t y, uint16_t *px, uint16_t w)
{
    (void)ctx;
    return view_line(y, px, w);
}

int sim_vpanel_open(const char *name, uint8_t rotation, sr_panel_t *out)
{
    if (open_panel(name, rotation)) {
        return -1;
    }
    out->ctx = &vp_dev;
    out->width = vp_dev.width;
    out->height = vp_dev.height;
    out->begin = sr_mipi_seam_begin;
    out->line = sr_mipi_seam_line;
    out->end = sr_mipi_seam_end;
    out->glass_line = seam_glass_line;
    out->rows = sr_mipi_seam_rows;
    return 0;
}
