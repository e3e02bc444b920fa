/*
 * sim/sim.h - shared pieces of the simulator: options, scene loading, PNG
 * writing, the RGB565 expansion. Other simulator files (serve, virtual panel)
 * use these.
 */
#ifndef SIM_H
#define SIM_H

#include <stdint.h>
#include "sr_scene.h"

typedef struct {
    const char *scene;   /* blob path, NULL with --demo */
    const char *output;  /* PNG path */
    uint16_t width, height; /* 0: the scene's */
    int demo, rgb565, no_cull, stats;
} sim_options_t;

/* The built-in scene, generated from scenes/demo.toml at build time. */
extern const uint8_t sr_demo_blob[];
extern const uint32_t sr_demo_blob_len;

/* Load a blob file (or the built-in scene when demo != 0) into *scene,
 * with its arrays in the simulator's static arena. Prints the reason and
 * returns -1 on failure. */
int sim_load_scene(sr_scene_t *scene, const char *path, int demo);

/* One RGB565 pixel expanded to 8 bits per channel (round to nearest). */
void sim_rgb565_to_rgb888(uint16_t px, uint8_t *out);

/* Fill row y (w*3 bytes RGB); return 0 or nonzero to abort. */
typedef int (*sim_row_fn)(void *ctx, uint16_t y, uint8_t *rgb);

/* Write a w x h PNG whose rows come from row(); atomic (temp + rename). */
int sim_write_png(const char *path, uint16_t w, uint16_t h, sim_row_fn row, void *ctx);

#endif
