/*
 * sr_panels.c - the panels scanray knows, as const data.
 *
 * Every table is what the generic driver plays after a hardware reset; the
 * driver itself sends MADCTL (rotation + colour order) and INVON/INVOFF
 * (inversion) afterwards, so those are not in the tables. Offsets: the
 * ST7789 has 240x320 of GRAM; a smaller glass sees a window of it, and with
 * the mirror bits of a rotation that window moves (e.g. the 240x240 glass
 * sits at rows 0..239, so rotation 2, which mirrors rows, must start at row
 * 320 - 240 = 80). The virtual panel (sr_vpanel.c) models the glass
 * independently, so the tests check these numbers instead of repeating them.
 */
#include <stddef.h>
#include <string.h>
#include "sr_panel.h"

#define D SR_INIT_DELAY

/* Sitronix ST7789V, IPS glass (needs inversion on), RGB order. */
static const uint8_t st7789_init[] = {
    0x01, D | 0, 150,                   /* SWRESET, wait 150 ms (>= 120 before SLPOUT) */
    0x11, D | 0, 120,                   /* SLPOUT, wait 120 ms (>= 5 ms, 120 before SLPIN) */
    0x3A, D | 1, 0x55, 10,              /* COLMOD: 16 bit/pixel, RGB565 */
    0xB2, 5, 0x0C, 0x0C, 0x00, 0x33, 0x33, /* PORCTRL: porch setting (reset value) */
    0xB7, 1, 0x35,                      /* GCTRL: VGH 13.26 V, VGL -10.43 V */
    0xBB, 1, 0x19,                      /* VCOMS: 0.725 V */
    0xC0, 1, 0x2C,                      /* LCMCTRL: XBGR, XMX, XMH (reset value; XMY, 0x40, clear) */
    0xC2, 1, 0x01,                      /* VDVVRHEN: VDV and VRH from commands */
    0xC3, 1, 0x12,                      /* VRHS: 4.45 V */
    0xC4, 1, 0x20,                      /* VDVS: 0 V */
    0xC6, 1, 0x0F,                      /* FRCTRL2: 60 Hz in normal mode */
    0xD0, 2, 0xA4, 0xA1,                /* PWCTRL1: AVDD 6.8 V, AVCL -4.8 V, VDS 2.3 V */
    0x13, D | 0, 10,                    /* NORON: normal display mode */
    0x29, D | 0, 20,                    /* DISPON */
};

/* Ilitek ILI9341, TN glass, BGR order, columns wired mirrored. */
static const uint8_t ili9341_init[] = {
    0x01, D | 0, 150,                   /* SWRESET, wait 150 ms */
    0xCF, 3, 0x00, 0xC1, 0x30,          /* PWCTRB: power control B */
    0xED, 4, 0x64, 0x03, 0x12, 0x81,    /* PWRSEQ: power-on sequence control */
    0xE8, 3, 0x85, 0x00, 0x78,          /* DTCA: driver timing control A */
    0xCB, 5, 0x39, 0x2C, 0x00, 0x34, 0x02, /* PWCTRA: power control A */
    0xF7, 1, 0x20,                      /* PUMPRC: pump ratio 2xVCI */
    0xEA, 2, 0x00, 0x00,                /* DTCB: driver timing control B */
    0xC0, 1, 0x23,                      /* PWCTR1: GVDD 4.6 V */
    0xC1, 1, 0x10,                      /* PWCTR2: step-up factor */
    0xC5, 2, 0x3E, 0x28,                /* VMCTR1: VCOMH 4.25 V, VCOML -1.5 V */
    0xC7, 1, 0x86,                      /* VMCTR2: VCOM offset */
    0x37, 2, 0x00, 0x00,                /* VSCRSADD: vertical scroll start 0 */
    0x3A, 1, 0x55,                      /* COLMOD: 16 bit/pixel, RGB565 */
    0xB1, 2, 0x00, 0x18,                /* FRMCTR1: 79 Hz frame rate */
    0xB6, 3, 0x08, 0x82, 0x27,          /* DFUNCTR: display function control, 320 lines */
    0xF2, 1, 0x00,                      /* 3GAMMA: 3-gamma function off */
    0x26, 1, 0x01,                      /* GAMSET: gamma curve 1 */
    0xE0, 15, 0x0F, 0x31, 0x2B, 0x0C, 0x0E, 0x08, 0x4E, 0xF1,
              0x37, 0x07, 0x10, 0x03, 0x0E, 0x09, 0x00, /* PGAMCTRL: positive gamma */
    0xE1, 15, 0x00, 0x0E, 0x14, 0x03, 0x11, 0x07, 0x31, 0xC1,
              0x48, 0x08, 0x0F, 0x0C, 0x31, 0x36, 0x0F, /* NGAMCTRL: negative gamma */
    0x11, D | 0, 120,                   /* SLPOUT, wait 120 ms */
    0x29, D | 0, 20,                    /* DISPON */
};

