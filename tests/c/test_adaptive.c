/*
 * test_adaptive.c - adaptive sampling (sr_render_set_adaptive) on the
 * built-in demo scene: the samples at every 4th pixel of every 4th row are
 * the full render's pixels, the image does not depend on the order rows
 * come in nor on how many sample rows the buffer holds (only the rays
 * traced do), samples and dither compose with it, fewer rays are cast,
 * and a buffer too small is refused.
 */
#include <stdint.h>
#include <string.h>
#include "sr_render.h"
#include "sr_scene.h"
#include "sr_app.h"
#include "sr_test.h"

#define W 61 /* odd: the last column is a sample of its own */
#define H 47

static uint8_t arena[SR_SCENE_ARENA_MAX];
static sr_scene_t scene;
static uint8_t full[H][W * 3], img[H][W * 3];
static uint32_t store[(SR_ADAPTIVE_COLUMNS(W) * sizeof(sr_corner_t) + 2u) *
                      SR_ADAPTIVE_COLUMNS(H) / 4u + 4u];

/* Render every row in the order given into out; returns the rays cast. */
static uint32_t render(int adaptive, uint32_t bytes, const uint16_t *order, uint8_t samples,
                       uint8_t (*out)[W * 3])
{
    sr_render_t rc;
    uint16_t i;
    CHECK(sr_render_begin(&rc, &scene, W, H) == 0, "begin");
    if (samples != 0u) {
        CHECK(sr_render_set_samples(&rc, samples) == 0, "samples %u", samples);
    }
    CHECK(sr_render_set_adaptive(&rc, adaptive, store, bytes) == 0, "set_adaptive %u bytes",
          (unsigned)bytes);
    for (i = 0; i < H; i++) {
        uint16_t y = order ? order[i] : i;
        CHECK(sr_render_line_rgb888(&rc, y, out[y]) == 0, "row %u", y);
    }
    return rc.rays;
}

static int same(uint8_t (*a)[W * 3], uint8_t (*b)[W * 3])
{
    return memcmp(a, b, sizeof full) == 0;
}

int main(void)
{
    uint16_t order[H], i, x, y;
    uint32_t rays_full, rays_ad, rays_min, rays_rev, all = sizeof store;
    uint32_t min = SR_ADAPTIVE_BYTES(W);
    sr_render_t rc;
    int diff = 0;
    CHECK(sr_scene_load(&scene, sr_demo_blob, sr_demo_blob_len, arena, sizeof arena) == 0, "load");

    rays_full = render(0, 0, NULL, 0, full);
    rays_ad = render(1, all, NULL, 0, img);
    CHECK(rays_ad < rays_full * 3u / 4u, "adaptive cast %u rays of the full render's %u",
          (unsigned)rays_ad, (unsigned)rays_full);
    CHECK(!same(full, img), "adaptive changed no pixel (it blends, so some must differ)");
    /* every sample of the 4-grid (and the last row and column) is traced */
    for (y = 0; y < H; y++) {
        for (x = 0; x < W; x++) {
            int on_grid = (y % 4u == 0u || y == H - 1u) && (x % 4u == 0u || x == W - 1u);
            if (on_grid && memcmp(&full[y][3 * x], &img[y][3 * x], 3) != 0) {
                diff++;
            }
        }
    }
    CHECK(diff == 0, "%d grid samples differ from the full render", diff);

    /* the order rows come in and the store's size change rays, not pixels */
    for (i = 0; i < H; i++) {
        order[i] = (uint16_t)(H - 1u - i);
    }
    rays_rev = render(1, min, order, 0, full);
    CHECK(same(full, img), "bottom-up rows with the smallest store differ");
    for (i = 0, y = 0; i < H; i++) { /* the progressive passes' order */
        order[i] = y;
        y = sr_app_row_after(y, H, 1);
    }
    rays_min = render(1, min, order, 0, full);
    CHECK(same(full, img), "progressive order with the smallest store differs");
    CHECK(rays_min > rays_ad, "the smallest store in progressive order traced no sample again "
          "(%u rays, %u with every row kept)", (unsigned)rays_min, (unsigned)rays_ad);
    CHECK(render(1, all, order, 0, full) == rays_ad && same(full, img),
          "progressive order with every sample row kept: other rays or pixels");
    CHECK(rays_rev >= rays_ad, "bottom-up: %u rays", (unsigned)rays_rev);

    /* samples: a traced pixel takes its n x n rays, still fewer in all */
    rays_full = render(0, 0, NULL, 4, full);
    rays_ad = render(1, all, NULL, 4, img);
    CHECK(rays_ad < rays_full * 9u / 10u, "samples 4: %u rays of %u", (unsigned)rays_ad,
          (unsigned)rays_full);
    CHECK(memcmp(full[0], img[0], 3) == 0 && memcmp(&full[H - 1][3 * (W - 1)],
                                                    &img[H - 1][3 * (W - 1)], 3) == 0,
          "samples 4: a corner sample differs from the full render");
    /* changing samples mid-frame drops the samples kept */
    CHECK(sr_render_begin(&rc, &scene, W, H) == 0, "begin");
    CHECK(sr_render_set_adaptive(&rc, 1, store, all) == 0, "set");
    CHECK(sr_render_line_rgb888(&rc, 1, full[1]) == 0, "row 1");
    CHECK(sr_render_set_samples(&rc, 4) == 0, "samples");
    CHECK(sr_render_line_rgb888(&rc, 1, full[1]) == 0 && memcmp(full[1], img[1], sizeof img[1]) == 0,
          "row 1 after set_samples(4) is not the samples-4 row");

    /* a buffer too small, or none, is refused and leaves adaptive off */
    CHECK(sr_render_begin(&rc, &scene, W, H) == 0, "begin");
    CHECK(sr_render_set_adaptive(&rc, 1, store, min - 1u) == SR_ERENDER_ADAPTIVE && !rc.adaptive,
          "a store of %u bytes (< %u) was taken", (unsigned)(min - 1u), (unsigned)min);
    CHECK(sr_render_set_adaptive(&rc, 1, NULL, all) == SR_ERENDER_ADAPTIVE, "NULL store taken");
    CHECK(sr_render_set_adaptive(NULL, 1, store, all) == SR_ERENDER_NULL, "NULL context");
    CHECK(sr_render_set_adaptive(&rc, 0, NULL, 0) == 0 && !rc.adaptive, "off");

    /* RGB565 rows are the RGB888 rows encoded (dithered where asked) */
    {
        uint16_t px[W];
        CHECK(sr_render_begin(&rc, &scene, W, H) == 0, "begin");
        CHECK(sr_render_set_adaptive(&rc, 1, store, all) == 0, "set");
        sr_render_set_dither(&rc, 1);
        render(1, all, NULL, 0, img);
        diff = 0;
        for (y = 0; y < H; y++) {
            CHECK(sr_render_line_rgb565(&rc, y, px) == 0, "565 row %u", y);
            for (x = 0; x < W; x++) {
                const uint8_t *c = &img[y][3 * x];
                diff += px[x] != sr_rgb565_dither(c[0], c[1], c[2], x, y);
            }
        }
        CHECK(diff == 0, "%d RGB565 pixels are not the dithered RGB888 ones", diff);
    }
    return sr_test_done("test_adaptive");
}
