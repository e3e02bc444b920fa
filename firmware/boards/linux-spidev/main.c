/*
 * main.c - scanray-spidev: the scanray device on a Linux SBC (Raspberry Pi
 * and others) with an SPI LCD on spidev and its DC/RESET/backlight lines
 * on a GPIO chip through libgpiod. Everything comes from options; the
 * device loop is the same portable app as on every board.
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "lx_bus.h"
#include "lx_gpio.h"
#include "lx_link.h"
#include "lx_spi.h"
#include "sr_app.h"
#include "sr_panel.h"
#include "sr_vpanel.h"

typedef struct {
    const char *spi, *chip, *panel, *link;
    long speed, mode, bufsiz, dc, reset, backlight, rotation, baud;
    int check, virt;
} options_t;

static void usage(FILE *to)
{
    fprintf(to,
            "usage: scanray-spidev [options]\n"
            "\n"
            "The scanray device on a Linux SBC: an SPI LCD on spidev, its DC, RESET and\n"
            "backlight lines through libgpiod (%s), the link on a tty, a pty or TCP.\n"
            "\n"
            "options (defaults in brackets):\n"
            "  --spi DEV          spidev device [/dev/spidev0.0]\n"
            "  --speed HZ         SPI clock [the panel's limit, at most 32000000]\n"
            "  --mode N           SPI mode 0..3 [3: ST7789 modules without CS need it,\n"
            "                     the ILI9341 takes it too (as on the STM32 port)]\n"
            "  --bufsiz N         largest SPI transfer, rounded down to even [spidev's\n"
            "                     bufsiz, usually 4096]\n"
            "  --gpiochip CHIP    GPIO chip: name, path or label [the chip labelled\n"
            "                     pinctrl-rp1, else pinctrl-bcm2711, else pinctrl-bcm2835\n"
            "                     (the Raspberry Pi 5, 4, 3 header), else gpiochip0]\n"
            "  --dc N             DC line offset [25]\n"
            "  --reset N          RESET line offset, -1 for none [27]\n"
            "  --backlight N      backlight line offset, -1 for none [18]\n"
            "  --panel NAME       st7789-240x240, st7789-135x240, st7789-240x320,\n"
            "                     ili9341-240x320 [st7789-240x240]\n"
            "  --rotation R       0..3 quarter turns clockwise [0]\n"
            "  --link SPEC        tty:DEVICE, pty or tcp:PORT (127.0.0.1) [tcp:4444]\n"
            "  --baud N           tty baud rate [115200]\n"
            "  --check            set the panel up, draw the boot scene once, exit\n"
            "  --virtual          no SPI or GPIO: drive a virtual panel (try the link\n"
            "                     without hardware; CAPTURE streams its glass)\n"
            "  -h, --help         this text\n"
            "\n"
            "example (Raspberry Pi, ST7789 240x240 on SPI0 CE0):\n"
            "  scanray-spidev --panel st7789-240x240 --dc 25 --reset 27 --backlight 18 \\\n"
            "                 --link tcp:4444\n",
            lx_gpio_api());
}

static int number(const char *opt, const char *s, long lo, long hi, long *out)
{
    char *end;
    long v;
    errno = 0;
    v = strtol(s, &end, 0);
    if (errno || *s == '\0' || *end != '\0' || v < lo || v > hi) {
        fprintf(stderr, "scanray-spidev: %s: '%s' is not a number from %ld to %ld\n", opt, s, lo,
                hi);
        return -1;
    }
    *out = v;
    return 0;
}

static int parse(int argc, char **argv, options_t *o)
{
    int i;
    o->spi = "/dev/spidev0.0";
    o->chip = NULL; /* lx_gpio_pick's choice */
    o->panel = "st7789-240x240";
    o->link = "tcp:4444";
    o->speed = 0;
    o->mode = 3;
    o->bufsiz = 0;
    o->dc = 25;
    o->reset = 27;
    o->backlight = 18;
    o->rotation = 0;
    o->baud = 115200;
    o->check = 0;
    o->virt = 0;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        int r = 0;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            exit(0);
        }
        if (!strcmp(a, "--check")) {
            o->check = 1;
            continue;
        }
        if (!strcmp(a, "--virtual")) {
            o->virt = 1;
            continue;
        }
        if (a[0] != '-' || v == NULL) {
            fprintf(stderr, "scanray-spidev: %s: %s (see --help)\n", a,
                    a[0] != '-' ? "unexpected argument" : "needs a value");
            return -1;
        }
        i++;
        if (!strcmp(a, "--spi")) { o->spi = v; }
        else if (!strcmp(a, "--gpiochip")) { o->chip = v; }
        else if (!strcmp(a, "--panel")) { o->panel = v; }
        else if (!strcmp(a, "--link")) { o->link = v; }
        else if (!strcmp(a, "--speed")) { r = number(a, v, 100000, 125000000, &o->speed); }
        else if (!strcmp(a, "--mode")) { r = number(a, v, 0, 3, &o->mode); }
        else if (!strcmp(a, "--bufsiz")) { r = number(a, v, 64, 1048576, &o->bufsiz); }
        else if (!strcmp(a, "--dc")) { r = number(a, v, 0, 4095, &o->dc); }
        else if (!strcmp(a, "--reset")) { r = number(a, v, -1, 4095, &o->reset); }
        else if (!strcmp(a, "--backlight")) { r = number(a, v, -1, 4095, &o->backlight); }
        else if (!strcmp(a, "--rotation")) { r = number(a, v, 0, 3, &o->rotation); }
        else if (!strcmp(a, "--baud")) { r = number(a, v, 50, 4000000, &o->baud); }
        else {
            fprintf(stderr, "scanray-spidev: unknown option '%s' (see --help)\n", a);
            return -1;
        }
        if (r) {
            return -1;
        }
    }
    return 0;
}

