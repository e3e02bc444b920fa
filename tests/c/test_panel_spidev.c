/*
 * test_panel_spidev.c - the linux-spidev board's SPI and GPIO layer over
 * fakes: a fake spidev (open/ioctl/close) that records the mode, word size
 * and speed it is given and checks every transfer against bufsiz, and fake
 * GPIO lines. The fake spidev feeds every byte, with the DC level the fake
 * GPIO holds at that moment, into the virtual panel decoder, so the whole
 * path - sr_mipi -> lx_bus -> lx_spi -> ioctl - must produce a correct
 * glass, for a bufsiz that splits lines and commands oddly (an odd bufsiz
 * is rounded down to even: no pixel split between transfers, where CS may
 * toggle). The default GPIO chip is chosen by label (lx_gpio_pick) over
 * the chip lists of real boards, and the /dev scan (lx_gpio_list) over a
 * scratch directory.
 */
#include <errno.h>
#include <linux/spi/spidev.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../../firmware/boards/linux-spidev/lx_spi.c"
#include "../../firmware/boards/linux-spidev/lx_bus.c"
#include "../../firmware/boards/linux-spidev/lx_gpio_chips.c"
#include "sr_panel.h"
#include "sr_vpanel.h"
#include "sr_test.h"

static uint16_t gram[240u * 320u];
static sr_vpanel_t vp;

static struct {
    int opened, closed;
    uint8_t mode, bits;
    uint32_t speed;
    uint32_t bufsiz, max_len, transfers, oversize;
    int fail_after;       /* fail the Nth transfer (0: never) */
    int dc, reset, bl;    /* fake GPIO levels */
    int pin_fail;
    uint32_t bytes;
    uint8_t last_cmd;
    uint32_t odd_pixel_transfers; /* pixel data (after RAMWR) of odd length */
} fk;

static int f_open(const char *path, int flags)
{
    (void)flags;
    if (strcmp(path, "/dev/fake-spidev") != 0) {
        errno = ENOENT;
        return -1;
    }
    fk.opened++;
    return 7;
}

static int f_close(int fd)
{
    (void)fd;
    fk.closed++;
    return 0;
}

static int f_ioctl(int fd, unsigned long req, void *arg)
{
    if (fd != 7) {
        errno = EBADF;
        return -1;
    }
    if (req == SPI_IOC_WR_MODE) {
        fk.mode = *(uint8_t *)arg;
    } else if (req == SPI_IOC_WR_BITS_PER_WORD) {
        fk.bits = *(uint8_t *)arg;
    } else if (req == SPI_IOC_WR_MAX_SPEED_HZ) {
        fk.speed = *(uint32_t *)arg;
        if (fk.speed > 125000000u) {
            errno = EINVAL;
            return -1;
        }
    } else if (req == SPI_IOC_MESSAGE(1)) {
        const struct spi_ioc_transfer *t = arg;
        const uint8_t *p = (const uint8_t *)(uintptr_t)t->tx_buf;
        uint32_t i;
        fk.transfers++;
        if (fk.fail_after && (int)fk.transfers == fk.fail_after) {
            errno = EIO;
            return -1;
        }
        if (t->len > fk.bufsiz) {
            fk.oversize++;
            errno = EMSGSIZE;
            return -1;
        }
        if (t->len > fk.max_len) {
            fk.max_len = t->len;
        }
        fk.bytes += t->len;
        if (fk.dc == 0) {
            for (i = 0; i < t->len; i++) {
                sr_vpanel_cmd(&vp, p[i]);
                fk.last_cmd = p[i];
            }
        } else {
            if (fk.last_cmd == 0x2Cu && (t->len & 1u)) {
                fk.odd_pixel_transfers++;
            }
            sr_vpanel_data(&vp, p, t->len);
        }
        return (int)t->len;
    } else {
        errno = ENOTTY;
        return -1;
    }
    return 0;
}

static const lx_sys_t fake_sys = { f_open, f_ioctl, f_close };

static int f_pin(void *ctx, int slot, int value)
{
    (void)ctx;
    if (fk.pin_fail) {
        return -1;
    }
    if (slot == LX_PIN_DC) {
        fk.dc = value;
    } else if (slot == LX_PIN_RESET) {
        fk.reset = value;
        sr_vpanel_pin_reset(&vp, (uint8_t)value);
    } else {
        fk.bl = value;
    }
    return 0;
}

