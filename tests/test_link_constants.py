"""The protocol's constants are named once per language - C in
firmware/core/sr_link.h, Python in host/scanray/link.py - and this test
holds the two equal: packet types, error codes, feature bits, CAPTURE and
CAMERA flags, STATS kinds, payload sizes and the HELLO layout. The C values
come from a program compiled against the header (so they are what the
compiler sees, enums and expressions included), not from reading its text.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from helpers import ROOT
from scanray import link


def _python_values() -> dict[str, int]:
    v: dict[str, int] = {}
    for t in link.T:
        v[f"SR_PKT_{t.name}"] = t.value
    for c in link.Code:
        v[f"SR_LINK_ERR_{c.name}"] = c.value
    for name in ("CAPTURE", "PANEL", "GLASS", "INSTRUCTIONS", "CAMERA", "RLE", "OPTIONS",
                 "ADAPTIVE", "PROGRESSIVE"):
        v[f"SR_LINK_FEAT_{name}"] = getattr(link, f"FEAT_{name}")
    for k in link.StatsKind:
        v[f"SR_LINK_STATS_{k.name}"] = k.value
    v.update({
        "SR_LINK_VERSION": link.VERSION,
        "SR_LINK_HEADER_SIZE": link.HEADER_SIZE,
        "SR_LINK_CRC_SIZE": link.CRC_SIZE,
        "SR_LINK_MAX_LEN": link.MAX_LEN,
        "SR_LINK_SEQ_UNKNOWN": link.SEQ_UNKNOWN,
        "SR_LINK_CAPTURE_REQ_SIZE": link.CAPTURE_REQ.size,
        "SR_LINK_CAPTURE_SHOW": link.CAPTURE_SHOW,
        "SR_LINK_CAPTURE_RLE": link.CAPTURE_RLE,
        "SR_LINK_CAPTURE_GLASS_NOW": link.CAPTURE_GLASS_NOW,
        "SR_LINK_OPT_SAMPLES_MASK": link.OPT_SAMPLES_MASK,
        "SR_LINK_OPT_DITHER_SHIFT": link.OPT_DITHER_SHIFT,
        "SR_LINK_OPT_DITHER_OFF": link.OPT_DITHER_OFF,
        "SR_LINK_OPT_DITHER_ON": link.OPT_DITHER_ON,
        "SR_LINK_OPT_ADAPTIVE_SHIFT": link.OPT_ADAPTIVE_SHIFT,
        "SR_LINK_OPT_PROGRESSIVE_SHIFT": link.OPT_PROGRESSIVE_SHIFT,
        "SR_LINK_OPT_OFF": link.OPT_OFF,
        "SR_LINK_OPT_ON": link.OPT_ON,
        "SR_LINK_CAMERA_REQ_SIZE": link.CAMERA_REQ_SIZE,
        "SR_LINK_CAMERA_RESP_SIZE": link.CAMERA_RESP_SIZE,
        "SR_LINK_CAMERA_POSITION": link.CAMERA_POSITION,
        "SR_LINK_CAMERA_LOOK_AT": link.CAMERA_LOOK_AT,
        "SR_LINK_CAMERA_UP": link.CAMERA_UP,
        "SR_LINK_CAMERA_FOV": link.CAMERA_FOV,
        "SR_LINK_STATS_SIZE": link.STATS_SIZE,
        "SR_LINK_HELLO_FIXED": link.HELLO.size,
        "SR_LINK_HELLO_BOARD_MAX": link.HELLO_BOARD_MAX,
        "SR_LINK_HELLO_FIRMWARE_MAX": link.HELLO_FIRMWARE_MAX,
        "SR_LINK_PIXEL_RGB565": link.PIXEL_RGB565,
    })
    for field, off in link.hello_offsets().items():
        v[f"SR_LINK_HELLO_{field.upper()}"] = off
    return v


@pytest.fixture(scope="module")
def c_values(tmp_path_factory: pytest.TempPathFactory) -> dict[str, int]:
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    assert cc, "no C compiler"
    names = sorted(_python_values())
    tmp = tmp_path_factory.mktemp("linkconst")
    src = tmp / "dump.c"
    src.write_text("#include <stdio.h>\n#include \"sr_link.h\"\nint main(void)\n{\n"
                   + "".join(f'    printf("%s %lu\\n", "{n}", (unsigned long)({n}));\n'
                             for n in names)
                   + "    return 0;\n}\n")
    exe = tmp / "dump"
    r = subprocess.run([cc, "-std=c99", "-Wall", "-Werror", "-I", str(ROOT / "firmware/core"),
                        str(src), "-o", str(exe)], capture_output=True, text=True, check=False)
    # a name Python has and C lacks fails to compile: say which
    assert r.returncode == 0, "a constant is missing on the C side:\n" + r.stderr[-3000:]
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return {k: int(v) for k, v in (line.split() for line in out.splitlines())}


def test_c_and_python_agree(c_values: dict[str, int]) -> None:
    py = _python_values()
    diff = {k: (c_values[k], py[k]) for k in py if c_values[k] != py[k]}
    assert not diff, f"C vs Python: {diff}"


def test_every_c_constant_has_a_python_twin() -> None:
    """Each packet type, error code, feature bit and named field of
    sr_link.h is known to Python (a C name Python lacks fails here)."""
    import re

    header = (ROOT / "firmware/core/sr_link.h").read_text()
    c_names = set(re.findall(
        r"\b(SR_PKT_\w+|SR_LINK_(?:ERR|FEAT|CAPTURE|CAMERA|STATS|HELLO|PIXEL)_\w+)\s*(?:=|0x|\d)",
        header))
    missing = sorted(c_names - set(_python_values()))
    assert not missing, f"in sr_link.h but not in host/scanray/link.py: {missing}"


def test_host_parses_what_the_device_sends() -> None:
    """The Python layouts are the ones the client reads (no second copy)."""
    src = Path(ROOT / "host/scanray/client.py").read_text()
    for literal in ('"<HHIIHHBBHHHIHbB"', '"<BBBBHHHHIIIIIII"', '"<HHHHBBH"'):
        assert literal not in src, f"client.py repeats the layout {literal}"
