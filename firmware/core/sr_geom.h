/*
 * sr_geom.h - ray-object geometry: one set of functions per object kind of
 * sr_kinds.h, apart from the ray-tree walker (sr_trace.c), so that each can
 * be tested against double on its own (tests/c/test_geom.c).
 *
 * They are static inline: the renderer's intersection loops (generated from
 * the kind table, sr_accel_ray.h) inline them, and a test includes this
 * header to call them directly.
 *
 * For every kind `name` (sr_<name>_t in sr_scene.h):
 *   sr_fx_t sr_geom_hit_<name>(s, o, ray, tmax, sf)
 *       t of the first hit with 0 < t < tmax, or -1 for none; *sf (may be
 *       NULL) gets which surface was hit where the kind has several.
 *   int sr_geom_occludes_<name>(s, o, ray, dist)
 *       1 when the object lies along the ray at some 0 < t < dist.
 *   void sr_geom_normal_<name>(o, p, part, gn)
 *       the geometric (outward, unflipped) unit normal at hit point p.
 *   int sr_geom_bound_<name>(o, c, r)
 *       1 and a bounding sphere (c, r) when the object is bounded, 0 when
 *       it is not (a plane), -1 when it is never drawn by itself (a csg
 *       node that is not a root).
 *   sr_fx_t sr_geom_transmit_<name>(s, o, ray, dist)
 *       the product of the material's kt over every surface crossing in
 *       0 < t < dist (a solid at each interval end, a surface once): the
 *       shadow ray's visibility through the object, Q16.16.
 * Solids and half-spaces (csg leaves) also have sr_geom_span_<name>(o, ray,
 * span): the interval along the whole line.
 *
 * Formats and ranges are those of docs/numerics.md, "Formats and ranges": ray origins Q16.16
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

#define SR_T_NINF  (-INT32_MAX)

typedef struct {
    sr_vec3_t o; /* Q16.16 */
    sr_vec3_t d; /* Q2.30 unit */
} sr_ray_t;

/* Which surface of an object a hit is on: `part` as each kind defines it
 * (box: axis | 4 when the normal is -e_axis; cylinder: 0 side, 1 the cap
 * at `from`, 2 the cap at `to`); for a csg tree, also the leaf hit. */
typedef struct {
    uint8_t part;
    uint8_t kind;   /* csg: SR_KIND_* of the leaf */
    uint16_t index; /* csg: the leaf's index */
} sr_surf_t;

/* An interval [t0, t1] along the whole line (t0 <= t1, SR_T_NINF/SR_T_INF
 * for an open end), with the surface part at each end. */
typedef struct {
    sr_fx_t t0, t1;
    uint8_t p0, p1;
} sr_span_t;

/* The solid rule: t0 if > 0, else t1 if > 0 (the ray starts inside); only
 * below tmax. Returns t or -1. */
static inline sr_fx_t sr_geom_span_hit(const sr_span_t *sp, sr_fx_t tmax, uint8_t *part)
{
    if (sp->t0 > 0) {
        *part = sp->p0;
        return sp->t0 < tmax ? sp->t0 : -1;
    }
    if (sp->t1 > 0 && sp->t1 < tmax) {
        *part = sp->p1;
        return sp->t1;
    }
    return -1;
}

/* Product of kt over the ends of sp in (0, dist). */
static inline sr_fx_t sr_geom_span_transmit(const sr_span_t *sp, sr_fx_t dist, sr_fx_t kt)
{
    sr_fx_t v = SR_FX_ONE;
    if (sp->t0 > 0 && sp->t0 < dist) {
        v = kt;
    }
    if (sp->t1 > 0 && sp->t1 < dist) {
        v = sr_fx_mul(v, kt);
    }
    return v;
}

