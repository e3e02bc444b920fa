"""The compiler's output, parsed independently with struct per SCENE_BLOB.md.

The parser below is written from the tables in firmware/core/SCENE_BLOB.md
(version 2), not from host/scanray/blob.py; expected values are computed here from the
scene text and the spec (decode = c^2, Q16.16 / Q2.30, round to nearest with
ties away from zero).
"""

from __future__ import annotations

import json
import math
import re
import struct
import subprocess
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from scanray.blob import compile_scene
from scanray.scene import load_scene, load_text

ROOT = Path(__file__).resolve().parent.parent
Q16 = 65536
Q30 = 1 << 30
Q28 = 1 << 28  # tan(fov/2)

# record size and name of each tag (SCENE_BLOB.md, version 2)
REC = {1: 16, 2: 76, 3: 24, 4: 24, 5: 52, 6: 20, 7: 20, 8: 108, 9: 68, 10: 52, 11: 24}
NAMES = {1: "render", 2: "camera", 3: "background", 4: "light", 5: "material", 6: "sphere",
         7: "plane", 8: "triangle", 9: "box", 10: "cylinder", 11: "csg"}
MAJOR = 2
OPTIONAL = 0x80  # tags 0x80..0xFF: optional sections a loader that does not know skips
#: object sections whose records carry flag bit 0 = csg operand
OPERAND_TAGS = (6, 7, 9, 10)
CSG_TAG = 11
CSG_OP = {1: "union", 2: "intersection", 3: "difference"}


def q(x: float, one: int = Q16) -> int:
    """Round x * one to nearest, ties away from zero."""
    v = abs(x) * one
    r = math.floor(v + 0.5)
    return -r if x < 0 else r


def srgb(c: str | list[float]) -> list[float]:
    if isinstance(c, str):
        return [int(c[i:i + 2], 16) / 255 for i in (1, 3, 5)]
    return list(c)


def dec(c: str | list[float]) -> list[int]:
    """Expected Q16.16 of a decoded colour."""
    return [q(x * x) for x in srgb(c)]


# --------------------------------------------------------------- the parser


@dataclass
class Blob:
    version: int  # major
    minor: int
    length: int
    crc: int
    sections: dict[str, list[dict[str, Any]]]
    order: list[int]
    skipped: list[int]  # optional tags (bit 7) skipped, as a loader that does not know them


def _vec(b: bytes, off: int) -> tuple[int, int, int]:
    return struct.unpack_from("<3i", b, off)


def parse_record(tag: int, r: bytes) -> dict[str, Any]:
    if tag == 1:
        w, h, mb, fl, sc, samples, amb, bias = struct.unpack("<HHBBbBii", r)
        return dict(width=w, height=h, max_bounces=mb, flags=fl, scale_log2=sc, samples=samples,
                    ambient=amb, bias=bias)
    if tag == 2:
        return dict(position=_vec(r, 0), look_at=_vec(r, 12), up=_vec(r, 24), f=_vec(r, 36),
                    r=_vec(r, 48), u=_vec(r, 60), tan=struct.unpack_from("<i", r, 72)[0])
    if tag == 3:
        return dict(horizon=_vec(r, 0), zenith=_vec(r, 12))
    if tag == 4:
        return dict(position=_vec(r, 0), color=_vec(r, 12))
    if tag == 5:
        kd, ks, kr, inv = struct.unpack_from("<4i", r, 24)
        shin, fl, res = struct.unpack_from("<HBB", r, 40)
        kt, ior = struct.unpack_from("<ii", r, 44)
        return dict(a=_vec(r, 0), b=_vec(r, 12), kd=kd, ks=ks, kr=kr, checker_inv=inv,
                    shininess=shin, flags=fl, reserved=res, kt=kt, ior=ior)
    if tag == 6:
        rad, mat, fl = struct.unpack_from("<iHH", r, 12)
        return dict(center=_vec(r, 0), radius=rad, material=mat, flags=fl)
    if tag == 7:
        k, mat, fl = struct.unpack_from("<iHH", r, 12)
        return dict(n=_vec(r, 0), k=k, material=mat, flags=fl)
    if tag == 8:
        brad, mat, fl, res = struct.unpack_from("<iHBB", r, 100)
        return dict(v=[_vec(r, 0), _vec(r, 12), _vec(r, 24)], n=_vec(r, 36),
                    k=struct.unpack_from("<i", r, 48)[0],
                    e=[_vec(r, 52), _vec(r, 64), _vec(r, 76)], bcenter=_vec(r, 88), bradius=brad,
                    material=mat, flags=fl, reserved=res)
    if tag == 9:
        brad, mat, fl = struct.unpack_from("<iHH", r, 60)
        return dict(center=_vec(r, 0), e=[_vec(r, 12), _vec(r, 24), _vec(r, 36)], h=_vec(r, 48),
                    bradius=brad, material=mat, flags=fl)
    if tag == 10:
        h, rad = struct.unpack_from("<ii", r, 24)
        brad, mat, fl = struct.unpack_from("<iHH", r, 44)
        return dict(a=_vec(r, 0), w=_vec(r, 12), length=h, radius=rad, bcenter=_vec(r, 32),
                    bradius=brad, material=mat, flags=fl)
    if tag == 11:
        op, res, ta, tb, ia, ib = struct.unpack_from("<BBBBHH", r, 0)
        return dict(op=op, reserved=res, a_tag=ta, b_tag=tb, a=ia, b=ib, bcenter=_vec(r, 8),
                    bradius=struct.unpack_from("<i", r, 20)[0])
    raise AssertionError(f"unknown tag {tag}")


