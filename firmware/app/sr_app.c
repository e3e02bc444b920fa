/*
 * sr_app.c - the device's command loop.
 *
 * Bytes from the transport go one at a time through the link decoder
 * (sr_link.c); a complete packet is handled - its response, and for
 * CAPTURE the stream of scanlines. A damaged frame (bad COBS, CRC, length,
 * oversize) gets an ERROR with seq SR_LINK_SEQ_UNKNOWN, so the host can
 * retransmit at once instead of waiting out its timeout; the decoder
 * resynchronises on the next 0x00 by construction, so no input can wedge
 * the loop.
 *
 * The link is served during frames too: between rows, and only while no
 * packet is open on the way out, between_rows() reads what the transport
 * has (timeout 0: one call a row when nothing came) into app->in, the
 * same buffer the idle loop reads into, and feeds it on. HELLO, PING and
 * STATS are answered there and then; a resend of the request being served
 * (same type and seq) is dropped, its answer is on the way; any other
 * packet is held (app->held; its payload stays in rx_buf because no byte
 * is fed until it is handled, and the rest of the read stays in app->in)
 * and the frame stops at that row: the panel frame ended, its requester
 * told INTERRUPTED. The held packet is then handled as if it came while
 * idle, and the bytes after it follow in order. So nothing is lost or
 * reordered, and a damaged frame still gets its NAK at once. CAMERA ends
 * a frame like an upload does: it is only ever followed by a new frame,
 * so the old one is stale, and its check runs sr_render_begin() on app->rc,
 * the running frame's state. STATS during a frame reports the frame before
 * (fr_* accumulate, st_* change only when a frame completes).
 *
 * The boot frame: with a panel (and app->boot_frame), sr_app_run() first
 * draws the running scene on it, a frame that answers no request and is
 * served and cut short like any other.
 *
 * Every request is idempotent, so a host may resend one whose response was
 * lost: a chunk rewrites bytes at its offset (offsets beyond what has
 * arrived are refused, which is what makes chunks arrive in order), and a
 * COMMIT repeated after it succeeded matches the running scene's length
 * and CRC and is answered OK again.
 *
 * Atomic upload: chunks fill the blob buffer the running scene does not
 * use (staging[!active]: a mesh is drawn from its blob in place); COMMIT
 * checks the whole-blob CRC the host announced, then sr_scene_load()s the
 * staged blob into the arena that is not in use. Only when that returns 0 does `scene` (a copy of the
 * new sr_scene_t) and `active` change, so a failed, corrupted or
 * interrupted upload leaves the old scene rendering.
 *
 * CAMERA carries the pose in the scene's own (user) units as IEEE-754
 * binary32 bit patterns; point_from_f32() (by f32_to_fixed64()) turns them
 * into Q16.16 scene space (x 2^scale_log2, less the scene's ORIGIN) with
 * integer shifts only, rounding to nearest and refusing NaN, infinities
 * and anything past SR_COORD_MAX, so a kilometre scene, a millimetre scene
 * and one the compiler moved to the origin all land where it put them.
 *
 * CAPTURE streams each row as soon as it is rendered: the streaming encoder
 * takes the pixels straight from the line buffer, so no frame (and no
 * packet) is ever held in RAM. With the RLE flag each row is first
 * PackBits-coded into a one-row buffer and sent coded only if that is
 * shorter. With SHOW (and a panel that is not glass, where the frame is
 * drawn first and then read back) each row also goes to the panel; a
 * panel frame has to start at row 0, so rows above y0 (a host asking
 * again for rows it lost) are rendered to the panel first, unstreamed,
 * with PROGRESS. Every way out of a capture - a render or panel error, a
 * closed link - ends the panel frame it began, so the next RENDER or
 * CAPTURE finds the panel idle.
 *
 * STATS: the board's counter is read around each sr_render_line*() call
 * only, so the figure is rendering work, not link or bus time.
 */
#include "sr_app.h"
#include "sr_crc.h"

#include <stddef.h>
#include <string.h>

#define FIRMWARE_VERSION "0.1.0"
#define LINES_PER_PROGRESS 16u

static uint32_t ticks_now(const sr_app_t *app)
{
    return (app->board->counter != NULL) ? app->board->counter() : 0u;
}

static int32_t tx_sink(void *ctx, const uint8_t *buf, uint32_t n)
{
    sr_app_t *app = (sr_app_t *)ctx;
    uint32_t done = 0;
    while (done < n) {
        int32_t w = app->link->write(app->link->ctx, buf + done, n - done);
        if (w <= 0) {
            app->closed = 1;
            return -1;
        }
        done += (uint32_t)w;
    }
    return (int32_t)n;
}

static void send(sr_app_t *app, uint8_t type, uint16_t seq, const uint8_t *p, uint16_t len)
{
    (void)sr_link_tx_packet(&app->tx, type, seq, p, len);
}

static void send_ok(sr_app_t *app, const sr_link_packet_t *req, const uint8_t *p, uint16_t len)
{
    send(app, (uint8_t)(req->type | SR_PKT_RESPONSE), req->seq, p, len);
}

/* Decimal text of v appended at s[*k], bounded by cap. */
static void put_dec(char *s, uint32_t *k, uint32_t cap, uint32_t v)
{
    char tmp[10];
    uint32_t n = 0;
    do {
        tmp[n++] = (char)('0' + (char)(v % 10u));
        v /= 10u;
    } while (v != 0u && n < sizeof tmp);
    while (n > 0u && *k + 1u < cap) {
        s[(*k)++] = tmp[--n];
    }
}

/* ERROR: code u16, detail i16, text. Each "%u" in text takes the next of
 * the n values v[] (a tiny formatter: the core has no printf). */
static void send_error_v(sr_app_t *app, uint16_t seq, uint16_t code, int16_t detail,
                         const char *text, const uint32_t *v, uint32_t nv)
{
    uint8_t p[4 + 80];
    uint32_t k = 0, n = 0, i = 0;
    char *t = (char *)(p + 4);
    sr_link_put16(p, code);
    sr_link_put16(p + 2, (uint16_t)detail);
    while (text[n] != '\0' && k + 1u < 80u) {
        if (text[n] == '%' && text[n + 1] == 'u') {
            put_dec(t, &k, 80u, i < nv ? v[i] : 0u);
            i++;
            n += 2;
        } else {
            t[k++] = text[n++];
        }
    }
    send(app, SR_PKT_ERROR, seq, p, (uint16_t)(4u + k));
}

static void send_error_ab(sr_app_t *app, uint16_t seq, uint16_t code, int16_t detail,
                          const char *text, uint32_t a, uint32_t b)
{
    const uint32_t v[2] = { a, b };
    send_error_v(app, seq, code, detail, text, v, 2u);
}

static void send_error(sr_app_t *app, uint16_t seq, uint16_t code, int16_t detail, const char *text)
{
    send_error_v(app, seq, code, detail, text, NULL, 0u);
}

/* ---- boot ---- */

int sr_app_init(sr_app_t *app, const sr_transport_t *link, sr_panel_t *panel,
                const sr_board_info_t *board)
{
    int err;
    if (app == NULL || link == NULL || board == NULL || link->read == NULL ||
        link->write == NULL) {
        return SR_EAPP_NULL;
    }
    memset(app, 0, sizeof *app);
    app->link = link;
    app->panel = panel;
    app->board = board;
    sr_link_rx_init(&app->rx, app->rx_buf, sizeof app->rx_buf);
    sr_link_tx_init(&app->tx, tx_sink, app);
    err = sr_scene_load(&app->scene, sr_demo_blob, sr_demo_blob_len, app->arena[0].bytes,
                        SR_APP_ARENA_SIZE);
    if (err) {
        return SR_EAPP_BOOT;
    }
    app->active = 0;
    app->boot_frame = (uint8_t)(SR_APP_BOOT_FRAME && panel != NULL);
    app->scene_len = sr_demo_blob_len;
    app->scene_crc = sr_crc32(0u, sr_demo_blob, sr_demo_blob_len);
    return 0;
}