static void f_delay(void *ctx, uint16_t ms)
{
    (void)ctx;
    sr_vpanel_delay(&vp, ms); /* virtual time: the test does not sleep */
}

static uint16_t pat(uint32_t x, uint32_t y)
{
    return (uint16_t)((((x * 3u + y) & 31u) << 11) | (((x + y * 5u) & 63u) << 5) |
                      ((x * 7u + y * 11u + 3u) & 31u));
}

/* Init panel `name` at rotation r through the fake, draw a pattern; return
 * the number of viewer pixels that differ from it (or -1 on an error). */
static long run(const char *name, uint8_t r, uint32_t bufsiz, int *err_out)
{
    static uint16_t line[2][320];
    lx_spi_t spi;
    lx_bus_t lb;
    lx_pins_t pins = { NULL, f_pin };
    sr_bus_t bus;
    sr_mipi_t dev;
    char msg[160];
    long bad = 0;
    uint16_t x, y;
    int err;
    memset(&fk, 0, sizeof fk);
    fk.bufsiz = bufsiz;
    fk.dc = -1;
    sr_vpanel_init(&vp, sr_vpanel_model_find(name), gram, 240u * 320u);
    if (lx_spi_open(&spi, &fake_sys, "/dev/fake-spidev", 3, 40000000u, bufsiz, msg,
                    sizeof msg) != 0) {
        *err_out = -1;
        return -1;
    }
    lx_bus_init(&lb, &spi, &pins, &bus);
    bus.delay_ms = f_delay;
    err = sr_mipi_init(&dev, sr_panel_find(name), &bus, r);
    if (!err) {
        err = sr_mipi_begin(&dev, dev.width, dev.height);
    }
    for (y = 0; !err && y < dev.height; y++) {
        for (x = 0; x < dev.width; x++) {
            line[y & 1u][x] = pat(x, y);
        }
        err = sr_mipi_line(&dev, y, line[y & 1u], dev.width);
    }
    if (!err) {
        err = sr_mipi_end(&dev);
    }
    if (!err && sr_vpanel_sync(&vp) != 0) {
        err = SR_EBUS_PROTOCOL;
    }
    *err_out = err;
    if (err) {
        lx_spi_close(&spi);
        return -1;
    }
    for (y = 0; y < dev.height; y++) {
        sr_vpanel_view_line(&vp, r, y, line[0], dev.width);
        for (x = 0; x < dev.width; x++) {
            bad += line[0][x] != pat(x, y);
        }
    }
    CHECK(lb.dc_toggles < 64u, "DC written %u times: it must change only between commands",
          lb.dc_toggles);
    CHECK(spi.bytes == fk.bytes && spi.transfers == fk.transfers, "spi counters");
    lx_spi_close(&spi);
    CHECK(fk.closed == 1, "closed once");
    return bad;
}

