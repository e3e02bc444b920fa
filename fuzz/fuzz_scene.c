/*
 * fuzz_scene.c - libFuzzer target: any bytes through sr_scene_load(); a
 * blob that loads is then rendered at 8x6 (so the renderer's overflow
 * analysis meets arbitrary valid scenes under UBSan too). Each input is
 * tried twice: as it is, and with its header's length and CRC rewritten to
 * match, so that mutations reach the section and field checks behind the
 * CRC instead of dying at it. A scene that asks for adaptive sampling
 * (its DISPLAY section) is drawn with it at 13x9, in the progressive
 * passes' row order, with the smallest sample store.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include "sr_render.h"
#include "sr_scene.h"
#include "sr_crc.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static uint8_t arena[SR_SCENE_ARENA_MAX];

/* inputs up to FUZZ_SCENE_MAX_LEN (fuzz/module.mk): scenes/mesh.toml's
 * blob, the largest seed, is about 68 KiB */
static uint8_t fixed[1u << 17];

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static void try_blob(const uint8_t *data, uint32_t size)
{
    sr_scene_t scene;
    sr_render_t rc;
    uint8_t line[8 * 3];
    uint16_t y;
    if (sr_scene_load(&scene, data, size, arena, sizeof arena) != 0) {
        return;
    }
    if (sr_render_begin(&rc, &scene, 8, 6) != 0) {
        return;
    }
    for (y = 0; y < 6; y++) {
        sr_render_line_rgb888(&rc, y, line);
    }
    if ((scene.flags & SR_SCENE_ADAPTIVE) && sr_render_begin(&rc, &scene, 13, 9) == 0) {
        static uint32_t store[SR_ADAPTIVE_BYTES(13) / 4u + 1u];
        static const uint8_t first[4] = {0, 4, 2, 1}, step[4] = {8, 8, 4, 2};
        uint8_t wide[13 * 3];
        int p;
        if (sr_render_set_adaptive(&rc, 1, store, SR_ADAPTIVE_BYTES(13)) == 0) {
            for (p = 0; p < 4; p++) {
                for (y = first[p]; y < 9; y = (uint16_t)(y + step[p])) {
                    sr_render_line_rgb888(&rc, y, wide);
                }
            }
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > sizeof fixed) {
        return 0;
    }
    try_blob(data, (uint32_t)size);
    if (size >= SR_BLOB_HEADER_SIZE) {
        memcpy(fixed, data, size);
        put32(fixed + 8, (uint32_t)size);
        put32(fixed + 12, sr_crc32(0, fixed + 16, (uint32_t)size - 16u));
        try_blob(fixed, (uint32_t)size);
    }
    return 0;
}