static lx_gpio_t *gpio;

static int pin_set(void *ctx, int slot, int value)
{
    (void)ctx;
    return lx_gpio_set(gpio, slot, value);
}

static uint32_t counter_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint32_t)((uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u);
}

static sr_app_t app;

/* The GPIO lines and spidev, joined into the panel bus. Prints the reason
 * and returns -1 on failure. */
static int open_hardware(const options_t *o, lx_spi_t *spi, lx_bus_t *lbus, sr_bus_t *bus)
{
    static const lx_pins_t pins = { NULL, pin_set };
    char err[256];
    gpio = lx_gpio_open(o->chip, "scanray", err, sizeof err);
    if (gpio == NULL ||
        lx_gpio_output(gpio, LX_PIN_DC, (unsigned int)o->dc, 1, err, sizeof err) < 0 ||
        (o->reset >= 0 &&
         lx_gpio_output(gpio, LX_PIN_RESET, (unsigned int)o->reset, 1, err, sizeof err) < 0) ||
        (o->backlight >= 0 &&
         lx_gpio_output(gpio, LX_PIN_BL, (unsigned int)o->backlight, 0, err, sizeof err) < 0)) {
        fprintf(stderr, "scanray-spidev: %s\n", err);
        lx_gpio_close(gpio);
        return -1;
    }
    if (lx_spi_open(spi, &lx_sys_posix, o->spi, (uint8_t)o->mode, (uint32_t)o->speed,
                    (uint32_t)o->bufsiz, err, sizeof err) < 0) {
        fprintf(stderr, "scanray-spidev: %s\n", err);
        lx_gpio_close(gpio);
        return -1;
    }
    lx_bus_init(lbus, spi, &pins, bus);
    return 0;
}

/* --virtual: the driver into a virtual panel, its glass read back. */
static uint16_t vgram[240u * 320u];
static sr_vpanel_t vp;
static sr_mipi_t *vdev;

static int virtual_glass(void *ctx, uint16_t y, uint16_t *px, uint16_t w)
{
    (void)ctx;
    return sr_vpanel_view_line(&vp, vdev->rotation, y, px, w) ? SR_EPANEL_ARG : 0;
}