def parse(blob: bytes) -> Blob:
    assert blob[:4] == b"SRAY"
    version, minor, length, crc = struct.unpack_from("<HHII", blob, 4)
    assert length == len(blob)
    off = 16
    sections: dict[str, list[dict[str, Any]]] = {}
    order = []
    skipped = []
    while off < length:
        assert length - off >= 8, "truncated section header"
        tag, res, count, size = struct.unpack_from("<BBHI", blob, off)
        assert res == 0
        assert off + 8 + size <= length
        if tag not in REC:
            assert tag & OPTIONAL, f"unknown required tag {tag}"
            skipped.append(tag)
            off += 8 + size
            continue
        assert NAMES[tag] not in sections, "duplicate tag"
        assert size == count * REC[tag]
        body = blob[off + 8: off + 8 + size]
        sections[NAMES[tag]] = [parse_record(tag, body[i * REC[tag]:(i + 1) * REC[tag]])
                                for i in range(count)]
        order.append(tag)
        off += 8 + size
    assert off == length, "sections must end exactly at length"
    # objects drawn on their own first, csg operands (flag bit 0) in one run at the end
    for tag in OPERAND_TAGS:
        flags = [r["flags"] for r in sections.get(NAMES[tag], [])]
        assert all(f & ~1 == 0 for f in flags), (NAMES[tag], "reserved flag bits")
        operand = [f & 1 for f in flags]
        assert operand == sorted(operand), (NAMES[tag], "a drawn object after an operand")
    return Blob(version, minor, length, crc, sections, order, skipped)


def compile_text(text: str, fmt: str = "toml") -> bytes:
    return compile_scene(load_text(text, "test.toml", fmt)).blob


def compiled(text: str) -> Blob:
    return parse(compile_text(text))


def unit_len(v: tuple[int, int, int]) -> float:
    return math.sqrt(sum(c * c for c in v)) / Q30


# --------------------------------------------------------------- the tests

MIN = """
[camera]
position = [0, 0, -8]
look_at = [0, 0, 0]
"""


def test_header_and_crc() -> None:
    blob = compile_text(MIN + "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n")
    b = parse(blob)
    assert (b.version, b.minor) == (MAJOR, 0) and b.skipped == []
    assert b.crc == zlib.crc32(blob[16:])
    assert b.order == sorted(b.order), "sections in tag order"
    # any flipped body bit changes the CRC the header promises
    flipped = bytearray(blob)
    flipped[40] ^= 1
    assert zlib.crc32(bytes(flipped[16:])) != b.crc


def test_defaults() -> None:
    b = compiled(MIN + "[[light]]\nposition = [1, 2, -3]\n"
                 "[[triangle]]\nvertices = [[0,0,0],[1,0,0],[0,1,0]]\n")
    assert sorted(b.sections) == ["background", "camera", "light", "material", "render",
                                  "triangle"]
    (r,) = b.sections["render"]
    assert r["scale_log2"] == 1  # max |coordinate| 8 -> 16
    assert (r["width"], r["height"], r["max_bounces"]) == (240, 240, 1)
    assert r["flags"] == 1 and r["samples"] == 1  # shadows on, no dither, one ray a pixel
    assert r["ambient"] == q(0.1)
    assert r["bias"] == q(0.01 * 2)
    (c,) = b.sections["camera"]
    assert c["up"] == (0, Q30, 0)
    assert c["f"] == (0, 0, Q30)
    assert c["r"] == (-Q30, 0, 0)  # f x up: right-handed, x to the left of +z
    assert c["u"] == (0, Q30, 0)
    assert c["tan"] == q(math.tan(math.radians(30)), Q28)
    assert b.sections["background"] == [dict(horizon=(0, 0, 0), zenith=(0, 0, 0))]
    (light,) = b.sections["light"]
    assert light["position"] == (2 * Q16, 4 * Q16, -6 * Q16)
    assert light["color"] == (Q16, Q16, Q16)
    (m,) = b.sections["material"]
    assert m["a"] == tuple(dec("#cccccc"))
    assert m["b"] == (0, 0, 0)
    assert (m["kd"], m["ks"], m["kr"]) == (Q16, 0, 0)
    assert (m["shininess"], m["flags"], m["checker_inv"], m["reserved"]) == (32, 0, 0, 0)
    assert (m["kt"], m["ior"]) == (0, q(1.5))  # opaque; ior's default 1.5
    (t,) = b.sections["triangle"]
    assert t["flags"] == 1 and t["material"] == 0 and t["reserved"] == 0


FULL = """
[render]
width = 320
height = 200
max_bounces = 3
shadows = false
ambient = 0.25
bias = 0.004

[camera]
position = [1, 2, -6]
look_at = [0, 1, 0]
up = [0, 3, 0.5]
fov = 40

[background]
horizon = "#80a0c0"
zenith = [0.1, 0.2, 0.9]

[[light]]
position = [4, 6, -2]
color = "#ffe0c0"
intensity = 2.5

[[material]]
name = "floor"
checker = ["#ffffff", [0.2, 0.3, 0.4]]
checker_size = 0.5
diffuse = 0.9
specular = 0.25
shininess = 7
reflect = 0.125

[[sphere]]
center = [-1.5, 1, 0.5]
radius = 0.75
color = "#ff8000"
specular = 1.5
shininess = 100
reflect = 0.5

[[plane]]
normal = [0, 2, 0]
offset = -1
material = "floor"

[[plane]]
normal = [1, 1, 0]
point = [3, 0, 0]

[[triangle]]
vertices = [[-2, 0, 2], [2, 0, 2.5], [0, 3, 3]]
double_sided = false
diffuse = 2
"""


