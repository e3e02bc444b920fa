/*
 * sr_link.c - COBS framing, packet header and CRC-32 for the serial link.
 *
 * Decoder: a byte-at-a-time COBS state machine. A non-zero byte at a block
 * boundary is a code c (c - 1 data bytes follow; a zero is owed after the
 * block unless c = 0xFF); a 0x00 byte is the delimiter and ends the frame,
 * the owed zero of the last block being dropped. Decoded bytes go straight
 * into the caller's buffer; when it is full the rest of the frame is
 * skipped, so no input can write past buf[cap) and a frame of any length
 * costs O(1) state. At the delimiter the frame is checked in this order:
 * COBS (a block cut short), overflow, size, len field, CRC; whatever the
 * outcome the next byte starts a fresh frame, which is what makes garbage
 * between packets harmless (it becomes one bad frame at most).
 *
 * Encoder: streaming COBS. Data bytes collect in block[1..254]; a zero in
 * the input, a full block (254 bytes, code 0xFF) or the end of the packet
 * emits block[0..n] with its code in block[0]. The standard rule that a
 * packet ending right after a full block gets no extra code byte is kept
 * (tracked by after_full), so the output matches other COBS codecs byte
 * for byte. The CRC runs over header and payload as they pass.
 */
#include "sr_link.h"

#include <stddef.h>
#include "sr_crc.h"

uint16_t sr_link_get16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

uint32_t sr_link_get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

void sr_link_put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
}

void sr_link_put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
}

/* ---- decoder ---- */

void sr_link_rx_reset(sr_link_rx_t *rx)
{
    rx->n = 0;
    rx->left = 0;
    rx->zero = 0;
    rx->skip = 0;
    rx->started = 0;
}

void sr_link_rx_init(sr_link_rx_t *rx, uint8_t *buf, uint32_t cap)
{
    rx->buf = buf;
    rx->cap = (buf != NULL) ? cap : 0u;
    sr_link_rx_reset(rx);
}

static void rx_put(sr_link_rx_t *rx, uint8_t b)
{
    if (rx->skip) {
        return;
    }
    if (rx->n >= rx->cap) {
        rx->skip = 1;
        return;
    }
    rx->buf[rx->n++] = b;
}

static int rx_finish(sr_link_rx_t *rx, sr_link_packet_t *pkt)
{
    uint32_t n, len, crc;

    if (rx->left != 0u) {
        return SR_ELINK_COBS;
    }
    if (rx->skip) {
        return SR_ELINK_OVERSIZE;
    }
    n = rx->n;
    if (n < SR_LINK_OVERHEAD) {
        return SR_ELINK_SHORT;
    }
    len = sr_link_get16(rx->buf + 3);
    if (len + SR_LINK_OVERHEAD != n) {
        return SR_ELINK_LENGTH;
    }
    crc = sr_crc32(0u, rx->buf, n - SR_LINK_CRC_SIZE);
    if (crc != sr_link_get32(rx->buf + n - SR_LINK_CRC_SIZE)) {
        return SR_ELINK_CRC;
    }
    if (pkt != NULL) {
        pkt->type = rx->buf[0];
        pkt->seq = sr_link_get16(rx->buf + 1);
        pkt->len = (uint16_t)len;
        pkt->payload = rx->buf + SR_LINK_HEADER_SIZE;
    }
    return 1;
}

int sr_link_rx_feed(sr_link_rx_t *rx, uint8_t byte, sr_link_packet_t *pkt)
{
    int r;

    if (rx == NULL) {
        return SR_ELINK_NULL;
    }
    if (byte == 0u) {
        if (!rx->started) {
            return 0; /* empty frame: a keep-alive or a second delimiter */
        }
        r = rx_finish(rx, pkt);
        sr_link_rx_reset(rx);
        return r;
    }
    rx->started = 1;
    if (rx->left == 0u) {
        /* A code byte: the zero owed by the previous block comes first. */
        if (rx->zero) {
            rx_put(rx, 0u);
        }
        rx->left = (uint8_t)(byte - 1u);
        rx->zero = (byte != 0xFFu) ? 1u : 0u;
    } else {
        rx_put(rx, byte);
        rx->left--;
    }
    return 0;
}

/* ---- encoder ---- */

void sr_link_tx_init(sr_link_tx_t *tx, sr_link_sink_fn sink, void *ctx)
{
    tx->sink = sink;
    tx->ctx = ctx;
    tx->n = 0;
    tx->open = 0;
    tx->after_full = 0;
    tx->crc = 0;
    tx->remaining = 0;
    tx->err = 0;
}

static void tx_flush_block(sr_link_tx_t *tx)
{
    tx->block[0] = (uint8_t)(tx->n + 1u);
    if (tx->err == 0 && tx->sink(tx->ctx, tx->block, (uint32_t)tx->n + 1u) < 0) {
        tx->err = SR_ELINK_SINK;
    }
    tx->after_full = (tx->n == 254u) ? 1u : 0u;
    tx->n = 0;
}

