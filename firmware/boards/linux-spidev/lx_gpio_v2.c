/*
 * lx_gpio_v2.c - lx_gpio over the libgpiod 2.x API: the chip by path (a
 * bare "gpiochipN" gets /dev/ in front), by label (v2 has no lookup, so
 * the chips in /dev are opened in turn and their labels compared), or by
 * default the chip lx_gpio_pick chooses from every chip's label. One line
 * request per slot built from line settings (output, initial value) and a
 * request config naming the consumer. Before requesting, the line's info
 * tells whether someone holds it, so a busy line's error names its
 * consumer.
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
    size_t lines;
    char name[64];
    char label[64];
    char consumer[32];
    char describe[160];
};

const char *lx_gpio_api(void)
{
    return "libgpiod v2";
}

const char *lx_gpio_describe(const lx_gpio_t *g)
{
    return g->describe;
}

/* The label of /dev/<name> into label (empty if it cannot be read). */
static void chip_label(const char *name, char *label, size_t n)
{
    char path[80];
    struct gpiod_chip *c;
    label[0] = '\0';
    snprintf(path, sizeof path, "/dev/%s", name);
    c = gpiod_chip_open(path);
    if (c != NULL) {
        struct gpiod_chip_info *ci = gpiod_chip_get_info(c);
        if (ci != NULL) {
            snprintf(label, n, "%s", gpiod_chip_info_get_label(ci));
            gpiod_chip_info_free(ci);
        }
        gpiod_chip_close(c);
    }
}

/* Which chip in /dev: chip is a label (want != NULL) or NULL (the
 * default). The name goes into out; 0, or -1 if no chip has the label. */
static int find_chip(const char *want, char *out, size_t n)
{
    static char names[LX_GPIO_CHIPS_MAX][LX_GPIO_NAME_MAX];
    static char labels[LX_GPIO_CHIPS_MAX][64];
    const char *np[LX_GPIO_CHIPS_MAX], *lp[LX_GPIO_CHIPS_MAX];
    size_t count = lx_gpio_list("/dev", names, LX_GPIO_CHIPS_MAX), i;
    int pick;
    for (i = 0; i < count; i++) {
        chip_label(names[i], labels[i], sizeof labels[i]);
        np[i] = names[i];
        lp[i] = labels[i][0] != '\0' ? labels[i] : NULL;
        if (want != NULL && lp[i] != NULL && strcmp(lp[i], want) == 0) {
            snprintf(out, n, "%s", names[i]);
            return 0;
        }
    }
    if (want != NULL) {
        return -1;
    }
    pick = lx_gpio_pick(np, lp, count);
    snprintf(out, n, "%s", pick >= 0 ? names[pick] : "gpiochip0");
    return 0;
}

/* A name or path, not a label: has a '/', or is "gpiochip" and digits. */
static int is_chip_name(const char *chip)
{
    size_t i;
    if (strchr(chip, '/') != NULL) {
        return 1;
    }
    if (strncmp(chip, "gpiochip", 8) != 0 || chip[8] == '\0') {
        return 0;
    }
    for (i = 8; chip[i] != '\0'; i++) {
        if (chip[i] < '0' || chip[i] > '9') {
            return 0;
        }
    }
    return 1;
}

lx_gpio_t *lx_gpio_open(const char *chip, const char *consumer, char *err, size_t errlen)
{
    char path[80], name[LX_GPIO_NAME_MAX + 8];
    struct gpiod_chip_info *ci;
    lx_gpio_t *g = calloc(1, sizeof *g);
    if (g == NULL) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    if (chip == NULL || !is_chip_name(chip)) {
        if (find_chip(chip, name, sizeof name) != 0) {
            snprintf(err, errlen,
                     "GPIO chip %s: no chip has that name or label (see gpiodetect for the "
                     "chips there are)", chip);
            free(g);
            return NULL;
        }
        chip = name;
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
    ci = gpiod_chip_get_info(g->chip);
    if (ci == NULL) {
        snprintf(err, errlen, "GPIO chip %s: cannot read its info: %s", path, strerror(errno));
        gpiod_chip_close(g->chip);
        free(g);
        return NULL;
    }
    g->lines = gpiod_chip_info_get_num_lines(ci);
    snprintf(g->label, sizeof g->label, "%s", gpiod_chip_info_get_label(ci));
    gpiod_chip_info_free(ci);
    snprintf(g->name, sizeof g->name, "%s", chip);
    snprintf(g->consumer, sizeof g->consumer, "%s", consumer);
    snprintf(g->describe, sizeof g->describe, "%s [%s], %zu lines", g->name, g->label,
             g->lines);
    return g;
}

int lx_gpio_output(lx_gpio_t *g, int slot, unsigned int offset, int initial, char *err,
                   size_t errlen)
{
    struct gpiod_line_info *li;
    struct gpiod_line_settings *ls = NULL;
    struct gpiod_line_config *lc = NULL;
    struct gpiod_request_config *rc = NULL;
    int rv = -1;
    if (slot < 0 || slot >= LX_GPIO_SLOTS) {
        snprintf(err, errlen, "GPIO slot %d out of range", slot);
        return -1;
    }
    if (offset >= g->lines) {
        snprintf(err, errlen, "GPIO chip %s has no line %u (it has %zu lines)", g->name, offset,
                 g->lines);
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