def test_every_field() -> None:
    b = compiled(FULL)
    s = 1  # max |coordinate|: camera z = -6 -> 2^1 maps it to 12; 2^2 would be 24 > 16
    k = 2.0 ** s
    (r,) = b.sections["render"]
    assert r == dict(width=320, height=200, max_bounces=3, flags=0, scale_log2=s, samples=1,
                     ambient=q(0.25), bias=q(0.004 * k))
    (c,) = b.sections["camera"]
    assert c["position"] == (q(1 * k), q(2 * k), q(-6 * k))
    assert c["look_at"] == (0, q(k), 0)
    un = math.hypot(0, 3, 0.5)
    assert c["up"] == (0, q(3 / un, Q30), q(0.5 / un, Q30))
    # the basis of the Render spec, in double from the scene's values
    fv = [0 - 1, 1 - 2, 0 + 6]
    lf = math.sqrt(sum(x * x for x in fv))
    fv = [x / lf for x in fv]
    upv = [0, 3 / un, 0.5 / un]
    rv = [fv[1] * upv[2] - fv[2] * upv[1], fv[2] * upv[0] - fv[0] * upv[2],
          fv[0] * upv[1] - fv[1] * upv[0]]
    lr = math.sqrt(sum(x * x for x in rv))
    rv = [x / lr for x in rv]
    uv = [rv[1] * fv[2] - rv[2] * fv[1], rv[2] * fv[0] - rv[0] * fv[2],
          rv[0] * fv[1] - rv[1] * fv[0]]
    for key, want in (("f", fv), ("r", rv), ("u", uv)):
        assert all(abs(c[key][j] - want[j] * Q30) <= 1 for j in range(3)), key
    assert c["tan"] == q(math.tan(math.radians(20)), Q28)
    (bg,) = b.sections["background"]
    assert bg["horizon"] == tuple(dec("#80a0c0"))
    assert bg["zenith"] == tuple(dec([0.1, 0.2, 0.9]))
    (light,) = b.sections["light"]
    assert light["position"] == (q(4 * k), q(6 * k), q(-2 * k))
    assert light["color"] == tuple(q(x * x * 2.5) for x in srgb("#ffe0c0"))

    mats = b.sections["material"]
    assert len(mats) == 4  # sphere inline, floor, plane[1] default, triangle inline
    sph = b.sections["sphere"][0]
    assert sph["center"] == (q(-1.5 * k), q(k), q(0.5 * k)) and sph["radius"] == q(0.75 * k)
    assert sph["flags"] == 0
    ms = mats[sph["material"]]
    assert ms == dict(a=tuple(dec("#ff8000")), b=(0, 0, 0), kd=Q16, ks=q(1.5), kr=q(0.5),
                      checker_inv=0, shininess=100, flags=0, reserved=0, kt=0, ior=q(1.5))

    p0, p1 = b.sections["plane"]
    assert p0["n"] == (0, Q30, 0) and p0["k"] == q(-1 / 2 * k)
    assert p0["flags"] == p1["flags"] == 0
    mf = mats[p0["material"]]
    assert mf == dict(a=tuple(dec("#ffffff")), b=tuple(dec([0.2, 0.3, 0.4])), kd=q(0.9),
                      ks=q(0.25), kr=q(0.125), checker_inv=q(1 / (0.5 * k)), shininess=7,
                      flags=1, reserved=0, kt=0, ior=q(1.5))
    h = math.sqrt(0.5)
    assert p1["n"] == (q(h, Q30), q(h, Q30), 0)
    assert p1["k"] == q(3 * h * k)
    assert mats[p1["material"]]["a"] == tuple(dec("#cccccc"))

    (t,) = b.sections["triangle"]
    vs = [[-2, 0, 2], [2, 0, 2.5], [0, 3, 3]]
    assert t["v"] == [tuple(q(x * k) for x in v) for v in vs]
    vf = [[c / Q16 for c in v] for v in t["v"]]  # the quantised vertices, scene space
    sub = [[vf[(i + 1) % 3][j] - vf[i][j] for j in range(3)] for i in range(3)]

    def cross(a: list[float], b_: list[float]) -> list[float]:
        return [a[1] * b_[2] - a[2] * b_[1], a[2] * b_[0] - a[0] * b_[2],
                a[0] * b_[1] - a[1] * b_[0]]

    nn = cross(sub[0], [vf[2][j] - vf[0][j] for j in range(3)])
    ln = math.sqrt(sum(x * x for x in nn))
    n = [x / ln for x in nn]
    assert all(abs(t["n"][j] - n[j] * Q30) <= 1 for j in range(3))
    assert abs(unit_len(t["n"]) - 1) < 2 ** -20
    assert abs(t["k"] - sum(n[j] * vf[0][j] for j in range(3)) * Q16) <= 1
    for i in range(3):
        e = cross(n, sub[i])
        assert all(abs(t["e"][i][j] - e[j] * Q16) <= 1 for j in range(3)), i
    # bounding sphere: centre at the centroid, covers every vertex, a few LSB slack at most
    cen = [sum(v[j] for v in t["v"]) / 3 for j in range(3)]
    assert all(abs(t["bcenter"][j] - cen[j]) <= 1 for j in range(3))
    dists = [math.dist(t["bcenter"], v) for v in t["v"]]
    assert max(dists) <= t["bradius"] <= max(dists) + 4
    assert t["flags"] == 0 and t["reserved"] == 0
    mt = mats[t["material"]]
    assert mt["kd"] == 2 * Q16 and mt["a"] == tuple(dec("#cccccc"))


