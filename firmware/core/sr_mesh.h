/*
 * sr_mesh.h - a mesh face hit by a ray, on vertices decoded from the blob
 * (docs/numerics.md, "Meshes", argues every range).
 *
 * A face stores no plane (its Q2.30 normal alone would be 12 bytes), so the
 * test works from the three vertices. Ranges: vertices within +-64 scene
 * units (2^22 raw), so edges are below 2^23 raw; ray origins within +-8192
 * (SR_FAR), so a vertex less the origin, a = v - o, is below 2^30 raw.
 *
 * Inside, watertight: the ray is taken along the axis kz of its largest
 * component, and each vertex sheared onto the plane across it, A = (a_kx -
 * Sx a_kz, a_ky - Sy a_kz) / 2 with Sx = d_kx/d_kz, Sy = d_ky/d_kz (|S| <=
 * 1), so |A| < 2^30 raw. The ray passes the edge from P to Q on the
 * side given by the sign of E(P, Q) = Qx Py - Qy Px, exact in 64 bits
 * (|E| < 2^61): the face is hit when E(B, C), E(C, A) and E(A, B) have one
 * sign (0 counts as inside, as the spec's edges do) and their sum, the
 * face's projected area, is not 0. Two faces that share an edge compute
 * E of it from the same sheared vertices in opposite order, so exactly
 * opposite values: a ray cannot slip between them (the test of the spec's
 * edge rule in any rounded form can). The shear's rounding moves the ray
 * by about a step at each vertex, whatever its distance. The sum is
 * positive exactly when d.n < 0 (the front of the face).
 *
 * Distance: only for a face found inside, t comes from the plane, as for
 * triangles of their own: n = normalize(e1 x e2), the cross product in 64
 * bits (below 2^47) shifted down to 30 bits (a direction does not care
 * about scale), then t = (a0.n) / (d.n).
 */
#ifndef SR_MESH_H
#define SR_MESH_H

#include <stdint.h>
#include <string.h>
#include "sr_fx.h"
#include "sr_fx_tables.h"
#include "sr_geom.h"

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
    /* the shift that brings m (below 2^47) under 2^30: its bit length - 30 */
    {
        uint32_t hi = (uint32_t)(m >> 32), lo = (uint32_t)m;
        int bits = hi != 0 ? 64 - (int)sr_clz32(hi) : lo != 0 ? 32 - (int)sr_clz32(lo) : 0;
        s = bits > 30 ? bits - 30 : 0;
    }
    w.x = (int32_t)(c[0] >> s);
    w.y = (int32_t)(c[1] >> s);
    w.z = (int32_t)(c[2] >> s);
    return sr_unit_dir(n, &w);
}

/* 1 / mu for mu = a / 2^(32 - c) in [1/2, 1), c = clz(a) (a > 0): r ~
 * 2^30 / mu in (2^30, 2^31], from the seed table of sr_div_q (2^-9) and two
 * Newton steps, each of which squares the error: within 2^-29 relative. */
static inline uint32_t sr_mesh_recip_r(uint32_t a, int32_t *c)
{
    uint32_t m, r, t;
    *c = sr_clz32(a);
    m = a << *c;
    r = (uint32_t)sr_recip_seed[(m >> 24) - 128u] << 15;
    t = (uint32_t)(sr_umul64(m, r) >> 32); /* m r / 2^62, ~ 2^30 */
    r = (uint32_t)(sr_umul64(r, 2147483648u - t) >> 30);
    t = (uint32_t)(sr_umul64(m, r) >> 32);
    return (uint32_t)(sr_umul64(r, 2147483648u - t) >> 30);
}

/* A ray's constants for the face test: the axes (kz the largest |d_k|;
 * kx, ky the next two in cyclic order, swapped when d_kz < 0 so the
 * projected area's sign is the front's) and the shear Sx, Sy in Q0.31. */
typedef struct {
    uint8_t kx, ky, kz;
    int32_t sx, sy;
    const sr_vec3_t *d;
} sr_mesh_shear_t;

/* S = d_k / d_kz in Q0.31 (the high word of its product with a Q16.16
 * coordinate is S z / 2): d_k r 2^(c - 31) for r, c of |d_kz| (1 <= c <= 2
 * as |d_kz| >= 3^-1/2), saturated at S = +-1 (the same for every vertex of
 * the ray, which is all the test needs). */
static inline int32_t sr_mesh_half_shear(int32_t dk, int32_t dkz, uint32_t r, int32_t c)
{
    int64_t q = (sr_mul64(dk, (int32_t)(r >> 1)) >> (30 - c));
    q = dkz < 0 ? -q : q;
    return q > INT32_MAX ? INT32_MAX : q < -INT32_MAX ? -INT32_MAX : (int32_t)q;
}

