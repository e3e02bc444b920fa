/*
 * sr_mesh.h - a mesh face hit by a ray, on vertices decoded from the blob
 * (docs/numerics.md, "Meshes", argues every range).
 *
 * A face stores no plane (its Q2.30 normal alone would be 12 bytes), so the
 * test works from the three vertices. Ranges: vertices within +-64 scene
 * units (2^22 raw), so edges e1 = v1 - v0, e2 = v2 - v0 are below 2^23
 * raw; ray origins within +-8192 (SR_FAR), so T = o - v0 is below 2^30 raw.
 *
 * Precision: u and v carry P's and R's rounding (a step) times |T|, so the
 * caller starts the ray at its entry into the leaf's box (o + t_leaf d,
 * from the slab test it has done anyway) and adds t_leaf back: T is then
 * about a face's size, not the distance from the camera. From the camera
 * itself a face 0.5 units wide 885 units away came out wrong by more than
 * its width (tests/c/test_mesh_face.c measured it before the change).
 *
 * Inside: with P = (d x e2) and R = (d x e1), each shifted to Q16.16
 * (Q18.46 products in 64 bits; |P|, |R| <= |e| < 2^23 raw), det = e1.P,
 * u = T.P and v = -T.R are Q32.32 within 2^48 and 2^55. det > 0 exactly
 * when d.n < 0 (the front of the face), and the point of the plane is
 * inside when u >= 0, v >= 0 and u + v <= det (signs turned for a negative
 * det): the spec's edge rule's answer in exact arithmetic.
 *
 * Distance: only for a face found inside, t comes from the plane, as for
 * triangles of their own: n = normalize(e1 x e2), the cross product in 64
 * bits (below 2^47) shifted down to 30 bits (a direction does not care
 * about scale), then t = -(T.n) / (d.n). The Moller-Trumbore quotient
 * e2.(T x e1) / det would need T x e1 (up to 2^54) rounded before its dot
 * product, tens of fixed-point steps off the plane on a small face far
 * from the origin: docs/numerics.md, "Meshes".
 */
#ifndef SR_MESH_H
#define SR_MESH_H

#include <stdint.h>
#include <string.h>
#include "sr_fx.h"
#include "sr_fx_tables.h"
#include "sr_geom.h"

/* (d x e) >> 30: Q2.30 d, Q16.16 e (|e| < 2^23 raw), Q16.16 result. */
static inline void sr_mesh_cross_de(const sr_vec3_t *d, const sr_vec3_t *e, sr_vec3_t *out)
{
    out->x = (int32_t)((sr_mul64(d->y, e->z) - sr_mul64(d->z, e->y)) >> 30);
    out->y = (int32_t)((sr_mul64(d->z, e->x) - sr_mul64(d->x, e->z)) >> 30);
    out->z = (int32_t)((sr_mul64(d->x, e->y) - sr_mul64(d->y, e->x)) >> 30);
}

static inline int64_t sr_mesh_dot64(const sr_vec3_t *a, const sr_vec3_t *b)
{
    return sr_mul64(a->x, b->x) + sr_mul64(a->y, b->y) + sr_mul64(a->z, b->z);
}

/* The unit normal of the face v0 v1 v2, normalize((v1 - v0) x (v2 - v0)),
 * in Q2.30; 0 for a face whose cross product is 0. */
static inline int sr_mesh_normal(const sr_vec3_t *e1, const sr_vec3_t *e2, sr_vec3_t *n)
{
    int64_t c[3];
    uint64_t m = 0;
    int i, s = 0;
    sr_vec3_t w;
    c[0] = sr_mul64(e1->y, e2->z) - sr_mul64(e1->z, e2->y);
    c[1] = sr_mul64(e1->z, e2->x) - sr_mul64(e1->x, e2->z);
    c[2] = sr_mul64(e1->x, e2->y) - sr_mul64(e1->y, e2->x);
    for (i = 0; i < 3; i++) {
        uint64_t a = c[i] < 0 ? (uint64_t)0 - (uint64_t)c[i] : (uint64_t)c[i];
        m = a > m ? a : m;
    }
    if (m == 0) {
        return 0;
    }
    while ((m >> s) >= ((uint64_t)1 << 30)) {
        s++;
    }
    w.x = (int32_t)(c[0] >> s);
    w.y = (int32_t)(c[1] >> s);
    w.z = (int32_t)(c[2] >> s);
    return sr_unit_dir(n, &w);
}

