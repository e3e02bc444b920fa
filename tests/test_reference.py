"""Unit tests of the reference renderer (tests/reference) on hand-computed cases.

The accuracy tests trust the reference, so the reference has to earn it: each
case below is small enough to work out by hand from the Render spec (the
expected values are written as the spec's formulas with the numbers filled
in, never by calling the reference's own helpers).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference import SceneError, decode_color, load_scene, render, rgb565  # noqa: E402
from reference.render import _Objects, base_color  # noqa: E402


def enc(v: float) -> int:
    """The spec's output step for one linear channel value."""
    return math.floor(math.sqrt(min(max(v, 0.0), 1.0)) * 255 + 0.5)


def dec(hex2: str) -> float:
    return (int(hex2, 16) / 255) ** 2


def ahead(**extra: object) -> dict:
    """Camera at the origin looking down −z; a 3×3 image whose centre ray is exactly −z."""
    doc: dict = {
        "render": {"width": 3, "height": 3, "shadows": True, "max_bounces": 1},
        "camera": {"position": [0.0, 0.0, 0.0], "look_at": [0.0, 0.0, -1.0], "fov": 60},
    }
    doc.update(extra)
    return doc


def test_sphere_straight_ahead_centre_pixel() -> None:
    # Sphere at z = −5, radius 1: the centre ray hits p = (0, 0, −4), n = (0, 0, 1).
    # Light at (0, 4, 0): l = (0, 4, 4)/√32, n·l = 1/√2; m = (0, 0, 1), m·l = 1/√2.
    doc = ahead(
        render={"width": 3, "height": 3, "ambient": 0.2, "max_bounces": 0},
        light=[{"position": [0.0, 4.0, 0.0], "color": "#ffffff", "intensity": 0.5}],
        sphere=[{
            "center": [0.0, 0.0, -5.0], "radius": 1.0, "color": "#806040",
            "diffuse": 0.5, "specular": 0.25, "shininess": 2,
        }],
    )
    img = render(doc)
    assert img.shape == (3, 3, 3) and img.dtype == np.uint8
    s = 1 / math.sqrt(2)
    want = []
    for h in ("80", "60", "40"):
        c = dec(h)
        want.append(enc(0.2 * c + 0.5 * (0.5 * c * s + 0.25 * s**2)))
    assert img[1, 1].tolist() == want
    # A corner ray (slope tan(30°) in x and y) misses the unit sphere at 5 → black.
    assert img[0, 0].tolist() == [0, 0, 0]


def test_sphere_from_inside_uses_far_root_and_flipped_normal() -> None:
    # Camera at the centre of a sphere of radius 2: tca − thc < 0, so t = tca + thc = 2;
    # the geometric normal (0,0,−1) points along d, so the facing normal is (0,0,1);
    # a light at the camera gives n·l = 1 and m·l = 1.
    doc = ahead(
        render={"width": 3, "height": 3, "ambient": 0.0, "shadows": False, "max_bounces": 0},
        light=[{"position": [0.0, 0.0, 0.0]}],
        sphere=[{"center": [0.0, 0.0, 0.0], "radius": 2.0, "color": "#404040",
                 "specular": 0.5, "shininess": 7}],
    )
    c = dec("40")
    assert render(doc)[1, 1].tolist() == [enc(c + 0.5)] * 3
    # With shadows on, the shadow ray starts at p + bias·n with the *facing* normal,
    # i.e. inside the sphere, and reaches the light unblocked: same colour.
    doc["render"]["shadows"] = True
    assert render(doc)[1, 1].tolist() == [enc(c + 0.5)] * 3


def test_light_behind_surface_adds_nothing_not_even_specular() -> None:
    # Light behind the sphere (n·l < 0): only ambient remains, although ks is large
    # (shadows off, so it is the n·l rule and not the sphere's own shadow that acts).
    doc = ahead(
        render={"width": 3, "height": 3, "ambient": 0.3, "max_bounces": 0, "shadows": False},
        light=[{"position": [0.0, 10.0, -20.0], "intensity": 4.0}],
        sphere=[{"center": [0.0, 0.0, -5.0], "radius": 1.0, "color": "#c0c0c0",
                 "specular": 5.0, "shininess": 0}],
    )
    assert render(doc)[1, 1].tolist() == [enc(0.3 * dec("c0"))] * 3