static void tx_byte(sr_link_tx_t *tx, uint8_t b)
{
    if (b == 0u) {
        tx_flush_block(tx);
        tx->after_full = 0;
        return;
    }
    tx->after_full = 0;
    tx->block[++tx->n] = b;
    if (tx->n == 254u) {
        tx_flush_block(tx);
    }
}

static void tx_bytes(sr_link_tx_t *tx, const uint8_t *p, uint32_t n)
{
    uint32_t i;
    tx->crc = sr_crc32(tx->crc, p, n);
    for (i = 0; i < n; i++) {
        tx_byte(tx, p[i]);
    }
}

int sr_link_tx_begin(sr_link_tx_t *tx, uint8_t type, uint16_t seq, uint16_t len)
{
    uint8_t h[SR_LINK_HEADER_SIZE];

    if (tx == NULL || tx->sink == NULL) {
        return SR_ELINK_NULL;
    }
    if (tx->open) {
        return SR_ELINK_STATE;
    }
    tx->open = 1;
    tx->n = 0;
    tx->after_full = 0;
    tx->crc = 0;
    tx->err = 0;
    tx->remaining = len;
    h[0] = type;
    sr_link_put16(h + 1, seq);
    sr_link_put16(h + 3, len);
    tx_bytes(tx, h, SR_LINK_HEADER_SIZE);
    if (tx->err) {
        tx->open = 0; /* the sink failed: this packet is lost, the next may begin */
    }
    return tx->err;
}

int sr_link_tx_data(sr_link_tx_t *tx, const uint8_t *data, uint32_t n)
{
    if (tx == NULL || (data == NULL && n != 0u)) {
        return SR_ELINK_NULL;
    }
    if (!tx->open || n > tx->remaining) {
        return SR_ELINK_STATE;
    }
    tx->remaining -= n;
    tx_bytes(tx, data, n);
    return tx->err;
}

int sr_link_tx_end(sr_link_tx_t *tx)
{
    static const uint8_t delim = 0u;
    uint8_t c[SR_LINK_CRC_SIZE];
    int bad;

    if (tx == NULL) {
        return SR_ELINK_NULL;
    }
    if (!tx->open) {
        return SR_ELINK_STATE;
    }
    bad = (tx->remaining != 0u);
    /* A short packet gets a CRC that cannot match, so it is dropped. */
    sr_link_put32(c, bad ? ~tx->crc : tx->crc);
    tx_bytes(tx, c, SR_LINK_CRC_SIZE);
    if (tx->n != 0u || !tx->after_full) {
        tx_flush_block(tx);
    }
    if (tx->err == 0 && tx->sink(tx->ctx, &delim, 1u) < 0) {
        tx->err = SR_ELINK_SINK;
    }
    tx->open = 0;
    if (tx->err) {
        return tx->err;
    }
    return bad ? SR_ELINK_STATE : 0;
}

int sr_link_tx_packet(sr_link_tx_t *tx, uint8_t type, uint16_t seq,
                      const uint8_t *payload, uint16_t len)
{
    int err = sr_link_tx_begin(tx, type, seq, len);
    if (err) {
        return err;
    }
    err = sr_link_tx_data(tx, payload, len);
    if (err) {
        (void)sr_link_tx_end(tx);
        return err;
    }
    return sr_link_tx_end(tx);
}

typedef struct {
    uint8_t *out;
    uint32_t cap, n;
} mem_sink_t;

static int32_t mem_sink(void *ctx, const uint8_t *buf, uint32_t n)
{
    mem_sink_t *m = (mem_sink_t *)ctx;
    uint32_t i;
    if (n > m->cap - m->n) {
        return -1;
    }
    for (i = 0; i < n; i++) {
        m->out[m->n + i] = buf[i];
    }
    m->n += n;
    return (int32_t)n;
}

int32_t sr_link_encode(uint8_t type, uint16_t seq, const uint8_t *payload, uint16_t len,
                       uint8_t *out, uint32_t cap)
{
    sr_link_tx_t tx;
    mem_sink_t m;
    int err;

    if (out == NULL || (payload == NULL && len != 0u)) {
        return SR_ELINK_NULL;
    }
    m.out = out;
    m.cap = cap;
    m.n = 0;
    sr_link_tx_init(&tx, mem_sink, &m);
    err = sr_link_tx_packet(&tx, type, seq, payload, len);
    if (err == SR_ELINK_SINK) {
        return SR_ELINK_OVERSIZE;
    }
    if (err) {
        return err;
    }
    return (int32_t)m.n;
}

const char *sr_link_strerror(int err)
{
    switch (err) {
    case 0: return "ok";
    case SR_ELINK_NULL: return "NULL argument";
    case SR_ELINK_COBS: return "bad COBS framing";
    case SR_ELINK_OVERSIZE: return "frame too long";
    case SR_ELINK_SHORT: return "frame too short";
    case SR_ELINK_LENGTH: return "length field does not match the frame";
    case SR_ELINK_CRC: return "bad CRC";
    case SR_ELINK_STATE: return "encoder misuse";
    case SR_ELINK_SINK: return "write failed";
    default: return "unknown link error";
    }
}
