"""The scanray serial-link packet codec: the Python twin of firmware/core/sr_link.c.

A packet is ``type u8 | seq u16 | len u16 | payload | crc32 u32`` (little-endian,
CRC-32 as zlib's over type..payload), COBS-encoded and followed by one 0x00
delimiter. firmware/core/LINK_PROTOCOL.md is the full protocol; both codecs
check tests/vectors/link_vectors.json.

This module knows bytes and packets only: no ports, no timing (client.py).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from enum import IntEnum

from cobs import cobs

#: Protocol version this host speaks (HELLO reports the device's).
VERSION = 1

HEADER = struct.Struct("<BHH")
HEADER_SIZE = HEADER.size  # 5
CRC_SIZE = 4
OVERHEAD = HEADER_SIZE + CRC_SIZE
MAX_LEN = 0xFFFF
#: seq a device uses for an error about a frame it could not read.
SEQ_UNKNOWN = 0xFFFF


class T(IntEnum):
    """Packet types. A response is the request type | RESPONSE."""

    HELLO = 0x01
    PING = 0x02
    STATS = 0x04
    UPLOAD_BEGIN = 0x10
    UPLOAD_CHUNK = 0x11
    UPLOAD_COMMIT = 0x12
    UPLOAD_ABORT = 0x13
    RENDER = 0x20
    CAPTURE = 0x21
    CAMERA = 0x22
    RESPONSE = 0x80
    LINES = 0xC0
    PROGRESS = 0xC1
    LINES_RLE = 0xC2
    ERROR = 0xFF


class Code(IntEnum):
    """Codes an ERROR packet carries."""

    FRAME = 1
    OVERSIZE = 2
    TYPE = 3
    PAYLOAD = 4
    NO_UPLOAD = 5
    OFFSET = 6
    TOO_BIG = 7
    INCOMPLETE = 8
    UPLOAD_CRC = 9
    SCENE = 10
    RANGE = 11
    CAMERA = 12
    SIZE = 13
    PANEL = 14
    RENDER = 15
    ARENA = 16
    BUSY = 17
    INTERRUPTED = 18


#: What each code means, for messages to the user.
CODE_TEXT = {
    Code.FRAME: "a packet arrived damaged",
    Code.OVERSIZE: "a packet was longer than the device's receive buffer",
    Code.TYPE: "the device does not know this request",
    Code.PAYLOAD: "the request had the wrong size",
    Code.NO_UPLOAD: "no upload is in progress",
    Code.OFFSET: "an upload chunk arrived out of order",
    Code.TOO_BIG: "the scene is larger than the device's capacity",
    Code.INCOMPLETE: "the upload was committed before all bytes arrived",
    Code.UPLOAD_CRC: "the uploaded bytes do not match their CRC",
    Code.SCENE: "the device refused the scene",
    Code.RANGE: "a camera value is outside the scene's range",
    Code.CAMERA: "the camera is degenerate",
    Code.SIZE: "the device cannot render a frame of that size",
    Code.PANEL: "the panel is missing or failed",
    Code.RENDER: "the renderer failed",
    Code.ARENA: "the scene needs more memory than the device has",
    Code.BUSY: "the device is busy: another host is connected to it",
    Code.INTERRUPTED: "the frame was cut short by another request",
}

# Feature bits of HELLO.
FEAT_CAPTURE = 0x01
FEAT_PANEL = 0x02
FEAT_GLASS = 0x04
FEAT_INSTRUCTIONS = 0x08
FEAT_CAMERA = 0x10
FEAT_RLE = 0x20
FEAT_OPTIONS = 0x40  # CAPTURE's last u16 holds render options
FEAT_ADAPTIVE = 0x80  # adaptive sampling (scene key, CAPTURE option)
FEAT_PROGRESSIVE = 0x100  # interlaced progressive frames to the panel
#: CAPTURE render options: samples in bits 0-4 (0: the scene's), dither in
#: bits 5-6 (0: the scene's, 1 off, 2 on).
OPT_SAMPLES_MASK = 0x1F
OPT_DITHER_SHIFT = 5
OPT_DITHER_OFF = 1
OPT_DITHER_ON = 2
#: bits 7-8 adaptive sampling, bits 9-10 progressive display: 0 the scene's,
#: 1 off, 2 on (only to a device with the feature bit).
OPT_ADAPTIVE_SHIFT = 7
OPT_PROGRESSIVE_SHIFT = 9
OPT_OFF = 1
OPT_ON = 2

# Payload fields (LINK_PROTOCOL.md), named once here and once in
# firmware/core/sr_link.h; tests/test_link_constants.py holds the two equal.

#: CAPTURE request: width, height, y0, count, lines per packet, flags, reserved.
CAPTURE_REQ = struct.Struct("<HHHHBBH")
CAPTURE_SHOW = 0x01
CAPTURE_RLE = 0x02
CAPTURE_GLASS_NOW = 0x04  # GLASS devices: stream the glass as it stands, no new frame

#: CAMERA request: flags, 3 reserved, then 10 binary32; the response is 68 bytes.
CAMERA_REQ_SIZE = 44
CAMERA_RESP_SIZE = 92
#: firmware before scanray 0.3 answers without the scene's origin (the last 24 bytes)
CAMERA_RESP_SIZE_V1 = 68
CAMERA_POSITION = 0x01
CAMERA_LOOK_AT = 0x02
CAMERA_UP = 0x04
CAMERA_FOV = 0x08


class StatsKind(IntEnum):
    """What the last frame was (STATS byte 1)."""

    NONE = 0
    RENDER = 1
    CAPTURE = 2


#: STATS response: valid, kind, counts instructions, has counter, width,
#: height, lines, the counter's clock in MHz (0: not given; reserved before),
#: ticks, scale, rays, tests, bad frames, packets, frame ticks.
STATS = struct.Struct("<BBBBHHHHIIIIIII")
#: Then (44-byte answers; firmware before it answers 40): frames cut short by
#: a request since boot.
STATS_CUT = struct.Struct("<I")
#: Then (48-byte answers; older firmware 40 or 44): frame ticks to the end of
#: the first pass of a progressive frame, else 0.
STATS_PASS1 = struct.Struct("<I")
STATS_SIZE = STATS.size + STATS_CUT.size + STATS_PASS1.size

#: HELLO response, fixed part (then u8 n + board name, u8 n + firmware version).
HELLO = struct.Struct("<HHIIHHBBHHHIHbB")
HELLO_FIELDS = ("version", "max_payload", "capacity", "features", "panel_w", "panel_h",
                "pixel_format", None, "max_w", "scene_w", "scene_h", "scene_crc", "max_h",
                "scale_log2", None)
HELLO_BOARD_MAX = 32
HELLO_FIRMWARE_MAX = 16
PIXEL_RGB565 = 1


def hello_offsets() -> dict[str, int]:
    """Byte offset of each named HELLO field (from HELLO's format: one
    character a field, no padding with '<')."""
    codes = HELLO.format[1:]
    return {name: struct.calcsize("<" + codes[:i])
            for i, name in enumerate(HELLO_FIELDS) if name is not None}


def rle_decode(data: bytes, width: int) -> bytes | None:
    """One LINES_RLE row (PackBits on 16-bit pixels: c < 0x80 then c + 1 literal
    pixels, c >= 0x80 then one pixel repeated c - 0x80 + 2 times) back to
    width little-endian RGB565 pixels; None if it is not exactly that."""
    out = bytearray()
    want = 2 * width
    i = 0
    while i < len(data):
        c = data[i]
        i += 1
        if c < 0x80:
            n = 2 * (c + 1)
            if i + n > len(data):
                return None
            out += data[i:i + n]
            i += n
        else:
            if i + 2 > len(data):
                return None
            out += data[i:i + 2] * (c - 0x80 + 2)
            i += 2
        if len(out) > want:
            return None
    return bytes(out) if len(out) == want else None


def rle_encode(row: bytes) -> bytes:
    """The device's encoder, for tests: row is little-endian RGB565."""
    px = [row[i:i + 2] for i in range(0, len(row), 2)]
    out = bytearray()
    i = 0
    while i < len(px):
        run = 1
        while i + run < len(px) and px[i + run] == px[i] and run < 129:
            run += 1
        if run >= 2:
            out += bytes([0x80 + run - 2]) + px[i]
            i += run
        else:
            start = i
            while i < len(px) and i - start < 128 and not (i + 1 < len(px) and px[i + 1] == px[i]):
                i += 1
            out += bytes([i - start - 1]) + b"".join(px[start:i])
    return bytes(out)


