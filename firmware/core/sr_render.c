/*
 * sr_render.c - the scanline renderer: primary rays, hits, shading,
 * shadows, checker, background and bounces, per the Render spec in
 * DESIGN.md.
 *
 * Formats. Points and t are Q16.16 in scene space, directions and normals
 * Q2.30, colours Q16.16 linear. Products go through 64 bits.
 *
 * Ranges (why nothing overflows). The loader keeps every scene coordinate
 * within +-64 (SR_COORD_MAX). A hit point is "near" when t < SR_T_NEAR
 * (4096) and every coordinate is within +-SR_FAR (8192); only near points
 * start shadow and reflection rays, so ray origins stay within +-8192 (raw
 * < 2^29), differences of an origin and a scene point within +-8256 (raw <
 * 2^30), and the three-term 64-bit dot products of such vectors below
 * 3 * 2^60. Spheres and triangles lie within +-64, so their hits are always
 * near. A plane can be hit far away (towards its horizon): such a hit is
 * placed at t = min(t, SR_T_CLAMP), within +-32256 of the origin (fits
 * Q16.16), and shaded without shadow rays, its reflection taking the
 * background in the mirror direction (see the readings below). Shading sums
 * are bounded by ambient (<= 16) + 8 lights x 64 x (kd + ks <= 32) < 2^15.
 *
 * Primary rays are built without division: the direction of pixel (x, y)
 * scaled by H is  H f + (2x + 1 - W) t r + (H - 2y - 1) t u,  an exact
 * integer combination of per-frame constants in Q18.46 (see
 * sr_render_begin), normalised once per pixel with the table-and-Newton
 * reciprocal square root. Each component is below (W t + H t + H) 2^46,
 * under 2^63 for W, H <= 4096 and t < 8.
 *
 * Divides and square roots are kept off the common path: a sphere takes its
 * square root only when the ray passes the closest-approach test and could
 * beat the nearest hit so far; a plane or triangle divides only after a
 * sign test and a multiply-compare show that its t is positive and nearer.
 * Shadow rays against planes need no division at all.
 *
 * Readings of the spec this implementation chose (also in the closing
 * notes of issue 2):
 *  - "miss if d.n = 0" is taken in fixed point: d.n rounding to 0 misses.
 *  - Far plane hits (t >= 4096 scene units, 256x the compiled scene's
 *    size, or beyond +-8192): Q16.16 cannot carry rays from there, and the
 *    checker phase there is below the format's precision anyway. Such a
 *    point is shaded unshadowed (its shadow ray would cross 4096+ units at
 *    a grazing angle), its reflection is the background in the mirror
 *    direction (what a ray leaving the scene's far outskirts sees), and
 *    beyond t = 24000 the hit is placed at t = 24000 along the ray. The
 *    pixels this touches are the rows next to a plane's horizon.
 *  - The sphere's d^2 = |c-o|^2 - tca^2 is computed as |(c-o) - tca d|^2,
 *    the same number for a unit d, but stable in fixed point.
 *  - max(0, m.l)^0 is 1 (as pow(0, 0) is), so shininess 0 adds ks to every
 *    lit point.
 *  - The sphere normal is (p - c) / rho as the spec says, computed as
 *    (p - c) * (1/rho) with 1/rho to 30 bits, not renormalised.
 *  - Signed right shifts are arithmetic (floor), as on gcc and clang for
 *    every target we build.
 */
#include <stddef.h>
#include "sr_render.h"
#include "sr_fx_tables.h"
#include "sr_geom.h"

/* Culling margin, scene units. A fixed-point ray can hit an object a
 * little outside its exact silhouette: the sphere test's d^2 is within a
 * few 2^-16 |q| of exact, the bound test (misses_bound) allows 4 |tca| + 16
 * raw units of d^2, i.e. at most 2^-3.5 in radius for a tiny bound at
 * distance 256. The cull test's own rounding is below 2^-8. A quarter unit
 * covers all of it, so culling never drops an object a ray hits (and the
 * culling-off test proves the images identical). */
#define SR_CULL_MARGIN (SR_FX_ONE / 4)

/* Clusters (sr_scene.c builds them): a run of triangles whose ball holds
 * every member's bound ball with SR_CLUSTER_MARGIN (1/4) to spare. When
 * the ball test says the ray misses, every member's own bound test (the
 * first step of its hit test) would have said so too, so the run is
 * skipped without changing any result:
 *  - misses_bound passes a ray only if its exact d^2 to the centre is
 *    within r^2 + 8 |tca| + 17 raw Q32.32 units (computed d^2 within 4
 *    |tca| + 1 of exact, the test allowing 4 |tca| + 16). For |tca| < 256
 *    that is r^2 + 2^-5, so a member's test passes only for rays within
 *    r_m + 2^-2.5 of its centre c_m, hence within r - 1/4 + 2^-2.5 < r of
 *    the cluster's centre: such a ray is never rejected by the cluster's
 *    test (which never rejects a ray the exact geometry lets through).
 *  - its tca range tests: tca at the centre differs from a member's by at
 *    most |c - c_m| <= r - r_m - 1/4 (plus 2^-14 of rounding), so a member
 *    inside its range puts the cluster inside its own.
 * |tca_m| <= |tca| + |c - c_m| < 128 + 112 when the cluster's tca <= 128
 * (and tca >= -r - 2 after the range test), so the cluster test applies
 * only there and passes the ray on otherwise: rays from the scene's own
 * region (the camera, hit points near objects) always use it. */
#define SR_CLUSTER_TCA_MAX (128 * SR_FX_ONE)

/* 1 when some cluster of scene s holds two or more triangles; else each
 * triangle is its own cluster and the loops test them one by one as the
 * other kinds (without a cluster loop's overhead). */
#define CLUSTERED(s) ((s)->n_clusters < (s)->n_triangles_drawn)

/* sr_fx_mul(a, b) for a >= 0 and 0 <= b <= 1 (Q16.16: b <= 2^16): the
 * colours, weights and transmittances of the shading. b = 1 gives a
 * (a 2^16 >> 16); below 1, b has 16 bits and, where products are formed
 * in software (SR_MUL_SPLIT), sr_mul16_shr takes two 16 x 16 products
 * for a full product's four and a call. The same number either way. */
static inline sr_fx_t mul_frac(sr_fx_t a, sr_fx_t b)
{
#if SR_MUL_SPLIT
    return b >= SR_FX_ONE ? a : (sr_fx_t)sr_mul16_shr((uint32_t)a, (uint32_t)b, 16);
#else
    return sr_fx_mul(a, b);
#endif
}

/* sr_fx_mul(a, b) for a >= 0 and a light's colour channel b >= 0 (times
 * its intensity: above 1 only for a light brighter than 1): mul_frac's
 * shorter products where b <= 1. */
static inline sr_fx_t mul_light(sr_fx_t a, sr_fx_t b)
{
#if SR_MUL_SPLIT
    if (b <= SR_FX_ONE) {
        return mul_frac(a, b);
    }
#endif
    return sr_fx_mul(a, b);
}

/* k u for a Q16.16 k >= 0 (the bias, kd, ks) and a Q2.30 u:
 * sr_mul_unit(k, u). A k below 1 (2^16) has 16 bits, and where products
 * are formed in software (SR_MUL_SPLIT) sr_mul16_unit takes two 16 x 16
 * products for it. */
static inline sr_fx_t mul_small(sr_fx_t k, sr_unit_t u)
{
#if SR_MUL_SPLIT
    if ((uint32_t)k < 65536u) {
        return sr_mul16_unit(u, (uint32_t)k);
    }
    if (k == SR_FX_ONE) {
        return u >> 14; /* floor(2^16 u / 2^30); a kd of 1 is common */
    }
#endif
    return sr_mul_unit(k, u);
}

/* sr_mul_unit(k, u) for a Q16.16 k in [-1, 1] (a difference of colours)
 * and u >= 0: k u = |k| (-u) for k < 0, so mul_small's forms serve. */
static inline sr_fx_t mul_diff(sr_fx_t k, sr_unit_t u)
{
#if SR_MUL_SPLIT
    return k < 0 ? mul_small(-k, -u) : mul_small(k, u);
#else
    return sr_mul_unit(k, u);
#endif
}

/* 1 when the ray certainly meets none of cluster c's triangles before
 * tmax (a run of one: its own hit test decides, at the same cost). */
static inline int cluster_misses(const sr_cluster_t *c, const sr_ray_t *ray, sr_fx_t tmax)
{
    return c->end - c->first > 1 &&
           sr_geom_misses_ball(&c->center, c->radius, ray, tmax, SR_CLUSTER_TCA_MAX);
}

typedef sr_ray_t ray_t;

#define SR_MAX_BOUNCES 8                  /* the blob's limit on max_bounces */
#define SR_L_MAX ((sr_fx_t)16384 * SR_FX_ONE) /* cap on a local colour L */

typedef struct {
    sr_fx_t t;
    uint8_t kind;  /* SR_KIND_* */
    uint16_t index;
    sr_surf_t sf;  /* which surface of the object (sr_geom.h) */
} hit_t;