/* o + t d, Q16.16 (t Q16.16; the caller keeps the result in range). */
static inline void sr_geom_at(sr_vec3_t *p, const sr_ray_t *ray, sr_fx_t t)
{
    p->x = ray->o.x + sr_mul_unit(t, ray->d.x);
    p->y = ray->o.y + sr_mul_unit(t, ray->d.y);
    p->z = ray->o.z + sr_mul_unit(t, ray->d.z);
}

/* ---- sphere ------------------------------------------------------------ */

/* |q| > r for 0 < r <= 64 and |q| < 2^30: one unsigned compare, q + r
 * (no overflow) being below 0 or above 2 r exactly then. In the sphere
 * test q is the part of oc across the ray, |q| <= |oc| (plus a few LSB),
 * and rays start within SR_FAR of the origin (farther hit points spawn
 * none), centres within 64: |oc| < sqrt(3) 8256 < 2^14 units = 2^30. */
#define OUTSIDE_R(q, r) ((uint32_t)((q) + (r)) > 2u * (uint32_t)(r))

/* A sphere behind the ray's origin along an axis: the ball (c, r + 1/4)
 * lies where x < o.x (oc.x < -(r + 1/4)) and the ray runs towards +x (d.x
 * >= 0), or the same with the signs turned, on x, y or z. Every point of
 * the exact line within r + 1/4 of c then has t < -1/4 (or, for d.x = 0,
 * there is none), and the test below reports a hit only near such a
 * point: its d^2 is within 2^-10 units^2 of exact for |q| <= r (the cull
 * margin's argument, sr_accel.h), so within r + 2^-5 of c, and its
 * t = tca +- thc within a few 2^-14 of that point's. So the test would
 * miss: 1 then. */
static inline int sr_geom_behind_sphere(const sr_sphere_t *s, const sr_ray_t *ray)
{
    sr_fx_t rr = s->radius + SR_FX_ONE / 4;
    sr_fx_t x = s->center.x - ray->o.x, y = s->center.y - ray->o.y, z = s->center.z - ray->o.z;
    int32_t sx = -(int32_t)((uint32_t)ray->d.x >> 31), sy = -(int32_t)((uint32_t)ray->d.y >> 31),
            sz = -(int32_t)((uint32_t)ray->d.z >> 31);
    /* (x ^ sx) - sx is x for d.x >= 0 (sx = 0), -x below (sx = -1; no
     * overflow: |x| < 2^30) */
    return ((x ^ sx) - sx) < -rr || ((y ^ sy) - sy) < -rr || ((z ^ sz) - sz) < -rr;
}

/* First t > 0 where ray meets the sphere, if below tmax; else -1. */
static inline sr_fx_t sr_geom_hit_sphere(const sr_scene_t *sc, const sr_sphere_t *s,
                                         const sr_ray_t *ray, sr_fx_t tmax, sr_surf_t *sf)
{
    sr_vec3_t oc, q;
    sr_fx_t tca, thc, t;
    int64_t d2, r2;
    (void)sc;
    (void)sf;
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
     * pull every hit point inside the sphere. A component of q longer
     * than r makes d^2 > r^2 on its own: such a miss returns before the
     * squares (exactly the test below; it saves most of a miss's products,
     * which Cortex-M0 forms in software). */
    q.x = oc.x - sr_mul_unit(tca, ray->d.x);
    if (OUTSIDE_R(q.x, s->radius)) {
        return -1;
    }
    q.y = oc.y - sr_mul_unit(tca, ray->d.y);
    if (OUTSIDE_R(q.y, s->radius)) {
        return -1;
    }
    q.z = oc.z - sr_mul_unit(tca, ray->d.z);
    if (OUTSIDE_R(q.z, s->radius)) {
        return -1;
    }
    d2 = sr_dot_fx64(&q, &q);
    r2 = sr_mul64(s->radius, s->radius);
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
    sr_surf_t sf;
    return sr_geom_hit_sphere(sc, s, ray, dist, &sf) >= 0;
}

