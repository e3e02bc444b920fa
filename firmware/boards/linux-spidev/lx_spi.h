/*
 * lx_spi.h - spidev for the linux-spidev board: open with mode, 8 bits per
 * word and speed, and write buffers split into transfers no larger than
 * the spidev buffer (bufsiz, /sys/module/spidev/parameters/bufsiz, 4096 by
 * default). The system calls go through lx_sys_t, so the tests run this
 * layer over a fake device.
 */
#ifndef LX_SPI_H
#define LX_SPI_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    int (*open)(const char *path, int flags);
    int (*ioctl)(int fd, unsigned long req, void *arg);
    int (*close)(int fd);
} lx_sys_t;

/* The real system calls. */
extern const lx_sys_t lx_sys_posix;

typedef struct {
    const lx_sys_t *sys;
    int fd;
    uint32_t speed_hz;
    uint32_t bufsiz;         /* largest single transfer */
    uint32_t transfers;      /* ioctl(SPI_IOC_MESSAGE) calls so far */
    uint64_t bytes;          /* bytes written so far */
} lx_spi_t;

/* Open path (e.g. /dev/spidev0.0) in mode 0..3 at speed_hz, transfers of at
 * most bufsiz bytes (0: read the spidev module parameter, else 4096),
 * rounded down to even so that no pixel is split between transfers.
 * Returns 0, or -1 with a sentence in err. */
int lx_spi_open(lx_spi_t *spi, const lx_sys_t *sys, const char *path, uint8_t mode,
                uint32_t speed_hz, uint32_t bufsiz, char *err, size_t errlen);

/* Write n bytes (split by bufsiz). Returns 0 or -1 (errno kept). */
int lx_spi_write(lx_spi_t *spi, const uint8_t *data, uint32_t n);

void lx_spi_close(lx_spi_t *spi);

/* spidev's bufsiz from sysfs, or 4096 when it cannot be read. */
uint32_t lx_spi_bufsiz(void);

#endif
