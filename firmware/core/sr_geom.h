/*
 * sr_geom.h - ray-object geometry: one set of functions per object kind of
 * sr_kinds.h, apart from the ray-tree walker (sr_render.c), so that each can
 * be tested against double on its own (tests/c/test_geom.c).
 *
 * They are static inline: the renderer's intersection loops (generated from
 * the kind table) inline them as they did when the code lived in
 * sr_render.c, and a test includes this header to call them directly.
 *
 * For every kind `name` (sr_<name>_t in sr_scene.h):
 *   sr_fx_t sr_geom_hit_<name>(s, o, ray, tmax, part)
 *       t of the first hit with 0 < t < tmax, or -1 for none; *part gets
 *       which surface was hit where the kind has several (else 0).
 *   int sr_geom_occludes_<name>(s, o, ray, dist)
 *       1 when the object lies along the ray at some 0 < t < dist.
 *   void sr_geom_normal_<name>(o, p, part, gn)
 *       the geometric (outward, unflipped) unit normal at hit point p.
 *   int sr_geom_bound_<name>(o, c, r)
 *       1 and a bounding sphere (c, r) when the object is bounded, else 0.
 *
 * Formats and ranges are those of sr_render.c's header: ray origins Q16.16
 * within +-8192 (raw < 2^29), directions Q2.30 unit, t Q16.16; scene
 * objects within +-64 (SR_COORD_MAX). Each function says why nothing
 * overflows inside those ranges.
 */
#ifndef SR_GEOM_H
#define SR_GEOM_H

#include <stdint.h>
#include "sr_fx.h"
#include "sr_scene.h"

#define SR_T_NEAR  ((sr_fx_t)4096 * SR_FX_ONE)
#define SR_FAR     ((sr_fx_t)8192 * SR_FX_ONE)
#define SR_T_CLAMP ((sr_fx_t)24000 * SR_FX_ONE)
#define SR_T_INF   INT32_MAX

typedef struct {
    sr_vec3_t o; /* Q16.16 */
    sr_vec3_t d; /* Q2.30 unit */
} sr_ray_t;

/* o + t d, Q16.16 (t Q16.16; the caller keeps the result in range). */
static inline void sr_geom_at(sr_vec3_t *p, const sr_ray_t *ray, sr_fx_t t)
{
    p->x = ray->o.x + sr_mul_unit(t, ray->d.x);
    p->y = ray->o.y + sr_mul_unit(t, ray->d.y);
    p->z = ray->o.z + sr_mul_unit(t, ray->d.z);
}

/* ---- sphere ------------------------------------------------------------ */

/* First t > 0 where ray meets the sphere, if below tmax; else -1. */
static inline sr_fx_t sr_geom_hit_sphere(const sr_scene_t *sc, const sr_sphere_t *s,
                                         const sr_ray_t *ray, sr_fx_t tmax, uint8_t *part)
{
    sr_vec3_t oc, q;
    sr_fx_t tca, thc, t;
    int64_t d2, r2;
    (void)sc;
    (void)part;
    oc.x = s->center.x - ray->o.x;
    oc.y = s->center.y - ray->o.y;
    oc.z = s->center.z - ray->o.z;
    tca = sr_dot_unit(&oc, &ray->d);
    /* Both roots lie in [tca - r, tca + r]. */
    if (tca <= -s->radius || tca - s->radius >= tmax) {
        return -1;
    }
    /* d^2 = |oc|^2 - tca^2 computed as |oc - tca d|^2: the perpendicular
     * part is insensitive to tca's rounding (first order), where the
     * difference of squares would carry 2 |tca| 2^-16 of error into thc and
     * pull every hit point inside the sphere. */
    q.x = oc.x - sr_mul_unit(tca, ray->d.x);
    q.y = oc.y - sr_mul_unit(tca, ray->d.y);
    q.z = oc.z - sr_mul_unit(tca, ray->d.z);
    d2 = sr_dot_fx64(&q, &q);
    r2 = (int64_t)s->radius * s->radius;
    if (d2 > r2) {
        return -1;
    }
    thc = (sr_fx_t)sr_sqrt_u64((uint64_t)(r2 - d2));
    t = tca - thc;
    if (t <= 0) {
        t = tca + thc;
        if (t <= 0) {
            return -1;
        }
    }
    return t < tmax ? t : -1;
}

