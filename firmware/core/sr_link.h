/*
 * sr_link.h - the packet codec of the scanray serial link.
 *
 * A packet is   type u8 | seq u16 | len u16 | payload[len] | crc32 u32
 * (little-endian; the CRC-32 is zlib's, over type..payload), COBS-encoded
 * and followed by one 0x00 delimiter. LINK_PROTOCOL.md beside this file is
 * the full protocol (packet types, payloads, error codes, handshake); this
 * header is only the codec: a byte-at-a-time decoder into a caller's
 * bounded buffer and a streaming encoder that hands COBS blocks to a sink,
 * so a packet longer than any RAM buffer (a run of scanlines) can be sent
 * while it is produced. Nothing is allocated; no I/O happens here.
 */
#ifndef SR_LINK_H
#define SR_LINK_H

#include <stdint.h>

#define SR_LINK_HEADER_SIZE 5u   /* type, seq, len */
#define SR_LINK_CRC_SIZE 4u
#define SR_LINK_OVERHEAD (SR_LINK_HEADER_SIZE + SR_LINK_CRC_SIZE)
#define SR_LINK_MAX_LEN 65535u   /* largest payload the header can state */

/* Bytes on the wire for a packet with a payload of n bytes, worst case
 * (COBS adds one byte per 254, plus one, plus the delimiter). */
#define SR_LINK_WIRE_MAX(n) ((uint32_t)(n) + SR_LINK_OVERHEAD + ((uint32_t)(n) + SR_LINK_OVERHEAD) / 254u + 2u)

/* Protocol version HELLO reports (LINK_PROTOCOL.md). */
#define SR_LINK_VERSION 1u

/* Packet types. A response has the request's type | 0x80 and its seq. */
enum sr_link_type {
    SR_PKT_HELLO = 0x01,        /* handshake / info */
    SR_PKT_PING = 0x02,         /* echo the payload */
    SR_PKT_STATS = 0x04,        /* figures of the last frame */
    SR_PKT_UPLOAD_BEGIN = 0x10, /* total u32, crc u32 */
    SR_PKT_UPLOAD_CHUNK = 0x11, /* offset u32, data */
    SR_PKT_UPLOAD_COMMIT = 0x12,/* total u32, crc u32 */
    SR_PKT_UPLOAD_ABORT = 0x13,
    SR_PKT_RENDER = 0x20,       /* width u16, height u16 */
    SR_PKT_CAPTURE = 0x21,      /* width, height, y0, count u16, lines/packet u8, flags u8 */
    SR_PKT_CAMERA = 0x22,       /* flags u8, 3 reserved, 10 x float32 bits */
    SR_PKT_RESPONSE = 0x80,     /* OR-ed into a request type */
    SR_PKT_LINES = 0xC0,        /* capture data: y u16, then lines of pixels */
    SR_PKT_PROGRESS = 0xC1,     /* keep-alive during a long frame: y u16 */
    SR_PKT_LINES_RLE = 0xC2,    /* capture data, run-length coded: y u16, one row */
    SR_PKT_ERROR = 0xFF         /* code u16, detail i16, text */
};

/* Sequence number a device puts on an error about a frame it could not
 * read (so it cannot know the request's seq). Hosts never use it. */
#define SR_LINK_SEQ_UNKNOWN 0xFFFFu