/* 1 for the kinds that are solids (sr_kinds.h). */
static const uint8_t kind_solid[SR_KIND_END] = {
    0,
#define SR_X_SOLID(NAME, name, plural, tag, size, max, solid, ...) solid,
    SR_OBJECT_KINDS(SR_X_SOLID)
#undef SR_X_SOLID
};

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

/* Once-a-frame set-up (sr_render_begin and what it calls) is built for
 * size (GCC's cold attribute): it keeps the firmware within its flash
 * target and costs nothing a pixel. (Not the once-a-line cull list: GCC
 * takes a path that calls a cold function for a cold path, and render_row
 * calls build_active on every line; so marked, every scene measured
 * 5-14% slower.) */
#if defined(__GNUC__)
#define SR_COLD __attribute__((cold))
#else
#define SR_COLD
#endif

/* The per-frame primary-ray constants for n x n samples: the ray grid is
 * (n W) x (n H) and the direction of grid point (xx, yy), scaled by n H,
 * is  n H f + (2 xx + 1 - n W) t r + (n H - 2 yy - 1) t u  (the camera
 * formula at (x + (i + 1/2)/n, y + (j + 1/2)/n), times n H). Q18.46 for
 * n = 1; for n > 1 every constant is divided by 4 (exactly, for hf), which
 * keeps each component below ((W t + H t + H) n) 2^44 < 2^63. */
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

SR_COLD static void setup_cones(sr_render_t *rc);
SR_COLD static void setup_sides(sr_render_t *rc);

