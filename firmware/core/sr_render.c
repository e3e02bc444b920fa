/*
 * sr_render.c - a frame and its rows: sr_render_begin() sets up the
 * per-frame primary-ray constants and the acceleration seam's tables;
 * each row then builds its cull list, steps a primary ray (or n x n
 * samples) across the pixels by adding per-pixel constants, traces each
 * (sr_trace.c) and encodes the row (sr_encode.h). Primary rays are built
 * without division: docs/numerics.md, "Primary-ray construction".
 */
#include <stddef.h>
#include "sr_render.h"
#include "sr_trace.h"
#include "sr_accel.h"
#include "sr_encode.h"

/* Component i (0, 1, 2) of v. */
static int32_t component(const sr_vec3_t *v, int i)
{
    return i == 0 ? v->x : i == 1 ? v->y : v->z;
}

/* Number of bits needed for |v| (v >= 0). */
static int32_t bit_length64(uint64_t v)
{
    return 64 - sr_clz64(v);
}

/* The per-frame primary-ray constants tr, tu, hf (Q18.46, scaled) and the
 * shift that brings a ray's 64-bit sum into int32, for n x n samples
 * (docs/numerics.md, "Primary-ray construction"). */
SR_COLD static void setup_primary(sr_render_t *rc)
{
    const sr_scene_t *scene = rc->scene;
    int64_t t = scene->camera.tan_half_fov; /* Q4.28, (0, 8) */
    int e = rc->n > 1 ? 2 : 0, i;
    uint64_t bound;
    uint32_t ww = (uint32_t)rc->width * rc->n, hh = (uint32_t)rc->height * rc->n;
    for (i = 0; i < 3; i++) {
        /* t (Q4.28, < 2^31) x unit (Q2.30, <= 2^30) >> 12: Q18.46, < 2^49. */
        rc->tr[i] = (t * component(&scene->camera.r, i)) >> (12 + e);
        rc->tu[i] = (t * component(&scene->camera.u, i)) >> (12 + e);
        rc->hf[i] = ((int64_t)component(&scene->camera.f, i) * 65536 * hh) >> e;
    }
    t >>= 12; /* Q16.16 for the bound below */
    /* |component| <= (W' t + H' t + H') 2^(46 - e) + rounding; find the
     * shift that brings it below 2^31 for the int32 normalisation. */
    bound = ((uint64_t)ww * (uint64_t)t + (uint64_t)hh * (uint64_t)t + ((uint64_t)hh << 16))
            << (30 - e);
    rc->dir_shift = bit_length64(bound) - 30;
    if (rc->dir_shift < 0) {
        rc->dir_shift = 0;
    }
    /* Scale the constants by 2^(32 - dir_shift) when that is exact (a left
     * shift: every component then stays below 2^63), so that a primary
     * ray's int32 direction is the high word of its 64-bit sum, the same
     * number as sum >> dir_shift before, without a variable 64-bit shift
     * per component and pixel. */
    if (rc->dir_shift <= 32) {
        int32_t k = 32 - rc->dir_shift;
        for (i = 0; i < 3; i++) {
            rc->tr[i] *= (int64_t)1 << k;
            rc->tu[i] *= (int64_t)1 << k;
            rc->hf[i] *= (int64_t)1 << k;
        }
        rc->dir_shift = 32;
    }
}