/* Codes carried by SR_PKT_ERROR (positive, on the wire). */
enum sr_link_code {
    SR_LINK_ERR_FRAME = 1,      /* a frame was damaged (detail: SR_ELINK_*) */
    SR_LINK_ERR_OVERSIZE = 2,   /* a frame longer than the receive buffer */
    SR_LINK_ERR_TYPE = 3,       /* unknown packet type */
    SR_LINK_ERR_PAYLOAD = 4,    /* payload size wrong for the type */
    SR_LINK_ERR_NO_UPLOAD = 5,  /* chunk or commit without a begun upload */
    SR_LINK_ERR_OFFSET = 6,     /* chunk past the bytes received so far */
    SR_LINK_ERR_TOO_BIG = 7,    /* scene larger than the capacity */
    SR_LINK_ERR_INCOMPLETE = 8, /* commit before all bytes arrived */
    SR_LINK_ERR_UPLOAD_CRC = 9, /* the staged bytes do not match the CRC */
    SR_LINK_ERR_SCENE = 10,     /* sr_scene_load refused it (detail: SR_EBLOB_*) */
    SR_LINK_ERR_RANGE = 11,     /* a camera value out of the scene's range */
    SR_LINK_ERR_CAMERA = 12,    /* a degenerate camera (detail: SR_ERENDER_*) */
    SR_LINK_ERR_SIZE = 13,      /* a frame size the device cannot render */
    SR_LINK_ERR_PANEL = 14,     /* no panel, or the panel failed */
    SR_LINK_ERR_RENDER = 15,    /* the renderer failed (detail: SR_ERENDER_*) */
    SR_LINK_ERR_ARENA = 16,     /* the scene needs more memory than the arena */
    SR_LINK_ERR_BUSY = 17,      /* another host holds the device (sent by a server, seq 0xFFFF) */
    SR_LINK_ERR_INTERRUPTED = 18 /* the frame was cut short by another request */
};

/* Feature bits of HELLO. */
#define SR_LINK_FEAT_CAPTURE 0x01u      /* CAPTURE streams lines */
#define SR_LINK_FEAT_PANEL 0x02u        /* a panel is attached (RENDER shows it) */
#define SR_LINK_FEAT_GLASS 0x04u        /* CAPTURE streams what the glass shows */
#define SR_LINK_FEAT_INSTRUCTIONS 0x08u /* STATS counts instructions, not time */
#define SR_LINK_FEAT_CAMERA 0x10u       /* CAMERA is supported */
#define SR_LINK_FEAT_RLE 0x20u          /* CAPTURE flag 0x02 sends LINES_RLE rows */
#define SR_LINK_FEAT_OPTIONS 0x40u      /* CAPTURE's last u16 holds render options */
#define SR_LINK_FEAT_ADAPTIVE 0x80u     /* adaptive sampling (scene key, CAPTURE option) */
#define SR_LINK_FEAT_PROGRESSIVE 0x100u /* interlaced progressive frames to the panel */

/* CAPTURE render options (its last u16): samples in bits 0-4 (0: the
 * scene's, else 1, 4, 9 or 16), dither in bits 5-6 (0: the scene's, 1 off,
 * 2 on); other bits 0. */
#define SR_LINK_OPT_SAMPLES_MASK 0x001Fu
#define SR_LINK_OPT_DITHER_SHIFT 5u
#define SR_LINK_OPT_DITHER_OFF 1u
#define SR_LINK_OPT_DITHER_ON 2u
/* bits 7-8 adaptive sampling, bits 9-10 progressive display: 0 the
 * scene's, 1 off, 2 on (only to a device with the feature bit) */
#define SR_LINK_OPT_ADAPTIVE_SHIFT 7u
#define SR_LINK_OPT_PROGRESSIVE_SHIFT 9u
#define SR_LINK_OPT_OFF 1u
#define SR_LINK_OPT_ON 2u

/* Payload fields (LINK_PROTOCOL.md), named once here and once in
 * host/scanray/link.py; tests/test_link_constants.py holds the two equal. */

/* CAPTURE request: u16 width, height, y0, count, u8 lines per packet,
 * u8 flags, u16 reserved. */
#define SR_LINK_CAPTURE_REQ_SIZE 12u
#define SR_LINK_CAPTURE_SHOW 0x01u     /* also draw the frame on the panel */
#define SR_LINK_CAPTURE_RLE 0x02u      /* rows as LINES_RLE (RLE feature) */
#define SR_LINK_CAPTURE_GLASS_NOW 0x04u /* GLASS devices: stream the glass as it
                                           stands, render no frame */

