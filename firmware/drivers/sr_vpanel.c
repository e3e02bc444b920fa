/*
 * sr_vpanel.c - the virtual panel's decoder.
 *
 * A byte-at-a-time state machine. A command byte closes the previous
 * command (checking it got at least its minimum of parameters), looks the
 * new one up in the controller's command list (unknown: error) and applies
 * parameterless commands at once. Data bytes are parameters up to the
 * command's maximum (one more is an error; fixed-length commands apply when
 * the last arrives), or pixels after RAMWR: two bytes a pixel (MSB first
 * unless the ST7789's RAMCTRL endian bit is set), written at the address
 * counters mapped through MADCTL, the counters running along the column
 * first and wrapping inside the CASET/RASET window as the controllers do.
 * GRAM holds the raw words; colour order and inversion are applied when
 * the glass is read, as the controller applies them on the way to the
 * glass. Time only passes through sr_vpanel_delay(), so every timing check
 * is conservative (a real bus also spends time sending bytes).
 */
#include <stddef.h>
#include <string.h>
#include "sr_vpanel.h"

#define MY 0x80u
#define MX 0x40u
#define MV 0x20u
#define BGR 0x08u

typedef struct {
    uint8_t cmd, min, max;
} cmd_spec_t;

#define ANY 0xFFu /* RAMWR: any number of pixel bytes */

/* Commands both controllers share, then each one's own. */
static const cmd_spec_t common_cmds[] = {
    { 0x00, 0, 0 },   /* NOP */
    { 0x01, 0, 0 },   /* SWRESET */
    { 0x10, 0, 0 },   /* SLPIN */
    { 0x11, 0, 0 },   /* SLPOUT */
    { 0x13, 0, 0 },   /* NORON */
    { 0x20, 0, 0 },   /* INVOFF */
    { 0x21, 0, 0 },   /* INVON */
    { 0x28, 0, 0 },   /* DISPOFF */
    { 0x29, 0, 0 },   /* DISPON */
    { 0x2A, 4, 4 },   /* CASET */
    { 0x2B, 4, 4 },   /* RASET */
    { 0x2C, 0, ANY }, /* RAMWR */
    { 0x36, 1, 1 },   /* MADCTL */
    { 0x37, 2, 2 },   /* VSCSAD */
    { 0x3A, 1, 1 },   /* COLMOD */
};

static const cmd_spec_t st7789_cmds[] = {
    { 0xB0, 2, 2 },   /* RAMCTRL */
    { 0xB2, 5, 5 },   /* PORCTRL */
    { 0xB7, 1, 1 },   /* GCTRL */
    { 0xBB, 1, 1 },   /* VCOMS */
    { 0xC0, 1, 1 },   /* LCMCTRL */
    { 0xC2, 1, 2 },   /* VDVVRHEN */
    { 0xC3, 1, 1 },   /* VRHS */
    { 0xC4, 1, 1 },   /* VDVS */
    { 0xC6, 1, 1 },   /* FRCTRL2 */
    { 0xD0, 2, 2 },   /* PWCTRL1 */
    { 0xE0, 14, 14 }, /* PVGAMCTRL */
    { 0xE1, 14, 14 }, /* NVGAMCTRL */
};

static const cmd_spec_t ili9341_cmds[] = {
    { 0x26, 1, 1 },   /* GAMSET */
    { 0xB1, 2, 2 },   /* FRMCTR1 */
    { 0xB6, 3, 4 },   /* DFUNCTR */
    { 0xC0, 1, 1 },   /* PWCTR1 */
    { 0xC1, 1, 1 },   /* PWCTR2 */
    { 0xC5, 2, 2 },   /* VMCTR1 */
    { 0xC7, 1, 1 },   /* VMCTR2 */
    { 0xCB, 5, 5 },   /* PWCTRA */
    { 0xCF, 3, 3 },   /* PWCTRB */
    { 0xE0, 15, 15 }, /* PGAMCTRL */
    { 0xE1, 15, 15 }, /* NGAMCTRL */
    { 0xE8, 3, 3 },   /* DTCA */
    { 0xEA, 2, 2 },   /* DTCB */
    { 0xED, 4, 4 },   /* PWRSEQ */
    { 0xF2, 1, 1 },   /* 3GAMMA enable */
    { 0xF7, 1, 1 },   /* PUMPRC */
};

