/*
 * test_fx.c - the fixed-point primitives against double, over their whole
 * documented input range including the edges: each bound stated in sr_fx.h
 * is asserted here, and the worst error seen is printed.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include "sr_fx.h"
#include "sr_fx_tables.h"
#include "sr_test.h"

static uint64_t rng = 0x9E3779B97F4A7C15u;
static uint64_t next64(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return rng;
}
/* A random 64-bit value with a random number of significant bits. */
static uint64_t rand_bits(int max_bits)
{
    int b = (int)(next64() % (uint64_t)max_bits) + 1;
    uint64_t v = next64();
    return b >= 64 ? v : v & (((uint64_t)1 << b) - 1);
}

static void test_rsqrt(void)
{
    static const uint64_t edges[] = {1, 2, 3, 4, 5, 255, 256, 65535, 65536,
        0xFFFFFFFFu, 0x100000000u, 0x3FFFFFFFFFFFFFFFu, 0x4000000000000000u,
        0xFFFFFFFFFFFFFFFFu, 0xFFFFFFFFFFFFFFFEu, 0x8000000000000000u};
    double worst = 0;
    int i;
    for (i = 0; i < 200000 + (int)(sizeof edges / sizeof edges[0]); i++) {
        uint64_t x = i < (int)(sizeof edges / sizeof edges[0]) ? edges[i] : rand_bits(64);
        int32_t h;
        uint32_t r;
        double exact, got, rel;
        if (x == 0) {
            continue;
        }
        r = sr_rsqrt_u64(x, &h);
        exact = 1.0 / sqrt((double)x);
        got = ldexp((double)r, h - 62);
        rel = fabs(got - exact) / exact;
        if (rel > worst) {
            worst = rel;
        }
        CHECK(r >= (1u << 30) && r <= (1u << 31), "x=%llu r=%u", (unsigned long long)x, r);
    }
    printf("rsqrt_u64: worst relative error %.3g (2^%.1f), bound 2^-28\n", worst, log2(worst));
    CHECK(worst <= ldexp(1, -28), "rsqrt worst %g", worst);
}

static void test_sqrt(void)
{
    uint32_t worst = 0;
    int i;
    for (i = 0; i < 300000; i++) {
        uint64_t x = i < 70000 ? (uint64_t)i : (i & 1 ? rand_bits(64) : 0xFFFFFFFFFFFFFFFFu - (uint64_t)i);
        uint32_t s = sr_sqrt_u64(x);
        /* exact floor: s^2 <= x < (s+1)^2, computed without double */
        int ok = (uint64_t)s * s <= x && (s == 0xFFFFFFFFu || ((uint64_t)s + 1) * ((uint64_t)s + 1) > x);
        CHECK(ok, "sqrt(%llu) = %u is not the floor", (unsigned long long)x, s);
        if (!ok) {
            worst = 1;
        }
    }
    printf("sqrt_u64: exact floor on all %d inputs (bound: exact)\n", i);
    CHECK(worst == 0, "sqrt");
}

static void test_div(void)
{
    double worst = 0;
    int i, q;
    static const int32_t edges[] = {1, -1, 2, 3, 0x7FFFFFFF, -0x7FFFFFFF - 1, 65536, -65536, 12345678};
    for (q = 0; q <= 62; q += 2) {
        for (i = 0; i < 20000; i++) {
            int32_t n = i < 9 ? edges[i] : (int32_t)(uint32_t)rand_bits(32);
            int32_t d = i < 81 ? edges[i % 9] : (int32_t)(uint32_t)rand_bits(32);
            double exact, err;
            int32_t got;
            if (d == 0) {
                continue;
            }
            got = sr_div_q(n, d, q);
            exact = ldexp((double)n, q) / (double)d;
            if (exact >= 2147483647.0 || exact <= -2147483648.0) {
                CHECK(got == (exact > 0 ? INT32_MAX : INT32_MIN), "saturate %d/%d q%d", n, d, q);
                continue;
            }
            /* bound: 1 LSB + 2^-29 of the result */
            err = fabs((double)got - exact) / (1.0 + fabs(exact) * ldexp(1, -29));
            if (err > worst) {
                worst = err;
            }
            CHECK(err <= 1.0, "div %d/%d q%d = %d, exact %.3f", n, d, q, got, exact);
        }
    }
    printf("div_q: worst error %.3f of the bound (1 LSB + 2^-29 relative)\n", worst);
    CHECK(sr_div_q(5, 0, 16) == INT32_MAX && sr_div_q(-5, 0, 16) == INT32_MIN, "div by 0");
    CHECK(sr_div_q(0, 7, 30) == 0, "0/x");
}