/* (p - c) / rho in Q2.30; |p - c| ~ rho keeps the product < 2^54. */
static inline void sr_geom_normal_sphere(const sr_sphere_t *s, const sr_vec3_t *p, uint8_t part,
                                         sr_vec3_t *gn)
{
    (void)part;
    gn->x = (int32_t)(sr_mul64(p->x - s->center.x, s->inv_radius) >> s->inv_shift);
    gn->y = (int32_t)(sr_mul64(p->y - s->center.y, s->inv_radius) >> s->inv_shift);
    gn->z = (int32_t)(sr_mul64(p->z - s->center.z, s->inv_radius) >> s->inv_shift);
}

static inline int sr_geom_bound_sphere(const sr_sphere_t *s, sr_vec3_t *c, sr_fx_t *r)
{
    *c = s->center;
    *r = s->radius;
    return 1;
}

/* The whole-line interval tca -+ thc (the same numbers hit_sphere takes);
 * 0 on a miss. */
static inline int sr_geom_span_sphere(const sr_sphere_t *s, const sr_ray_t *ray, sr_span_t *sp)
{
    sr_vec3_t oc, q;
    sr_fx_t tca, thc;
    int64_t d2, r2;
    oc.x = s->center.x - ray->o.x;
    oc.y = s->center.y - ray->o.y;
    oc.z = s->center.z - ray->o.z;
    tca = sr_dot_unit(&oc, &ray->d);
    q.x = oc.x - sr_mul_unit(tca, ray->d.x);
    q.y = oc.y - sr_mul_unit(tca, ray->d.y);
    q.z = oc.z - sr_mul_unit(tca, ray->d.z);
    d2 = sr_dot_fx64(&q, &q);
    r2 = sr_mul64(s->radius, s->radius);
    if (d2 > r2) {
        return 0;
    }
    thc = (sr_fx_t)sr_sqrt_u64((uint64_t)(r2 - d2));
    sp->t0 = tca - thc;
    sp->t1 = tca + thc;
    sp->p0 = sp->p1 = 0;
    return 1;
}

static inline sr_fx_t sr_geom_transmit_sphere(const sr_scene_t *sc, const sr_sphere_t *s,
                                              const sr_ray_t *ray, sr_fx_t dist)
{
    sr_span_t sp;
    if (sr_geom_hit_sphere(sc, s, ray, dist, NULL) < 0 || !sr_geom_span_sphere(s, ray, &sp)) {
        return SR_FX_ONE;
    }
    return sr_geom_span_transmit(&sp, dist, sc->materials[s->material].kt);
}

/* ---- plane ------------------------------------------------------------- */

/* v.n for plane p's normal n, the same number as sr_dot_unit(v, &p->n)
 * (docs/numerics.md, "Axis planes"). */
static inline int32_t sr_geom_plane_dot(const sr_plane_t *p, const sr_vec3_t *v)
{
    return sr_dot_unit_axis(v, &p->n, &p->axis);
}

/* t = num / dn (num = k - o.n, dn = d.n, so the plane n.p = k) if 0 < t <
 * tmax, else -1; a t beyond SR_T_CLAMP is returned as SR_T_CLAMP (only
 * planes get that far). */
static inline sr_fx_t sr_geom_plane_t(sr_fx_t num, sr_unit_t dn, sr_fx_t tmax)
{
    uint32_t an, ad;
    if (dn == 0 || num == 0 || (num > 0) != (dn > 0)) {
        return -1;
    }
    an = num < 0 ? (uint32_t)(-num) : (uint32_t)num;
    ad = dn < 0 ? (uint32_t)(-dn) : (uint32_t)dn;
    /* t = an / ad (Q16.16 over Q2.30); t < x <=> an 2^30 < x ad. */
    if (((uint64_t)an << 30) >= sr_umul64((uint32_t)SR_T_CLAMP, ad)) {
        num = SR_T_CLAMP;
    } else if (((uint64_t)an << 30) >= sr_umul64((uint32_t)tmax, ad)) {
        return -1;
    } else {
        num = sr_div_q((int32_t)an, (int32_t)ad, 30);
    }
    return num > 0 && num < tmax ? num : -1;
}

