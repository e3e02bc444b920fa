/*
 * test_link_app.c - the device command loop (firmware/app/sr_app.c) over an
 * in-memory transport and fake panels, in C, without the simulator.
 *
 * Each request is encoded with the link codec, fed to sr_app_poll(), and
 * every byte the app writes is decoded again (a damaged frame from the
 * device is itself a failure). Checked: HELLO reports the knobs the app was
 * built with (so `make test-app-knobs` rebuilds this file with other
 * -DSR_APP_* values and EXPECT_* to prove their spelling); CAPTURE rows
 * equal sr_render_line_rgb565() of the same scene, packed as asked; RENDER
 * drives the panel seam in order with the two line buffers alternating;
 * a glass panel's rows are what CAPTURE streams, raw or run-length coded; CAMERA's binary32 to
 * Q16.16 conversion at several scene scales (scale_log2 -20 .. +10: a
 * kilometre and a millimetre scene), its rounding and its range checks;
 * a bad upload leaves the old scene; a failing write closes the loop.
 * CAPTURE with SHOW, on a fake panel as strict as the real driver (begin
 * refused while a frame is open, rows only in order from 0): a capture cut
 * off by a closed link leaves the panel idle for the next RENDER, a
 * capture of rows y0.. (a host asking again) still draws the whole frame
 * from row 0, and a panel error during SHOW is reported and the frame
 * ended.
 * Frames serve the link between rows: HELLO, PING and STATS sent behind a
 * CAPTURE or RENDER are answered while its rows still come (STATS then
 * describes the frame before), a resend of the request being served is
 * dropped, any other request cuts the frame short (INTERRUPTED to the
 * first, the second served in full and right), damaged bytes mid-frame are
 * NAKed while the frame goes on; the boot frame (sr_app_run) is drawn,
 * answers HELLO on the way and is cut short by an upload.
 * Progressive frames: sr_app_row_after/sr_app_row_span visit every row
 * once in pass order for many heights; a RENDER of a progressive scene on
 * a panel with rows() calls it once per row in that order with those
 * spans (a line_fn hook counts each row traced once), the same rays, the
 * plain glass at the end, PROGRESS at every pass end, STATS pass-1 ticks;
 * a streaming CAPTURE and a panel without rows() stay plain; GLASS_NOW
 * streams the glass without drawing.
 * Adaptive sampling and progressive display: HELLO's feature bits, the
 * scene's DISPLAY flags on RENDER and CAPTURE, CAPTURE's option bits 7-8
 * and 9-10 over them (3 and unknown bits refused, ON refused where the
 * device lacks it), and the corner buffer in the spare scene arena.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "sr_app.h"
#include "sr_link.h"
#include "sr_test.h"
#include "sr_crc.h"

#ifndef EXPECT_CAPACITY
#define EXPECT_CAPACITY 16384
#endif
#ifndef EXPECT_MAX_WIDTH
#define EXPECT_MAX_WIDTH 320
#endif
#ifndef EXPECT_MAX_PAYLOAD
#define EXPECT_MAX_PAYLOAD 512
#endif
#ifndef EXPECT_MAX_HEIGHT
#define EXPECT_MAX_HEIGHT 4096
#endif
#ifndef EXPECT_BOOT_FRAME
#define EXPECT_BOOT_FRAME 1
#endif

static sr_app_t app;

/* ---- in-memory transport ---- */
static uint8_t in_buf[1 << 16];
static uint32_t in_n, in_pos;
static int fail_writes;
static int close_at_end; /* 1: an idle read past the input reports a closed link */
static long write_budget = -1; /* bytes until writes start failing (-1: never) */
static sr_link_rx_t out_rx;
static uint8_t out_rxbuf[70000];

#define MAXP 600
static struct {
    uint8_t type;
    uint16_t seq;
    uint16_t len;
    uint8_t payload[1200];
    uint16_t at_rows; /* rows the fake panel had taken when it was written */
} got[MAXP];
static int n_got, bad_out;

static int32_t t_read(void *ctx, uint8_t *buf, uint32_t n, uint32_t timeout_ms)
{
    uint32_t k = in_n - in_pos;
    (void)ctx;
    if (k == 0) {
        return close_at_end && timeout_ms > 0u ? -1 : 0; /* closes once the app is idle */
    }
    if (k > n) {
        k = n;
    }
    memcpy(buf, in_buf + in_pos, k);
    in_pos += k;
    return (int32_t)k;
}

static uint16_t panel_rows(void);

static int32_t t_write(void *ctx, const uint8_t *buf, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    if (fail_writes) {
        return -1;
    }
    if (write_budget >= 0) {
        if ((long)n > write_budget) {
            write_budget = 0;
            fail_writes = 1;
            return -1;
        }
        write_budget -= (long)n;
    }
    for (i = 0; i < n; i++) {
        sr_link_packet_t p;
        int r = sr_link_rx_feed(&out_rx, buf[i], &p);
        if (r < 0) {
            bad_out++;
        } else if (r == 1 && n_got < MAXP) {
            got[n_got].type = p.type;
            got[n_got].seq = p.seq;
            got[n_got].len = p.len;
            memcpy(got[n_got].payload, p.payload, p.len < 1200 ? p.len : 1200);
            got[n_got].at_rows = panel_rows();
            n_got++;
        }
    }
    return (int32_t)n;
}

static uint32_t fake_ticks;
static uint32_t counter(void)
{
    return fake_ticks += 3u;
}

static const sr_transport_t transport = {NULL, t_read, t_write};
static const sr_board_info_t board = {"ctest", counter, 1, 5, 48};

static void feed(const uint8_t *bytes, uint32_t n)
{
    memcpy(in_buf, bytes, n);
    in_n = n;
    in_pos = 0;
    n_got = 0;
    while (in_pos < in_n) {
        if (sr_app_poll(&app, 0) != 0) {
            break;
        }
    }
}

static void call(uint8_t type, uint16_t seq, const uint8_t *p, uint16_t len)
{
    uint8_t w[SR_LINK_WIRE_MAX(1200)];
    int32_t n = sr_link_encode(type, seq, p, len, w, sizeof w);
    feed(w, (uint32_t)n);
}

static int last_error(void)
{
    return (n_got > 0 && got[n_got - 1].type == SR_PKT_ERROR) ? sr_link_get16(got[n_got - 1].payload)
                                                              : 0;
}

/* ---- fake panels ---- */
typedef struct {
    uint16_t begun_w, begun_h, lines, next_y;
    const uint16_t *last_px;
    int order_ok, alternate_ok, ended;
    int fail_line; /* line() of this row fails (-1: none) */
    int open;      /* a frame is open: begin() refused, as the driver does */
    int refused;   /* begin() or line() calls refused */
    uint16_t glass[64][64];
    uint16_t shown[64][64];
} fpanel_t;
static fpanel_t fp;

static uint16_t panel_rows(void)
{
    return fp.lines;
}

static int fp_begin(void *ctx, uint16_t w, uint16_t h)
{
    fpanel_t *p = ctx;
    if (p->open) {
        p->refused++;
        return -107; /* as SR_EPANEL_STATE */
    }
    p->open = 1;
    p->begun_w = w;
    p->begun_h = h;
    p->lines = 0;
    p->next_y = 0;
    p->last_px = NULL;
    p->order_ok = 1;
    p->alternate_ok = 1;
    p->ended = 0;
    return 0;
}

static int fp_line(void *ctx, uint16_t y, const uint16_t *px, uint16_t w)
{
    fpanel_t *p = ctx;
    if ((int)y == p->fail_line) {
        return -1;
    }
    if (!p->open || y != p->next_y || w != p->begun_w) {
        p->order_ok = 0;
        p->refused++;
        return -108; /* as SR_EPANEL_LINE: the driver takes rows in order from 0 */
    }
    if (px == p->last_px) {
        p->alternate_ok = 0; /* must not reuse the buffer that may still be on the bus */
    }
    p->last_px = px;
    if (y < 64 && w <= 64) {
        memcpy(p->shown[y], px, (size_t)w * 2u);
    }
    p->next_y = (uint16_t)(y + 1u);
    p->lines++;
    return 0;
}

static int fp_end(void *ctx)
{
    fpanel_t *p = ctx;
    p->ended = 1;
    p->open = 0;
    return 0;
}