def test_rounding_ties_away_from_zero() -> None:
    # light at x = 16 fixes the scale at 2^0; 1.5 and 2.5 LSB are ties
    lsb = 1 / Q16
    b = compiled(f"""
[render]
ambient = {2.5 * lsb!r}
[camera]
position = [0, 0, -8]
look_at = [0, 0, 0]
[[light]]
position = [16, {1.5 * lsb!r}, {-1.5 * lsb!r}]
[[light]]
position = [{2.5 * lsb!r}, {-2.5 * lsb!r}, {0.49 * lsb!r}]
""")
    assert b.sections["render"][0]["scale_log2"] == 0
    assert b.sections["render"][0]["ambient"] == 3
    l0, l1 = b.sections["light"]
    assert l0["position"] == (16 * Q16, 2, -2)
    assert l1["position"] == (3, -3, 0)


@pytest.mark.parametrize("extra,scale", [
    ("[[light]]\nposition = [0, 16, 0]\n", 0),
    ("[[light]]\nposition = [0, -16.001, 0]\n", -1),
    ("[[light]]\nposition = [0, 1000, 0]\n", -6),  # 1000/64 = 15.6
    ("[[sphere]]\ncenter = [10, 0, 0]\nradius = 7\n", -1),  # extent 17
    ("[[sphere]]\ncenter = [-7, 0, 0]\nradius = 1\n", 1),  # extent 8 -> 16
    ("[[plane]]\nnormal = [0, 2, 0]\noffset = 40\n", -1),  # k = 20
    ("[[plane]]\nnormal = [0, 0, 1]\npoint = [100, 100, 3]\n", 1),  # k = 3; the point is free
    ("[[triangle]]\nvertices = [[0, 0, 0], [33, 0, 0], [0, 1, 0]]\n", -2),
    ("", 1),  # camera z = -8
], ids=["exact-16", "just-over-16", "1000", "sphere-extent", "sphere-neg", "plane-offset",
        "plane-point", "triangle", "camera-only"])
def test_scale_choice(extra: str, scale: int) -> None:
    b = compiled(MIN + extra)
    assert b.sections["render"][0]["scale_log2"] == scale


def test_scale_for_small_scene() -> None:
    b = compiled("[render]\nbias = 1e-5\n"
                 "[camera]\nposition = [0, 0, -0.001]\nlook_at = [0, 0, 0]\n")
    s = b.sections["render"][0]["scale_log2"]
    assert 0.001 * 2.0 ** s <= 16 < 0.001 * 2.0 ** (s + 1)
    assert s == 13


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


def test_background_color_sets_both() -> None:
    b = compiled(MIN + '[background]\ncolor = "#336699"\n')
    bg = b.sections["background"][0]
    assert bg["horizon"] == bg["zenith"] == tuple(dec("#336699"))
    b = compiled(MIN + '[background]\nzenith = "#336699"\n')
    bg = b.sections["background"][0]
    assert bg["horizon"] == (0, 0, 0) and bg["zenith"] == tuple(dec("#336699"))


def test_no_lights_no_objects_is_valid() -> None:
    b = compiled(MIN)
    assert sorted(b.sections) == ["background", "camera", "render"]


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
        subprocess.run([sys.executable, "-m", "scanray", "compile", str(scene), "-o", str(out)],
                       check=True, capture_output=True)
        outs.append(out.read_bytes())
    assert outs[0] == outs[1] == compile_text(FULL)


def scale_scene(text: str, factor: float) -> str:
    """Multiply every length in a scene of FULL's shape by factor."""
    import tomllib

    d = tomllib.loads(text)

    def sv(v: list[float]) -> list[float]:
        return [x * factor for x in v]

    d["render"]["bias"] *= factor
    d["camera"]["position"] = sv(d["camera"]["position"])
    d["camera"]["look_at"] = sv(d["camera"]["look_at"])
    for light in d.get("light", []):
        light["position"] = sv(light["position"])
    for m in d.get("material", []):
        if "checker_size" in m:
            m["checker_size"] *= factor
    for s in d.get("sphere", []):
        s["center"] = sv(s["center"])
        s["radius"] *= factor
    for p in d.get("plane", []):
        if "offset" in p:
            p["offset"] *= factor
        if "point" in p:
            p["point"] = sv(p["point"])
    for t in d.get("triangle", []):
        t["vertices"] = [sv(v) for v in t["vertices"]]
    return json.dumps(d)


def strip_scale(blob: bytes) -> bytes:
    """The blob with scale_log2 and the CRC zeroed (RENDER is the first section)."""
    b = bytearray(blob)
    assert b[16] == 1
    b[12:16] = b"\0\0\0\0"
    b[16 + 8 + 6] = 0
    return bytes(b)


@pytest.mark.parametrize("factor,shift", [(1024, -10), (1 / 8, 3), (2.0 ** 40, -40)])
def test_power_of_two_units_same_blob(factor: float, shift: int) -> None:
    a = compile_text(FULL)
    b = compile_text(scale_scene(FULL, factor), "json")
    pa, pb = parse(a), parse(b)
    assert pb.sections["render"][0]["scale_log2"] == pa.sections["render"][0]["scale_log2"] + shift
    assert strip_scale(a) == strip_scale(b)


