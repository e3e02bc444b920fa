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
 * CAPTURE streams it) to png. Prints the
 * reason and returns -1 on any error (including panel-protocol misuse). */
int sim_vpanel_render(const sr_scene_t *scene, const char *name, uint8_t rotation,
                      uint16_t w, uint16_t h, int no_cull, const char *png);

/* Open panel `name` at rotation behind the app's panel seam: *out gets the
 * driver's begin/line/end and a glass_line that reads the glass back as the
 * viewer sees it (so CAPTURE streams the glass). One panel per process.
 * Returns 0, or -1 with the reason printed. */
int sim_vpanel_open(const char *name, uint8_t rotation, sr_panel_t *out);

#endif