static int fp_glass(void *ctx, uint16_t y, uint16_t *px, uint16_t w)
{
    fpanel_t *p = ctx;
    memcpy(px, p->glass[y], (size_t)w * 2u);
    return 0;
}

static void start(sr_panel_t *panel)
{
    sr_link_rx_init(&out_rx, out_rxbuf, sizeof out_rxbuf);
    CHECK(sr_app_init(&app, &transport, panel, &board) == 0, "init");
}

/* ---- tests ---- */

static void test_hello(void)
{
    uint8_t v[2] = {1, 0};
    start(NULL);
    call(SR_PKT_HELLO, 7, v, 2);
    CHECK(n_got == 1 && got[0].type == (SR_PKT_HELLO | SR_PKT_RESPONSE) && got[0].seq == 7,
          "hello answered (%d packets)", n_got);
    CHECK(sr_link_get16(got[0].payload) == SR_LINK_VERSION, "protocol");
    CHECK(sr_link_get16(got[0].payload + 2) == EXPECT_MAX_PAYLOAD, "max payload %u",
          sr_link_get16(got[0].payload + 2));
    CHECK(sr_link_get32(got[0].payload + 4) == EXPECT_CAPACITY, "capacity %lu",
          (unsigned long)sr_link_get32(got[0].payload + 4));
    CHECK(sr_link_get16(got[0].payload + 18) == EXPECT_MAX_WIDTH, "max width");
    CHECK(sr_link_get16(got[0].payload + 28) == EXPECT_MAX_HEIGHT, "max height");
    CHECK((sr_link_get32(got[0].payload + 8) & SR_LINK_FEAT_INSTRUCTIONS) != 0, "features");
    CHECK(got[0].payload[32] == 5 && memcmp(got[0].payload + 33, "ctest", 5) == 0, "board");
    CHECK(sr_link_get32(got[0].payload + 24) == sr_crc32(0, sr_demo_blob, sr_demo_blob_len),
          "scene crc is the demo blob's");
}

static void test_garbage(void)
{
    static const uint8_t junk[] = {0x41, 0x42, 0x43, 0x00, 0x00, 0x05, 0x01, 0x00};
    start(NULL);
    feed(junk, sizeof junk);
    CHECK(n_got == 2 && got[0].type == SR_PKT_ERROR && got[0].seq == SR_LINK_SEQ_UNKNOWN,
          "garbage gets NAKs (%d)", n_got);
    call(SR_PKT_PING, 9, (const uint8_t *)"abc", 3);
    CHECK(n_got == 1 && got[0].len == 3 && memcmp(got[0].payload, "abc", 3) == 0, "ping after");
    call(0x77, 10, NULL, 0);
    CHECK(last_error() == SR_LINK_ERR_TYPE && got[0].seq == 10, "unknown type");
    CHECK(bad_out == 0, "the app wrote a damaged frame");
}

/* Capture w x h with lpp rows per packet; rows into out[h][w]. Returns the
 * number of LINES packets, or -1. */
static int rle_rows;

/* Decode one LINES_RLE row (PackBits on 16-bit pixels) into out; -1 if it
 * is not exactly w pixels. */
static int unrle(const uint8_t *p, uint32_t n, uint16_t *out, uint16_t w)
{
    uint32_t i = 0, k = 0;
    while (i < n) {
        uint8_t c = p[i++];
        uint32_t j, m = c < 0x80u ? c + 1u : c - 0x80u + 2u;
        if (k + m > w) {
            return -1;
        }
        for (j = 0; j < m; j++) {
            uint32_t at = c < 0x80u ? i + 2u * j : i;
            if (at + 2u > n) {
                return -1;
            }
            out[k++] = sr_link_get16(p + at);
        }
        i += c < 0x80u ? 2u * m : 2u;
    }
    return k == w ? 0 : -1;
}

static int capture_rows(uint16_t w, uint16_t h, uint16_t y0, uint16_t count, uint8_t lpp,
                        uint8_t flags, uint16_t out[][64])
{
    uint8_t req[12];
    int i, lines = 0;
    sr_link_put16(req, w);
    sr_link_put16(req + 2, h);
    sr_link_put16(req + 4, y0);
    sr_link_put16(req + 6, count);
    req[8] = lpp;
    req[9] = flags;
    sr_link_put16(req + 10, 0);
    call(SR_PKT_CAPTURE, 20, req, 12);
    if (n_got == 0 || got[n_got - 1].type != (SR_PKT_CAPTURE | SR_PKT_RESPONSE)) {
        return -1;
    }
    w = sr_link_get16(got[n_got - 1].payload); /* the size the device chose */
    for (i = 0; i < n_got; i++) {
        if (got[i].type == SR_PKT_LINES_RLE) {
            uint16_t y = sr_link_get16(got[i].payload);
            CHECK(unrle(got[i].payload + 2, got[i].len - 2u, out[y], w) == 0, "RLE row %u", y);
            rle_rows++;
            lines++;
        } else if (got[i].type == SR_PKT_LINES) {
            uint16_t y = sr_link_get16(got[i].payload), k, x;
            uint16_t n = (uint16_t)((got[i].len - 2u) / (2u * w));
            for (k = 0; k < n; k++) {
                for (x = 0; x < w; x++) {
                    out[y + k][x] = sr_link_get16(got[i].payload + 2 + 2u * ((uint32_t)k * w + x));
                }
            }
            lines++;
        }
    }
    return lines;
}

static int capture_flags(uint16_t w, uint16_t h, uint8_t lpp, uint8_t flags, uint16_t out[][64])
{
    return capture_rows(w, h, 0, 0, lpp, flags, out);
}

static int capture(uint16_t w, uint16_t h, uint8_t lpp, uint16_t out[][64])
{
    return capture_flags(w, h, lpp, 0, out);
}

static uint16_t rows[64][64], direct[64][64];

static void render_direct(const sr_scene_t *s, uint16_t w, uint16_t h)
{
    sr_render_t rc;
    uint16_t y;
    CHECK(sr_render_begin(&rc, s, w, h) == 0, "begin");
    for (y = 0; y < h; y++) {
        CHECK(sr_render_line_rgb565(&rc, y, direct[y]) == 0, "line");
    }
}

static void test_capture(void)
{
    int n;
    start(NULL);
    render_direct(&app.scene, 10, 7);
    memset(rows, 0, sizeof rows);
    n = capture(10, 7, 3, rows);
    CHECK(n == 3, "7 rows at 3 per packet: %d packets", n);
    CHECK(memcmp(rows, direct, sizeof rows) == 0, "captured rows differ from a direct render");
    memset(rows, 0, sizeof rows);
    rle_rows = 0;
    CHECK(capture_flags(10, 7, 3, 0x02, rows) == 7 && rle_rows > 0, "RLE capture");
    CHECK(memcmp(rows, direct, sizeof rows) == 0, "RLE rows differ from a direct render");
    call(SR_PKT_STATS, 21, NULL, 0);
    CHECK(n_got == 1 && got[0].payload[0] == 1 && got[0].payload[1] == 2, "stats valid");
    CHECK(sr_link_get16(got[0].payload + 8) == 7, "stats lines");
    CHECK(sr_link_get32(got[0].payload + 16) == 5, "counter scale");
    CHECK(sr_link_get16(got[0].payload + 10) == 48, "the board's clock in MHz");
    CHECK(sr_link_get32(got[0].payload + 12) == 7u * 3u, "render ticks = one counter step per row");
    CHECK(sr_link_get32(got[0].payload + 20) >= 70u, "rays");
    CHECK(capture(EXPECT_MAX_WIDTH + 1, 2, 1, rows) == -1 && last_error() == SR_LINK_ERR_SIZE,
          "too wide");
}