void sr_app_reset_link(sr_app_t *app)
{
    sr_link_rx_reset(&app->rx);
    sr_link_tx_init(&app->tx, tx_sink, app); /* a packet cut off by a failed write */
    app->in_pos = 0;
    app->in_len = 0;
    app->held_valid = 0;
    app->up_open = 0;
    app->closed = 0;
}

/* ---- HELLO, PING, STATS ---- */

/* Adaptive sampling keeps its corner rows in the spare scene arena,
 * arena[!active]: nothing else touches it while a frame runs. The loader
 * writes it only at UPLOAD_COMMIT, and a COMMIT (like any request but
 * HELLO, PING and STATS) that comes during a frame cuts the frame first
 * (between_rows() holds it; it is handled once the frame has ended), and
 * every frame begins with sr_render_begin(), which drops the pointer the
 * frame before kept (after a COMMIT that is into the new scene's arena).
 * A board whose arena cannot hold a row of corners at its widest frame
 * has no adaptive sampling. */
#define APP_ADAPTIVE (SR_APP_ARENA_SIZE >= SR_ADAPTIVE_BYTES(SR_APP_MAX_WIDTH))

static int can_progressive(const sr_app_t *app)
{
    return app->panel != NULL && app->panel->rows != NULL;
}

static uint32_t features(const sr_app_t *app)
{
    uint32_t f = SR_LINK_FEAT_CAPTURE | SR_LINK_FEAT_CAMERA | SR_LINK_FEAT_RLE | SR_LINK_FEAT_OPTIONS;
    if (APP_ADAPTIVE) {
        f |= SR_LINK_FEAT_ADAPTIVE;
    }
    if (can_progressive(app)) {
        f |= SR_LINK_FEAT_PROGRESSIVE;
    }
    if (app->panel != NULL) {
        f |= SR_LINK_FEAT_PANEL;
        if (app->panel->glass_line != NULL) {
            f |= SR_LINK_FEAT_GLASS;
        }
    }
    if (app->board->counter_is_instructions == 1u) {
        f |= SR_LINK_FEAT_INSTRUCTIONS;
    }
    return f;
}

static void frame_limit(const sr_app_t *app, int to_panel, uint16_t *w, uint16_t *h);

static void do_hello(sr_app_t *app, const sr_link_packet_t *req)
{
    uint8_t p[SR_LINK_HELLO_FIXED + 2u + SR_LINK_HELLO_BOARD_MAX + SR_LINK_HELLO_FIRMWARE_MAX];
    uint32_t k = SR_LINK_HELLO_FIXED, i;
    uint16_t mw, mh;
    const char *board = app->board->board != NULL ? app->board->board : "?";
    const char *fw = FIRMWARE_VERSION;
    memset(p, 0, sizeof p);
    sr_link_put16(p + SR_LINK_HELLO_VERSION, SR_LINK_VERSION);
    sr_link_put16(p + SR_LINK_HELLO_MAX_PAYLOAD, SR_APP_MAX_PAYLOAD);
    sr_link_put32(p + SR_LINK_HELLO_CAPACITY, SR_APP_SCENE_CAPACITY);
    sr_link_put32(p + SR_LINK_HELLO_FEATURES, features(app));
    sr_link_put16(p + SR_LINK_HELLO_PANEL_W, app->panel ? app->panel->width : 0u);
    sr_link_put16(p + SR_LINK_HELLO_PANEL_H, app->panel ? app->panel->height : 0u);
    p[SR_LINK_HELLO_PIXEL_FORMAT] = SR_LINK_PIXEL_RGB565;
    /* the largest frame: on a glass device every frame goes to the panel */
    frame_limit(app, app->panel != NULL && app->panel->glass_line != NULL, &mw, &mh);
    sr_link_put16(p + SR_LINK_HELLO_MAX_W, mw);
    sr_link_put16(p + SR_LINK_HELLO_SCENE_W, app->scene.width);
    sr_link_put16(p + SR_LINK_HELLO_SCENE_H, app->scene.height);
    sr_link_put32(p + SR_LINK_HELLO_SCENE_CRC, app->scene_crc);
    sr_link_put16(p + SR_LINK_HELLO_MAX_H, mh);
    p[SR_LINK_HELLO_SCALE_LOG2] = (uint8_t)app->scene.scale_log2;
    for (i = 0; i < SR_LINK_HELLO_BOARD_MAX && board[i] != '\0'; i++) {
        p[k + 1u + i] = (uint8_t)board[i];
    }
    p[k] = (uint8_t)i;
    k += 1u + i;
    /* fw is NUL-terminated; the loop stops there (cppcheck assumes 16) */
    /* cppcheck-suppress arrayIndexOutOfBoundsCond */
    for (i = 0; i < SR_LINK_HELLO_FIRMWARE_MAX && fw[i] != '\0'; i++) {
        /* cppcheck-suppress arrayIndexOutOfBounds */
        p[k + 1u + i] = (uint8_t)fw[i];
    }
    p[k] = (uint8_t)i;
    k += 1u + i;
    send_ok(app, req, p, (uint16_t)k);
}

static void do_stats(sr_app_t *app, const sr_link_packet_t *req)
{
    uint8_t p[SR_LINK_STATS_SIZE];
    memset(p, 0, sizeof p);
    p[0] = app->st_valid;
    p[1] = app->st_kind;
    p[2] = app->board->counter_is_instructions;
    p[3] = (app->board->counter != NULL) ? 1u : 0u;
    sr_link_put16(p + 4, app->st_width);
    sr_link_put16(p + 6, app->st_height);
    sr_link_put16(p + 8, app->st_lines);
    sr_link_put16(p + 10, app->board->clock_mhz);
    sr_link_put32(p + 12, app->st_ticks);
    sr_link_put32(p + 16, app->board->counter_scale);
    sr_link_put32(p + 20, app->st_rays);
    sr_link_put32(p + 24, app->st_tests);
    sr_link_put32(p + 28, app->bad_frames);
    sr_link_put32(p + 32, app->packets);
    sr_link_put32(p + 36, app->st_frame_ticks);
    sr_link_put32(p + 40, app->cut_frames);
    sr_link_put32(p + 44, app->st_pass1_ticks);
    send_ok(app, req, p, sizeof p);
}

/* ---- upload ---- */

static void do_upload_begin(sr_app_t *app, const sr_link_packet_t *req)
{
    uint8_t p[8];
    uint32_t total;
    if (req->len != 8u) {
        send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, 0, "UPLOAD_BEGIN needs 8 bytes");
        return;
    }
    total = sr_link_get32(req->payload);
    if (total == 0u || total > SR_APP_SCENE_CAPACITY) {
        app->up_open = 0;
        send_error_ab(app, req->seq, SR_LINK_ERR_TOO_BIG, 0,
                      "scene of %u bytes, capacity %u bytes", total, SR_APP_SCENE_CAPACITY);
        return;
    }
    app->up_total = total;
    app->up_crc = sr_link_get32(req->payload + 4);
    app->up_received = 0;
    app->up_open = 1;
    sr_link_put32(p, SR_APP_SCENE_CAPACITY);
    sr_link_put32(p + 4, SR_APP_MAX_PAYLOAD - 4u);
    send_ok(app, req, p, sizeof p);
}

