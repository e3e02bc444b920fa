/*
 * sr_encode.h - output encoding (move-only commit).
 */
#ifndef SR_ENCODE_H
#define SR_ENCODE_H

#include <stdint.h>
#include "sr_fx.h"
#include "sr_fx_tables.h"

/* Linear Q16.16 -> 8-bit: encode (sqrt) and round, exactly as the spec's
 * floor(sqrt(c) 255 + 1/2): start from the value of the bucket of 64 that
 * holds c and step up past every threshold <= c (one step or none except
 * in the darkest buckets, where the square root is steep). Every c from
 * ENCODE_TOP = 65280 (the last threshold, tools/gen_fx_tables.py) on
 * encodes to 255, so below it the search ends by 254 without a bound
 * check. tests/c/test_encode.c checks every input. */
#define ENCODE_TOP 65280u
static inline uint8_t encode8(sr_fx_t c)
{
    uint32_t u = (uint32_t)c, v;
    if (u >= ENCODE_TOP) {
        return c < 0 ? 0 : 255; /* (a negative c is a large u) */
    }
    v = sr_encode_start[u >> 6];
    while (sr_encode_threshold[v] <= u) {
        v++;
    }
    return (uint8_t)v;
}

/* n / 255 for 0 <= n < 65536, exactly, without a divide. */
static inline uint32_t div255(uint32_t n)
{
    return (n + 1u + (n >> 8)) >> 8;
}

/* The spec's RGB565 rounding of an 8-bit colour. */
static inline uint16_t rgb565(uint8_t r, uint8_t g, uint8_t b)
{
    uint32_t r5 = div255((uint32_t)r * 31u + 127u);
    uint32_t g6 = div255((uint32_t)g * 63u + 127u);
    uint32_t b5 = div255((uint32_t)b * 31u + 127u);
    return (uint16_t)((r5 << 11) | (g6 << 5) | b5);
}

/* The spec's ordered dither of one 8-bit channel to `max` (31 or 63) at
 * Bayer value m (0..15): min(max, floor(v max / 255 + (m + 1/2) / 16)) =
 * floor((v max 32 + (2m + 1) 255) / 8160), and floor(floor(a / 32) / 255)
 * = floor(a / 8160) lets div255 do it exactly (a / 32 < 8200). */
static inline uint32_t dither_channel(uint32_t v, uint32_t max, uint32_t m)
{
    uint32_t q = div255((v * max * 32u + (2u * m + 1u) * 255u) >> 5);
    return q > max ? max : q;
}

#endif /* SR_ENCODE_H */
