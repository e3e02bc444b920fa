/*
 * test_link.c - the C link codec (firmware/core/sr_link.c) against the
 * shared vectors tests/vectors/link_vectors.json, which the Python codec
 * (host/scanray/link.py, on the cobs package and zlib) checks too.
 *
 * The file holds one vector per line, so this reads it line by line and
 * pulls the fields out by name; no JSON library is needed. For every packet
 * vector: the encoder must produce the wire bytes exactly, the decoder must
 * give back type, seq and payload, and feeding the wire bytes one at a time
 * through a buffer of exactly the needed size must work (and one byte less
 * must report oversize). Bad frames and streams must give the listed
 * results in order. Then properties the vectors cannot state: a long run of
 * random bytes never writes outside the buffer (canaries) and a valid
 * packet after it still decodes; the streaming encoder split at every
 * position equals the one-shot encoder.
 *
 * Usage: test_link [path/to/link_vectors.json]
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr_link.h"

static int failures;
static int checks;

#define CHECK(cond, ...) do { checks++; if (!(cond)) { failures++; \
    fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__); fprintf(stderr, __VA_ARGS__); \
    fputc('\n', stderr); } } while (0)

#define MAXB 140000u

static uint8_t payload[70000], wire[MAXB], out[MAXB], rxbuf[70100];

static const char *find_key(const char *line, const char *key)
{
    char pat[64];
    const char *p;
    snprintf(pat, sizeof pat, "\"%s\": ", key);
    p = strstr(line, pat);
    return p ? p + strlen(pat) : NULL;
}

static long get_int(const char *line, const char *key, long dflt)
{
    const char *p = find_key(line, key);
    return p ? strtol(p, NULL, 10) : dflt;
}

/* Copy the string value of key into dst (at most cap-1 chars). */
static int get_str(const char *line, const char *key, char *dst, size_t cap)
{
    const char *p = find_key(line, key), *e;
    size_t n;
    if (p == NULL || *p != '"') {
        return -1;
    }
    p++;
    e = strchr(p, '"');
    if (e == NULL) {
        return -1;
    }
    n = (size_t)(e - p);
    if (n >= cap) {
        n = cap - 1;
    }
    memcpy(dst, p, n);
    dst[n] = '\0';
    return 0;
}

static uint32_t get_hex(const char *line, const char *key, uint8_t *dst, uint32_t cap)
{
    const char *p = find_key(line, key);
    uint32_t n = 0;
    if (p == NULL || *p != '"') {
        return 0;
    }
    p++;
    while (p[0] != '"' && p[1] != '\0' && n < cap) {
        unsigned v;
        if (sscanf(p, "%2x", &v) != 1) {
            break;
        }
        dst[n++] = (uint8_t)v;
        p += 2;
    }
    return n;
}

static const char *kind(int r)
{
    switch (r) {
    case 1: return "ok";
    case SR_ELINK_COBS: return "cobs";
    case SR_ELINK_OVERSIZE: return "oversize";
    case SR_ELINK_SHORT: return "short";
    case SR_ELINK_LENGTH: return "length";
    case SR_ELINK_CRC: return "crc";
    default: return "?";
    }
}

/* Feed wire[0..n) through a decoder with capacity cap; write each result
 * (as "ok:type:seq" or a kind) into res, space-separated. Returns the last
 * packet in *last. */
static void run_stream(const uint8_t *w, uint32_t n, uint32_t cap, char *res, size_t rcap,
                       sr_link_packet_t *last)
{
    sr_link_rx_t rx;
    uint32_t i;
    res[0] = '\0';
    sr_link_rx_init(&rx, rxbuf, cap);
    for (i = 0; i < n; i++) {
        sr_link_packet_t pkt;
        int r = sr_link_rx_feed(&rx, w[i], &pkt);
        char one[32];
        if (r == 0) {
            continue;
        }
        if (r == 1) {
            snprintf(one, sizeof one, "ok:%u:%u", pkt.type, pkt.seq);
            if (last) {
                *last = pkt;
            }
        } else {
            snprintf(one, sizeof one, "%s", kind(r));
        }
        if (res[0] != '\0') {
            strncat(res, " ", rcap - strlen(res) - 1);
        }
        strncat(res, one, rcap - strlen(res) - 1);
    }
}