static void do_upload_chunk(sr_app_t *app, const sr_link_packet_t *req)
{
    uint8_t p[4];
    uint32_t off, n;
    if (req->len < 4u) {
        send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, 0, "UPLOAD_CHUNK needs an offset");
        return;
    }
    if (!app->up_open) {
        send_error(app, req->seq, SR_LINK_ERR_NO_UPLOAD, 0, "no upload in progress");
        return;
    }
    off = sr_link_get32(req->payload);
    n = (uint32_t)req->len - 4u;
    if (off > app->up_received) {
        send_error_ab(app, req->seq, SR_LINK_ERR_OFFSET, 0,
                      "chunk at offset %u, expected at most %u", off, app->up_received);
        return;
    }
    if (n > app->up_total - off) {
        send_error_ab(app, req->seq, SR_LINK_ERR_OFFSET, 0,
                      "chunk ends at %u, past the announced %u bytes", off + n, app->up_total);
        return;
    }
    memcpy(app->staging[app->active ^ 1u] + off, req->payload + 4, (size_t)n);
    if (off + n > app->up_received) {
        app->up_received = off + n;
    }
    sr_link_put32(p, app->up_received);
    send_ok(app, req, p, sizeof p);
}

static void do_upload_commit(sr_app_t *app, const sr_link_packet_t *req)
{
    uint8_t p[12];
    uint32_t total, crc;
    int32_t need;
    int err;
    sr_scene_t fresh;
    const uint8_t *blob;

    if (req->len != 8u) {
        send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, 0, "UPLOAD_COMMIT needs 8 bytes");
        return;
    }
    total = sr_link_get32(req->payload);
    crc = sr_link_get32(req->payload + 4);
    if (!app->up_open) {
        if (total == app->scene_len && crc == app->scene_crc) {
            goto ok; /* a repeated COMMIT whose first answer was lost */
        }
        send_error(app, req->seq, SR_LINK_ERR_NO_UPLOAD, 0, "no upload in progress");
        return;
    }
    if (total != app->up_total || crc != app->up_crc) {
        app->up_open = 0;
        send_error(app, req->seq, SR_LINK_ERR_UPLOAD_CRC, 0, "commit does not match the upload begun");
        return;
    }
    if (app->up_received != total) {
        send_error_ab(app, req->seq, SR_LINK_ERR_INCOMPLETE, 0, "received %u of %u bytes",
                      app->up_received, total);
        return;
    }
    app->up_open = 0;
    blob = app->staging[app->active ^ 1u];
    if (sr_crc32(0u, blob, total) != crc) {
        send_error(app, req->seq, SR_LINK_ERR_UPLOAD_CRC, 0, "uploaded bytes fail their CRC");
        return;
    }
    need = sr_scene_arena_need(blob, total);
    if (need == SR_EBLOB_COUNT) {
        /* say which section and what this board takes: "10 lights; this
         * board takes 8" */
        uint8_t tag;
        uint16_t n, max;
        if (sr_scene_over_limit(blob, total, &tag, &n, &max)) {
            char text[64];
            const char *name = sr_scene_section_name(tag);
            const char *tail = "; this board takes %u";
            uint32_t k = 0, i;
            text[k++] = '%';
            text[k++] = 'u';
            text[k++] = ' ';
            for (i = 0; name[i] != '\0' && k < 40u; i++) {
                text[k++] = name[i];
            }
            for (i = 0; tail[i] != '\0' && k < sizeof text - 1u; i++) {
                text[k++] = tail[i];
            }
            text[k] = '\0';
            send_error_ab(app, req->seq, SR_LINK_ERR_SCENE, (int16_t)need, text, n, max);
            return;
        }
    }
    if (need < 0) {
        send_error(app, req->seq, SR_LINK_ERR_SCENE, (int16_t)need, sr_scene_strerror((int)need));
        return;
    }
    if ((uint32_t)need > SR_APP_ARENA_SIZE) {
        send_error_ab(app, req->seq, SR_LINK_ERR_ARENA, 0, "scene needs %u bytes of arena, %u here",
                      (uint32_t)need, SR_APP_ARENA_SIZE);
        return;
    }
    err = sr_scene_load(&fresh, blob, total, app->arena[app->active ^ 1u].bytes,
                        SR_APP_ARENA_SIZE);
    if (err) {
        send_error(app, req->seq, SR_LINK_ERR_SCENE, (int16_t)err, sr_scene_strerror(err));
        return;
    }
    app->scene = fresh;
    app->active ^= 1u;
    app->scene_len = total;
    app->scene_crc = crc;
    app->st_valid = 0;
    app->look_at_known = 0;
ok:
    sr_link_put16(p, app->scene.width);
    sr_link_put16(p + 2, app->scene.height);
    sr_link_put32(p + 4, app->scene_len);
    sr_link_put32(p + 8, app->scene_crc);
    send_ok(app, req, p, sizeof p);
}

static void do_upload_abort(sr_app_t *app, const sr_link_packet_t *req)
{
    app->up_open = 0;
    send_ok(app, req, NULL, 0);
}

/* ---- rendering ---- */

static void stats_begin(sr_app_t *app, uint8_t kind, uint16_t w, uint16_t h)
{
    app->fr_kind = kind;
    app->fr_width = w;
    app->fr_height = h;
    app->fr_lines = 0;
    app->fr_ticks = 0;
    app->fr_frame_ticks = 0;
    app->fr_pass1_ticks = 0;
}

/* The frame completed: it becomes the one STATS describes. */
static void stats_end(sr_app_t *app)
{
    app->st_kind = app->fr_kind;
    app->st_width = app->fr_width;
    app->st_height = app->fr_height;
    app->st_lines = app->fr_lines;
    app->st_ticks = app->fr_ticks;
    app->st_frame_ticks = app->fr_frame_ticks;
    app->st_pass1_ticks = app->fr_pass1_ticks;
    app->st_rays = app->rc.rays;
    app->st_tests = app->rc.tests;
    app->st_valid = 1;
}

void sr_app_set_line_renderer(sr_app_t *app,
                              int (*fn)(void *ctx, sr_render_t *rc, uint16_t y, uint16_t *buf),
                              void *ctx)
{
    app->line_fn = fn;
    app->line_ctx = ctx;
}

static int render_line(sr_app_t *app, uint16_t y, uint16_t *buf)
{
    uint32_t t0 = ticks_now(app);
    int err = app->line_fn != NULL ? app->line_fn(app->line_ctx, &app->rc, y, buf)
                                   : sr_render_line_rgb565(&app->rc, y, buf);
    app->fr_ticks += ticks_now(app) - t0;
    app->fr_lines++;
    return err;
}

/* ---- the link during a frame ---- */

static void handle(sr_app_t *app, const sr_link_packet_t *pkt);

/* Feed the unread bytes of the last read to the decoder until a packet is
 * complete (1, *pkt filled; its payload is valid until the next byte is
 * fed) or they run out (0). A damaged frame is answered (NAK) on the way. */
static int next_packet(sr_app_t *app, sr_link_packet_t *pkt)
{
    while (app->in_pos < app->in_len && !app->closed) {
        int r = sr_link_rx_feed(&app->rx, app->in[app->in_pos++], pkt);
        if (r == 1) {
            app->packets++;
            return 1;
        }
        if (r < 0) {
            app->bad_frames++;
            send_error(app, SR_LINK_SEQ_UNKNOWN,
                       r == SR_ELINK_OVERSIZE ? SR_LINK_ERR_OVERSIZE : SR_LINK_ERR_FRAME,
                       (int16_t)r, sr_link_strerror(r));
        }
    }
    return 0;
}

/* Read what the transport has into app->in, waiting at most timeout_ms;
 * only once the last read is used up. 0, or -1 when the link closed. */
