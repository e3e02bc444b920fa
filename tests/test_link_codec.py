"""The Python link codec (host/scanray/link.py) against the shared vectors
tests/vectors/link_vectors.json, which the C codec checks too
(tests/c/test_link.c, run by `make test-c`), plus round trips the vectors
cannot list: random payloads in random chunkings, oversize frames.
"""

from __future__ import annotations

import json
import random
import subprocess

import pytest

from helpers import BUILD, ROOT, require_file
from scanray import link

VECTORS = json.loads((ROOT / "tests" / "vectors" / "link_vectors.json").read_text())


def results(wire: bytes, cap: int | None = None) -> list[str]:
    out = []
    dec = link.Decoder()
    for item in dec.feed(wire):
        if isinstance(item, link.FrameError):
            out.append(item.kind)
        else:
            if cap is not None and len(item.payload) + link.OVERHEAD > cap:
                out.append("oversize")
            else:
                out.append(f"ok:{item.type}:{item.seq}")
    return out


@pytest.mark.parametrize("v", VECTORS["packets"], ids=[v["name"] for v in VECTORS["packets"]])
def test_packet_vectors(v: dict) -> None:
    payload = bytes.fromhex(v["payload"])
    wire = bytes.fromhex(v["wire"])
    assert link.encode(v["type"], v["seq"], payload) == wire
    assert wire.count(0) == 1 and wire[-1] == 0
    p = link.decode(wire[:-1])
    assert (p.type, p.seq, p.payload) == (v["type"], v["seq"], payload)


@pytest.mark.parametrize("v", VECTORS["bad_frames"], ids=[v["name"] for v in VECTORS["bad_frames"]])
def test_bad_frame_vectors(v: dict) -> None:
    wire = bytes.fromhex(v["wire"])
    try:
        link.decode(wire[:-1], cap=v["cap"])
        kind = "ok"
    except link.FrameError as e:
        kind = e.kind
    assert kind == v["error"]


@pytest.mark.parametrize("v", VECTORS["streams"], ids=[v["name"] for v in VECTORS["streams"]])
def test_stream_vectors(v: dict) -> None:
    assert results(bytes.fromhex(v["wire"])) == v["results"]


def test_random_round_trips_any_chunking() -> None:
    rng = random.Random(7)
    packets = []
    wire = b""
    for _ in range(300):
        n = rng.choice([0, 1, 2, 253, 254, 255, rng.randrange(2000)])
        payload = bytes(rng.choice([0, rng.randrange(256)]) for _ in range(n))
        t, s = rng.randrange(256), rng.randrange(0x8000)
        packets.append((t, s, payload))
        wire += link.encode(t, s, payload)
    dec = link.Decoder()
    got = []
    i = 0
    while i < len(wire):
        k = rng.randrange(1, 700)
        got += [(p.type, p.seq, p.payload) for p in dec.feed(wire[i:i + k])]
        i += k
    assert got == packets


def test_oversize_is_dropped_and_decoder_recovers() -> None:
    dec = link.Decoder(max_frame=100)
    big = link.encode(1, 1, bytes(500))
    small = link.encode(2, 2, b"ok")
    out = list(dec.feed(big + small))
    assert isinstance(out[0], link.FrameError) and out[0].kind == "oversize"
    assert isinstance(out[1], link.Packet) and out[1].payload == b"ok"


def test_wire_overhead_bound() -> None:
    """SR_LINK_WIRE_MAX(n) = n + 9 + (n + 9) // 254 + 2 bounds every encoding."""
    rng = random.Random(3)
    for n in list(range(600)) + [65535]:
        payload = bytes(rng.randrange(1, 256) for _ in range(n))
        assert len(link.encode(1, 1, payload)) <= n + 9 + (n + 9) // 254 + 2


def test_c_codec_agrees() -> None:
    """The C test reads the same file; run it here too when it is built."""
    exe = require_file(BUILD / "tests" / "test_link", "run `make test-c` first")
    p = subprocess.run([str(exe), str(ROOT / "tests" / "vectors" / "link_vectors.json")],
                       capture_output=True, text=True, timeout=60, check=False)
    assert p.returncode == 0, p.stdout + p.stderr
    assert ", 0 failed" in p.stdout


def test_rle_round_trip_and_malformed() -> None:
    rng = random.Random(11)
    for _ in range(300):
        w = rng.randrange(1, 330)
        px = []
        while len(px) < w:
            v = rng.randrange(1 << 16)
            px += [v] * rng.choice([1, 1, 2, 3, 50, 200])
        row = b"".join(v.to_bytes(2, "little") for v in px[:w])
        coded = link.rle_encode(row)
        assert link.rle_decode(coded, w) == row
        assert link.rle_decode(coded, w + 1) is None
        if len(coded) > 1:
            assert link.rle_decode(coded[:-1], w) is None
    assert link.rle_decode(b"\x85\x01\x02", 7) == b"\x01\x02" * 7
    assert link.rle_decode(b"\x01\x01\x02\x03\x04", 2) == b"\x01\x02\x03\x04"
    assert link.rle_decode(b"\x01\x01\x02", 2) is None  # literal cut short