static void test_normalize(void)
{
    double worst = 0, worst_len = 0;
    int i;
    for (i = 0; i < 200000; i++) {
        sr_vec3_t v, u;
        double n, e;
        int32_t len;
        int bits = 1 + (int)(next64() % 31);
        uint32_t mask = bits >= 31 ? 0x7FFFFFFFu : ((1u << bits) - 1);
        v.x = (int32_t)(next64() & mask) * (next64() & 1 ? -1 : 1);
        v.y = (int32_t)(next64() & mask) * (next64() & 1 ? -1 : 1);
        v.z = (int32_t)(next64() & mask) * (next64() & 1 ? -1 : 1);
        if (i == 0) { v.x = INT32_MIN + 1; v.y = INT32_MIN + 1; v.z = INT32_MIN + 1; }
        if (i == 1) { v.x = 1; v.y = 0; v.z = 0; }
        if (i == 2) { v.x = 0x7FFFFFFF; v.y = 0; v.z = 0; }
        len = sr_unit_normalize(&u, &v);
        n = sqrt((double)v.x * v.x + (double)v.y * v.y + (double)v.z * v.z);
        if (n == 0) {
            CHECK(len == 0 && u.x == 0 && u.y == 0 && u.z == 0, "zero vector");
            continue;
        }
        e = fabs(u.x - v.x / n * 1073741824.0);
        e = fmax(e, fabs(u.y - v.y / n * 1073741824.0));
        e = fmax(e, fabs(u.z - v.z / n * 1073741824.0));
        if (e > worst) {
            worst = e;
        }
        CHECK(e <= 3.0, "normalize (%d,%d,%d) error %.2f LSB", v.x, v.y, v.z, e);
        e = fabs((double)len - (n > 2147483647.0 ? 2147483647.0 : n));
        if (n <= 2147483647.0) {
            double bound = 1.0 + n * ldexp(1, -28);
            if (e / bound > worst_len) {
                worst_len = e / bound;
            }
            CHECK(e <= bound, "length of (%d,%d,%d): %d vs %.3f", v.x, v.y, v.z, len, n);
        } else {
            CHECK(len == INT32_MAX, "length saturates");
        }
    }
    printf("unit_normalize: worst component error %.2f LSB (bound 3), length within %.2f of its bound\n",
           worst, worst_len);
}

static void test_clz(void)
{
    int i;
    CHECK(sr_clz32(0) == 32 && sr_clz64(0) == 64, "clz 0");
    for (i = 0; i < 32; i++) {
        CHECK(sr_clz32(1u << i) == 31 - i, "clz32 bit %d", i);
        CHECK(sr_clz32((1u << i) | 1u) == 31 - i, "clz32 bit %d|1", i);
    }
    for (i = 0; i < 64; i++) {
        CHECK(sr_clz64((uint64_t)1 << i) == 63 - i, "clz64 bit %d", i);
    }
}

static void test_mul_makers(void)
{
    CHECK(sr_fx_mul(SR_FX(1.5), SR_FX(-2)) == SR_FX(-3), "mul");
    CHECK(SR_FX(1.5) == 98304 && SR_FX(-0.5) == -32768 && SR_UNIT(1) == SR_UNIT_ONE, "makers");
}

/* sr_dot_halves against the exact dot product: within 2^17.4 LSB for |n|
 * < 2 and a normalised l (the bound ndl_of in sr_render.c rests on), so
 * beyond +-2^18 its sign is the exact ndl's. Random directions and
 * lengths, and the axes at the longest n. */