class FrameError(Exception):
    """A frame that is not a valid packet; `kind` names the check that failed
    (cobs, short, length, crc, oversize) exactly as the C decoder's codes."""

    def __init__(self, kind: str, detail: str = "") -> None:
        super().__init__(f"{kind}: {detail}" if detail else kind)
        self.kind = kind


@dataclass(frozen=True)
class Packet:
    type: int
    seq: int
    payload: bytes = b""


def crc32(data: bytes) -> int:
    return zlib.crc32(data) & 0xFFFFFFFF


def pack(type_: int, seq: int, payload: bytes = b"") -> bytes:
    """The raw (un-stuffed) packet: header, payload, CRC."""
    if not 0 <= type_ <= 0xFF or not 0 <= seq <= 0xFFFF:
        raise ValueError("type must be 0..255 and seq 0..65535")
    if len(payload) > MAX_LEN:
        raise ValueError(f"payload of {len(payload)} bytes is over {MAX_LEN}")
    body = HEADER.pack(type_, seq, len(payload)) + bytes(payload)
    return body + struct.pack("<I", crc32(body))


def encode(type_: int, seq: int, payload: bytes = b"") -> bytes:
    """The packet as it goes on the wire: COBS and the 0x00 delimiter."""
    return cobs.encode(pack(type_, seq, payload)) + b"\x00"


