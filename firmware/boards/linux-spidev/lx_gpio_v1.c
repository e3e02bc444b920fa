/*
 * lx_gpio_v1.c - lx_gpio over the libgpiod 1.x API: a chip handle
 * (gpiod_chip_open_lookup takes a name, path, label or number; with no
 * chip given, the one lx_gpio_pick chooses from every chip's label), one
 * gpiod_line per slot requested as an output. A busy line is found before
 * the request (gpiod_line_is_used after the chip read its info) so the
 * error can name its consumer.
 */
#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lx_gpio.h"

struct lx_gpio {
    struct gpiod_chip *chip;
    struct gpiod_line *line[LX_GPIO_SLOTS];
    char name[64];
    char consumer[32];
    char describe[160];
};

const char *lx_gpio_api(void)
{
    return "libgpiod v1";
}

const char *lx_gpio_describe(const lx_gpio_t *g)
{
    return g->describe;
}

/* The default chip's name into out. */
static void default_chip(char *out, size_t n)
{
    static char names[LX_GPIO_CHIPS_MAX][LX_GPIO_NAME_MAX];
    static char labels[LX_GPIO_CHIPS_MAX][64];
    const char *np[LX_GPIO_CHIPS_MAX], *lp[LX_GPIO_CHIPS_MAX];
    size_t count = lx_gpio_list("/dev", names, LX_GPIO_CHIPS_MAX), i;
    int pick;
    for (i = 0; i < count; i++) {
        struct gpiod_chip *c = gpiod_chip_open_by_name(names[i]);
        labels[i][0] = '\0';
        if (c != NULL) {
            snprintf(labels[i], sizeof labels[i], "%s", gpiod_chip_label(c));
            gpiod_chip_close(c);
        }
        np[i] = names[i];
        lp[i] = labels[i][0] != '\0' ? labels[i] : NULL;
    }
    pick = lx_gpio_pick(np, lp, count);
    snprintf(out, n, "%s", pick >= 0 ? names[pick] : "gpiochip0");
}

lx_gpio_t *lx_gpio_open(const char *chip, const char *consumer, char *err, size_t errlen)
{
    char name[LX_GPIO_NAME_MAX];
    lx_gpio_t *g = calloc(1, sizeof *g);
    if (g == NULL) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    if (chip == NULL) {
        default_chip(name, sizeof name);
        chip = name;
    }
    g->chip = gpiod_chip_open_lookup(chip);
    if (g->chip == NULL) {
        int e = errno;
        snprintf(err, errlen, "GPIO chip %s: %s%s", chip, strerror(e),
                 e == ENOENT || e == ENODEV ? " (see gpiodetect for the chips there are)"
                 : e == EACCES ? " (add yourself to the gpio group)" : "");
        free(g);
        return NULL;
    }
    snprintf(g->name, sizeof g->name, "%s", chip);
    snprintf(g->consumer, sizeof g->consumer, "%s", consumer);
    snprintf(g->describe, sizeof g->describe, "%s [%s], %u lines", gpiod_chip_name(g->chip),
             gpiod_chip_label(g->chip), gpiod_chip_num_lines(g->chip));
    return g;
}

int lx_gpio_output(lx_gpio_t *g, int slot, unsigned int offset, int initial, char *err,
                   size_t errlen)
{
    struct gpiod_line *line;
    if (slot < 0 || slot >= LX_GPIO_SLOTS) {
        snprintf(err, errlen, "GPIO slot %d out of range", slot);
        return -1;
    }
    if (offset >= gpiod_chip_num_lines(g->chip)) {
        snprintf(err, errlen, "GPIO chip %s has no line %u (it has %u lines)", g->name, offset,
                 gpiod_chip_num_lines(g->chip));
        return -1;
    }
    line = gpiod_chip_get_line(g->chip, offset);
    if (line == NULL) {
        snprintf(err, errlen, "GPIO chip %s line %u: %s", g->name, offset, strerror(errno));
        return -1;
    }
    if (gpiod_line_is_used(line)) {
        const char *who = gpiod_line_consumer(line);
        snprintf(err, errlen, "GPIO chip %s line %u is busy (used by %s)", g->name, offset,
                 who != NULL ? who : "the kernel");
        return -1;
    }
    if (gpiod_line_request_output(line, g->consumer, initial) < 0) {
        int e = errno;
        snprintf(err, errlen, "GPIO chip %s line %u: %s%s", g->name, offset, strerror(e),
                 e == EBUSY ? " (the line is busy)" : "");
        return -1;
    }
    g->line[slot] = line;
    return 0;
}

int lx_gpio_set(lx_gpio_t *g, int slot, int value)
{
    if (slot < 0 || slot >= LX_GPIO_SLOTS || g->line[slot] == NULL) {
        return 0; /* a pin the board does not have */
    }
    return gpiod_line_set_value(g->line[slot], value) < 0 ? -1 : 0;
}

void lx_gpio_close(lx_gpio_t *g)
{
    int i;
    if (g == NULL) {
        return;
    }
    for (i = 0; i < LX_GPIO_SLOTS; i++) {
        if (g->line[i] != NULL) {
            gpiod_line_release(g->line[i]);
        }
    }
    gpiod_chip_close(g->chip);
    free(g);
}
