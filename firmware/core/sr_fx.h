/*
 * sr_fx.h - fixed-point scalars and vectors for scanray.
 *
 * Formats (all two's complement, all in int32_t unless stated):
 *   sr_fx_t    Q16.16: geometry (scene space, see SCENE_BLOB.md), ray
 *              parameters t, colours. Range [-32768, 32768), LSB 2^-16.
 *   sr_unit_t  Q2.30: unit vectors (ray directions, normals) and cosines.
 *              Range [-2, 2), LSB 2^-30.
 * 64-bit intermediates are used for products; every function below states
 * its input range, inside which nothing overflows.
 *
 * Measured accuracy (tests/c/test_fx.c checks each bound against double
 * over the whole documented range, edges included):
 *   sr_rsqrt_u64    relative error <= 2^-28
 *   sr_sqrt_u64     exact: floor(sqrt(x))
 *   sr_div_q        |error| <= 1 LSB + 2^-29 x |result| (before saturation)
 *   sr_unit_normalize  each component within 3 LSB (Q2.30) of the exact
 *                   unit vector; the length within 1 LSB + 2^-28 relative
 */
#ifndef SR_FX_H
#define SR_FX_H

#include <stddef.h>
#include <stdint.h>
#include "sr_config.h"

typedef int32_t sr_fx_t;   /* Q16.16 */
typedef int32_t sr_unit_t; /* Q2.30  */

#define SR_FX_SHIFT   16
#define SR_FX_ONE     ((sr_fx_t)65536)
#define SR_UNIT_SHIFT 30
#define SR_UNIT_ONE   ((sr_unit_t)1073741824L)

/* Constant makers for compile-time constants only (they fold at compile
 * time; never pass a run-time value). */
#define SR_FX(v)   ((sr_fx_t)((v) * 65536.0 + ((v) >= 0 ? 0.5 : -0.5)))
#define SR_UNIT(v) ((sr_unit_t)((v) * 1073741824.0 + ((v) >= 0 ? 0.5 : -0.5)))

/* Exact 32 x 32 -> 64-bit products. Cortex-M0 has no long multiply, and
 * GCC calls __aeabi_lmul (a full 64 x 64 product, about 48 instructions)
 * for (int64_t)a * b; with SR_MUL_SPLIT (sr_config.h, on by default for
 * ARMv6-M) the core calls its own 32 x 32 forms, built from four 16 x 16
 * products, instead.
 * Elsewhere each is one smull/umull. The results are the same either way
 * (tests/c/test_fx.c checks the split forms against the plain products).
 * The unsigned form adds the two cross products in 32 bits and carries by
 * compare (what Thumb-1's adds/adcs do best); the signed forms take the
 * unsigned product of the two's-complement bit patterns and subtract, from
 * its high word, b for a < 0 and a for b < 0 (a = A - 2^32 [A >= 2^31]),
 * modulo 2^64. The last conversion of a uint64_t above INT64_MAX to
 * int64_t is modulo 2^64 (implementation-defined; so on every compiler we
 * build with). */
static inline uint64_t sr_umul64_split(uint32_t a, uint32_t b)
{
    uint32_t al = a & 0xFFFFu, ah = a >> 16, bl = b & 0xFFFFu, bh = b >> 16;
    uint32_t lo = al * bl, hi = ah * bh, c1 = al * bh, c2 = ah * bl;
    uint32_t mid = c1 + c2, t;
    hi += (uint32_t)(mid < c1) << 16; /* the cross sum's carry weighs 2^48 */
    t = mid << 16;
    lo += t;
    hi += (mid >> 16) + (uint32_t)(lo < t);
    return ((uint64_t)hi << 32) | lo;
}
static inline int64_t sr_mul64_split(int32_t a, int32_t b)
{
    uint64_t p = sr_umul64_split((uint32_t)a, (uint32_t)b);
    uint32_t hi = (uint32_t)(p >> 32);
    hi -= a < 0 ? (uint32_t)b : 0u;
    hi -= b < 0 ? (uint32_t)a : 0u;
    return (int64_t)(((uint64_t)hi << 32) | (uint32_t)p);
}
static inline int64_t sr_mul64su_split(int32_t a, uint32_t b)
{
    uint64_t p = sr_umul64_split((uint32_t)a, b);
    uint32_t hi = (uint32_t)(p >> 32) - (a < 0 ? b : 0u);
    return (int64_t)(((uint64_t)hi << 32) | (uint32_t)p);
}
/* (x s) >> k modulo 2^32 for a 16-bit s, from two 16 x 16 products: with
 * x s = A 2^16 + B (A = x_h s, B = x_l s), it is A 2^(16-k) + B >> k for
 * k <= 16, and (A + B >> 16) >> (k - 16) for k > 16 (floors nest), where
 * A + B >> 16 = x s >> 16 < 2^32. The seeds of the Newton steps in
 * sr_fx.c are 16-bit numbers times 2^15, so their first step needs
 * nothing longer (tests/c/test_fx.c checks this against 64-bit products). */
