/*
 * sr_accel.h - what makes the renderer faster without changing its image
 * (move-only commit: described in the next).
 */
#ifndef SR_ACCEL_H
#define SR_ACCEL_H

#include <stddef.h>
#include "sr_render.h"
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

/* 1 when the ray certainly meets none of cluster c's triangles before
 * tmax (a run of one: its own hit test decides, at the same cost). */
static inline int cluster_misses(const sr_cluster_t *c, const sr_ray_t *ray, sr_fx_t tmax)
{
    return c->end - c->first > 1 &&
           sr_geom_misses_ball(&c->center, c->radius, ray, tmax, SR_CLUSTER_TCA_MAX);
}

typedef sr_ray_t ray_t;

typedef struct {
    sr_fx_t t;
    uint8_t kind;  /* SR_KIND_* */
    uint16_t index;
    sr_surf_t sf;  /* which surface of the object (sr_geom.h) */
} hit_t;

SR_COLD void sr_accel_begin_frame(sr_render_t *rc);
void sr_accel_begin_line(sr_render_t *rc, uint16_t y);

/* 1 for kinds whose objects can have a shadow cone (all bounded kinds). */
#define CONE_KIND(NAME) (SR_KIND_##NAME != SR_KIND_PLANE)

/* 1 when the ray (direction l >> 16) may cross the cone of entry c. */
static inline int cone_crossed(const int16_t *c, int32_t lx, int32_t ly, int32_t lz)
{
    return lx * c[0] + ly * c[1] + lz * c[2] >= (int32_t)c[3] * 16384;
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
#define CAMERA_CONES SR_CAMERA_CONES

#endif /* SR_ACCEL_H */