static const sr_vpanel_model_t models[] = {
    { "ili9341-240x320", SR_VP_ILI9341, SR_VP_GLASS_BGR | SR_VP_GLASS_MIRROR,
      240, 320, 0, 0, 240, 320 },
    { "st7789-135x240", SR_VP_ST7789, SR_VP_GLASS_INVERT, 240, 320, 52, 40, 135, 240 },
    { "st7789-240x240", SR_VP_ST7789, SR_VP_GLASS_INVERT, 240, 320, 0, 0, 240, 240 },
    { "st7789-240x320", SR_VP_ST7789, SR_VP_GLASS_INVERT, 240, 320, 0, 0, 240, 320 },
};

const sr_vpanel_model_t *sr_vpanel_model_find(const char *name)
{
    size_t i;
    if (name == NULL) {
        return NULL;
    }
    for (i = 0; i < sizeof models / sizeof models[0]; i++) {
        if (strcmp(models[i].name, name) == 0) {
            return &models[i];
        }
    }
    return NULL;
}

static const cmd_spec_t *find_cmd(const sr_vpanel_t *vp, uint8_t cmd)
{
    const cmd_spec_t *own;
    size_t i, n;
    for (i = 0; i < sizeof common_cmds / sizeof common_cmds[0]; i++) {
        if (common_cmds[i].cmd == cmd) {
            return &common_cmds[i];
        }
    }
    if (vp->model->controller == SR_VP_ST7789) {
        own = st7789_cmds;
        n = sizeof st7789_cmds / sizeof st7789_cmds[0];
    } else {
        own = ili9341_cmds;
        n = sizeof ili9341_cmds / sizeof ili9341_cmds[0];
    }
    for (i = 0; i < n; i++) {
        if (own[i].cmd == cmd) {
            return &own[i];
        }
    }
    return NULL;
}

static int fail(sr_vpanel_t *vp, int err)
{
    if (vp->err == 0) {
        vp->err = err;
        vp->err_cmd = vp->cmd;
        vp->err_offset = vp->offset;
    }
    return vp->err;
}

static void reset_registers(sr_vpanel_t *vp)
{
    vp->have_cmd = 0;
    vp->nparam = 0;
    vp->sleeping = 1;
    vp->display_on = 0;
    vp->inverted = 0;
    vp->madctl = 0;
    vp->colmod = 0;
    vp->colmod_set = 0;
    vp->le = 0;
    vp->xs = 0;
    vp->xe = (uint16_t)(vp->model->gram_w - 1u);
    vp->ys = 0;
    vp->ye = (uint16_t)(vp->model->gram_h - 1u);
    vp->x = vp->y = 0;
    vp->ramwr = 0;
    vp->half = 0;
    vp->cmd_wait = 5;
    vp->sleep_wait = 120;
}

int sr_vpanel_init(sr_vpanel_t *vp, const sr_vpanel_model_t *m, uint16_t *gram,
                   uint32_t gram_words)
{
    if (vp == NULL || m == NULL || gram == NULL ||
        gram_words < (uint32_t)m->gram_w * m->gram_h) {
        return SR_EVP_ARG;
    }
    memset(vp, 0, sizeof *vp);
    vp->model = m;
    vp->gram = gram;
    reset_registers(vp);
    return 0;
}

int sr_vpanel_pin_reset(sr_vpanel_t *vp, uint8_t level)
{
    if (level == 0) {
        vp->in_reset = 1;
        vp->ramwr = 0;
    } else if (vp->in_reset) {
        vp->in_reset = 0;
        reset_registers(vp);
    }
    return vp->err;
}