SR_COLD int sr_render_begin(sr_render_t *rc, const sr_scene_t *scene, uint16_t width,
                            uint16_t height)
{
    if (rc == NULL || scene == NULL) {
        return SR_ERENDER_NULL;
    }
    if (width == 0 || height == 0 || width > SR_MAX_SIZE || height > SR_MAX_SIZE) {
        return SR_ERENDER_SIZE;
    }
    if (sr_camera_check(&scene->camera) != 0) {
        return SR_ERENDER_CAMERA;
    }
    rc->scene = scene;
    rc->width = width;
    rc->height = height;
    rc->culling = SR_CULLING;
    rc->dither = (scene->flags & SR_SCENE_DITHER) ? 1u : 0u;
    rc->n = scene->samples == 16 ? 4 : scene->samples == 9 ? 3 : scene->samples == 4 ? 2 : 1;
    rc->rays = 0;
    rc->tests = 0;
    rc->adaptive = 0;
    rc->corner = NULL;
    rc->corner_cols = 0;
    rc->corner_y[0] = rc->corner_y[1] = 0xFFFFu;
    rc->sig = 0;
    setup_primary(rc);
    sr_accel_begin_frame(rc);
    return 0;
}

int sr_render_set_samples(sr_render_t *rc, uint8_t samples)
{
    if (rc == NULL || rc->scene == NULL) {
        return SR_ERENDER_NULL;
    }
    if (samples != 1 && samples != 4 && samples != 9 && samples != 16) {
        return SR_ERENDER_SAMPLES;
    }
    rc->n = samples == 16 ? 4 : samples == 9 ? 3 : samples == 4 ? 2 : 1;
    rc->corner_y[0] = rc->corner_y[1] = 0xFFFFu; /* corners of other samples */
    setup_primary(rc);
    return 0;
}

int sr_render_set_adaptive(sr_render_t *rc, int on, void *buf, uint32_t bytes)
{
    if (rc == NULL || rc->scene == NULL) {
        return SR_ERENDER_NULL;
    }
    rc->adaptive = 0;
    rc->corner = NULL;
    rc->corner_y[0] = rc->corner_y[1] = 0xFFFFu;
    if (!on) {
        return 0;
    }
    if (buf == NULL || bytes < SR_ADAPTIVE_BYTES(rc->width)) {
        return SR_ERENDER_ADAPTIVE;
    }
    rc->corner = (sr_corner_t *)buf;
    rc->corner_cols = (uint16_t)SR_ADAPTIVE_COLUMNS(rc->width);
    rc->adaptive = 1;
    return 0;
}

void sr_render_set_dither(sr_render_t *rc, int on)
{
    if (rc != NULL) {
        rc->dither = on ? 1u : 0u;
    }
}

void sr_render_set_culling(sr_render_t *rc, int on)
{
    if (rc != NULL) {
        rc->culling = on ? 1u : 0u;
    }
}

static sr_fx_t clamp01(sr_fx_t v)
{
    return v < 0 ? 0 : v > SR_FX_ONE ? SR_FX_ONE : v;
}

/* A primary ray's int32 direction component from its 64-bit sum v: v >>
 * shift, the high word when shift is 32 (the usual case, see
 * setup_primary: no variable 64-bit shift). */
static inline int32_t dir_word(int64_t v, int32_t shift)
{
    return shift == 32 ? (int32_t)(v >> 32) : (int32_t)(v >> shift);
}

/* sum / (k k) rounded, for k = 2, 3, 4 and 0 <= sum <= 16 2^16, without a
 * divide (docs/numerics.md, "Output arithmetic"). */
static int32_t mean_of(int32_t sum, uint8_t k)
{
    uint32_t x = (uint32_t)sum + (uint32_t)(k * k / 2);
    if (k == 3) {
        return (int32_t)(sr_umul64(x, 3817748708u) >> 35);
    }
    return (int32_t)(x >> (k == 2 ? 2 : 4));
}

/* Linear colour of the pixel whose first sample (ray-grid point xx, yy)
 * has the Q18.46 direction v, with n x n samples: the mean of the clamped
 * samples, rounded (sums < 2^21). The sample at (xx + i, yy + j) has
 * direction v + 2 i tr - 2 j tu (see setup_primary), stepped by adding.
 * Out of line, so that render_row's frame (on the stack with trace's on
 * every path) holds none of this. */