static int read_more(sr_app_t *app, uint32_t timeout_ms)
{
    int32_t n;
    if (app->in_pos < app->in_len) {
        return 0;
    }
    n = app->link->read(app->link->ctx, app->in, sizeof app->in, timeout_ms);
    if (n < 0) {
        app->closed = 1;
        return -1;
    }
    app->in_pos = 0;
    app->in_len = (uint16_t)n;
    return 0;
}

/* HELLO, PING, STATS: answered at once, also in the middle of a frame.
 * Returns 1 when pkt was one of them. (Dispatched here, not through
 * handle(), so the call graph has no cycle: a frame never starts another.) */
static int answer_in_passing(sr_app_t *app, const sr_link_packet_t *pkt)
{
    switch (pkt->type) {
    case SR_PKT_HELLO: do_hello(app, pkt); return 1;
    case SR_PKT_PING: send_ok(app, pkt, pkt->payload, pkt->len); return 1;
    case SR_PKT_STATS: do_stats(app, pkt); return 1;
    default: return 0;
    }
}

/* Serve the link at a row boundary of a frame (no packet open on the way
 * out). Returns 0 to go on, 1 when the frame must stop: the link closed,
 * or a packet arrived that the frame cannot answer in passing (held). */
static int between_rows(sr_app_t *app)
{
    sr_link_packet_t pkt;
    if (app->held_valid || app->closed || read_more(app, 0u) != 0) {
        return 1;
    }
    while (next_packet(app, &pkt)) {
        if (answer_in_passing(app, &pkt)) {
            continue;
        } else if (!(app->serving && pkt.type == app->serve_type && pkt.seq == app->serve_seq)) {
            app->held = pkt;
            app->held_valid = 1;
            return 1;
        }
        /* else a resend of the request being served: its answer is coming */
    }
    return app->closed;
}

static const char *type_name(uint8_t t)
{
    switch (t) {
    case SR_PKT_UPLOAD_BEGIN: return "UPLOAD_BEGIN";
    case SR_PKT_UPLOAD_CHUNK: return "UPLOAD_CHUNK";
    case SR_PKT_UPLOAD_COMMIT: return "UPLOAD_COMMIT";
    case SR_PKT_UPLOAD_ABORT: return "UPLOAD_ABORT";
    case SR_PKT_RENDER: return "RENDER";
    case SR_PKT_CAPTURE: return "CAPTURE";
    case SR_PKT_CAMERA: return "CAMERA";
    default: return "type %u";
    }
}

/* The frame stopped before row `row` (between_rows said so). If a packet
 * cut it short, count it and tell the request waiting for the frame (if
 * any) which packet that was. */
static void frame_cut(sr_app_t *app, const sr_link_packet_t *req, uint16_t row)
{
    char text[64];
    const char *head = "frame cut short at row %u by ", *name, *tail = " seq %u";
    uint32_t k = 0, i, v[3];
    uint32_t nv = 0;
    if (!app->held_valid) {
        return; /* the link closed */
    }
    app->cut_frames++;
    if (req == NULL || app->closed) {
        return;
    }
    v[nv++] = row;
    name = type_name(app->held.type);
    if (name[0] == 't') {
        v[nv++] = app->held.type;
    }
    v[nv++] = app->held.seq;
    for (i = 0; head[i] != '\0'; i++) {
        text[k++] = head[i];
    }
    for (i = 0; name[i] != '\0'; i++) {
        text[k++] = name[i];
    }
    for (i = 0; tail[i] != '\0'; i++) {
        text[k++] = tail[i];
    }
    text[k] = '\0';
    send_error_v(app, req->seq, SR_LINK_ERR_INTERRUPTED, (int16_t)row, text, v, nv);
}

/* The largest frame the device renders: to the panel (RENDER, a glass
 * CAPTURE, CAPTURE with SHOW) the panel's size, else the line buffers' and
 * SR_APP_MAX_HEIGHT. */
static void frame_limit(const sr_app_t *app, int to_panel, uint16_t *w, uint16_t *h)
{
    *w = SR_APP_MAX_WIDTH;
    *h = SR_APP_MAX_HEIGHT;
    if (to_panel && app->panel != NULL) {
        *w = app->panel->width < *w ? app->panel->width : *w;
        *h = app->panel->height < *h ? app->panel->height : *h;
    }
}

/* Resolve the frame size: 0 means the default, which is always one the
 * device can do - the panel's for a frame to the panel; else the scene's,
 * or where that is over the limit, the panel's (the lm3s6965evb's OLED is
 * 128 x 64, its scene may be 240 x 240), else the scene's clipped to the
 * limit. A size over the limit is refused with the limit in the text.
 * Returns 0 or sends an error and returns -1. */
static int frame_size(sr_app_t *app, const sr_link_packet_t *req, uint16_t *w, uint16_t *h,
                      int to_panel)
{
    uint16_t mw, mh, dw, dh;
    if (to_panel && app->panel == NULL) {
        send_error(app, req->seq, SR_LINK_ERR_PANEL, 0, "no panel");
        return -1;
    }
    frame_limit(app, to_panel, &mw, &mh);
    if (to_panel) {
        dw = app->panel->width;
        dh = app->panel->height;
    } else {
        dw = app->scene.width;
        dh = app->scene.height;
        if ((dw > mw || dh > mh) && app->panel != NULL && app->panel->width <= mw &&
            app->panel->height <= mh) {
            dw = app->panel->width;
            dh = app->panel->height;
        }
    }
    if (*w == 0u) {
        *w = dw < mw ? dw : mw;
    }
    if (*h == 0u) {
        *h = dh < mh ? dh : mh;
    }
    if (*w < 1u || *w > mw || *h < 1u || *h > mh) {
        const uint32_t v[4] = { *w, *h, mw, mh };
        send_error_v(app, req->seq, SR_LINK_ERR_SIZE, 0,
                     to_panel ? "frame %ux%u does not fit the panel: at most %ux%u"
                              : "frame %ux%u is over the device's limit: at most %ux%u",
                     v, 4u);
        return -1;
    }
    return 0;
}

/* Adaptive sampling on or off for the frame rc was begun for (on only
 * where the board has it: APP_ADAPTIVE). */
static void set_adaptive(sr_app_t *app, int on)
{
    uint8_t *store = app->arena[app->active ^ 1u].bytes;
    uint32_t bytes = SR_APP_ARENA_SIZE;
    /* With no upload open the spare blob buffer, staging[!active], is free
     * as well (an UPLOAD_BEGIN or CHUNK during a frame cuts it first), and
     * where it is the larger it holds more sample rows: progressive passes
     * then trace fewer samples twice. */
    if (!app->up_open && SR_APP_SCENE_CAPACITY > SR_APP_ARENA_SIZE &&
        ((uintptr_t)app->staging[app->active ^ 1u] & 3u) == 0u) {
        store = app->staging[app->active ^ 1u];
        bytes = SR_APP_SCENE_CAPACITY;
    }
    (void)sr_render_set_adaptive(&app->rc, on && APP_ADAPTIVE, store, bytes);
}

/* Begin a frame of the running scene as the scene asks for it (adaptive,
 * progressive where the board can); req NULL: the boot frame, no error
 * sent. */
static int begin_frame(sr_app_t *app, const sr_link_packet_t *req, uint16_t w, uint16_t h)
{
    int err = sr_render_begin(&app->rc, &app->scene, w, h);
    if (err) {
        if (req != NULL) {
            send_error(app, req->seq,
                       (err == SR_ERENDER_CAMERA || err == SR_ERENDER_FOV) ? SR_LINK_ERR_CAMERA
                                                                          : SR_LINK_ERR_RENDER,
                       (int16_t)err, "the renderer refused the frame");
        }
        return err;
    }
    set_adaptive(app, (app->scene.flags & SR_SCENE_ADAPTIVE) != 0u);
    app->progressive = (uint8_t)((app->scene.flags & SR_SCENE_PROGRESSIVE) != 0u &&
                                 can_progressive(app));
    return 0;
}