static void test_panel_render(void)
{
    static sr_panel_t panel;
    uint8_t req[4];
    panel.ctx = &fp;
    panel.width = 24;
    panel.height = 20;
    panel.begin = fp_begin;
    panel.line = fp_line;
    panel.end = fp_end;
    panel.glass_line = NULL;
    start(&panel);
    sr_link_put16(req, 0);
    sr_link_put16(req + 2, 0);
    call(SR_PKT_RENDER, 30, req, 4);
    CHECK(n_got == 2 && got[0].type == SR_PKT_PROGRESS && got[0].seq == 30 &&
          sr_link_get16(got[0].payload) == 15 && got[1].type == (SR_PKT_RENDER | SR_PKT_RESPONSE),
          "render answered, with a PROGRESS after row 15");
    CHECK(fp.begun_w == 24 && fp.begun_h == 20 && fp.lines == 20 && fp.ended, "panel calls");
    CHECK(fp.order_ok && fp.alternate_ok, "rows in order, buffers alternating");
    render_direct(&app.scene, 24, 20);
    {
        int y, same = 1;
        for (y = 0; y < 20; y++) {
            same &= memcmp(fp.shown[y], direct[y], 48) == 0;
        }
        CHECK(same, "the panel got the rendered pixels");
    }
    sr_link_put16(req, 25);
    call(SR_PKT_RENDER, 31, req, 4);
    CHECK(last_error() == SR_LINK_ERR_SIZE, "a frame wider than the panel");

    start(NULL);
    sr_link_put16(req, 0);
    call(SR_PKT_RENDER, 32, req, 4);
    CHECK(last_error() == SR_LINK_ERR_PANEL, "RENDER without a panel");
}

static void test_glass(void)
{
    static sr_panel_t panel;
    int y, x, n, progress = 0, i;
    panel.ctx = &fp;
    panel.width = 16;
    panel.height = 40;
    panel.begin = fp_begin;
    panel.line = fp_line;
    panel.end = fp_end;
    panel.glass_line = fp_glass;
    for (y = 0; y < 64; y++) {
        for (x = 0; x < 64; x++) {
            fp.glass[y][x] = (uint16_t)(y * 64 + x);
        }
    }
    start(&panel);
    memset(rows, 0, sizeof rows);
    n = capture(0, 0, 4, rows); /* 0: the panel's size */
    for (i = 0; i < n_got; i++) {
        progress += got[i].type == SR_PKT_PROGRESS;
    }
    CHECK(n == 10 && fp.lines == 40 && fp.ended, "glass capture: %d packets, %u rows drawn", n,
          fp.lines);
    CHECK(progress == 2, "PROGRESS every 16 rows while drawing 40: %d", progress);
    for (y = 0; y < 40; y++) {
        for (x = 0; x < 16; x++) {
            if (rows[y][x] != fp.glass[y][x]) {
                CHECK(0, "row %d streams the glass", y);
                return;
            }
        }
    }
    CHECK(1, "glass rows");
    /* run-length coded: rows with runs shrink, noisy rows go raw, all arrive intact */
    for (y = 0; y < 40; y++) {
        for (x = 0; x < 16; x++) {
            fp.glass[y][x] = (uint16_t)((y & 1) ? (unsigned)x / 5u : (unsigned)x * 977u + (unsigned)y);
        }
    }
    memset(rows, 0, sizeof rows);
    rle_rows = 0;
    n = capture_flags(0, 0, 4, 0x02, rows);
    CHECK(n == 40 && rle_rows == 20, "RLE: one row per packet (%d), 20 coded (%d)", n, rle_rows);
    for (y = 0; y < 40; y++) {
        CHECK(memcmp(rows[y], fp.glass[y], 32) == 0, "RLE row %d", y);
    }
}

/* CAMERA with position p (user units, binary32) and look_at l. */
static void camera(const float *p, const float *l, float tan_half)
{
    uint8_t q[44];
    uint32_t i, bits;
    memset(q, 0, sizeof q);
    q[0] = 0x0B; /* position, look_at, fov */
    for (i = 0; i < 3; i++) {
        memcpy(&bits, &p[i], 4);
        sr_link_put32(q + 4 + 4 * i, bits);
        memcpy(&bits, &l[i], 4);
        sr_link_put32(q + 16 + 4 * i, bits);
    }
    memcpy(&bits, &tan_half, 4);
    sr_link_put32(q + 40, bits);
    call(SR_PKT_CAMERA, 40, q, 44);
}

/* Upload the demo blob with its RENDER scale_log2 replaced. */
/* BEGIN, CHUNKs and COMMIT of blob b[0..len) with seqs seq.. seq + 2. */
static void upload_blob(const uint8_t *b, uint32_t len, uint16_t seq)
{
    uint8_t hdr[8], chunk[4 + 400];
    const uint32_t step = SR_APP_MAX_PAYLOAD - 4 < 400 ? SR_APP_MAX_PAYLOAD - 4 : 400;
    uint32_t off;
    sr_link_put32(hdr, len);
    sr_link_put32(hdr + 4, sr_crc32(0, b, len));
    call(SR_PKT_UPLOAD_BEGIN, seq, hdr, 8);
    for (off = 0; off < len; off += step) {
        uint32_t m = len - off < step ? len - off : step;
        sr_link_put32(chunk, off);
        memcpy(chunk + 4, b + off, m);
        call(SR_PKT_UPLOAD_CHUNK, (uint16_t)(seq + 1), chunk, (uint16_t)(4 + m));
    }
    call(SR_PKT_UPLOAD_COMMIT, (uint16_t)(seq + 2), hdr, 8);
}

static void upload_scaled(int8_t scale)
{
    static uint8_t b[4096];
    uint32_t off = 16, len = sr_demo_blob_len;
    memcpy(b, sr_demo_blob, len);
    while (off + 8 <= len) {
        uint32_t body = sr_link_get32(b + off + 4);
        if (b[off] == 1) {
            b[off + 8 + 6] = (uint8_t)scale;
        }
        off += 8 + body;
    }
    sr_link_put32(b + 12, sr_crc32(0, b + 16, len - 16));
    upload_blob(b, len, 50);
    CHECK(n_got == 1 && got[0].type == (SR_PKT_UPLOAD_COMMIT | SR_PKT_RESPONSE),
          "upload at scale %d", scale);
}

static void test_camera_units(void)
{
    static const int8_t scales[] = {-20, -10, 0, 1, 10};
    unsigned i;
    start(NULL);
    for (i = 0; i < sizeof scales; i++) {
        int8_t s = scales[i];
        double k = ldexp(1.0, s + 16); /* user -> Q16.16 scene */
        /* a pose well inside +-64 scene units, in this scene's user units */
        float p[3], l[3];
        double want[3];
        int j;
        upload_scaled(s);
        CHECK(app.scene.scale_log2 == s, "scale");
        for (j = 0; j < 3; j++) {
            p[j] = (float)(ldexp(1.0, -s) * (j == 0 ? 3.3 : j == 1 ? 2.0 : -7.1));
            l[j] = (float)(ldexp(1.0, -s) * (j == 1 ? 0.5 : 0.0));
            want[j] = (double)p[j] * k;
        }
        camera(p, l, 0.5f);
        CHECK(n_got == 1 && got[0].type == (SR_PKT_CAMERA | SR_PKT_RESPONSE), "camera at %d", s);
        CHECK(fabs(app.scene.camera.position.x - want[0]) <= 0.5 &&
              fabs(app.scene.camera.position.y - want[1]) <= 0.5 &&
              fabs(app.scene.camera.position.z - want[2]) <= 0.5,
              "scale %d: position %ld %ld %ld, want %.1f %.1f %.1f", s,
              (long)app.scene.camera.position.x, (long)app.scene.camera.position.y,
              (long)app.scene.camera.position.z, want[0], want[1], want[2]);
        CHECK(app.scene.camera.tan_half_fov == (1 << 27), "tan 0.5 in Q4.28");
        CHECK((int8_t)got[0].payload[0] == s && got[0].payload[1] == 1, "response scale, target");
        /* the edge: 64 scene units is in, a little more is out */
        p[0] = (float)ldexp(64.0, -s);
        camera(p, l, 0.5f);
        CHECK(got[0].type != SR_PKT_ERROR, "64 scene units accepted at scale %d", s);
        p[0] = (float)ldexp(64.01, -s);
        camera(p, l, 0.5f);
        CHECK(last_error() == SR_LINK_ERR_RANGE, "past 64 scene units refused at scale %d", s);
    }
    {
        float p[3] = {0, 1, -3}, l[3] = {0, 0, 0};
        float bad[3];
        uint32_t nan_bits = 0x7FC00000u, inf_bits = 0x7F800000u;
        memcpy(&bad[0], &nan_bits, 4);
        bad[1] = 0;
        bad[2] = 0;
        upload_scaled(0);
        camera(bad, l, 0.5f);
        CHECK(last_error() == SR_LINK_ERR_RANGE, "NaN");
        memcpy(&bad[0], &inf_bits, 4);
        camera(bad, l, 0.5f);
        CHECK(last_error() == SR_LINK_ERR_RANGE, "inf");
        camera(p, p, 0.5f);
        CHECK(last_error() == SR_LINK_ERR_CAMERA, "at its target");
        camera(p, l, 0.0f);
        CHECK(last_error() == SR_LINK_ERR_RANGE, "tan 0");
        camera(p, l, 8.0f);
        CHECK(last_error() == SR_LINK_ERR_RANGE, "tan 8");
        camera(p, l, 1e-30f);
        CHECK(last_error() == SR_LINK_ERR_RANGE, "tan below Q4.28");
        /* rounding to nearest: 1/3 at scale 0 */
        p[0] = 1.0f / 3.0f;
        camera(p, l, 0.5f);
        CHECK(app.scene.camera.position.x == 21845, "1/3 -> %ld", (long)app.scene.camera.position.x);
    }
}

