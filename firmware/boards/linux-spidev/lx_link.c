/*
 * lx_link.c - tty, pty and TCP links. Reads wait with poll() for the first
 * byte up to the timeout and then take what is there; a closed TCP client
 * (read of 0, or an error) reports the link closed so the caller can
 * accept the next one. TCP binds 127.0.0.1 only.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include "lx_link.h"

static speed_t baud_const(uint32_t baud)
{
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 2000000: return B2000000;
    default: return 0;
    }
}

static int make_raw(int fd, uint32_t baud)
{
    struct termios tio;
    if (tcgetattr(fd, &tio) < 0) {
        return -1;
    }
    cfmakeraw(&tio);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    if (baud != 0 && (cfsetispeed(&tio, baud_const(baud)) < 0 ||
                      cfsetospeed(&tio, baud_const(baud)) < 0)) {
        return -1;
    }
    return tcsetattr(fd, TCSANOW, &tio);
}

int lx_link_open(lx_link_t *l, const char *spec, uint32_t baud, char *err, size_t errlen)
{
    memset(l, 0, sizeof *l);
    l->fd = l->listen_fd = l->keep_fd = -1;
    if (strncmp(spec, "tty:", 4) == 0) {
        l->kind = 0;
        if (baud_const(baud) == 0) {
            snprintf(err, errlen, "--baud %lu is not a standard rate", (unsigned long)baud);
            return -1;
        }
        l->fd = open(spec + 4, O_RDWR | O_NOCTTY);
        if (l->fd < 0 || make_raw(l->fd, baud) < 0) {
            int e = errno;
            snprintf(err, errlen, "%s: %s%s", spec + 4, strerror(e),
                     e == EACCES ? " (add yourself to the dialout group)" : "");
            return -1;
        }
        return 0;
    }
    if (strcmp(spec, "pty") == 0) {
        const char *name;
        l->kind = 1;
        l->fd = posix_openpt(O_RDWR | O_NOCTTY);
        if (l->fd < 0 || grantpt(l->fd) < 0 || unlockpt(l->fd) < 0 ||
            (name = ptsname(l->fd)) == NULL) {
            snprintf(err, errlen, "pty: %s", strerror(errno));
            return -1;
        }
        l->keep_fd = open(name, O_RDWR | O_NOCTTY);
        if (l->keep_fd < 0 || make_raw(l->keep_fd, 0) < 0) {
            snprintf(err, errlen, "pty %s: %s", name, strerror(errno));
            return -1;
        }
        printf("link: pty %s\n", name);
        fflush(stdout);
        return 0;
    }
    if (strncmp(spec, "tcp:", 4) == 0) {
        struct sockaddr_in a;
        char *end;
        long port = strtol(spec + 4, &end, 10);
        int one = 1;
        l->kind = 2;
        if (*end != '\0' || port < 1 || port > 65535) {
            snprintf(err, errlen, "--link %s: the port must be 1..65535", spec);
            return -1;
        }
        l->listen_fd = socket(AF_INET, SOCK_STREAM, 0);
        memset(&a, 0, sizeof a);
        a.sin_family = AF_INET;
        a.sin_port = htons((uint16_t)port);
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (l->listen_fd < 0 ||
            setsockopt(l->listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) < 0 ||
            bind(l->listen_fd, (struct sockaddr *)&a, sizeof a) < 0 ||
            listen(l->listen_fd, 1) < 0) {
            snprintf(err, errlen, "tcp 127.0.0.1:%ld: %s", port, strerror(errno));
            return -1;
        }
        printf("link: tcp 127.0.0.1:%ld\n", port);
        fflush(stdout);
        return 0;
    }
    snprintf(err, errlen, "--link '%s': give tty:DEVICE, pty or tcp:PORT", spec);
    return -1;
}

int lx_link_accept(lx_link_t *l, char *err, size_t errlen)
{
    int one = 1;
    if (l->kind != 2) {
        return 0;
    }
    if (l->fd >= 0) {
        close(l->fd);
    }
    do {
        l->fd = accept(l->listen_fd, NULL, NULL);
    } while (l->fd < 0 && errno == EINTR);
    if (l->fd < 0) {
        snprintf(err, errlen, "tcp accept: %s", strerror(errno));
        return -1;
    }
    (void)setsockopt(l->fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    return 0;
}

static int32_t link_read(void *ctx, uint8_t *buf, uint32_t n, uint32_t timeout_ms)
{
    lx_link_t *l = ctx;
    struct pollfd p;
    ssize_t r;
    int k;
    p.fd = l->fd;
    p.events = POLLIN;
    p.revents = 0;
    k = poll(&p, 1, (int)(timeout_ms > 60000u ? 60000u : timeout_ms));
    if (k == 0 || (k < 0 && errno == EINTR)) {
        return 0;
    }
    if (k < 0) {
        return -1;
    }
    r = read(l->fd, buf, n);
    if (r > 0) {
        return (int32_t)r;
    }
    if (r < 0 && (errno == EAGAIN || errno == EINTR)) {
        return 0;
    }
    return l->kind == 0 ? 0 : -1; /* a tty has no end; a socket or pty does */
}

static int32_t link_write(void *ctx, const uint8_t *buf, uint32_t n)
{
    lx_link_t *l = ctx;
    uint32_t done = 0;
    while (done < n) {
        ssize_t w = write(l->fd, buf + done, n - done);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w <= 0) {
            return -1;
        }
        done += (uint32_t)w;
    }
    return (int32_t)n;
}

void lx_link_transport(lx_link_t *l, sr_transport_t *t)
{
    t->ctx = l;
    t->read = link_read;
    t->write = link_write;
}

void lx_link_close(lx_link_t *l)
{
    if (l->fd >= 0) {
        close(l->fd);
    }
    if (l->listen_fd >= 0) {
        close(l->listen_fd);
    }
    if (l->keep_fd >= 0) {
        close(l->keep_fd);
    }
    l->fd = l->listen_fd = l->keep_fd = -1;
}