static inline uint32_t sr_mul16_shr(uint32_t x, uint32_t s, int k)
{
    uint32_t a = (x >> 16) * s, b = (x & 0xFFFFu) * s;
    return k > 16 ? (a + (b >> 16)) >> (k - 16) : (a << (16 - k)) + (b >> k);
}

/* (a s) >> 30 (floor) for a signed a and 0 <= s < 2^16, from two 16 x 16
 * products: a = a_h 2^16 + a_l (a_h = a >> 16, arithmetic), so a s >> 16
 * = a_h s + (a_l s >> 16) (the first term a multiple of 2^16, the second
 * >= 0), which stays within int32 (|a_h s| <= 2^15 (2^16 - 1)), and the
 * rest of the shift is >> 14. The same number as sr_mul_unit(s, a)
 * (tests/c/test_fx.c checks it). */
static inline int32_t sr_mul16_unit(int32_t a, uint32_t s)
{
    int32_t hi = (a >> 16) * (int32_t)s;
    uint32_t lo = ((uint32_t)a & 0xFFFFu) * s;
    return (hi + (int32_t)(lo >> 16)) >> 14;
}

#if SR_MUL_SPLIT
/* Out of line (sr_fx.c; with GCC on Thumb-1 in inline assembly): inlined
 * everywhere, the 64-bit arithmetic of the split forms makes GCC's Thumb-1
 * code spill (frames of kilobytes). */
int64_t sr_mul64_m0(int32_t a, int32_t b);
uint64_t sr_umul64_m0(uint32_t a, uint32_t b);
int64_t sr_mul64su_m0(int32_t a, uint32_t b);
#define sr_mul64(a, b) sr_mul64_m0((a), (b))
#define sr_umul64(a, b) sr_umul64_m0((a), (b))
#define sr_mul64su(a, b) sr_mul64su_m0((a), (b))
#else
#define sr_mul64(a, b) ((int64_t)(int32_t)(a) * (int32_t)(b))
#define sr_umul64(a, b) ((uint64_t)(uint32_t)(a) * (uint32_t)(b))
#define sr_mul64su(a, b) ((int64_t)(int32_t)(a) * (int64_t)(uint32_t)(b))
#endif

/* 1 when this build forms 64-bit products from 16-bit ones (SR_MUL_SPLIT). */
int sr_fx_mul_split(void);

/* 1 when this build counts leading zeros with the CPU (SR_HAS_CLZ). */
int sr_fx_has_clz(void);

/* A 3-vector. Which format (Q16.16 or Q2.30) it holds is named where used. */
typedef struct {
    int32_t x, y, z;
} sr_vec3_t;

/* a*b for two Q16.16 values, truncated toward minus infinity. The result
 * must fit Q16.16 (caller's range). */
static inline sr_fx_t sr_fx_mul(sr_fx_t a, sr_fx_t b)
{
    return (sr_fx_t)(sr_mul64(a, b) >> SR_FX_SHIFT);
}

/* a (any Q format) times u (Q2.30): result in a's format. */
static inline int32_t sr_mul_unit(int32_t a, sr_unit_t u)
{
    return (int32_t)(sr_mul64(a, u) >> SR_UNIT_SHIFT);
}

/* Dot product of v (any Q format Qm.n, |components| < 2^31) and unit u
 * (Q2.30, |u| <= 1 + 2^-20): result in v's format. */
static inline int32_t sr_dot_unit(const sr_vec3_t *v, const sr_vec3_t *u)
{
    int64_t s = sr_mul64(v->x, u->x) + sr_mul64(v->y, u->y) + sr_mul64(v->z, u->z);
    return (int32_t)(s >> SR_UNIT_SHIFT);
}

/* sum a_i (l_i >> 15) modulo 2^32, for a_i = n_i >> 15 of a Q2.30 vector
 * n and a unit l: n.l in Q2.30 within 2^17.4 LSB for |n| < 2 (the bound
 * and its use: ndl_of, sr_trace.c). Three 32-bit multiplies where a
 * 64-bit product is several (Cortex-M0). */
static inline uint32_t sr_dot_halves(int32_t a0, int32_t a1, int32_t a2, const sr_vec3_t *l)
{
    return (uint32_t)a0 * (uint32_t)(l->x >> 15) + (uint32_t)a1 * (uint32_t)(l->y >> 15) +
           (uint32_t)a2 * (uint32_t)(l->z >> 15);
}

