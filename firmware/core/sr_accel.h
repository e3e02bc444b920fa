/*
 * sr_accel.h - the acceleration seam: everything that makes the renderer
 * faster without changing its image (docs/render-spec.md, "Precision and
 * speed"). The spec side (sr_trace.c) calls four things:
 *   sr_accel_begin_frame()  once a frame: cone and side tables (sr_accel.c)
 *   sr_accel_begin_line()   once a row: the row's cull list (sr_accel.c)
 *   nearest_active(), nearest_all()  a ray's nearest hit (sr_accel_ray.h)
 *   occluded(), visibility()         a shadow ray's verdict (sr_accel_ray.h)
 * A BVH or any other structure goes behind these. With culling off
 * (sr_render_set_culling) every loop tests every object in full, and the
 * image is the same: the culling tests compare the two.
 */
#ifndef SR_ACCEL_H
#define SR_ACCEL_H

#include <stddef.h>
#include "sr_render.h"
#include "sr_geom.h"

/* Culling margin, scene units: covers how far outside its exact
 * silhouette a fixed-point ray can hit an object (docs/numerics.md,
 * "Culling margin"). */
#define SR_CULL_MARGIN (SR_FX_ONE / 4)

/* Clusters (sr_cluster.c): a ray that misses a run's ball misses every
 * member's bound too; the ball test applies while the cluster's tca is
 * below this (docs/numerics.md, "Triangle clusters"). */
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

/* A nearest hit: t along the ray, the object (kind, index) and which of
 * its surfaces (for solids and csg). kind SR_KIND_NONE: no hit. */
typedef struct {
    sr_fx_t t;
    uint8_t kind;  /* SR_KIND_* */
    uint16_t index;
    sr_surf_t sf;  /* which surface of the object (sr_geom.h) */
} hit_t;

/* Per-frame tables for rc->scene (called by sr_render_begin): the kind
 * loops' stop, the shadow and camera cones, the plane sides, the camera's
 * plane numerators. */
SR_COLD void sr_accel_begin_frame(sr_render_t *rc);

/* The cull list of row y (0..height-1) for primary rays. */
void sr_accel_begin_line(sr_render_t *rc, uint16_t y);

/* The cull list for every row ya..yb (ya <= yb): what any primary ray of
 * those rows can meet (adaptive sampling traces a band's corners and
 * pixels with one list). */
void sr_accel_begin_rows(sr_render_t *rc, uint16_t ya, uint16_t yb);

/* 1 for kinds whose objects can have a shadow cone (all bounded kinds). */
#define CONE_KIND(NAME) (SR_KIND_##NAME != SR_KIND_PLANE)

/* 1 when the ray (direction l >> 16) may cross the cone of entry c. */
static inline int cone_crossed(const int16_t *c, int32_t lx, int32_t ly, int32_t lz)
{
    return lx * c[0] + ly * c[1] + lz * c[2] >= (int32_t)c[3] * 16384;
}

#endif /* SR_ACCEL_H */
