/*
 * spi_decode.c - the glass of the emulated rp2040-pico: the SPI stream the
 * emulator runner recorded (runner.mjs --spi-log) through the virtual
 * panel decoder (firmware/drivers/sr_vpanel.c), on the host.
 *
 *   spi_decode PANEL ROTATION LOG OUT [W H]
 *
 * LOG records, in order: tag 0x00/0x01 + 1 byte (an 8-bit frame, DC
 * low/high), tag 0x02/0x03 + 2 bytes MSB first (a 16-bit frame), tag
 * 0x80/0x81 (RESET went low/high), tag 0x40 + u16 LE (that many
 * milliseconds passed). OUT gets the glass as the viewer sees it at
 * ROTATION: W x H (default: the whole view) little-endian RGB565 words, row
 * by row. Exit status 0, 1 if the decoder refused the stream (the reason on
 * stderr), 2 on bad arguments or I/O errors.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_vpanel.h"

static uint16_t gram[320u * 320u];

int main(int argc, char **argv)
{
    const sr_vpanel_model_t *m;
    sr_vpanel_t vp;
    FILE *in, *out;
    int c, err = 0;
    unsigned long rot, w = 0, h = 0, y;
    uint16_t row[320];
    if (argc != 5 && argc != 7) {
        fprintf(stderr, "usage: spi_decode PANEL ROTATION LOG OUT [W H]\n");
        return 2;
    }
    m = sr_vpanel_model_find(argv[1]);
    rot = strtoul(argv[2], NULL, 10);
    if (m == NULL || rot > 3u) {
        fprintf(stderr, "spi_decode: unknown panel %s or rotation %s\n", argv[1], argv[2]);
        return 2;
    }
    if (sr_vpanel_init(&vp, m, gram, (uint32_t)(sizeof gram / sizeof gram[0])) != 0) {
        fprintf(stderr, "spi_decode: panel %s does not fit\n", argv[1]);
        return 2;
    }
    in = fopen(argv[3], "rb");
    if (in == NULL) {
        perror(argv[3]);
        return 2;
    }
    while (err == 0 && (c = getc(in)) != EOF) {
        uint8_t b[2];
        int a = getc(in), d = (c == 0x02 || c == 0x03) ? getc(in) : 0;
        if ((c & 0x80) != 0) {
            ungetc(a, in);
            err = sr_vpanel_pin_reset(&vp, (uint8_t)(c & 1));
            continue;
        }
        if (a == EOF || d == EOF) {
            fprintf(stderr, "spi_decode: %s: cut short\n", argv[3]);
            fclose(in);
            return 2;
        }
        if (c == 0x40) {
            int hi = d == 0 ? getc(in) : d;
            if (hi == EOF) {
                fprintf(stderr, "spi_decode: %s: cut short\n", argv[3]);
                fclose(in);
                return 2;
            }
            sr_vpanel_delay(&vp, (uint32_t)a | ((uint32_t)hi << 8));
            continue;
        }
        b[0] = (uint8_t)a;
        b[1] = (uint8_t)d;
        if (c == 0x00) {
            err = sr_vpanel_cmd(&vp, b[0]);
        } else if (c == 0x01) {
            err = sr_vpanel_data(&vp, b, 1);
        } else if (c == 0x03) {
            err = sr_vpanel_data(&vp, b, 2);
        } else {
            fprintf(stderr, "spi_decode: %s: unknown record 0x%02x (16-bit frame with DC low?)\n",
                    argv[3], (unsigned)c);
            fclose(in);
            return 1;
        }
    }
    fclose(in);
    if (err == 0) {
        err = sr_vpanel_sync(&vp);
    }
    if (err != 0) {
        fprintf(stderr, "spi_decode: the panel refused the stream: %s\n", sr_vpanel_strerror(err));
        return 1;
    }
    if (argc == 7) {
        w = strtoul(argv[5], NULL, 10);
        h = strtoul(argv[6], NULL, 10);
    } else {
        w = (rot & 1u) ? m->glass_h : m->glass_w;
        h = (rot & 1u) ? m->glass_w : m->glass_h;
    }
    if (w == 0u || h == 0u || w > 320u || h > 320u) {
        fprintf(stderr, "spi_decode: bad size %lux%lu\n", w, h);
        return 2;
    }
    out = fopen(argv[4], "wb");
    if (out == NULL) {
        perror(argv[4]);
        return 2;
    }
    for (y = 0; y < h; y++) {
        unsigned long x;
        uint8_t le[640];
        if (sr_vpanel_view_line(&vp, (uint8_t)rot, (uint16_t)y, row, (uint16_t)w) != 0) {
            fprintf(stderr, "spi_decode: %lux%lu is outside the glass\n", w, h);
            fclose(out);
            return 2;
        }
        for (x = 0; x < w; x++) {
            le[2u * x] = (uint8_t)(row[x] & 0xFFu);
            le[2u * x + 1u] = (uint8_t)(row[x] >> 8);
        }
        if (fwrite(le, 2u, w, out) != w) {
            perror(argv[4]);
            fclose(out);
            return 2;
        }
    }
    if (fclose(out) != 0) {
        perror(argv[4]);
        return 2;
    }
    return 0;
}
