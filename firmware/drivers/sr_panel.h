/*
 * sr_panel.h - panels as data, and the generic MIPI-DCS driver that runs them.
 *
 * A panel is an sr_panel_desc_t: its init table, its glass size, per-rotation
 * MADCTL bits and column/row offsets, colour order, inversion and RGB565 byte
 * order. sr_mipi_* is the one driver for every table: it resets the panel,
 * plays the table over the bus seam (sr_bus.h), sets MADCTL and inversion for
 * the rotation, then per frame sets the window once (CASET, RASET, RAMWR) and
 * streams lines. line() hands line N to the bus asynchronously and returns,
 * so the caller renders line N+1 into its other buffer while N is on the wire
 * (two line buffers owned by the caller; the driver owns none).
 *
 * Rotation r turns the image r x 90 degrees clockwise on the glass as seen
 * with the panel in its native (rotation 0, portrait) orientation. At
 * rotation 1 and 3 width and height swap.
 */
#ifndef SR_PANEL_H
#define SR_PANEL_H

#include <stdint.h>
#include "sr_bus.h"

enum sr_panel_error {
    SR_EPANEL_ARG = -104,      /* NULL or malformed argument */
    SR_EPANEL_ROTATION = -105, /* rotation not 0..3 */
    SR_EPANEL_SIZE = -106,     /* frame size 0 or larger than the panel */
    SR_EPANEL_STATE = -107,    /* call out of order (line without begin, ...) */
    SR_EPANEL_LINE = -108,     /* line y not the next one, or w != frame width */
    SR_EPANEL_TABLE = -109     /* init table truncated */
};

/* Init table encoding, one command per entry:
 *   cmd, n | SR_INIT_DELAY?, n parameter bytes, [delay in ms if flagged]
 * n <= 0x7F. The table's length is in the descriptor (no end marker, so
 * command 0x00 stays usable). */
#define SR_INIT_DELAY 0x80u

/* sr_panel_desc_t.flags */
#define SR_PANEL_BGR    0x01u /* the glass has BGR subpixels: set MADCTL.BGR */
#define SR_PANEL_INVERT 0x02u /* the glass is inverted (IPS): send INVON */
#define SR_PANEL_PIX_LE 0x04u /* pixels least significant byte first (the
                                 init table sets the controller's endian bit) */
#define SR_PANEL_SSD0323 0x08u /* Solomon SSD0323 family instead of MIPI DCS:
                                 parameters go with DC low like commands, the
                                 window is 0x15 (columns in pairs of pixels)
                                 and 0x75 (rows) with no RAMWR, pixels are
                                 4-bit grey two to a byte (left pixel in the
                                 high nibble), rotation 0 only, no MADCTL or
                                 inversion commands */

/* Widest line of a 4-bit grey panel (the driver packs it in its own buffer). */
#define SR_PANEL_GREY_MAX 128u

/* MADCTL bits (MIPI DCS set_address_mode). */
#define SR_MADCTL_MY  0x80u /* row address order */
#define SR_MADCTL_MX  0x40u /* column address order */
#define SR_MADCTL_MV  0x20u /* row/column exchange */
#define SR_MADCTL_BGR 0x08u /* BGR colour order */

typedef struct {
    const char *name;          /* "st7789-240x240" */
    uint16_t width, height;    /* visible glass at rotation 0 (portrait) */
    const uint8_t *init;       /* init table (SR_INIT_DELAY encoding) */
    uint16_t init_len;         /* bytes in init */
    uint8_t madctl[4];         /* MY/MX/MV per rotation; BGR comes from flags */
    uint16_t x_off[4];         /* first visible column (CASET) per rotation */
    uint16_t y_off[4];         /* first visible row (RASET) per rotation */
    uint8_t flags;             /* SR_PANEL_* */
    uint32_t max_spi_hz;       /* fastest write clock the controller allows */
} sr_panel_desc_t;

/* Every panel this build knows, NULL-terminated, in name order. */
extern const sr_panel_desc_t *const sr_panels[];

/* The panel called name, or NULL. */
const sr_panel_desc_t *sr_panel_find(const char *name);

/* Driver state. Fields are read-only for callers. */
typedef struct {
    const sr_panel_desc_t *desc;
    const sr_bus_t *bus;
    uint16_t width, height;    /* panel size at this rotation */
    uint16_t win_w, win_h;     /* the current frame's window */
    uint16_t next_y;           /* the line line() expects next */
    uint8_t rotation;          /* 0..3 */
    uint8_t state;             /* SR_MIPI_* below */
    uint8_t pending;           /* 1: a write_pixels may still be on the bus */
    uint32_t cmd_bytes;        /* bytes sent with DC low since init */
    uint32_t data_bytes;       /* parameter bytes sent with DC high */
    uint32_t pixel_bytes;      /* pixel bytes sent */
    uint8_t grey[SR_PANEL_GREY_MAX / 2u]; /* SSD0323: the packed line */
} sr_mipi_t;