static void test_dot_halves(void)
{
    double worst = 0;
    int i;
    for (i = 0; i < 400000; i++) {
        sr_vec3_t n, l, v;
        double x, y, z, len, scale, exact, err;
        int32_t g, ndl;
        if (i < 6) {
            /* n = 2^31 - 1 along an axis, l the same axis either way */
            int32_t u = i < 3 ? SR_UNIT_ONE : -SR_UNIT_ONE;
            n.x = i % 3 == 0 ? INT32_MAX : 0;
            n.y = i % 3 == 1 ? INT32_MAX : 0;
            n.z = i % 3 == 2 ? INT32_MAX : 0;
            l.x = i % 3 == 0 ? u : 0;
            l.y = i % 3 == 1 ? u : 0;
            l.z = i % 3 == 2 ? u : 0;
        } else {
            do {
                x = (double)(int32_t)(uint32_t)next64();
                y = (double)(int32_t)(uint32_t)next64();
                z = (double)(int32_t)(uint32_t)next64();
                len = sqrt(x * x + y * y + z * z);
            } while (len < 1e6);
            scale = (i & 1 ? 1.0 + (double)(next64() % 1000) / 1e5 : (double)(next64() % 1999) / 1e3) *
                    1073741824.0 / len;
            n.x = (int32_t)(x * scale);
            n.y = (int32_t)(y * scale);
            n.z = (int32_t)(z * scale);
            v.x = (int32_t)(uint32_t)next64() >> (next64() % 20);
            v.y = (int32_t)(uint32_t)next64() >> (next64() % 20);
            v.z = (int32_t)(uint32_t)next64() >> (next64() % 20);
            if (sr_unit_normalize(&l, &v) == 0) {
                continue;
            }
        }
        g = (int32_t)sr_dot_halves(n.x >> 15, n.y >> 15, n.z >> 15, &l);
        exact = ((double)n.x * l.x + (double)n.y * l.y + (double)n.z * l.z) / 1073741824.0;
        err = fabs((double)g - exact);
        worst = err > worst ? err : worst;
        CHECK(err < 173000.0, "dot_halves %ld off by %.0f LSB (bound 2^17.4)", (long)g, err);
        ndl = sr_dot_unit(&n, &l);
        if (g > (1 << 18) || g < -(1 << 18)) {
            CHECK((g > 0) == (ndl > 0), "dot_halves sign %ld vs ndl %ld", (long)g, (long)ndl);
        }
    }
    printf("dot_halves: worst %.0f LSB (2^%.2f; bound 2^17.4)\n", worst, log2(worst));
}

/* side_skip's halves (sr_render.c, Cortex-M0): for an origin o within
 * +-2^23 (raw) and a unit n, sr_dot_halves of a_i = o_i >> 8 and n, >> 7,
 * is within 2^10.3 + 1 of floor(o.n) in Q16.16 (sr_dot_unit), so k - it
 * beyond +-2^11 has the sign of k - o.n; k is drawn near o.n to meet
 * that edge. */
static void test_side_halves(void)
{
    double worst = 0;
    int i;
    for (i = 0; i < 400000; i++) {
        sr_vec3_t o, n, v;
        int32_t dot, approx, k, num, num_fast;
        o.x = (int32_t)((int64_t)(next64() % 16777216u) - 8388608) >> (next64() % 12);
        o.y = (int32_t)((int64_t)(next64() % 16777216u) - 8388608) >> (next64() % 12);
        o.z = (int32_t)((int64_t)(next64() % 16777216u) - 8388608) >> (next64() % 12);
        v.x = (int32_t)(uint32_t)next64() >> (next64() % 20);
        v.y = (int32_t)(uint32_t)next64() >> (next64() % 20);
        v.z = (int32_t)(uint32_t)next64() >> (next64() % 20);
        if (sr_unit_normalize(&n, &v) == 0) {
            continue;
        }
        dot = sr_dot_unit(&o, &n);
        approx = (int32_t)sr_dot_halves(o.x >> 8, o.y >> 8, o.z >> 8, &n) >> 7;
        worst = fabs((double)approx - dot) > worst ? fabs((double)approx - dot) : worst;
        CHECK(fabs((double)approx - dot) < 1262.0, "side halves %ld vs %ld (bound 2^10.3 + 1)",
              (long)approx, (long)dot);
        k = dot + (int32_t)(next64() % 8193u) - 4096;
        num = k - dot;
        num_fast = k - approx;
        if (num_fast > 2048 || num_fast < -2048) {
            CHECK((num_fast > 0) == (num > 0) && num != 0, "side halves sign %ld vs %ld",
                  (long)num_fast, (long)num);
        }
    }
    printf("side halves: worst %.0f (2^%.2f; bound 2^10.3 + 1)\n", worst, log2(worst));
}

/* The 16 x 16 split products (SR_MUL_SPLIT, Cortex-M0) against the plain
 * 64-bit ones, at the edges and on random operands. */