static void check_packet(const char *line)
{
    char name[128], res[256];
    long type = get_int(line, "type", -1), seq = get_int(line, "seq", -1);
    uint32_t plen = get_hex(line, "payload", payload, sizeof payload);
    uint32_t wlen = get_hex(line, "wire", wire, sizeof wire);
    int32_t n;
    sr_link_packet_t pkt;
    uint32_t need = plen + SR_LINK_OVERHEAD;

    get_str(line, "name", name, sizeof name);
    n = sr_link_encode((uint8_t)type, (uint16_t)seq, payload, (uint16_t)plen, out, sizeof out);
    CHECK(n == (int32_t)wlen && memcmp(out, wire, wlen) == 0,
          "%s: encoder gives %ld bytes, vector %u", name, (long)n, wlen);
    CHECK((uint32_t)n <= SR_LINK_WIRE_MAX(plen), "%s: %ld bytes over SR_LINK_WIRE_MAX", name,
          (long)n);
    CHECK(sr_link_encode((uint8_t)type, (uint16_t)seq, payload, (uint16_t)plen, out,
                         wlen - 1) == SR_ELINK_OVERSIZE, "%s: encoder ignores cap", name);

    memset(&pkt, 0, sizeof pkt);
    run_stream(wire, wlen, need, res, sizeof res, &pkt);
    {
        char want[32];
        snprintf(want, sizeof want, "ok:%ld:%ld", type, seq);
        CHECK(strcmp(res, want) == 0, "%s: decoder gives '%s', want '%s'", name, res, want);
        CHECK(pkt.len == plen && (plen == 0 || memcmp(pkt.payload, payload, plen) == 0),
              "%s: payload differs", name);
    }
    run_stream(wire, wlen, need - 1, res, sizeof res, NULL);
    CHECK(strcmp(res, "oversize") == 0, "%s: cap-1 gives '%s'", name, res);
}

static void check_bad(const char *line)
{
    char name[128], want[32], res[256];
    uint32_t wlen = get_hex(line, "wire", wire, sizeof wire);
    long cap = get_int(line, "cap", 600);
    get_str(line, "name", name, sizeof name);
    get_str(line, "error", want, sizeof want);
    run_stream(wire, wlen, (uint32_t)cap, res, sizeof res, NULL);
    if (strcmp(want, "ok") == 0) {
        CHECK(strncmp(res, "ok:", 3) == 0, "%s: gives '%s', want ok", name, res);
    } else {
        CHECK(strcmp(res, want) == 0, "%s: gives '%s', want '%s'", name, res, want);
    }
}

static void check_streamv(const char *line)
{
    char name[128], want[256], res[256];
    const char *p = find_key(line, "results");
    uint32_t wlen = get_hex(line, "wire", wire, sizeof wire);
    size_t k = 0;
    get_str(line, "name", name, sizeof name);
    want[0] = '\0';
    if (p != NULL && *p == '[') {
        p++;
        while (*p && *p != ']') {
            if (*p == '"') {
                const char *e = strchr(p + 1, '"');
                size_t n = e ? (size_t)(e - p - 1) : 0;
                if (k && k < sizeof want - 1) {
                    want[k++] = ' ';
                }
                if (e && k + n < sizeof want) {
                    memcpy(want + k, p + 1, n);
                    k += n;
                }
                p = e ? e + 1 : p + 1;
            } else {
                p++;
            }
        }
        want[k] = '\0';
    }
    run_stream(wire, wlen, 70000, res, sizeof res, NULL);
    CHECK(strcmp(res, want) == 0, "%s: gives '%s', want '%s'", name, res, want);
}

/* ---- properties ---- */

static uint32_t rng_state = 12345u;
static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return rng_state;
}