/* Dot product of two Q16.16 vectors whose components are below 2^30 raw
 * (|value| < 16384): exact, in Q32.32. */
static inline int64_t sr_dot_fx64(const sr_vec3_t *a, const sr_vec3_t *b)
{
    return sr_mul64(a->x, b->x) + sr_mul64(a->y, b->y) + sr_mul64(a->z, b->z);
}

/* x^e for x in [0, 1] Q2.30, by squaring: every step a floor of a product
 * of values >= 0, so the result never rises when x falls. */
sr_unit_t sr_pow_unit(sr_unit_t x, uint16_t e);

/* Reciprocal square root of x > 0. Returns R in [2^30, 2^31] and sets
 * *half_shift = e/2, where e is the even left shift that brought x into
 * [2^62, 2^64); then 1/sqrt(x) = R * 2^(e/2 - 62). x = 0 returns 0. */
uint32_t sr_rsqrt_u64(uint64_t x, int32_t *half_shift);

/* floor(sqrt(x)) of a 64-bit integer, exact. Used as Q32.32 -> Q16.16 (or Q4.60 -> Q2.30) square root. */
uint32_t sr_sqrt_u64(uint64_t x);

/* num * 2^q / den, within 1 LSB + 2^-29 relative, saturated to int32.
 * den != 0 (den == 0 returns INT32_MAX or INT32_MIN by num's sign),
 * 0 <= q <= 62. */
int32_t sr_div_q(int32_t num, int32_t den, int32_t q);

/* Normalise v (any common Q format; |components| < 2^31, not all 0) into
 * a Q2.30 unit vector *out. Returns |v| in v's own format (saturated to
 * INT32_MAX), or 0 for the zero vector (then *out is zero too). */
int32_t sr_unit_normalize(sr_vec3_t *out, const sr_vec3_t *v);

/* The direction of sr_unit_normalize (the same *out) without the length:
 * returns 0 for the zero vector, else 1. */
int sr_unit_dir(sr_vec3_t *out, const sr_vec3_t *v);

/* Cross product of two Q2.30 vectors, Q2.30 result (|a|,|b| <= 1). */
void sr_unit_cross(sr_vec3_t *out, const sr_vec3_t *a, const sr_vec3_t *b);

/* Count of leading zero bits; x = 0 gives 32 (64). */
int32_t sr_clz32(uint32_t x);
int32_t sr_clz64(uint64_t x);

/* Shading products with a short factor: the same numbers as sr_fx_mul()
 * and sr_mul_unit(), from two 16 x 16 products where those are formed in
 * software (docs/numerics.md, "Split-multiply shading forms").
 * sr_mul_frac(a, b): a >= 0, 0 <= b <= 1 (colours, weights, kt). */
static inline sr_fx_t sr_mul_frac(sr_fx_t a, sr_fx_t b)
{
#if SR_MUL_SPLIT
    return b >= SR_FX_ONE ? a : (sr_fx_t)sr_mul16_shr((uint32_t)a, (uint32_t)b, 16);
#else
    return sr_fx_mul(a, b);
#endif
}

/* sr_mul_light(a, b): a >= 0 and a light's colour times intensity b >= 0. */
static inline sr_fx_t sr_mul_light(sr_fx_t a, sr_fx_t b)
{
#if SR_MUL_SPLIT
    if (b <= SR_FX_ONE) {
        return sr_mul_frac(a, b);
    }
#endif
    return sr_fx_mul(a, b);
}

/* sr_mul_small(k, u): k u for a Q16.16 k >= 0 (bias, kd, ks), Q2.30 u. */
static inline sr_fx_t sr_mul_small(sr_fx_t k, sr_unit_t u)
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

/* sr_mul_diff(k, u): k u for a Q16.16 k in [-1, 1] and u >= 0. */
static inline sr_fx_t sr_mul_diff(sr_fx_t k, sr_unit_t u)
{
#if SR_MUL_SPLIT
    return k < 0 ? sr_mul_small(-k, -u) : sr_mul_small(k, u);
#else
    return sr_mul_unit(k, u);
#endif
}


/* floor(p inv / 2^32 + a / 2^16) for Q16.16 p, inv > 0 and 0 <= a < 2^17
 * (a checker's position over its cell size, plus its phase). With
 * products in software and inv <= 1 (a cell of size 1 or more: inv has 16
 * bits), p inv = hi 2^16 + lo with hi = (p >> 16) inv and lo = (p &
 * 0xFFFF) inv >= 0, both within 32 bits (|p| < 2^29 raw), and the floors
 * nest: the same number from two short products. */
