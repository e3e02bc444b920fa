"""The blob as a file, parsed independently (blob_parse.py, written from
firmware/core/SCENE_BLOB.md): header, CRC and section order; the parser's
table against the spec's headings and section table and against the
compiler's; the same blob from JSON and TOML, from run to run and as a C
array; the host's limits against the C configuration."""
from __future__ import annotations

import json
import re
import zlib
from pathlib import Path

from blob_parse import FULL, MAJOR, MESHDATA_TAG, MIN, MINOR, NAMES, REC, compile_text, parse
from helpers import ROOT, run_cli

SPEC = ROOT / "firmware" / "core" / "SCENE_BLOB.md"


def test_header_and_crc() -> None:
    blob = compile_text(MIN + "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n")
    b = parse(blob)
    assert (b.version, b.minor) == (MAJOR, MINOR) == (3, 0) and b.skipped == []
    assert b.crc == zlib.crc32(blob[16:])
    assert b.order == sorted(b.order), "sections in tag order"
    # any flipped body bit changes the CRC the header promises
    flipped = bytearray(blob)
    flipped[40] ^= 1
    assert zlib.crc32(bytes(flipped[16:])) != b.crc


def spec_sizes_from_headings() -> dict[str, int]:
    """{name: bytes} from the '### NAME (N bytes)' headings of SCENE_BLOB.md."""
    return {m.group(1).lower(): int(m.group(2))
            for m in re.finditer(r"^### (\w+) \((\d+) bytes\)", SPEC.read_text(), re.M)}


def spec_sizes_from_table() -> dict[int, tuple[str, int]]:
    """{tag: (name, size)} from the '| tag | name | record size |' table."""
    return {int(m.group(1)): (m.group(2).lower(), int(m.group(3)))
            for m in re.finditer(r"^\| (\d+)\s*\| (\w+)\s*\| (\d+)\s*\|$", SPEC.read_text(),
                                 re.M)}


def test_parser_table_is_the_spec_headings() -> None:
    assert spec_sizes_from_headings() == {NAMES[t]: REC[t] for t in REC}
    assert re.search(r"\| 4 +\| u16 +\| major version, = 3 ", SPEC.read_text())
    assert re.search(r"\| 6 +\| u16 +\| minor version, = 0 ", SPEC.read_text())
    assert re.search(r"^### MESHDATA \(tag 13, count 0\)", SPEC.read_text(), re.M)


def test_parser_table_is_the_spec_section_table() -> None:
    assert spec_sizes_from_table() == {t: (NAMES[t], REC[t]) for t in REC}
    # MESHDATA has no record size: its row says so instead
    assert re.search(r"^\| 13 +\| MESHDATA +\| count 0, any size that is a multiple of 4 \|$",
                     SPEC.read_text(), re.M)


def test_compiler_table_is_the_parser_table() -> None:
    from scanray.blob import MESHDATA, MINOR, SECTIONS, VERSION
    assert {s.tag: s.size for s in SECTIONS} == REC
    assert (VERSION, MINOR) == (MAJOR, 0)
    assert (MESHDATA.tag, MESHDATA.size) == (MESHDATA_TAG, 0)


def test_json_equals_toml() -> None:
    import tomllib

    data = tomllib.loads(FULL)
    assert compile_text(json.dumps(data), "json") == compile_text(FULL)


def test_deterministic_via_cli(tmp_path: Path) -> None:
    scene = tmp_path / "s.toml"
    scene.write_text(FULL)
    outs = []
    for name in ("a.srb", "b.srb"):
        out = tmp_path / name
        run_cli("compile", str(scene), "-o", str(out), check=True)
        outs.append(out.read_bytes())
    assert outs[0] == outs[1] == compile_text(FULL)


def test_c_array_matches_blob(tmp_path: Path) -> None:
    scene = tmp_path / "s.toml"
    scene.write_text(FULL)
    out = tmp_path / "s.c"
    run_cli("compile", str(scene), "--c-array", "my_blob", "-o", str(out), check=True)
    src = out.read_text()
    assert src.splitlines()[1] == "#include <stdint.h>" or "#include <stdint.h>" in src
    body = re.search(r"const uint8_t my_blob\[\] = \{(.*?)\};", src, re.S)
    assert body
    data = bytes(int(x, 16) for x in re.findall(r"0x([0-9a-f]{2})", body.group(1)))
    assert data == compile_text(FULL)
    assert f"const uint32_t my_blob_len = {len(data)}u;" in src


def test_limits_match_sr_config() -> None:
    from scanray import scene

    board = (ROOT / "firmware" / "core" / "sr_config.h").read_text()
    sim = (ROOT / "sim" / "sim_config.h").read_text()
    for key, knob in scene.KNOB.items():
        m = re.search(rf"#define {knob} (\d+)", sim)
        assert m, knob
        assert int(m.group(1)) == scene.SIM_MAX[key], knob
        m = re.search(rf"#define {knob} (\d+)", board)
        assert m, knob
        assert int(m.group(1)) == scene.BOARD_MAX[key], knob
    m = re.search(r"#define SR_MAX_SIZE (\d+)", board)
    assert m and int(m.group(1)) == scene.MAX_SIZE