def test_shininess_zero_is_pow_zero_zero() -> None:
    # Reading R4: max(0, m·l)^0 = 1 even where m·l ≤ 0, as pow() does.
    # Camera (0, 1, 3) → floor at the origin: d = (0, −1, −3)/√10, m = (0, 1, −3)/√10;
    # light at (0, 3, 3): l = (0, 1, 1)/√2, n·l = 1/√2 > 0 but m·l = −2/√20 < 0.
    # Black floor, so L = I·ks·0^0 = I·ks.
    doc = {
        "render": {"width": 1, "height": 1, "ambient": 0.0, "max_bounces": 0, "shadows": False},
        "camera": {"position": [0.0, 1.0, 3.0], "look_at": [0.0, 0.0, 0.0]},
        "light": [{"position": [0.0, 3.0, 3.0], "intensity": 0.5}],
        "plane": [{"normal": [0.0, 1.0, 0.0], "color": "#000000", "specular": 0.3,
                   "shininess": 0}],
    }
    assert render(doc)[0, 0].tolist() == [enc(0.5 * 0.3)] * 3
    doc["plane"][0]["shininess"] = 1  # max(0, m·l)^1 = 0: nothing
    assert render(doc)[0, 0].tolist() == [0, 0, 0]


def down_camera(width: int = 3, height: int = 3, fov: float = 60.0) -> dict:
    """Camera at (0, 2, 0) looking straight down; r = +x, u = −z."""
    return {"position": [0.0, 2.0, 0.0], "look_at": [0.0, 0.0, 0.0],
            "up": [0.0, 0.0, -1.0], "fov": fov}


@pytest.mark.parametrize(
    "plane,t_want",
    [
        ({"normal": [0.0, 1.0, 0.0]}, 2.0),                            # offset 0
        ({"normal": [0.0, 2.0, 0.0], "offset": 1.0}, 1.5),             # y = 0.5: scaled together
        ({"normal": [0.0, -3.0, 0.0], "offset": 3.0}, 3.0),            # y = −1
        ({"normal": [0.0, 5.0, 0.0], "point": [7.0, 0.25, -3.0]}, 1.75),  # point form
    ],
)
def test_plane_distance_forms(plane: dict, t_want: float) -> None:
    doc = {"camera": down_camera(), "plane": [plane]}
    objs = _Objects(load_scene(doc))
    t, ids = objs.nearest(np.array([[0.0, 2.0, 0.0]]), np.array([[0.0, -1.0, 0.0]]))
    assert ids[0] == 0 and t[0] == pytest.approx(t_want, abs=1e-12)


def test_plane_parallel_ray_and_behind_miss() -> None:
    objs = _Objects(load_scene({"camera": down_camera(), "plane": [{"normal": [0.0, 1.0, 0.0]}]}))
    o = np.array([[0.0, 2.0, 0.0], [0.0, 2.0, 0.0]])
    d = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # d·n = 0; plane behind (t < 0)
    t, ids = objs.nearest(o, d)
    assert ids.tolist() == [-1, -1] and np.isinf(t).all()


def test_plane_shading_and_shadow() -> None:
    # Camera at (0, 1, 3) looking at the origin, 1×1 image: the ray hits the floor at
    # the origin, n = (0, 1, 0); a light straight above gives n·l = 1 (no specular
    # here). A sphere between p and the light shadows it; one beyond the light does
    # not (0 < t < |light − p|).
    base = {
        "render": {"width": 1, "height": 1, "ambient": 0.25, "max_bounces": 0},
        "camera": {"position": [0.0, 1.0, 3.0], "look_at": [0.0, 0.0, 0.0]},
        "light": [{"position": [0.0, 5.0, 0.0], "intensity": 0.5}],
        "plane": [{"normal": [0.0, 1.0, 0.0], "color": "#a0a0a0", "diffuse": 0.8}],
    }
    c = dec("a0")
    lit = enc(0.25 * c + 0.5 * 0.8 * c)
    dark = enc(0.25 * c)
    assert render(base)[0, 0].tolist() == [lit] * 3
    blocker = {"center": [0.0, 2.5, 0.0], "radius": 0.5}
    assert render({**base, "sphere": [blocker]})[0, 0].tolist() == [dark] * 3
    beyond = {"center": [0.0, 7.0, 0.0], "radius": 0.5}
    assert render({**base, "sphere": [beyond]})[0, 0].tolist() == [lit] * 3
    no_shadows = {**base, "render": {**base["render"], "shadows": False}, "sphere": [blocker]}
    assert render(no_shadows)[0, 0].tolist() == [lit] * 3


