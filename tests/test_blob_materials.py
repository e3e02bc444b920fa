"""MATERIAL records: one record per distinct material in first-use order,
inline keys over a named material, transparency and ior, reflect +
transparency kept within 1 after rounding, and the repository's glass and
solid scenes in range."""
from __future__ import annotations

import pytest

from blob_parse import MIN, Q16, compiled, dec, parse, q
from helpers import SCENES_DIR
from scanray.blob import compile_scene
from scanray.scene import load_scene


def test_material_dedupe_and_order() -> None:
    b = compiled(MIN + """
[[material]]
name = "unused"
color = "#00ff00"
[[material]]
name = "red"
color = "#ff0000"
[[material]]
name = "red2"
color = [1, 0, 0]
[[sphere]]
center = [0, 0, 0]
radius = 1
material = "red"
[[sphere]]
center = [2, 0, 0]
radius = 1
material = "red2"
[[sphere]]
center = [4, 0, 0]
radius = 1
color = "#ff0000"
[[sphere]]
center = [6, 0, 0]
radius = 1
material = "red"
reflect = 0.5
[[plane]]
normal = [0, 1, 0]
[[triangle]]
vertices = [[0,0,0],[1,0,0],[0,1,0]]
material = "red"
diffuse = 1
""")
    mats = b.sections["material"]
    # red == red2 == inline #ff0000 == red with diffuse = 1 (the default): one record;
    # red + reflect: a second; the plane's default material: a third; "unused": none
    assert len(mats) == 3
    assert [s["material"] for s in b.sections["sphere"]] == [0, 0, 0, 1]
    assert b.sections["plane"][0]["material"] == 2
    assert b.sections["triangle"][0]["material"] == 0
    assert mats[0]["a"] == (Q16, 0, 0) and mats[0]["kr"] == 0
    assert mats[1]["a"] == (Q16, 0, 0) and mats[1]["kr"] == Q16 // 2
    assert mats[2]["a"] == tuple(dec("#cccccc"))
    assert len({tuple(sorted(m.items())) for m in mats}) == len(mats)


def test_inline_overrides_named() -> None:
    b = compiled(MIN + """
[[material]]
name = "base"
color = "#102030"
specular = 0.5
shininess = 9
[[sphere]]
center = [0, 0, 0]
radius = 1
material = "base"
shininess = 99
""")
    (m,) = b.sections["material"]
    assert m["a"] == tuple(dec("#102030")) and m["ks"] == q(0.5) and m["shininess"] == 99


def test_material_transparency_and_ior() -> None:
    b = compiled(MIN + """
[[sphere]]
center = [0, 0, 0]
radius = 1
transparency = 0.3
ior = 1.33
reflect = 0.125
[[sphere]]
center = [2, 0, 0]
radius = 1
transparency = 1
ior = 3
[[sphere]]
center = [-2, 0, 0]
radius = 1
ior = 1
""")
    mats = b.sections["material"]
    got = [(mats[s["material"]]["kr"], mats[s["material"]]["kt"], mats[s["material"]]["ior"])
           for s in b.sections["sphere"]]
    assert got == [(q(0.125), q(0.3), q(1.33)), (0, Q16, 3 * Q16), (0, 0, Q16)]


def test_reflect_plus_transparency_at_most_one_after_rounding() -> None:
    # 0.5 + 2^-17 and 0.5 - 2^-17 sum to exactly 1, but each is a tie in Q16.16 that
    # rounds away from zero: 32769 + 32768 = 65537 > 1.0 unless the compiler gives way.
    lsb = 1 / Q16
    b = compiled(MIN + f"""
[[sphere]]
center = [0, 0, 0]
radius = 1
reflect = {0.5 + lsb / 2!r}
transparency = {0.5 - lsb / 2!r}
""")
    (m,) = b.sections["material"]
    assert m["kr"] == q(0.5 + lsb / 2) == Q16 // 2 + 1
    assert m["kr"] + m["kt"] <= Q16
    assert abs(m["kt"] - q(0.5 - lsb / 2)) <= 1


@pytest.mark.parametrize("name", ["glass.toml", "csg.toml", "solids.toml", "aa.toml"])
def test_repo_scene_materials_in_range(name: str) -> None:
    path = SCENES_DIR / name
    b = parse(compile_scene(load_scene(path)).blob)
    for m in b.sections["material"]:
        assert 0 <= m["kr"] and 0 <= m["kt"] and m["kr"] + m["kt"] <= Q16
        assert Q16 <= m["ior"] <= 3 * Q16
