/*
 * sr_mipi.c - the generic MIPI-DCS panel driver.
 *
 * Init: RESET high, low (1 ms), high, then 120 ms (the controller's reset
 * time before SLPOUT is allowed), then the panel's table played entry by
 * entry, then MADCTL for the rotation (plus BGR) and INVON/INVOFF, then the
 * backlight. Frames: CASET and RASET with the rotation's offsets, RAMWR,
 * then lines. The driver keeps at most one pixel transfer in flight: line()
 * first waits for the previous one, then starts its own and returns, which
 * is what lets the caller render the next line meanwhile. Pixels go to the
 * bus as native words (the bus sends each MSB first, i.e. big-endian RGB565
 * as MIPI-DBI expects); a panel set to little-endian pixels gets each word
 * byte-swapped through a small buffer, blocking, since no table here needs
 * it on a fast path. The SSD0323 family (4-bit grey OLED) runs through the
 * same steps with its own command shapes: parameters with DC low, a
 * 0x15/0x75 window, and each line packed to grey nibbles in the driver's
 * buffer and sent blocking.
 *
 * rows() (progressive frames) moves the row window to the rows one line is
 * drawn into and sends the line once per row: RASET (or 0x75) and RAMWR
 * cost 6 bytes (3 on the SSD0323) a call, and the copies before the last
 * wait for the bus, so only the last overlaps the caller's next line.
 */
#include <stddef.h>
#include "sr_panel.h"

#define DCS_INVOFF 0x20u
#define DCS_INVON  0x21u
#define DCS_CASET  0x2Au
#define DCS_RASET  0x2Bu
#define DCS_RAMWR  0x2Cu
#define DCS_MADCTL 0x36u

#define SWAP_CHUNK 32u

static int send(sr_mipi_t *dev, uint8_t cmd, const uint8_t *data, uint8_t n)
{
    const sr_bus_t *bus = dev->bus;
    int err = bus->write_cmd(bus->ctx, cmd);
    uint8_t i;
    if (err) {
        return err;
    }
    dev->cmd_bytes++;
    if (dev->desc->flags & SR_PANEL_SSD0323) {
        for (i = 0; i < n; i++) {
            err = bus->write_cmd(bus->ctx, data[i]);
            if (err) {
                return err;
            }
            dev->cmd_bytes++;
        }
        return 0;
    }
    if (n > 0) {
        err = bus->write_data(bus->ctx, data, n);
        if (err) {
            return err;
        }
        dev->data_bytes += n;
    }
    return 0;
}

static int apply_rotation(sr_mipi_t *dev, uint8_t rotation)
{
    const sr_panel_desc_t *d = dev->desc;
    uint8_t madctl;
    if (rotation > 3 || (rotation != 0 && (d->flags & SR_PANEL_SSD0323))) {
        return SR_EPANEL_ROTATION;
    }
    if (d->flags & SR_PANEL_SSD0323) {
        dev->rotation = 0;
        dev->width = d->width;
        dev->height = d->height;
        return 0;
    }
    madctl = (uint8_t)(d->madctl[rotation] | ((d->flags & SR_PANEL_BGR) ? SR_MADCTL_BGR : 0u));
    dev->rotation = rotation;
    dev->width = (rotation & 1u) ? d->height : d->width;
    dev->height = (rotation & 1u) ? d->width : d->height;
    return send(dev, DCS_MADCTL, &madctl, 1);
}