/* Solomon SSD0323 with a 128x64 4-bit grey OLED (the LM3S6965 EVB's),
 * every byte sent with DC low. */
static const uint8_t ssd0323_init[] = {
    0xAE, 0,                            /* display off */
    0xAD, 1, 0x02,                      /* DC-DC converter: internal */
    0x81, 1, 0x73,                      /* contrast */
    0x84, 0,                            /* max current: quarter */
    0xA0, 1, 0x00,                      /* remap: horizontal increment, no swaps */
    0xA1, 1, 0x00,                      /* display start line 0 */
    0xA2, 1, 0x00,                      /* display offset 0 */
    0xA4, 0,                            /* normal display */
    0xA8, 1, 0x3F,                      /* multiplex ratio: 64 rows */
    0xB1, 1, 0x22,                      /* phase length */
    0xB2, 1, 0x46,                      /* row period */
    0xB3, 1, 0x91,                      /* display clock */
    0xBC, 1, 0x10,                      /* precharge voltage */
    0xBE, 1, 0x02,                      /* VCOMH */
    0xBF, 1, 0x0D,                      /* segment low voltage */
    0xB8, 8, 0x01, 0x11, 0x22, 0x32, 0x43, 0x54, 0x65, 0x76, /* grey scale table */
    0xAF, D | 0, 20,                    /* display on */
};

#undef D

/* ST7789 rotations: 0 none, 1 MX|MV (90 cw), 2 MX|MY (180), 3 MY|MV (270). */
#define ST7789_MADCTL { 0x00u, SR_MADCTL_MX | SR_MADCTL_MV, SR_MADCTL_MX | SR_MADCTL_MY, \
                        SR_MADCTL_MY | SR_MADCTL_MV }
/* ILI9341 modules mirror columns, so every rotation carries an extra MX. */
#define ILI9341_MADCTL { SR_MADCTL_MX, SR_MADCTL_MV, SR_MADCTL_MY, \
                         SR_MADCTL_MX | SR_MADCTL_MY | SR_MADCTL_MV }

static const sr_panel_desc_t st7789_135x240 = {
    "st7789-135x240", 135, 240, st7789_init, (uint16_t)sizeof st7789_init,
    ST7789_MADCTL, { 52, 40, 53, 40 }, { 40, 53, 40, 52 },
    SR_PANEL_INVERT, 62500000u
};

static const sr_panel_desc_t st7789_240x240 = {
    "st7789-240x240", 240, 240, st7789_init, (uint16_t)sizeof st7789_init,
    ST7789_MADCTL, { 0, 0, 0, 80 }, { 0, 0, 80, 0 },
    SR_PANEL_INVERT, 62500000u
};

static const sr_panel_desc_t st7789_240x320 = {
    "st7789-240x320", 240, 320, st7789_init, (uint16_t)sizeof st7789_init,
    ST7789_MADCTL, { 0, 0, 0, 0 }, { 0, 0, 0, 0 },
    SR_PANEL_INVERT, 62500000u
};

static const sr_panel_desc_t ili9341_240x320 = {
    "ili9341-240x320", 240, 320, ili9341_init, (uint16_t)sizeof ili9341_init,
    ILI9341_MADCTL, { 0, 0, 0, 0 }, { 0, 0, 0, 0 },
    SR_PANEL_BGR, 10000000u
};

static const sr_panel_desc_t ssd0323_128x64 = {
    "ssd0323-128x64", 128, 64, ssd0323_init, (uint16_t)sizeof ssd0323_init,
    { 0, 0, 0, 0 }, { 0, 0, 0, 0 }, { 0, 0, 0, 0 },
    SR_PANEL_SSD0323, 4000000u
};

const sr_panel_desc_t *const sr_panels[] = {
    &ili9341_240x320, &ssd0323_128x64, &st7789_135x240, &st7789_240x240, &st7789_240x320, NULL
};

const sr_panel_desc_t *sr_panel_find(const char *name)
{
    size_t i;
    if (name == NULL) {
        return NULL;
    }
    for (i = 0; sr_panels[i] != NULL; i++) {
        if (strcmp(sr_panels[i]->name, name) == 0) {
            return sr_panels[i];
        }
    }
    return NULL;
}
