/*
 * sr_fx.c - fixed-point primitives: reciprocal, reciprocal square root,
 * square root, normalisation.
 *
 * Both 1/x and 1/sqrt(x) follow one plan: shift x left until its top bit
 * (or, for the square root, its top bit pair) is set, so that the top 32
 * bits form a mantissa m with mu = m / 2^32 in [0.5, 1) (reciprocal) or
 * [0.25, 1) (rsqrt); take a Q1.15 seed from a table indexed by the top
 * 8 bits (error below 2^-8), then refine with two Newton-Raphson steps that
 * use only multiplies:
 *     reciprocal   r' = r (2 - mu r)
 *     rsqrt        r' = r (3 - mu r^2) / 2
 * Each step squares the relative error (times 1 or 1.5), so two steps take
 * 2^-8 to below 2^-30, where the 32-bit truncations dominate. No division
 * instruction is used, so Cortex-M0 (no divider) runs the same code.
 * Intermediates: m < 2^32 and r in Q2.30 <= 2^31, so every product fits
 * 64 bits unsigned; the bounds are noted where they are tight.
 */
#include <limits.h>
#include "sr_fx.h"
#include "sr_fx_tables.h"

int32_t sr_clz32(uint32_t x)
{
    if (x == 0) {
        return 32;
    }
#if defined(__GNUC__) && UINT_MAX >= 0xFFFFFFFFu
    return (int32_t)__builtin_clz(x);
#elif defined(__GNUC__)
    return (int32_t)__builtin_clzl(x);
#else
    {
        int32_t n = 0;
        if (x <= 0x0000FFFFu) { n += 16; x <<= 16; }
        if (x <= 0x00FFFFFFu) { n += 8; x <<= 8; }
        if (x <= 0x0FFFFFFFu) { n += 4; x <<= 4; }
        if (x <= 0x3FFFFFFFu) { n += 2; x <<= 2; }
        if (x <= 0x7FFFFFFFu) { n += 1; }
        return n;
    }
#endif
}

int32_t sr_clz64(uint64_t x)
{
    uint32_t hi = (uint32_t)(x >> 32);
    return hi ? sr_clz32(hi) : 32 + sr_clz32((uint32_t)x);
}

int sr_fx_mul_split(void)
{
    return SR_MUL_SPLIT;
}

int sr_fx_has_clz(void)
{
    return SR_HAS_CLZ;
}

#if SR_MUL_SPLIT
#if defined(__GNUC__) && defined(__thumb__) && !defined(__thumb2__)
/* Thumb-1 (Cortex-M0/M0+): the same products in 17 instructions, where
 * GCC makes about 30 of the C forms (it masks with two shifts, and carries
 * by compare where adcs does it in one). a = a_h 2^16 + a_l with a_h
 * taken arithmetic for a signed operand and logical for an unsigned one,
 * so each cross product fits 32 bits (|a_l b_h| < 2^31 when b is signed,
 * a_l b_h < 2^32 when it is unsigned) and adds in as its low half << 16
 * into the low word (carry by adcs) and its high half >> 16 (arithmetic
 * when the cross product is signed) into the high word. The QEMU
 * Cortex-M0 test (tests/test_qemu_m0.py) holds every scene bit-identical
 * to the simulator, which uses plain 64-bit products. */
#define SR_MUL_ASM(SHA, SHB, SH1, SH2)                                   \
    ".syntax unified\n\t" /* GCC hands inline asm over in divided syntax */ \
    "uxth %[al], %[a]\n\t"                                               \
    SHA " %[ah], %[a], #16\n\t"                                          \
    "uxth %[a], %[b]\n\t"  /* a: b_l, then the low word */              \
    SHB " %[b], %[b], #16\n\t" /* b: b_h, then the high word */         \
    "movs %[t], %[a]\n\t"                                                \
    "muls %[a], %[al]\n\t" /* a_l b_l */                                 \
    "muls %[al], %[b]\n\t" /* a_l b_h */                                 \
    "muls %[t], %[ah]\n\t" /* b_l a_h */                                 \
    "muls %[b], %[ah]\n\t" /* a_h b_h */                                 \
    "lsls %[ah], %[al], #16\n\t"                                         \
    SH1 " %[al], %[al], #16\n\t"                                         \
    "adds %[a], %[a], %[ah]\n\t"                                         \
    "adcs %[b], %[al]\n\t"                                               \
    "lsls %[ah], %[t], #16\n\t"                                          \
    SH2 " %[t], %[t], #16\n\t"                                           \
    "adds %[a], %[a], %[ah]\n\t"                                         \
    "adcs %[b], %[t]\n\t"                                                \
    ".syntax divided\n\t"
