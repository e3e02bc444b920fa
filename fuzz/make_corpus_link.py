"""Write the seed corpus fuzz/corpus_link/ for fuzz/fuzz_link.c.

Run: .venv/bin/python fuzz/make_corpus_link.py   (from the repository root)
Seeds: the wire bytes of the shared link vectors (mode 0 and raw mode 2),
and record lists (mode 1) that walk every command, including an upload of
each scene in scenes/ small enough for the fuzz build's capacity.
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "host"))
from scanray.blob import compile_scene  # noqa: E402
from scanray.scene import load_scene  # noqa: E402

OUT = ROOT / "fuzz" / "corpus_link"


def rec(t: int, p: bytes = b"") -> bytes:
    return bytes([t, len(p)]) + p


def main() -> None:
    OUT.mkdir(exist_ok=True)
    vec = json.loads((ROOT / "tests" / "vectors" / "link_vectors.json").read_text())
    n = 0
    for group in ("packets", "bad_frames", "streams"):
        for v in vec[group]:
            w = bytes.fromhex(v["wire"])
            (OUT / f"m0_{n:03d}").write_bytes(b"\x00" + w)
            (OUT / f"m2_{n:03d}").write_bytes(b"\x02" + w)
            n += 1
    cam = struct.pack("<BBBB10f", 15, 0, 0, 0, 0, 2, -6, 0, 1, 0, 0, 1, 0, 0.5)
    cmds = (rec(0x01, b"\x01\x00") + rec(0x02, b"ping") + rec(0x04) +
            rec(0x21, struct.pack("<HHHHBBH", 8, 8, 0, 0, 2, 0, 0)) + rec(0x22, cam) +
            rec(0x21, struct.pack("<HHHHBBH", 16, 4, 1, 2, 1, 1, 0)) +
            rec(0x21, struct.pack("<HHHHBBH", 20, 6, 0, 0, 1, 2, 0)) +
            rec(0x20, struct.pack("<HH", 8, 8)) + rec(0x22) + rec(0x04) +
            rec(0x10, struct.pack("<II", 100, 0)) + rec(0x11, struct.pack("<I", 0) + bytes(50)) +
            rec(0x11, struct.pack("<I", 80) + bytes(20)) + rec(0x12, struct.pack("<II", 100, 0)) +
            rec(0x13) + rec(0x7E, b"x"))
    (OUT / "m1_commands").write_bytes(b"\x01" + cmds)
    for scene in sorted((ROOT / "scenes").glob("*.toml")):
        blob = compile_scene(load_scene(scene)).blob
        if len(blob) <= 1020:
            pad = blob + bytes((-len(blob)) % 4)
            body = bytes([0xFD, len(pad) // 4]) + pad
            tail = rec(0x21, struct.pack("<HHHHBBH", 12, 9, 0, 0, 3, 0, 0)) + rec(0x04)
            (OUT / f"m1_upload_{scene.stem}").write_bytes(b"\x01" + body + tail)
    print(f"wrote {len(list(OUT.iterdir()))} seeds to {OUT}")


if __name__ == "__main__":
    main()