int sr_mipi_init(sr_mipi_t *dev, const sr_panel_desc_t *desc, const sr_bus_t *bus,
                 uint8_t rotation)
{
    uint32_t i;
    int err;
    if (dev == NULL || desc == NULL || bus == NULL || desc->init == NULL ||
        bus->write_cmd == NULL || bus->write_data == NULL || bus->write_pixels == NULL ||
        bus->wait == NULL || bus->set_pin == NULL || bus->delay_ms == NULL) {
        return SR_EPANEL_ARG;
    }
    if (rotation > 3) {
        return SR_EPANEL_ROTATION;
    }
    dev->desc = desc;
    dev->bus = bus;
    dev->state = SR_MIPI_OFF;
    dev->pending = 0;
    dev->cmd_bytes = dev->data_bytes = dev->pixel_bytes = 0;
    dev->win_w = dev->win_h = dev->next_y = 0;

    err = bus->set_pin(bus->ctx, SR_PIN_BACKLIGHT, 0);
    if (!err) { err = bus->set_pin(bus->ctx, SR_PIN_RESET, 1); }
    if (!err) { bus->delay_ms(bus->ctx, 1); err = bus->set_pin(bus->ctx, SR_PIN_RESET, 0); }
    if (!err) { bus->delay_ms(bus->ctx, 1); err = bus->set_pin(bus->ctx, SR_PIN_RESET, 1); }
    if (err) {
        return err;
    }
    bus->delay_ms(bus->ctx, 120);

    for (i = 0; i < desc->init_len;) {
        uint8_t cmd, n, delay = 0;
        const uint8_t *params;
        if (i + 2u > desc->init_len) {
            return SR_EPANEL_TABLE;
        }
        cmd = desc->init[i];
        n = (uint8_t)(desc->init[i + 1u] & 0x7Fu);
        params = &desc->init[i + 2u];
        if (i + 2u + n + ((desc->init[i + 1u] & SR_INIT_DELAY) ? 1u : 0u) > desc->init_len) {
            return SR_EPANEL_TABLE;
        }
        if (desc->init[i + 1u] & SR_INIT_DELAY) {
            delay = desc->init[i + 2u + n];
        }
        err = send(dev, cmd, params, n);
        if (err) {
            return err;
        }
        if (delay) {
            bus->delay_ms(bus->ctx, delay);
        }
        i += 2u + n + ((desc->init[i + 1u] & SR_INIT_DELAY) ? 1u : 0u);
    }

    err = apply_rotation(dev, rotation);
    if (!err && !(desc->flags & SR_PANEL_SSD0323)) {
        err = send(dev, (desc->flags & SR_PANEL_INVERT) ? DCS_INVON : DCS_INVOFF, NULL, 0);
    }
    if (!err) {
        err = bus->set_pin(bus->ctx, SR_PIN_BACKLIGHT, 1);
    }
    if (err) {
        return err;
    }
    dev->state = SR_MIPI_IDLE;
    return 0;
}

int sr_mipi_set_rotation(sr_mipi_t *dev, uint8_t rotation)
{
    if (dev == NULL) {
        return SR_EPANEL_ARG;
    }
    if (dev->state != SR_MIPI_IDLE) {
        return SR_EPANEL_STATE;
    }
    return apply_rotation(dev, rotation);
}

static void be16(uint8_t *out, uint16_t a, uint16_t b)
{
    out[0] = (uint8_t)(a >> 8);
    out[1] = (uint8_t)(a & 0xFFu);
    out[2] = (uint8_t)(b >> 8);
    out[3] = (uint8_t)(b & 0xFFu);
}

int sr_mipi_begin(sr_mipi_t *dev, uint16_t w, uint16_t h)
{
    uint8_t p[4];
    uint16_t x0, y0;
    int err;
    if (dev == NULL) {
        return SR_EPANEL_ARG;
    }
    if (dev->state != SR_MIPI_IDLE) {
        return SR_EPANEL_STATE;
    }
    if (w == 0 || h == 0 || w > dev->width || h > dev->height) {
        return SR_EPANEL_SIZE;
    }
    x0 = dev->desc->x_off[dev->rotation];
    y0 = dev->desc->y_off[dev->rotation];
    if (dev->desc->flags & SR_PANEL_SSD0323) {
        if ((w & 1u) || (x0 & 1u) || w > SR_PANEL_GREY_MAX) {
            return SR_EPANEL_SIZE;
        }
        p[0] = (uint8_t)(x0 / 2u);
        p[1] = (uint8_t)((x0 + w) / 2u - 1u);
        err = send(dev, 0x15u, p, 2);
        p[0] = (uint8_t)y0;
        p[1] = (uint8_t)(y0 + h - 1u);
        if (!err) {
            err = send(dev, 0x75u, p, 2);
        }
        if (err) {
            return err;
        }
        dev->win_w = w;
        dev->win_h = h;
        dev->next_y = 0;
        dev->state = SR_MIPI_FRAME;
        return 0;
    }
    be16(p, x0, (uint16_t)(x0 + w - 1u));
    err = send(dev, DCS_CASET, p, 4);
    if (err) {
        return err;
    }
    be16(p, y0, (uint16_t)(y0 + h - 1u));
    err = send(dev, DCS_RASET, p, 4);
    if (!err) {
        err = send(dev, DCS_RAMWR, NULL, 0);
    }
    if (err) {
        return err;
    }
    dev->win_w = w;
    dev->win_h = h;
    dev->next_y = 0;
    dev->state = SR_MIPI_FRAME;
    return 0;
}

