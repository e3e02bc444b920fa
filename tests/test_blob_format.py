"""The compiler's output, parsed independently with struct per SCENE_BLOB.md.

The parser below is written from the tables in firmware/core/SCENE_BLOB.md,
not from host/scanray/blob.py; expected values are computed here from the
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

REC = {1: 16, 2: 76, 3: 24, 4: 24, 5: 44, 6: 20, 7: 20, 8: 108}
NAMES = {1: "render", 2: "camera", 3: "background", 4: "light", 5: "material", 6: "sphere",
         7: "plane", 8: "triangle"}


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
    version: int
    flags: int
    length: int
    crc: int
    sections: dict[str, list[dict[str, Any]]]
    order: list[int]


def _vec(b: bytes, off: int) -> tuple[int, int, int]:
    return struct.unpack_from("<3i", b, off)


def parse_record(tag: int, r: bytes) -> dict[str, Any]:
    if tag == 1:
        w, h, mb, fl, sc, res, amb, bias = struct.unpack("<HHBBbBii", r)
        return dict(width=w, height=h, max_bounces=mb, flags=fl, scale_log2=sc, reserved=res,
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
        return dict(a=_vec(r, 0), b=_vec(r, 12), kd=kd, ks=ks, kr=kr, checker_inv=inv,
                    shininess=shin, flags=fl, reserved=res)
    if tag == 6:
        rad, mat, res = struct.unpack_from("<iHH", r, 12)
        return dict(center=_vec(r, 0), radius=rad, material=mat, reserved=res)
    if tag == 7:
        k, mat, res = struct.unpack_from("<iHH", r, 12)
        return dict(n=_vec(r, 0), k=k, material=mat, reserved=res)
    if tag == 8:
        brad, mat, fl, res = struct.unpack_from("<iHBB", r, 100)
        return dict(v=[_vec(r, 0), _vec(r, 12), _vec(r, 24)], n=_vec(r, 36),
                    k=struct.unpack_from("<i", r, 48)[0],
                    e=[_vec(r, 52), _vec(r, 64), _vec(r, 76)], bcenter=_vec(r, 88), bradius=brad,
                    material=mat, flags=fl, reserved=res)
    raise AssertionError(f"unknown tag {tag}")


def parse(blob: bytes) -> Blob:
    assert blob[:4] == b"SRAY"
    version, flags, length, crc = struct.unpack_from("<HHII", blob, 4)
    assert length == len(blob)
    off = 16
    sections: dict[str, list[dict[str, Any]]] = {}
    order = []
    while off < length:
        assert length - off >= 8, "truncated section header"
        tag, res, count, size = struct.unpack_from("<BBHI", blob, off)
        assert tag in REC, tag
        assert res == 0
        assert NAMES[tag] not in sections, "duplicate tag"
        assert size == count * REC[tag]
        assert off + 8 + size <= length
        body = blob[off + 8: off + 8 + size]
        sections[NAMES[tag]] = [parse_record(tag, body[i * REC[tag]:(i + 1) * REC[tag]])
                                for i in range(count)]
        order.append(tag)
        off += 8 + size
    assert off == length, "sections must end exactly at length"
    return Blob(version, flags, length, crc, sections, order)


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
    assert b.version == 1 and b.flags == 0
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
    assert r["flags"] == 1 and r["reserved"] == 0  # shadows on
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
    assert r == dict(width=320, height=200, max_bounces=3, flags=0, scale_log2=s, reserved=0,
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
    assert sph["reserved"] == 0
    ms = mats[sph["material"]]
    assert ms == dict(a=tuple(dec("#ff8000")), b=(0, 0, 0), kd=Q16, ks=q(1.5), kr=q(0.5),
                      checker_inv=0, shininess=100, flags=0, reserved=0)

    p0, p1 = b.sections["plane"]
    assert p0["n"] == (0, Q30, 0) and p0["k"] == q(-1 / 2 * k)
    mf = mats[p0["material"]]
    assert mf == dict(a=tuple(dec("#ffffff")), b=tuple(dec([0.2, 0.3, 0.4])), kd=q(0.9),
                      ks=q(0.25), kr=q(0.125), checker_inv=q(1 / (0.5 * k)), shininess=7,
                      flags=1, reserved=0)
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
    for name in ("LIGHTS", "MATERIALS", "SPHERES", "PLANES", "TRIANGLES"):
        m = re.search(rf"#define SR_MAX_{name} (\d+)", sim)
        assert m, name
        assert int(m.group(1)) == getattr(scene, f"MAX_{name}"), name
        m = re.search(rf"#define SR_MAX_{name} (\d+)", board)
        assert m, name
        assert int(m.group(1)) == scene.BOARD_MAX[name.lower()], name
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