FACING_AWAY = [[-1.0, -1.0, -3.0], [0.0, 1.0, -3.0], [1.0, -1.0, -3.0]]  # n = (0, 0, −1)


@pytest.mark.parametrize(
    "verts,double_sided,hit",
    [
        (FACING_AWAY, False, False),          # one-sided, seen from behind → background
        (FACING_AWAY, True, True),            # double-sided → hit
        (FACING_AWAY[::-1], False, True),     # reversed winding: n = (0, 0, 1) faces us
    ],
)
def test_one_sided_triangle(verts: list, double_sided: bool, hit: bool) -> None:
    doc = ahead(
        render={"width": 3, "height": 3, "ambient": 1.0, "max_bounces": 0},
        background={"color": "#102030"},
        triangle=[{"vertices": verts, "double_sided": double_sided, "color": "#c08040"}],
    )
    want = [0xC0, 0x80, 0x40] if hit else [0x10, 0x20, 0x30]
    assert render(doc)[1, 1].tolist() == want


def test_triangle_edges_inside_test() -> None:
    # Rays parallel to −z through points just inside / outside each edge.
    objs = _Objects(load_scene(ahead(triangle=[{"vertices": FACING_AWAY}])))
    pts = [(0.0, 0.0, True), (0.0, 0.99, True), (0.0, 1.01, False), (-0.49, 0.0, True),
           (-0.51, 0.0, False), (0.0, -0.99, True), (0.0, -1.01, False), (0.51, 0.0, False)]
    o = np.array([[x, y, 0.0] for x, y, _ in pts])
    d = np.tile([0.0, 0.0, -1.0], (len(pts), 1))
    t, ids = objs.nearest(o, d)
    assert [bool(i == 0) for i in ids] == [h for *_, h in pts]
    assert t[0] == pytest.approx(3.0)


def test_one_sided_triangle_shadow_only_against_its_normal() -> None:
    # Floor point at the origin, light straight above; a horizontal triangle between.
    # Shadow rays go +y: a one-sided triangle with n = −y (facing the floor) is hit and
    # shadows; with n = +y it is not hit and the floor stays lit.
    n_down = [[-1.0, 1.0, -1.0], [1.0, 1.0, -1.0], [0.0, 1.0, 1.0]]   # (v1−v0)×(v2−v0) ∝ −y
    n_up = n_down[::-1]
    base = {
        "render": {"width": 1, "height": 1, "ambient": 0.0, "max_bounces": 0},
        "camera": {"position": [0.0, 0.5, 3.0], "look_at": [0.0, 0.0, 0.0]},
        "light": [{"position": [0.0, 5.0, 0.0]}],
        "plane": [{"normal": [0.0, 1.0, 0.0], "color": "#ffffff"}],
    }
    lit = render(base)[0, 0].tolist()
    assert lit == [255, 255, 255]
    down = render({**base, "triangle": [{"vertices": n_down, "double_sided": False}]})
    up = render({**base, "triangle": [{"vertices": n_up, "double_sided": False}]})
    assert down[0, 0].tolist() == [0, 0, 0]
    assert up[0, 0].tolist() == lit


def test_checker_parity_image() -> None:
    # Looking down from height 2 with fov 90 (t = 1), 2×2: pixel centres at
    # a = 2(x+½)/2 − 1 = ∓½ and b = 1 − 2(y+½)/2 = ±½; with r = +x, u = −z the ray
    # f + a·r + b·u meets the floor at p = 2·(a, 0, −b) = (∓1, 0, ∓1).
    # checker_size 0.75: floor(±1/0.75) = 1 or −2. Parity: (0,0) p=(−1,0,−1): −2−2 even → A;
    # (1,0) p=(1,0,−1): 1−2 odd → B; (0,1) p=(−1,0,1) odd → B; (1,1) p=(1,0,1): 2 even → A.
    doc = {
        "render": {"width": 2, "height": 2, "ambient": 1.0, "max_bounces": 0},
        "camera": down_camera(fov=90.0),
        "plane": [{"normal": [0.0, 1.0, 0.0], "checker": ["#ff8000", "#0040ff"],
                   "checker_size": 0.75}],
    }
    A, B = [0xFF, 0x80, 0x00], [0x00, 0x40, 0xFF]
    assert render(doc).tolist() == [[A, B], [B, A]]