static int wait_idle(sr_mipi_t *dev)
{
    if (dev->pending) {
        int err = dev->bus->wait(dev->bus->ctx);
        dev->pending = 0;
        return err;
    }
    return 0;
}

static int send_swapped(sr_mipi_t *dev, const uint16_t *px, uint16_t w)
{
    uint16_t buf[SWAP_CHUNK];
    uint32_t i, k, n;
    int err;
    for (i = 0; i < w; i += n) {
        n = (w - i < SWAP_CHUNK) ? (uint32_t)(w - i) : SWAP_CHUNK;
        for (k = 0; k < n; k++) {
            uint16_t v = px[i + k];
            buf[k] = (uint16_t)((uint16_t)(v << 8) | (uint16_t)(v >> 8));
        }
        err = dev->bus->write_pixels(dev->bus->ctx, buf, n);
        if (!err) {
            err = dev->bus->wait(dev->bus->ctx);
        }
        if (err) {
            return err;
        }
    }
    return 0;
}

int sr_mipi_line(sr_mipi_t *dev, uint16_t y, const uint16_t *px, uint16_t w)
{
    int err;
    if (dev == NULL || px == NULL) {
        return SR_EPANEL_ARG;
    }
    if (dev->state != SR_MIPI_FRAME) {
        return SR_EPANEL_STATE;
    }
    if (y != dev->next_y || y >= dev->win_h || w != dev->win_w) {
        return SR_EPANEL_LINE;
    }
    err = wait_idle(dev);
    if (err) {
        return err;
    }
    if (dev->desc->flags & SR_PANEL_SSD0323) {
        uint16_t x;
        for (x = 0; x < w; x += 2u) {
            dev->grey[x / 2u] = (uint8_t)((sr_mipi_grey4(px[x]) << 4) | sr_mipi_grey4(px[x + 1u]));
        }
        err = dev->bus->write_data(dev->bus->ctx, dev->grey, (uint32_t)w / 2u);
        if (err) {
            return err;
        }
        dev->pixel_bytes += (uint32_t)w / 2u;
        dev->next_y++;
        return 0;
    }
    if (dev->desc->flags & SR_PANEL_PIX_LE) {
        err = send_swapped(dev, px, w);
    } else {
        err = dev->bus->write_pixels(dev->bus->ctx, px, w);
        dev->pending = (uint8_t)(err == 0);
    }
    if (err) {
        return err;
    }
    dev->pixel_bytes += 2u * (uint32_t)w;
    dev->next_y++;
    return 0;
}

/* The window of rows y .. y+n-1 of the frame (the frame's columns stay):
 * RASET and RAMWR for a MIPI panel, the 0x75 row window for the SSD0323,
 * whose column address is back at the window's first column after every
 * whole line. */
static int row_window(sr_mipi_t *dev, uint16_t y, uint16_t n)
{
    uint8_t p[4];
    uint16_t y0 = (uint16_t)(dev->desc->y_off[dev->rotation] + y);
    int err;
    if (dev->desc->flags & SR_PANEL_SSD0323) {
        p[0] = (uint8_t)y0;
        p[1] = (uint8_t)(y0 + n - 1u);
        return send(dev, 0x75u, p, 2);
    }
    be16(p, y0, (uint16_t)(y0 + n - 1u));
    err = send(dev, DCS_RASET, p, 4);
    return err ? err : send(dev, DCS_RAMWR, NULL, 0);
}

