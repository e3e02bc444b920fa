/*
 * lx_spi.c - the spidev layer. One SPI_IOC_MESSAGE(1) per chunk of at most
 * bufsiz bytes (spidev refuses a larger transfer with EMSGSIZE); chip
 * select is the controller's, toggled per transfer, which the panel
 * tolerates because DC, not CS, marks commands.
 */
#include <errno.h>
#include <fcntl.h>
#include <linux/spi/spidev.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "lx_spi.h"

static int sys_open(const char *path, int flags) { return open(path, flags); }
static int sys_ioctl(int fd, unsigned long req, void *arg) { return ioctl(fd, req, arg); }
static int sys_close(int fd) { return close(fd); }

const lx_sys_t lx_sys_posix = { sys_open, sys_ioctl, sys_close };

uint32_t lx_spi_bufsiz(void)
{
    FILE *f = fopen("/sys/module/spidev/parameters/bufsiz", "r");
    unsigned long v = 0;
    if (f != NULL) {
        if (fscanf(f, "%lu", &v) != 1) {
            v = 0;
        }
        fclose(f);
    }
    return (v >= 64u && v <= 1048576u) ? (uint32_t)v : 4096u;
}

int lx_spi_open(lx_spi_t *spi, const lx_sys_t *sys, const char *path, uint8_t mode,
                uint32_t speed_hz, uint32_t bufsiz, char *err, size_t errlen)
{
    uint8_t m = mode, bits = 8;
    uint32_t hz = speed_hz;
    memset(spi, 0, sizeof *spi);
    spi->sys = sys;
    spi->fd = -1;
    if (mode > 3) {
        snprintf(err, errlen, "SPI mode %u is not 0..3", mode);
        return -1;
    }
    spi->fd = sys->open(path, O_RDWR);
    if (spi->fd < 0) {
        int e = errno;
        snprintf(err, errlen, "%s: %s%s", path, strerror(e),
                 e == ENOENT ? " (enable SPI: dtparam=spi=on, or load spidev)"
                 : e == EACCES ? " (add yourself to the spi group)" : "");
        return -1;
    }
    if (sys->ioctl(spi->fd, SPI_IOC_WR_MODE, &m) < 0 ||
        sys->ioctl(spi->fd, SPI_IOC_WR_BITS_PER_WORD, &bits) < 0 ||
        sys->ioctl(spi->fd, SPI_IOC_WR_MAX_SPEED_HZ, &hz) < 0) {
        snprintf(err, errlen, "%s: cannot set mode %u, 8 bits, %lu Hz: %s", path, mode,
                 (unsigned long)speed_hz, strerror(errno));
        sys->close(spi->fd);
        spi->fd = -1;
        return -1;
    }
    spi->speed_hz = speed_hz;
    /* even: a transfer boundary (where the controller's CS may toggle)
     * never falls inside an RGB565 pixel */
    spi->bufsiz = (bufsiz ? bufsiz : lx_spi_bufsiz()) & ~1u;
    return 0;
}

int lx_spi_write(lx_spi_t *spi, const uint8_t *data, uint32_t n)
{
    while (n > 0) {
        struct spi_ioc_transfer t;
        uint32_t k = n < spi->bufsiz ? n : spi->bufsiz;
        memset(&t, 0, sizeof t);
        t.tx_buf = (uint64_t)(uintptr_t)data;
        t.len = k;
        t.speed_hz = spi->speed_hz;
        t.bits_per_word = 8;
        if (spi->sys->ioctl(spi->fd, SPI_IOC_MESSAGE(1), &t) < 0) {
            return -1;
        }
        spi->transfers++;
        spi->bytes += k;
        data += k;
        n -= k;
    }
    return 0;
}

void lx_spi_close(lx_spi_t *spi)
{
    if (spi->fd >= 0) {
        spi->sys->close(spi->fd);
        spi->fd = -1;
    }
}
