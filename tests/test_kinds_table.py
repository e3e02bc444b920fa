"""The blob's section table is written once per language: SR_SECTIONS and
SR_OBJECT_KINDS in firmware/core/sr_kinds.h; SECTIONS in host/scanray/blob.py
and the object kinds' rows, KINDS, in host/scanray/kinds.py. This test parses
the C header and holds the two equal (tags, record sizes, object kinds and
their order, names, plurals, limit knobs, the solid and leaf columns), and
checks that every host list of kinds follows KINDS."""

from __future__ import annotations

import re

import pytest

from helpers import ROOT
from scanray import blob, kinds, scene
from scanray.errors import SceneError

HEADER = ROOT / "firmware" / "core" / "sr_kinds.h"


def _macro_body(text: str, name: str) -> str:
    m = re.search(rf"#define {name}\(X\)((?:.*\\\n)*.*)", text)
    assert m, f"{name} not found in {HEADER}"
    return m.group(1)


def c_sections() -> list[tuple[str, int, int]]:
    """SR_SECTIONS: (name, tag, record bytes)."""
    rows = re.findall(r"X\((\w+), (\d+), (\d+), \w+\)",
                      _macro_body(HEADER.read_text(), "SR_SECTIONS"))
    return [(name.lower(), int(tag), int(size)) for name, tag, size in rows]


def c_kinds() -> list[tuple[str, str, int, int, str, bool, bool]]:
    """SR_OBJECT_KINDS: (name, plural, tag, record bytes, limit knob, solid, leaf)."""
    rows = re.findall(r"X\((\w+), (\w+), (\w+), (\d+), (\d+), (\w+), ([01]), ([01]), [01]\)",
                      _macro_body(HEADER.read_text(), "SR_OBJECT_KINDS"))
    out = []
    for upper, name, plural, tag, size, knob, solid, leaf in rows:
        assert upper == name.upper(), upper
        out.append((name, plural, int(tag), int(size), knob, solid == "1", leaf == "1"))
    return out


def test_c_table_parses() -> None:
    sections, objects = c_sections(), c_kinds()
    assert len(sections) >= 5 and len(objects) >= 6
    tags = [r[1] for r in sections] + [r[2] for r in objects]
    assert tags == sorted(tags), "tags in order"
    assert {r[5] for r in objects} == {True, False}, "the solid column parses both ways"
    assert {r[6] for r in objects} == {True, False}, "the leaf column parses both ways"


def test_python_table_equals_c() -> None:
    py = [(s.name, s.tag, s.size) for s in blob.SECTIONS if s.plural is None]
    assert py == c_sections()
    py_kinds = [(k.name, k.plural, k.tag, k.size, k.knob, k.solid, k.leaf)
                for k in kinds.KINDS]
    assert py_kinds == c_kinds()


def test_sections_are_in_tag_order_and_end_with_the_kinds() -> None:
    assert [s.tag for s in blob.SECTIONS] == sorted(s.tag for s in blob.SECTIONS)
    assert tuple(s for s in blob.SECTIONS if s.plural is not None) == kinds.KINDS


def test_host_lists_follow_the_table() -> None:
    names = [k.name for k in kinds.KINDS]
    assert list(scene.SECTION_KEYS)[-len(names):] == names
    assert list(scene.ARRAY_SECTIONS)[-len(names):] == names
    for k in kinds.KINDS:
        assert set(k.required) <= set(k.keys), k.name
        assert scene.SECTION_KEYS[k.name][:len(k.keys)] == k.keys
        assert scene.REQUIRED_KEYS[k.name] == k.required
        assert scene.SECTION_LIMIT[k.name] == (k.limit_key, k.limit)
        assert scene.BOARD_MAX[k.limit_key] == k.board
        assert scene.KNOB[k.limit_key] == k.knob


def test_every_kind_has_its_functions() -> None:
    """The per-kind code the rows name (kinds.py's docstring)."""
    for k in kinds.KINDS:
        assert callable(getattr(scene._Validator, k.name)), k.name
        assert callable(getattr(blob._Writer, k.name)), k.name
        assert callable(getattr(blob, f"_coords_{k.name}")), k.name
        assert hasattr(blob, f"_bound_{k.name}") == k.leaf, k.name


def test_object_kinds_are_scene_attributes() -> None:
    s = scene.load_text("[camera]\nposition = [0, 1, -5]\nlook_at = [0, 1, 0]\n"
                        "[[sphere]]\ncenter = [0, 1, 0]\nradius = 1\n")
    assert list(s.objects) == [k.name for k in kinds.KINDS]
    for k in kinds.KINDS:
        assert getattr(s, k.plural) is s.objects[k.name], k
    assert len(s.spheres) == 1 and s.csgs == ()


def test_csg_operand_rule_follows_the_leaf_column() -> None:
    assert [k.name for k in kinds.KINDS if kinds.is_operand(k)] == \
        [k.name for k in kinds.KINDS if k.leaf or k.name == "csg"]
    text = ("[camera]\nposition = [0, 1, -5]\nlook_at = [0, 1, 0]\n"
            "[[sphere]]\ncenter = [0, 1, 0]\nradius = 1\nname = \"ball\"\n"
            "[[triangle]]\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nname = \"tri\"\n"
            "[[csg]]\nop = \"union\"\na = \"ball\"\nb = \"tri\"\n")
    with pytest.raises(SceneError) as e:
        scene.load_text(text, "s.toml")
    assert str(e.value) == ("s.toml: csg[0].b: 'tri' is a triangle (triangle[0]); a csg "
                            "operand must be a solid (sphere, box, cylinder), a plane or a "
                            "csg node")
