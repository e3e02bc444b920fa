/*
 * sim/vpanel.c - the virtual panel glue of the simulator.
 *
 * One static panel: GRAM for the largest controller (240 x 320 words), the
 * decoder state, the driver state and the bus that joins them. Rendering
 * goes exactly as on a board: the driver inits the panel, sets the window
 * once, and each rendered RGB565 line is handed to it while the next one is
 * rendered into the other buffer. Any protocol misuse the decoder finds
 * fails the run with the decoder's sentence.
 */
#include <stdio.h>
#include <string.h>

#include "sr_panel.h"
#include "sr_render.h"
#include "sr_vpanel.h"
#include "sim.h"
#include "vpanel.h"

#define VP_GRAM_WORDS (240u * 320u)

static uint16_t vp_gram[VP_GRAM_WORDS];
static sr_vpanel_t vp;
static sr_bus_t vp_bus;
static sr_mipi_t vp_dev;

int sim_vpanel_known(const char *name)
{
    return sr_panel_find(name) != NULL && sr_vpanel_model_find(name) != NULL;
}

void sim_vpanel_list(void)
{
    size_t i;
    for (i = 0; sr_panels[i] != NULL; i++) {
        if (sr_vpanel_model_find(sr_panels[i]->name) != NULL) {
            fprintf(stderr, "  %s\n", sr_panels[i]->name);
        }
    }
}

static int report(const char *name, const char *what, int err)
{
    if (vp.err) {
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

typedef struct {
    uint16_t line[SR_MAX_SIZE];
} glass_ctx_t;

static int glass_row(void *vctx, uint16_t y, uint8_t *rgb)
{
    glass_ctx_t *c = vctx;
    uint16_t x;
    if (sr_vpanel_glass_line(&vp, y, c->line) != 0) {
        return -1;
    }
    for (x = 0; x < vp.model->glass_w; x++) {
        sim_rgb565_to_rgb888(c->line[x], rgb + 3 * x);
    }
    return 0;
}

int sim_vpanel_render(const sr_scene_t *scene, const char *name, uint8_t rotation,
                      uint16_t w, uint16_t h, int no_cull, const char *png)
{
    static uint16_t buf[2][SR_MAX_SIZE];
    static glass_ctx_t gctx;
    sr_render_t rc;
    uint16_t y;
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
    sr_render_set_culling(&rc, !no_cull);
    err = sr_mipi_begin(&vp_dev, w, h);
    if (err) {
        return report(name, "window", err);
    }
    for (y = 0; y < h; y++) {
        err = sr_render_line_rgb565(&rc, y, buf[y & 1u]);
        if (err) {
            fprintf(stderr, "scanray-sim: render failed at line %u (error %d)\n", y, err);
            return -1;
        }
        err = sr_mipi_line(&vp_dev, y, buf[y & 1u], w);
        if (err) {
            return report(name, "line", err);
        }
    }
    err = sr_mipi_end(&vp_dev);
    if (!err) {
        err = sr_vpanel_sync(&vp) ? SR_EBUS_PROTOCOL : 0;
    }
    if (err) {
        return report(name, "end of frame", err);
    }
    return sim_write_png(png, vp.model->glass_w, vp.model->glass_h, glass_row, &gctx);
}

static int seam_glass_line(void *ctx, uint16_t y, uint16_t *px, uint16_t w)
{
    sr_mipi_t *dev = ctx;
    return sr_vpanel_view_line(&vp, dev->rotation, y, px, w) ? SR_EPANEL_ARG : 0;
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
    return 0;
}