/* An error about req's frame (none for the boot frame, req NULL). */
static void frame_error(sr_app_t *app, const sr_link_packet_t *req, uint16_t code,
                        const char *text)
{
    if (req != NULL) {
        send_error(app, req->seq, code, 0, text);
    }
}

/* PROGRESS after the k-th row rendered (0-based; the row itself in plain
 * order), every few rows, and at the end of each pass of a progressive
 * frame (last != 0): a long frame does not look like silence to the host
 * waiting for it. */
static void progress(sr_app_t *app, const sr_link_packet_t *req, uint16_t k, int last)
{
    if (req != NULL && (last || (k % LINES_PER_PROGRESS) == LINES_PER_PROGRESS - 1u)) {
        uint8_t p[2];
        sr_link_put16(p, k);
        send(app, SR_PKT_PROGRESS, req->seq, p, 2);
    }
}

/* The passes of a progressive frame: pass p starts at row first[p], takes
 * every step[p]-th row and draws each into span[p] rows of the glass. */
static const uint8_t pass_first[4] = { 0u, 4u, 2u, 1u };
static const uint8_t pass_step[4] = { 8u, 8u, 4u, 2u };
static const uint8_t pass_span[4] = { 8u, 4u, 2u, 1u };

static uint8_t pass_of(uint16_t y)
{
    return (y & 7u) == 0u ? 0u : (y & 7u) == 4u ? 1u : (y & 3u) == 2u ? 2u : 3u;
}

uint16_t sr_app_row_span(uint16_t y, uint16_t h)
{
    uint16_t n = pass_span[pass_of(y)];
    return y >= h ? 0u : (uint16_t)(n < h - y ? n : h - y);
}

uint16_t sr_app_row_after(uint16_t y, uint16_t h, int progressive)
{
    uint32_t next;
    uint8_t p;
    if (!progressive) {
        return (uint16_t)((uint32_t)y + 1u < h ? y + 1u : h);
    }
    p = pass_of(y);
    next = (uint32_t)y + pass_step[p];
    while (next >= h) {
        if (++p == 4u) {
            return h;
        }
        next = pass_first[p];
    }
    return (uint16_t)next;
}

/* Render the h rows to the panel, the next while one is on the bus, with
 * PROGRESS for req (NULL: the boot frame) and the link served between
 * rows. In plain order row y goes to line(); progressive (app->progressive,
 * kept only when the panel has rows()) the rows come in the four passes of
 * sr_app_row_after, each drawn by rows() over the rows below it that its
 * pass leaves for later, so the glass shows the whole picture, coarse,
 * after the first pass and every row is traced once. Returns 0, or -1
 * (error sent, or cut short; the panel frame ended). */
static int frame_to_panel(sr_app_t *app, const sr_link_packet_t *req, uint16_t w, uint16_t h)
{
    sr_panel_t *pn = app->panel;
    uint16_t y, k;
    int pass_end;
    uint32_t t0 = ticks_now(app);
    if (pn->rows == NULL) {
        app->progressive = 0;
    }
    if (pn->begin(pn->ctx, w, h) != 0) {
        frame_error(app, req, SR_LINK_ERR_PANEL, "panel begin failed");
        return -1;
    }
    for (y = 0, k = 0; y < h; k++) {
        uint16_t *buf = app->line[k & 1u];
        uint16_t next = sr_app_row_after(y, h, app->progressive);
        int err = render_line(app, y, buf);
        if (!err && app->progressive) {
            err = pn->rows(pn->ctx, y, sr_app_row_span(y, h), buf, w);
        } else if (!err) {
            err = pn->line(pn->ctx, y, buf, w);
        }
        if (err != 0) {
            (void)pn->end(pn->ctx);
            frame_error(app, req, SR_LINK_ERR_PANEL, "rendering to the panel failed");
            return -1;
        }
        /* a pass ends where the next row is above this one (or none is left) */
        pass_end = app->progressive && (next < y || next >= h);
        progress(app, req, k, pass_end);
        if (pass_end && pass_of(y) == 0u) {
            app->fr_pass1_ticks = ticks_now(app) - t0;
        }
        if (k + 1u < h && between_rows(app)) {
            (void)pn->end(pn->ctx);
            frame_cut(app, req, (uint16_t)(k + 1u));
            return -1;
        }
        y = next < h ? next : h;
    }
    if (pn->end(pn->ctx) != 0) {
        frame_error(app, req, SR_LINK_ERR_PANEL, "panel end failed");
        return -1;
    }
    app->fr_frame_ticks = ticks_now(app) - t0;
    return 0;
}

/* The boot frame: the running scene on the whole panel, for nobody. */
static void boot_frame(sr_app_t *app)
{
    uint16_t w, h;
    frame_limit(app, 1, &w, &h);
    app->serving = 0;
    if (begin_frame(app, NULL, w, h) != 0) {
        return;
    }
    stats_begin(app, SR_LINK_STATS_RENDER, w, h);
    if (frame_to_panel(app, NULL, w, h) == 0) {
        stats_end(app);
    }
}

static void do_render(sr_app_t *app, const sr_link_packet_t *req)
{
    uint8_t p[16];
    uint16_t w, h;
    if (req->len != 4u) {
        send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, 0, "RENDER needs 4 bytes");
        return;
    }
    w = sr_link_get16(req->payload);
    h = sr_link_get16(req->payload + 2);
    if (frame_size(app, req, &w, &h, 1) != 0 || begin_frame(app, req, w, h) != 0) {
        return;
    }
    stats_begin(app, SR_LINK_STATS_RENDER, w, h);
    if (frame_to_panel(app, req, w, h) != 0) {
        return;
    }
    stats_end(app);
    sr_link_put16(p, w);
    sr_link_put16(p + 2, h);
    sr_link_put32(p + 4, app->st_ticks);
    sr_link_put32(p + 8, app->st_rays);
    sr_link_put32(p + 12, app->st_frame_ticks);
    send_ok(app, req, p, sizeof p);
}

/* Stream w native RGB565 pixels as little-endian bytes. */
static void send_pixels(sr_app_t *app, const uint16_t *px, uint16_t w)
{
    uint8_t b[64];
    uint16_t i = 0;
    while (i < w) {
        uint32_t k = 0;
        while (i < w && k < sizeof b) {
            sr_link_put16(b + k, px[i++]);
            k += 2u;
        }
        (void)sr_link_tx_data(&app->tx, b, k);
    }
}

#define CAPTURE_SHOW SR_LINK_CAPTURE_SHOW
#define CAPTURE_RLE SR_LINK_CAPTURE_RLE
#define CAPTURE_GLASS_NOW SR_LINK_CAPTURE_GLASS_NOW

/* PackBits on 16-bit pixels: a control byte c < 0x80 is followed by c + 1
 * literal pixels, c >= 0x80 by one pixel repeated c - 0x80 + 2 times (runs
 * of 2..129). Returns the bytes written to out, or 0 when the coded row
 * would not be shorter than cap (then the row goes raw). */