/* First t in (0, tmax) where ray meets the face v0 v1 v2 (two_sided: from
 * either side; else only from the front, d.n < 0), its unit normal in *n;
 * else -1. */
static inline sr_fx_t sr_mesh_hit_face(const sr_ray_t *ray, const sr_vec3_t *v0,
                                       const sr_vec3_t *v1, const sr_vec3_t *v2, int two_sided,
                                       sr_fx_t tmax, sr_vec3_t *n)
{
    sr_vec3_t e1, e2, t, p, r;
    int64_t det, u, v;
    sr_unit_t dn;
    int neg;
    e1.x = v1->x - v0->x;
    e1.y = v1->y - v0->y;
    e1.z = v1->z - v0->z;
    e2.x = v2->x - v0->x;
    e2.y = v2->y - v0->y;
    e2.z = v2->z - v0->z;
    sr_mesh_cross_de(&ray->d, &e2, &p);
    det = sr_mesh_dot64(&e1, &p);
    if (det == 0 || (det < 0 && !two_sided)) {
        return -1;
    }
    t.x = ray->o.x - v0->x;
    t.y = ray->o.y - v0->y;
    t.z = ray->o.z - v0->z;
    u = sr_mesh_dot64(&t, &p);
    neg = det < 0;
    if (neg) {
        det = -det;
        u = -u;
    }
    if (u < 0 || u > det) {
        return -1; /* before R: most faces a ray meets in a leaf miss here */
    }
    sr_mesh_cross_de(&ray->d, &e1, &r);
    v = sr_mesh_dot64(&t, &r);
    v = neg ? v : -v;
    if (v < 0 || u > det - v) {
        return -1;
    }
    if (!sr_mesh_normal(&e1, &e2, n)) {
        return -1;
    }
    dn = sr_dot_unit(&ray->d, n);
    if (!two_sided && dn >= 0) {
        return -1; /* det and d.n disagree only for a ray along the face */
    }
    return sr_geom_plane_t(-sr_dot_unit(&t, n), dn, tmax);
}

/* ---- node boxes ------------------------------------------------------- */

/* A ray's constants for the box tests. Most rays take the fast test: the
 * slab ends' t in units of 2^SR_MESH_T_SHIFT raw steps (1/256 scene units)
 * as the high word of (x - o_i) inv_i, inv_i = 2^(62 - 8) / d_i raw =
 * 2^24 / d_i, so that everything after the two multiplies of an axis is
 * 32-bit; that needs |d_i| >= 2^-6 on every axis (|inv_i| <= 2^30, and with
 * |x - o_i| < 2^30 raw every product is below 2^60 and every t below 2^28
 * units). A ray with a smaller component (slow) takes the 64-bit test:
 * slab ends in Q32.32 from inv64_i = 2^46 / d_i raw (1/d_i in Q16.16), an
 * axis with |d_i| < 2^-15 tested as parallel (the origin must be within
 * the slab widened by the most the ray moves along it before tmax). */
#define SR_MESH_T_SHIFT 8
typedef struct {
    int32_t inv[3];   /* fast: 2^54 / d_i raw */
    int32_t inv64[3]; /* slow: 2^46 / d_i raw, 0 on a parallel axis */
    int32_t ad[3];    /* |d_i|, Q2.30 */
    uint8_t slow;     /* 1: some |d_i| < 2^-6 */
} sr_mesh_ray_t;

/* 2^54 / a for 2^24 <= a < 2^31, within 2^-15 relative (the box test's
 * widening of 2^-12 covers it): the seed of sr_div_q's table (2^-9) and one
 * Newton step, which squares the error, instead of sr_div_q's two steps and
 * rounding. With m = a << c in [2^31, 2^32) (1 <= c <= 7) and r ~ 2^62 / m
 * in (2^30, 2^31]: 2^54 / a = r >> (8 - c). */