static void test_bad_upload_keeps_scene(void)
{
    uint8_t hdr[8], chunk[4 + 64];
    int n;
    start(NULL);
    memset(rows, 0, sizeof rows);
    n = capture(12, 9, 2, rows);
    CHECK(n > 0, "capture");
    memcpy(direct, rows, sizeof rows);
    memset(chunk, 0x5A, sizeof chunk);
    sr_link_put32(chunk, 0);
    sr_link_put32(hdr, 64);
    sr_link_put32(hdr + 4, sr_crc32(0, chunk + 4, 64));
    call(SR_PKT_UPLOAD_BEGIN, 60, hdr, 8);
    call(SR_PKT_UPLOAD_CHUNK, 61, chunk, sizeof chunk);
    call(SR_PKT_UPLOAD_COMMIT, 62, hdr, 8);
    CHECK(last_error() == SR_LINK_ERR_SCENE && (int16_t)sr_link_get16(got[0].payload + 2) ==
          SR_EBLOB_MAGIC, "garbage blob refused by the loader");
    sr_link_put32(hdr, EXPECT_CAPACITY + 1u);
    call(SR_PKT_UPLOAD_BEGIN, 63, hdr, 8);
    CHECK(last_error() == SR_LINK_ERR_TOO_BIG, "over capacity");
    memset(rows, 0, sizeof rows);
    capture(12, 9, 2, rows);
    CHECK(memcmp(rows, direct, sizeof rows) == 0, "the old scene still renders");
}

/* A blob with one light more than the board takes: the device's error
 * names the section and both counts (issue: "section count over the limit"
 * said neither). The demo blob with its LIGHT section made SR_MAX_LIGHTS + 1
 * copies of its first light. */
static void test_count_error_names_the_section(void)
{
    static uint8_t b[8192];
    uint32_t off = 16, len = 0, i;
    char want[64];
    memcpy(b, sr_demo_blob, 16);
    len = 16;
    while (off + 8 <= sr_demo_blob_len) {
        uint32_t body = sr_link_get32(sr_demo_blob + off + 4);
        if (sr_demo_blob[off] == 4) { /* LIGHT: 24-byte records */
            uint16_t n = SR_MAX_LIGHTS + 1;
            b[len] = 4;
            b[len + 1] = 0;
            sr_link_put16(b + len + 2, n);
            sr_link_put32(b + len + 4, 24u * n);
            len += 8;
            for (i = 0; i < n; i++) {
                memcpy(b + len, sr_demo_blob + off + 8, 24);
                len += 24;
            }
        } else {
            memcpy(b + len, sr_demo_blob + off, 8 + body);
            len += 8 + body;
        }
        off += 8 + body;
    }
    sr_link_put32(b + 8, len);
    sr_link_put32(b + 12, sr_crc32(0, b + 16, len - 16));
    start(NULL);
    upload_blob(b, len, 70);
    snprintf(want, sizeof want, "%u lights; this board takes %u", (unsigned)(SR_MAX_LIGHTS + 1),
             (unsigned)SR_MAX_LIGHTS);
    CHECK(last_error() == SR_LINK_ERR_SCENE && got[n_got - 1].len == 4u + strlen(want) &&
          memcmp(got[n_got - 1].payload + 4, want, strlen(want)) == 0,
          "count error text: '%.*s', want '%s'", (int)(got[n_got - 1].len - 4),
          (const char *)got[n_got - 1].payload + 4, want);
}

static void test_write_failure_closes(void)
{
    start(NULL);
    fail_writes = 1;
    {
        uint8_t w[64];
        int32_t n = sr_link_encode(SR_PKT_PING, 1, NULL, 0, w, sizeof w);
        memcpy(in_buf, w, (size_t)n);
        in_n = (uint32_t)n;
        in_pos = 0;
        int r = 0;
        while (in_pos < in_n && r == 0) {
            r = sr_app_poll(&app, 0);
        }
        CHECK(r == SR_EAPP_CLOSED, "a failed write closes the loop");
        CHECK(sr_app_run(&app) == SR_EAPP_CLOSED, "run returns at once");
    }
    fail_writes = 0;
    sr_app_reset_link(&app);
    call(SR_PKT_PING, 2, (const uint8_t *)"z", 1);
    CHECK(n_got == 1, "answers again after reset_link");
}

/* ---- CAPTURE with SHOW ---- */

/* Rows of what the panel shows that differ from `direct` (w x h). */
static int shown_differs(uint16_t w, uint16_t h)
{
    uint16_t y;
    int bad = 0;
    for (y = 0; y < h; y++) {
        bad += memcmp(fp.shown[y], direct[y], (size_t)w * 2u) != 0;
    }
    return bad;
}

static void test_capture_show(void)
{
    static sr_panel_t panel;
    uint8_t req[4];
    int n, y, bad;
    panel.ctx = &fp;
    panel.width = 24;
    panel.height = 20;
    panel.begin = fp_begin;
    panel.line = fp_line;
    panel.end = fp_end;
    panel.glass_line = NULL;
    start(&panel);
    render_direct(&app.scene, 24, 20);

    /* the link closes mid-capture: the panel frame is ended all the same */
    write_budget = 300; /* a few rows of 48 bytes */
    capture_rows(24, 20, 0, 0, 1, 0x01, rows);
    CHECK(app.closed, "the capture stopped on the failed write");
    CHECK(!fp.open && fp.ended, "the panel frame was ended");
    write_budget = -1;
    fail_writes = 0;
    sr_app_reset_link(&app);
    sr_link_rx_reset(&out_rx); /* a new connection: the cut-off frame is gone */
    memset(fp.shown, 0, sizeof fp.shown);
    sr_link_put16(req, 24);
    sr_link_put16(req + 2, 20);
    call(SR_PKT_RENDER, 70, req, 4);
    CHECK(n_got == 2 && got[1].type == (SR_PKT_RENDER | SR_PKT_RESPONSE),
          "RENDER after a cut-off SHOW capture works (error %d)", last_error());
    CHECK(shown_differs(24, 20) == 0 && fp.refused == 0, "and draws the frame");

    /* rows 7.. only (a host asking again for rows it lost): streamed from
     * row 7, drawn on the panel from row 0 */
    memset(fp.shown, 0, sizeof fp.shown);
    memset(rows, 0, sizeof rows);
    n = capture_rows(24, 20, 7, 0, 4, 0x01, rows);
    CHECK(n == 4, "rows 7..19 at 4 a packet: %d packets (error %d)", n, last_error());
    for (y = 7, bad = 0; y < 20; y++) {
        bad += memcmp(rows[y], direct[y], 48) != 0;
    }
    CHECK(bad == 0 && rows[6][0] == 0 && rows[6][1] == 0, "the rows streamed are 7..19");
    bad = shown_differs(24, 20);
    CHECK(bad == 0 && fp.lines == 20 && fp.refused == 0 && fp.ended,
          "SHOW from row 7 draws the whole frame: %d rows differ, %u drawn, %d refused", bad,
          fp.lines, fp.refused);

    /* a panel error during SHOW is reported and the frame ended */
    fp.fail_line = 5;
    n = capture_rows(24, 20, 0, 0, 1, 0x01, rows);
    CHECK(n == -1 && last_error() == SR_LINK_ERR_PANEL && fp.ended && !fp.open,
          "panel line error: PANEL error (%d), frame ended (%d)", last_error(), fp.ended);
    fp.fail_line = 3;
    n = capture_rows(24, 20, 10, 0, 1, 0x01, rows);
    CHECK(n == -1 && last_error() == SR_LINK_ERR_PANEL && fp.ended && !fp.open,
          "panel error drawing rows above y0: PANEL error (%d), frame ended", last_error());
    fp.fail_line = -1;
    n = capture_rows(24, 20, 10, 0, 1, 0x01, rows);
    CHECK(n == 10 && fp.lines == 20 && fp.order_ok && fp.ended && fp.refused == 0,
          "rows 10.. with SHOW: 10 streamed (%d), 20 drawn in order (%u)", n, fp.lines);
}