def test_checker_axis_choice_and_tie() -> None:
    # Direct check of the A/B choice: largest |n_k| picks the dropped axis, lowest k on a tie.
    scene = load_scene({"camera": down_camera(), "plane": [
        {"normal": [0.0, 1.0, 0.0], "checker": ["#ffffff", "#000000"]}]})
    objs = _Objects(scene)
    A = decode_color("#ffffff", "a")
    ids = np.zeros(5, dtype=np.int64)
    p = np.array([[0.5, 9.7, 0.5],    # n = +y: axes x, z → 0 + 0 even → A
                  [-0.5, 0.0, 0.5],   # −1 + 0 odd → B
                  [0.5, 0.5, 9.2],    # n = +z: axes x, y → 0 + 0 even → A
                  [0.5, 1.5, 0.2],    # tie |n_x| = |n_y|: k = x, axes y, z → 1 + 0 odd → B
                  [1.5, 0.5, 0.2]])   # tie again: 0 + 0 even → A
    s = 1 / math.sqrt(2)
    ng = np.array([[0, 1, 0], [0, -1, 0], [0, 0, 1], [s, -s, 0], [-s, s, 0]], dtype=float)
    got = base_color(objs, ids, p, ng)
    is_a = [bool(np.allclose(g, A)) for g in got]
    assert is_a == [True, False, True, False, True]


def test_background_gradient() -> None:
    # No objects; 1×2 image, fov 90: rows look at d = normalize(0, ±½, −1), d_y = ±1/√5.
    doc = {
        "render": {"width": 1, "height": 2},
        "camera": {"position": [0.0, 0.0, 0.0], "look_at": [0.0, 0.0, -1.0], "fov": 90},
        "background": {"horizon": "#e0c0a0", "zenith": [0.1, 0.2, 0.9]},
    }
    img = render(doc)
    hz = [dec("e0"), dec("c0"), dec("a0")]
    zn = [0.1**2, 0.2**2, 0.9**2]
    s = 1 / math.sqrt(5)
    assert img[0, 0].tolist() == [enc(h + (z - h) * s) for h, z in zip(hz, zn, strict=True)]
    assert img[1, 0].tolist() == [0xE0, 0xC0, 0xA0]          # below the horizon: horizon colour
    assert render({**doc, "background": {}})[0, 0].tolist() == [0, 0, 0]  # default black


def test_bounce_weights() -> None:
    # A mirror wall facing the camera; the reflected ray goes back along +z and sees
    # the background: colour = (1 − kr)·L + kr·bg. With max_bounces 0, kr is 0.
    doc = ahead(
        render={"width": 3, "height": 3, "ambient": 1.0, "max_bounces": 1},
        background={"color": "#8080ff"},
        plane=[{"normal": [0.0, 0.0, 1.0], "offset": -2.0, "color": "#ff0000", "reflect": 0.25}],
    )
    bg = [dec("80"), dec("80"), dec("ff")]
    L = [1.0, 0.0, 0.0]
    want = [enc(0.75 * a + 0.25 * b) for a, b in zip(L, bg, strict=True)]
    assert render(doc)[1, 1].tolist() == want
    doc["render"]["max_bounces"] = 0
    assert render(doc)[1, 1].tolist() == [255, 0, 0]


def test_two_bounces_between_mirrors() -> None:
    # Facing mirrors at z = −2 (kr ½, red) and z = +2 (kr ½, green), 2 bounces:
    # ½·Lred + ½(½·Lgreen + ½·Lred) — the last hit takes kr = 0.
    doc = ahead(
        render={"width": 3, "height": 3, "ambient": 1.0, "max_bounces": 2},
        plane=[{"normal": [0.0, 0.0, 1.0], "offset": -2.0, "color": "#ff0000", "reflect": 0.5},
               {"normal": [0.0, 0.0, -1.0], "offset": -2.0, "color": "#00ff00", "reflect": 0.5}],
    )
    assert render(doc)[1, 1].tolist() == [enc(0.5 + 0.25), enc(0.25), 0]