static inline int sr_geom_occludes_sphere(const sr_scene_t *sc, const sr_sphere_t *s,
                                          const sr_ray_t *ray, sr_fx_t dist)
{
    uint8_t part;
    return sr_geom_hit_sphere(sc, s, ray, dist, &part) >= 0;
}

/* (p - c) / rho in Q2.30; |p - c| ~ rho keeps the product < 2^54. */
static inline void sr_geom_normal_sphere(const sr_sphere_t *s, const sr_vec3_t *p, uint8_t part,
                                         sr_vec3_t *gn)
{
    (void)part;
    gn->x = (int32_t)(((int64_t)(p->x - s->center.x) * s->inv_radius) >> s->inv_shift);
    gn->y = (int32_t)(((int64_t)(p->y - s->center.y) * s->inv_radius) >> s->inv_shift);
    gn->z = (int32_t)(((int64_t)(p->z - s->center.z) * s->inv_radius) >> s->inv_shift);
}

static inline int sr_geom_bound_sphere(const sr_sphere_t *s, sr_vec3_t *c, sr_fx_t *r)
{
    *c = s->center;
    *r = s->radius;
    return 1;
}

/* ---- plane ------------------------------------------------------------- */

/* t of the plane n.p = k if 0 < t < tmax, else -1; a t beyond SR_T_CLAMP
 * is returned as SR_T_CLAMP (only planes get that far). *dn_out gets d.n. */
static inline sr_fx_t sr_geom_hit_nk(const sr_vec3_t *n, sr_fx_t k, const sr_ray_t *ray,
                                     sr_fx_t tmax, sr_unit_t *dn_out)
{
    sr_unit_t dn = sr_dot_unit(&ray->d, n);
    sr_fx_t num;
    uint32_t an, ad;
    *dn_out = dn;
    if (dn == 0) {
        return -1;
    }
    num = k - sr_dot_unit(&ray->o, n);
    if (num == 0 || (num > 0) != (dn > 0)) {
        return -1;
    }
    an = num < 0 ? (uint32_t)(-num) : (uint32_t)num;
    ad = dn < 0 ? (uint32_t)(-dn) : (uint32_t)dn;
    /* t = an / ad (Q16.16 over Q2.30); t < x <=> an 2^30 < x ad. */
    if (((uint64_t)an << 30) >= (uint64_t)SR_T_CLAMP * ad) {
        num = SR_T_CLAMP;
    } else if (((uint64_t)an << 30) >= (uint64_t)tmax * ad) {
        return -1;
    } else {
        num = sr_div_q((int32_t)an, (int32_t)ad, 30);
    }
    return num > 0 && num < tmax ? num : -1;
}

static inline sr_fx_t sr_geom_hit_plane(const sr_scene_t *sc, const sr_plane_t *o,
                                        const sr_ray_t *ray, sr_fx_t tmax, uint8_t *part)
{
    sr_unit_t dn;
    (void)sc;
    (void)part;
    return sr_geom_hit_nk(&o->n, o->k, ray, tmax, &dn);
}

/* 0 < (k - o.n)/(d.n) < dist, decided without dividing. */
static inline int sr_geom_occludes_plane(const sr_scene_t *sc, const sr_plane_t *p,
                                         const sr_ray_t *ray, sr_fx_t dist)
{
    sr_unit_t dn = sr_dot_unit(&ray->d, &p->n);
    sr_fx_t num = p->k - sr_dot_unit(&ray->o, &p->n);
    (void)sc;
    if (dn != 0 && num != 0 && (num > 0) == (dn > 0)) {
        uint64_t an = num < 0 ? (uint64_t)(-(int64_t)num) : (uint64_t)num;
        uint64_t ad = dn < 0 ? (uint64_t)(-(int64_t)dn) : (uint64_t)dn;
        if ((an << 30) < (uint64_t)dist * ad) {
            return 1;
        }
    }
    return 0;
}