/* sr_geom_hit_nk() for a given dn = d.n (sr_dot_unit(&ray->d, n)). */
static inline sr_fx_t sr_geom_hit_nk_dn(const sr_vec3_t *n, sr_fx_t k, const sr_ray_t *ray,
                                        sr_fx_t tmax, sr_unit_t dn)
{
    if (dn == 0) {
        return -1;
    }
    return sr_geom_plane_t(k - sr_dot_unit(&ray->o, n), dn, tmax);
}

/* t of the plane n.p = k if 0 < t < tmax, else -1; a t beyond SR_T_CLAMP
 * is returned as SR_T_CLAMP (only planes get that far). *dn_out gets d.n. */
static inline sr_fx_t sr_geom_hit_nk(const sr_vec3_t *n, sr_fx_t k, const sr_ray_t *ray,
                                     sr_fx_t tmax, sr_unit_t *dn_out)
{
    *dn_out = sr_dot_unit(&ray->d, n);
    return sr_geom_hit_nk_dn(n, k, ray, tmax, *dn_out);
}

static inline sr_fx_t sr_geom_hit_plane(const sr_scene_t *sc, const sr_plane_t *o,
                                        const sr_ray_t *ray, sr_fx_t tmax, sr_surf_t *sf)
{
    sr_unit_t dn = sr_geom_plane_dot(o, &ray->d);
    (void)sc;
    (void)sf;
    if (dn == 0) {
        return -1;
    }
    return sr_geom_plane_t(o->k - sr_geom_plane_dot(o, &ray->o), dn, tmax);
}

/* k - o.n: which side of plane p the ray starts on (> 0: below it). */
static inline sr_fx_t sr_geom_plane_num(const sr_plane_t *p, const sr_ray_t *ray)
{
    return p->k - sr_geom_plane_dot(p, &ray->o);
}

