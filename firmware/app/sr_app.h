/*
 * sr_app.h - the device program: boot scene, command loop over the serial
 * link, rendering to the panel and frame streaming.
 *
 * Portable: a board (or the simulator) fills the three seams below and
 * calls sr_app_init() then sr_app_run() (or sr_app_poll() from its own
 * loop). The protocol spoken on the transport is firmware/core/
 * LINK_PROTOCOL.md. All memory is inside sr_app_t, sized by the knobs
 * below; put it in static storage (it is large: two scene arenas and an
 * upload staging buffer).
 */
#ifndef SR_APP_H
#define SR_APP_H

#include <stdint.h>
#include "sr_config.h"
#include "sr_scene.h"
#include "sr_render.h"
#include "sr_link.h"

/* ---- knobs (override with -D or through SR_CONFIG) ---- */

/* Largest scene blob an upload may carry, in bytes (the "scene capacity"
 * HELLO reports). The app holds two blobs of this size: meshes are read in
 * place from the running scene's blob, so an upload goes to the other. */
#ifndef SR_APP_SCENE_CAPACITY
#define SR_APP_SCENE_CAPACITY 16384
#endif
/* Bytes of each of the two scene arenas. The in-memory records are at most
 * 6/5 of the blob's (spheres: 24 bytes for 20), hence the default, which
 * never exceeds what the object limits can use (a mesh's arrays stay in
 * its blob: it costs the arena only its bookkeeping). */
#ifndef SR_APP_ARENA_SIZE
#define SR_APP_ARENA_SIZE                                                                  \
    (SR_APP_SCENE_CAPACITY + SR_APP_SCENE_CAPACITY / 4 + 64 < SR_SCENE_ARENA_MAX             \
         ? SR_APP_SCENE_CAPACITY + SR_APP_SCENE_CAPACITY / 4 + 64                            \
         : SR_SCENE_ARENA_MAX)
#endif
/* Widest line the app renders (the two line buffers hold this many pixels). */
#ifndef SR_APP_MAX_WIDTH
#define SR_APP_MAX_WIDTH 320
#endif
/* Tallest frame the app renders. */
#ifndef SR_APP_MAX_HEIGHT
#define SR_APP_MAX_HEIGHT SR_MAX_SIZE
#endif
/* Largest request payload the device accepts (its receive buffer is this
 * plus SR_LINK_OVERHEAD); HELLO reports it and the host sizes upload
 * chunks from it. */
#ifndef SR_APP_MAX_PAYLOAD
#define SR_APP_MAX_PAYLOAD 512
#endif
/* Bytes read from the transport per call (into sr_app_t: what a frame
 * does not use stays there for after it). */
#ifndef SR_APP_READ_CHUNK
#define SR_APP_READ_CHUNK 64
#endif
/* 1: with a panel, sr_app_run() first draws the running (boot) scene on it,
 * a frame nobody asked for, serving the link between its rows like any
 * frame (LINK_PROTOCOL.md, "Requests during a frame"): HELLO, PING and
 * STATS are answered at once, anything else cuts it short. 0: the panel
 * stays dark until a host sends RENDER. Its cost at power-up: no RAM, no
 * flash to speak of, and one frame of the boot scene in time (the built-in
 * demo at 240 x 240 is 105 M Cortex-M3 instructions, some 3 s on a 125 MHz
 * Pico), during which the link answers as in any frame and which the first
 * command other than HELLO, PING or STATS cuts short. The app reads it into
 * app->boot_frame, which a board may change before sr_app_run(). */
#ifndef SR_APP_BOOT_FRAME
#define SR_APP_BOOT_FRAME 1
#endif

#if SR_APP_SCENE_CAPACITY < 64 || SR_APP_SCENE_CAPACITY > 16777215
#error "SR_APP_SCENE_CAPACITY must be 64..16777215 bytes"
#endif
#if SR_APP_MAX_WIDTH < 1 || SR_APP_MAX_WIDTH > SR_MAX_SIZE
#error "SR_APP_MAX_WIDTH must be 1..SR_MAX_SIZE"
#endif
#if SR_APP_MAX_HEIGHT < 1 || SR_APP_MAX_HEIGHT > SR_MAX_SIZE
#error "SR_APP_MAX_HEIGHT must be 1..SR_MAX_SIZE"
#endif
#if SR_APP_MAX_PAYLOAD < 64 || SR_APP_MAX_PAYLOAD > 65535
#error "SR_APP_MAX_PAYLOAD must be 64..65535 (upload chunks and CAMERA need 64)"
#endif
#if SR_APP_READ_CHUNK < 1 || SR_APP_READ_CHUNK > 1024
#error "SR_APP_READ_CHUNK must be 1..1024"
#endif
#if SR_APP_BOOT_FRAME != 0 && SR_APP_BOOT_FRAME != 1
#error "SR_APP_BOOT_FRAME must be 0 (panel dark until asked) or 1 (draw the boot scene)"
#endif