int main(int argc, char **argv)
{
    options_t o;
    const sr_panel_desc_t *desc;
    lx_spi_t spi;
    lx_bus_t lbus;
    sr_bus_t bus;
    sr_mipi_t dev;
    sr_panel_t panel;
    lx_link_t link;
    sr_transport_t tr;
    static const sr_board_info_t info = { "linux-spidev", counter_us, 0u, 1u, 0u };
    char err[256];
    int e;

    memset(&spi, 0, sizeof spi);
    spi.fd = -1;
    if (parse(argc, argv, &o)) {
        return 2;
    }
    desc = sr_panel_find(o.panel);
    if (desc == NULL) {
        size_t i;
        fprintf(stderr, "scanray-spidev: --panel '%s' is not a known panel; known:", o.panel);
        for (i = 0; sr_panels[i] != NULL; i++) {
            fprintf(stderr, " %s", sr_panels[i]->name);
        }
        fprintf(stderr, "\n");
        return 2;
    }
    if (o.speed == 0) {
        o.speed = desc->max_spi_hz < 32000000u ? (long)desc->max_spi_hz : 32000000L;
    }
    signal(SIGPIPE, SIG_IGN);
    panel.glass_line = NULL;
    if (o.virt) {
        if (sr_vpanel_init(&vp, sr_vpanel_model_find(o.panel), vgram, 240u * 320u) != 0) {
            fprintf(stderr, "scanray-spidev: --virtual: no virtual model of %s\n", o.panel);
            return 2;
        }
        sr_vpanel_bus(&vp, &bus);
        vdev = &dev;
        panel.glass_line = virtual_glass;
    } else if (open_hardware(&o, &spi, &lbus, &bus) != 0) {
        return 1;
    }
    e = sr_mipi_init(&dev, desc, &bus, (uint8_t)o.rotation);
    if (e) {
        fprintf(stderr, "scanray-spidev: panel %s: %s\n", o.panel, sr_mipi_strerror(e));
        return 1;
    }
    if (o.virt) {
        fprintf(stderr, "scanray-spidev: %s, virtual (no SPI, no GPIO)\n", o.panel);
    } else {
        fprintf(stderr, "scanray-spidev: %s on %s at %ld Hz, mode %ld; GPIO %s (%s)\n", o.panel,
                o.spi, o.speed, o.mode, lx_gpio_describe(gpio), lx_gpio_api());
    }
    panel.ctx = &dev;
    panel.width = dev.width;
    panel.height = dev.height;
    panel.begin = sr_mipi_seam_begin;
    panel.line = sr_mipi_seam_line;
    panel.end = sr_mipi_seam_end;
    panel.rows = sr_mipi_seam_rows;
    if (o.check) {
        static uint16_t line[2][320];
        sr_scene_t scene;
        sr_render_t rc;
        static uint8_t arena[SR_SCENE_ARENA_MAX];
        uint16_t y;
        e = sr_scene_load(&scene, sr_demo_blob, sr_demo_blob_len, arena, sizeof arena);
        if (!e) { e = sr_render_begin(&rc, &scene, dev.width, dev.height); }
        if (!e) { e = sr_mipi_begin(&dev, dev.width, dev.height); }
        for (y = 0; !e && y < dev.height; y++) {
            e = sr_render_line_rgb565(&rc, y, line[y & 1u]);
            if (!e) { e = sr_mipi_line(&dev, y, line[y & 1u], dev.width); }
        }
        if (!e) { e = sr_mipi_end(&dev); }
        fprintf(stderr, "scanray-spidev: check: %s (%lu SPI transfers, %llu bytes)\n",
                e ? "failed" : "drew the boot scene", (unsigned long)spi.transfers,
                (unsigned long long)spi.bytes);
        return e ? 1 : 0;
    }
    if (lx_link_open(&link, o.link, (uint32_t)o.baud, err, sizeof err) < 0) {
        fprintf(stderr, "scanray-spidev: %s\n", err);
        return 1;
    }
    lx_link_transport(&link, &tr);
    if (link.kind == 2 && lx_link_accept(&link, err, sizeof err) < 0) {
        fprintf(stderr, "scanray-spidev: %s\n", err);
        return 1;
    }
    if (sr_app_init(&app, &tr, &panel, &info) != 0) {
        fprintf(stderr, "scanray-spidev: the boot scene does not load\n");
        return 1;
    }
    for (;;) {
        (void)sr_app_run(&app);
        if (link.kind != 2 || lx_link_accept(&link, err, sizeof err) < 0) {
            break;
        }
        sr_app_reset_link(&app);
    }
    lx_link_close(&link);
    if (!o.virt) {
        lx_spi_close(&spi);
        lx_gpio_close(gpio);
    }
    return 0;
}