void sr_vpanel_delay(sr_vpanel_t *vp, uint32_t ms)
{
    vp->cmd_wait = (uint16_t)(vp->cmd_wait > ms ? vp->cmd_wait - ms : 0u);
    vp->sleep_wait = (uint16_t)(vp->sleep_wait > ms ? vp->sleep_wait - ms : 0u);
}

/* Logical columns and rows the address counters may span under MADCTL. */
static uint16_t span_x(const sr_vpanel_t *vp)
{
    return (vp->madctl & MV) ? vp->model->gram_h : vp->model->gram_w;
}

static uint16_t span_y(const sr_vpanel_t *vp)
{
    return (vp->madctl & MV) ? vp->model->gram_w : vp->model->gram_h;
}

/* GRAM column and row of address (x, y) under MADCTL. */
static void map(const sr_vpanel_t *vp, uint16_t x, uint16_t y, uint16_t *col, uint16_t *row)
{
    uint16_t c = (vp->madctl & MV) ? y : x;
    uint16_t r = (vp->madctl & MV) ? x : y;
    if (vp->madctl & MX) {
        c = (uint16_t)(vp->model->gram_w - 1u - c);
    }
    if (vp->madctl & MY) {
        r = (uint16_t)(vp->model->gram_h - 1u - r);
    }
    *col = c;
    *row = r;
}

static int on_glass(const sr_vpanel_t *vp, uint16_t col, uint16_t row)
{
    const sr_vpanel_model_t *m = vp->model;
    uint16_t c0 = (m->flags & SR_VP_GLASS_MIRROR) ? (uint16_t)(m->gram_w - m->glass_x - m->glass_w)
                                                  : m->glass_x;
    return col >= c0 && col < c0 + m->glass_w && row >= m->glass_y &&
           row < m->glass_y + m->glass_h;
}

static int start_ramwr(sr_vpanel_t *vp)
{
    uint16_t c0, r0, c1, r1;
    if (vp->xs > vp->xe || vp->ys > vp->ye || vp->xe >= span_x(vp) || vp->ye >= span_y(vp)) {
        return fail(vp, SR_EVP_WINDOW);
    }
    map(vp, vp->xs, vp->ys, &c0, &r0);
    map(vp, vp->xe, vp->ye, &c1, &r1);
    if (!on_glass(vp, c0, r0) || !on_glass(vp, c1, r1)) {
        return fail(vp, SR_EVP_OFFGLASS);
    }
    vp->x = vp->xs;
    vp->y = vp->ys;
    vp->ramwr = 1;
    vp->half = 0;
    return 0;
}

/* Apply the current command now that its parameters are complete. */
static int apply(sr_vpanel_t *vp)
{
    const uint8_t *p = vp->param;
    switch (vp->cmd) {
    case 0x01:
        reset_registers(vp);
        break;
    case 0x10:
    case 0x11:
        if (vp->sleep_wait > 0) {
            return fail(vp, SR_EVP_TIMING);
        }
        vp->sleeping = (uint8_t)(vp->cmd == 0x10);
        vp->cmd_wait = 5;
        vp->sleep_wait = 120;
        break;
    case 0x20:
    case 0x21:
        vp->inverted = (uint8_t)(vp->cmd == 0x21);
        break;
    case 0x28:
    case 0x29:
        vp->display_on = (uint8_t)(vp->cmd == 0x29);
        break;
    case 0x2A:
        vp->xs = (uint16_t)((p[0] << 8) | p[1]);
        vp->xe = (uint16_t)((p[2] << 8) | p[3]);
        break;
    case 0x2B:
        vp->ys = (uint16_t)((p[0] << 8) | p[1]);
        vp->ye = (uint16_t)((p[2] << 8) | p[3]);
        break;
    case 0x2C:
        return start_ramwr(vp);
    case 0x36:
        vp->madctl = p[0];
        break;
    case 0x3A:
        vp->colmod = p[0];
        vp->colmod_set = 1;
        break;
    case 0xB0:
        if (vp->model->controller == SR_VP_ST7789) {
            vp->le = (uint8_t)((p[1] & 0x08u) != 0);
        }
        break;
    default:
        break;
    }
    return vp->err;
}