/* ---- the link during frames ---- */

static uint8_t script[4096];
static uint32_t script_n;

static void add(uint8_t type, uint16_t seq, const void *p, uint16_t len)
{
    int32_t n = sr_link_encode(type, seq, (const uint8_t *)p, len, script + script_n,
                               (uint32_t)sizeof script - script_n);
    CHECK(n > 0, "encode");
    script_n += (uint32_t)n;
}

static void add_capture(uint16_t seq, uint16_t w, uint16_t h, uint8_t lpp)
{
    uint8_t req[12];
    memset(req, 0, sizeof req);
    sr_link_put16(req, w);
    sr_link_put16(req + 2, h);
    req[8] = lpp;
    add(SR_PKT_CAPTURE, seq, req, 12);
}

static void run_script(void)
{
    feed(script, script_n);
    script_n = 0;
}

/* Index of the first packet of type t and seq from i0 on, or -1 (also for
 * i0 < 0). */
static int find(int i0, uint8_t t, uint16_t seq)
{
    int i;
    for (i = i0 < 0 ? n_got : i0; i < n_got; i++) {
        if (got[i].type == t && got[i].seq == seq) {
            return i;
        }
    }
    return -1;
}

/* Rows of capture seq (w wide) into out; the number of rows that differ
 * from `direct`, or -1 if any row came twice. */
static int rows_of(uint16_t seq, uint16_t w, uint16_t h, int *nrows)
{
    static uint8_t seen[64];
    int i, bad = 0;
    memset(seen, 0, sizeof seen);
    *nrows = 0;
    for (i = 0; i < n_got; i++) {
        if (got[i].seq == seq && got[i].type == SR_PKT_LINES) {
            uint16_t y = sr_link_get16(got[i].payload), k, x;
            uint16_t n = (uint16_t)((got[i].len - 2u) / (2u * w));
            for (k = 0; k < n && y + k < h; k++) {
                if (seen[y + k]++) {
                    return -1;
                }
                for (x = 0; x < w; x++) {
                    bad += sr_link_get16(got[i].payload + 2 + 2u * ((uint32_t)k * w + x)) !=
                           direct[y + k][x];
                }
                (*nrows)++;
            }
        }
    }
    return bad;
}

static void test_link_during_frames(void)
{
    static sr_panel_t panel;
    uint8_t q[8];
    int i, n, a, b, c, last;
    start(NULL);
    render_direct(&app.scene, 24, 20);

    /* a completed 8 x 8 frame: what STATS reports during the next one */
    add_capture(1, 8, 8, 1);
    run_script();
    CHECK(find(0, SR_PKT_CAPTURE | SR_PKT_RESPONSE, 1) >= 0, "8 x 8 capture");

    /* HELLO, PING, STATS behind a CAPTURE: answered while its rows come */
    add_capture(20, 24, 20, 1);
    add(SR_PKT_PING, 21, "mid", 3);
    add(SR_PKT_HELLO, 22, "\x01\x00", 2);
    add(SR_PKT_STATS, 23, NULL, 0);
    run_script();
    a = find(0, SR_PKT_PING | SR_PKT_RESPONSE, 21);
    b = find(0, SR_PKT_HELLO | SR_PKT_RESPONSE, 22);
    c = find(0, SR_PKT_STATS | SR_PKT_RESPONSE, 23);
    last = find(0, SR_PKT_CAPTURE | SR_PKT_RESPONSE, 20);
    CHECK(a >= 0 && b > a && c > b && last > c, "all answered, in order (%d %d %d %d)", a, b, c,
          last);
    CHECK(c >= 0 && find(c, SR_PKT_LINES, 20) > c && find(c, SR_PKT_LINES, 20) < last,
          "the answers came while the capture's rows were still coming");
    CHECK(a >= 0 && got[a].len == 3 && memcmp(got[a].payload, "mid", 3) == 0, "PING echoed");
    CHECK(c >= 0 && got[c].payload[0] == 1 && sr_link_get16(got[c].payload + 4) == 8 &&
          sr_link_get16(got[c].payload + 8) == 8,
          "STATS during the frame describes the one before (8 x 8)");
    CHECK(rows_of(20, 24, 20, &n) == 0 && n == 20, "the capture's rows are right (%d rows)", n);

    /* a resend of the request being served is dropped: one frame, one answer */
    add_capture(30, 24, 20, 1);
    add_capture(30, 24, 20, 1);
    add(SR_PKT_PING, 31, "after", 5);
    run_script();
    last = find(0, SR_PKT_CAPTURE | SR_PKT_RESPONSE, 30);
    CHECK(last >= 0 && find(last + 1, SR_PKT_CAPTURE | SR_PKT_RESPONSE, 30) < 0 &&
          find(0, SR_PKT_ERROR, 30) < 0, "a resend of the CAPTURE being served is dropped");
    CHECK(rows_of(30, 24, 20, &n) == 0 && n == 20, "one frame of 20 rows (%d)", n);
    CHECK(find(0, SR_PKT_PING | SR_PKT_RESPONSE, 31) >= 0, "and the link goes on");

    /* a new CAPTURE cuts the running one short */
    call(SR_PKT_STATS, 39, NULL, 0);
    n = (int)sr_link_get32(got[0].payload + 40);
    add_capture(40, 24, 20, 2);
    add_capture(41, 24, 20, 1);
    run_script();
    a = find(0, SR_PKT_ERROR, 40);
    CHECK(a >= 0 && sr_link_get16(got[a].payload) == SR_LINK_ERR_INTERRUPTED,
          "the first capture is told INTERRUPTED (%d)", a >= 0 ? sr_link_get16(got[a].payload) : 0);
    CHECK(a >= 0 && strstr((const char *)got[a].payload + 4, "by CAPTURE seq 41") != NULL,
          "naming what cut it: %.*s", a >= 0 ? got[a].len - 4 : 0,
          a >= 0 ? (const char *)got[a].payload + 4 : "");
    CHECK(a >= 0 && find(a, SR_PKT_LINES, 40) < 0 && find(0, SR_PKT_CAPTURE | SR_PKT_RESPONSE, 40) < 0,
          "no row of the first after its error");
    CHECK(rows_of(40, 24, 20, &b) == 0 && b > 0 && b < 20, "its rows so far are right (%d)", b);
    CHECK(rows_of(41, 24, 20, &b) == 0 && b == 20 &&
          find(a, SR_PKT_CAPTURE | SR_PKT_RESPONSE, 41) > a, "the second is whole and right");
    call(SR_PKT_STATS, 42, NULL, 0);
    CHECK(sr_link_get32(got[0].payload + 40) == (uint32_t)n + 1u && sr_link_get16(got[0].payload + 8) == 20,
          "STATS: one more frame cut short, the last frame complete");

    /* damaged bytes mid-frame are NAKed at once, the frame goes on */
    add_capture(50, 24, 20, 1);
    {
        static const uint8_t junk[] = {0x13, 0x37, 0x99, 0x00, 0x05, 0xFE, 0x00};
        memcpy(script + script_n, junk, sizeof junk);
        script_n += sizeof junk;
    }
    add(SR_PKT_PING, 51, "ok", 2);
    run_script();
    a = find(0, SR_PKT_ERROR, SR_LINK_SEQ_UNKNOWN);
    last = find(0, SR_PKT_CAPTURE | SR_PKT_RESPONSE, 50);
    CHECK(a >= 0 && last > a && find(a + 1, SR_PKT_ERROR, SR_LINK_SEQ_UNKNOWN) > a,
          "two NAKs during the frame");
    CHECK(find(0, SR_PKT_PING | SR_PKT_RESPONSE, 51) < last, "the PING behind them answered in it");
    CHECK(rows_of(50, 24, 20, &n) == 0 && n == 20, "every row right (%d)", n);

    /* RENDER to a panel cut short by an upload; the panel frame is ended */
    panel.ctx = &fp;
    panel.width = 24;
    panel.height = 20;
    panel.begin = fp_begin;
    panel.line = fp_line;
    panel.end = fp_end;
    panel.glass_line = NULL;
    start(&panel);
    CHECK(app.boot_frame == EXPECT_BOOT_FRAME, "boot frame knob: %u", app.boot_frame);
    sr_link_put16(q, 0);
    sr_link_put16(q + 2, 0);
    add(SR_PKT_RENDER, 60, q, 4);
    add(SR_PKT_PING, 61, "p", 1);
    sr_link_put32(q, sr_demo_blob_len);
    sr_link_put32(q + 4, sr_crc32(0, sr_demo_blob, sr_demo_blob_len));
    add(SR_PKT_UPLOAD_BEGIN, 62, q, 8);
    add(SR_PKT_UPLOAD_ABORT, 63, NULL, 0);
    run_script();
    a = find(0, SR_PKT_PING | SR_PKT_RESPONSE, 61);
    b = find(0, SR_PKT_ERROR, 60);
    CHECK(a >= 0 && got[a].at_rows < 20, "PING answered mid-RENDER (after %u rows)",
          a >= 0 ? got[a].at_rows : 0);
    CHECK(b > a && sr_link_get16(got[b].payload) == SR_LINK_ERR_INTERRUPTED &&
          strstr((const char *)got[b].payload + 4, "UPLOAD_BEGIN seq 62") != NULL,
          "RENDER told INTERRUPTED by UPLOAD_BEGIN");
    CHECK(fp.ended && !fp.open && fp.lines < 20, "the panel frame ended early (%u rows)", fp.lines);
    CHECK(find(b, SR_PKT_UPLOAD_BEGIN | SR_PKT_RESPONSE, 62) > b &&
          find(b, SR_PKT_UPLOAD_ABORT | SR_PKT_RESPONSE, 63) > b, "then the upload handled");
    sr_link_put32(q, 0);
    call(SR_PKT_RENDER, 64, q, 4);
    CHECK(find(0, SR_PKT_RENDER | SR_PKT_RESPONSE, 64) >= 0 && fp.lines == 20 && fp.refused == 0,
          "the next RENDER draws the whole frame");
    (void)i;
}