/* 0 < (k - o.n)/(d.n) < dist, decided without dividing. */
static inline int sr_geom_occludes_plane(const sr_scene_t *sc, const sr_plane_t *p,
                                         const sr_ray_t *ray, sr_fx_t dist)
{
    sr_unit_t dn = sr_geom_plane_dot(p, &ray->d);
    sr_fx_t num = sr_geom_plane_num(p, ray);
    (void)sc;
    if (dn != 0 && num != 0 && (num > 0) == (dn > 0)) {
        uint64_t an = num < 0 ? (uint64_t)(-(int64_t)num) : (uint64_t)num;
        uint64_t ad = dn < 0 ? (uint64_t)(-(int64_t)dn) : (uint64_t)dn;
        if ((an << 30) < sr_umul64((uint32_t)dist, (uint32_t)ad)) {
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

/* The half-space n.p <= k along the line: t dn <= k - o.n; the boundary t
 * is clamped to +-SR_T_CLAMP (as a plane hit is). 0 when the line misses. */
static inline int sr_geom_span_plane(const sr_plane_t *o, const sr_ray_t *ray, sr_span_t *sp)
{
    sr_unit_t dn = sr_geom_plane_dot(o, &ray->d);
    sr_fx_t num = o->k - sr_geom_plane_dot(o, &ray->o);
    sr_fx_t t;
    sp->p0 = sp->p1 = 0;
    if (dn == 0) {
        sp->t0 = SR_T_NINF;
        sp->t1 = SR_T_INF;
        return num >= 0;
    }
    t = sr_div_q(num, dn, 30);
    t = t > SR_T_CLAMP ? SR_T_CLAMP : t < -SR_T_CLAMP ? -SR_T_CLAMP : t;
    sp->t0 = dn > 0 ? SR_T_NINF : t;
    sp->t1 = dn > 0 ? t : SR_T_INF;
    return 1;
}

static inline sr_fx_t sr_geom_transmit_plane(const sr_scene_t *sc, const sr_plane_t *o,
                                             const sr_ray_t *ray, sr_fx_t dist)
{
    return sr_geom_occludes_plane(sc, o, ray, dist) ? sc->materials[o->material].kt : SR_FX_ONE;
}

/* ---- triangle ---------------------------------------------------------- */

/* 1 when the ray certainly misses the sphere (c, r) before tmax. tca is
 * within 2^-15 of exact, so d^2 = |oc|^2 - tca^2 is within 4 |tca_raw| + 1
 * (Q32.32 units) of exact; the test allows for that, so it never rejects a
 * ray that the exact geometry (or the triangle test) would let through.
 * sr_geom_misses_ball() also gives up (returns 0) when tca > tca_max, for
 * callers whose argument needs a bound on |tca|. */
static inline int sr_geom_misses_ball(const sr_vec3_t *c, sr_fx_t r, const sr_ray_t *ray,
                                      sr_fx_t tmax, sr_fx_t tca_max)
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
    if (tca > tca_max) {
        return 0;
    }
    d2 = sr_dot_fx64(&oc, &oc) - sr_mul64(tca, tca);
    slack = 4 * (int64_t)(tca < 0 ? -tca : tca) + 16;
    return d2 > sr_mul64(r, r) + slack;
}

static inline int sr_geom_misses_bound(const sr_vec3_t *c, sr_fx_t r, const sr_ray_t *ray,
                                       sr_fx_t tmax)
{
    return sr_geom_misses_ball(c, r, ray, tmax, INT32_MAX);
}

static inline sr_fx_t sr_geom_hit_triangle(const sr_scene_t *sc, const sr_triangle_t *tr,
                                           const sr_ray_t *ray, sr_fx_t tmax, sr_surf_t *sf)
{
    sr_unit_t dn;
    sr_fx_t t;
    sr_vec3_t q, w;
    int i;
    (void)sc;
    (void)sf;
    /* A one-sided triangle first rejects rays along its normal (one dot
     * product; half the faces of a closed mesh), then the bound test. */
    if (!(tr->flags & SR_TRI_DOUBLE_SIDED)) {
        dn = sr_dot_unit(&ray->d, &tr->n);
        if (dn >= 0 || sr_geom_misses_bound(&tr->bound_center, tr->bound_radius, ray, tmax)) {
            return -1;
        }
        t = sr_geom_hit_nk_dn(&tr->n, tr->k, ray, tmax, dn);
    } else if (sr_geom_misses_bound(&tr->bound_center, tr->bound_radius, ray, tmax)) {
        return -1;
    } else {
        t = sr_geom_hit_nk(&tr->n, tr->k, ray, tmax, &dn);
    }
    if (t < 0) {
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
    sr_surf_t sf;
    return sr_geom_hit_triangle(sc, tr, ray, dist, &sf) >= 0;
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

static inline sr_fx_t sr_geom_transmit_triangle(const sr_scene_t *sc, const sr_triangle_t *o,
                                                const sr_ray_t *ray, sr_fx_t dist)
{
    return sr_geom_occludes_triangle(sc, o, ray, dist) ? sc->materials[o->material].kt
                                                       : SR_FX_ONE;
}

/* ---- box, cylinder (sr_geom.c) ------------------------------------------ */

/* The slab interval of box b along the whole line (the spec's t_in, t_out
 * and the axis and sign of each end's normal); 0 on a miss. */
int sr_geom_span_box(const sr_box_t *b, const sr_ray_t *ray, sr_span_t *sp);
/* The interval of the capped cylinder: side range and cap range
 * intersected (the side wins ties); 0 on a miss. */
int sr_geom_span_cylinder(const sr_cylinder_t *c, const sr_ray_t *ray, sr_span_t *sp);

/* +-e_axis as the part says. */
static inline void sr_geom_normal_box(const sr_box_t *o, const sr_vec3_t *p, uint8_t part,
                                      sr_vec3_t *gn)
{
    (void)p;
    *gn = o->e[part & 3u];
    if (part & 4u) {
        gn->x = -gn->x;
        gn->y = -gn->y;
        gn->z = -gn->z;
    }
}

static inline int sr_geom_bound_box(const sr_box_t *o, sr_vec3_t *c, sr_fx_t *r)
{
    *c = o->center;
    *r = o->bound_radius;
    return 1;
}

/* Side: (q - a - ((q - a).w) w) / rho, through 1/rho as for spheres; caps
 * -w (at `from`) and +w (at `to`). */
static inline void sr_geom_normal_cylinder(const sr_cylinder_t *o, const sr_vec3_t *p,
                                           uint8_t part, sr_vec3_t *gn)
{
    sr_vec3_t v;
    sr_fx_t vw;
    if (part != 0) {
        *gn = o->w;
        if (part == 1) {
            gn->x = -gn->x;
            gn->y = -gn->y;
            gn->z = -gn->z;
        }
        return;
    }
    v.x = p->x - o->a.x;
    v.y = p->y - o->a.y;
    v.z = p->z - o->a.z;
    vw = sr_dot_unit(&v, &o->w);
    v.x -= sr_mul_unit(vw, o->w.x);
    v.y -= sr_mul_unit(vw, o->w.y);
    v.z -= sr_mul_unit(vw, o->w.z);
    gn->x = (int32_t)(sr_mul64(v.x, o->inv_radius) >> o->inv_shift);
    gn->y = (int32_t)(sr_mul64(v.y, o->inv_radius) >> o->inv_shift);
    gn->z = (int32_t)(sr_mul64(v.z, o->inv_radius) >> o->inv_shift);
}

static inline int sr_geom_bound_cylinder(const sr_cylinder_t *o, sr_vec3_t *c, sr_fx_t *r)
{
    *c = o->bound_center;
    *r = o->bound_radius;
    return 1;
}

/* Hit, shadow test and shadow transmission of a bounded solid from its
 * bounding sphere (a cheap reject first) and its span function. */
#define SR_GEOM_SOLID(name)                                                                  \
    static inline sr_fx_t sr_geom_hit_##name(const sr_scene_t *sc, const sr_##name##_t *o,      \
                                             const sr_ray_t *ray, sr_fx_t tmax, sr_surf_t *sf) \
    {                                                                                        \
        sr_span_t sp;                                                                        \
        sr_vec3_t c;                                                                         \
        sr_fx_t r, t;                                                                        \
        uint8_t part = 0;                                                                    \
        (void)sc;                                                                            \
        (void)sr_geom_bound_##name(o, &c, &r);                                               \
        if (sr_geom_misses_bound(&c, r, ray, tmax) || !sr_geom_span_##name(o, ray, &sp)) {   \
            return -1;                                                                       \
        }                                                                                    \
        t = sr_geom_span_hit(&sp, tmax, &part);                                              \
        if (sf != NULL) {                                                                    \
            sf->part = part;                                                                 \
        }                                                                                    \
        return t;                                                                            \
    }                                                                                        \
    static inline int sr_geom_occludes_##name(const sr_scene_t *sc, const sr_##name##_t *o,     \
                                              const sr_ray_t *ray, sr_fx_t dist)             \
    {                                                                                        \
        return sr_geom_hit_##name(sc, o, ray, dist, NULL) >= 0;                              \
    }                                                                                        \
    static inline sr_fx_t sr_geom_transmit_##name(const sr_scene_t *sc, const sr_##name##_t *o, \
                                                  const sr_ray_t *ray, sr_fx_t dist)         \
    {                                                                                        \
        sr_span_t sp;                                                                        \
        sr_vec3_t c;                                                                         \
        sr_fx_t r;                                                                           \
        (void)sr_geom_bound_##name(o, &c, &r);                                               \
        if (sr_geom_misses_bound(&c, r, ray, dist) || !sr_geom_span_##name(o, ray, &sp)) {   \
            return SR_FX_ONE;                                                                \
        }                                                                                    \
        return sr_geom_span_transmit(&sp, dist, sc->materials[o->material].kt);              \
    }
SR_GEOM_SOLID(box)
SR_GEOM_SOLID(cylinder)

/* ---- csg (sr_geom.c) ---------------------------------------------------- */

/* The combined interval ends of the csg tree whose root is node `root`.
 * With vis == NULL: the first end with 0 < t < tmax, its leaf in *sf
 * (part, kind, index), or -1. With vis: multiplies *vis by the kt of the
 * leaf material of every end in (0, tmax), stopping at 0; returns 0. */
sr_fx_t sr_geom_csg_walk(const sr_scene_t *sc, uint16_t root, const sr_ray_t *ray, sr_fx_t tmax,
                         sr_surf_t *sf, sr_fx_t *vis);

/* The outward normal of leaf (kind, index) at p: the leaf's own normal
 * (the half-space's n for a plane), negated when it lies on the b side of
 * an odd number of differences; and the leaf's material index. */
uint16_t sr_geom_csg_normal(const sr_scene_t *sc, const sr_surf_t *sf, const sr_vec3_t *p,
                            sr_vec3_t *gn);

/* sr_geom_surface_<name>(s, o, p, sf, gn): the geometric normal at hit
 * point p and the material index of what was hit. */
#define SR_GEOM_SURFACE(name)                                                              \
    static inline uint16_t sr_geom_surface_##name(const sr_scene_t *sc, const sr_##name##_t *o, \
                                                  const sr_vec3_t *p, const sr_surf_t *sf,     \
                                                  sr_vec3_t *gn)                               \
    {                                                                                      \
        (void)sc;                                                                          \
        sr_geom_normal_##name(o, p, sf->part, gn);                                         \
        return o->material;                                                                \
    }