/* a and b come in as the operands and leave as the low and high words
 * (so the functions below return them where they arrived, r0 and r1). */
#define SR_MUL_OPERANDS                                                   \
    : [al] "=&l"(al), [ah] "=&l"(ah), [t] "=&l"(t), [a] "+l"(a), [b] "+l"(b) \
    :                                                                     \
    : "cc"
int64_t sr_mul64_m0(int32_t a, int32_t b)
{
    uint32_t al, ah, t;
    __asm__(SR_MUL_ASM("asrs", "asrs", "asrs", "asrs") SR_MUL_OPERANDS);
    return (int64_t)(((uint64_t)(uint32_t)b << 32) | (uint32_t)a);
}
static inline uint64_t umul64_asm(uint32_t a, uint32_t b)
{
    uint32_t al, ah, t;
    __asm__(SR_MUL_ASM("lsrs", "lsrs", "lsrs", "lsrs") SR_MUL_OPERANDS);
    return ((uint64_t)b << 32) | a;
}
static inline int64_t mul64su_asm(int32_t a, uint32_t b)
{
    uint32_t al, ah, t;
    __asm__(SR_MUL_ASM("asrs", "lsrs", "lsrs", "asrs") SR_MUL_OPERANDS);
    return (int64_t)(((uint64_t)b << 32) | (uint32_t)a);
}
uint64_t sr_umul64_m0(uint32_t a, uint32_t b)
{
    return umul64_asm(a, b);
}
int64_t sr_mul64su_m0(int32_t a, uint32_t b)
{
    return mul64su_asm(a, b);
}
/* this file's own products inline (rsqrt, normalisation, divide) */
#undef sr_umul64
#undef sr_mul64su
#define sr_umul64(a, b) umul64_asm((a), (b))
#define sr_mul64su(a, b) mul64su_asm((a), (b))
#else
int64_t sr_mul64_m0(int32_t a, int32_t b)
{
    return sr_mul64_split(a, b);
}
uint64_t sr_umul64_m0(uint32_t a, uint32_t b)
{
    return sr_umul64_split(a, b);
}
int64_t sr_mul64su_m0(int32_t a, uint32_t b)
{
    return sr_mul64su_split(a, b);
}
#endif
#endif

sr_unit_t sr_pow_unit(sr_unit_t x, uint16_t e)
{
    sr_unit_t r = SR_UNIT_ONE;
    while (e) {
        if (e & 1u) {
            r = sr_mul_unit(r, x);
        }
        e = (uint16_t)(e >> 1);
        if (e) {
            x = sr_mul_unit(x, x);
        }
    }
    return r;
}

/* rsqrt of mu = m / 2^32 in [0.25, 1): R = 2^30 / sqrt(mu), in [2^30, 2^31]. */
static uint32_t rsqrt_mantissa(uint32_t m)
{
    uint32_t s = sr_rsqrt_seed[(m >> 24) - 64u], r = s << 15;
    int32_t i = 0;
#if SR_MUL_SPLIT
    {
        /* the first step's products, r = s 2^15 having a 16-bit factor */
        uint32_t t = sr_mul16_shr(m, s, 17);                /* m r >> 32 */
        uint32_t y = sr_mul16_shr(t, s, 15);                /* t r >> 30 */
        r = sr_mul16_shr(3221225472u - y, s, 16);           /* r (3 - y) >> 31 */
        i = 1;
    }
#endif
    for (; i < 2; i++) {
        uint32_t t = (uint32_t)(sr_umul64(m, r) >> 32);   /* mu r, Q2.30 */
        uint32_t y = (uint32_t)(sr_umul64(t, r) >> 30);   /* mu r^2 ~ 1 */
        r = (uint32_t)(sr_umul64(r, 3221225472u - y) >> 31);
    }
    return r;
}

/* Normalise x (> 0) by an even left shift e into [2^62, 2^64); returns the
 * top 32 bits, sets *half = e / 2. (Without CLZ inlined in each caller,
 * as the clz and shift are where the chip has the instruction.) */