static inline int32_t sr_mesh_recip(uint32_t a)
{
    int32_t c = sr_clz32(a);
    uint32_t m = a << c, r = (uint32_t)sr_recip_seed[(m >> 24) - 128u] << 15;
    uint32_t t = (uint32_t)(sr_umul64(m, r) >> 32); /* m r / 2^62, ~ 2^30 */
    r = (uint32_t)(sr_umul64(r, 2147483648u - t) >> 30);
    return (int32_t)(r >> (8 - c));
}

static inline void sr_mesh_ray_prepare(const sr_vec3_t *d, sr_mesh_ray_t *mr)
{
    const int32_t dv[3] = {d->x, d->y, d->z};
    int i;
    mr->slow = 0;
    for (i = 0; i < 3; i++) {
        int32_t a = dv[i] < 0 ? -dv[i] : dv[i], v;
        mr->ad[i] = a;
        mr->slow = (uint8_t)(mr->slow | (a < ((int32_t)1 << 24)));
        v = a < ((int32_t)1 << 24) ? 0 : sr_mesh_recip((uint32_t)a);
        mr->inv[i] = dv[i] < 0 ? -v : v;
    }
    if (mr->slow) {
        for (i = 0; i < 3; i++) {
            mr->inv64[i] = mr->ad[i] < ((int32_t)1 << 15) ? 0 : sr_div_q(1, dv[i], 46);
        }
    }
}

/* Raw steps every box is widened by; the t interval is widened by 2^-12 of
 * |t| and 2 units in the fast test (the high word floors, by under a unit,
 * and inv is within 2^-15 relative, sr_mesh_recip), 2^-12 and one step in
 * the slow one (sr_div_q's 1 LSB + 2^-29 on inv64, 2^-15 relative at most
 * for |d_i| >= 2^-15), so neither misses a box the exact ray meets
 * (tests/c/test_mesh_face.c checks it). The widening is monotone, so it is
 * done once on the interval: the same as on every slab end. */
#define SR_MESH_BOX_PAD 4

/* Whether the ray o + t d, 0 <= t < tmax, may meet the box whose corners
 * less the origin are dlo and dhi (lo - o and hi - o, already widened by
 * SR_MESH_BOX_PAD, Q16.16 within 2^30): conservative, never a miss where
 * the exact ray hits. Its entry t (>= 0, rounded down, Q16.16, clamped to
 * tmax) goes to *tin, on a miss too (SR_MESH_BOXES 0 uses it). */
static inline int sr_mesh_slab(const sr_mesh_ray_t *mr, const int32_t dlo[3],
                               const int32_t dhi[3], sr_fx_t tmax, sr_fx_t *tin)
{
    int i;
    if (!mr->slow) {
        int32_t amax = INT32_MIN, bmin = INT32_MAX, t0, t1, lim = tmax >> SR_MESH_T_SHIFT;
        for (i = 0; i < 3; i++) {
            int32_t a = (int32_t)(sr_mul64(dlo[i], mr->inv[i]) >> 32);
            int32_t b = (int32_t)(sr_mul64(dhi[i], mr->inv[i]) >> 32);
            if (a > b) {
                int32_t m = a;
                a = b;
                b = m;
            }
            amax = a > amax ? a : amax;
            bmin = b < bmin ? b : bmin;
        }
        t0 = amax - ((amax < 0 ? -amax : amax) >> 12) - 2; /* |t| < 2^28 */
        t1 = bmin + ((bmin < 0 ? -bmin : bmin) >> 12) + 2;
        t0 = t0 > 0 ? t0 : 0;
        *tin = (t0 < lim ? t0 : lim) << SR_MESH_T_SHIFT;
        return t0 <= lim && (t1 > lim || t0 <= t1);
    } else {
        /* Q32.32: products below 2^61 */
        int64_t t0 = 0, t1 = (int64_t)tmax << 16;
        int ok = 1;
        for (i = 0; i < 3; i++) {
            int64_t a, b;
            if (mr->inv64[i] == 0) {
                /* tmax |d_i| < 2^31 2^-15: the reach fits 32 bits; the
                 * origin must lie within lo - reach .. hi + reach */
                int32_t reach = (int32_t)(sr_mul64(tmax, mr->ad[i]) >> 30) + 1;
                ok &= dlo[i] <= reach && dhi[i] >= -reach;
                continue;
            }
            a = sr_mul64(dlo[i], mr->inv64[i]);
            b = sr_mul64(dhi[i], mr->inv64[i]);
            if (a > b) {
                int64_t m = a;
                a = b;
                b = m;
            }
            a -= ((a < 0 ? -a : a) >> 12) + ((int64_t)1 << 16);
            b += ((b < 0 ? -b : b) >> 12) + ((int64_t)1 << 16);
            t0 = a > t0 ? a : t0;
            t1 = b < t1 ? b : t1;
        }
        *tin = (sr_fx_t)((t0 < ((int64_t)tmax << 16) ? t0 : ((int64_t)tmax << 16)) >> 16);
        return ok && t0 <= t1;
    }
}