def assert_nearly_same(a: Blob, b: Blob, factor: float) -> None:
    """b is a's scene with lengths x factor: same image up to precision."""
    sa, sb = a.sections["render"][0]["scale_log2"], b.sections["render"][0]["scale_log2"]
    # scene-space length in b relative to a
    rel = factor * 2.0 ** (sb - sa)
    assert 0.5 < rel <= 2
    assert sorted(a.sections) == sorted(b.sections)
    length_keys = {"position", "look_at", "center", "radius", "k", "v", "e", "bcenter",
                   "bradius", "bias"}

    def flat(x: Any) -> list[int]:
        if isinstance(x, (list, tuple)):
            return [y for e in x for y in flat(e)]
        return [x]

    for name in a.sections:
        assert len(a.sections[name]) == len(b.sections[name]), name
        for ra, rb in zip(a.sections[name], b.sections[name], strict=True):
            for key in ra:
                if key == "scale_log2":
                    continue
                va, vb = flat(ra[key]), flat(rb[key])
                if key == "checker_inv":
                    va = [x / rel for x in va]
                elif key in length_keys:
                    va = [x * rel for x in va]
                # Triangle n, k and e come from the quantised vertices: their error is
                # the vertices' 1/2 LSB over the triangle's size (~2^-14 relative here).
                if name == "triangle" and key == "n":
                    tol = Q30 * 2.0 ** -14
                elif name == "triangle" and key in ("e", "k"):
                    tol = 4 + 2.0 ** -13 * max(abs(x) for x in vb)
                else:
                    tol = 4 if key == "bradius" else 1.5
                for x, y in zip(va, vb, strict=True):
                    assert abs(x - y) <= tol + 1e-6 * abs(y), (name, key, x, y)


@pytest.mark.parametrize("factor", [1000.0, 0.001, 3.0])
def test_other_units_nearly_same(factor: float) -> None:
    a = parse(compile_text(FULL))
    b = parse(compile_text(scale_scene(FULL, factor), "json"))
    assert_nearly_same(a, b, factor)


def test_repo_units_scenes_nearly_same() -> None:
    mm, m = ROOT / "scenes" / "units_mm.toml", ROOT / "scenes" / "units_m.toml"
    if not (mm.exists() and m.exists()):
        pytest.skip("scenes/units_mm.toml and units_m.toml not present")
    a = parse(compile_scene(load_scene(m)).blob)
    b = parse(compile_scene(load_scene(mm)).blob)
    assert_nearly_same(a, b, 1000.0)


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


def test_c_array_matches_blob(tmp_path: Path) -> None:
    scene = tmp_path / "s.toml"
    scene.write_text(FULL)
    out = tmp_path / "s.c"
    subprocess.run([sys.executable, "-m", "scanray", "compile", str(scene), "--c-array",
                    "my_blob", "-o", str(out)], check=True, capture_output=True)
    src = out.read_text()
    assert src.splitlines()[1] == "#include <stdint.h>" or "#include <stdint.h>" in src
    body = re.search(r"const uint8_t my_blob\[\] = \{(.*?)\};", src, re.S)
    assert body
    data = bytes(int(x, 16) for x in re.findall(r"0x([0-9a-f]{2})", body.group(1)))
    assert data == compile_text(FULL)
    assert f"const uint32_t my_blob_len = {len(data)}u;" in src


# --------------------------------------------------------------- version 2: the spec's tables

SPEC = ROOT / "firmware" / "core" / "SCENE_BLOB.md"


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
    assert re.search(r"\| 4 +\| u16 +\| major version, = 2 ", SPEC.read_text())


def test_parser_table_is_the_spec_section_table() -> None:
    assert spec_sizes_from_table() == {t: (NAMES[t], REC[t]) for t in REC}


def test_compiler_table_is_the_parser_table() -> None:
    from scanray.blob import SECTIONS, VERSION
    assert {s.tag: s.size for s in SECTIONS} == REC
    assert VERSION == MAJOR


# --------------------------------------------------------------- version 2: RENDER, MATERIAL


@pytest.mark.parametrize("extra,flags,samples", [
    ("", 1, 1),
    ("samples = 4\ndither = true\n", 3, 4),
    ("samples = 9\nshadows = false\n", 0, 9),
    ("samples = 16\ndither = true\nshadows = false\n", 2, 16),
], ids=["defaults", "4-dither", "9-noshadow", "16-dither-noshadow"])
def test_render_samples_and_dither(extra: str, flags: int, samples: int) -> None:
    (r,) = compiled("[render]\n" + extra + MIN).sections["render"]
    assert r["flags"] == flags  # bit 0 shadows, bit 1 dither RGB565 output, others 0
    assert r["samples"] == samples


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
    path = ROOT / "scenes" / name
    if not path.exists():
        pytest.skip(f"scenes/{name} not present")
    b = parse(compile_scene(load_scene(path)).blob)
    for m in b.sections["material"]:
        assert 0 <= m["kr"] and 0 <= m["kt"] and m["kr"] + m["kt"] <= Q16
        assert Q16 <= m["ior"] <= 3 * Q16


# --------------------------------------------------------------- version 2: BOX, CYLINDER


