/*
 * sim/vpanel.h - the simulator's virtual panel: the real MIPI-DCS driver
 * (firmware/drivers/sr_mipi) over a bus that feeds the virtual panel
 * decoder (sr_vpanel), so `scanray-sim --panel NAME` shows what that
 * panel's glass would show.
 */
#ifndef SIM_VPANEL_H
#define SIM_VPANEL_H

#include <stdint.h>
#include "sr_scene.h"
#include "sr_app.h"

/* 1 if name is a panel the driver and the virtual panel both know. */
int sim_vpanel_known(const char *name);

/* Print the known panel names, one per line, to stderr. */
void sim_vpanel_list(void);

/* Render scene through the driver into panel `name` at rotation 0..3 (a
 * w x h frame at the top-left of the rotated glass; 0 = the whole glass)
 * and write the glass as the viewer sees it (upright for the rotation, as
 * CAPTURE streams it) to png. With o->progressive the rows go in the app's
 * passes (sr_app_row_after) through sr_mipi_rows, as a board with
 * progressive on draws them. Prints the
 * reason and returns -1 on any error (including panel-protocol misuse). */
typedef struct {
    int no_cull;            /* 1: culling off (the same image, slower) */
    int progressive;        /* 1: the app's interlaced passes through sr_mipi_rows */
    int stats;              /* 1: print pixels, rays, tests and the frame's bus bytes */
    const char *first_pass; /* progressive: PNG of the glass after pass 1, or NULL */
} sim_vpanel_opts_t;

int sim_vpanel_render(const sr_scene_t *scene, const char *name, uint8_t rotation,
                      uint16_t w, uint16_t h, const sim_vpanel_opts_t *o, const char *png);

/* Open panel `name` at rotation behind the app's panel seam: *out gets the
 * driver's begin/line/end/rows and a glass_line that reads the glass back as the
 * viewer sees it (so CAPTURE streams the glass). One panel per process.
 * Returns 0, or -1 with the reason printed. */
int sim_vpanel_open(const char *name, uint8_t rotation, sr_panel_t *out);

#endif