static void test_mul_split(void)
{
    static const uint32_t edges[] = {0, 1, 2, 0xFFFFu, 0x10000u, 0x7FFFFFFFu, 0x80000000u,
                                     0x80000001u, 0xFFFF0000u, 0xFFFFFFFFu, 0x12345678u};
    int i, j, bad = 0;
    int ne = (int)(sizeof edges / sizeof edges[0]);
    for (i = 0; i < 300000; i++) {
        uint32_t a = i < ne * ne ? edges[i / ne] : (uint32_t)next64();
        uint32_t b = i < ne * ne ? edges[i % ne] : (uint32_t)next64();
        int32_t sa = (int32_t)a, sb = (int32_t)b;
        if (i >= ne * ne && (i & 3) == 1) {
            a >>= (next64() % 32);
            sa = (int32_t)(next64() & 1 ? a : ~a);
        }
        bad += sr_umul64_split(a, b) != (uint64_t)a * b;
        bad += sr_mul64_split(sa, sb) != (int64_t)sa * sb;
        bad += sr_mul64su_split(sa, b) != (int64_t)sa * (int64_t)b;
    }
    for (j = 0; j < 3; j++) {
        CHECK(bad == 0, "split products: %d mismatches", bad);
    }
}

/* sr_mul16_shr (the first Newton step's products on Cortex-M0) against
 * 64-bit products, for every seed of both tables and k = 15, 16, 17. */
static void test_mul16_shr(void)
{
    static const uint32_t edges[] = {0, 1, 0xFFFFu, 0x10000u, 0x3FFFFFFFu, 0x40000000u,
                                     0x7FFFFFFFu, 0x80000000u, 0xFFFF0000u, 0xFFFFFFFFu};
    int i, j, k, bad = 0;
    for (j = 0; j < 192 + 128; j++) {
        uint32_t s = j < 192 ? sr_rsqrt_seed[j] : sr_recip_seed[j - 192];
        for (i = 0; i < 2000; i++) {
            uint32_t x = i < 10 ? edges[i] : (uint32_t)next64();
            for (k = 15; k <= 17; k++) {
                bad += sr_mul16_shr(x, s, k) != (uint32_t)(((uint64_t)x * s) >> k);
            }
        }
    }
    CHECK(bad == 0, "sr_mul16_shr: %d mismatches", bad);
    for (i = 0, bad = 0; i < 400000; i++) {
        int32_t a = i < 10 ? (int32_t)edges[i] : (int32_t)next64();
        uint32_t s = i < 100 ? edges[i % 4] & 0xFFFFu : (uint32_t)next64() & 0xFFFFu;
        if ((i & 7) == 3) {
            a >>= next64() % 31; /* small values too */
        }
        bad += sr_mul16_unit(a, s) != (int32_t)(((int64_t)a * (int64_t)s) >> 30);
    }
    CHECK(bad == 0, "sr_mul16_unit: %d mismatches", bad);
}

/* A digest of the Newton-step results over 2^20 inputs (every magnitude),
 * printed: tests/test_split_products.py runs this program built with and
 * without SR_MUL_SPLIT, whose Cortex-M0 paths (16-bit first steps, shifts
 * by steps where there is no CLZ) must give the same numbers. */
static void print_digest(void)
{
    uint32_t h = 2166136261u;
    uint64_t st = 0x2545F4914F6CDD1Du;
    int i;
    for (i = 0; i < (1 << 20); i++) {
        uint64_t x;
        int32_t sh, n, d;
        sr_vec3_t v, u;
        st ^= st << 13;
        st ^= st >> 7;
        st ^= st << 17;
        x = st >> (st % 64u);
        h = (h ^ sr_rsqrt_u64(x, &sh)) * 16777619u;
        h = (h ^ (uint32_t)sh) * 16777619u;
        h = (h ^ sr_sqrt_u64(x)) * 16777619u;
        n = (int32_t)(uint32_t)(st >> 32);
        d = (int32_t)((uint32_t)st >> (uint32_t)(i % 32));
        h = (h ^ (uint32_t)sr_div_q(n, d, i % 40)) * 16777619u;
        v.x = n >> (i % 17);
        v.y = d >> (i % 13);
        v.z = (int32_t)(uint32_t)x >> (i % 23);
        h = (h ^ (uint32_t)sr_unit_normalize(&u, &v)) * 16777619u;
        h = (h ^ (uint32_t)u.x ^ ((uint32_t)u.y << 1) ^ ((uint32_t)u.z << 2)) * 16777619u;
    }
    printf("fx digest: %08lx (SR_MUL_SPLIT=%d)\n", (unsigned long)h, sr_fx_mul_split());
}

int main(void)
{
    print_digest();
    test_mul_split();
    test_mul16_shr();
    test_clz();
    test_mul_makers();
    test_dot_halves();
    test_side_halves();
    test_rsqrt();
    test_sqrt();
    test_div();
    test_normalize();
    return sr_test_done("test_fx");
}