/* CAMERA request: u8 flags, 3 reserved, position[3], look_at[3], up[3],
 * tan(fov/2), each binary32; the response is 68 bytes. */
#define SR_LINK_CAMERA_REQ_SIZE 44u
#define SR_LINK_CAMERA_RESP_SIZE 92u
#define SR_LINK_CAMERA_POSITION 0x01u
#define SR_LINK_CAMERA_LOOK_AT 0x02u
#define SR_LINK_CAMERA_UP 0x04u
#define SR_LINK_CAMERA_FOV 0x08u

/* STATS response (48 bytes; older firmware 40 or 44); byte 1 says what
 * the last frame was. */
#define SR_LINK_STATS_SIZE 48u
#define SR_LINK_STATS_NONE 0u
#define SR_LINK_STATS_RENDER 1u
#define SR_LINK_STATS_CAPTURE 2u

/* HELLO response: a fixed part of SR_LINK_HELLO_FIXED bytes at these
 * offsets, then u8 n + n bytes of board name, u8 n + n bytes of firmware
 * version. */
enum sr_link_hello_offset {
    SR_LINK_HELLO_VERSION = 0,       /* u16 protocol version */
    SR_LINK_HELLO_MAX_PAYLOAD = 2,   /* u16 largest request payload */
    SR_LINK_HELLO_CAPACITY = 4,      /* u32 scene capacity, bytes */
    SR_LINK_HELLO_FEATURES = 8,      /* u32 SR_LINK_FEAT_* */
    SR_LINK_HELLO_PANEL_W = 12,      /* u16 */
    SR_LINK_HELLO_PANEL_H = 14,      /* u16 */
    SR_LINK_HELLO_PIXEL_FORMAT = 16, /* u8 SR_LINK_PIXEL_* */
    SR_LINK_HELLO_MAX_W = 18,        /* u16 widest frame */
    SR_LINK_HELLO_SCENE_W = 20,      /* u16 */
    SR_LINK_HELLO_SCENE_H = 22,      /* u16 */
    SR_LINK_HELLO_SCENE_CRC = 24,    /* u32 */
    SR_LINK_HELLO_MAX_H = 28,        /* u16 tallest frame */
    SR_LINK_HELLO_SCALE_LOG2 = 30,   /* i8 */
    SR_LINK_HELLO_FIXED = 32         /* then the board name */
};
#define SR_LINK_HELLO_BOARD_MAX 32u    /* longest board name */
#define SR_LINK_HELLO_FIRMWARE_MAX 16u /* longest firmware version */
#define SR_LINK_PIXEL_RGB565 1u        /* panel pixel format */

enum sr_link_error {
    SR_ELINK_NULL = -60,     /* a NULL argument */
    SR_ELINK_COBS = -61,     /* the frame is not valid COBS (a block runs past the delimiter) */
    SR_ELINK_OVERSIZE = -62, /* the frame did not fit the receive buffer; it was skipped */
    SR_ELINK_SHORT = -63,    /* fewer bytes than a header and a CRC */
    SR_ELINK_LENGTH = -64,   /* the len field disagrees with the frame's size */
    SR_ELINK_CRC = -65,      /* CRC-32 mismatch */
    SR_ELINK_STATE = -66,    /* encoder used out of order (data past len, end too early) */
    SR_ELINK_SINK = -67      /* the sink reported an error */
};

/* A decoded packet; payload points into the decoder's buffer and is valid
 * until the next byte is fed. */
typedef struct {
    uint8_t type;
    uint16_t seq;
    uint16_t len;
    const uint8_t *payload;
} sr_link_packet_t;

/* Decoder state. buf/cap are the caller's: a frame whose decoded size
 * exceeds cap is skipped up to its delimiter and reported as
 * SR_ELINK_OVERSIZE. cap >= SR_LINK_OVERHEAD + the largest payload wanted. */