def test_pixel_centres_and_aspect() -> None:
    # 4×2 image, fov 90: horizontal slopes (2(x+½)/4 − 1)·1·2 = −1.5, −0.5, 0.5, 1.5.
    # A thin vertical triangle strip at x ∈ [0.4, 0.6]·z_dist is hit only by column 2.
    doc = {
        "render": {"width": 4, "height": 2, "ambient": 1.0},
        "camera": {"position": [0.0, 0.0, 0.0], "look_at": [0.0, 0.0, -1.0], "fov": 90},
        "triangle": [{"vertices": [[0.4, -5.0, -1.0], [0.6, -5.0, -1.0], [0.5, 5.0, -1.0]],
                      "color": "#ffffff"}],
    }
    img = render(doc)
    assert img[:, :, 0].tolist() == [[0, 0, 255, 0], [0, 0, 255, 0]]
    assert render(doc, width=8, height=2).shape == (2, 8, 3)


def test_rgb565_formula() -> None:
    px = np.array([[[0, 0, 0], [255, 255, 255], [128, 128, 128], [8, 4, 9], [247, 251, 246]]],
                  dtype=np.uint8)
    got = rgb565(px)[0].tolist()
    # r5 = (r8·31 + 127) / 255 etc., worked by hand:
    # 128: (3968+127)/255 = 16, g (8064+127)/255 = 32; 8: 375/255 = 1; 4: 379/255 = 1;
    # 9: 406/255 = 1; 247: 7784/255 = 30; 251: 15940/255 = 62; 246: 7753/255 = 30.
    assert got == [[0, 0, 0], [31, 63, 31], [16, 32, 16], [1, 1, 1], [30, 62, 30]]


def test_defaults_and_inline_overrides() -> None:
    doc = {
        "camera": {"position": [0.0, 0.0, 1.0], "look_at": [0.0, 0.0, 0.0]},
        "material": [{"name": "m", "color": [0.5, 0.5, 0.5], "specular": 0.7, "reflect": 0.3}],
        "sphere": [{"center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "m", "reflect": 0.6},
                   {"center": [3.0, 0.0, 0.0], "radius": 1.0}],
        "light": [{"position": [0.0, 2.0, 0.0]}],
    }
    sc = load_scene(doc)
    assert (sc.width, sc.height, sc.max_bounces, sc.shadows) == (240, 240, 1, True)
    assert (sc.ambient, sc.bias, sc.fov) == (0.1, 0.01, 60.0)
    assert sc.cam_up.tolist() == [0.0, 1.0, 0.0]
    assert sc.lights[0].color.tolist() == [1.0, 1.0, 1.0]
    m0, m1 = sc.spheres[0][2], sc.spheres[1][2]
    assert (m0.specular, m0.reflect, m0.diffuse, m0.shininess) == (0.7, 0.6, 1.0, 32)
    assert m0.color.tolist() == [0.25] * 3
    assert m1.color == pytest.approx([(0xCC / 255) ** 2] * 3)
    assert (m1.specular, m1.reflect, m1.checker, m1.checker_size) == (0.0, 0.0, None, 1.0)


@pytest.mark.parametrize(
    "doc",
    [
        {"camera": {"position": [0, 0, 1], "look_at": [0, 0, 0]},
         "sphere": [{"centre": [0, 0, 0]}]},
        {"camera": {"position": [0, 0, 1]}},
        {"camera": {"position": [0, 0, 1], "look_at": [0, 0, 0]},
         "sphere": [{"center": [0, 0, 0], "radius": 1, "material": "nope"}]},
        {"camera": {"position": [0, 0, 1], "look_at": [0, 0, 0]},
         "background": {"color": "#12345"}},
    ],
)
def test_reference_rejects_bad_scenes(doc: dict) -> None:
    with pytest.raises(SceneError):
        load_scene(doc)


def test_all_example_scenes_parse_and_render_fast() -> None:
    import time

    scenes = sorted((Path(__file__).resolve().parent.parent / "scenes").glob("*.toml"))
    assert scenes, "no scenes in scenes/"
    for path in scenes:
        t0 = time.perf_counter()
        img = render(path, 240, 240)
        dt = time.perf_counter() - t0
        assert img.shape == (240, 240, 3)
        assert dt < 5.0, f"{path.name}: reference took {dt:.1f} s"
        # Every scene shows something: not a single flat colour.
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50, path.name