static inline void sr_geom_normal_plane(const sr_plane_t *o, const sr_vec3_t *p, uint8_t part,
                                        sr_vec3_t *gn)
{
    (void)p;
    (void)part;
    *gn = o->n;
}

static inline int sr_geom_bound_plane(const sr_plane_t *o, sr_vec3_t *c, sr_fx_t *r)
{
    (void)o;
    (void)c;
    (void)r;
    return 0;
}

/* ---- triangle ---------------------------------------------------------- */

/* 1 when the ray certainly misses the sphere (c, r) before tmax. tca is
 * within 2^-15 of exact, so d^2 = |oc|^2 - tca^2 is within 4 |tca_raw| + 1
 * (Q32.32 units) of exact; the test allows for that, so it never rejects a
 * ray that the exact geometry (or the triangle test) would let through. */
static inline int sr_geom_misses_bound(const sr_vec3_t *c, sr_fx_t r, const sr_ray_t *ray,
                                       sr_fx_t tmax)
{
    sr_vec3_t oc;
    sr_fx_t tca;
    int64_t d2, slack;
    oc.x = c->x - ray->o.x;
    oc.y = c->y - ray->o.y;
    oc.z = c->z - ray->o.z;
    tca = sr_dot_unit(&oc, &ray->d);
    if (tca < -r - 2 || tca - r - 2 >= tmax) {
        return 1;
    }
    d2 = sr_dot_fx64(&oc, &oc) - (int64_t)tca * tca;
    slack = 4 * (int64_t)(tca < 0 ? -tca : tca) + 16;
    return d2 > (int64_t)r * r + slack;
}

static inline sr_fx_t sr_geom_hit_triangle(const sr_scene_t *sc, const sr_triangle_t *tr,
                                           const sr_ray_t *ray, sr_fx_t tmax, uint8_t *part)
{
    sr_unit_t dn;
    sr_fx_t t;
    sr_vec3_t q, w;
    int i;
    (void)sc;
    (void)part;
    if (sr_geom_misses_bound(&tr->bound_center, tr->bound_radius, ray, tmax)) {
        return -1;
    }
    t = sr_geom_hit_nk(&tr->n, tr->k, ray, tmax, &dn);
    if (t < 0 || (!(tr->flags & SR_TRI_DOUBLE_SIDED) && dn >= 0)) {
        return -1;
    }
    sr_geom_at(&q, ray, t);
    for (i = 0; i < 3; i++) {
        w.x = q.x - tr->v[i].x;
        w.y = q.y - tr->v[i].y;
        w.z = q.z - tr->v[i].z;
        /* ((v[i+1] - v[i]) x (q - v[i])) . n = (n x (v[i+1] - v[i])) . (q - v[i]) */
        if (sr_dot_fx64(&w, &tr->e[i]) < 0) {
            return -1;
        }
    }
    return t;
}

static inline int sr_geom_occludes_triangle(const sr_scene_t *sc, const sr_triangle_t *tr,
                                            const sr_ray_t *ray, sr_fx_t dist)
{
    uint8_t part;
    return sr_geom_hit_triangle(sc, tr, ray, dist, &part) >= 0;
}

static inline void sr_geom_normal_triangle(const sr_triangle_t *o, const sr_vec3_t *p,
                                           uint8_t part, sr_vec3_t *gn)
{
    (void)p;
    (void)part;
    *gn = o->n;
}

static inline int sr_geom_bound_triangle(const sr_triangle_t *o, sr_vec3_t *c, sr_fx_t *r)
{
    *c = o->bound_center;
    *r = o->bound_radius;
    return 1;
}

#endif /* SR_GEOM_H */