SR_GEOM_SURFACE(sphere)
SR_GEOM_SURFACE(plane)
SR_GEOM_SURFACE(triangle)
SR_GEOM_SURFACE(box)
SR_GEOM_SURFACE(cylinder)

static inline uint16_t sr_geom_surface_csg(const sr_scene_t *sc, const sr_csg_t *o,
                                           const sr_vec3_t *p, const sr_surf_t *sf, sr_vec3_t *gn)
{
    (void)o;
    return sr_geom_csg_normal(sc, sf, p, gn);
}

static inline sr_fx_t sr_geom_hit_csg(const sr_scene_t *sc, const sr_csg_t *o,
                                      const sr_ray_t *ray, sr_fx_t tmax, sr_surf_t *sf)
{
    sr_surf_t local;
    if (!(o->flags & SR_OBJ_ROOT) ||
        (o->bound_radius > 0 && sr_geom_misses_bound(&o->bound_center, o->bound_radius, ray, tmax))) {
        return -1;
    }
    return sr_geom_csg_walk(sc, (uint16_t)(o - sc->csgs), ray, tmax, sf != NULL ? sf : &local, NULL);
}

static inline int sr_geom_occludes_csg(const sr_scene_t *sc, const sr_csg_t *o,
                                       const sr_ray_t *ray, sr_fx_t dist)
{
    return sr_geom_hit_csg(sc, o, ray, dist, NULL) >= 0;
}