SR_NOINLINE
static void pixel_aa(sr_render_t *rc, const int64_t *v, sr_vec3_t *col)
{
    int32_t sum[3] = {0, 0, 0};
    int64_t r0 = v[0], r1 = v[1], r2 = v[2];
    int i, j;
    for (j = 0; j < rc->n; j++) {
        int64_t a0 = r0, a1 = r1, a2 = r2;
        r0 -= 2 * rc->tu[0]; /* the next sub-row: yy + 1 */
        r1 -= 2 * rc->tu[1];
        r2 -= 2 * rc->tu[2];
        for (i = 0; i < rc->n; i++) {
            sr_vec3_t dv, sc;
            dv.x = dir_word(a0, rc->dir_shift);
            dv.y = dir_word(a1, rc->dir_shift);
            dv.z = dir_word(a2, rc->dir_shift);
            a0 += 2 * rc->tr[0]; /* xx + 1 */
            a1 += 2 * rc->tr[1];
            a2 += 2 * rc->tr[2];
            sr_trace(rc, &dv, &sc);
            sum[0] += clamp01(sc.x);
            sum[1] += clamp01(sc.y);
            sum[2] += clamp01(sc.z);
        }
    }
    col->x = mean_of(sum[0], rc->n);
    col->y = mean_of(sum[1], rc->n);
    col->z = mean_of(sum[2], rc->n);
}

/* Renders row y into rgb (3 bytes a pixel) or px565. */
static int render_row(sr_render_t *rc, uint16_t y, uint8_t *rgb, uint16_t *px565)
{
    int64_t v[3], step[3];
    uint16_t x;
    int i;
    int64_t b, a0;
    if (rc == NULL || rc->scene == NULL || (rgb == NULL && px565 == NULL)) {
        return SR_ERENDER_NULL;
    }
    if (y >= rc->height) {
        return SR_ERENDER_LINE;
    }
    sr_accel_begin_line(rc, y);
    /* the first ray (sample) of the row, ray-grid point (0, n y), and the
     * step to the next pixel's, 2 n tr (see setup_primary) */
    b = (int64_t)rc->height * rc->n - 2 * (int64_t)y * rc->n - 1;
    a0 = 1 - (int64_t)rc->width * rc->n;
    for (i = 0; i < 3; i++) {
        v[i] = rc->hf[i] + b * rc->tu[i] + a0 * rc->tr[i];
        step[i] = 2 * rc->n * rc->tr[i];
    }
    for (x = 0; x < rc->width; x++) {
        sr_vec3_t col;
        uint8_t r8, g8, b8;
        if (rc->n == 1) {
            sr_vec3_t dv;
            dv.x = dir_word(v[0], rc->dir_shift);
            dv.y = dir_word(v[1], rc->dir_shift);
            dv.z = dir_word(v[2], rc->dir_shift);
            sr_trace(rc, &dv, &col);
        } else {
            pixel_aa(rc, v, &col);
        }
        v[0] += step[0];
        v[1] += step[1];
        v[2] += step[2];
        r8 = sr_enc8(col.x);
        g8 = sr_enc8(col.y);
        b8 = sr_enc8(col.z);
        if (rgb) {
            rgb[0] = r8;
            rgb[1] = g8;
            rgb[2] = b8;
            rgb += 3;
        } else if (rc->dither) {
            *px565++ = sr_rgb565_dither(r8, g8, b8, x, y);
        } else {
            *px565++ = sr_enc565(r8, g8, b8);
        }
    }
    return 0;
}

int sr_render_line_rgb888(sr_render_t *rc, uint16_t y, uint8_t *out)
{
    if (out == NULL) {
        return SR_ERENDER_NULL;
    }
    return render_row(rc, y, out, NULL);
}

int sr_render_line_rgb565(sr_render_t *rc, uint16_t y, uint16_t *out)
{
    if (out == NULL) {
        return SR_ERENDER_NULL;
    }
    return render_row(rc, y, NULL, out);
}
