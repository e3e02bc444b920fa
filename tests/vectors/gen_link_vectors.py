"""Write tests/vectors/link_vectors.json, the vectors both link codecs check.

Run: .venv/bin/python tests/vectors/gen_link_vectors.py
The wire bytes come from the Python codec (cobs + zlib.crc32, themselves
independent of sr_link.c); the C test (tests/c/test_link.c) and
tests/test_link_codec.py both decode and re-encode every vector. One vector
per line, so the C test reads the file without a JSON library.
"""

from __future__ import annotations

import json
import random
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "host"))
from scanray import link

OUT = Path(__file__).with_name("link_vectors.json")


def packets() -> list[dict]:
    rng = random.Random(1234)
    cases: list[tuple[str, int, int, bytes]] = [
        ("empty ping", 0x02, 0, b""),
        ("one zero byte", 0x02, 1, b"\x00"),
        ("one byte", 0x02, 2, b"\x7f"),
        ("seq max-1", 0x02, 0xFFFE, b"ab"),
        ("all zeros", 0x11, 3, bytes(40)),
        ("no zeros 240", 0x11, 4, bytes(rng.randint(1, 255) for _ in range(240))),
        ("no zeros 249 (frame 258)", 0x11, 5, bytes(rng.randint(1, 255) for _ in range(249))),
        ("no zeros 245 (frame 254)", 0x11, 0x0101, bytes(rng.randint(1, 255) for _ in range(245))),
        ("no zeros 246 (frame 255)", 0x11, 0x0101, bytes(rng.randint(1, 255) for _ in range(246))),
        ("no zeros 500", 0x11, 0x0101, bytes(rng.randint(1, 255) for _ in range(500))),
        ("zero every 254", 0x11, 7, (bytes(range(1, 255)) + b"\x00") * 3),
        ("random 1000", 0xC0, 8, bytes(rng.randint(0, 255) for _ in range(1000))),
        ("error packet", 0xFF, 9, b"\x03\x00\x00\x00unknown packet type"),
        ("hello request", 0x01, 10, b"\x01\x00"),
        ("capture line 8 px", 0xC0, 11, b"\x05\x00" + bytes(range(16))),
    ]
    for n in (252, 253, 254, 255, 256, 508, 509):
        cases.append((f"payload {n} of 0x55", 0x11, n, b"\x55" * n))
    out = []
    for name, t, seq, p in cases:
        out.append({"name": name, "type": t, "seq": seq, "payload": p.hex(),
                    "wire": link.encode(t, seq, p).hex()})
    return out


def bad_frames() -> list[dict]:
    good = link.encode(0x02, 5, b"hello")
    raw = link.pack(0x02, 5, b"hello")
    from cobs import cobs

    def frame(raw_bytes: bytes) -> str:
        return (cobs.encode(raw_bytes) + b"\x00").hex()

    flipped = bytearray(raw)
    flipped[6] ^= 0x10
    wrong_len = bytearray(raw)
    wrong_len[3] = 6
    body = wrong_len[:-4]
    wrong_len[-4:] = link.crc32(bytes(body)).to_bytes(4, "little")
    long_raw = link.pack(0x11, 1, bytes(range(1, 200)))
    return [
        {"name": "bit flip", "wire": frame(bytes(flipped)), "cap": 600, "error": "crc"},
        {"name": "crc off by one", "wire": frame(raw[:-1] + bytes([raw[-1] ^ 1])), "cap": 600,
         "error": "crc"},
        {"name": "short", "wire": frame(b"\x02\x05\x00"), "cap": 600, "error": "short"},
        {"name": "len field wrong", "wire": frame(bytes(wrong_len)), "cap": 600,
         "error": "length"},
        {"name": "truncated block", "wire": "0a01020300", "cap": 600, "error": "cobs"},
        {"name": "cut mid-packet", "wire": good[: len(good) // 2].hex() + "00", "cap": 600,
         "error": "cobs"},
        {"name": "oversize for cap 64", "wire": frame(long_raw), "cap": 64, "error": "oversize"},
        {"name": "oversize exactly cap+1", "wire": frame(link.pack(2, 1, bytes(56))), "cap": 64,
         "error": "oversize"},
        {"name": "fits exactly cap", "wire": frame(link.pack(2, 1, bytes(55))), "cap": 64,
         "error": "ok"},
    ]


def streams() -> list[dict]:
    a = link.encode(0x01, 1, b"\x01\x00")
    b = link.encode(0x02, 2, b"ping")
    garbage = bytes([0x41, 0x42, 0xFF, 0x13])
    dup = bytearray(link.pack(0x02, 2, b"ping"))
    dup.insert(6, dup[6])
    from cobs import cobs
    return [
        {"name": "garbage then packet", "wire": (garbage + b"\x00" + a).hex(),
         "results": ["cobs", "ok:1:1"]},
        {"name": "delimiters only", "wire": "000000", "results": []},
        {"name": "two packets back to back", "wire": (a + b).hex(),
         "results": ["ok:1:1", "ok:2:2"]},
        {"name": "duplicated byte then packet",
         "wire": (cobs.encode(bytes(dup)) + b"\x00" + a).hex(),
         "results": ["length", "ok:1:1"]},
        {"name": "packet without its delimiter joins the next", "wire": (a[:-1] + b).hex(),
         "results": ["length"]},
        {"name": "noise before a packet, no delimiter", "wire": (b"\x03\x41" + a).hex(),
         "results": ["length"]},
        {"name": "code byte past the end", "wire": (b"\x05\x41\x42" + b"\x00" + b).hex(),
         "results": ["cobs", "ok:2:2"]},
        {"name": "bytes after a full block",
         "wire": (b"\xff" + bytes(range(1, 255)) + b"\x00").hex(),
         "results": ["length"]},
    ]


def main() -> None:
    lines = ["{", '"version": 1,', '"packets": [']
    items = packets()
    lines += [json.dumps(v) + ("," if i + 1 < len(items) else "") for i, v in enumerate(items)]
    lines += ["],", '"bad_frames": [']
    items = bad_frames()
    lines += [json.dumps(v) + ("," if i + 1 < len(items) else "") for i, v in enumerate(items)]
    lines += ["],", '"streams": [']
    items = streams()
    lines += [json.dumps(v) + ("," if i + 1 < len(items) else "") for i, v in enumerate(items)]
    lines += ["]", "}"]
    OUT.write_text("\n".join(lines) + "\n")
    json.loads(OUT.read_text())
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