/* lx_gpio_pick over the chips of real boards (gpiodetect's names and labels). */
static void test_gpio_pick(void)
{
    /* Raspberry Pi 5, kernel before ~6.6.45: the header is gpiochip4 */
    static const char *const pi5_names[] = { "gpiochip0", "gpiochip1", "gpiochip2", "gpiochip3",
                                             "gpiochip4" };
    static const char *const pi5_labels[] = { "gpio-brcmstb@107d508500", "gpio-brcmstb@107d508520",
                                              "gpio-brcmstb@107d517c00", "gpio-brcmstb@107d517c20",
                                              "pinctrl-rp1" };
    /* Raspberry Pi 5, later kernels: renumbered, the header is gpiochip0 */
    static const char *const pi5n_names[] = { "gpiochip0", "gpiochip10", "gpiochip11" };
    static const char *const pi5n_labels[] = { "pinctrl-rp1", "gpio-brcmstb@107d508500",
                                               "gpio-brcmstb@107d508520" };
    /* Raspberry Pi 4: the expander comes first on some kernels */
    static const char *const pi4_names[] = { "gpiochip0", "gpiochip1" };
    static const char *const pi4_labels[] = { "raspberrypi-exp-gpio", "pinctrl-bcm2711" };
    /* Raspberry Pi 3 */
    static const char *const pi3_names[] = { "gpiochip0", "gpiochip1" };
    static const char *const pi3_labels[] = { "pinctrl-bcm2835", "raspberrypi-exp-gpio" };
    /* another SBC: no known label, gpiochip0 */
    static const char *const other_names[] = { "gpiochip1", "gpiochip0" };
    static const char *const other_labels[] = { "1f02c00.pinctrl", "300b000.pinctrl" };
    /* a label unreadable (NULL), and no gpiochip0 */
    static const char *const none_names[] = { "gpiochip2", "gpiochip3" };
    static const char *const none_labels[] = { NULL, "foo" };
    /* both an RP1 and a BCM2711 label: the RP1 (the Pi 5) wins */
    static const char *const both_names[] = { "gpiochip0", "gpiochip1" };
    static const char *const both_labels[] = { "pinctrl-bcm2711", "pinctrl-rp1" };
    CHECK(lx_gpio_pick(pi5_names, pi5_labels, 5) == 4, "Pi 5, old kernel: gpiochip4");
    CHECK(lx_gpio_pick(pi5n_names, pi5n_labels, 3) == 0, "Pi 5, new kernel: gpiochip0");
    CHECK(lx_gpio_pick(pi4_names, pi4_labels, 2) == 1, "Pi 4: the pinctrl-bcm2711 chip");
    CHECK(lx_gpio_pick(pi3_names, pi3_labels, 2) == 0, "Pi 3: pinctrl-bcm2835");
    CHECK(lx_gpio_pick(other_names, other_labels, 2) == 1, "other: the one named gpiochip0");
    CHECK(lx_gpio_pick(none_names, none_labels, 2) == -1, "none: -1 (the caller tries gpiochip0)");
    CHECK(lx_gpio_pick(both_names, both_labels, 2) == 1, "pinctrl-rp1 before pinctrl-bcm2711");
    CHECK(lx_gpio_pick(pi5_names, pi5_labels, 0) == -1, "no chips");
}

/* lx_gpio_list: only gpiochipN entries, in numeric order. */
static void test_gpio_list(void)
{
    static const char *const files[] = { "gpiochip10", "gpiochip4", "gpiomem", "gpiochip0",
                                         "gpiochipX", "gpiochip", "gpiochip2x" };
    char dir[] = "/tmp/test_gpio_list.XXXXXX";
    char path[96];
    char names[8][LX_GPIO_NAME_MAX];
    size_t i, n;
    CHECK(mkdtemp(dir) != NULL, "mkdtemp");
    for (i = 0; i < sizeof files / sizeof files[0]; i++) {
        FILE *f;
        snprintf(path, sizeof path, "%s/%s", dir, files[i]);
        f = fopen(path, "w");
        CHECK(f != NULL, "create %s", path);
        if (f != NULL) {
            fclose(f);
        }
    }
    n = lx_gpio_list(dir, names, 8);
    CHECK(n == 3 && !strcmp(names[0], "gpiochip0") && !strcmp(names[1], "gpiochip4") &&
          !strcmp(names[2], "gpiochip10"), "listed %zu: %s %s %s", n, n > 0 ? names[0] : "",
          n > 1 ? names[1] : "", n > 2 ? names[2] : "");
    CHECK(lx_gpio_list(dir, names, 2) == 2, "at most max");
    CHECK(lx_gpio_list("/nonexistent-dir", names, 8) == 0, "no directory: none");
    for (i = 0; i < sizeof files / sizeof files[0]; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, files[i]);
        unlink(path);
    }
    rmdir(dir);
}