SR_COLD int sr_render_begin(sr_render_t *rc, const sr_scene_t *scene, uint16_t width,
                            uint16_t height)
{
    int i;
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
    for (i = 0; i < SR_KIND_END - 1; i++) {
        rc->n_active[i] = 0;
    }
    i = SR_KIND_NONE;
#define SR_X_LAST(NAME, name, plural, ...) \
    i = scene->n_##plural##_drawn > 0 ? SR_KIND_##NAME : i;
    SR_OBJECT_KINDS(SR_X_LAST)
#undef SR_X_LAST
    rc->last_kind = (uint8_t)i;
    setup_primary(rc);
    setup_cones(rc);
    setup_sides(rc);
    /* Primary rays start at the camera, so the plane test's k - o.n is
     * the same number for all of them (computed as the test would). */
    for (i = 0; i < 4 && (uint16_t)i < scene->n_planes_drawn; i++) {
        const sr_plane_t *pl = &scene->planes[i];
        rc->cam_num[i] = pl->k - sr_dot_unit(&scene->camera.position, &pl->n);
    }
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
    setup_primary(rc);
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

/* ---- intersection ---------------------------------------------------- */

/* Each loop below is generated from the kind table (sr_kinds.h) and calls
 * the kind's functions of sr_geom.h, in table order. A loop stops at
 * kind K when no later kind has a drawn object (rc->last_kind < K): the
 * test is made before the triangles and before the boxes only, where
 * scenes of spheres and planes, or of those and triangles, end (each test
 * costs a compare and a branch on every ray; at every kind it measured
 * 30-90 instructions a pixel slower on Cortex-M3 in csg scenes). */
#define KIND_STOP(NAME)                                                    \
    ((SR_KIND_##NAME == SR_KIND_TRIANGLE || SR_KIND_##NAME == SR_KIND_BOX) && \
     SR_KIND_##NAME > rc->last_kind)

#define CONSIDER(NAME, name, obj, i)                                        \
    do {                                                                    \
        sr_surf_t sf_;                                                      \
        sr_fx_t t_;                                                         \
        sf_.part = 0;                                                       \
        t_ = sr_geom_hit_##name(s, (obj), ray, best->t, &sf_);              \
        if (t_ >= 0) {                                                      \
            best->t = t_;                                                   \
            best->kind = SR_KIND_##NAME;                                    \
            best->sf = sf_;                                                 \
            best->index = (i);                                              \
        }                                                                   \
    } while (0)

/* 1 for kinds whose objects can have a shadow cone (all bounded kinds). */
#define CONE_KIND(NAME) (SR_KIND_##NAME != SR_KIND_PLANE)

/* 1 when the ray (direction l >> 16) may cross the cone of entry c. */
static inline int cone_crossed(const int16_t *c, int32_t lx, int32_t ly, int32_t lz)
{
    return lx * c[0] + ly * c[1] + lz * c[2] >= (int32_t)c[3] * 16384;
}

/* Secondary rays skip a sphere behind their origin along an axis
 * (sr_geom_behind_sphere) before its test. */
#ifndef SR_SPHERE_AXES
#define SR_SPHERE_AXES 1
#endif

/* Nearest hit over every object (secondary rays); triangles by clusters
 * when culling. */
static void nearest_all(sr_render_t *rc, const ray_t *ray, hit_t *best)
{
    const sr_scene_t *s = rc->scene;
    uint16_t i, c;
#define SR_X_ALL(NAME, name, plural, ...)                                        \
    if (KIND_STOP(NAME)) {                                                       \
        return;                                                                  \
    }                                                                            \
    if (SR_KIND_##NAME == SR_KIND_TRIANGLE && CLUSTERED(s)) {                    \
        for (c = 0; c < s->n_clusters; c++) {                                    \
            const sr_cluster_t *cl = &s->clusters[c];                            \
            if (rc->culling && cluster_misses(cl, ray, best->t)) {               \
                continue;                                                        \
            }                                                                    \
            for (i = cl->first; i < cl->end; i++) {                              \
                CONSIDER(TRIANGLE, triangle, &s->triangles[i], i);               \
            }                                                                    \
        }                                                                        \
    } else {                                                                     \
        for (i = 0; i < s->n_##plural##_drawn; i++) {                            \
            if (SR_SPHERE_AXES && SR_KIND_##NAME == SR_KIND_SPHERE &&               \
                sr_geom_behind_sphere((const sr_sphere_t *)(const void *)&s->plural[i], ray)) { \
                continue;                                                        \
            }                                                                    \
            CONSIDER(NAME, name, &s->plural[i], i);                              \
        }                                                                        \
    }                                                                            \
    rc->tests += s->n_##plural##_drawn;
    SR_OBJECT_KINDS(SR_X_ALL)
#undef SR_X_ALL
}

/* Camera cones. A primary ray starts at the camera, so the shadow cones'
 * argument (at cone_entry below) holds for it with the camera in the
 * light's place and the ray's direction reversed: an object's hit test
 * reports a hit at t > 0 only where the ray comes within SR_CULL_MARGIN of
 * its bound ball (c, rho), and a ray from the camera at distance D > R =
 * rho + 4 bias + SR_CULL_MARGIN (the light's R; the camera needs less)
 * that passes within R of c has d.(c - camera)/D >= sqrt(1 - R^2/D^2).
 * So a ray whose Q2.14 direction fails the entry's test cannot meet the
 * object, and its hit test is skipped. When the cone table has a row to
 * spare after the lights' (setup_cones), it holds the camera's, with u =
 * (camera - c)/D negated. Only where products are formed in software
 * (SR_MUL_SPLIT): on Cortex-M0 it measured 44-546 instructions a pixel
 * fewer (most where boxes and cylinders are), on Cortex-M3, whose sphere
 * and bound tests take a few long multiplies, 9-50 more (the loop's
 * registers). tests/test_split_products.py compares the two builds. */
#define CAMERA_CONES SR_MUL_SPLIT

/* Nearest hit over the objects the current line's cull list keeps: the
 * list holds each kind's indices in a run of its own, kinds in table order;
 * in the triangles' run, SR_CLUSTER_CODE + j and a count k stand before k
 * triangles of cluster j, skipped when the ray misses its ball. */
static void nearest_active(sr_render_t *rc, const ray_t *ray, hit_t *best)
{
    const sr_scene_t *s = rc->scene;
    uint16_t a = 0, end;
    /* the camera's cone row (see setup_cones), stepped kind by kind */
    const int16_t *cam = CAMERA_CONES && rc->culling && rc->cone_camera
                             ? rc->cone[(uint32_t)rc->cone_lights * rc->cone_stride] : NULL;
    /* (the direction's words are read at each test: nothing more is live
     * across the loops when the row is absent) */
#define CAM_MISS(j) (cam != NULL && !cone_crossed(cam + 4 * (uint32_t)(j), ray->d.x >> 16, \
                                                   ray->d.y >> 16, ray->d.z >> 16))
#define SR_X_ACTIVE(NAME, name, plural, ...)                     \
    if (KIND_STOP(NAME)) {                                       \
        goto done;                                               \
    }                                                            \
    for (end = (uint16_t)(a + rc->n_active[SR_KIND_##NAME - 1]); a < end; a++) { \
        uint16_t i = rc->active[a];                              \
        if (SR_KIND_##NAME == SR_KIND_TRIANGLE && i >= SR_CLUSTER_CODE) { \
            a++;                                                 \
            if (CAM_MISS(i - SR_CLUSTER_CODE) ||                 \
                cluster_misses(&s->clusters[i - SR_CLUSTER_CODE], ray, best->t)) { \
                a = (uint16_t)(a + rc->active[a]);               \
            }                                                    \
            continue;                                            \
        }                                                        \
        if (SR_KIND_##NAME == SR_KIND_PLANE && i < 4) {          \
            /* a primary ray starts at the camera: k - o.n is known */ \
            const sr_plane_t *p_ = (const sr_plane_t *)(const void *)&s->plural[i]; \
            sr_fx_t t_ = sr_geom_plane_t(rc->cam_num[i], sr_geom_plane_dot(p_, &ray->d), best->t); \
            if (t_ >= 0) {                                       \
                best->t = t_;                                    \
                best->kind = SR_KIND_PLANE;                      \
                best->sf.part = 0;                               \
                best->index = i;                                 \
            }                                                    \
            continue;                                            \
        }                                                        \
        /* (a clustered triangle's entry is its cluster's) */    \
        if (CONE_KIND(NAME) && (SR_KIND_##NAME != SR_KIND_TRIANGLE || !CLUSTERED(s)) && \
            CAM_MISS(i)) {                                       \
            continue;                                            \
        }                                                        \
        CONSIDER(NAME, name, &s->plural[i], i);                  \
    }                                                            \
    if (cam != NULL && CONE_KIND(NAME)) {                        \
        cam += 4 * (SR_KIND_##NAME == SR_KIND_TRIANGLE ? s->n_clusters : s->n_##plural##_drawn); \
    }
    SR_OBJECT_KINDS(SR_X_ACTIVE)
#undef SR_X_ACTIVE
#undef CAM_MISS
done:
    rc->tests += a;
}

/* Shadow cones. A shadow ray from hit point p towards light L starts at
 * p' = p + bias n (n a facing normal: each component of a Q2.30 vector is
 * below 2, so |n| < 4) and runs along l ~ (L - p)/|L - p| for |L - p|:
 * it is the segment p..L moved by less than 4 bias. The occlusion tests of
 * an object whose bound is the ball (c, rho) report a hit only for a ray
 * that comes within SR_CULL_MARGIN of that ball (the margin's argument
 * above holds for any ray of the scene's range, and covers the few LSB by
 * which the fixed-point ray leaves the exact segment), so only when the
 * segment p..L meets the ball (c, R), R = rho + 4 bias + SR_CULL_MARGIN.
 * With D = |L - c| > R and u = (L - c)/D, a point of p..L within R of c
 * means the ray from L towards p passes within R of c on its forward side,
 * so the angle between l and u has cosine l.u >= cos theta = sqrt(1 -
 * R^2/D^2). Contrapositive: l.u < cos theta proves that the object cannot
 * shadow p, for any p, and its tests are skipped.
 * In Q2.14: u is the Q2.30 unit vector (within 3 LSB of exact) rounded
 * (1/2 LSB); l is the ray's Q2.30 direction >> 16 (floor: within 1 LSB,
 * and within 3 2^-30 of exact); their dot g (Q4.28, |g| < 2^29 by
 * Cauchy-Schwarz, as |l|, |u| < 1 + 2^-12) is then within 2.6 x 2^-14 of
 * l.u. cos theta = floor(sqrt(D^2 - R^2)) / D, with D > R >= 1/4 and the
 * length D within 1 LSB + 2^-28 relative, is within 3 x 2^-14 of exact.
 * The table keeps cos - 8 LSB, so g < cos 2^14 implies l.u < cos theta.
 * Planes have no entry (unbounded); an unbounded csg root has INT16_MIN
 * (always tested: g > -2^29), a csg operand INT16_MAX (never: g < 2^29).
 * tests/test_shadow_cones.py renders 670 random scenes (and 48 with
 * lights at bounds and planes) with culling on and off and compares every
 * pixel. */
#define CONE_ALWAYS INT16_MIN
/* A csg node that is not a root (bound -1) is no object of its own: its
 * hit test returns -1 and it transmits 1, so its entry is never passed. */
#define CONE_NEVER INT16_MAX

/* The cone entry of an object with bound (c, rho) for light position lp. */
SR_COLD static void cone_entry(const sr_scene_t *s, const sr_vec3_t *lp, const sr_vec3_t *c,
                               sr_fx_t rho, int16_t *e)
{
    sr_vec3_t v, u;
    sr_fx_t big = rho + 4 * s->bias + SR_CULL_MARGIN, d, cs;
    int64_t d2, r2;
    e[0] = e[1] = e[2] = 0;
    e[3] = CONE_ALWAYS;
    v.x = lp->x - c->x; /* scene coordinates within +-64: no overflow */
    v.y = lp->y - c->y;
    v.z = lp->z - c->z;
    d2 = sr_dot_fx64(&v, &v);
    r2 = sr_mul64(big, big);
    if (d2 <= r2) {
        return; /* the light is inside the ball */
    }
    d = sr_unit_normalize(&u, &v);
    cs = sr_div_q((int32_t)sr_sqrt_u64((uint64_t)(d2 - r2)), d, 14) - 8;
    e[0] = (int16_t)((u.x + (1 << 15)) >> 16);
    e[1] = (int16_t)((u.y + (1 << 15)) >> 16);
    e[2] = (int16_t)((u.z + (1 << 15)) >> 16);
    e[3] = (int16_t)cs; /* (-8, 2^14] */
}

/* One row of the cone table, for a light (or the camera) at lp: an entry
 * per bounded object, for triangles per cluster (a cone miss skips the
 * cluster). */
SR_COLD static void cone_row(const sr_scene_t *s, const sr_vec3_t *lp, int16_t (*e)[4])
{
    uint16_t i;
    sr_vec3_t c;
    sr_fx_t r;
#define SR_X_CONE(NAME, name, plural, ...)                                                \
    if (SR_KIND_##NAME == SR_KIND_TRIANGLE) {                                             \
        for (i = 0; i < s->n_clusters; i++, e++) {                                        \
            cone_entry(s, lp, &s->clusters[i].center, s->clusters[i].radius, *e);         \
        }                                                                                 \
    } else {                                                                              \
        for (i = 0; CONE_KIND(NAME) && i < s->n_##plural##_drawn; i++, e++) {             \
            int b_ = sr_geom_bound_##name(&s->plural[i], &c, &r);                         \
            if (b_ > 0) {                                                                 \
                cone_entry(s, lp, &c, r, *e);                                             \
            } else {                                                                      \
                (*e)[0] = (*e)[1] = (*e)[2] = 0;                                          \
                (*e)[3] = b_ < 0 ? CONE_NEVER : CONE_ALWAYS;                              \
            }                                                                             \
        }                                                                                 \
    }
    SR_OBJECT_KINDS(SR_X_CONE)
#undef SR_X_CONE
}

/* The cone table: a row for each light while rows fit (with shadows on),
 * then one for the camera if it fits too (primary rays, nearest_active). */
SR_COLD static void setup_cones(sr_render_t *rc)
{
    const sr_scene_t *s = rc->scene;
    uint16_t l, n = 0;
    rc->cone_lights = 0;
    rc->cone_camera = 0;
#define SR_X_COUNT(NAME, name, plural, ...)                                               \
    if (CONE_KIND(NAME)) {                                                                \
        n = (uint16_t)(n + (SR_KIND_##NAME == SR_KIND_TRIANGLE ? s->n_clusters            \
                                                               : s->n_##plural##_drawn)); \
    }
    SR_OBJECT_KINDS(SR_X_COUNT)
#undef SR_X_COUNT
    rc->cone_stride = n;
    if (n == 0) {
        return;
    }
    for (l = 0; (s->flags & SR_SCENE_SHADOWS) && l < s->n_lights &&
                (uint32_t)(l + 1) * n <= SR_SHADOW_PAIRS;
         l++) {
        cone_row(s, &s->lights[l].position, &rc->cone[(uint32_t)l * n]);
        rc->cone_lights = (uint8_t)(l + 1);
    }
    if (CAMERA_CONES && (uint32_t)(l + 1) * n <= SR_SHADOW_PAIRS) {
        /* A primary ray runs from the camera towards the object: its cone
         * axis is -u (rounded u negated: still within 1/2 LSB). */
        int16_t(*e)[4] = &rc->cone[(uint32_t)l * n];
        cone_row(s, &s->camera.position, e);
        for (l = 0; l < n; l++) {
            e[l][0] = (int16_t)-e[l][0];
            e[l][1] = (int16_t)-e[l][1];
            e[l][2] = (int16_t)-e[l][2];
        }
        rc->cone_camera = 1;
    }
}

/* Plane sides. The occlusion test of a plane (sr_geom_occludes_plane)
 * reports a hit exactly when num = k - o.n (o the shadow ray's origin) is
 * not 0 and F = num 2^30 - dist dn (dn = d.n; Q18.46, exact integers) has
 * the other sign: F < 0 < num means dist dn > num 2^30 > 0, i.e. dn has
 * num's sign and t = num/dn < dist; num < 0 < F likewise; num and F of one
 * sign mean dn has the other sign or t >= dist. F does not depend on the
 * point much: F/2^46 = k - L.n - (o - p).n + err, where L is the light, p
 * the shaded point, |o - p| < 4 bias + 2^-15 (see the cones above), and
 * err gathers num's floor (< 2^-16), dn's floor and d's 3 LSB per
 * component over |L - p| < 2^14 (shadows start only at near points,
 * within +-8192: < 2^-13), and dist's 1 LSB + 2^-28 relative (< 2^-13.5):
 * |err| < 2^-11.5. So when s = k - L.n (floor, < 2^-16 off) exceeds 4 bias
 * + 2^-8 in size, F has the sign of s for every shaded point, and the
 * test is: num < 0 when s > 0, num > 0 when s < 0 - one dot product. */
SR_COLD static void setup_sides(sr_render_t *rc)
{
    const sr_scene_t *s = rc->scene;
    uint16_t l, i;
    sr_fx_t margin = SR_SIDE_MARGIN(s->bias);
    for (l = 0; l < 8; l++) {
        rc->plane_known[l] = rc->plane_below[l] = 0;
        if (l >= s->n_lights) {
            continue;
        }
        for (i = 0; i < 16 && i < s->n_planes_drawn; i++) {
            const sr_plane_t *pl = &s->planes[i];
            sr_fx_t side = pl->k - sr_dot_unit(&s->lights[l].position, &pl->n);
            if (side > margin || side < -margin) {
                rc->plane_known[l] = (uint16_t)(rc->plane_known[l] | (1u << i));
            }
            if (side > margin) {
                rc->plane_below[l] = (uint16_t)(rc->plane_below[l] | (1u << i));
            }
        }
    }
}

/* 1 when the cone entry at *e proves the ray misses; *e moves on to the
 * next entry. */
static inline int cone_next_miss(const int16_t **e, int32_t lx, int32_t ly, int32_t lz)
{
    const int16_t *c = *e;
    *e = c + 4;
    return !cone_crossed(c, lx, ly, lz);
}

/* The first entry from e on (before end) whose cone the ray (direction
 * l >> 16) may cross, or end: occluded() scans a light's whole row in this
 * tight loop, which keeps l in registers (tested object by object inside
 * the kinds' loops, an entry cost 20 instructions on Cortex-M3; here 11). */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static const int16_t *cone_find(const int16_t *e, const int16_t *end, int32_t lx, int32_t ly,
                                int32_t lz)
{
    while (e != end && !cone_crossed(e, lx, ly, lz)) {
        e += 4;
    }
    return e;
}

/* Cone test in visibility() and triangles_block(): one entry per object
 * (for triangles, per cluster). */
#define CONE_SKIP(NAME) (CONE_KIND(NAME) && cone != NULL && cone_next_miss(&cone, lx, ly, lz))

/* Where products are formed in software (Cortex-M0), side_skip takes the
 * sign of num = k - o.n from 16-bit halves when it is clear: with a_i =
 * o_i >> 8 for |o_i| <= 2^23 (o_i = a_i 2^8 + r_i, 0 <= r_i < 2^8) and
 * n_i = b_i 2^15 + q_i (0 <= q_i < 2^15), o_i n_i - a_i b_i 2^23 = a_i
 * 2^8 q_i + r_i n_i, whose sum is below 2^15 (3 2^23 + 3 2^8) + 2^8 sqrt
 * 3 (1 + 2^-20) 2^30 < 2^40.3 (Q18.46): so g = sum a_i b_i
 * (sr_dot_halves; within int32, as |o.n| < 2^23.8 2^30) gives g >> 7
 * within 2^10.3 + 1 of o.n's floor in Q16.16, and k - (g >> 7) beyond
 * +-2^11 has num's sign. Otherwise (and for an origin beyond +-128) the
 * exact dot product decides: the same answer either way (tests/c/test_fx.c
 * checks the bound and the sign near the edge; tests/test_split_products.py
 * compares the builds). a: the origin's a_i for the ray (side_halves), or
 * NULL. */
#define SIDE_NEAR ((sr_fx_t)1 << 11)
static inline const int32_t *side_halves(const ray_t *ray, int32_t *a)
{
    const uint32_t lim = (uint32_t)1 << 23; /* -2^23 <= o_i < 2^23 */
    if (!SR_MUL_SPLIT || (uint32_t)ray->o.x + lim >= 2u * lim ||
        (uint32_t)ray->o.y + lim >= 2u * lim || (uint32_t)ray->o.z + lim >= 2u * lim) {
        return NULL;
    }
    a[0] = ray->o.x >> 8;
    a[1] = ray->o.y >> 8;
    a[2] = ray->o.z >> 8;
    return a;
}

/* Triangle sides. The loader marks, for each of the first 8 lights, the
 * triangles whose plane the light lies clearly off (by more than
 * SR_SIDE_MARGIN, the margin of the plane sides below) and on which side. The plane
 * part of a triangle's hit test (sr_geom_hit_triangle: num = k - o.n and
 * dn = d.n nonzero, of one sign, and t < dist by the same multiply-compare
 * as a plane's occlusion test) passes exactly when the plane sides' F has
 * the other sign from num, and F has the sign of s = k - L.n (the argument
 * at setup_sides); so a shadow ray towards such a light can meet the
 * triangle only when num < 0 for s > 0, num > 0 for s < 0. A one-sided
 * triangle is met only with dn < 0, so with num < 0: never when the light
 * is on its front (s < 0). 1 when the ray cannot meet t; sh: 2 l for
 * light l < 8 with culling on, else 16 (no bits). The clustered
 * triangles' loop (triangles_block) and visibility() use it; occluded()
 * does not for unclustered triangles (a scene of a few): there it
 * measured 10-170 instructions a pixel slower on M3 in scenes without
 * triangles. */
static inline int side_skip(const sr_triangle_t *t, const ray_t *ray, uint32_t sh,
                            const int32_t *a)
{
    uint32_t b = (uint32_t)t->sides >> sh;
    sr_fx_t num;
    if (!(b & 1u)) {
        return 0;
    }
    if ((b & 2u) && !(t->flags & SR_TRI_DOUBLE_SIDED)) {
        return 1;
    }
    if (SR_MUL_SPLIT && a != NULL) {
        /* num's sign from 16-bit halves (side_halves) where it is clear */
        num = t->k - ((int32_t)sr_dot_halves(a[0], a[1], a[2], &t->n) >> 7);
        if (num > SIDE_NEAR || num < -SIDE_NEAR) {
            return (b & 2u) ? num < 0 : num > 0;
        }
    }
    num = t->k - sr_dot_unit(&ray->o, &t->n);
    return (b & 2u) ? num <= 0 : num >= 0;
}

/* side_skip() in the loops generated for every kind, with its sh for
 * light l: only the triangles' loop calls it (the cast is never evaluated
 * for another kind). */
#define SIDE_SHIFT (rc->culling && l < 8 ? 2u * l : 16u)
#define SIDE_SKIP(NAME, obj)                                                                  \
    (SR_KIND_##NAME == SR_KIND_TRIANGLE &&                                                    \
     side_skip((const sr_triangle_t *)(const void *)(obj), ray, SIDE_SHIFT, NULL))

/* The triangles' part of occluded() (vis NULL: 1 when one lies along ray
 * at 0 < t < dist) and of visibility() (*vis times the kt of each crossed,
 * 1 once *vis is 0), cluster by cluster: a cone miss (cone: the light's
 * entries for the clusters, or NULL) or a ball miss skips a cluster.
 * Out of line (and cone passed by value), so that the common loops keep
 * their registers (inlined, a triangle loop measured 40-190 instructions a
 * pixel more on Cortex-M3 in scenes without triangles). */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static int triangles_block(const sr_render_t *rc, const ray_t *ray, sr_fx_t dist,
                           const int16_t *cone, int32_t lx, int32_t ly, int32_t lz, uint32_t sh,
                           sr_fx_t *vis)
{
    const sr_scene_t *s = rc->scene;
    uint16_t c, i;
    int32_t a_[3];
    const int32_t *a = side_halves(ray, a_);
    for (c = 0; c < s->n_clusters; c++) {
        const sr_cluster_t *cl = &s->clusters[c];
        if ((cone != NULL && cone_next_miss(&cone, lx, ly, lz)) ||
            (rc->culling && cluster_misses(cl, ray, dist))) {
            continue;
        }
        for (i = cl->first; i < cl->end; i++) {
            if (side_skip(&s->triangles[i], ray, sh, a)) {
                continue;
            }
            if (vis == NULL) {
                if (sr_geom_occludes_triangle(s, &s->triangles[i], ray, dist)) {
                    return 1;
                }
            } else {
                sr_fx_t v = sr_geom_transmit_triangle(s, &s->triangles[i], ray, dist);
                if (v != SR_FX_ONE) {
                    *vis = mul_frac(*vis, v);
                    if (*vis == 0) {
                        return 1;
                    }
                }
            }
        }
    }
    return 0;
}

/* 1 when anything lies along ray at 0 < t < dist; cone: the light's row of
 * the cone table, or NULL; l: the light (its plane sides when culling). */
static int occluded(sr_render_t *rc, const ray_t *ray, sr_fx_t dist, const int16_t *cone,
                    uint16_t l)
{
    const sr_scene_t *s = rc->scene;
    int32_t lx = ray->d.x >> 16, ly = ray->d.y >> 16, lz = ray->d.z >> 16;
    uint16_t i, n_side = 0;
    uint32_t before = 0; /* cone entries before the triangles' */
    if (rc->culling && l < 8) {
        /* the first 16 planes here, by their sides where known */
        uint32_t known = rc->plane_known[l], below = rc->plane_below[l];
        n_side = s->n_planes_drawn < 16 ? s->n_planes_drawn : 16;
        for (i = 0; i < n_side; i++) {
            const sr_plane_t *pl = &s->planes[i];
            if ((known >> i) & 1u) {
                sr_fx_t num = sr_geom_plane_num(pl, ray);
                if (((below >> i) & 1u) ? num < 0 : num > 0) {
                    return 1;
                }
            } else if (sr_geom_occludes_plane(s, pl, ray, dist)) {
                return 1;
            }
        }
    }
    /* The triangles first (which object blocks does not matter here), so
     * that l is not live across the other loops (measured: 10-170
     * instructions a pixel on Cortex-M3 in scenes without triangles). */
    if (CLUSTERED(s)) {
#define SR_X_BEFORE(NAME, name, plural, ...)                                   \
        if (CONE_KIND(NAME) && SR_KIND_##NAME < SR_KIND_TRIANGLE) {            \
            before += s->n_##plural##_drawn;                                   \
        }
        SR_OBJECT_KINDS(SR_X_BEFORE)
#undef SR_X_BEFORE
        if (triangles_block(rc, ray, dist, cone != NULL ? cone + 4 * before : NULL, lx, ly, lz,
                            SIDE_SHIFT, NULL)) {
            return 1;
        }
    }
    /* The planes past the sides' 16, then every bounded object by its cone
     * entry j (the row's order: each kind's run, for clustered triangles a
     * run of clusters, which is stepped over: triangles_block tested them
     * above): object j - base of the kind whose run holds j. With the
     * light's cone row, the entries whose cone the ray cannot cross are
     * skipped in one tight scan (cone_find). */
    for (i = n_side; i < s->n_planes_drawn; i++) {
        if (sr_geom_occludes_plane(s, &s->planes[i], ray, dist)) {
            return 1;
        }
    }
    {
        uint32_t j = 0, end = rc->cone_stride, stop = CLUSTERED(s) ? before : end;
        for (;;) {
            uint32_t base = 0;
            if (cone != NULL && j != stop) {
                j = (uint32_t)(cone_find(cone + 4 * j, cone + 4 * stop, lx, ly, lz) - cone) >> 2;
            }
            if (j == stop) {
                if (stop == end) {
                    return 0;
                }
                j = stop + s->n_clusters;
                stop = end;
                continue;
            }
#define SR_X_HIT(NAME, name, plural, ...)                                            \
            if (CONE_KIND(NAME)) {                                                   \
                uint32_t n_ = SR_KIND_##NAME == SR_KIND_TRIANGLE && CLUSTERED(s)     \
                                  ? s->n_clusters : s->n_##plural##_drawn;           \
                if (j < base + n_) {                                                 \
                    if (sr_geom_occludes_##name(s, &s->plural[j - base], ray, dist)) { \
                        return 1;                                                    \
                    }                                                                \
                    j++;                                                             \
                    continue;                                                        \
                }                                                                    \
                base += n_;                                                          \
            }
            SR_OBJECT_KINDS(SR_X_HIT)
#undef SR_X_HIT
            return 0; /* (not reached: the runs cover the row) */
        }
    }
}


/* The shadow ray's visibility in a scene with glass: the product of kt
 * over every surface crossed at 0 < t < dist, Q16.16 (0: blocked); cone
 * as for occluded(). */
static sr_fx_t visibility(sr_render_t *rc, const ray_t *ray, sr_fx_t dist, const int16_t *cone,
                          uint16_t l)
{
    const sr_scene_t *s = rc->scene;
    sr_fx_t vis = SR_FX_ONE;
    int32_t lx = ray->d.x >> 16, ly = ray->d.y >> 16, lz = ray->d.z >> 16;
    uint16_t i;
#define SR_X_VIS(NAME, name, plural, ...)                                        \
    if (SR_KIND_##NAME == SR_KIND_TRIANGLE && CLUSTERED(s)) {                    \
        if (triangles_block(rc, ray, dist, cone, lx, ly, lz, SIDE_SHIFT, &vis)) { \
            return 0;                                                            \
        }                                                                        \
        cone = cone != NULL ? cone + 4 * (uint32_t)s->n_clusters : NULL;         \
    } else                                                                       \
    for (i = 0; i < s->n_##plural##_drawn; i++) {                                \
        sr_fx_t v_;                                                              \
        if (CONE_SKIP(NAME) || SIDE_SKIP(NAME, &s->plural[i])) {                 \
            continue;                                                            \
        }                                                                        \
        v_ = sr_geom_transmit_##name(s, &s->plural[i], ray, dist);               \
        if (v_ != SR_FX_ONE) {                                                   \
            vis = mul_frac(vis, v_);                                             \
            if (vis == 0) {                                                      \
                return 0;                                                        \
            }                                                                    \
        }                                                                        \
    }
    SR_OBJECT_KINDS(SR_X_VIS)
#undef SR_X_VIS
    return vis;
}

/* Geometric normal and material of hit h at p. */
static const sr_material_t *surface(const sr_scene_t *s, const hit_t *h, const sr_vec3_t *p,
                                    sr_vec3_t *gn)
{
    switch (h->kind) {
#define SR_X_SURF(NAME, name, plural, ...)                                             \
    case SR_KIND_##NAME:                                                               \
        return &s->materials[sr_geom_surface_##name(s, &s->plural[h->index], p, &h->sf, gn)];
    SR_OBJECT_KINDS(SR_X_SURF)
#undef SR_X_SURF
    default:
        break;
    }
    SR_ASSERT(0);
    gn->x = gn->y = 0;
    gn->z = SR_UNIT_ONE;
    return &s->materials[0];
}

/* ---- shading ---------------------------------------------------------- */

static int64_t floor_scaled(sr_fx_t p, sr_fx_t inv)
{
#if SR_MUL_SPLIT
    /* a checker of size 1 or more: inv has 16 bits, p inv = hi 2^16 + lo
     * (hi = (p >> 16) inv, lo = (p & 0xFFFF) inv >= 0), and the floors
     * nest; both fit 32 bits */
    if ((uint32_t)inv <= 65536u) {
        int32_t hi = (p >> 16) * inv;
        uint32_t lo = ((uint32_t)p & 0xFFFFu) * (uint32_t)inv;
        return (int64_t)((hi + (int32_t)(lo >> 16)) >> 16);
    }
#endif
    return sr_mul64(p, inv) >> 32;
}

/* Base colour of material m at p whose geometric normal is gn. */
static const sr_vec3_t *base_color(const sr_material_t *m, const sr_vec3_t *p, const sr_vec3_t *gn)
{
    int32_t ax = gn->x < 0 ? -gn->x : gn->x;
    int32_t ay = gn->y < 0 ? -gn->y : gn->y;
    int32_t az = gn->z < 0 ? -gn->z : gn->z;
    sr_fx_t pi, pj;
    if (!(m->flags & SR_MAT_CHECKER)) {
        return &m->color[0];
    }
    /* k = axis of the largest |n_k|, lowest on a tie; i < j the others */
    if (ax >= ay && ax >= az) {
        pi = p->y;
        pj = p->z;
    } else if (ay >= az) {
        pi = p->x;
        pj = p->z;
    } else {
        pi = p->x;
        pj = p->y;
    }
    return ((floor_scaled(pi, m->checker_inv) + floor_scaled(pj, m->checker_inv)) & 1) ? &m->color[1]
                                                                                      : &m->color[0];
}

static void background(const sr_scene_t *s, const sr_vec3_t *d, sr_vec3_t *out)
{
    sr_unit_t dy = d->y > 0 ? d->y : 0;
    out->x = s->horizon.x + mul_diff(s->zenith.x - s->horizon.x, dy);
    out->y = s->horizon.y + mul_diff(s->zenith.y - s->horizon.y, dy);
    out->z = s->horizon.z + mul_diff(s->zenith.z - s->horizon.z, dy);
}

/* Shading sums. A light's term is at most 64 (colour x intensity) x (16
 * kd + 16 ks) = 2^11 and ambient x colour at most 16, so with up to 15
 * lights L < 16 + 15 x 2^11 < 2^15 fits Q16.16, and a pixel's colour (the
 * ray tree's weights, each rounded down, sum to at most 1) stays below L's
 * bound. With more lights (the simulator takes 32) the sum saturates and L
 * is capped at SR_L_MAX = 2^14, which differs from the exact colour only
 * where L's weight is below 2^-14. */
#define SR_SHADE_SATURATE (SR_MAX_LIGHTS > 15)
#if SR_SHADE_SATURATE
static sr_fx_t add_sat(sr_fx_t a, sr_fx_t b)
{
    return a > INT32_MAX - b ? INT32_MAX : a + b;
}
#define SHADE_ADD(a, b) ((a) = add_sat((a), (b)))
#else
#define SHADE_ADD(a, b) ((a) += (b))
#endif

/* A light clearly behind the surface. The light's term needs ndl =
 * floor(n.l 2^30) > 0 (Q2.30; n.l the exact sum of the products), l the
 * normalised lv = L - p, each component within 3 LSB of lv/|lv|, so n.l
 * = n.lv/|lv| + e with |e| <= 3 (|n_x| + |n_y| + |n_z|) 2^-30 < 18 2^-30
 * (components of n below 2). |lv| < 2^16 (shaded points lie within
 * +-32768, lights within +-64), so n.lv < -18 2^-14 makes n.l < 0 and ndl
 * <= -1: the light is skipped before its normalisation. n.lv in Q18.46
 * (|n_i lv_i| < 2^61, the sum of three within int64): below -2^37 =
 * -32 2^-14 is enough. Where a product is one instruction: measured on
 * Cortex-M3 at 120x120, -14 to -44 instructions a pixel in the scenes with
 * two or more lights (demo, glass, lights, mirrors, raycast), +1 to +11 in
 * some with one; on Cortex-M0 the three products cost more than the
 * normalisations they save (+35 to +300). */
#define BEHIND (-((int64_t)1 << 37))

/* The diffuse cosine from 16-bit halves (sr_dot_halves): g = sum a_i b_i
 * with a_i = n_i >> 15, b_i = l_i >> 15 is n.l in Q2.30 but for E = sum
 * (a_i 2^15 q_i + r_i l_i) 2^-30 (n_i = a_i 2^15 + r_i, l_i = b_i 2^15 +
 * q_i, 0 <= r_i, q_i < 2^15), |E| < 2^-15 (|n_x| + |n_y| + |n_z| + |l_x| +
 * |l_y| + |l_z| + 3 2^-15) < 2^-15 (2 sqrt 3 + sqrt 3 + 2^-13) < 2^(17.4
 * - 30) for |n| < 2 (which ndl's Q2.30 needs anyway) and |l| <= 1 +
 * 2^-20: g is within 2^17.4 LSB of n.l 2^30. So g > 2^18 makes n.l > 0
 * (ndl >= 1) and g < -2^18 makes n.l < 0 (ndl <= -1), and then g is the
 * cosine, within 2^-12.6 of the exact dot product's (accuracy at 240x240
 * against the double reference: lights 67.56 -> 67.32 dB, no other scene
 * more than 0.07 dB lower). In between the exact ndl decides and is the
 * cosine, so a light's on/off (the spec's n.l > 0) is always the exact
 * dot product's, and BEHIND above (n.l 2^30 <= -18, so g < 2^18) skips
 * only lights this skips too. g is within int32 (|n.l| < 2). Where
 * products are formed in software (Cortex-M0) this is three multiplies
 * for three 64-bit products: at 120x120, -27 to -376 instructions a pixel
 * there (lights -231, mirrors -376), +11 to +72 on Cortex-M3 (the shifts
 * and the range test, a few instructions a light). a: n's a_i, formed by
 * the caller once a hit where that is cheaper (Cortex-M0; on Cortex-M3
 * they are shifts at the use: formed once a hit they cost 16 bytes of
 * stack beyond the 2 KiB budget).
 * tests/c/test_fx.c checks the bound. */
#define NDL_NEAR ((int32_t)1 << 18)
static inline sr_unit_t ndl_of(const int32_t *a, const sr_vec3_t *n, const sr_vec3_t *l)
{
#if SR_MUL_SPLIT
    uint32_t g = sr_dot_halves(a[0], a[1], a[2], l);
#else
    uint32_t g = sr_dot_halves(n->x >> 15, n->y >> 15, n->z >> 15, l);
    (void)a;
#endif
    if ((int32_t)g > NDL_NEAR || (int32_t)g < -NDL_NEAR) {
        return (int32_t)g;
    }
    return sr_dot_unit(n, l);
}

/* Local shading L at p with facing normal n, base colour c, mirror m. */
static void shade(sr_render_t *rc, const sr_material_t *mat, const sr_vec3_t *c,
                  const sr_vec3_t *p, const sr_vec3_t *n, const sr_vec3_t *m, int far, sr_vec3_t *L)
{
    const sr_scene_t *s = rc->scene;
    ray_t sh;
    uint16_t i;
    int shadows = (s->flags & SR_SCENE_SHADOWS) && !far;
    int32_t a[3]; /* n >> 15, for ndl_of */
#if SR_MUL_SPLIT
    a[0] = n->x >> 15;
    a[1] = n->y >> 15;
    a[2] = n->z >> 15;
#endif
    L->x = mul_frac(s->ambient, c->x);
    L->y = mul_frac(s->ambient, c->y);
    L->z = mul_frac(s->ambient, c->z);
    if (shadows) {
        sh.o.x = p->x + mul_small(s->bias, n->x);
        sh.o.y = p->y + mul_small(s->bias, n->y);
        sh.o.z = p->z + mul_small(s->bias, n->z);
    }
    for (i = 0; i < s->n_lights; i++) {
        const sr_light_t *lt = &s->lights[i];
        sr_vec3_t lv, term;
        sr_fx_t dist, diff, spec, vis = SR_FX_ONE;
        sr_unit_t ndl, mdl;
        lv.x = lt->position.x - p->x;
        lv.y = lt->position.y - p->y;
        lv.z = lt->position.z - p->z;
        if (!SR_MUL_SPLIT && sr_dot_fx64(n, &lv) < BEHIND) {
            continue; /* ndl <= 0 below, without the normalisation */
        }
        dist = sr_unit_normalize(&sh.d, &lv);
        ndl = ndl_of(a, n, &sh.d);
        if (ndl <= 0) {
            continue;
        }
        if (shadows) {
            const int16_t *cone =
                rc->culling && i < rc->cone_lights ? rc->cone[(uint32_t)i * rc->cone_stride] : NULL;
            rc->rays++;
            if (s->flags & SR_SCENE_GLASS) {
                vis = visibility(rc, &sh, dist, cone, i);
                if (vis == 0) {
                    continue;
                }
            } else if (occluded(rc, &sh, dist, cone, i)) {
                continue;
            }
        }
        diff = mul_small(mat->kd, ndl);
        spec = 0;
        if (mat->ks != 0) {
            mdl = sr_dot_unit(m, &sh.d);
            /* m.l <= 1 exactly; in fixed point a normal of a tiny sphere
             * far away can be a few % long, and (m.l)^shininess of a value
             * above 1 would leave Q2.30 (found by fuzz-simcfg) */
            mdl = mdl > SR_UNIT_ONE ? SR_UNIT_ONE : mdl;
            if (mat->shininess == 0) {
                spec = mat->ks;
            } else if (mdl > 0 && (mdl >> 22) >= mat->spec_zero) {
                /* below spec_zero 2^22 the power is 0 (sr_material_t) */
                spec = mul_small(mat->ks, sr_pow_unit(mdl, mat->shininess));
            }
        }
        term.x = mul_light(mul_frac(diff, c->x) + spec, lt->color.x);
        term.y = mul_light(mul_frac(diff, c->y) + spec, lt->color.y);
        term.z = mul_light(mul_frac(diff, c->z) + spec, lt->color.z);
        if (vis != SR_FX_ONE) {
            term.x = mul_frac(term.x, vis);
            term.y = mul_frac(term.y, vis);
            term.z = mul_frac(term.z, vis);
        }
        SHADE_ADD(L->x, term.x);
        SHADE_ADD(L->y, term.y);
        SHADE_ADD(L->z, term.z);
    }
#if SR_SHADE_SATURATE
    L->x = L->x > SR_L_MAX ? SR_L_MAX : L->x;
    L->y = L->y > SR_L_MAX ? SR_L_MAX : L->y;
    L->z = L->z > SR_L_MAX ? SR_L_MAX : L->z;
#endif
}

/* colour += w bg(d) */
static void add_background(const sr_scene_t *s, const sr_vec3_t *d, sr_fx_t w, sr_vec3_t *colour)
{
    sr_vec3_t bg;
    background(s, d, &bg);
    colour->x += mul_frac(bg.x, w);
    colour->y += mul_frac(bg.y, w);
    colour->z += mul_frac(bg.z, w);
}

/* The transmitted direction through a solid's surface (the spec's
 * Transmission): facing normal n, dn = d.n <= 0, e = eta_in/eta_out in
 * Q16.16 (1/3..3). Returns 0 on total internal reflection. With c = -dn
 * in [0, 1], k = 1 - e^2 (1 - c^2) is computed in 64 bits (e^2 <= 9), and
 * T = e d + (e c - sqrt k) n (|T| = 1 in exact arithmetic; renormalised). */
static int refract(const sr_vec3_t *d, const sr_vec3_t *n, sr_unit_t dn, sr_fx_t e, sr_vec3_t *t)
{
    /* every factor below fits 32 bits (c <= 2^30, e < 2^18, e^2 < 2^20),
     * so each product is one 32 x 32 one, not a 64 x 64 (Cortex-M0 has
     * neither; this is where the glass scene called the library's) */
    int32_t c = -dn;                                                /* Q2.30 */
    int64_t one_c2 = SR_UNIT_ONE - (sr_mul64(c, c) >> 30);         /* Q2.30, 0..1 */
    int32_t e2 = (int32_t)(sr_mul64(e, e) >> 16);                  /* Q16.16, <= 9 */
    int64_t k = SR_UNIT_ONE - (sr_mul64(e2, (int32_t)one_c2) >> 16); /* Q2.30 */
    int64_t coef;
    sr_vec3_t v;
    if (k < 0) {
        return 0;
    }
    coef = (sr_mul64(e, c) >> 16) - (int64_t)sr_sqrt_u64((uint64_t)k << 30);
    if (coef >= INT32_MIN && coef <= INT32_MAX) {
        /* (coef is below 3 in Q2.30: above 2 only for e > 2) */
        int32_t cf = (int32_t)coef;
        v.x = (int32_t)((sr_mul64(e, d->x) >> 16) + (sr_mul64(cf, n->x) >> 30));
        v.y = (int32_t)((sr_mul64(e, d->y) >> 16) + (sr_mul64(cf, n->y) >> 30));
        v.z = (int32_t)((sr_mul64(e, d->z) >> 16) + (sr_mul64(cf, n->z) >> 30));
    } else {
        v.x = (int32_t)((sr_mul64(e, d->x) >> 16) + ((coef * n->x) >> 30));
        v.y = (int32_t)((sr_mul64(e, d->y) >> 16) + ((coef * n->y) >> 30));
        v.z = (int32_t)((sr_mul64(e, d->z) >> 16) + ((coef * n->z) >> 30));
    }
    if (sr_unit_dir(t, &v) == 0) {
        return 0;
    }
    return 1;
}

/* m = d - 2 (d.n) n, in 64 bits: 2 (d.n) n alone reaches -2^31 when
 * d = -n, though m itself is a unit vector. */
static void mirror(sr_vec3_t *m, const sr_vec3_t *d, const sr_vec3_t *n, sr_unit_t dn)
{
    m->x = (int32_t)(d->x - (sr_mul64(dn, n->x) >> 29));
    m->y = (int32_t)(d->y - (sr_mul64(dn, n->y) >> 29));
    m->z = (int32_t)(d->z - (sr_mul64(dn, n->z) >> 29));
}

/* One ray of the ray tree: where it starts, its weight and depth. */
typedef struct {
    ray_t ray;
    sr_fx_t w;     /* Q16.16, (0, 1] */
    uint8_t depth; /* 0..max_bounces */
} node_t;

/* Linear colour of the primary ray along dv (any length, not 0): the
 * spec's ray tree, walked depth-first with an explicit stack. A node's
 * reflected child is walked next without a push (it would be pushed last
 * and popped first), its transmitted child is pushed; so the stack holds
 * at most one pending child per depth 1..max_bounces, and a mirror chain
 * never touches it. */
static void trace(sr_render_t *rc, const sr_vec3_t *dv, sr_vec3_t *colour)
{
    const sr_scene_t *s = rc->scene;
    node_t stack[SR_MAX_BOUNCES], node, *cur = &node;
    int sp = 0;
    node.ray.o = s->camera.position;
    node.w = SR_FX_ONE;
    node.depth = 0;
    (void)sr_unit_dir(&node.ray.d, dv);
    colour->x = colour->y = colour->z = 0;
    for (;;) {
        const ray_t *ray = &cur->ray;
        hit_t h;
        sr_vec3_t p, gn, n, m, L;
        const sr_material_t *mat;
        sr_unit_t dn;
        sr_fx_t kr, kt, wl;
        int far;
        h.t = SR_T_INF;
        h.kind = SR_KIND_NONE;
        h.sf.part = 0;
        h.index = 0;
        rc->rays++;
        if (cur->depth == 0) {
            nearest_active(rc, ray, &h);
        } else {
            nearest_all(rc, ray, &h);
        }
        if (h.kind == SR_KIND_NONE) {
            add_background(s, &ray->d, cur->w, colour);
            goto next;
        }
        sr_geom_at(&p, ray, h.t);
        far = h.t >= SR_T_NEAR || p.x > SR_FAR || p.x < -SR_FAR || p.y > SR_FAR ||
              p.y < -SR_FAR || p.z > SR_FAR || p.z < -SR_FAR;
        SR_ASSERT(!far || h.kind == SR_KIND_PLANE || h.kind == SR_KIND_CSG);
        mat = surface(s, &h, &p, &gn);
        n = gn;
        dn = sr_dot_unit(&n, &ray->d);
        if (dn > 0) {
            n.x = -n.x;
            n.y = -n.y;
            n.z = -n.z;
            dn = -dn;
        }
        kr = 0;
        kt = 0;
        if (cur->depth < s->max_bounces) {
            kr = mat->kr;
            kt = mat->kt;
        }
        /* m (for highlights and the reflected ray) only when used */
        if (mat->ks != 0 || kr > 0 || kt > 0) {
            mirror(&m, &ray->d, &n, dn);
        }
        shade(rc, mat, base_color(mat, &p, &gn), &p, &n, &m, far, &L);
        wl = mul_frac(cur->w, SR_FX_ONE - kr - kt);
        colour->x += mul_frac(L.x, wl);
        colour->y += mul_frac(L.y, wl);
        colour->z += mul_frac(L.z, wl);
        if (kt > 0) {
            node_t *c = &stack[sp];
            int go = 1;
            if (far) {
                /* no ray can start out there: take what it would see */
                add_background(s, &ray->d, mul_frac(cur->w, kt), colour);
                go = 0;
            } else if (!kind_solid[h.kind]) {
                c->ray.d = ray->d; /* no thickness: straight on */
            } else if (!refract(&ray->d, &n, dn,
                                sr_dot_unit(&ray->d, &gn) < 0 ? mat->inv_ior : mat->ior,
                                &c->ray.d)) {
                kr += kt; /* total internal reflection */
                go = 0;
            }
            if (go) {
                c->ray.o.x = p.x - mul_small(s->bias, n.x);
                c->ray.o.y = p.y - mul_small(s->bias, n.y);
                c->ray.o.z = p.z - mul_small(s->bias, n.z);
                c->w = mul_frac(cur->w, kt);
                c->depth = (uint8_t)(cur->depth + 1);
                sp++;
            }
        }
        if (kr > 0) {
            sr_fx_t w = mul_frac(cur->w, kr);
            if (far) {
                add_background(s, &m, w, colour);
                goto next;
            }
            cur->ray.o.x = p.x + mul_small(s->bias, n.x);
            cur->ray.o.y = p.y + mul_small(s->bias, n.y);
            cur->ray.o.z = p.z + mul_small(s->bias, n.z);
            cur->ray.d = m;
            cur->w = w;
            cur->depth++;
            continue;
        }
    next:
        if (sp == 0) {
            return;
        }
        *cur = stack[--sp];
    }
}

/* ---- scanlines -------------------------------------------------------- */

/* Which objects can a primary ray of row y hit? The row's rays lie in the
 * plane through the eye with normal N = H u - b t f (b = H - 2y - 1); an
 * object whose bounding sphere (c, rho) is farther than rho from it cannot
 * be hit: keep it when ((c-o).u - sigma (c-o).f)^2 <= rho'^2 (1 + sigma^2),
 * sigma = b t / H, rho' = rho + SR_CULL_MARGIN. Planes are always kept. */
static int cull_keep(const sr_render_t *rc, const sr_vec3_t *c, sr_fx_t rho, sr_fx_t sigma,
                     int64_t one_sigma2)
{
    sr_vec3_t oc;
    sr_fx_t cu, cf, e, rr;
    int64_t r2;
    oc.x = c->x - rc->scene->camera.position.x;
    oc.y = c->y - rc->scene->camera.position.y;
    oc.z = c->z - rc->scene->camera.position.z;
    cu = sr_dot_unit(&oc, &rc->scene->camera.u);
    cf = sr_dot_unit(&oc, &rc->scene->camera.f);
    e = cu - sr_fx_mul(sigma, cf);
    rr = rho + SR_CULL_MARGIN;
    r2 = ((int64_t)rr * rr >> 16) + 1; /* Q16.16, rounded up */
    return (int64_t)e * e <= r2 * one_sigma2;
}

/* sigma of ray-grid row yy (0..n H - 1), Q16.16: b t / H' (t Q4.28). */
static sr_fx_t row_sigma(const sr_render_t *rc, int32_t yy)
{
    int64_t hh = (int64_t)rc->height * rc->n;
    int64_t b = hh - 2 * (int64_t)yy - 1;
    return (sr_fx_t)((b * rc->scene->camera.tan_half_fov / hh) >> 12);
}

/* With n x n samples a pixel row's rays lie between the planes of its
 * first and last sub-row (sigma_lo >= sigma_hi). A bounding sphere that
 * meets a ray of the band is within rho of one of those planes or has its
 * centre between them (e changes sign): the distance to a wedge of planes
 * through the eye is at least the distance to its nearer face. One sub-row
 * (n = 1) is exactly the single-plane test. */
static int cull_keep_band(const sr_render_t *rc, const sr_vec3_t *c, sr_fx_t rho,
                          sr_fx_t s0, int64_t q0, sr_fx_t s1, int64_t q1)
{
    sr_vec3_t oc;
    sr_fx_t cu, cf, e0, e1;
    if (cull_keep(rc, c, rho, s0, q0) || (s1 != s0 && cull_keep(rc, c, rho, s1, q1))) {
        return 1;
    }
    if (s1 == s0) {
        return 0;
    }
    oc.x = c->x - rc->scene->camera.position.x;
    oc.y = c->y - rc->scene->camera.position.y;
    oc.z = c->z - rc->scene->camera.position.z;
    cu = sr_dot_unit(&oc, &rc->scene->camera.u);
    cf = sr_dot_unit(&oc, &rc->scene->camera.f);
    e0 = cu - sr_fx_mul(s0, cf);
    e1 = cu - sr_fx_mul(s1, cf);
    return (e0 <= 0) != (e1 <= 0);
}

/* 1 when one-sided triangle t turns its back to the camera (k - c.n >= 0
 * for the camera position c): a primary ray meets it only travelling
 * against its normal (dn < 0), and then the plane's t > 0 needs num = k -
 * o.n < 0 of the same sign; o = c is the same for every primary ray and
 * num is computed as here, so no primary ray can meet it. */
static int back_to_camera(const sr_scene_t *s, const sr_triangle_t *t)
{
    return !(t->flags & SR_TRI_DOUBLE_SIDED) &&
           t->k - sr_dot_unit(&s->camera.position, &t->n) >= 0;
}

/* The triangles' run of the cull list from active[n] on, cluster by
 * cluster; returns the new end. With culling, a cluster whose ball misses
 * the row's band is left out whole (its ball holds its members' bounds),
 * so is a triangle that turns its back to the camera, and a cluster of two
 * or more triangles that keeps two or more is written as its code, their
 * count and their indices. */
static uint16_t cull_triangles(sr_render_t *rc, uint16_t n, sr_fx_t s0, int64_t q0, sr_fx_t s1,
                               int64_t q1)
{
    const sr_scene_t *s = rc->scene;
    uint16_t c, i;
    for (c = 0; c < s->n_clusters; c++) {
        const sr_cluster_t *cl = &s->clusters[c];
        uint16_t head = n, k;
        int group = rc->culling && cl->end - cl->first > 1;
        if (group) {
            if (!cull_keep_band(rc, &cl->center, cl->radius, s0, q0, s1, q1)) {
                continue;
            }
            n = (uint16_t)(n + 2);
        }
        for (i = cl->first; i < cl->end; i++) {
            const sr_triangle_t *t = &s->triangles[i];
            if (!rc->culling || (!back_to_camera(s, t) &&
                                 cull_keep_band(rc, &t->bound_center, t->bound_radius, s0, q0, s1, q1))) {
                rc->active[n++] = (sr_obj_index_t)i;
            }
        }
        if (group) {
            k = (uint16_t)(n - head - 2);
            if (k <= 1) {
                rc->active[head] = rc->active[head + 2]; /* (unused when k = 0) */
                n = (uint16_t)(head + k);
            } else {
                rc->active[head] = (sr_obj_index_t)(SR_CLUSTER_CODE + c);
                rc->active[head + 1] = (sr_obj_index_t)k;
            }
        }
    }
    return n;
}

/* Fills the cull list for row y. Out of line: its frame is not on the
 * stack while trace runs. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void build_active(sr_render_t *rc, uint16_t y)
{
    const sr_scene_t *s = rc->scene;
    uint16_t i, n = 0, start;
    sr_vec3_t c;
    sr_fx_t r;
    /* sigma of the pixel row's first and last sub-row: one divide each */
    sr_fx_t s0 = row_sigma(rc, (int32_t)y * rc->n);
    sr_fx_t s1 = rc->n == 1 ? s0 : row_sigma(rc, (int32_t)y * rc->n + rc->n - 1);
    int64_t q0 = SR_FX_ONE + (((int64_t)s0 * s0) >> 16) + 1;
    int64_t q1 = SR_FX_ONE + (((int64_t)s1 * s1) >> 16) + 1;
    /* Each kind's run; unbounded objects (planes) are always kept, csg
     * nodes that are not roots never. */
#define SR_X_CULL(NAME, name, plural, ...)                                              \
    start = n;                                                                          \
    if (SR_KIND_##NAME == SR_KIND_TRIANGLE) {                                           \
        n = cull_triangles(rc, n, s0, q0, s1, q1);                                      \
    } else                                                                              \
    for (i = 0; i < s->n_##plural##_drawn; i++) {                                       \
        int b_ = sr_geom_bound_##name(&s->plural[i], &c, &r);                           \
        if (b_ == 0 || (b_ > 0 && (!rc->culling ||                                      \
                                   cull_keep_band(rc, &c, r, s0, q0, s1, q1)))) {       \
            rc->active[n++] = (sr_obj_index_t)i;                                        \
        }                                                                               \
    }                                                                                   \
    rc->n_active[SR_KIND_##NAME - 1] = (uint16_t)(n - start);
    SR_OBJECT_KINDS(SR_X_CULL)
#undef SR_X_CULL
}

/* Linear Q16.16 -> 8-bit: encode (sqrt) and round, exactly as the spec's
 * floor(sqrt(c) 255 + 1/2): start from the value of the bucket of 64 that
 * holds c and step up past every threshold <= c (one step or none except
 * in the darkest buckets, where the square root is steep). Every c from
 * ENCODE_TOP = 65280 (the last threshold, tools/gen_fx_tables.py) on
 * encodes to 255, so below it the search ends by 254 without a bound
 * check. tests/c/test_encode.c checks every input. */
#define ENCODE_TOP 65280u
static inline uint8_t encode8(sr_fx_t c)
{
    uint32_t u = (uint32_t)c, v;
    if (u >= ENCODE_TOP) {
        return c < 0 ? 0 : 255; /* (a negative c is a large u) */
    }
    v = sr_encode_start[u >> 6];
    while (sr_encode_threshold[v] <= u) {
        v++;
    }
    return (uint8_t)v;
}

/* (render_row inlines encode8 and rgb565; these are for other callers) */
SR_COLD uint8_t sr_encode8(sr_fx_t c)
{
    return encode8(c);
}

/* n / 255 for 0 <= n < 65536, exactly, without a divide. */
static uint32_t div255(uint32_t n)
{
    return (n + 1u + (n >> 8)) >> 8;
}

/* The spec's RGB565 rounding of an 8-bit colour. */
static inline uint16_t rgb565(uint8_t r, uint8_t g, uint8_t b)
{
    uint32_t r5 = div255((uint32_t)r * 31u + 127u);
    uint32_t g6 = div255((uint32_t)g * 63u + 127u);
    uint32_t b5 = div255((uint32_t)b * 31u + 127u);
    return (uint16_t)((r5 << 11) | (g6 << 5) | b5);
}

/* The spec's ordered dither of one 8-bit channel to `max` (31 or 63) at
 * Bayer value m (0..15): min(max, floor(v max / 255 + (m + 1/2) / 16)) =
 * floor((v max 32 + (2m + 1) 255) / 8160), and floor(floor(a / 32) / 255)
 * = floor(a / 8160) lets div255 do it exactly (a / 32 < 8200). */
static uint32_t dither_channel(uint32_t v, uint32_t max, uint32_t m)
{
    uint32_t q = div255((v * max * 32u + (2u * m + 1u) * 255u) >> 5);
    return q > max ? max : q;
}

uint16_t sr_rgb565_dither(uint8_t r, uint8_t g, uint8_t b, uint16_t x, uint16_t y)
{
    static const uint8_t bayer[4][4] = {{0, 8, 2, 10}, {12, 4, 14, 6}, {3, 11, 1, 9}, {15, 7, 13, 5}};
    uint32_t m = bayer[y & 3u][x & 3u];
    return (uint16_t)((dither_channel(r, 31, m) << 11) | (dither_channel(g, 63, m) << 5) |
                      dither_channel(b, 31, m));
}

static sr_fx_t clamp01(sr_fx_t v)
{
    return v < 0 ? 0 : v > SR_FX_ONE ? SR_FX_ONE : v;
}

/* A primary ray's int32 direction component from its 64-bit sum v: v >>
 * shift, the high word when shift is 32 (the usual case, see
 * setup_primary; a variable 64-bit shift costs ~10 instructions on M3). */
static inline int32_t dir_word(int64_t v, int32_t shift)
{
    return shift == 32 ? (int32_t)(v >> 32) : (int32_t)(v >> shift);
}

/* sum / (k k) rounded, for k = 2, 3, 4 and 0 <= sum <= 16 2^16 (k k
 * clamped samples): x = sum + k k / 2 < 2^21, shifted for 4 and 16
 * samples; for 9, x times M = ceil(2^35 / 9) (9 M - 2^35 = 4 <=
 * 2^(35-21), so floor(x M / 2^35) = floor(x / 9) for every x < 2^21:
 * Granlund and Montgomery's bound). No divide: Cortex-M0 has none. */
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
#if defined(__GNUC__)
__attribute__((noinline))
#endif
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
            trace(rc, &dv, &sc);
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
    build_active(rc, y);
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
            trace(rc, &dv, &col);
        } else {
            pixel_aa(rc, v, &col);
        }
        v[0] += step[0];
        v[1] += step[1];
        v[2] += step[2];
        r8 = encode8(col.x);
        g8 = encode8(col.y);
        b8 = encode8(col.z);
        if (rgb) {
            rgb[0] = r8;
            rgb[1] = g8;
            rgb[2] = b8;
            rgb += 3;
        } else if (rc->dither) {
            *px565++ = sr_rgb565_dither(r8, g8, b8, x, y);
        } else {
            *px565++ = rgb565(r8, g8, b8);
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

SR_COLD uint16_t sr_rgb565(uint8_t r, uint8_t g, uint8_t b)
{
    return rgb565(r, g, b);
}