static uint32_t rle_encode(const uint16_t *px, uint16_t w, uint8_t *out, uint32_t cap)
{
    uint32_t k = 0;
    uint16_t i = 0;
    while (i < w) {
        uint16_t run = 1;
        while ((uint32_t)i + run < w && px[i + run] == px[i] && run < 129u) {
            run++;
        }
        if (run >= 2u) {
            if (k + 3u >= cap) {
                return 0;
            }
            out[k] = (uint8_t)(0x80u + (run - 2u));
            sr_link_put16(out + k + 1u, px[i]);
            k += 3u;
            i = (uint16_t)(i + run);
        } else {
            uint16_t start = i, n = 0, j;
            while (i < w && n < 128u && !((uint32_t)i + 1u < w && px[i + 1u] == px[i])) {
                i++;
                n++;
            }
            if (k + 1u + 2u * n >= cap) {
                return 0;
            }
            out[k++] = (uint8_t)(n - 1u);
            for (j = 0; j < n; j++) {
                sr_link_put16(out + k, px[start + j]);
                k += 2u;
            }
        }
    }
    return k;
}

static void send_row(sr_app_t *app, const sr_link_packet_t *req, uint16_t y,
                     const uint16_t *buf, uint16_t w)
{
    uint8_t yb[2];
    uint32_t n = rle_encode(buf, w, app->rle, 2u * (uint32_t)w);
    sr_link_put16(yb, y);
    if (n != 0u) {
        (void)sr_link_tx_begin(&app->tx, SR_PKT_LINES_RLE, req->seq, (uint16_t)(2u + n));
        (void)sr_link_tx_data(&app->tx, yb, 2);
        (void)sr_link_tx_data(&app->tx, app->rle, n);
    } else {
        (void)sr_link_tx_begin(&app->tx, SR_PKT_LINES, req->seq, (uint16_t)(2u + 2u * w));
        (void)sr_link_tx_data(&app->tx, yb, 2);
        send_pixels(app, buf, w);
    }
    (void)sr_link_tx_end(&app->tx);
}

/* SHOW: begin the panel frame and draw rows 0..y0-1 into it (rendered,
 * not streamed). 0, or -1 with the error sent (or cut short) and no frame
 * left open. */
static int show_begin(sr_app_t *app, const sr_link_packet_t *req, uint16_t w, uint16_t h,
                      uint16_t y0)
{
    sr_panel_t *pn = app->panel;
    uint16_t y;
    if (pn->begin(pn->ctx, w, h) != 0) {
        send_error(app, req->seq, SR_LINK_ERR_PANEL, 0, "panel begin failed");
        return -1;
    }
    for (y = 0; y < y0; y++) {
        uint16_t *buf = app->line[y & 1u];
        if (render_line(app, y, buf) != 0 || pn->line(pn->ctx, y, buf, w) != 0) {
            (void)pn->end(pn->ctx);
            send_error(app, req->seq, SR_LINK_ERR_PANEL, 0, "rendering to the panel failed");
            return -1;
        }
        progress(app, req, y, 0);
        if (between_rows(app)) {
            (void)pn->end(pn->ctx);
            frame_cut(app, req, (uint16_t)(y + 1u));
            return -1;
        }
    }
    return 0;
}

/* GLASS_NOW: stream rows y0 .. y0+count-1 of the glass as it stands (a
 * frame cut short shows its passes so far), no frame rendered, STATS
 * untouched; the response's counts are 0. */
static void glass_now(sr_app_t *app, const sr_link_packet_t *req, uint16_t w, uint16_t h,
                      uint16_t y0, uint16_t count, uint16_t lpp, uint8_t flags)
{
    uint8_t p[20];
    uint16_t y;
    (void)h;
    for (y = y0; y < y0 + count; y++) {
        uint16_t *buf = app->line[y & 1u];
        uint16_t k = (uint16_t)(y - y0);
        if (app->panel->glass_line(app->panel->ctx, y, buf, w) != 0) {
            send_error(app, req->seq, SR_LINK_ERR_PANEL, 0, "reading the glass failed");
            return;
        }
        if ((flags & CAPTURE_RLE) != 0u) {
            send_row(app, req, y, buf, w);
        } else {
            if (k % lpp == 0u) {
                uint16_t n = (uint16_t)(count - k < lpp ? count - k : lpp);
                uint8_t yb[2];
                sr_link_put16(yb, y);
                (void)sr_link_tx_begin(&app->tx, SR_PKT_LINES, req->seq,
                                       (uint16_t)(2u + (uint32_t)n * w * 2u));
                (void)sr_link_tx_data(&app->tx, yb, 2);
            }
            send_pixels(app, buf, w);
            if (k % lpp == lpp - 1u || y + 1u == y0 + count) {
                (void)sr_link_tx_end(&app->tx);
            }
        }
        if (app->closed) {
            return;
        }
    }
    memset(p, 0, sizeof p);
    sr_link_put16(p, w);
    sr_link_put16(p + 2, h);
    sr_link_put16(p + 4, y0);
    sr_link_put16(p + 6, count);
    send_ok(app, req, p, sizeof p);
}