#define SR_MIPI_OFF   0u /* not initialised */
#define SR_MIPI_IDLE  1u /* initialised, between frames */
#define SR_MIPI_FRAME 2u /* window set, lines streaming */

/* Reset the panel (RESET pin low, high, wait), play its init table, set
 * MADCTL and inversion for rotation (0..3), switch the backlight on.
 * Returns 0, SR_EPANEL_* or the bus's SR_EBUS_* code. */
int sr_mipi_init(sr_mipi_t *dev, const sr_panel_desc_t *desc, const sr_bus_t *bus,
                 uint8_t rotation);

/* Change the rotation between frames (MADCTL only). Returns 0 or an error. */
int sr_mipi_set_rotation(sr_mipi_t *dev, uint8_t rotation);

/* Start a frame of w x h pixels (1..width, 1..height) at the top-left of
 * the glass as rotated: CASET, RASET, RAMWR. Returns 0 or an error. */
int sr_mipi_begin(sr_mipi_t *dev, uint16_t w, uint16_t h);

/* Send line y (0, 1, ... in order) of w (== the frame width) RGB565 pixels,
 * native uint16_t, red in bits 15..11. Waits for the previous line to leave
 * the bus, then starts this one and returns; px must stay unchanged until
 * the next sr_mipi_line() or sr_mipi_end() returns. */
int sr_mipi_line(sr_mipi_t *dev, uint16_t y, const uint16_t *px, uint16_t w);

/* Draw line y of the frame (w == the frame width pixels, as for line())
 * into rows y .. y+n-1 of its window (1 <= n <= frame height - y), in any
 * row order: a new row window (RASET with the rotation's row offset, then
 * RAMWR; the SSD0323's 0x75), the columns left as begin() set them, then
 * the line n times. Every copy but the last waits for the bus; the last
 * may still be on it when this returns, so px must stay unchanged until
 * the next sr_mipi_rows() or sr_mipi_end() returns. After it, line() is
 * refused until the next frame. Bus cost: 6 bytes of window a call (3 on
 * the SSD0323) plus n lines of pixels. A progressive frame of the app's
 * four passes (sr_app.h, sr_app_row_after) calls it once per row and sends
 * S = sum over rows of min(span, h - y) lines, spans 8, 4, 2, 1 by pass:
 * 2.5 h when h is a multiple of 8 (the sequential frame sends h), so
 * 11 + 6 h + 2 w S bytes on a MIPI panel (sr_mipi_frame_bytes is
 * 11 + 2 w h). Returns 0, SR_EPANEL_* or the bus's code. */
int sr_mipi_rows(sr_mipi_t *dev, uint16_t y, uint16_t n, const uint16_t *px, uint16_t w);

/* Wait until the bus is idle and close the frame (any lines not sent stay
 * as they were on the glass). Returns 0 or an error. */
int sr_mipi_end(sr_mipi_t *dev);

/* The same calls with a void *ctx (an sr_mipi_t *), shaped for the
 * app's panel seam (sr_panel_t in firmware/app/sr_app.h). */
int sr_mipi_seam_begin(void *ctx, uint16_t w, uint16_t h);
int sr_mipi_seam_line(void *ctx, uint16_t y, const uint16_t *px, uint16_t w);
int sr_mipi_seam_rows(void *ctx, uint16_t y, uint16_t n, const uint16_t *px, uint16_t w);
int sr_mipi_seam_end(void *ctx);

/* Bytes the driver puts on the bus for one w x h frame (window commands,
 * their parameters and the pixels), for bus-time estimates. */
uint32_t sr_mipi_frame_bytes(uint16_t w, uint16_t h);

/* The 4-bit grey level an SSD0323 panel shows for RGB565 pixel px: the
 * channels expanded to 8 bits as the simulator does ((r5*255+15)/31,
 * (g6*255+31)/63), luma (77 R + 150 G + 29 B + 128) >> 8, then
 * (Y*15 + 127) / 255. */
uint8_t sr_mipi_grey4(uint16_t px);

/* Short English text for an SR_EPANEL_* or SR_EBUS_* code. */
const char *sr_mipi_strerror(int err);

#endif /* SR_PANEL_H */
