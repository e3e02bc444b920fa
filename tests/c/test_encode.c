/*
 * test_encode.c - the output stage against the Render spec, exhaustively:
 * sr_encode8 for every Q16.16 value in [-2^16, 2^17) against double, and
 * sr_rgb565 for every 8-bit triple's channels against the spec's integer
 * formula.
 */
#include <math.h>
#include "sr_render.h"
#include "sr_test.h"

int main(void)
{
    int32_t c;
    uint32_t v, bad = 0;
    for (c = -65536; c < 131072; c++) {
        double x = c < 0 ? 0.0 : c > 65536 ? 1.0 : c / 65536.0;
        int want = (int)floor(sqrt(x) * 255.0 + 0.5);
        int got = sr_encode8(c);
        if (got != want) {
            bad++;
            CHECK(got == want, "encode8(%ld) = %d, want %d", (long)c, got, want);
        }
    }
    CHECK(bad == 0, "encode8 exact on all inputs");
    printf("encode8: exact on all %ld inputs\n", (long)(131072 + 65536));
    for (v = 0; v < 256; v++) {
        uint16_t r = sr_rgb565((uint8_t)v, 0, 0), g = sr_rgb565(0, (uint8_t)v, 0),
                 b = sr_rgb565(0, 0, (uint8_t)v);
        CHECK(r >> 11 == (v * 31 + 127) / 255 && (r & 0x7FF) == 0, "r5 of %u", v);
        CHECK(((g >> 5) & 63) == (v * 63 + 127) / 255 && (g & 0xF81F) == 0, "g6 of %u", v);
        CHECK((b & 31) == (v * 31 + 127) / 255 && (b & 0xFFE0) == 0, "b5 of %u", v);
    }
    return sr_test_done("test_encode");
}
