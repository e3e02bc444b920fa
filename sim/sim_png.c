/*
 * sim/sim_png.c - the simulator's PNG output (libpng): an image written row
 * by row from a callback, so a frame is never held whole, and the RGB565 to
 * RGB888 expansion used for what a 16-bit panel shows.
 *
 * The expansion rounds to nearest: r8 = (r5 * 255 + 15) / 31 and
 * g8 = (g6 * 255 + 31) / 63; host/scanray expands frames captured from a
 * device the same way. A PNG is written to PATH.tmp and renamed over PATH,
 * so a failed render leaves no half file and never clobbers a good one.
 */
#include <errno.h>
#include <png.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sim_png.h"

void sim_rgb565_to_rgb888(uint16_t px, uint8_t *out)
{
    uint32_t r5 = (uint32_t)(px >> 11) & 31u, g6 = (uint32_t)(px >> 5) & 63u, b5 = px & 31u;
    out[0] = (uint8_t)((r5 * 255u + 15u) / 31u);
    out[1] = (uint8_t)((g6 * 255u + 31u) / 63u);
    out[2] = (uint8_t)((b5 * 255u + 15u) / 31u);
}

int sim_png_write(const char *path, uint16_t w, uint16_t h, sim_png_row_fn row, void *ctx)
{
    char tmp[4096];
    FILE *f;
    png_structp png;
    png_infop info;
    uint8_t *line;
    uint16_t y;
    volatile int ok = 0;
    /* progress on a terminal only, and only for frames that take a while */
    int progress = isatty(2) && (uint32_t)w * h >= 1024u * 1024u;
    if (strlen(path) + 5 > sizeof tmp) {
        fprintf(stderr, "scanray-sim: %s: path too long\n", path);
        return -1;
    }
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    line = malloc((size_t)w * 3u);
    f = fopen(tmp, "wb");
    if (f == NULL || line == NULL) {
        fprintf(stderr, "scanray-sim: %s: %s\n", path, f == NULL ? strerror(errno) : "out of memory");
        if (f) {
            fclose(f);
        }
        free(line);
        return -1;
    }
    png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    info = png ? png_create_info_struct(png) : NULL;
    if (png && info && setjmp(png_jmpbuf(png)) == 0) {
        png_init_io(png, f);
        png_set_IHDR(png, info, w, h, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                     PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
        png_write_info(png, info);
        for (y = 0; y < h; y++) {
            if (row(ctx, y, line) != 0) {
                break;
            }
            png_write_row(png, line);
            if (progress && (y % 16u == 15u || y + 1u == h)) {
                fprintf(stderr, "\rscanray-sim: %s: line %u of %u", path, y + 1u, h);
            }
        }
        if (progress) {
            fputc('\n', stderr);
        }
        if (y == h) {
            png_write_end(png, NULL);
            ok = 1;
        }
    }
    png_destroy_write_struct(&png, &info);
    free(line);
    if (fclose(f) != 0) {
        ok = 0;
    }
    if (!ok || rename(tmp, path) != 0) {
        fprintf(stderr, "scanray-sim: %s: could not write the PNG\n", path);
        remove(tmp);
        return -1;
    }
    return 0;
}