/* sr_app_run() with the queued bytes, the link closing after them. */
static void run_to_close(void)
{
    memcpy(in_buf, script, script_n);
    in_n = script_n;
    in_pos = 0;
    script_n = 0;
    n_got = 0;
    close_at_end = 1;
    CHECK(sr_app_run(&app) == SR_EAPP_CLOSED, "run ends when the link closes");
    close_at_end = 0;
    sr_app_reset_link(&app);
}

static void test_boot_frame(void)
{
    static sr_panel_t panel;
    uint8_t q[8];
    int a;
    panel.ctx = &fp;
    panel.width = 24;
    panel.height = 20;
    panel.begin = fp_begin;
    panel.line = fp_line;
    panel.end = fp_end;
    panel.glass_line = NULL;

    /* HELLO and STATS are answered during it, and it runs to the end */
    start(&panel);
    memset(&fp.lines, 0, sizeof fp.lines);
    fp.ended = 0;
    add(SR_PKT_HELLO, 1, "\x01\x00", 2);
    add(SR_PKT_STATS, 2, NULL, 0);
    run_to_close();
    a = find(0, SR_PKT_STATS | SR_PKT_RESPONSE, 2);
#if EXPECT_BOOT_FRAME
    CHECK(find(0, SR_PKT_HELLO | SR_PKT_RESPONSE, 1) >= 0 && a >= 0 && got[a].at_rows < 20 &&
          got[a].payload[0] == 0, "HELLO, STATS answered during the boot frame");
    CHECK(fp.lines == 20 && fp.ended && fp.order_ok && shown_differs(24, 20) == 0,
          "the boot frame drew the boot scene (%u rows)", fp.lines);
    call(SR_PKT_STATS, 3, NULL, 0);
    CHECK(got[0].payload[0] == 1 && got[0].payload[1] == SR_LINK_STATS_RENDER &&
          sr_link_get16(got[0].payload + 4) == 24 && sr_link_get16(got[0].payload + 8) == 20,
          "STATS: the boot frame, a whole RENDER of the panel");
#else
    CHECK(a >= 0 && fp.lines == 0, "no boot frame (%u rows)", fp.lines);
#endif

    /* the first upload cuts it short; nobody is told, the upload is served */
    start(&panel);
    fp.lines = 0;
    fp.ended = 0;
    sr_link_put32(q, sr_demo_blob_len);
    sr_link_put32(q + 4, sr_crc32(0, sr_demo_blob, sr_demo_blob_len));
    add(SR_PKT_UPLOAD_BEGIN, 5, q, 8);
    add(SR_PKT_STATS, 6, NULL, 0);
    run_to_close();
    a = find(0, SR_PKT_STATS | SR_PKT_RESPONSE, 6);
    CHECK(n_got == 2 && find(0, SR_PKT_UPLOAD_BEGIN | SR_PKT_RESPONSE, 5) == 0 && a == 1,
          "the upload served, no error to anybody (%d packets)", n_got);
#if EXPECT_BOOT_FRAME
    CHECK(fp.lines > 0 && fp.lines < 20 && fp.ended && !fp.open,
          "the boot frame was cut short (%u rows), its panel frame ended", fp.lines);
    CHECK(a == 1 && got[a].payload[0] == 0 && sr_link_get32(got[a].payload + 40) == 1,
          "STATS: no frame completed, one cut short");
#endif
}

/* ---- progressive frames ---- */

static int pass_of_row(uint16_t y)
{
    return (y % 8u) == 0u ? 0 : (y % 8u) == 4u ? 1 : (y % 4u) == 2u ? 2 : 3;
}

static void test_row_order(void)
{
    static const uint16_t hs[] = {1, 2, 3, 5, 7, 8, 9, 13, 16, 17, 40, 64, 135, 240, 320};
    static uint8_t seen[320];
    uint32_t i;
    for (i = 0; i < sizeof hs / sizeof hs[0]; i++) {
        uint16_t h = hs[i], y = 0, k = 0, prev = 0;
        int ok = 1, prev_pass = 0;
        memset(seen, 0, sizeof seen);
        while (y < h && k <= h) {
            int p = pass_of_row(y);
            ok &= !seen[y];
            seen[y] = 1;
            /* passes in order, each top down */
            ok &= k == 0 || p > prev_pass || (p == prev_pass && y > prev);
            ok &= sr_app_row_span(y, h) == (uint16_t)((8 >> p) < h - y ? (8 >> p) : h - y);
            prev = y;
            prev_pass = p;
            y = sr_app_row_after(y, h, 1);
            k++;
        }
        CHECK(ok && k == h && y == h, "h %u: every row once, in pass order (%u rows)", h, k);
        CHECK(sr_app_row_after((uint16_t)(h - 1u), h, 0) == h && (h < 2 || sr_app_row_after(0, h, 0) == 1),
              "h %u: plain order", h);
    }
    CHECK(sr_app_row_after(0, 240, 1) == 8 && sr_app_row_after(232, 240, 1) == 4 &&
          sr_app_row_after(236, 240, 1) == 2 && sr_app_row_after(238, 240, 1) == 1 &&
          sr_app_row_after(239, 240, 1) == 240 && sr_app_row_after(128, 135, 1) == 4 &&
          sr_app_row_after(134, 135, 1) == 1, "pass boundaries");
    CHECK(sr_app_row_span(128, 135) == 7 && sr_app_row_span(134, 135) == 1 &&
          sr_app_row_span(135, 135) == 0, "spans clipped to h");
}

/* A panel with rows(): it records the calls and draws each into shown[]. */
static struct {
    uint16_t y[64], n[64];
    int calls;
} rq;

static int fp_rows(void *ctx, uint16_t y, uint16_t n, const uint16_t *px, uint16_t w)
{
    fpanel_t *p = ctx;
    uint16_t k;
    if (!p->open || w != p->begun_w || n == 0 || y + n > p->begun_h) {
        p->order_ok = 0;
        p->refused++;
        return -108;
    }
    if (px == p->last_px) {
        p->alternate_ok = 0;
    }
    p->last_px = px;
    for (k = 0; k < n; k++) {
        memcpy(p->shown[y + k], px, (size_t)w * 2u);
    }
    if (rq.calls < 64) {
        rq.y[rq.calls] = y;
        rq.n[rq.calls] = n;
    }
    rq.calls++;
    p->lines++;
    return 0;
}

