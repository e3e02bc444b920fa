/*
 * lx_link.h - the device link of the linux-spidev board as the app's
 * transport: a tty (USB gadget serial, a UART), a pseudo-terminal (its path
 * printed), or TCP on 127.0.0.1 (one client at a time).
 */
#ifndef LX_LINK_H
#define LX_LINK_H

#include <stddef.h>
#include <stdint.h>
#include "sr_app.h"

typedef struct {
    int kind;          /* 0 tty, 1 pty, 2 tcp */
    int fd;            /* the open link, -1 none */
    int listen_fd;     /* tcp */
    int keep_fd;       /* pty: the slave side, kept open */
} lx_link_t;

/* Open spec: "tty:/dev/ttyGS0", "pty" or "tcp:PORT" (baud for a tty).
 * Returns 0, or -1 with a sentence in err. */
int lx_link_open(lx_link_t *l, const char *spec, uint32_t baud, char *err, size_t errlen);

/* tcp: wait for the next client. Returns 0, or -1 with err. */
int lx_link_accept(lx_link_t *l, char *err, size_t errlen);

/* The app's transport over l. */
void lx_link_transport(lx_link_t *l, sr_transport_t *t);

void lx_link_close(lx_link_t *l);

#endif