def _matmul(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _rx(deg: float) -> list[list[float]]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def _ry(deg: float) -> list[list[float]]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def _rz(deg: float) -> list[list[float]]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def rotation(rx: float, ry: float, rz: float) -> list[list[float]]:
    """R = Rz(rz) Ry(ry) Rx(rx), right-handed (the Render spec)."""
    return _matmul(_rz(rz), _matmul(_ry(ry), _rx(rx)))


def _idot(a: tuple[int, ...], b: tuple[int, ...]) -> int:
    return sum(x * y for x, y in zip(a, b, strict=True))


BOXES = [([1, -0.5, 2], [2, 0.5, 1.25], [30, -45, 70]),
         ([-2, 1, 0], [1, 1, 1], [0, 0, 0]),
         ([0, 2, -1], [0.3, 1.7, 0.9], [90, 0, 0]),
         ([0.25, 0, 0.5], [1.5, 0.25, 3], [-120, 15.5, 200])]


def test_box_axes_half_sizes_and_bound() -> None:
    text = MIN + "".join(f"[[box]]\ncenter = {c}\nsize = {s}\nrotate = {r}\n"
                         for c, s, r in BOXES)
    b = compiled(text)
    k = 2.0 ** b.sections["render"][0]["scale_log2"]
    boxes = b.sections["box"]
    assert len(boxes) == len(BOXES)
    for (c, s, r), rec in zip(BOXES, boxes, strict=True):
        rot = rotation(*r)
        assert rec["center"] == tuple(q(x * k) for x in c)
        for j in range(3):  # e_j is column j of R
            want = [rot[i][j] for i in range(3)]
            assert all(abs(rec["e"][j][i] - want[i] * Q30) <= 1 for i in range(3)), (r, j)
            assert abs(unit_len(rec["e"][j]) - 1) <= 2 ** -20
        for i in range(3):
            for j in range(i + 1, 3):
                assert abs(_idot(rec["e"][i], rec["e"][j])) <= Q30 * Q30 * 2 ** -20
        assert rec["h"] == tuple(q(x / 2 * k) for x in s)
        hlen = math.sqrt(sum(x * x for x in rec["h"]))
        assert hlen <= rec["bradius"] <= hlen + 16  # covers every corner, a few LSB slack
        assert rec["bradius"] <= 128 * Q16
        assert rec["flags"] == 0
    # Rx(90) turns +y into +z: e1 = (0, 0, 1), e2 = (0, -1, 0)
    assert boxes[2]["e"][1] == (0, 0, Q30) and boxes[2]["e"][2] == (0, -Q30, 0)
    assert boxes[1]["e"] == [(Q30, 0, 0), (0, Q30, 0), (0, 0, Q30)]


CYLINDERS = [([1, -2, 0.5], [-1.5, 2, 3], 0.4),
             ([0, 0, 0], [0, 3, 0], 1.25),
             ([-3, 1, 1], [3, 1.5, -2], 0.05)]


def test_cylinder_axis_length_radius_and_bound() -> None:
    text = MIN + "".join(f"[[cylinder]]\nfrom = {a}\nto = {b_}\nradius = {r}\n"
                         for a, b_, r in CYLINDERS)
    b = compiled(text)
    k = 2.0 ** b.sections["render"][0]["scale_log2"]
    cyls = b.sections["cylinder"]
    assert len(cyls) == len(CYLINDERS)
    for (a, b_, r), rec in zip(CYLINDERS, cyls, strict=True):
        axis = [y - x for x, y in zip(a, b_, strict=True)]
        length = math.sqrt(sum(x * x for x in axis))
        assert rec["a"] == tuple(q(x * k) for x in a)
        assert all(abs(rec["w"][i] - axis[i] / length * Q30) <= 1 for i in range(3))
        assert abs(unit_len(rec["w"]) - 1) <= 2 ** -20
        assert rec["length"] == q(length * k)
        assert rec["radius"] == q(r * k)
        assert 0 < rec["length"] <= 128 * Q16 and Q16 >> 12 <= rec["radius"] <= 64 * Q16
        # both end discs inside the bound: |end - centre| + radius <= bound
        end_b = [rec["a"][i] + rec["length"] * rec["w"][i] / Q30 for i in range(3)]
        assert all(abs(x) <= 64 * Q16 for x in end_b)
        for end in (rec["a"], end_b):
            assert math.dist(end, rec["bcenter"]) + rec["radius"] <= rec["bradius"]
        # and not much more than the smallest such sphere
        assert rec["bradius"] <= rec["length"] / 2 + rec["radius"] + 16
        assert rec["bradius"] <= 128 * Q16 and rec["flags"] == 0


# --------------------------------------------------------------- version 2: CSG

CSG_SCENE = MIN + """
[[material]]
name = "red"
color = "#ff0000"

[[sphere]]          # an operand, listed before the drawn sphere
name = "s"
center = [0, 0, 0]
radius = 1
color = "#00ff00"
specular = 0.7
reflect = 0.25

[[box]]
name = "bx"
center = [0.5, 0.5, -0.5]
size = [1, 1, 1]
rotate = [0, 45, 0]

[[plane]]           # as an operand the half-space y <= 0.25
name = "floor"
normal = [0, 2, 0]
offset = 0.5

[[csg]]
name = "bite"
op = "difference"
a = "s"
b = "bx"
color = "#0000ff"

[[csg]]             # tree 1: (s - bx) n floor; the outermost material wins
name = "dome"
op = "intersection"
a = "bite"
b = "floor"
material = "red"

[[sphere]]          # drawn
center = [3, 0, 0]
radius = 0.5

[[cylinder]]
name = "cyl"
from = [-3, -1, 0]
to = [-3, 1, 0]
radius = 0.5
color = "#ffff00"

[[sphere]]
name = "s2"
center = [-3, 1, 0]
radius = 0.7

[[box]]
name = "bx2"
center = [-3, 1.2, 0]
size = [1, 1, 1]
rotate = [10, 20, 30]

[[csg]]
name = "cap"
op = "intersection"
a = "s2"
b = "bx2"
color = "#00ffff"

[[csg]]             # tree 2: cyl u (s2 n bx2); b is a node, the root sets no material
op = "union"
a = "cyl"
b = "cap"

[[plane]]           # drawn
normal = [0, 1, 0]
offset = -2

[[plane]]
name = "wall"
normal = [0, 0, 1]
offset = 4

[[sphere]]
name = "s3"
center = [2, 2, 2]
radius = 0.5

[[csg]]             # tree 3: a half-space in a union is unbounded
op = "union"
a = "s3"
b = "wall"

[[box]]             # drawn
center = [0, -1, 3]
size = [1, 1, 1]
"""

KIND_OF_TAG = {6: "sphere", 7: "plane", 9: "box", 10: "cylinder", 11: "csg"}


def check_csg_layout(b: Blob) -> list[int]:
    """The CSG section's structure as SCENE_BLOB.md states it; returns the roots."""
    nodes = b.sections.get("csg", [])
    size: list[int] = []
    used: set[tuple[int, int]] = set()
    for i, n in enumerate(nodes):
        assert n["op"] in CSG_OP and n["reserved"] == 0, i
        assert n["a_tag"] in KIND_OF_TAG and n["b_tag"] in KIND_OF_TAG, (i, "operand tag")
        sz = 1
        b_size = 0
        for side in ("b", "a"):
            tag, idx = n[f"{side}_tag"], n[side]
            assert (tag, idx) not in used, (i, side, "operand used twice")
            used.add((tag, idx))
            if tag == CSG_TAG:
                want = i - 1 if side == "b" else i - 1 - b_size
                assert idx == want, (i, side, "not post-order")
                sz += size[idx]
                if side == "b":
                    b_size = size[idx]
            else:
                recs = b.sections.get(NAMES[tag], [])
                assert idx < len(recs), (i, side, "index out of range")
                assert recs[idx]["flags"] & 1, (i, side, "leaf without the operand flag")
        size.append(sz)
        assert n["bradius"] == 0 or n["bradius"] > 0 and all(abs(c) <= 64 * Q16
                                                             for c in n["bcenter"])
        assert 0 <= n["bradius"] <= 128 * Q16
    for tag in OPERAND_TAGS:
        for idx, rec in enumerate(b.sections.get(NAMES[tag], [])):
            assert bool(rec["flags"] & 1) == ((tag, idx) in used), (NAMES[tag], idx)
    roots = [i for i in range(len(nodes)) if (CSG_TAG, i) not in used]
    # each tree contiguous and ending with its root: the roots' spans tile the section
    start = 0
    for r in roots:
        assert r - size[r] + 1 == start, ("tree not contiguous", r)
        start = r + 1
    assert start == len(nodes)
    return roots


def _scene_leaf_key(kind: str, t: dict[str, Any]) -> tuple[Any, ...]:
    """A leaf by kind and position in user units (what identifies it in CSG_SCENE)."""
    if kind == "plane":
        n = t["normal"]
        ln = math.sqrt(sum(x * x for x in n))
        return (kind, tuple(round(x / ln, 4) for x in n), round(t.get("offset", 0) / ln, 4))
    where = t["from"] if kind == "cylinder" else t["center"]
    return (kind, tuple(round(float(x), 4) for x in where))


def _blob_leaf_key(kind: str, rec: dict[str, Any], k: float) -> tuple[Any, ...]:
    if kind == "plane":
        return (kind, tuple(round(x / Q30, 4) for x in rec["n"]), round(rec["k"] / Q16 / k, 4))
    where = rec["a"] if kind == "cylinder" else rec["center"]
    return (kind, tuple(round(x / Q16 / k, 4) for x in where))


def test_csg_layout_operands_and_materials() -> None:
    import tomllib

    b = compiled(CSG_SCENE)
    k = 2.0 ** b.sections["render"][0]["scale_log2"]
    roots = check_csg_layout(b)
    nodes = b.sections["csg"]
    assert len(roots) == 3 and len(nodes) == 5

    # the trees, from the scene text: {name: ("csg", op, a, b) | (leaf key)}
    d = tomllib.loads(CSG_SCENE)
    named: dict[str, Any] = {}
    for kind in ("sphere", "plane", "box", "cylinder"):
        for t in d[kind]:
            if "name" in t:
                named[t["name"]] = ("leaf", _scene_leaf_key(kind, t), t)
    for t in d["csg"]:
        if "name" in t:
            named[t["name"]] = ("csg", t)
    used = {t[s] for t in d["csg"] for s in ("a", "b")}
    scene_roots = [t for t in d["csg"] if t.get("name") not in used]

    def want(t: dict[str, Any], mat: str | None) -> tuple[Any, ...]:
        """(op, a, b) with leaves as (key, colour the leaf must get)."""
        if mat is None and ("material" in t or "color" in t):
            mat = d["material"][0]["color"] if t.get("material") == "red" else t["color"]
        out: list[Any] = [t["op"]]
        for side in ("a", "b"):
            o = named[t[side]]
            if o[0] == "csg":
                out.append(want(o[1], mat))
            else:
                out.append((o[1], tuple(dec(mat or o[2].get("color", "#cccccc")))))
        return tuple(out)

    mats = b.sections["material"]

    def got(i: int) -> tuple[Any, ...]:
        n = nodes[i]
        out: list[Any] = [CSG_OP[n["op"]]]
        for side in ("a", "b"):
            kind = KIND_OF_TAG[n[f"{side}_tag"]]
            if kind == "csg":
                out.append(got(n[side]))
            else:
                rec = b.sections[kind][n[side]]
                out.append((_blob_leaf_key(kind, rec, k), mats[rec["material"]]["a"]))
        return tuple(out)

    assert [got(r) for r in roots] == [want(t, None) for t in scene_roots]

    # the outermost node's material replaces each leaf's whole (s's specular and reflect
    # go too): the leaves of a tree below one material-setting node share one record
    def leaf_mats(i: int) -> list[int]:
        n, out = nodes[i], []
        for side in ("a", "b"):
            kind = KIND_OF_TAG[n[f"{side}_tag"]]
            out += leaf_mats(n[side]) if kind == "csg" else \
                [b.sections[kind][n[side]]["material"]]
        return out

    red = dict(a=tuple(dec("#ff0000")), b=(0, 0, 0), kd=Q16, ks=0, kr=0, checker_inv=0,
               shininess=32, flags=0, reserved=0, kt=0, ior=q(1.5))
    t1 = leaf_mats(roots[0])
    assert len(t1) == 3 and len(set(t1)) == 1 and mats[t1[0]] == red
    cyl_mat, *cap = leaf_mats(roots[1])
    assert len(set(cap)) == 1 and cap[0] != cyl_mat
    assert mats[cap[0]] == dict(red, a=tuple(dec("#00ffff")))
    assert mats[cyl_mat] == dict(red, a=tuple(dec("#ffff00")))

    # operands after the drawn objects of each kind; drawn counts as in the scene
    for kind in ("sphere", "plane", "box", "cylinder"):
        recs = b.sections.get(kind, [])
        drawn = [t for t in d[kind] if t.get("name") not in used]
        assert [r["flags"] & 1 for r in recs] == [0] * len(drawn) + [1] * (len(recs) -
                                                                           len(drawn)), kind
    assert b.sections["sphere"][0]["center"] == (q(3 * k), 0, 0)
    assert b.sections["plane"][0]["k"] == q(-2 * k)
    assert b.sections["box"][0]["center"] == (0, q(-k), q(3 * k))
    # tree 3 (s3 u wall) is unbounded; trees 1 and 2 are bounded
    assert nodes[roots[2]]["bradius"] == 0
    assert nodes[roots[0]]["bradius"] > 0 and nodes[roots[1]]["bradius"] > 0


def _inside(kind: str, t: dict[str, Any], p: list[float]) -> bool:
    """Point p (user units) inside leaf t (the scene's own description)."""
    if kind == "sphere":
        return math.dist(p, t["center"]) <= t["radius"]
    if kind == "plane":
        return sum(n * x for n, x in zip(t["normal"], p, strict=True)) <= t.get("offset", 0)
    if kind == "box":
        rot = rotation(*t.get("rotate", [0, 0, 0]))
        rel = [x - c for x, c in zip(p, t["center"], strict=True)]
        local = [sum(rot[i][j] * rel[i] for i in range(3)) for j in range(3)]  # R^T rel
        return all(abs(local[j]) <= t["size"][j] / 2 for j in range(3))
    a, b_ = t["from"], t["to"]
    axis = [y - x for x, y in zip(a, b_, strict=True)]
    h = math.sqrt(sum(x * x for x in axis))
    w = [x / h for x in axis]
    rel = [x - c for x, c in zip(p, a, strict=True)]
    s = sum(x * y for x, y in zip(rel, w, strict=True))
    perp = [rel[i] - s * w[i] for i in range(3)]
    return 0 <= s <= h and math.sqrt(sum(x * x for x in perp)) <= t["radius"]


def test_csg_bounds_cover_the_solid() -> None:
    """Every grid point inside a bounded tree's solid (evaluated here from the
    scene text) lies in the node's bounding sphere."""
    import tomllib

    b = compiled(CSG_SCENE)
    k = 2.0 ** b.sections["render"][0]["scale_log2"]
    roots = check_csg_layout(b)
    d = tomllib.loads(CSG_SCENE)
    named: dict[str, tuple[str, dict[str, Any]]] = {}
    for kind in ("sphere", "plane", "box", "cylinder", "csg"):
        for t in d[kind]:
            if "name" in t:
                named[t["name"]] = (kind, t)
    used = {t[s] for t in d["csg"] for s in ("a", "b")}
    scene_roots = [t for t in d["csg"] if t.get("name") not in used]

    def member(t: dict[str, Any], p: list[float]) -> bool:
        ins = []
        for side in ("a", "b"):
            kind, o = named[t[side]]
            ins.append(member(o, p) if kind == "csg" else _inside(kind, o, p))
        return {"union": ins[0] or ins[1], "intersection": ins[0] and ins[1],
                "difference": ins[0] and not ins[1]}[t["op"]]

    boxes = [((-1.2, -1.2, -1.2), (1.2, 1.2, 1.2)), ((-4, -1.5, -1.2), (-2, 2.2, 1.2))]
    for i, (lo, hi) in enumerate(boxes):
        node = b.sections["csg"][roots[i]]
        cen = [c / Q16 / k for c in node["bcenter"]]
        rad = node["bradius"] / Q16 / k
        n_in = 0
        steps = 24
        for ix in range(steps + 1):
            for iy in range(steps + 1):
                for iz in range(steps + 1):
                    p = [lo[j] + (hi[j] - lo[j]) * (ix, iy, iz)[j] / steps for j in range(3)]
                    if member(scene_roots[i], p):
                        n_in += 1
                        assert math.dist(p, cen) <= rad, (i, p)
        assert n_in > 100, (i, "the grid must sample the solid")

def test_huge_ground_sphere_default_bias_raised_with_a_note() -> None:
    """Issue 10 item 11: a sphere of radius 1e5 with the camera 1.7 up: the
    default bias (0.01) is below one Q16.16 step at that scale; the compiler
    raises it to one step with a note instead of blaming a key the user never
    wrote; a bias the user wrote still gets the error."""
    text = ("[camera]\nposition = [0, 1.7, 0]\nlook_at = [0, 1.7, -5]\n"
            "[[sphere]]\ncenter = [0, -100000, 0]\nradius = 100000\n")
    c = compile_scene(load_text(text, "huge.toml"))
    b = parse(c.blob)
    assert b.sections["render"][0]["bias"] == 1
    assert any(n.startswith("render.bias:") for n in c.notes), c.notes
    with pytest.raises(Exception, match="render.bias"):
        compile_scene(load_text(text + "[render]\nbias = 0.01\n", "huge.toml"))