static inline int64_t sr_mul_floor32(sr_fx_t p, sr_fx_t inv, int32_t a)
{
#if SR_MUL_SPLIT
    if ((uint32_t)inv <= 65536u) {
        int32_t hi = (p >> 16) * inv;
        uint32_t lo = ((uint32_t)p & 0xFFFFu) * (uint32_t)inv;
        return (int64_t)((hi + a + (int32_t)(lo >> 16)) >> 16);
    }
#endif
    return (sr_mul64(p, inv) + ((int64_t)a << 16)) >> 32;
}

/* An axis code of a Q2.30 unit vector n: 0 for a general one; 1, 2, 3 when
 * n is exactly +x, +y, +z (that component 2^30, the others 0), plus
 * SR_AXIS_NEG for -x, -y, -z. */
#define SR_AXIS_NEG 4u

/* v.n, the same number as sr_dot_unit(v, n), for n whose axis code is
 * *axis: with products in software an axis gives v_i 2^30 >> 30 = v_i (or
 * -v_i, modulo 2^32 as sr_dot_unit's conversion) without the three
 * products; with a long multiply the dot product is cheaper than the
 * branch. (The code is read through a pointer, as the callers hold it in
 * the object: GCC then keeps their loops' registers as before.) */
static inline int32_t sr_dot_unit_axis(const sr_vec3_t *v, const sr_vec3_t *n, const uint8_t *axis)
{
#if SR_MUL_SPLIT
    uint32_t c;
    switch (*axis & 3u) {
    case 1u: c = (uint32_t)v->x; break;
    case 2u: c = (uint32_t)v->y; break;
    case 3u: c = (uint32_t)v->z; break;
    default: return sr_dot_unit(v, n);
    }
    return (int32_t)((*axis & SR_AXIS_NEG) ? 0u - c : c);
#else
    (void)axis;
    return sr_dot_unit(v, n);
#endif
}

/* A Q2.30 vector's 16-bit halves n_i >> 15 for repeated sr_dot_halves()
 * with it: with products in software they are formed once
 * (sr_halves_prepare); elsewhere they are shifts at each use, which keeps
 * them out of registers and off the stack. */
typedef struct {
    int32_t a[3];
} sr_halves_t;

static inline void sr_halves_prepare(sr_halves_t *h, const sr_vec3_t *n)
{
#if SR_MUL_SPLIT
    h->a[0] = n->x >> 15;
    h->a[1] = n->y >> 15;
    h->a[2] = n->z >> 15;
#else
    (void)h;
    (void)n;
#endif
}

/* sr_dot_halves(n_x >> 15, n_y >> 15, n_z >> 15, l), h prepared from n. */
static inline uint32_t sr_dot_halves_prepared(const sr_halves_t *h, const sr_vec3_t *n,
                                              const sr_vec3_t *l)
{
#if SR_MUL_SPLIT
    (void)n;
    return sr_dot_halves(h->a[0], h->a[1], h->a[2], l);
#else
    (void)h;
    return sr_dot_halves(n->x >> 15, n->y >> 15, n->z >> 15, l);
#endif
}

/* With products in software, a point o's halves a_i = o_i >> 8 for a
 * 16-bit estimate of o.n (sr_dot_halves(a, n) >> 7; the bound is in
 * docs/numerics.md, "Side sign from 16-bit halves"), written to a and returned,
 * for |o_i| < 2^23; NULL otherwise, and always where a long multiply makes
 * the exact product cheaper than the estimate. */
static inline const int32_t *sr_halves_of_point(const sr_vec3_t *o, int32_t *a)
{
#if SR_MUL_SPLIT
    const uint32_t lim = (uint32_t)1 << 23; /* -2^23 <= o_i < 2^23 */
    if ((uint32_t)o->x + lim >= 2u * lim || (uint32_t)o->y + lim >= 2u * lim ||
        (uint32_t)o->z + lim >= 2u * lim) {
        return NULL;
    }
    a[0] = o->x >> 8;
    a[1] = o->y >> 8;
    a[2] = o->z >> 8;
    return a;
#else
    (void)o;
    (void)a;
    return NULL;
#endif
}

/* 1 when a.b < lim (Q18.46 for a Q2.30 a and a Q16.16 b) is known cheaply:
 * with a long multiply the exact 64-bit dot product decides; with products
 * in software it costs more than what it can save, and this says 0 (the
 * caller then takes its exact path). */
static inline int sr_dot_fx64_cheaply_below(const sr_vec3_t *a, const sr_vec3_t *b, int64_t lim)
{
#if SR_MUL_SPLIT
    (void)a;
    (void)b;
    (void)lim;
    return 0;
#else
    return sr_dot_fx64(a, b) < lim;
#endif
}

#endif /* SR_FX_H */
