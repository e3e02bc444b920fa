"""The records' fields, each computed here from the scene text and
SCENE_BLOB.md (decode = c^2, Q16.16 / Q2.30, round to nearest with ties
away from zero) and read back with blob_parse.py: defaults, every field
set, rounding, the scale the compiler picks, RENDER's samples and dither
flags, and the background's one-colour form."""
from __future__ import annotations

import math

import pytest

from blob_parse import FULL, MIN, Q16, Q28, Q30, compiled, dec, parse, q, srgb, unit_len
from scanray.blob import compile_scene
from scanray.scene import load_text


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
    assert r["bias"] == q(8 / 1000 * 2)  # E/1000: E = 8, camera z -8 to the triangle at 0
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


def test_default_bias_is_a_thousandth_of_the_extent() -> None:
    """Issue 20: without render.bias the bias is E/1000 (E: the largest side of the
    box around the camera, the lights and the bounded objects; planes excluded),
    so it follows the scene's size; check reports it and where it came from."""
    text = ("[camera]\nposition = [0, 1.7, 0]\nlook_at = [0, 1.7, -5]\n"
            "[[light]]\nposition = [3, 4, 0]\n"
            "[[plane]]\nnormal = [0, 1, 0]\noffset = -50\n"
            "[[box]]\ncenter = [0, 0, -6]\nsize = [2, 2, 2]\nrotate = [0, 45, 0]\n")
    c = compile_scene(load_text(text, "s.toml"))
    # x: the box's rotated corners reach +-sqrt(2) = 1.414 around 0, the light 3;
    # z: the camera 0 to the box's far corner -6 - 1.414
    e = 6 + math.sqrt(2)
    k = 2.0 ** c.scale_log2
    assert parse(c.blob).sections["render"][0]["bias"] == q(e / 1000 * k)
    assert c.bias == pytest.approx(e / 1000, abs=0.5 / Q16 / k)  # as quantised
    assert c.bias_source == f"1/1000 of the scene's extent {e:.4g}" and c.warnings == ()


def test_huge_ground_sphere_bias_follows_its_size() -> None:
    """A sphere of radius 1e5 as the ground: its bounds are in E, so the default
    bias is 200 units, as the spec says (a given bias below what the renderer
    can honour is raised to its floor, with a warning: see the next test)."""
    text = ("[camera]\nposition = [0, 1.7, 0]\nlook_at = [0, 1.7, -5]\n"
            "[[sphere]]\ncenter = [0, -100000, 0]\nradius = 100000\n")
    c = compile_scene(load_text(text, "huge.toml"))
    assert c.bias == pytest.approx(200, rel=1e-4) and c.warnings == ()


def test_bias_below_the_floor_is_raised_with_a_warning() -> None:
    """A bias below BIAS_MIN_RAW fixed-point steps (the renderer's floor against
    self-hits, docs/numerics.md) is raised to the floor: a warning when the user
    wrote it, a note of where it came from when it is the default."""
    from scanray.blob import BIAS_MIN_RAW

    cam = "[camera]\nposition = [0, 1.7, 0]\nlook_at = [0, 1.7, -5]\n"
    c = compile_scene(load_text(cam + "[render]\nbias = 1e-9\n", "s.toml"))
    floor = BIAS_MIN_RAW / Q16 / 2.0 ** c.scale_log2
    assert parse(c.blob).sections["render"][0]["bias"] == BIAS_MIN_RAW
    assert c.bias == pytest.approx(floor)
    (w,) = c.warnings
    assert w.startswith("render.bias: 1e-09 is below the") and f"uses {floor:.3g}" in w
    # the default of a camera with a light 1e-3 from it: E/1000 = 1e-6, below the floor
    c = compile_scene(load_text(cam + "[[light]]\nposition = [0, 1.701, 0]\n", "s.toml"))
    assert parse(c.blob).sections["render"][0]["bias"] == BIAS_MIN_RAW
    assert c.warnings == () and "the floor" in c.bias_source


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
