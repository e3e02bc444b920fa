/*
 * sr_accel_ray.h - the per-ray loops of the acceleration seam: a ray's
 * nearest hit (primary rays over the row's cull list, secondary rays over
 * every object) and a shadow ray's occlusion or transmittance, skipping
 * what the cones, sides and clusters rule out.
 *
 * Included by sr_trace.c alone: the loops are static functions of the
 * trace's translation unit, so the compiler inlines them into it as when
 * they were one file (the hot path is one call deep).
 */
#ifndef SR_ACCEL_RAY_H
#define SR_ACCEL_RAY_H

#include "sr_accel.h"

/* ---- intersection ---------------------------------------------------- */

/* Each loop below is generated from the kind table (sr_kinds.h) and calls
 * the kind's functions of sr_geom.h, in table order. A loop stops before a
 * kind whose stop column is 1 when no object of it or a later kind is
 * drawn (rc->last_kind < K). */
#define KIND_STOP(NAME, stop) ((stop) && SR_KIND_##NAME > rc->last_kind)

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

/* Secondary rays skip a sphere behind their origin along an axis
 * (sr_geom_behind_sphere) before its test (docs/numerics.md, "Spheres
 * behind the origin"). A test hook, not a knob: tests/test_sphere_axes.py
 * builds a simulator with 0 and compares the images. */
#ifndef SR_SPHERE_AXES
#define SR_SPHERE_AXES 1
#endif

/* Nearest hit over every object (secondary rays); triangles by clusters
 * when culling. */
static void nearest_all(sr_render_t *rc, const ray_t *ray, hit_t *best)
{
    const sr_scene_t *s = rc->scene;
    uint16_t i, c;
#define SR_X_ALL(NAME, name, plural, tag, size, max, solid, leaf, stop) \
    if (KIND_STOP(NAME, stop)) {                                                 \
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


/* Nearest hit over the objects the current line's cull list keeps: the
 * list holds each kind's indices in a run of its own, kinds in table order;
 * in the triangles' run, SR_CLUSTER_CODE + j and a count k stand before k
 * triangles of cluster j, skipped when the ray misses its ball. */
static void nearest_active(sr_render_t *rc, const ray_t *ray, hit_t *best)
{
    const sr_scene_t *s = rc->scene;
    uint16_t a = 0, end;
    /* the camera's cone row (see setup_cones), stepped kind by kind */
    const int16_t *cam = SR_CAMERA_CONES && rc->culling && rc->cone_camera
                             ? rc->cone[(uint32_t)rc->cone_lights * rc->cone_stride] : NULL;
    /* (the direction's words are read at each test: nothing more is live
     * across the loops when the row is absent) */
#define CAM_MISS(j) (cam != NULL && !cone_crossed(cam + 4 * (uint32_t)(j), ray->d.x >> 16, \
                                                   ray->d.y >> 16, ray->d.z >> 16))
#define SR_X_ACTIVE(NAME, name, plural, tag, size, max, solid, leaf, stop) \
    if (KIND_STOP(NAME, stop)) {                                                 \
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
 * tight loop, which keeps l in registers. */
SR_NOINLINE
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

/* side_skip() may take num = k - o.n's sign from the origin's 16-bit
 * halves (sr_halves_of_point) where it is clearly away from 0
 * (docs/numerics.md, "Side sign from 16-bit halves"). */
#define SIDE_NEAR ((sr_fx_t)1 << 11)

/* Triangle sides: 1 when the shadow ray cannot meet t because of the side
 * of t's plane its light lies on (docs/numerics.md, "Triangle sides").
 * sh: 2 l for light l < 8 with culling on, else 16 (no bits); a: the
 * origin's halves or NULL. occluded() leaves unclustered triangles to
 * their own test (a scene of a few: cheaper without). */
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
    if (a != NULL) {
        /* num's sign from 16-bit halves where it is clear */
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
 * Out of line, so that the common loops keep their registers. */
SR_NOINLINE
static int triangles_block(const sr_render_t *rc, const ray_t *ray, sr_fx_t dist,
                           const int16_t *cone, int32_t lx, int32_t ly, int32_t lz, uint32_t sh,
                           sr_fx_t *vis)
{
    const sr_scene_t *s = rc->scene;
    uint16_t c, i;
    int32_t a_[3];
    const int32_t *a = sr_halves_of_point(&ray->o, a_);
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
                    *vis = sr_mul_frac(*vis, v);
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
     * that l is not live across the other loops. */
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
                    if (SR_KIND_##NAME == SR_KIND_MESH                                  \
                            ? sr_mesh_occludes_hinted(                                  \
                                  rc, (const sr_mesh_t *)(const void *)&s->plural[j - base], \
                                  ray, dist, l)                                         \
                            : sr_geom_occludes_##name(s, &s->plural[j - base], ray, dist)) { \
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
            vis = sr_mul_frac(vis, v_);                                             \
            if (vis == 0) {                                                      \
                return 0;                                                        \
            }                                                                    \
        }                                                                        \
    }
    SR_OBJECT_KINDS(SR_X_VIS)
#undef SR_X_VIS
    return vis;
}

#endif /* SR_ACCEL_RAY_H */