def unpack(raw: bytes) -> Packet:
    """Check and split a raw (un-stuffed) packet; raises FrameError."""
    if len(raw) < OVERHEAD:
        raise FrameError("short", f"{len(raw)} bytes")
    type_, seq, length = HEADER.unpack_from(raw)
    if length + OVERHEAD != len(raw):
        raise FrameError("length", f"len field {length}, frame {len(raw)} bytes")
    (crc,) = struct.unpack_from("<I", raw, len(raw) - CRC_SIZE)
    if crc != crc32(raw[:-CRC_SIZE]):
        raise FrameError("crc")
    return Packet(type_, seq, bytes(raw[HEADER_SIZE:-CRC_SIZE]))


def decode(frame: bytes, cap: int | None = None) -> Packet:
    """Decode one frame (the bytes between delimiters, without them).

    `cap` mimics a receiver whose buffer holds `cap` decoded bytes.
    """
    try:
        raw = cobs.decode(frame)
    except cobs.DecodeError as e:
        raise FrameError("cobs", str(e)) from None
    if cap is not None and len(raw) > cap:
        raise FrameError("oversize", f"{len(raw)} bytes for a buffer of {cap}")
    return unpack(raw)


class Decoder:
    """Splits a byte stream on delimiters and decodes each frame.

    `feed()` yields a Packet or a FrameError per completed frame; empty
    frames are skipped; a frame longer than `max_frame` bytes on the wire is
    dropped as oversize without being kept in memory.
    """

    def __init__(self, max_frame: int = MAX_LEN + OVERHEAD + MAX_LEN // 254 + 4) -> None:
        self.max_frame = max_frame
        self._buf = bytearray()
        self._over = False

    def reset(self) -> None:
        self._buf.clear()
        self._over = False

    def feed(self, data: bytes) -> Iterator[Packet | FrameError]:
        start = 0
        while start < len(data):
            end = data.find(b"\x00", start)
            if end < 0:
                self._append(data[start:])
                return
            self._append(data[start:end])
            start = end + 1
            frame, over = bytes(self._buf), self._over
            self.reset()
            if over:
                yield FrameError("oversize")
            elif frame:
                try:
                    yield decode(frame)
                except FrameError as e:
                    yield e

    def _append(self, chunk: bytes) -> None:
        if self._over:
            return
        if len(self._buf) + len(chunk) > self.max_frame:
            self._over = True
            self._buf.clear()
        else:
            self._buf += chunk