static uint8_t traced[64];
static int hook_line(void *ctx, sr_render_t *rc, uint16_t y, uint16_t *buf)
{
    (void)ctx;
    if (y < 64) {
        traced[y]++;
    }
    return sr_render_line_rgb565(rc, y, buf);
}

static void test_progressive(void)
{
    static sr_panel_t panel;
    uint8_t req[4];
    uint16_t k, y, h = 21, w = 24;
    uint32_t rays_plain;
    int i, ok, nprog = 0;
    uint16_t want_progress[8];
    int nwant = 0;
    panel.ctx = &fp;
    panel.width = w;
    panel.height = h;
    panel.begin = fp_begin;
    panel.line = fp_line;
    panel.end = fp_end;
    panel.glass_line = NULL;
    panel.rows = fp_rows;
    start(&panel);
    sr_app_set_line_renderer(&app, hook_line, NULL);
    sr_link_put16(req, 0);
    sr_link_put16(req + 2, 0);
    /* plain first: the rays of the frame, and STATS' pass-1 ticks stay 0 */
    memset(traced, 0, sizeof traced);
    call(SR_PKT_RENDER, 40, req, 4);
    CHECK(n_got > 0 && got[n_got - 1].type == (SR_PKT_RENDER | SR_PKT_RESPONSE), "plain render");
    CHECK(rq.calls == 0 && fp.lines == h && fp.order_ok, "plain: line() in order, no rows()");
    rays_plain = sr_link_get32(got[n_got - 1].payload + 8);
    call(SR_PKT_STATS, 41, NULL, 0);
    CHECK(got[0].len == SR_LINK_STATS_SIZE && sr_link_get32(got[0].payload + 44) == 0u,
          "plain frame: no pass-1 ticks");

    app.scene.flags |= SR_SCENE_PROGRESSIVE; /* the scene key */
    app.progressive = 1;                     /* (both ways the app may be told) */
    memset(traced, 0, sizeof traced);
    memset(&rq, 0, sizeof rq);
    memset(fp.shown, 0, sizeof fp.shown);
    call(SR_PKT_RENDER, 42, req, 4);
    CHECK(n_got > 0 && got[n_got - 1].type == (SR_PKT_RENDER | SR_PKT_RESPONSE),
          "progressive render answered");
    CHECK(sr_link_get32(got[n_got - 1].payload + 8) == rays_plain, "the same rays (%lu, %lu)",
          (unsigned long)sr_link_get32(got[n_got - 1].payload + 8), (unsigned long)rays_plain);
    ok = rq.calls == h && fp.order_ok && fp.alternate_ok && fp.ended;
    for (y = 0; y < h; y++) {
        ok &= traced[y] == 1;
    }
    CHECK(ok, "every row traced once through rows() (%d calls)", rq.calls);
    /* the calls come in the app's order with the app's spans */
    for (k = 0, y = 0, ok = 1; k < rq.calls && k < 64; k++) {
        ok &= rq.y[k] == y && rq.n[k] == sr_app_row_span(y, h);
        y = sr_app_row_after(y, h, 1);
    }
    CHECK(ok && rq.y[0] == 0 && rq.n[0] == 8 && rq.y[1] == 8 && rq.y[3] == 4 && rq.n[3] == 4 &&
          rq.n[2] == 5, "pass order and spans (row 16 takes the last 5 rows)");
    render_direct(&app.scene, w, h);
    for (y = 0, ok = 1; y < h; y++) {
        ok &= memcmp(fp.shown[y], direct[y], 2u * w) == 0;
    }
    CHECK(ok, "the final glass is the plain render");
    /* PROGRESS: rows rendered less one, every 16 and at each pass's end
     * (the passes have 3, 3, 5 and 10 rows) */
    want_progress[nwant++] = 2;
    want_progress[nwant++] = 5;
    want_progress[nwant++] = 10;
    want_progress[nwant++] = 15;
    want_progress[nwant++] = 20;
    for (i = 0, ok = 1; i < n_got; i++) {
        if (got[i].type == SR_PKT_PROGRESS) {
            ok &= nprog < nwant && sr_link_get16(got[i].payload) == want_progress[nprog];
            nprog++;
        }
    }
    CHECK(ok && nprog == nwant, "PROGRESS at 2, 5, 10, 15, 20 (%d sent)", nprog);
    call(SR_PKT_STATS, 43, NULL, 0);
    CHECK(sr_link_get32(got[0].payload + 44) != 0u &&
          sr_link_get32(got[0].payload + 44) < sr_link_get32(got[0].payload + 36),
          "pass-1 ticks in STATS, before the frame's end");

    /* a CAPTURE that streams keeps plain order, progressive or not */
    memset(traced, 0, sizeof traced);
    app.progressive = 1;
    memset(rows, 0, sizeof rows);
    CHECK(capture(w, h, 1, rows) == h && memcmp(rows, direct, sizeof rows) == 0,
          "a streaming capture of a progressive scene");
    CHECK(app.progressive == 0, "cleared for a streaming frame");

    /* without rows() the panel gets plain frames */
    panel.rows = NULL;
    memset(&rq, 0, sizeof rq);
    app.progressive = 1;
    call(SR_PKT_RENDER, 44, req, 4);
    CHECK(rq.calls == 0 && fp.lines == h && fp.order_ok, "no rows(): a plain frame");
    app.scene.flags &= (uint8_t)~SR_SCENE_PROGRESSIVE;
    sr_app_set_line_renderer(&app, NULL, NULL);
}

/* GLASS_NOW streams the glass as it stands: no frame drawn, STATS kept. */
static void test_glass_now(void)
{
    static sr_panel_t panel;
    uint16_t y, x;
    int ok = 1;
    panel.ctx = &fp;
    panel.width = 16;
    panel.height = 20;
    panel.begin = fp_begin;
    panel.line = fp_line;
    panel.end = fp_end;
    panel.glass_line = fp_glass;
    panel.rows = NULL;
    for (y = 0; y < 20; y++) {
        for (x = 0; x < 16; x++) {
            fp.glass[y][x] = (uint16_t)(y * 977u + x);
        }
    }
    start(&panel);
    fp.lines = 0;
    memset(rows, 0, sizeof rows);
    CHECK(capture_flags(0, 0, 3, SR_LINK_CAPTURE_GLASS_NOW, rows) == 7, "GLASS_NOW: 7 packets");
    for (y = 0; y < 20; y++) {
        ok &= memcmp(rows[y], fp.glass[y], 32) == 0;
    }
    CHECK(ok && fp.lines == 0, "the glass streamed, nothing drawn (%u rows)", fp.lines);
    call(SR_PKT_STATS, 50, NULL, 0);
    CHECK(got[0].payload[0] == 0, "STATS untouched by GLASS_NOW");
    panel.glass_line = NULL;
    start(&panel);
    CHECK(capture_flags(0, 0, 1, SR_LINK_CAPTURE_GLASS_NOW, rows) == -1 &&
          last_error() == SR_LINK_ERR_PAYLOAD, "GLASS_NOW on a device without glass");
}

/* ---- adaptive sampling and progressive display ---- */


static uint32_t hello_features(void)
{
    uint8_t v[2] = {1, 0};
    call(SR_PKT_HELLO, 90, v, 2);
    return n_got == 1 ? sr_link_get32(got[0].payload + 8) : 0u;
}

/* CAPTURE of the whole w x h frame with render options opts: 0 when it
 * was answered OK, else the error code (its detail and text in got[]). */
static int capture_opts(uint16_t w, uint16_t h, uint16_t opts)
{
    uint8_t req[12];
    memset(req, 0, sizeof req);
    sr_link_put16(req, w);
    sr_link_put16(req + 2, h);
    req[8] = 1;
    sr_link_put16(req + 10, opts);
    call(SR_PKT_CAPTURE, 91, req, 12);
    if (n_got > 0 && got[n_got - 1].type == (SR_PKT_CAPTURE | SR_PKT_RESPONSE)) {
        return 0;
    }
    return last_error() != 0 ? last_error() : -1;
}

static int last_text_is(const char *want)
{
    size_t n = strlen(want);
    return n_got > 0 && got[n_got - 1].len == 4u + n &&
           memcmp(got[n_got - 1].payload + 4, want, n) == 0;
}