static int close_cmd(sr_vpanel_t *vp)
{
    const cmd_spec_t *s;
    if (!vp->have_cmd) {
        return vp->err;
    }
    s = find_cmd(vp, vp->cmd);
    if (s != NULL && s->min != s->max && s->max != ANY) {
        /* variable length: applies on close */
        if (vp->nparam < s->min) {
            return fail(vp, SR_EVP_PARAM);
        }
        apply(vp);
    } else if (s != NULL && s->max != ANY && vp->nparam < s->min) {
        return fail(vp, SR_EVP_PARAM);
    }
    if (vp->ramwr && vp->half) {
        return fail(vp, SR_EVP_PARAM); /* half a pixel */
    }
    vp->ramwr = 0;
    vp->have_cmd = 0;
    return vp->err;
}

int sr_vpanel_cmd(sr_vpanel_t *vp, uint8_t cmd)
{
    const cmd_spec_t *s;
    if (vp->err) {
        return vp->err;
    }
    if (vp->in_reset) {
        vp->cmd = cmd;
        return fail(vp, SR_EVP_RESET);
    }
    if (close_cmd(vp)) {
        return vp->err;
    }
    vp->cmd = cmd;
    vp->have_cmd = 1;
    vp->nparam = 0;
    s = find_cmd(vp, cmd);
    if (s == NULL) {
        return fail(vp, SR_EVP_CMD);
    }
    if (vp->cmd_wait > 0) {
        return fail(vp, SR_EVP_TIMING);
    }
    vp->offset++;
    vp->commands++;
    if (s->max == 0 || s->max == ANY) {
        return apply(vp);
    }
    return 0;
}

static void put_pixel(sr_vpanel_t *vp, uint16_t v)
{
    uint16_t col, row;
    map(vp, vp->x, vp->y, &col, &row);
    vp->gram[(uint32_t)row * vp->model->gram_w + col] = v;
    vp->pixels++;
    if (vp->x == vp->xe) {
        vp->x = vp->xs;
        vp->y = (vp->y == vp->ye) ? vp->ys : (uint16_t)(vp->y + 1u);
    } else {
        vp->x++;
    }
}

int sr_vpanel_data(sr_vpanel_t *vp, const uint8_t *data, uint32_t n)
{
    uint32_t i;
    const cmd_spec_t *s;
    if (vp->err) {
        return vp->err;
    }
    if (n == 0) {
        return 0;
    }
    if (vp->in_reset) {
        return fail(vp, SR_EVP_RESET);
    }
    if (!vp->have_cmd) {
        return fail(vp, SR_EVP_DATA);
    }
    if (vp->ramwr) {
        if ((vp->colmod & 0x07u) != 0x05u || !vp->colmod_set) {
            return fail(vp, SR_EVP_COLMOD);
        }
        for (i = 0; i < n; i++, vp->offset++) {
            if (!vp->half) {
                vp->hi = data[i];
                vp->half = 1;
            } else {
                uint32_t a = vp->hi, b = data[i];
                uint32_t v = vp->le ? (a | (b << 8)) : ((a << 8) | b);
                put_pixel(vp, (uint16_t)v);
                vp->half = 0;
            }
        }
        return 0;
    }
    s = find_cmd(vp, vp->cmd);
    if (s == NULL || s->max == ANY) {
        return fail(vp, SR_EVP_DATA);
    }
    for (i = 0; i < n; i++) {
        if (vp->nparam >= s->max) {
            return fail(vp, SR_EVP_DATA);
        }
        vp->param[vp->nparam++] = data[i];
        vp->offset++;
        if (s->min == s->max && vp->nparam == s->max) {
            if (apply(vp)) {
                return vp->err;
            }
        }
    }
    return 0;
}

int sr_vpanel_sync(sr_vpanel_t *vp)
{
    if (vp->err) {
        return vp->err;
    }
    return close_cmd(vp);
}