static void check_canaries(void)
{
    static uint8_t guarded[64 + 300 + 64];
    sr_link_rx_t rx;
    sr_link_packet_t pkt;
    uint32_t i, ok = 0;
    int32_t n;
    uint8_t good[64];
    memset(guarded, 0xA5, sizeof guarded);
    sr_link_rx_init(&rx, guarded + 64, 300);
    for (i = 0; i < 2000000u; i++) {
        uint8_t b = (uint8_t)rnd();
        if ((rnd() & 63u) == 0u) {
            b = 0; /* frames of many lengths */
        }
        if (sr_link_rx_feed(&rx, b, &pkt) == 1) {
            ok++;
        }
    }
    for (i = 0; i < 64; i++) {
        CHECK(guarded[i] == 0xA5 && guarded[64 + 300 + i] == 0xA5, "decoder wrote outside its buffer");
    }
    n = sr_link_encode(SR_PKT_PING, 77, (const uint8_t *)"x", 1, good, sizeof good);
    CHECK(n > 0, "encode");
    {
        uint8_t z = 0;
        int r = 0;
        (void)sr_link_rx_feed(&rx, z, &pkt); /* end whatever the noise left open */
        for (i = 0; i < (uint32_t)n; i++) {
            r = sr_link_rx_feed(&rx, good[i], &pkt);
        }
        CHECK(r == 1 && pkt.seq == 77, "no resync after noise");
    }
    printf("  random bytes: %u accidental valid packets in 2M bytes\n", ok);
}

typedef struct {
    uint8_t *p;
    uint32_t n;
} sink_t;

static int32_t sink(void *ctx, const uint8_t *buf, uint32_t n)
{
    sink_t *s = (sink_t *)ctx;
    memcpy(s->p + s->n, buf, n);
    s->n += n;
    return (int32_t)n;
}

static void check_streaming(void)
{
    uint32_t len, split;
    for (len = 0; len < 700; len += 37) {
        int32_t n;
        uint32_t i;
        for (i = 0; i < len; i++) {
            payload[i] = (uint8_t)((rnd() & 3u) ? rnd() : 0u);
        }
        n = sr_link_encode(SR_PKT_LINES, (uint16_t)len, payload, (uint16_t)len, wire, sizeof wire);
        for (split = 0; split <= len; split += 13) {
            sr_link_tx_t tx;
            sink_t s = {out, 0};
            int e;
            sr_link_tx_init(&tx, sink, &s);
            e = sr_link_tx_begin(&tx, SR_PKT_LINES, (uint16_t)len, (uint16_t)len);
            e |= sr_link_tx_data(&tx, payload, split);
            e |= sr_link_tx_data(&tx, payload + split, len - split);
            e |= sr_link_tx_end(&tx);
            CHECK(e == 0 && (int32_t)s.n == n && memcmp(out, wire, s.n) == 0,
                  "streaming len %u split %u differs", len, split);
        }
    }
    {
        sr_link_tx_t tx;
        sink_t s = {out, 0};
        char res[64];
        sr_link_tx_init(&tx, sink, &s);
        CHECK(sr_link_tx_begin(&tx, 1, 1, 4) == 0, "begin");
        CHECK(sr_link_tx_begin(&tx, 1, 1, 4) == SR_ELINK_STATE, "double begin");
        CHECK(sr_link_tx_data(&tx, payload, 5) == SR_ELINK_STATE, "data past len");
        CHECK(sr_link_tx_data(&tx, payload, 2) == 0, "data");
        CHECK(sr_link_tx_end(&tx) == SR_ELINK_STATE, "short end");
        run_stream(out, s.n, 600, res, sizeof res, NULL);
        CHECK(strcmp(res, "length") == 0 || strcmp(res, "crc") == 0,
              "a short packet must not decode: '%s'", res);
    }
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "tests/vectors/link_vectors.json";
    static char line[200000];
    FILE *f = fopen(path, "r");
    int section = 0, counts[3] = {0, 0, 0};
    if (f == NULL) {
        fprintf(stderr, "test_link: cannot open %s\n", path);
        return 2;
    }
    while (fgets(line, sizeof line, f)) {
        if (strstr(line, "\"packets\": [")) {
            section = 0;
        } else if (strstr(line, "\"bad_frames\": [")) {
            section = 1;
        } else if (strstr(line, "\"streams\": [")) {
            section = 2;
        } else if (line[0] == '{' && strstr(line, "\"name\"")) {
            if (section == 0) {
                check_packet(line);
            } else if (section == 1) {
                check_bad(line);
            } else {
                check_streamv(line);
            }
            counts[section]++;
        }
    }
    fclose(f);
    CHECK(counts[0] >= 10 && counts[1] >= 5 && counts[2] >= 3, "too few vectors read (%d %d %d)",
          counts[0], counts[1], counts[2]);
    check_canaries();
    check_streaming();
    printf("test_link: %d packet, %d bad-frame, %d stream vectors\n", counts[0], counts[1],
           counts[2]);
    printf("test_link: %d passed, %d failed\n", checks - failures, failures);
    return failures ? 1 : 0;
}
