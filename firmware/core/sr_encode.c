/*
 * sr_encode.c - the output encoding (sr_encode.h) for callers outside
 * the row loop.
 */
#include "sr_render.h"
#include "sr_encode.h"

SR_COLD uint8_t sr_encode8(sr_fx_t c)
{
    return sr_enc8(c);
}

uint16_t sr_rgb565_dither(uint8_t r, uint8_t g, uint8_t b, uint16_t x, uint16_t y)
{
    static const uint8_t bayer[4][4] = {{0, 8, 2, 10}, {12, 4, 14, 6}, {3, 11, 1, 9}, {15, 7, 13, 5}};
    uint32_t m = bayer[y & 3u][x & 3u];
    return (uint16_t)((sr_dither_channel(r, 31, m) << 11) | (sr_dither_channel(g, 63, m) << 5) |
                      sr_dither_channel(b, 31, m));
}

SR_COLD uint16_t sr_rgb565(uint8_t r, uint8_t g, uint8_t b)
{
    return sr_enc565(r, g, b);
}