/* ---- seams ---- */

/* The link. */
typedef struct {
    void *ctx;
    /* Read up to n bytes into buf, waiting at most timeout_ms for the first.
     * Returns bytes read, 0 on timeout, < 0 when the link is closed/failed.
     * With timeout_ms 0 it must return at once when nothing is waiting: a
     * frame calls it so between rows. */
    int32_t (*read)(void *ctx, uint8_t *buf, uint32_t n, uint32_t timeout_ms);
    /* Write all n bytes. Returns bytes written or < 0. */
    int32_t (*write)(void *ctx, const uint8_t *buf, uint32_t n);
} sr_transport_t;

/* The panel, implemented by firmware/drivers (the app accepts NULL: no
 * panel). */
typedef struct {
    void *ctx;
    uint16_t width, height;  /* in the current rotation */
    /* Set the window (w x h at the origin) once per frame, RAMWR. */
    int (*begin)(void *ctx, uint16_t w, uint16_t h);
    /* Start sending line y: w pixels of native uint16 RGB565 (red in bits
     * 15..11). px stays valid until the next line()/end(): the app renders
     * line y+1 into its other buffer meanwhile. */
    int (*line)(void *ctx, uint16_t y, const uint16_t *px, uint16_t w);
    /* Wait until the bus is idle. */
    int (*end)(void *ctx);
    /* Optional (NULL): read back what the glass shows in row y (first w
     * pixels), for boards whose panel is a virtual-panel decoder (QEMU);
     * CAPTURE then streams the glass instead of the render. */
    int (*glass_line)(void *ctx, uint16_t y, uint16_t *px, uint16_t w);
    /* Optional (NULL: no progressive frames): like line(), but row y of
     * the frame is drawn into rows y .. y+n-1 of the glass (the rows
     * below it that a progressive frame has not rendered yet), in any
     * row order within the frame begin() opened. */
    int (*rows)(void *ctx, uint16_t y, uint16_t n, const uint16_t *px, uint16_t w);
} sr_panel_t;

typedef struct {
    const char *board;              /* "sim", "mps2-an385", ... (<= 32 chars) */
    uint32_t (*counter)(void);      /* free-running counter for STATS (may be NULL) */
    uint8_t counter_is_instructions;/* 1: counts instructions (QEMU icount); 2: core clock
                                     * cycles (SysTick); 0: microseconds */
    uint32_t counter_scale;         /* instructions (or us) per counter tick */
    uint16_t clock_mhz;             /* the core clock the cycles count, in MHz (STATS,
                                     * so the host can give milliseconds); 0: not given */
} sr_board_info_t;

/* ---- errors (app-level; the wire codes are in LINK_PROTOCOL.md) ---- */
enum sr_app_error {
    SR_EAPP_NULL = -80,      /* NULL app, transport or board */
    SR_EAPP_BOOT = -81,      /* the built-in demo blob does not load */
    SR_EAPP_CLOSED = -82     /* the transport reported closed */
};

/* The built-in boot scene (generated from scenes/demo.toml by the build). */
extern const uint8_t sr_demo_blob[];
extern const uint32_t sr_demo_blob_len;