/* The demo blob with a DISPLAY section of `flags` appended, uploaded. */
static void upload_display(uint8_t flags)
{
    static uint8_t b[SR_APP_SCENE_CAPACITY];
    uint32_t len = sr_demo_blob_len;
    memcpy(b, sr_demo_blob, len);
    b[len] = SR_TAG_DISPLAY;
    b[len + 1] = 0;
    sr_link_put16(b + len + 2, 1);
    sr_link_put32(b + len + 4, SR_DISPLAY_SIZE);
    b[len + 8] = flags;
    b[len + 9] = b[len + 10] = b[len + 11] = 0;
    len += 12;
    sr_link_put32(b + 8, len);
    sr_link_put32(b + 12, sr_crc32(0, b + 16, len - 16));
    upload_blob(b, len, 92);
}

#define OPT_A(v) ((uint16_t)((v) << SR_LINK_OPT_ADAPTIVE_SHIFT))
#define OPT_P(v) ((uint16_t)((v) << SR_LINK_OPT_PROGRESSIVE_SHIFT))

/* Where the app keeps adaptive sampling's store (sr_app.c, set_adaptive):
 * the spare blob buffer with no upload open where it is the larger, else
 * the spare arena. */
static const uint8_t *expected_store(void)
{
    if (!app.up_open && SR_APP_SCENE_CAPACITY > SR_APP_ARENA_SIZE) {
        return app.staging[app.active ^ 1u];
    }
    return app.arena[app.active ^ 1u].bytes;
}

static void test_adaptive_progressive(void)
{
    static sr_panel_t panel;
    static const char *opts_text =
        "CAPTURE options: samples 1, 4, 9 or 16; dither, adaptive, progressive 0..2";
    const uint8_t *spare;
    uint32_t f;
    int err;

    /* no panel: adaptive (the arena holds the corners), no progressive */
    start(NULL);
    f = hello_features();
    CHECK((f & SR_LINK_FEAT_ADAPTIVE) != 0 && (f & SR_LINK_FEAT_PROGRESSIVE) == 0,
          "features without a panel: 0x%lx", (unsigned long)f);
    CHECK(SR_APP_ARENA_SIZE >= SR_ADAPTIVE_BYTES(SR_APP_MAX_WIDTH), "the arena holds the corners");
    CHECK(capture_opts(12, 9, 0) == 0 && !app.rc.adaptive && !app.progressive,
          "the demo scene: neither");
    CHECK(capture_opts(12, 9, OPT_A(SR_LINK_OPT_ON)) == 0 && app.rc.adaptive == 1,
          "CAPTURE adaptive on reaches the renderer");
    spare = expected_store();
    CHECK((const uint8_t *)app.rc.corner == spare, "its samples in the spare memory");
    {
        /* an upload open: its blob buffer is in use, the arena is not */
        uint8_t hdr[8];
        sr_link_put32(hdr, 64u);
        sr_link_put32(hdr + 4, 0u);
        call(SR_PKT_UPLOAD_BEGIN, 95, hdr, 8);
        CHECK(app.up_open && capture_opts(12, 9, OPT_A(SR_LINK_OPT_ON)) == 0 &&
              (const uint8_t *)app.rc.corner == app.arena[app.active ^ 1u].bytes,
              "with an upload open, the samples in the spare arena");
        call(SR_PKT_UPLOAD_ABORT, 96, NULL, 0);
        CHECK(!app.up_open, "upload aborted");
    }
    CHECK(capture_opts(12, 9, (uint16_t)(OPT_A(SR_LINK_OPT_ON) | 4u)) == 0 && app.rc.adaptive == 1 &&
          app.rc.n == 2, "with samples 4 too");
    CHECK(capture_opts(12, 9, OPT_A(SR_LINK_OPT_OFF)) == 0 && !app.rc.adaptive, "adaptive off");
    CHECK(capture_opts(12, 9, OPT_P(SR_LINK_OPT_OFF)) == 0 && !app.progressive, "progressive off");
    err = capture_opts(12, 9, OPT_P(SR_LINK_OPT_ON));
    CHECK(err == SR_LINK_ERR_PAYLOAD &&
          last_text_is("CAPTURE options: this device has no progressive display"),
          "progressive on without a panel's rows() refused: %d", err);
    err = capture_opts(12, 9, OPT_A(3u));
    CHECK(err == SR_LINK_ERR_PAYLOAD && last_text_is(opts_text) &&
          sr_link_get16(got[n_got - 1].payload + 2) == OPT_A(3u), "adaptive 3 refused: %d", err);
    err = capture_opts(12, 9, OPT_P(3u));
    CHECK(err == SR_LINK_ERR_PAYLOAD && last_text_is(opts_text), "progressive 3 refused: %d", err);
    err = capture_opts(12, 9, (uint16_t)(1u << 11));
    CHECK(err == SR_LINK_ERR_PAYLOAD && last_text_is(opts_text), "bit 11 refused: %d", err);

    /* the scene's DISPLAY flags, and the options over them */
    upload_display(SR_DISPLAY_ADAPTIVE | SR_DISPLAY_PROGRESSIVE);
    CHECK(n_got > 0 && got[n_got - 1].type == (SR_PKT_UPLOAD_COMMIT | SR_PKT_RESPONSE),
          "a blob with DISPLAY loads");
    CHECK((app.scene.flags & (SR_SCENE_ADAPTIVE | SR_SCENE_PROGRESSIVE)) ==
          (SR_SCENE_ADAPTIVE | SR_SCENE_PROGRESSIVE), "both scene flags");
    CHECK(capture_opts(12, 9, 0) == 0 && app.rc.adaptive == 1 && !app.progressive,
          "the scene's adaptive; no progressive without rows()");
    CHECK((const uint8_t *)app.rc.corner == expected_store() &&
          (const uint8_t *)app.rc.corner != app.arena[app.active].bytes &&
          (const uint8_t *)app.rc.corner != app.staging[app.active],
          "after the upload, the other arena or blob buffer");
    CHECK(capture_opts(12, 9, OPT_A(SR_LINK_OPT_OFF)) == 0 && !app.rc.adaptive,
          "CAPTURE adaptive off over the scene's on");

    /* a panel with rows(): progressive, from the scene (RENDER) and CAPTURE */
    panel.ctx = &fp;
    panel.width = 24;
    panel.height = 20;
    panel.begin = fp_begin;
    panel.line = fp_line;
    panel.end = fp_end;
    panel.glass_line = NULL;
    panel.rows = fp_rows;
    start(&panel);
    f = hello_features();
    CHECK((f & (SR_LINK_FEAT_ADAPTIVE | SR_LINK_FEAT_PROGRESSIVE)) ==
          (SR_LINK_FEAT_ADAPTIVE | SR_LINK_FEAT_PROGRESSIVE), "features with rows(): 0x%lx",
          (unsigned long)f);
    CHECK(capture_opts(12, 9, OPT_P(SR_LINK_OPT_ON)) == 0 && app.progressive == 0,
          "CAPTURE progressive on is taken, and a streaming CAPTURE stays in plain order");
    CHECK(capture_opts(12, 9, 0) == 0 && !app.progressive, "the demo scene's: off");
    upload_display(SR_DISPLAY_PROGRESSIVE);
    {
        uint8_t req[4] = {0, 0, 0, 0};
        call(SR_PKT_RENDER, 93, req, 4);
        CHECK(n_got > 0 && got[n_got - 1].type == (SR_PKT_RENDER | SR_PKT_RESPONSE) &&
              app.progressive == 1 && !app.rc.adaptive, "RENDER takes the scene's progressive");
    }
    CHECK(capture_opts(12, 9, OPT_P(SR_LINK_OPT_OFF)) == 0 && !app.progressive,
          "CAPTURE progressive off over the scene's on");
    panel.rows = NULL;
}

int main(void)
{
    fp.fail_line = -1;
    test_hello();
    test_garbage();
    test_capture();
    test_panel_render();
    test_glass();
    test_camera_units();
    test_bad_upload_keeps_scene();
    test_count_error_names_the_section();
    test_write_failure_closes();
    test_capture_show();
    test_link_during_frames();
    test_boot_frame();
    test_row_order();
    test_progressive();
    test_glass_now();
    test_adaptive_progressive();
    CHECK(bad_out == 0, "the app never wrote a damaged frame");
    return sr_test_done("test_link_app");
}