/* sr_mesh_slab() for the box lo..hi (Q16.16 scene space, |lo - o| < 2^30). */
static inline int sr_mesh_box_hit(const sr_vec3_t *o, const sr_mesh_ray_t *mr,
                                  const int32_t lo[3], const int32_t hi[3], sr_fx_t tmax,
                                  sr_fx_t *tin)
{
    const int32_t ov[3] = {o->x, o->y, o->z};
    int32_t dlo[3], dhi[3];
    int i;
    for (i = 0; i < 3; i++) {
        dlo[i] = lo[i] - SR_MESH_BOX_PAD - ov[i];
        dhi[i] = hi[i] + SR_MESH_BOX_PAD - ov[i];
    }
    return sr_mesh_slab(mr, dlo, dhi, tmax, tin);
}

/* A test hook, not a knob: with 0 the walk takes every box as hit (each
 * leaf's faces still start from its box's entry), so every face is tested;
 * tests/test_mesh_accuracy.py builds a simulator with it and holds the
 * images equal (the boxes never lose a face). */
#ifndef SR_MESH_BOXES
#define SR_MESH_BOXES 1
#endif

/* ---- the tree walk ---------------------------------------------------- */

/* The little-endian u16 at p (2-aligned in a blob laid out as the
 * compiler writes it, but any alignment works): one load where the compiler
 * says the target is little-endian (memcpy of two bytes becomes a halfword
 * load), else two bytes. */
static inline uint32_t sr_mesh_u16(const uint8_t *p)
{
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && \
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    uint16_t v;
    memcpy(&v, p, sizeof v);
    return v;
#else
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8);
#endif
}

static inline void sr_mesh_vertex(const sr_mesh_t *m, uint32_t i, sr_vec3_t *v)
{
    const uint8_t *p = m->verts + 6u * i;
    v->x = m->base.x + (int32_t)(sr_mesh_u16(p) << m->shift);
    v->y = m->base.y + (int32_t)(sr_mesh_u16(p + 2) << m->shift);
    v->z = m->base.z + (int32_t)(sr_mesh_u16(p + 4) << m->shift);
}

/* Face f's three vertices. */
static inline void sr_mesh_face(const sr_mesh_t *m, uint32_t f, sr_vec3_t v[3])
{
    const uint8_t *q = m->faces + 6u * f;
    sr_mesh_vertex(m, sr_mesh_u16(q), &v[0]);
    sr_mesh_vertex(m, sr_mesh_u16(q + 2), &v[1]);
    sr_mesh_vertex(m, sr_mesh_u16(q + 4), &v[2]);
}

/* Node i's box and its word: index (bits 0-23), count (24-27), axis (28-29). */
static inline uint32_t sr_mesh_node(const sr_mesh_t *m, uint32_t i, int32_t lo[3], int32_t hi[3])
{
    const uint8_t *p = m->nodes + 16u * i;
    const int32_t b[3] = {m->base.x, m->base.y, m->base.z};
    int k;
    for (k = 0; k < 3; k++) {
        lo[k] = b[k] + (int32_t)(sr_mesh_u16(p + 2 * k) << m->shift);
        hi[k] = b[k] + (int32_t)(sr_mesh_u16(p + 6 + 2 * k) << m->shift);
    }
    return sr_mesh_u16(p + 12) | (sr_mesh_u16(p + 14) << 16);
}

/* Steps before a leaf's box entry where the faces' ray starts. */
#define SR_MESH_LEAD 64

#endif