/* ---- state ---- */
typedef struct {
    const sr_transport_t *link;
    sr_panel_t *panel;
    const sr_board_info_t *board;

    sr_link_rx_t rx;
    sr_link_tx_t tx;
    uint8_t rx_buf[SR_APP_MAX_PAYLOAD + SR_LINK_OVERHEAD];
    /* Bytes read and not yet fed to the decoder: in[in_pos..in_len). */
    uint8_t in[SR_APP_READ_CHUNK];
    uint16_t in_pos, in_len;

    /* The frame in progress: the request it answers (serving 0: the boot
     * frame), and a packet that arrived during it and ends it, held (its
     * payload in rx_buf: no byte is fed until it is handled). */
    uint8_t serving, serve_type;
    uint16_t serve_seq;
    uint8_t held_valid;
    sr_link_packet_t held;
    uint8_t boot_frame;            /* 1: sr_app_run() draws the boot scene first */
    uint8_t progressive;           /* 1: the frame being drawn goes to the panel in
                                      interlaced passes (scene or CAPTURE option);
                                      cleared for a frame that cannot (no rows()
                                      op, a CAPTURE that streams), so during a
                                      frame it is the row order in use */

    /* The running scene lives in arena[active]; an upload is staged, then
     * loaded into arena[!active] and swapped in only if it is valid. */
    sr_scene_t scene;
    uint32_t scene_crc;            /* blob CRC of the running scene */
    uint32_t scene_len;            /* blob length of the running scene */
    uint8_t active;
    sr_vec3_t look_at;             /* Q16.16, the last CAMERA target */
    uint8_t look_at_known;         /* 0 until a CAMERA gave look_at */
    union { uint32_t align; uint8_t bytes[SR_APP_ARENA_SIZE]; } arena[2];

    /* The blobs: staging[active] is the running scene's (unless it is the
     * boot scene, in flash), an upload fills staging[!active]. */
    uint8_t staging[2][SR_APP_SCENE_CAPACITY];
    uint32_t up_total, up_crc, up_received;
    uint8_t up_open;

    /* Rendering. */
    sr_render_t rc;
    uint16_t line[2][SR_APP_MAX_WIDTH];
    uint8_t rle[2 * SR_APP_MAX_WIDTH + 4]; /* one run-length coded row */

    /* The last completed frame (STATS), and the one in progress (fr_*:
     * copied to st_* when it completes, so a STATS answered during a frame
     * describes the one before). */
    uint32_t st_ticks;             /* counter ticks inside sr_render_line*() */
    uint32_t st_frame_ticks;       /* ticks for the whole frame (bus included) */
    uint32_t st_rays, st_tests;
    uint16_t st_width, st_height, st_lines;
    uint8_t st_valid, st_kind;
    uint32_t st_pass1_ticks;       /* frame ticks to the end of the first pass
                                      (progressive), else 0 */
    uint32_t fr_ticks, fr_frame_ticks, fr_pass1_ticks;
    uint16_t fr_width, fr_height, fr_lines;
    uint8_t fr_kind;

    /* Link health counters (reported in STATS). */
    uint32_t bad_frames, packets;
    uint32_t cut_frames;           /* frames cut short by a request */
    uint8_t closed;                /* the transport failed; poll returns CLOSED */

    /* Optional board hook (NULL: sr_render_line_rgb565): renders line y of
     * the frame rc was begun for into buf, e.g. with a second core. It must
     * produce what sr_render_line_rgb565 would and add its rays and tests
     * to rc. Set with sr_app_set_line_renderer after sr_app_init. */
    int (*line_fn)(void *ctx, sr_render_t *rc, uint16_t y, uint16_t *buf);
    void *line_ctx;
} sr_app_t;

/* Set up app over the seams (panel may be NULL) and load the boot scene.
 * Returns 0, SR_EAPP_NULL or SR_EAPP_BOOT. The seams must outlive app. */
int sr_app_init(sr_app_t *app, const sr_transport_t *link, sr_panel_t *panel,
                const sr_board_info_t *board);

/* Render lines through fn(ctx, ...) instead of sr_render_line_rgb565 (see
 * line_fn above); NULL restores the default. */
void sr_app_set_line_renderer(sr_app_t *app,
                              int (*fn)(void *ctx, sr_render_t *rc, uint16_t y, uint16_t *buf),
                              void *ctx);

/* The row rendered after row y of an h-row frame (h when y is the last):
 * y + 1, or with progressive != 0 the next in the four passes of a
 * progressive frame - rows 0 mod 8, then 4 mod 8, 2 mod 4, then the odd
 * rows, each pass top down - which draw each row into 8, 4, 2 and 1 rows
 * of the glass (clipped to h). A frame starts at row 0 in either order.
 * For the app's frame loop and for a board's line_fn that renders ahead
 * (app->progressive says which order the frame being drawn uses). */
uint16_t sr_app_row_after(uint16_t y, uint16_t h, int progressive);

/* The glass rows row y of an h-row progressive frame is drawn into
 * (y .. y+n-1): 8, 4, 2 or 1 by its pass, clipped to h; 0 if y >= h. */
uint16_t sr_app_row_span(uint16_t y, uint16_t h);

/* Forget any partial frame and abort an upload in progress (the running
 * scene stays); call when the transport is re-opened (a new connection). */
void sr_app_reset_link(sr_app_t *app);

/* Read what the transport has (waiting at most timeout_ms; not at all while
 * bytes of an earlier read are left) and handle every complete packet.
 * A frame (RENDER, CAPTURE) reads the link between its rows with timeout
 * 0 and answers HELLO, PING and STATS at once; any other packet ends it at
 * that row (its requester gets ERROR INTERRUPTED) and is handled after it.
 * Returns 0, or SR_EAPP_CLOSED when the transport is closed. */
int sr_app_poll(sr_app_t *app, uint32_t timeout_ms);

/* The boot frame (app->boot_frame, SR_APP_BOOT_FRAME) if it is due, then
 * sr_app_poll() until the transport is closed; returns SR_EAPP_CLOSED (or
 * SR_EAPP_NULL). */
int sr_app_run(sr_app_t *app);

#endif /* SR_APP_H */