static void do_capture(sr_app_t *app, const sr_link_packet_t *req)
{
    uint8_t p[20];
    uint16_t w, h, y0, count, lpp, y, opts, samples, dither, adaptive, progressive;
    uint8_t flags;
    int glass, show;
    uint32_t t0;
    if (req->len != SR_LINK_CAPTURE_REQ_SIZE) {
        send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, 0, "CAPTURE needs 12 bytes");
        return;
    }
    opts = sr_link_get16(req->payload + 10);
    samples = (uint16_t)(opts & SR_LINK_OPT_SAMPLES_MASK);
    dither = (uint16_t)((opts >> SR_LINK_OPT_DITHER_SHIFT) & 3u);
    adaptive = (uint16_t)((opts >> SR_LINK_OPT_ADAPTIVE_SHIFT) & 3u);
    progressive = (uint16_t)((opts >> SR_LINK_OPT_PROGRESSIVE_SHIFT) & 3u);
    if ((opts & ~(SR_LINK_OPT_SAMPLES_MASK | (3u << SR_LINK_OPT_DITHER_SHIFT) |
                  (3u << SR_LINK_OPT_ADAPTIVE_SHIFT) | (3u << SR_LINK_OPT_PROGRESSIVE_SHIFT))) != 0u ||
        dither == 3u || adaptive == 3u || progressive == 3u ||
        (samples != 0u && samples != 1u && samples != 4u && samples != 9u && samples != 16u)) {
        send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, (int16_t)opts,
                   "CAPTURE options: samples 1, 4, 9 or 16; dither, adaptive, progressive 0..2");
        return;
    }
    /* on only where HELLO says the device can (the host checks first) */
    if ((adaptive == SR_LINK_OPT_ON && !APP_ADAPTIVE) ||
        (progressive == SR_LINK_OPT_ON && !can_progressive(app))) {
        send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, (int16_t)opts,
                   adaptive == SR_LINK_OPT_ON && !APP_ADAPTIVE
                       ? "CAPTURE options: this firmware has no adaptive sampling"
                       : "CAPTURE options: this device has no progressive display");
        return;
    }
    w = sr_link_get16(req->payload);
    h = sr_link_get16(req->payload + 2);
    y0 = sr_link_get16(req->payload + 4);
    count = sr_link_get16(req->payload + 6);
    lpp = req->payload[8];
    flags = req->payload[9];
    glass = (app->panel != NULL && app->panel->glass_line != NULL);
    if (frame_size(app, req, &w, &h, glass || (flags & CAPTURE_SHOW) != 0u) != 0) {
        return;
    }
    if (count == 0u && y0 < h) {
        count = (uint16_t)(h - y0);
    }
    if (lpp == 0u) {
        lpp = 1u;
    }
    if (y0 >= h || count > h - y0 || (uint32_t)lpp * w * 2u + 2u > SR_LINK_MAX_LEN) {
        send_error_ab(app, req->seq, SR_LINK_ERR_SIZE, 0, "rows %u+%u do not fit the frame",
                      y0, count);
        return;
    }
    if ((flags & CAPTURE_GLASS_NOW) != 0u) {
        if (!glass) {
            send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, 0,
                       "CAPTURE flag GLASS_NOW needs a device with the GLASS feature");
            return;
        }
        glass_now(app, req, w, h, y0, count, lpp, flags);
        return;
    }
    if (begin_frame(app, req, w, h) != 0) {
        return;
    }
    if (samples != 0u) {
        (void)sr_render_set_samples(&app->rc, (uint8_t)samples);
    }
    if (dither != 0u) {
        sr_render_set_dither(&app->rc, dither == SR_LINK_OPT_DITHER_ON);
    }
    /* after samples: set_samples forgets the corners, set_adaptive starts
     * them afresh (either order gives the same frame) */
    if (adaptive != 0u) {
        set_adaptive(app, adaptive == SR_LINK_OPT_ON);
    }
    if (progressive != 0u) {
        app->progressive = (uint8_t)(progressive == SR_LINK_OPT_ON);
    }
    stats_begin(app, SR_LINK_STATS_CAPTURE, w, h);
    t0 = ticks_now(app);
    if (!glass) {
        app->progressive = 0; /* rows stream (and SHOW draws them) in plain order */
    }
    if (glass && frame_to_panel(app, req, w, h) != 0) {
        return;
    }
    /* show: a panel frame is open and must be ended on every way out */
    show = !glass && (flags & CAPTURE_SHOW) != 0u;
    if (show && show_begin(app, req, w, h, y0) != 0) {
        return;
    }
    for (y = y0; y < y0 + count; y++) {
        uint16_t *buf = app->line[y & 1u];
        uint16_t k = (uint16_t)(y - y0);
        if (glass) {
            if (app->panel->glass_line(app->panel->ctx, y, buf, w) != 0) {
                send_error(app, req->seq, SR_LINK_ERR_PANEL, 0, "reading the glass failed");
                return;
            }
        } else {
            if (render_line(app, y, buf) != 0) {
                if (app->tx.open) {
                    (void)sr_link_tx_end(&app->tx); /* short: the host drops it */
                }
                if (show) {
                    (void)app->panel->end(app->panel->ctx);
                }
                send_error(app, req->seq, SR_LINK_ERR_RENDER, 0, "render_line failed");
                return;
            }
            if (show && app->panel->line(app->panel->ctx, y, buf, w) != 0) {
                if (app->tx.open) {
                    (void)sr_link_tx_end(&app->tx);
                }
                (void)app->panel->end(app->panel->ctx);
                send_error(app, req->seq, SR_LINK_ERR_PANEL, 0, "drawing on the panel failed");
                return;
            }
        }
        if ((flags & CAPTURE_RLE) != 0u) {
            send_row(app, req, y, buf, w);
        } else if (k % lpp == 0u) {
            uint16_t n = (uint16_t)(count - k < lpp ? count - k : lpp);
            uint8_t yb[2];
            sr_link_put16(yb, y);
            (void)sr_link_tx_begin(&app->tx, SR_PKT_LINES, req->seq,
                                   (uint16_t)(2u + (uint32_t)n * w * 2u));
            (void)sr_link_tx_data(&app->tx, yb, 2);
        }
        if ((flags & CAPTURE_RLE) == 0u) {
            send_pixels(app, buf, w);
            if (k % lpp == lpp - 1u || y + 1u == y0 + count) {
                (void)sr_link_tx_end(&app->tx);
            }
        }
        if (app->closed ||
            (!app->tx.open && y + 1u < y0 + count && between_rows(app))) {
            if (show) {
                (void)app->panel->end(app->panel->ctx);
            }
            frame_cut(app, req, (uint16_t)(y + 1u));
            return;
        }
    }
    if (show && app->panel->end(app->panel->ctx) != 0) {
        send_error(app, req->seq, SR_LINK_ERR_PANEL, 0, "panel end failed");
        return;
    }
    if (!glass) {
        app->fr_frame_ticks = ticks_now(app) - t0;
    }
    stats_end(app);
    sr_link_put16(p, w);
    sr_link_put16(p + 2, h);
    sr_link_put16(p + 4, y0);
    sr_link_put16(p + 6, count);
    sr_link_put32(p + 8, app->st_ticks);
    sr_link_put32(p + 12, app->st_rays);
    sr_link_put32(p + 16, app->st_frame_ticks);
    send_ok(app, req, p, sizeof p);
}

/* ---- camera ---- */

/* IEEE-754 binary32 `bits` times 2^shift, rounded to the nearest integer,
 * in 64 bits; 0 if |result| < 2^62, else -1 (also for NaN and infinities). */
static int f32_to_fixed64(uint32_t bits, int32_t shift, int64_t *out)
{
    int32_t e = (int32_t)((bits >> 23) & 0xFFu);
    uint64_t m = bits & 0x7FFFFFu, v;
    int32_t sh;
    if (e == 255) {
        return -1;
    }
    if (e == 0) {
        *out = 0; /* zero or subnormal: below any representable step */
        return 0;
    }
    m |= 0x800000u; /* value = m * 2^(e - 150) */
    sh = e - 150 + shift;
    if (sh >= 0) {
        if (sh > 38) {
            return -1; /* m < 2^24: at most 2^62 */
        }
        v = m << sh;
    } else if (sh < -25) {
        v = 0;
    } else {
        v = (m + ((uint64_t)1 << (-sh - 1))) >> (-sh);
    }
    *out = (bits >> 31) ? -(int64_t)v : (int64_t)v;
    return 0;
}

/* A point in the scene's own units (three binary32) to scene space: times
 * 2^shift, less the scene's ORIGIN; 0 if every coordinate is within
 * +-limit there, else -1. */
static int point_from_f32(const uint8_t *p, int32_t shift, const sr_scene_t *sc, uint32_t limit,
                          sr_vec3_t *v)
{
    int32_t c[3];
    uint32_t i;
    for (i = 0; i < 3u; i++) {
        int64_t x;
        if (f32_to_fixed64(sr_link_get32(p + 4u * i), shift, &x) != 0) {
            return -1;
        }
        /* both below 2^62 in magnitude: no overflow */
        x -= (int64_t)(((uint64_t)(uint32_t)sc->origin_hi[i] << 32) | sc->origin_lo[i]);
        if (x > (int64_t)limit || x < -(int64_t)limit) {
            return -1;
        }
        c[i] = (int32_t)x;
    }
    v->x = c[0];
    v->y = c[1];
    v->z = c[2];
    return 0;
}

/* A direction from three binary32 values: align the mantissas on the
 * largest exponent, then normalise to Q2.30. */
static int dir_from_f32(const uint8_t *p, sr_vec3_t *u)
{
    uint32_t bits[3];
    int32_t e[3], emax = 0, c[3];
    uint32_t i;
    sr_vec3_t v;
    for (i = 0; i < 3u; i++) {
        bits[i] = sr_link_get32(p + 4u * i);
        e[i] = (int32_t)((bits[i] >> 23) & 0xFFu);
        if (e[i] == 255) {
            return -1;
        }
        if (e[i] > emax) {
            emax = e[i];
        }
    }
    if (emax == 0) {
        return -1; /* zero (or subnormal) vector */
    }
    for (i = 0; i < 3u; i++) {
        int32_t d = emax - e[i];
        uint32_t m = (bits[i] & 0x7FFFFFu) | 0x800000u;
        if (e[i] == 0 || d > 24) {
            c[i] = 0;
        } else {
            c[i] = (int32_t)(m >> d);
            if (bits[i] >> 31) {
                c[i] = -c[i];
            }
        }
    }
    v.x = c[0];
    v.y = c[1];
    v.z = c[2];
    return sr_unit_normalize(u, &v) > 0 ? 0 : -1;
}