static uint16_t glass_px(const sr_vpanel_t *vp, uint16_t gx, uint16_t gy)
{
    const sr_vpanel_model_t *m = vp->model;
    uint16_t col = (uint16_t)(m->glass_x + gx), row = (uint16_t)(m->glass_y + gy), v;
    if (m->flags & SR_VP_GLASS_MIRROR) {
        col = (uint16_t)(m->gram_w - 1u - col);
    }
    if (vp->sleeping || !vp->display_on) {
        return 0;
    }
    v = vp->gram[(uint32_t)row * m->gram_w + col];
    if (((vp->madctl & BGR) != 0) != ((m->flags & SR_VP_GLASS_BGR) != 0)) {
        v = (uint16_t)((v & 0x07E0u) | (v >> 11) | (uint16_t)(v << 11));
    }
    if ((vp->inverted != 0) != ((m->flags & SR_VP_GLASS_INVERT) != 0)) {
        v = (uint16_t)~v;
    }
    return v;
}

int sr_vpanel_glass_line(const sr_vpanel_t *vp, uint16_t gy, uint16_t *out)
{
    uint16_t gx;
    if (vp == NULL || out == NULL || gy >= vp->model->glass_h) {
        return SR_EVP_ARG;
    }
    for (gx = 0; gx < vp->model->glass_w; gx++) {
        out[gx] = glass_px(vp, gx, gy);
    }
    return 0;
}

int sr_vpanel_view_line(const sr_vpanel_t *vp, uint8_t rotation, uint16_t y,
                        uint16_t *out, uint16_t w)
{
    uint16_t gw, gh, vw, vh, x;
    if (vp == NULL || out == NULL || rotation > 3) {
        return SR_EVP_ARG;
    }
    gw = vp->model->glass_w;
    gh = vp->model->glass_h;
    vw = (rotation & 1u) ? gh : gw;
    vh = (rotation & 1u) ? gw : gh;
    if (y >= vh || w > vw) {
        return SR_EVP_ARG;
    }
    for (x = 0; x < w; x++) {
        uint16_t gx, gy;
        switch (rotation) {
        case 0: gx = x; gy = y; break;
        case 1: gx = (uint16_t)(gw - 1u - y); gy = x; break;
        case 2: gx = (uint16_t)(gw - 1u - x); gy = (uint16_t)(gh - 1u - y); break;
        default: gx = y; gy = (uint16_t)(gh - 1u - x); break;
        }
        out[x] = glass_px(vp, gx, gy);
    }
    return 0;
}

int sr_vpanel_error(const sr_vpanel_t *vp)
{
    return vp->err;
}

const char *sr_vpanel_strerror(int err)
{
    switch (err) {
    case 0: return "ok";
    case SR_EVP_ARG: return "bad argument to the virtual panel";
    case SR_EVP_CMD: return "command unknown to the controller";
    case SR_EVP_PARAM: return "too few parameters for the command (or half a pixel)";
    case SR_EVP_DATA: return "data no command expects (pixels before RAMWR, or too many parameters)";
    case SR_EVP_WINDOW: return "CASET/RASET window empty or beyond the GRAM";
    case SR_EVP_OFFGLASS: return "RAMWR window partly outside the glass (wrong offsets?)";
    case SR_EVP_COLMOD: return "pixels while COLMOD is not 16 bit/pixel (COLMOD not set)";
    case SR_EVP_TIMING: return "command too soon after reset, SWRESET or SLPOUT";
    case SR_EVP_RESET: return "command or data while RESET is held low";
    default: return "unknown virtual panel error";
    }
}

/* The bus seam over a virtual panel: what the simulator, the tests and the
 * mps2-an385 board hand to the driver. Pixels are split into MSB-first
 * bytes, exactly as an SPI bus in 16-bit frames would put them on the wire,
 * so the decoder sees the real byte stream. */
