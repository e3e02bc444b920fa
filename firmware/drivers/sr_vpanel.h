/*
 * sr_vpanel.h - a virtual MIPI-DCS panel: decodes the byte stream a driver
 * sends (DC low = command, DC high = data) into its own GRAM and shows what
 * the glass would show.
 *
 * The model is of the controller and the glass, not of the driver: a
 * controller (ST7789 or ILI9341 command set) with gram_w x gram_h of GRAM,
 * and a glass that shows the window glass_x, glass_y, glass_w x glass_h of
 * it, possibly with its columns wired mirrored, with RGB or BGR subpixels,
 * normally white (TN) or normally black (IPS, which needs INVON). MADCTL
 * MY/MX/MV map the address counters onto GRAM: MV exchanges column and row,
 * then MX mirrors the GRAM column and MY the GRAM row.
 *
 * Misuse is an error, not a picture: pixels with no RAMWR, parameters no
 * command expects, too few or too many parameters, unknown commands, a
 * window outside the GRAM or the glass, pixels before COLMOD set 16 bit,
 * commands during reset or too soon after SWRESET/reset/SLPOUT (5 ms) and
 * SLPOUT/SLPIN too soon after reset or each other (120 ms). The first error
 * sticks: every later call returns it, with the command and stream offset.
 *
 * Portable C99 with no allocation: the caller gives the GRAM memory. It is
 * compiled into the simulator and into the mps2-an385 firmware.
 */
#ifndef SR_VPANEL_H
#define SR_VPANEL_H

#include <stdint.h>
#include "sr_bus.h"

enum sr_vpanel_error {
    SR_EVP_ARG = -110,      /* NULL argument, unknown model, GRAM too small */
    SR_EVP_CMD = -111,      /* a command the controller does not know */
    SR_EVP_PARAM = -112,    /* too few or too many parameters for a command */
    SR_EVP_DATA = -113,     /* data (e.g. pixels) with no command expecting it */
    SR_EVP_WINDOW = -114,   /* CASET/RASET start > end, or beyond the GRAM */
    SR_EVP_OFFGLASS = -115, /* RAMWR window maps partly outside the glass */
    SR_EVP_COLMOD = -116,   /* pixels while COLMOD is not 16 bit/pixel */
    SR_EVP_TIMING = -117,   /* command too soon after reset/SWRESET/SLPOUT */
    SR_EVP_RESET = -118     /* command or data while RESET is held low */
};

#define SR_VP_ST7789  1u
#define SR_VP_ILI9341 2u

/* sr_vpanel_model_t.flags */
#define SR_VP_GLASS_BGR    0x01u /* BGR subpixels (needs MADCTL.BGR) */
#define SR_VP_GLASS_INVERT 0x02u /* normally black IPS (needs INVON) */
#define SR_VP_GLASS_MIRROR 0x04u /* glass column c shows GRAM column gram_w-1-c */

typedef struct {
    const char *name;
    uint8_t controller;               /* SR_VP_ST7789 / SR_VP_ILI9341 */
    uint8_t flags;                    /* SR_VP_GLASS_* */
    uint16_t gram_w, gram_h;          /* controller GRAM, columns x rows */
    uint16_t glass_x, glass_y;        /* glass window in GRAM (before mirror) */
    uint16_t glass_w, glass_h;
} sr_vpanel_model_t;

/* The model with this panel name (as in sr_panel_find), or NULL. */
const sr_vpanel_model_t *sr_vpanel_model_find(const char *name);

typedef struct {
    const sr_vpanel_model_t *model;
    uint16_t *gram;           /* gram_w * gram_h raw words as received */
    int err;                  /* first error, 0 if none */
    uint8_t err_cmd;          /* the command being decoded at the error */
    uint32_t err_offset;      /* stream byte offset of the error */
    uint32_t offset;          /* bytes decoded so far */
    uint8_t cmd;              /* command being decoded */
    uint8_t have_cmd;         /* 1 once a command has been seen */
    uint8_t nparam;           /* parameters received for cmd */
    uint8_t param[16];
    uint8_t in_reset;         /* RESET held low */
    uint8_t sleeping, display_on, inverted, madctl, colmod, colmod_set, le;
    uint16_t xs, xe, ys, ye;  /* CASET / RASET */
    uint16_t x, y;            /* RAMWR address counters */
    uint8_t ramwr;            /* 1: data bytes are pixels */
    uint8_t half;             /* 1: first byte of a pixel is in `hi` */
    uint8_t hi;
    uint16_t cmd_wait, sleep_wait; /* ms until any command / SLPOUT-SLPIN ok */
    uint32_t pixels;          /* pixels written since init */
    uint32_t commands;        /* commands decoded since init */
} sr_vpanel_t;

/* Power the panel on with model m over gram (at least gram_w*gram_h words).
 * The panel starts as after a hardware reset. Returns 0 or SR_EVP_ARG. */
int sr_vpanel_init(sr_vpanel_t *vp, const sr_vpanel_model_t *m, uint16_t *gram,
                   uint32_t gram_words);

/* RESET pin level: 0 holds the controller in reset; the rising edge resets
 * it (registers to defaults, sleeping, display off; GRAM kept). */
int sr_vpanel_pin_reset(sr_vpanel_t *vp, uint8_t level);

/* One command byte (DC low). Closes the previous command (checking its
 * parameter count). Returns 0 or the (sticky) error. */
int sr_vpanel_cmd(sr_vpanel_t *vp, uint8_t cmd);

/* n data bytes (DC high): parameters, or pixels after RAMWR. */
int sr_vpanel_data(sr_vpanel_t *vp, const uint8_t *data, uint32_t n);

/* ms milliseconds pass. */
void sr_vpanel_delay(sr_vpanel_t *vp, uint32_t ms);

/* Close the command in progress (as the next command would) and return the
 * sticky error: call before judging a stream. */
int sr_vpanel_sync(sr_vpanel_t *vp);

/* Row gy (0..glass_h-1) of the glass as the eye sees it, in the glass's
 * native orientation: glass_w RGB565 pixels (red in bits 15..11), black
 * while asleep or display off. Returns 0 or SR_EVP_ARG. */
int sr_vpanel_glass_line(const sr_vpanel_t *vp, uint16_t gy, uint16_t *out);

/* Row y of the glass as seen by a viewer who turned the panel with the
 * image (rotation 0..3, clockwise quarter turns; the same meaning as
 * sr_mipi rotations): w pixels from the top-left. Geometry only; it does
 * not look at MADCTL, so it shows the driver's mistakes. */
int sr_vpanel_view_line(const sr_vpanel_t *vp, uint8_t rotation, uint16_t y,
                        uint16_t *out, uint16_t w);

/* The sticky error (0 if none). */
int sr_vpanel_error(const sr_vpanel_t *vp);

/* Fill *bus with a bus seam that feeds vp (pixels as MSB-first bytes;
 * any decoder error comes back as SR_EBUS_PROTOCOL, the detail stays in
 * sr_vpanel_error(vp)). Backlight calls are accepted and ignored. */
void sr_vpanel_bus(sr_vpanel_t *vp, sr_bus_t *bus);

/* Short English text for an SR_EVP_* code. */
const char *sr_vpanel_strerror(int err);

#endif /* SR_VPANEL_H */