typedef struct {
    uint8_t *buf;
    uint32_t cap;
    uint32_t n;        /* decoded bytes so far in this frame */
    uint8_t left;      /* bytes left in the current COBS block */
    uint8_t zero;      /* 1: a zero is owed before the next block */
    uint8_t skip;      /* 1: this frame overflowed, skip to the delimiter */
    uint8_t started;   /* 1: at least one byte of this frame seen */
} sr_link_rx_t;

/* Set up a decoder over buf[0..cap). */
void sr_link_rx_init(sr_link_rx_t *rx, uint8_t *buf, uint32_t cap);

/* Forget any partial frame (resynchronise: wait for the next delimiter's
 * successor). */
void sr_link_rx_reset(sr_link_rx_t *rx);

/* Feed one byte from the wire. Returns 0 while a frame is in progress (or
 * for an empty frame, which is ignored), 1 when a delimiter completed a
 * valid packet (then *pkt is filled), or a negative SR_ELINK_* code when a
 * delimiter ended a bad frame; in every case the decoder is ready for the
 * next frame. Never reads or writes outside rx->buf[0..cap). */
int sr_link_rx_feed(sr_link_rx_t *rx, uint8_t byte, sr_link_packet_t *pkt);

/* Where encoded bytes go: return n (or any value >= 0) on success, < 0 on
 * failure (the encoder then stops and reports SR_ELINK_SINK). */
typedef int32_t (*sr_link_sink_fn)(void *ctx, const uint8_t *buf, uint32_t n);

/* Streaming encoder. */
typedef struct {
    sr_link_sink_fn sink;
    void *ctx;
    uint8_t block[255]; /* block[0] is the COBS code, block[1..] its data */
    uint8_t n;          /* data bytes in block */
    uint8_t open;       /* 1 between begin and end */
    uint8_t after_full; /* 1: the last block sent was a full (0xFF) one */
    uint32_t crc;
    uint32_t remaining; /* payload bytes still expected */
    int err;
} sr_link_tx_t;

void sr_link_tx_init(sr_link_tx_t *tx, sr_link_sink_fn sink, void *ctx);

/* Start a packet whose payload will be exactly len bytes. Returns 0 or
 * SR_ELINK_STATE (a packet is already open) / SR_ELINK_SINK. */
int sr_link_tx_begin(sr_link_tx_t *tx, uint8_t type, uint16_t seq, uint16_t len);

/* Append n payload bytes (may be called any number of times). Returns 0 or
 * SR_ELINK_STATE (more than len in total) / SR_ELINK_SINK. */
int sr_link_tx_data(sr_link_tx_t *tx, const uint8_t *data, uint32_t n);

/* Append the CRC and the delimiter and flush. Returns 0, SR_ELINK_STATE
 * (fewer than len bytes were given; the frame is ended without a valid CRC
 * so the receiver drops it) or SR_ELINK_SINK. */
int sr_link_tx_end(sr_link_tx_t *tx);

/* One call: begin, data, end. */
int sr_link_tx_packet(sr_link_tx_t *tx, uint8_t type, uint16_t seq,
                      const uint8_t *payload, uint16_t len);

/* Encode one packet into out[0..cap), delimiter included. Returns the
 * number of bytes written, or SR_ELINK_OVERSIZE when cap is too small
 * (SR_LINK_WIRE_MAX(len) is always enough). */
int32_t sr_link_encode(uint8_t type, uint16_t seq, const uint8_t *payload, uint16_t len,
                       uint8_t *out, uint32_t cap);

/* Little-endian helpers for payload fields. */
uint16_t sr_link_get16(const uint8_t *p);
uint32_t sr_link_get32(const uint8_t *p);
void sr_link_put16(uint8_t *p, uint16_t v);
void sr_link_put32(uint8_t *p, uint32_t v);

/* Short English text for an SR_ELINK_* code. */
const char *sr_link_strerror(int err);

#endif /* SR_LINK_H */
