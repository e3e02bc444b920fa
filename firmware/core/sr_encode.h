/*
 * sr_encode.h - output encoding per docs/render-spec.md, "Output
 * encoding": linear Q16.16 to 8 bits (gamma 2), RGB565 rounding and the
 * ordered dither, exactly and without a divide. Inline for the row loop;
 * sr_encode.c has the out-of-line forms of sr_render.h.
 */
#ifndef SR_ENCODE_H
#define SR_ENCODE_H

#include <stdint.h>
#include "sr_fx.h"
#include "sr_fx_tables.h"

/* Linear Q16.16 -> 8 bits, floor(sqrt(clamp(c)) 255 + 1/2) exactly, by a
 * table search (docs/numerics.md, "Output arithmetic"; tests/c/test_encode.c
 * checks every input). */
#define ENCODE_TOP 65280u
static inline uint8_t sr_enc8(sr_fx_t c)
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
static inline uint32_t sr_div255(uint32_t n)
{
    return (n + 1u + (n >> 8)) >> 8;
}

/* The spec's RGB565 rounding of an 8-bit colour. */
static inline uint16_t sr_enc565(uint8_t r, uint8_t g, uint8_t b)
{
    uint32_t r5 = sr_div255((uint32_t)r * 31u + 127u);
    uint32_t g6 = sr_div255((uint32_t)g * 63u + 127u);
    uint32_t b5 = sr_div255((uint32_t)b * 31u + 127u);
    return (uint16_t)((r5 << 11) | (g6 << 5) | b5);
}

/* The spec's ordered dither of one 8-bit channel to max (31 or 63) at
 * Bayer value m (0..15), exactly (docs/numerics.md, "Output arithmetic"). */
static inline uint32_t sr_dither_channel(uint32_t v, uint32_t max, uint32_t m)
{
    uint32_t q = sr_div255((v * max * 32u + (2u * m + 1u) * 255u) >> 5);
    return q > max ? max : q;
}

#endif /* SR_ENCODE_H */