int sr_mipi_rows(sr_mipi_t *dev, uint16_t y, uint16_t n, const uint16_t *px, uint16_t w)
{
    uint16_t i;
    int err;
    if (dev == NULL || px == NULL) {
        return SR_EPANEL_ARG;
    }
    if (dev->state != SR_MIPI_FRAME) {
        return SR_EPANEL_STATE;
    }
    if (n == 0 || y >= dev->win_h || n > dev->win_h - y || w != dev->win_w) {
        return SR_EPANEL_LINE;
    }
    err = wait_idle(dev);
    if (!err) {
        err = row_window(dev, y, n);
    }
    if (err) {
        return err;
    }
    dev->next_y = dev->win_h; /* the window moved: line() would land wrong */
    if (dev->desc->flags & SR_PANEL_SSD0323) {
        uint16_t x;
        for (x = 0; x < w; x += 2u) {
            dev->grey[x / 2u] = (uint8_t)((sr_mipi_grey4(px[x]) << 4) | sr_mipi_grey4(px[x + 1u]));
        }
        for (i = 0; i < n && !err; i++) {
            err = dev->bus->write_data(dev->bus->ctx, dev->grey, (uint32_t)w / 2u);
        }
        if (err) {
            return err;
        }
        dev->pixel_bytes += (uint32_t)n * ((uint32_t)w / 2u);
        return 0;
    }
    for (i = 0; i < n; i++) {
        if (dev->desc->flags & SR_PANEL_PIX_LE) {
            err = send_swapped(dev, px, w);
        } else {
            /* every copy but the last waits: one transfer in flight */
            err = wait_idle(dev);
            if (!err) {
                err = dev->bus->write_pixels(dev->bus->ctx, px, w);
                dev->pending = (uint8_t)(err == 0);
            }
        }
        if (err) {
            return err;
        }
    }
    dev->pixel_bytes += 2u * (uint32_t)w * n;
    return 0;
}

int sr_mipi_end(sr_mipi_t *dev)
{
    int err;
    if (dev == NULL) {
        return SR_EPANEL_ARG;
    }
    if (dev->state != SR_MIPI_FRAME) {
        return SR_EPANEL_STATE;
    }
    err = wait_idle(dev);
    dev->state = SR_MIPI_IDLE;
    return err;
}

int sr_mipi_seam_begin(void *ctx, uint16_t w, uint16_t h)
{
    return sr_mipi_begin((sr_mipi_t *)ctx, w, h);
}

int sr_mipi_seam_line(void *ctx, uint16_t y, const uint16_t *px, uint16_t w)
{
    return sr_mipi_line((sr_mipi_t *)ctx, y, px, w);
}

int sr_mipi_seam_rows(void *ctx, uint16_t y, uint16_t n, const uint16_t *px, uint16_t w)
{
    return sr_mipi_rows((sr_mipi_t *)ctx, y, n, px, w);
}

int sr_mipi_seam_end(void *ctx)
{
    return sr_mipi_end((sr_mipi_t *)ctx);
}

uint32_t sr_mipi_frame_bytes(uint16_t w, uint16_t h)
{
    /* CASET + 4, RASET + 4, RAMWR, then 2 bytes a pixel */
    return 11u + 2u * (uint32_t)w * (uint32_t)h;
}

uint8_t sr_mipi_grey4(uint16_t px)
{
    uint32_t r8 = (((uint32_t)px >> 11) * 255u + 15u) / 31u;
    uint32_t g8 = ((((uint32_t)px >> 5) & 63u) * 255u + 31u) / 63u;
    uint32_t b8 = (((uint32_t)px & 31u) * 255u + 15u) / 31u;
    uint32_t y = (77u * r8 + 150u * g8 + 29u * b8 + 128u) >> 8;
    return (uint8_t)((y * 15u + 127u) / 255u);
}

const char *sr_mipi_strerror(int err)
{
    switch (err) {
    case 0: return "ok";
    case SR_EPANEL_ARG: return "NULL or malformed argument";
    case SR_EPANEL_ROTATION: return "rotation must be 0..3";
    case SR_EPANEL_SIZE: return "frame size 0 or larger than the panel";
    case SR_EPANEL_STATE: return "panel call out of order";
    case SR_EPANEL_LINE: return "line out of order or of the wrong width";
    case SR_EPANEL_TABLE: return "init table truncated";
    case SR_EBUS_IO: return "bus transfer failed";
    case SR_EBUS_PIN: return "panel pin could not be set";
    case SR_EBUS_TIMEOUT: return "bus did not go idle in time";
    case SR_EBUS_PROTOCOL: return "panel rejected the command stream";
    default: return "unknown panel error";
    }
}
