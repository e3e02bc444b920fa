/*
 * lx_gpio_v2.c - lx_gpio over the libgpiod 2.x API: the chip by path
 * (a bare "gpiochipN" gets /dev/ in front), one line request per slot
 * built from line settings (output, initial value) and a request config
 * naming the consumer. Before requesting, the line's info tells whether
 * someone holds it, so a busy line's error names its consumer.
 */
#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lx_gpio.h"

struct lx_gpio {
    struct gpiod_chip *chip;
    struct gpiod_line_request *req[LX_GPIO_SLOTS];
    unsigned int offset[LX_GPIO_SLOTS];
    char name[64];
    char consumer[32];
};

const char *lx_gpio_api(void)
{
    return "libgpiod v2";
}

lx_gpio_t *lx_gpio_open(const char *chip, const char *consumer, char *err, size_t errlen)
{
    char path[80];
    lx_gpio_t *g = calloc(1, sizeof *g);
    if (g == NULL) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    snprintf(path, sizeof path, "%s%s", strchr(chip, '/') ? "" : "/dev/", chip);
    g->chip = gpiod_chip_open(path);
    if (g->chip == NULL) {
        int e = errno;
        snprintf(err, errlen, "GPIO chip %s: %s%s", path, strerror(e),
                 e == ENOENT || e == ENODEV ? " (see gpiodetect for the chips there are)"
                 : e == EACCES ? " (add yourself to the gpio group)" : "");
        free(g);
        return NULL;
    }
    snprintf(g->name, sizeof g->name, "%s", chip);
    snprintf(g->consumer, sizeof g->consumer, "%s", consumer);
    return g;
}

int lx_gpio_output(lx_gpio_t *g, int slot, unsigned int offset, int initial, char *err,
                   size_t errlen)
{
    struct gpiod_chip_info *ci;
    struct gpiod_line_info *li;
    struct gpiod_line_settings *ls = NULL;
    struct gpiod_line_config *lc = NULL;
    struct gpiod_request_config *rc = NULL;
    size_t lines;
    int rv = -1;
    if (slot < 0 || slot >= LX_GPIO_SLOTS) {
        snprintf(err, errlen, "GPIO slot %d out of range", slot);
        return -1;
    }
    ci = gpiod_chip_get_info(g->chip);
    lines = ci != NULL ? gpiod_chip_info_get_num_lines(ci) : 0;
    if (ci != NULL) {
        gpiod_chip_info_free(ci);
    }
    if (offset >= lines) {
        snprintf(err, errlen, "GPIO chip %s has no line %u (it has %zu lines)", g->name, offset,
                 lines);
        return -1;
    }
    li = gpiod_chip_get_line_info(g->chip, offset);
    if (li != NULL && gpiod_line_info_is_used(li)) {
        const char *who = gpiod_line_info_get_consumer(li);
        snprintf(err, errlen, "GPIO chip %s line %u is busy (used by %s)", g->name, offset,
                 who != NULL ? who : "the kernel");
        gpiod_line_info_free(li);
        return -1;
    }
    if (li != NULL) {
        gpiod_line_info_free(li);
    }
    ls = gpiod_line_settings_new();
    lc = gpiod_line_config_new();
    rc = gpiod_request_config_new();
    if (ls == NULL || lc == NULL || rc == NULL ||
        gpiod_line_settings_set_direction(ls, GPIOD_LINE_DIRECTION_OUTPUT) < 0 ||
        gpiod_line_settings_set_output_value(ls, initial ? GPIOD_LINE_VALUE_ACTIVE
                                                         : GPIOD_LINE_VALUE_INACTIVE) < 0 ||
        gpiod_line_config_add_line_settings(lc, &offset, 1, ls) < 0) {
        snprintf(err, errlen, "GPIO chip %s line %u: %s", g->name, offset, strerror(errno));
        goto out;
    }
    gpiod_request_config_set_consumer(rc, g->consumer);
    g->req[slot] = gpiod_chip_request_lines(g->chip, rc, lc);
    if (g->req[slot] == NULL) {
        int e = errno;
        snprintf(err, errlen, "GPIO chip %s line %u: %s%s", g->name, offset, strerror(e),
                 e == EBUSY ? " (the line is busy)" : "");
        goto out;
    }
    g->offset[slot] = offset;
    rv = 0;
out:
    if (rc != NULL) {
        gpiod_request_config_free(rc);
    }
    if (lc != NULL) {
        gpiod_line_config_free(lc);
    }
    if (ls != NULL) {
        gpiod_line_settings_free(ls);
    }
    return rv;
}

int lx_gpio_set(lx_gpio_t *g, int slot, int value)
{
    if (slot < 0 || slot >= LX_GPIO_SLOTS || g->req[slot] == NULL) {
        return 0;
    }
    return gpiod_line_request_set_value(g->req[slot], g->offset[slot],
                                        value ? GPIOD_LINE_VALUE_ACTIVE
                                              : GPIOD_LINE_VALUE_INACTIVE) < 0 ? -1 : 0;
}

void lx_gpio_close(lx_gpio_t *g)
{
    int i;
    if (g == NULL) {
        return;
    }
    for (i = 0; i < LX_GPIO_SLOTS; i++) {
        if (g->req[i] != NULL) {
            gpiod_line_request_release(g->req[i]);
        }
    }
    gpiod_chip_close(g->chip);
    free(g);
}