#if defined(__GNUC__) && !SR_HAS_CLZ
__attribute__((always_inline))
#endif
static inline uint32_t rsqrt_normalise(uint64_t x, int32_t *half)
{
#if !SR_HAS_CLZ
    /* No CLZ instruction (Cortex-M0): shift by 32, 16, 8, 4 and 2 while
     * the top bits are clear, which finds e (clz rounded down to even) and
     * the shifted top word together; the library's clz and a variable
     * 64-bit shift took about 40 instructions. */
    uint32_t hi = (uint32_t)(x >> 32), lo = (uint32_t)x;
    int32_t e = 0;
    if (hi == 0) {
        hi = lo;
        lo = 0;
        e = 32;
    }
    if (hi <= 0xFFFFu) {
        hi = hi << 16 | lo >> 16;
        lo <<= 16;
        e += 16;
    }
    if (hi <= 0xFFFFFFu) {
        hi = hi << 8 | lo >> 24;
        lo <<= 8;
        e += 8;
    }
    if (hi <= 0xFFFFFFFu) {
        hi = hi << 4 | lo >> 28;
        lo <<= 4;
        e += 4;
    }
    if (hi <= 0x3FFFFFFFu) {
        hi = hi << 2 | lo >> 30;
        e += 2;
    }
    *half = e >> 1;
    return hi;
#else
    int32_t e = sr_clz64(x) & ~1;
    *half = e >> 1;
    return (uint32_t)((x << e) >> 32);
#endif
}

/* *c = clz(a) for a > 0, returns a << *c: by steps where there is no CLZ
 * instruction (as rsqrt_normalise). */
static uint32_t norm32(uint32_t a, int32_t *c)
{
#if !SR_HAS_CLZ
    int32_t n = 0;
    if (a <= 0xFFFFu) {
        a <<= 16;
        n += 16;
    }
    if (a <= 0xFFFFFFu) {
        a <<= 8;
        n += 8;
    }
    if (a <= 0xFFFFFFFu) {
        a <<= 4;
        n += 4;
    }
    if (a <= 0x3FFFFFFFu) {
        a <<= 2;
        n += 2;
    }
    if (a <= 0x7FFFFFFFu) {
        a <<= 1;
        n += 1;
    }
    *c = n;
    return a;
#else
    *c = sr_clz32(a);
    return a << *c;
#endif
}

uint32_t sr_rsqrt_u64(uint64_t x, int32_t *half_shift)
{
    uint32_t m;
    if (x == 0) {
        *half_shift = 0;
        return 0;
    }
    m = rsqrt_normalise(x, half_shift);
    return rsqrt_mantissa(m);
}

uint32_t sr_sqrt_u64(uint64_t x)
{
    int32_t h;
    uint32_t m, r;
    uint64_t s;
    if (x == 0) {
        return 0;
    }
    m = rsqrt_normalise(x, &h);
    r = rsqrt_mantissa(m);
    /* sqrt(x) = x / sqrt(x) = m * r * 2^-(30 + h); m * r < 2^63. */
    s = sr_umul64(m, r) >> (30 + h);
    if (s > 0xFFFFFFFFu) {
        s = 0xFFFFFFFFu;
    }
    /* The estimate is within a few units; settle on floor(sqrt(x)) (the
     * squares as 32 x 32 products: s <= 2^32 - 1 here). */
    while (sr_umul64((uint32_t)s, (uint32_t)s) > x) {
        s--;
    }
    while (s < 0xFFFFFFFFu && sr_umul64((uint32_t)s + 1u, (uint32_t)s + 1u) <= x) {
        s++;
    }
    return (uint32_t)s;
}

int32_t sr_div_q(int32_t num, int32_t den, int32_t q)
{
    uint32_t an, ad, m, r;
    int32_t c, sh, i;
    uint64_t p;
    int neg = (num < 0) != (den < 0);
    if (num == 0) {
        return 0;
    }
    if (den == 0) {
        return num < 0 ? INT32_MIN : INT32_MAX;
    }
    an = num < 0 ? 0u - (uint32_t)num : (uint32_t)num;
    ad = den < 0 ? 0u - (uint32_t)den : (uint32_t)den;
    m = norm32(ad, &c); /* mu = m / 2^32 in [0.5, 1); ad = mu * 2^(32 - c) */
    r = (uint32_t)sr_recip_seed[(m >> 24) - 128u] << 15;
    i = 0;
#if SR_MUL_SPLIT
    {
        /* the first step's products, as in rsqrt_mantissa */
        uint32_t t = sr_mul16_shr(m, r >> 15, 17);          /* m r >> 32 */
        r = sr_mul16_shr(2147483648u - t, r >> 15, 15);     /* r (2 - t) >> 30 */
        i = 1;
    }
#endif
    for (; i < 2; i++) {
        uint32_t t = (uint32_t)(sr_umul64(m, r) >> 32); /* mu r, Q2.30 */
        r = (uint32_t)(sr_umul64(r, 2147483648u - t) >> 30);
    }
    /* num 2^q / ad = an * r * 2^(q + c - 62); an * r < 2^31 * 2^31. */
    p = sr_umul64(an, r);
    sh = 62 - q - c;
    if (sh > 0) {
        p = (p + ((uint64_t)1 << (sh - 1))) >> sh;
    } else if (sh < 0) {
        if (sh < -32 || p > (UINT64_MAX >> -sh)) {
            return neg ? INT32_MIN : INT32_MAX;
        }
        p <<= -sh;
    }
    if (neg) {
        return p >= (uint64_t)1 << 31 ? INT32_MIN : -(int32_t)p;
    }
    return p > INT32_MAX ? INT32_MAX : (int32_t)p;
}