static inline int sr_geom_bound_csg(const sr_csg_t *o, sr_vec3_t *c, sr_fx_t *r)
{
    if (!(o->flags & SR_OBJ_ROOT)) {
        return -1;
    }
    *c = o->bound_center;
    *r = o->bound_radius;
    return o->bound_radius > 0;
}

static inline sr_fx_t sr_geom_transmit_csg(const sr_scene_t *sc, const sr_csg_t *o,
                                           const sr_ray_t *ray, sr_fx_t dist)
{
    sr_fx_t vis = SR_FX_ONE;
    if (!(o->flags & SR_OBJ_ROOT) ||
        (o->bound_radius > 0 && sr_geom_misses_bound(&o->bound_center, o->bound_radius, ray, dist))) {
        return SR_FX_ONE;
    }
    sr_geom_csg_walk(sc, (uint16_t)(o - sc->csgs), ray, dist, NULL, &vis);
    return vis;
}

/* ---- mesh (sr_mesh.c) ---------------------------------------------------- */

/* A mesh has no normal function of the kind's set (its normal needs the
 * face, which a hit keeps in sf: index bits 0-15, part bits 16-23). */
#define SR_MESH_NEAREST 0 /* the nearest face: its t, or -1; the face in *face */
#define SR_MESH_ANY 1     /* some face: its t, or -1 */
#define SR_MESH_COUNT 2   /* the number of faces crossed (0 for none) */
/* The faces of m the ray meets at 0 < t < tmax, as mode says. */
sr_fx_t sr_mesh_walk(const sr_mesh_t *m, const sr_ray_t *ray, sr_fx_t tmax, int mode,
                     uint32_t *face);
