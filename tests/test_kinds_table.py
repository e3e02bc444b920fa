"""The blob's section table is written once per language: SR_SECTIONS and
SR_OBJECT_KINDS in firmware/core/sr_kinds.h, SECTIONS in host/scanray/blob.py.
This test parses the C header and holds the two equal (tags, record sizes,
object kinds and their order)."""

from __future__ import annotations

import re

from helpers import ROOT
from scanray import blob

HEADER = ROOT / "firmware" / "core" / "sr_kinds.h"


def _macro_body(text: str, name: str) -> str:
    m = re.search(rf"#define {name}\(X\)((?:.*\\\n)*.*)", text)
    assert m, f"{name} not found in {HEADER}"
    return m.group(1)


def c_table() -> list[tuple[str, int, int, bool]]:
    text = HEADER.read_text()
    rows: list[tuple[str, int, int, bool]] = []
    for name, tag, size in re.findall(r"X\((\w+), (\d+), (\d+), \w+\)",
                                      _macro_body(text, "SR_SECTIONS")):
        rows.append((name.lower(), int(tag), int(size), False))
    for name, tag, size in re.findall(r"X\((\w+), \w+, \w+, (\d+), (\d+), \w+, [01], [01]\)",
                                      _macro_body(text, "SR_OBJECT_KINDS")):
        rows.append((name.lower(), int(tag), int(size), True))
    return rows


def test_c_table_parses() -> None:
    rows = c_table()
    assert len(rows) >= 8
    assert [r[1] for r in rows] == sorted(r[1] for r in rows), "tags in order"


def test_python_table_equals_c() -> None:
    py = [(s.name, s.tag, s.size, s.plural is not None) for s in blob.SECTIONS]
    assert py == c_table()


def test_object_kinds_are_scene_attributes() -> None:
    from scanray.scene import Scene
    fields = Scene.__dataclass_fields__
    for kind in blob.OBJECT_KINDS:
        assert kind.plural in fields, kind
