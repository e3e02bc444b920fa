/*
 * geom_exact.h - double-precision vectors, a seeded random source and the
 * exact intervals of boxes and cylinders, shared by the geometry tests
 * (test_geom.c, test_selfhit.c). Header-only: every function is static.
 */
#ifndef GEOM_EXACT_H
#define GEOM_EXACT_H

#include <math.h>
#include <stdint.h>
#include "sr_geom.h"

#define FX(v) ((int32_t)lround((v) * 65536.0))
#define UN(v) ((int32_t)lround((v) * 1073741824.0))

static uint64_t rng = 0x243F6A8885A308D3u;
static inline double urand(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) / 9007199254740992.0;
}
static inline double range(double lo, double hi) { return lo + (hi - lo) * urand(); }

typedef struct { double x, y, z; } v3;
static inline v3 vadd(v3 a, v3 b) { v3 r = {a.x + b.x, a.y + b.y, a.z + b.z}; return r; }
static inline v3 vsub(v3 a, v3 b) { v3 r = {a.x - b.x, a.y - b.y, a.z - b.z}; return r; }
static inline v3 vmul(v3 a, double s) { v3 r = {a.x * s, a.y * s, a.z * s}; return r; }
static inline v3 cross(v3 a, v3 b)
{
    v3 r = {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
    return r;
}
static inline double dot(v3 a, v3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline v3 unit(v3 a) { return vmul(a, 1.0 / sqrt(dot(a, a))); }
static inline v3 fxv(const sr_vec3_t *v, double one) { v3 r = {v->x / one, v->y / one, v->z / one}; return r; }
static inline void tofx(sr_vec3_t *o, v3 v) { o->x = FX(v.x); o->y = FX(v.y); o->z = FX(v.z); }
static inline void toun(sr_vec3_t *o, v3 v) { o->x = UN(v.x); o->y = UN(v.y); o->z = UN(v.z); }
static inline v3 rand_dir(void)
{
    v3 d;
    do {
        d.x = range(-1, 1); d.y = range(-1, 1); d.z = range(-1, 1);
    } while (dot(d, d) < 0.01 || dot(d, d) > 1);
    return unit(d);
}

/* A random ray towards a point near c (so most rays hit), quantised; the
 * double ray is the quantised one. */
static inline void rand_ray(sr_ray_t *r, v3 c, double spread, v3 *o, v3 *d)
{
    v3 p = {c.x + range(-spread, spread), c.y + range(-spread, spread), c.z + range(-spread, spread)};
    v3 from = vadd(c, vmul(rand_dir(), range(6, 20)));
    tofx(&r->o, from);
    *o = fxv(&r->o, 65536.0);
    toun(&r->d, unit(vsub(p, *o)));
    *d = unit(fxv(&r->d, 1073741824.0));
}

/* Exact interval of a slab set along o + t d; returns 0 on a miss, the
 * axis of each end in *k0, *k1 and the closeness to an edge in *edge. */
static inline int exact_box(v3 c, const v3 e[3], const double h[3], v3 o, v3 d, double *t0, double *t1,
                     int *k0, int *k1, double *edge)
{
    int i;
    *t0 = -1e30;
    *t1 = 1e30;
    for (i = 0; i < 3; i++) {
        double oi = dot(vsub(o, c), e[i]), di = dot(d, e[i]), a, b;
        if (fabs(di) < 1e-12) {
            if (fabs(oi) > h[i]) {
                return 0;
            }
            continue;
        }
        a = (-h[i] - oi) / di;
        b = (h[i] - oi) / di;
        if (a > b) { double x = a; a = b; b = x; }
        if (a > *t0) { *t0 = a; *k0 = i; }
        if (b < *t1) { *t1 = b; *k1 = i; }
    }
    *edge = *t1 - *t0;
    return *t0 <= *t1;
}

/* Exact interval of the capped cylinder (from a along unit w for len,
 * radius rad) along o + t d: the side range [s0, s1] and the cap range
 * [c0, c1] (+-1e30 for an open end), A = |d_perp|^2 and the side's
 * discriminant. Returns 0 when the line misses the side. */
static inline int exact_cylinder(v3 a, v3 w, double len, double rad, v3 o, v3 d, double *s0, double *s1,
                          double *c0, double *c1, double *A, double *disc)
{
    v3 op = vsub(vsub(o, a), vmul(w, dot(vsub(o, a), w)));
    v3 dp = vsub(d, vmul(w, dot(d, w)));
    double B = 2 * dot(op, dp), C = dot(op, op) - rad * rad, ow = dot(vsub(o, a), w), dw = dot(d, w);
    *A = dot(dp, dp);
    *disc = B * B - 4 * *A * C;
    if (*A < 1e-12 || *disc < 0) {
        if (!(*A < 1e-12 && C <= 0)) {
            return 0;
        }
        *s0 = -1e30;
        *s1 = 1e30;
    } else {
        *s0 = (-B - sqrt(*disc)) / (2 * *A);
        *s1 = (-B + sqrt(*disc)) / (2 * *A);
    }
    if (fabs(dw) < 1e-12) {
        *c0 = -1e30;
        *c1 = 1e30;
    } else {
        double ta = -ow / dw, tb = (len - ow) / dw;
        *c0 = dw > 0 ? ta : tb;
        *c1 = dw > 0 ? tb : ta;
    }
    return 1;
}

#endif