int main(void)
{
    lx_spi_t spi;
    char msg[160];
    int err;
    long bad;

    /* open: mode, bits, speed reach the device; errors are sentences */
    memset(&fk, 0, sizeof fk);
    CHECK(lx_spi_open(&spi, &fake_sys, "/dev/fake-spidev", 3, 24000000u, 0, msg, sizeof msg) == 0,
          "open: %s", msg);
    CHECK(fk.mode == 3 && fk.bits == 8 && fk.speed == 24000000u, "mode %u bits %u speed %u",
          fk.mode, fk.bits, fk.speed);
    CHECK(spi.bufsiz >= 64u, "bufsiz from sysfs or 4096: %u", spi.bufsiz);
    lx_spi_close(&spi);
    CHECK(lx_spi_open(&spi, &fake_sys, "/dev/spidev9.9", 0, 1000000u, 0, msg, sizeof msg) != 0 &&
          strstr(msg, "/dev/spidev9.9") && strstr(msg, "No such file") && strstr(msg, "spi"),
          "missing device: '%s'", msg);
    CHECK(lx_spi_open(&spi, &fake_sys, "/dev/fake-spidev", 4, 1000000u, 0, msg, sizeof msg) != 0 &&
          strstr(msg, "mode 4"), "mode 4: '%s'", msg);
    memset(&fk, 0, sizeof fk);
    CHECK(lx_spi_open(&spi, &fake_sys, "/dev/fake-spidev", 0, 200000000u, 0, msg, sizeof msg) != 0 &&
          strstr(msg, "200000000") && fk.closed == 1, "speed refused, fd closed: '%s'", msg);

    /* the whole path, with transfer sizes that split lines and parameters */
    bad = run("st7789-240x240", 1, 1000u, &err);
    CHECK(err == 0 && bad == 0, "st7789 rot 1 bufsiz 1000: err %d (%s), %ld pixels differ", err,
          sr_vpanel_strerror(vp.err), bad);
    CHECK(fk.oversize == 0 && fk.max_len <= 1000u, "a transfer exceeded bufsiz: %u", fk.max_len);
    CHECK(fk.max_len == 480u, "a 240-pixel line goes in one transfer (largest %u)", fk.max_len);
    CHECK(fk.bl == 1 && fk.reset == 1, "backlight on, reset released");
    bad = run("ili9341-240x320", 3, 64u, &err);
    CHECK(err == 0 && bad == 0, "ili9341 rot 3 bufsiz 64: err %d (%s), %ld differ", err,
          sr_vpanel_strerror(vp.err), bad);
    CHECK(fk.oversize == 0 && fk.max_len == 64u, "lines split at bufsiz 64 (largest %u)",
          fk.max_len);
    bad = run("st7789-135x240", 2, 4096u, &err);
    CHECK(err == 0 && bad == 0, "st7789-135x240 rot 2 bufsiz 4096: err %d, %ld differ", err, bad);
    bad = run("st7789-240x240", 0, 333u, &err);
    CHECK(err == 0 && bad == 0, "st7789 bufsiz 333: err %d, %ld differ", err, bad);
    CHECK(fk.max_len == 332u && fk.odd_pixel_transfers == 0,
          "bufsiz 333 is used as 332: no pixel split (largest %u, %u odd pixel transfers)",
          fk.max_len, fk.odd_pixel_transfers);
    bad = run("ili9341-240x320", 0, 101u, &err);
    CHECK(err == 0 && bad == 0 && fk.max_len == 100u && fk.odd_pixel_transfers == 0,
          "bufsiz 101: err %d, %ld differ, largest %u, %u odd pixel transfers", err, bad,
          fk.max_len, fk.odd_pixel_transfers);

    test_gpio_pick();
    test_gpio_list();

    /* failures surface as bus errors */
    memset(&fk, 0, sizeof fk);
    {
        lx_bus_t lb;
        lx_pins_t pins = { NULL, f_pin };
        sr_bus_t bus;
        sr_mipi_t dev;
        uint16_t px[240];
        memset(px, 0, sizeof px);
        fk.bufsiz = 4096;
        sr_vpanel_init(&vp, sr_vpanel_model_find("st7789-240x240"), gram, 240u * 320u);
        lx_spi_open(&spi, &fake_sys, "/dev/fake-spidev", 0, 1000000u, 4096u, msg, sizeof msg);
        lx_bus_init(&lb, &spi, &pins, &bus);
        bus.delay_ms = f_delay;
        CHECK(sr_mipi_init(&dev, sr_panel_find("st7789-240x240"), &bus, 0) == 0, "init");
        CHECK(sr_mipi_begin(&dev, 240, 240) == 0, "begin");
        fk.fail_after = (int)fk.transfers + 1;
        CHECK(sr_mipi_line(&dev, 0, px, 240) == SR_EBUS_IO, "an ioctl error is SR_EBUS_IO");
        fk.pin_fail = 1;
        CHECK(sr_mipi_init(&dev, sr_panel_find("st7789-240x240"), &bus, 0) == SR_EBUS_PIN,
              "a GPIO error is SR_EBUS_PIN");
        lx_spi_close(&spi);
    }
    return sr_test_done("test_panel_spidev");
}