#define CAM_POSITION SR_LINK_CAMERA_POSITION
#define CAM_LOOK_AT SR_LINK_CAMERA_LOOK_AT
#define CAM_UP SR_LINK_CAMERA_UP
#define CAM_FOV SR_LINK_CAMERA_FOV

static void do_camera(sr_app_t *app, const sr_link_packet_t *req)
{
    uint8_t p[SR_LINK_CAMERA_RESP_SIZE];
    sr_camera_t cam = app->scene.camera;
    int32_t shift = SR_FX_SHIFT + (int32_t)app->scene.scale_log2;
    const uint32_t limit = (uint32_t)SR_COORD_MAX << SR_FX_SHIFT;
    uint32_t i;

    if (req->len != 0u && req->len != SR_LINK_CAMERA_REQ_SIZE) {
        send_error(app, req->seq, SR_LINK_ERR_PAYLOAD, 0, "CAMERA needs 0 or 44 bytes");
        return;
    }
    if (req->len == SR_LINK_CAMERA_REQ_SIZE) {
        const uint8_t *q = req->payload;
        uint8_t fl = q[0];
        sr_vec3_t pos = cam.position, look, up = cam.u;
        int32_t tan = cam.tan_half_fov;
        sr_scene_t trial;
        int err;
        if ((fl & CAM_POSITION) && point_from_f32(q + 4, shift, &app->scene, limit, &pos) != 0) {
            send_error(app, req->seq, SR_LINK_ERR_RANGE, 0, "position outside the scene's range");
            return;
        }
        if (fl & CAM_LOOK_AT) {
            if (point_from_f32(q + 16, shift, &app->scene, limit, &look) != 0) {
                send_error(app, req->seq, SR_LINK_ERR_RANGE, 1, "look_at outside the scene's range");
                return;
            }
        } else if (app->look_at_known) {
            look = app->look_at; /* keep the target */
        } else {
            /* keep the view direction: a target one unit ahead */
            look.x = pos.x + (cam.f.x >> (SR_UNIT_SHIFT - SR_FX_SHIFT));
            look.y = pos.y + (cam.f.y >> (SR_UNIT_SHIFT - SR_FX_SHIFT));
            look.z = pos.z + (cam.f.z >> (SR_UNIT_SHIFT - SR_FX_SHIFT));
        }
        if ((fl & CAM_UP) && dir_from_f32(q + 28, &up) != 0) {
            send_error(app, req->seq, SR_LINK_ERR_RANGE, 2, "up is zero or not finite");
            return;
        }
        if (fl & CAM_FOV) {
            int64_t t64;
            if (f32_to_fixed64(sr_link_get32(q + 40), SR_TAN_SHIFT, &t64) != 0 || t64 <= 0 ||
                t64 > INT32_MAX) {
                send_error(app, req->seq, SR_LINK_ERR_RANGE, 3, "fov must be in (0, 165] degrees (tan(fov/2) in (0, 8))");
                return;
            }
            tan = (int32_t)t64;
        }
        err = sr_camera_look_at(&cam, &pos, &look, &up, tan);
        if (err == SR_EBLOB_RANGE) {
            send_error(app, req->seq, SR_LINK_ERR_RANGE, (int16_t)err,
                       "camera outside the scene's range");
            return;
        }
        if (err) {
            send_error(app, req->seq, SR_LINK_ERR_CAMERA, (int16_t)err,
                       "camera at its target, or up parallel to the view");
            return;
        }
        /* the renderer uses the basis: recompute it from the new pose */
        if (sr_camera_look_at(&cam, &cam.position, &cam.look_at, &cam.up, cam.tan_half_fov) != 0) {
            send_error(app, req->seq, SR_LINK_ERR_CAMERA, 0,
                       "camera refused (at its target or up parallel to the view)");
            return;
        }
        trial = app->scene;
        trial.camera = cam;
        err = sr_render_begin(&app->rc, &trial, app->scene.width, app->scene.height);
        if (err) {
            send_error(app, req->seq, SR_LINK_ERR_CAMERA, (int16_t)err,
                       "the renderer refused the camera (fov too wide?)");
            return;
        }
        app->scene.camera = cam;
        app->look_at = look;
        if (fl & CAM_LOOK_AT) {
            app->look_at_known = 1;
        }
    }
    memset(p, 0, sizeof p);
    p[0] = (uint8_t)app->scene.scale_log2;
    p[1] = app->look_at_known;
    {
        const sr_camera_t *c = &app->scene.camera;
        const int32_t vals[15] = {
            c->position.x, c->position.y, c->position.z,
            c->f.x, c->f.y, c->f.z, c->r.x, c->r.y, c->r.z, c->u.x, c->u.y, c->u.z,
            app->look_at.x, app->look_at.y, app->look_at.z};
        for (i = 0; i < 15u; i++) {
            sr_link_put32(p + 4u + 4u * i, (uint32_t)vals[i]);
        }
    }
    sr_link_put32(p + 64, (uint32_t)app->scene.camera.tan_half_fov); /* Q4.28 */
    for (i = 0; i < 3u; i++) { /* the scene's ORIGIN, i64 */
        sr_link_put32(p + 68u + 8u * i, app->scene.origin_lo[i]);
        sr_link_put32(p + 72u + 8u * i, (uint32_t)app->scene.origin_hi[i]);
    }
    send_ok(app, req, p, sizeof p);
}

/* ---- loop ---- */

static void handle(sr_app_t *app, const sr_link_packet_t *pkt)
{
    if (answer_in_passing(app, pkt)) {
        return;
    }
    switch (pkt->type) {
    case SR_PKT_UPLOAD_BEGIN: do_upload_begin(app, pkt); break;
    case SR_PKT_UPLOAD_CHUNK: do_upload_chunk(app, pkt); break;
    case SR_PKT_UPLOAD_COMMIT: do_upload_commit(app, pkt); break;
    case SR_PKT_UPLOAD_ABORT: do_upload_abort(app, pkt); break;
    case SR_PKT_RENDER: do_render(app, pkt); break;
    case SR_PKT_CAPTURE: do_capture(app, pkt); break;
    case SR_PKT_CAMERA: do_camera(app, pkt); break;
    default:
        send_error_ab(app, pkt->seq, SR_LINK_ERR_TYPE, 0, "unknown packet type %u", pkt->type, 0u);
        break;
    }
}

/* Handle pkt as a request arriving while idle, then every packet that cut
 * its frame short (each was held with no byte fed after it). */
static void serve(sr_app_t *app, const sr_link_packet_t *pkt)
{
    sr_link_packet_t next = *pkt;
    for (;;) {
        app->serving = 1;
        app->serve_type = next.type;
        app->serve_seq = next.seq;
        handle(app, &next);
        app->serving = 0;
        if (!app->held_valid || app->closed) {
            return;
        }
        next = app->held;
        app->held_valid = 0;
    }
}

int sr_app_poll(sr_app_t *app, uint32_t timeout_ms)
{
    sr_link_packet_t pkt;
    if (app == NULL) {
        return SR_EAPP_NULL;
    }
    if (app->held_valid && !app->closed) { /* one that cut the boot frame short */
        pkt = app->held;
        app->held_valid = 0;
        serve(app, &pkt);
    }
    if (app->closed || read_more(app, timeout_ms) != 0) {
        return SR_EAPP_CLOSED;
    }
    while (next_packet(app, &pkt)) {
        serve(app, &pkt);
    }
    return app->closed ? SR_EAPP_CLOSED : 0;
}

int sr_app_run(sr_app_t *app)
{
    int r;
    if (app == NULL) {
        return SR_EAPP_NULL;
    }
    if (app->boot_frame && !app->closed) {
        app->boot_frame = 0;
        boot_frame(app);
    }
    do {
        r = sr_app_poll(app, 1000u);
    } while (r == 0);
    return r;
}