static int vbus_cmd(void *ctx, uint8_t cmd)
{
    return sr_vpanel_cmd((sr_vpanel_t *)ctx, cmd) ? SR_EBUS_PROTOCOL : 0;
}

static int vbus_data(void *ctx, const uint8_t *data, uint32_t n)
{
    return sr_vpanel_data((sr_vpanel_t *)ctx, data, n) ? SR_EBUS_PROTOCOL : 0;
}

/* Pixel words straight into GRAM: what sr_vpanel_data() does with their
 * bytes (MSB first) once RAMWR is open at an even byte, a run of a window
 * row at a time, so that a virtual panel on an emulated chip costs it a
 * few instructions a pixel rather than a call a byte (the frame times
 * QEMU reports include the panel's own work). */
static void ramwr_words(sr_vpanel_t *vp, const uint16_t *px, uint32_t n)
{
    uint16_t gw = vp->model->gram_w;
    int32_t step = (vp->madctl & MV) ? ((vp->madctl & MY) ? -(int32_t)gw : (int32_t)gw)
                                     : ((vp->madctl & MX) ? -1 : 1);
    vp->offset += 2u * n;
    vp->pixels += n;
    while (n > 0u) {
        uint16_t col, row;
        uint32_t run = (uint32_t)(vp->xe - vp->x) + 1u, k;
        uint16_t *g;
        run = run < n ? run : n;
        map(vp, vp->x, vp->y, &col, &row);
        g = vp->gram + (uint32_t)row * gw + col;
        if (vp->le) {
            for (k = 0; k < run; k++, g += step) {
                *g = (uint16_t)((uint16_t)(px[k] >> 8) | (uint16_t)(px[k] << 8));
            }
        } else {
            for (k = 0; k < run; k++, g += step) {
                *g = px[k];
            }
        }
        px += run;
        n -= run;
        if (vp->x + run > vp->xe) {
            vp->x = vp->xs;
            vp->y = (vp->y == vp->ye) ? vp->ys : (uint16_t)(vp->y + 1u);
        } else {
            vp->x = (uint16_t)(vp->x + run);
        }
    }
}

static int vbus_pixels(void *ctx, const uint16_t *px, uint32_t n)
{
    uint8_t buf[64];
    uint32_t i = 0;
    sr_vpanel_t *vp = (sr_vpanel_t *)ctx;
    if (n > 0u && !vp->err && !vp->in_reset && vp->have_cmd && vp->ramwr && !vp->half &&
        (vp->colmod & 0x07u) == 0x05u && vp->colmod_set) {
        ramwr_words(vp, px, n);
        return 0;
    }
    while (i < n) {
        uint32_t k = 0;
        for (; k < sizeof buf && i < n; i++) {
            buf[k++] = (uint8_t)(px[i] >> 8);
            buf[k++] = (uint8_t)(px[i] & 0xFFu);
        }
        if (sr_vpanel_data((sr_vpanel_t *)ctx, buf, k)) {
            return SR_EBUS_PROTOCOL;
        }
    }
    return 0;
}

static int vbus_wait(void *ctx)
{
    return sr_vpanel_error((sr_vpanel_t *)ctx) ? SR_EBUS_PROTOCOL : 0;
}

static int vbus_pin(void *ctx, uint8_t pin, uint8_t level)
{
    if (pin == SR_PIN_RESET) {
        return sr_vpanel_pin_reset((sr_vpanel_t *)ctx, level) ? SR_EBUS_PROTOCOL : 0;
    }
    return 0;
}

static void vbus_delay(void *ctx, uint16_t ms)
{
    sr_vpanel_delay((sr_vpanel_t *)ctx, ms);
}

void sr_vpanel_bus(sr_vpanel_t *vp, sr_bus_t *bus)
{
    bus->ctx = vp;
    bus->write_cmd = vbus_cmd;
    bus->write_data = vbus_data;
    bus->write_pixels = vbus_pixels;
    bus->wait = vbus_wait;
    bus->set_pin = vbus_pin;
    bus->delay_ms = vbus_delay;
}