static inline void sr_mesh_shear_prepare(const sr_vec3_t *d, sr_mesh_shear_t *sh)
{
    const int32_t dv[3] = {d->x, d->y, d->z};
    int32_t ax = dv[0] < 0 ? -dv[0] : dv[0], ay = dv[1] < 0 ? -dv[1] : dv[1];
    int32_t az = dv[2] < 0 ? -dv[2] : dv[2], c;
    uint8_t kz = (uint8_t)(ax >= ay && ax >= az ? 0 : ay >= az ? 1 : 2), t;
    uint32_t r = sr_mesh_recip_r((uint32_t)(kz == 0 ? ax : kz == 1 ? ay : az), &c);
    sh->kz = kz;
    sh->kx = (uint8_t)((kz + 1u) % 3u);
    sh->ky = (uint8_t)((kz + 2u) % 3u);
    if (dv[kz] < 0) {
        t = sh->kx;
        sh->kx = sh->ky;
        sh->ky = t;
    }
    sh->sx = sr_mesh_half_shear(dv[sh->kx], dv[kz], r, c);
    sh->sy = sr_mesh_half_shear(dv[sh->ky], dv[kz], r, c);
    sh->d = d;
}

/* Vertex a (less the ray's origin) sheared, halved: a_kx / 2 - (Sx / 2)
 * a_kz and a_ky / 2 - (Sy / 2) a_kz, (S / 2) z the high word of S z with S
 * in Q0.31; below 2^30 (|a| < 2^30, |S| <= 1). Rounding does not
 * matter here, only that a vertex always comes out the same. */
#define SR_MESH_SHEAR(sh, a, x, y)                                                          \
    do {                                                                                   \
        int32_t z_ = (a)[(sh)->kz];                                                        \
        (x) = ((a)[(sh)->kx] >> 1) - (int32_t)(sr_mul64((sh)->sx, z_) >> 32);              \
        (y) = ((a)[(sh)->ky] >> 1) - (int32_t)(sr_mul64((sh)->sy, z_) >> 32);              \
    } while (0)

/* The face whose vertices less the ray's origin are a0, a1, a2 (Q16.16,
 * each component below 2^30): t in (0, tmax) of the ray's hit (two_sided:
 * from either side; else only from the front, d.n < 0) and the face's unit
 * normal in *n; else -1. */
static inline sr_fx_t sr_mesh_face_test(const sr_mesh_shear_t *sh, const int32_t a0[3],
                                        const int32_t a1[3], const int32_t a2[3], int two_sided,
                                        sr_fx_t tmax, sr_vec3_t *n)
{
    int32_t bx, by, cx, cy, ax, ay;
    int64_t u, v, w, det;
    sr_vec3_t e1, e2, na;
    sr_unit_t dn;
    /* E(B, C) first, then E(C, A), E(A, B), each rejecting as soon as the
     * signs disagree (or, one-sided, one is negative) */
    SR_MESH_SHEAR(sh, a1, bx, by);
    SR_MESH_SHEAR(sh, a2, cx, cy);
    u = sr_mul64(cx, by) - sr_mul64(cy, bx);
    if (u < 0 && !two_sided) {
        return -1;
    }
    SR_MESH_SHEAR(sh, a0, ax, ay);
    v = sr_mul64(ax, cy) - sr_mul64(ay, cx);
    if ((v < 0 && (u > 0 || !two_sided)) || (v > 0 && u < 0)) {
        return -1;
    }
    w = sr_mul64(bx, ay) - sr_mul64(by, ax);
    if ((u < 0 || v < 0 || w < 0) && (u > 0 || v > 0 || w > 0)) {
        return -1;
    }
    det = u + v + w;
    if (det == 0 || (det < 0 && !two_sided)) {
        return -1;
    }
    e1.x = a1[0] - a0[0];
    e1.y = a1[1] - a0[1];
    e1.z = a1[2] - a0[2];
    e2.x = a2[0] - a0[0];
    e2.y = a2[1] - a0[1];
    e2.z = a2[2] - a0[2];
    if (!sr_mesh_normal(&e1, &e2, n)) {
        return -1;
    }
    dn = sr_dot_unit(sh->d, n);
    if (!two_sided && dn >= 0) {
        return -1; /* the area's sign and d.n disagree only along the face */
    }
    na.x = a0[0];
    na.y = a0[1];
    na.z = a0[2];
    return sr_geom_plane_t(sr_dot_unit(&na, n), dn, tmax);
}

/* First t in (0, tmax) where ray meets the face v0 v1 v2 (two_sided: from
 * either side; else only from the front, d.n < 0), its unit normal in *n;
 * else -1 (sr_mesh_face_test with the ray's constants made here). */
static inline sr_fx_t sr_mesh_hit_face(const sr_ray_t *ray, const sr_vec3_t *v0,
                                       const sr_vec3_t *v1, const sr_vec3_t *v2, int two_sided,
                                       sr_fx_t tmax, sr_vec3_t *n)
{
    sr_mesh_shear_t sh;
    const sr_vec3_t *v[3] = {v0, v1, v2};
    int32_t a[3][3];
    int i;
    sr_mesh_shear_prepare(&ray->d, &sh);
    for (i = 0; i < 3; i++) {
        a[i][0] = v[i]->x - ray->o.x;
        a[i][1] = v[i]->y - ray->o.y;
        a[i][2] = v[i]->z - ray->o.z;
    }
    return sr_mesh_face_test(&sh, a[0], a[1], a[2], two_sided, tmax, n);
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

/* A test hook, not a knob: with 0 the walk takes every box as hit, so
 * every face is tested;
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

#endif
