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
    rc->sig_on = 0;
    rc->corner = NULL;
    rc->corner_slots = 0;
    rc->band_done = 0xFFFFu;
    rc->sig = 0;
    setup_primary(rc);
    sr_accel_begin_frame(rc);
    return 0;
}

/* The store's row numbers, after its samples: the row slot i holds
 * (0xFFFF: none). */
static uint16_t *slot_rows(const sr_render_t *rc)
{
    return (uint16_t *)(void *)(rc->corner +
                                (uint32_t)rc->corner_slots * SR_ADAPTIVE_COLUMNS(rc->width));
}

/* No corner row is held (a new frame, other samples). */
static void forget_corners(sr_render_t *rc)
{
    uint16_t i, *rows;
    if (rc->corner == NULL) {
        return;
    }
    rows = slot_rows(rc);
    for (i = 0; i < rc->corner_slots; i++) {
        rows[i] = 0xFFFFu;
    }
    rc->band_done = 0xFFFFu;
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
    forget_corners(rc); /* they were pixels of other samples */
    setup_primary(rc);
    return 0;
}

int sr_render_set_adaptive(sr_render_t *rc, int on, void *buf, uint32_t bytes)
{
    uint32_t slots, rows;
    if (rc == NULL || rc->scene == NULL) {
        return SR_ERENDER_NULL;
    }
    rc->adaptive = 0;
    rc->corner = NULL;
    rc->corner_slots = 0;
    if (!on) {
        return 0;
    }
    if (buf == NULL || bytes < SR_ADAPTIVE_BYTES(rc->width)) {
        return SR_ERENDER_ADAPTIVE;
    }
    /* as many corner rows as fit, up to the frame's (SR_ADAPTIVE_COLUMNS
     * of the height); their row numbers follow the samples */
    slots = bytes / SR_ADAPTIVE_ROW_BYTES(rc->width);
    rows = SR_ADAPTIVE_COLUMNS(rc->height);
    slots = slots < rows ? slots : rows < 2u ? 2u : rows;
    rc->corner_slots = (uint16_t)slots;
    rc->corner = (sr_corner_t *)buf;
    forget_corners(rc);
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

/* ---- adaptive sampling (docs/adaptive.md) ---------------------------- */

#define SIG_SEED 2166136261u /* FNV-1a's offset basis */

/* The 8-bit colour of pixel (x, y), traced as render_row traces it (the
 * same primary ray, computed from x instead of stepped to it, exactly:
 * see setup_primary), and with sig_on its signature in rc->sig. The cull
 * list must cover row y. */
SR_NOINLINE
static void trace_pixel(sr_render_t *rc, uint16_t x, uint16_t y, uint8_t *out)
{
    int64_t v[3];
    sr_vec3_t col;
    int64_t b = (int64_t)rc->height * rc->n - 2 * (int64_t)y * rc->n - 1;
    int64_t a = 1 - (int64_t)rc->width * rc->n + 2 * (int64_t)rc->n * x;
    int i;
    for (i = 0; i < 3; i++) {
        v[i] = rc->hf[i] + b * rc->tu[i] + a * rc->tr[i];
    }
    rc->sig = SIG_SEED;
    rc->sig_depth = -1;
    if (rc->n == 1) {
        sr_vec3_t dv;
        dv.x = dir_word(v[0], rc->dir_shift);
        dv.y = dir_word(v[1], rc->dir_shift);
        dv.z = dir_word(v[2], rc->dir_shift);
        sr_trace(rc, &dv, &col);
    } else {
        pixel_aa(rc, v, &col);
    }
    out[0] = sr_enc8(col.x);
    out[1] = sr_enc8(col.y);
    out[2] = sr_enc8(col.z);
}

/* One output row's view of the samples: the band's sample rows (top y0,
 * middle y0 + 2 when the band is 4 rows tall, bottom y1) in the store,
 * and the band whose cull list is in place. */
typedef struct {
    sr_render_t *rc;
    sr_corner_t *top, *mid, *bot;
    uint16_t y0, y1;
    uint16_t listed; /* the row whose cull list is in place (0xFFFF: none) */
} band_t;

/* Make the cull list row y's. */
static void use_list(band_t *bd, uint16_t y)
{
    if (bd->listed != y) {
        sr_accel_begin_line(bd->rc, y);
        bd->listed = y;
    }
}

#define SAMPLE_TRACED 0x01u
#define BLOCK_KNOWN 0x02u
#define BLOCK_AGREES 0x04u
#define EDGE_AGREES 0x08u

/* The store's row for sample row y (an even row or the last one): its
 * slot is its index modulo the slots, so the three rows of a band never
 * share one. A row newly given a slot starts with no sample traced. */
static sr_corner_t *sample_row(sr_render_t *rc, uint16_t y)
{
    uint16_t slot = (uint16_t)(((uint32_t)y + 1u) / 2u % rc->corner_slots), c;
    uint16_t cols = (uint16_t)SR_ADAPTIVE_COLUMNS(rc->width), *rows = slot_rows(rc);
    sr_corner_t *row = rc->corner + (uint32_t)slot * cols;
    if (rows[slot] != y) {
        for (c = 0; c < cols; c++) {
            row[c].flags = 0;
        }
        rows[slot] = y;
        rc->band_done = 0xFFFFu;
    }
    return row;
}

/* Sample (x, y) of row `row` (x even or the last pixel), traced the first
 * time it is asked for. */
SR_NOINLINE
static void trace_sample(band_t *bd, sr_corner_t *sp, uint16_t x, uint16_t y)
{
    sr_render_t *rc = bd->rc;
    use_list(bd, y);
    rc->sig_on = 1;
    trace_pixel(rc, x, y, sp->rgb);
    rc->sig_on = 0;
    sp->sig = rc->sig;
    sp->flags |= SAMPLE_TRACED;
    if (rc->sig_depth >= 0) {
        sp->flags |= SR_SAMPLE_DEPTH;
        sp->depth = (uint16_t)(rc->sig_depth >> 8 < 0xFFFF ? rc->sig_depth >> 8 : 0xFFFF);
    }
}

static SR_INLINE const sr_corner_t *sample(band_t *bd, sr_corner_t *row, uint16_t x, uint16_t y)
{
    sr_corner_t *sp = &row[((uint32_t)x + 1u) / 2u];
    if (!(sp->flags & SAMPLE_TRACED)) {
        trace_sample(bd, sp, x, y);
    }
    return sp;
}

/* Pixel (x, y) of the band's output row, traced (not kept). */
static void traced(band_t *bd, uint16_t x, uint16_t y, uint8_t *out)
{
    use_list(bd, y);
    trace_pixel(bd->rc, x, y, out);
}

/* 1 when samples a and b may be blended: the same signature and no channel
 * apart by more than SR_ADAPTIVE_CONTRAST. */
/* 1 when depths lo <= hi are near enough (SR_ADAPTIVE_DEPTH). */
static int near_depths(uint32_t lo, uint32_t hi)
{
    return (hi - lo) * (uint32_t)SR_ADAPTIVE_DEPTH <= lo;
}

static int agree(const sr_corner_t *a, const sr_corner_t *b)
{
    int i;
    if (a->sig != b->sig || ((a->flags ^ b->flags) & SR_SAMPLE_DEPTH)) {
        return 0;
    }
    if ((a->flags & SR_SAMPLE_DEPTH) &&
        !(a->depth < b->depth ? near_depths(a->depth, b->depth) : near_depths(b->depth, a->depth))) {
        return 0;
    }
    for (i = 0; i < 3; i++) {
        int d = (int)a->rgb[i] - (int)b->rgb[i];
        if (d > SR_ADAPTIVE_CONTRAST || d < -SR_ADAPTIVE_CONTRAST) {
            return 0;
        }
    }
    return 1;
}

/* agree() for every pair of a, b, c, d: one signature, and each channel's
 * largest and smallest value no further apart than SR_ADAPTIVE_CONTRAST. */
static int agree4(const sr_corner_t *a, const sr_corner_t *b, const sr_corner_t *c,
                  const sr_corner_t *d)
{
    int i;
    if (a->sig != b->sig || a->sig != c->sig || a->sig != d->sig) {
        return 0;
    }
    if ((a->flags | b->flags | c->flags | d->flags) & SR_SAMPLE_DEPTH) {
        uint32_t lo = a->depth, hi = lo;
        const sr_corner_t *e[3];
        e[0] = b;
        e[1] = c;
        e[2] = d;
        for (i = 0; i < 3; i++) {
            if (!(e[i]->flags & a->flags & SR_SAMPLE_DEPTH)) {
                return 0;
            }
            lo = e[i]->depth < lo ? e[i]->depth : lo;
            hi = e[i]->depth > hi ? e[i]->depth : hi;
        }
        if (!near_depths(lo, hi)) {
            return 0;
        }
    }
    for (i = 0; i < 3; i++) {
        int lo = a->rgb[i], hi = lo, v = b->rgb[i];
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
        v = c->rgb[i];
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
        v = d->rgb[i];
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
        if (hi - lo > SR_ADAPTIVE_CONTRAST) {
            return 0;
        }
    }
    return 1;
}

/* ceil(2^16 / d) for d = 1..16: (num * inv[d]) >> 16 is floor(num / d)
 * for every num <= 16 * 255 + 8 (the error stays below 1/d). */
static const uint32_t inv_of[17] = { 0,     65536, 32768, 21846, 16384, 13108,
                                     10923, 9363,  8192,  7282,  6554,  5958,
                                     5462,  5042,  4682,  4370,  4096 };

/* out = a + (b - a) t / d, rounded (0 < t < d <= 4) */
static void blend2(const sr_corner_t *a, const sr_corner_t *b, uint32_t t, uint32_t d,
                   uint8_t *out)
{
    int i;
    for (i = 0; i < 3; i++) {
        uint32_t num = (uint32_t)a->rgb[i] * (d - t) + (uint32_t)b->rgb[i] * t + d / 2u;
        out[i] = (uint8_t)((num * inv_of[d]) >> 16);
    }
}

/* out = the bilinear blend of corners a (top left), b (top right), c
 * (bottom left), d at (tx, ty) in a dx x dy block, rounded. */
static void blend4(const sr_corner_t *a, const sr_corner_t *b, const sr_corner_t *c,
                   const sr_corner_t *d, uint32_t tx, uint32_t ty, uint32_t dx, uint32_t dy,
                   uint8_t *out)
{
    uint32_t dd = dx * dy;
    int i;
    for (i = 0; i < 3; i++) {
        uint32_t num = ((uint32_t)a->rgb[i] * (dx - tx) + (uint32_t)b->rgb[i] * tx) * (dy - ty) +
                       ((uint32_t)c->rgb[i] * (dx - tx) + (uint32_t)d->rgb[i] * tx) * ty + dd / 2u;
        out[i] = (uint8_t)((num * inv_of[dd]) >> 16);
    }
}

/* Write pixels x .. x+n-1 of row y from n 8-bit triples: RGB888 or
 * RGB565 (dithered where asked). */
static void put_run(const sr_render_t *rc, uint8_t *rgb, uint16_t *px565, uint16_t x,
                    uint16_t y, const uint8_t *c, uint16_t n)
{
    uint16_t e = (uint16_t)(x + n);
    if (rgb) {
        for (rgb += 3u * x; x < e; x++, c += 3, rgb += 3) {
            rgb[0] = c[0];
            rgb[1] = c[1];
            rgb[2] = c[2];
        }
    } else if (rc->dither) {
        for (; x < e; x++, c += 3) {
            px565[x] = sr_rgb565_dither(c[0], c[1], c[2], x, y);
        }
    } else {
        for (; x < e; x++, c += 3) {
            px565[x] = sr_enc565(c[0], c[1], c[2]);
        }
    }
}

static void copy3(uint8_t *out, const sr_corner_t *s)
{
    out[0] = s->rgb[0];
    out[1] = s->rgb[1];
    out[2] = s->rgb[2];
}

/* The pixel `t` of 2 between samples a and b 2 apart (t = 1: between
 * them) when they agree, else traced at (x, y). */
static void half_step(band_t *bd, const sr_corner_t *a, const sr_corner_t *b, uint16_t x,
                      uint16_t y, uint8_t *out)
{
    if (agree(a, b)) {
        blend2(a, b, 1u, 2u, out);
    } else {
        traced(bd, x, y, out);
    }
}

/* Pixels x0+1 .. x1-1 of corner row y (band.top) into out: between the
 * corners x0 and x1 of their segment, or (4 apart) around its middle
 * sample. */
SR_NOINLINE
static void edge_row(band_t *bd, uint16_t x0, uint16_t x1, uint16_t y, uint8_t *out)
{
    const sr_corner_t *a = sample(bd, bd->top, x0, y), *b = sample(bd, bd->top, x1, y), *m;
    uint32_t dx = (uint32_t)(x1 - x0);
    uint16_t x;
    if (agree(a, b)) {
        for (x = (uint16_t)(x0 + 1u); x < x1; x++, out += 3) {
            blend2(a, b, (uint32_t)(x - x0), dx, out);
        }
    } else if (dx != 4u) {
        for (x = (uint16_t)(x0 + 1u); x < x1; x++, out += 3) {
            traced(bd, x, y, out);
        }
    } else {
        m = sample(bd, bd->top, (uint16_t)(x0 + 2u), y);
        half_step(bd, a, m, (uint16_t)(x0 + 1u), y, out);
        copy3(out + 3, m);
        half_step(bd, m, b, (uint16_t)(x0 + 3u), y, out + 6);
    }
}

/* What the corners of the block whose left column is x0 (and right x1)
 * say: BLOCK_AGREES, EDGE_AGREES (its left edge: a and c). Kept in the
 * middle row's sample at x0 when the band has one (its rows' samples
 * never change while it is in the store: they are traced values). */
static uint8_t block_of(band_t *bd, uint16_t x0, uint16_t x1)
{
    sr_corner_t *m = bd->mid != NULL ? &bd->mid[x0 / 2u] : NULL;
    const sr_corner_t *a, *c;
    uint8_t f;
    if (m != NULL && (m->flags & BLOCK_KNOWN)) {
        return m->flags;
    }
    a = sample(bd, bd->top, x0, bd->y0);
    c = sample(bd, bd->bot, x0, bd->y1);
    f = agree(a, c) ? EDGE_AGREES : 0u;
    if (x1 != x0 && agree4(a, sample(bd, bd->top, x1, bd->y0), c, sample(bd, bd->bot, x1, bd->y1))) {
        f |= BLOCK_AGREES;
    }
    if (m != NULL) {
        m->flags = (uint8_t)(m->flags | f | BLOCK_KNOWN);
    }
    return f;
}

/* Trace the samples an interior row of the band can ask for, one sample
 * row at a time (each with its own cull list): the bottom row's corners,
 * then where corners disagree the middle row's and the edges' middle
 * samples. Only speed: sample() traces whatever is still missing. Once per
 * band while its rows stay in the store. */
SR_COLD SR_NOINLINE
static void prefetch(band_t *bd, uint16_t last)
{
    sr_render_t *rc = bd->rc;
    uint16_t x0, x1, pass, ym = (uint16_t)(bd->y0 + 2u);
    for (x0 = 0;; x0 = (uint16_t)(x0 + 4u)) {
        (void)sample(bd, bd->bot, x0 < last ? x0 : last, bd->y1);
        (void)sample(bd, bd->top, x0 < last ? x0 : last, bd->y0);
        if (x0 >= last) {
            break;
        }
    }
    if (bd->mid == NULL) {
        rc->band_done = bd->y0;
        return;
    }
    /* pass 0: the middle row; 1: the top edges' middles; 2: the bottom's */
    for (pass = 0; pass < 3u; pass++) {
        for (x0 = 0; x0 <= last; x0 = x1) {
            uint8_t f;
            x1 = (uint16_t)(x0 + 4u < last ? x0 + 4u : last);
            f = block_of(bd, x0, x1);
            if (pass == 0u && !(f & EDGE_AGREES)) {
                (void)sample(bd, bd->mid, x0, ym);
            }
            if (x1 - x0 != 4u) {
                if (x1 == x0) {
                    break;
                }
                continue;
            }
            if (f & BLOCK_AGREES) {
                continue;
            }
            if (pass == 0u) {
                (void)sample(bd, bd->mid, x0, ym);
                (void)sample(bd, bd->mid, (uint16_t)(x0 + 2u), ym);
                (void)sample(bd, bd->mid, x1, ym);
            } else {
                (void)sample(bd, pass == 1u ? bd->top : bd->bot, (uint16_t)(x0 + 2u),
                             pass == 1u ? bd->y0 : bd->y1);
            }
        }
    }
    rc->band_done = bd->y0;
}

/* The pixels x0 .. x1-1 (x0 on a corner column) of interior row y into
 * out (the rules: docs/adaptive.md). */
static void block_split(band_t *bd, uint16_t x0, uint16_t x1, uint16_t y, uint8_t f,
                        uint8_t *out);

static SR_INLINE void block_row(band_t *bd, uint16_t x0, uint16_t x1, uint16_t y, uint8_t *out)
{
    uint16_t ty = (uint16_t)(y - bd->y0), dy = (uint16_t)(bd->y1 - bd->y0);
    uint16_t dx = (uint16_t)(x1 - x0), x;
    const sr_corner_t *a, *b, *c, *d;
    uint8_t f = bd->mid != NULL ? bd->mid[x0 / 2u].flags : 0u;
    f = (f & BLOCK_KNOWN) ? f : block_of(bd, x0, x1);
    if (f & BLOCK_AGREES) {
        /* the common case: the bilinear blend of the corners (the left
         * column's then the blend of a and c), stepped along the row:
         * num = the left column's value times dx, plus (right - left) */
        uint32_t num[3], inv = inv_of[(uint32_t)dx * dy];
        int32_t step[3];
        int i;
        a = sample(bd, bd->top, x0, bd->y0);
        c = sample(bd, bd->bot, x0, bd->y1);
        b = sample(bd, bd->top, x1, bd->y0);
        d = sample(bd, bd->bot, x1, bd->y1);
        for (i = 0; i < 3; i++) {
            uint32_t left = (uint32_t)a->rgb[i] * (dy - ty) + (uint32_t)c->rgb[i] * ty;
            uint32_t right = (uint32_t)b->rgb[i] * (dy - ty) + (uint32_t)d->rgb[i] * ty;
            step[i] = (int32_t)right - (int32_t)left;
            num[i] = left * dx + (uint32_t)dx * dy / 2u;
        }
        for (x = x0; x < x1; x++, out += 3) {
            for (i = 0; i < 3; i++) {
                out[i] = (uint8_t)((num[i] * inv) >> 16);
                num[i] = (uint32_t)((int32_t)num[i] + step[i]);
            }
        }
        return;
    }
    block_split(bd, x0, x1, y, f, out);
}

/* block_row() where the block's corners disagree: its left column's
 * pixel from a and c (or the middle sample between), then four 2 x 2
 * blocks, or at the right or bottom edge every pixel traced. */
SR_NOINLINE
static void block_split(band_t *bd, uint16_t x0, uint16_t x1, uint16_t y, uint8_t f,
                        uint8_t *out)
{
    uint16_t ty = (uint16_t)(y - bd->y0), dy = (uint16_t)(bd->y1 - bd->y0);
    uint16_t dx = (uint16_t)(x1 - x0), ym = (uint16_t)(bd->y0 + 2u), x;
    const sr_corner_t *a = sample(bd, bd->top, x0, bd->y0), *c = sample(bd, bd->bot, x0, bd->y1);
    /* the pixel on the corner column: between a and c, or around the
     * middle sample l */
    if (f & EDGE_AGREES) {
        blend2(a, c, ty, dy, out);
    } else if (bd->mid == NULL) {
        traced(bd, x0, y, out);
    } else {
        const sr_corner_t *l = sample(bd, bd->mid, x0, ym);
        if (ty == 2u) {
            copy3(out, l);
        } else {
            half_step(bd, ty < 2u ? a : l, ty < 2u ? l : c, x0, y, out);
        }
    }
    out += 3;
    if (dx == 4u && bd->mid != NULL) {
        /* four 2 x 2 blocks: the corners of the half this row is in */
        const sr_corner_t *s[6]; /* left, middle, right of its top, then its bottom */
        sr_corner_t *ra = ty <= 2u ? (ty < 2u ? bd->top : bd->mid) : bd->mid;
        sr_corner_t *rb = ty >= 2u ? (ty > 2u ? bd->bot : bd->mid) : bd->mid;
        uint16_t ya = ty < 2u ? bd->y0 : ym, yb = ty > 2u ? bd->y1 : ym, xm = (uint16_t)(x0 + 2u);
        s[0] = sample(bd, ra, x0, ya);
        s[1] = sample(bd, ra, xm, ya);
        s[2] = sample(bd, ra, x1, ya);
        s[3] = sample(bd, rb, x0, yb);
        s[4] = sample(bd, rb, xm, yb);
        s[5] = sample(bd, rb, x1, yb);
        for (x = (uint16_t)(x0 + 1u); x < x1; x++, out += 3) {
            int h = x < xm ? 0 : 1; /* the left or right 2 x 2 block */
            if (ty == 2u) {
                /* the middle row: samples at x0, xm, x1 */
                if (x == xm) {
                    copy3(out, s[1]);
                } else {
                    half_step(bd, s[h], s[h + 1], x, y, out);
                }
            } else if (x == xm) {
                half_step(bd, s[1], s[4], x, y, out); /* the middle column */
            } else if (agree4(s[h], s[h + 1], s[h + 3], s[h + 4])) {
                blend4(s[h], s[h + 1], s[h + 3], s[h + 4], 1u, 1u, 2u, 2u, out);
            } else {
                traced(bd, x, y, out);
            }
        }
        return;
    }
    for (x = (uint16_t)(x0 + 1u); x < x1; x++, out += 3) {
        traced(bd, x, y, out); /* a block at the right or bottom edge */
    }
}

/* Row y with adaptive sampling (the rules: docs/adaptive.md). Every pixel
 * is a function of the samples alone, so rows may come in any order; a
 * sample is traced once while its row stays in the store. Blocks are 4
 * pixels wide but at the right edge; each goes out in one put_run(). */
SR_NOINLINE
static void render_row_adaptive(sr_render_t *rc, uint16_t y, uint8_t *rgb, uint16_t *px565)
{
    band_t bd;
    uint16_t last = (uint16_t)(rc->width - 1u), x0, x1;
    uint8_t px[4 * 3];
    int corner_row = y % 4u == 0u || y == rc->height - 1u;
    bd.rc = rc;
    bd.mid = bd.bot = NULL;
    bd.listed = 0xFFFFu; /* (render_row's list may be another row's) */
    if (corner_row) {
        bd.y0 = bd.y1 = y;
        bd.top = sample_row(rc, y);
    } else {
        bd.y0 = (uint16_t)(y - y % 4u);
        bd.y1 = (uint16_t)(bd.y0 + 4u < rc->height - 1u ? bd.y0 + 4u : rc->height - 1u);
        bd.top = sample_row(rc, bd.y0);
        bd.bot = sample_row(rc, bd.y1);
        if (bd.y1 - bd.y0 == 4u) {
            bd.mid = sample_row(rc, (uint16_t)(bd.y0 + 2u));
        }
        if (rc->band_done != bd.y0) {
            prefetch(&bd, last);
        }
    }
    for (x0 = 0;; x0 = x1) {
        x1 = (uint16_t)(x0 + 4u < last ? x0 + 4u : last);
        if (x1 == x0) {
            x1 = (uint16_t)(x0 + 1u); /* the last column alone */
        }
        if (corner_row) {
            copy3(px, sample(&bd, bd.top, x0, y));
            if (x1 > x0 + 1u) {
                edge_row(&bd, x0, x1, y, px + 3);
            }
        } else {
            block_row(&bd, x0, x0 == last ? x0 : x1, y, px);
        }
        put_run(rc, rgb, px565, x0, y, px, (uint16_t)(x1 - x0));
        if (x1 > last) {
            break;
        }
    }
}

/* Renders row y (checked by line()) into rgb (3 bytes a pixel) or px565. */
SR_NOINLINE
static int render_row(sr_render_t *rc, uint16_t y, uint8_t *rgb, uint16_t *px565)
{
    int64_t v[3], step[3];
    uint16_t x;
    int i;
    int64_t b, a0;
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

/* Row y by render_row, or with adaptive sampling on by
 * render_row_adaptive (called from here, so that render_row's frame is
 * not on the stack under it). */
static int line(sr_render_t *rc, uint16_t y, uint8_t *rgb, uint16_t *px565)
{
    if (rc == NULL || rc->scene == NULL || (rgb == NULL && px565 == NULL)) {
        return SR_ERENDER_NULL;
    }
    if (y >= rc->height) {
        return SR_ERENDER_LINE;
    }
    if (rc->adaptive) {
        render_row_adaptive(rc, y, rgb, px565);
        return 0;
    }
    return render_row(rc, y, rgb, px565);
}

int sr_render_line_rgb888(sr_render_t *rc, uint16_t y, uint8_t *out)
{
    return line(rc, y, out, NULL);
}

int sr_render_line_rgb565(sr_render_t *rc, uint16_t y, uint16_t *out)
{
    return line(rc, y, NULL, out);
}