/* x^2, exactly. Split into 16-bit halves of |x| = a_h 2^16 + a_l, it is
 * a_h^2 2^32 + 2 a_h a_l 2^16 + a_l^2: three products where a general
 * product takes four (Cortex-M0). */
static inline uint64_t square64(int32_t x)
{
#if SR_MUL_SPLIT
    uint32_t a = x < 0 ? 0u - (uint32_t)x : (uint32_t)x;
    uint32_t al = a & 0xFFFFu, ah = a >> 16;
    uint32_t lo = al * al, hi = ah * ah, c = al * ah, t = c << 17;
    lo += t;
    hi += (c >> 15) + (uint32_t)(lo < t);
    return ((uint64_t)hi << 32) | lo;
#else
    return (uint64_t)sr_mul64(x, x);
#endif
}

/* Normalise v into *out; returns 0 for the zero vector, else |v| (as
 * sr_unit_normalize) when want_len, else 1. One function for both entry
 * points (each a tail call), so the render path's stack holds one frame. */
static inline int32_t unit_impl(sr_vec3_t *out, const sr_vec3_t *v, int want_len)
{
    uint64_t s = square64(v->x) + square64(v->y) + square64(v->z);
    int32_t h, sh;
    uint32_t m, r;
    int64_t half;
    uint64_t len;
    if (s == 0) {
        out->x = out->y = out->z = 0;
        return 0;
    }
    m = rsqrt_normalise(s, &h);
    r = rsqrt_mantissa(m);
    /* v_i / |v| in Q2.30 = v_i * r * 2^(h - 32); |v_i| * r < 2^62. */
    if (h >= 1) {
        /* The same numbers with a constant shift (variable 64-bit shifts
         * are slow on Cortex-M): v_i 2^(h-1) is exact, as |v| < 2^(32-h)
         * keeps it below 2^31, and (v_i 2^(h-1) r + 2^30) >> 31 equals
         * (v_i r + 2^(31-h)) >> (32-h). */
        int32_t k = (int32_t)1 << (h - 1);
        out->x = (int32_t)((sr_mul64su(v->x * k, r) + ((int64_t)1 << 30)) >> 31);
        out->y = (int32_t)((sr_mul64su(v->y * k, r) + ((int64_t)1 << 30)) >> 31);
        out->z = (int32_t)((sr_mul64su(v->z * k, r) + ((int64_t)1 << 30)) >> 31);
    } else {
        sh = 32 - h;
        half = (int64_t)1 << (sh - 1);
        out->x = (int32_t)((sr_mul64su(v->x, r) + half) >> sh);
        out->y = (int32_t)((sr_mul64su(v->y, r) + half) >> sh);
        out->z = (int32_t)((sr_mul64su(v->z, r) + half) >> sh);
    }
    if (!want_len) {
        return 1;
    }
    len = sr_umul64(m, r) >> (30 + h);
    return len > INT32_MAX ? INT32_MAX : (int32_t)len;
}

int32_t sr_unit_normalize(sr_vec3_t *out, const sr_vec3_t *v)
{
    return unit_impl(out, v, 1);
}

int sr_unit_dir(sr_vec3_t *out, const sr_vec3_t *v)
{
    return unit_impl(out, v, 0) != 0;
}

void sr_unit_cross(sr_vec3_t *out, const sr_vec3_t *a, const sr_vec3_t *b)
{
    sr_vec3_t o;
    o.x = (int32_t)((sr_mul64(a->y, b->z) - sr_mul64(a->z, b->y)) >> SR_UNIT_SHIFT);
    o.y = (int32_t)((sr_mul64(a->z, b->x) - sr_mul64(a->x, b->z)) >> SR_UNIT_SHIFT);
    o.z = (int32_t)((sr_mul64(a->x, b->y) - sr_mul64(a->y, b->x)) >> SR_UNIT_SHIFT);
    *out = o;
}