/* sr_mesh_walk() in mode SR_MESH_ANY that visits leaf node `first` (a leaf
 * of m) before the root, and returns the leaf of the face found in *leaf. */
sr_fx_t sr_mesh_walk_from(const sr_mesh_t *m, const sr_ray_t *ray, sr_fx_t tmax, int mode,
                          uint32_t *face, uint32_t first, uint32_t *leaf);
/* The geometric unit normal of face (outward: counter-clockwise seen
 * from the front). */
void sr_mesh_normal_of(const sr_mesh_t *m, uint32_t face, sr_vec3_t *gn);
/* The shading normal at p on face, whose geometric normal is gn: with
 * smooth the vertex normals mixed by p's barycentric weights, else gn. */
void sr_mesh_shading(const sr_mesh_t *m, uint32_t face, const sr_vec3_t *p, const sr_vec3_t *gn,
                     sr_vec3_t *sn);

/* The kind's functions, out of line in sr_mesh.c: one call per mesh per
 * ray is nothing beside its walk, and each ray loop would otherwise carry
 * a copy. */
sr_fx_t sr_geom_hit_mesh(const sr_scene_t *sc, const sr_mesh_t *o, const sr_ray_t *ray,
                         sr_fx_t tmax, sr_surf_t *sf);
int sr_geom_occludes_mesh(const sr_scene_t *sc, const sr_mesh_t *o, const sr_ray_t *ray,
                          sr_fx_t dist);
/* sr_geom_occludes_mesh() for a shadow ray to light l of render context
 * rc (sr_render.h): with culling on and l < 8 it tries the leaf of
 * rc->mesh_hint[l] first (when it is one of this mesh's) and keeps there
 * the leaf where it finds a face. */
struct sr_render_s;
int sr_mesh_occludes_hinted(struct sr_render_s *rc, const sr_mesh_t *o, const sr_ray_t *ray,
                            sr_fx_t dist, uint16_t l);
/* A thin surface: kt for each face crossed. */
sr_fx_t sr_geom_transmit_mesh(const sr_scene_t *sc, const sr_mesh_t *o, const sr_ray_t *ray,
                              sr_fx_t dist);

static inline int sr_geom_bound_mesh(const sr_mesh_t *o, sr_vec3_t *c, sr_fx_t *r)
{
    *c = o->bound_center;
    *r = o->bound_radius;
    return 1;
}

/* The geometric normal and the material of a mesh hit. */
static inline uint16_t sr_geom_surface_mesh(const sr_scene_t *sc, const sr_mesh_t *o,
                                            const sr_vec3_t *p, const sr_surf_t *sf,
                                            sr_vec3_t *gn)
{
    (void)sc;
    (void)p;
    sr_mesh_normal_of(o, (uint32_t)sf->index | ((uint32_t)sf->part << 16), gn);
    return o->material;
}

#endif /* SR_GEOM_H */
