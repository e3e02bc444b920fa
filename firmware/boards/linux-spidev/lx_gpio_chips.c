/*
 * lx_gpio_chips.c - what both libgpiod back ends share: the list of GPIO
 * chips in /dev (directory entries "gpiochipN", sorted by N so that
 * gpiochip10 comes after gpiochip4) and the choice of the default chip
 * by label (lx_gpio_pick, a pure function the tests run over the label
 * lists of real boards).
 */
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lx_gpio.h"

int lx_gpio_pick(const char *const *names, const char *const *labels, size_t n)
{
    static const char *const preferred[] = LX_GPIO_LABELS;
    size_t p, i;
    for (p = 0; p < sizeof preferred / sizeof preferred[0]; p++) {
        for (i = 0; i < n; i++) {
            if (labels[i] != NULL && strcmp(labels[i], preferred[p]) == 0) {
                return (int)i;
            }
        }
    }
    for (i = 0; i < n; i++) {
        if (names[i] != NULL && strcmp(names[i], "gpiochip0") == 0) {
            return (int)i;
        }
    }
    return -1;
}

/* N of "gpiochipN", or -1 for any other name. */
static long chip_number(const char *name)
{
    char *end;
    long v;
    if (strncmp(name, "gpiochip", 8) != 0 || name[8] < '0' || name[8] > '9') {
        return -1;
    }
    v = strtol(name + 8, &end, 10);
    return (*end == '\0' && v >= 0) ? v : -1;
}

static int by_number(const void *a, const void *b)
{
    long x = chip_number((const char *)a), y = chip_number((const char *)b);
    return (x > y) - (x < y);
}

size_t lx_gpio_list(const char *dir, char (*names)[LX_GPIO_NAME_MAX], size_t max)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    size_t n = 0;
    if (d == NULL) {
        return 0;
    }
    while (n < max && (e = readdir(d)) != NULL) {
        if (chip_number(e->d_name) >= 0 && strlen(e->d_name) < LX_GPIO_NAME_MAX) {
            snprintf(names[n++], LX_GPIO_NAME_MAX, "%s", e->d_name);
        }
    }
    closedir(d);
    qsort(names, n, LX_GPIO_NAME_MAX, by_number);
    return n;
}
