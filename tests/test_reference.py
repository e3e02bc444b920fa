"""Unit tests of the reference renderer (tests/reference) on hand-computed cases.

The accuracy tests trust the reference, so the reference has to earn it: each
case below is small enough to work out by hand from the Render spec (the
expected values are written as the spec's formulas with the numbers filled
in, never by calling the reference's own helpers).
"""
from __future__ import annotations

import math
import re
from fractions import Fraction

import numpy as np
import pytest

from helpers import SCENES
from reference import (
    SceneError,
    decode_color,
    load_scene,
    render,
    render_linear,
    render_rgb565,
    rgb565,
    rgb565_dither,
)
from reference.render import _Objects, base_color, transmit
from reference.scene import rotation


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
    # bias: E/1000, E = 5 (x from the first sphere's -1 to the second's 4): the
    # largest side of the box around the camera, the light and the spheres' bounds
    assert (sc.ambient, sc.bias, sc.fov) == (0.1, pytest.approx(5 / 1000), 60.0)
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


@pytest.mark.slow
def test_all_example_scenes_parse_and_render() -> None:
    assert SCENES, "no scenes in scenes/"
    for path in SCENES:
        img = render(path, 96, 96)
        assert img.shape == (96, 96, 3)
        # Every scene shows something: not a single flat colour.
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50, path.name


# --- Solids, CSG, glass, sampling, dither (issue 7) ----------------------------------------


def scene_with(**objects: object) -> dict:
    """A scene document around some objects (camera irrelevant: rays are cast directly)."""
    return {"camera": {"position": [0.0, 0.0, 9.0], "look_at": [0.0, 0.0, 0.0]}, **objects}


def cast(doc: dict, origins: list, dirs: list):  # noqa: ANN201 - a Hit
    """The reference's nearest hit for rays given by hand (directions normalised here)."""
    objs = _Objects(load_scene(doc))
    o = np.array(origins, dtype=float)
    d = np.array(dirs, dtype=float)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return objs, objs.hit(o, d)


def test_box_face_straight_on_and_from_inside() -> None:
    # Unit-half cube at the origin: from z = 5 along −z the face z = 1 is at t = 4, n = +z;
    # from the centre the ray starts inside: t_in = −1 < 0, so t_out = 1 with n = −z
    # (+sign(dz)·e2: outward where it leaves).
    doc = scene_with(box=[{"center": [0, 0, 0], "size": [2, 2, 2]}])
    _, h = cast(doc, [[0, 0, 5], [0, 0, 0], [0, 3, 5]], [[0, 0, -1], [0, 0, -1], [0, 0, -1]])
    assert h.t[:2] == pytest.approx([4.0, 1.0])
    assert h.ng[0].tolist() == pytest.approx([0, 0, 1]) and h.ng[1].tolist() == pytest.approx(
        [0, 0, -1])
    assert h.sid[2] == -1 and h.solid[:2].all()


def test_rotated_box_face_and_rotation_order() -> None:
    # Turned 30° about y: e2 = (sin 30°, 0, cos 30°). The ray x = 0 along −z meets e2·p = 1
    # at cos 30°·(5 − t) = 1, t = 5 − 2/√3, with the face normal e2.
    doc = scene_with(box=[{"center": [0, 0, 0], "size": [2, 2, 2], "rotate": [0, 30, 0]}])
    _, h = cast(doc, [[0, 0, 5]], [[0, 0, -1]])
    assert h.t[0] == pytest.approx(5 - 2 / math.sqrt(3))
    assert h.ng[0].tolist() == pytest.approx([0.5, 0.0, math.sqrt(3) / 2])
    # R = Rz(90°)·Ry(0)·Rx(90°): e0 = R·x = +y, e1 = R·(Rx y = z) = +z, e2 = R·(Rx z = −y) = +x.
    # So size [2, 0.5, 1] spans 2 along y, 0.5 along z, 1 along x (Rx·Rz would differ).
    doc = scene_with(box=[{"center": [0, 0, 0], "size": [2, 0.5, 1], "rotate": [90, 0, 90]}])
    _, h = cast(doc, [[0, 0, 5], [5, 0, 0], [0, 5, 0]], [[0, 0, -1], [-1, 0, 0], [0, -1, 0]])
    assert h.t == pytest.approx([5 - 0.25, 5 - 0.5, 5 - 1.0])
    # Rx(90°) turns +y into +z (right-handed).
    assert (rotation(90, 0, 0) @ [0, 1, 0]).tolist() == pytest.approx([0, 0, 1])


def test_box_edge_tie_takes_lowest_axis() -> None:
    # Aimed exactly at the edge x = y = 1: the x and y slabs give the same t_in; k = 0 wins.
    doc = scene_with(box=[{"center": [0, 0, 0], "size": [2, 2, 2]}])
    _, h = cast(doc, [[5, 5, 0]], [[-1, -1, 0]])
    assert h.t[0] == pytest.approx(4 * math.sqrt(2))
    assert h.ng[0].tolist() == [1.0, 0.0, 0.0]


def test_cylinder_side_and_caps() -> None:
    # Axis from (0, −1, 0) to (0, 1, 0), radius ½.
    doc = scene_with(cylinder=[{"from": [0, -1, 0], "to": [0, 1, 0], "radius": 0.5}])
    _, h = cast(doc, [[0, 0, 5], [0, 5, 0], [0, -5, 0], [0, 1.5, 5], [0, 0.5, 0.2]],
                [[0, 0, -1], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 1, 0]])
    assert h.t[:3] == pytest.approx([4.5, 4.0, 4.0])
    assert h.ng[0].tolist() == pytest.approx([0, 0, 1])     # side: (q − a − ((q−a)·w)w)/ρ
    assert h.ng[1].tolist() == pytest.approx([0, 1, 0])     # cap at b: +w
    assert h.ng[2].tolist() == pytest.approx([0, -1, 0])    # cap at a: −w
    assert h.sid[3] == -1                                   # above the cap range
    assert h.t[4] == pytest.approx(0.5)                     # from inside: leaves through b
    assert h.ng[4].tolist() == pytest.approx([0, 1, 0])


def test_tilted_cylinder_side() -> None:
    # Axis along (1, 1, 0)/√2 through the origin, radius ½: a ray towards the axis at right
    # angles from (2, −2, 0) (distance 2√2) meets the side at t = 2√2 − ½, n = (1, −1, 0)/√2;
    # a ray along the axis from outside meets the cap at a = (−1, −1, 0) first.
    doc = scene_with(cylinder=[{"from": [-1, -1, 0], "to": [1, 1, 0], "radius": 0.5}])
    _, h = cast(doc, [[2, -2, 0], [-3, -3, 0]], [[-1, 1, 0], [1, 1, 0]])
    assert h.t[0] == pytest.approx(2 * math.sqrt(2) - 0.5)
    s = 1 / math.sqrt(2)
    assert h.ng[0].tolist() == pytest.approx([s, -s, 0])
    assert h.t[1] == pytest.approx(2 * math.sqrt(2))
    assert h.ng[1].tolist() == pytest.approx([-s, -s, 0])


def csg_doc(*csg: dict, **objects: object) -> dict:
    return scene_with(csg=list(csg), **objects)


def test_csg_difference_hits_the_cut_with_flipped_normal_and_cutter_material() -> None:
    # A: radius 1 at the origin; B: radius ½ at (0, 0, 1). Along −z from z = 5: A = [4, 6],
    # B = [3.5, 4.5], A − B = [4.5, 6]: the hit is B's far surface at (0, 0, 0.5), whose
    # outward normal (0, 0, −1) is negated to (0, 0, 1); its material is B's own.
    doc = csg_doc({"op": "difference", "a": "A", "b": "B"},
                  sphere=[{"name": "A", "center": [0, 0, 0], "radius": 1, "color": "#ff0000"},
                          {"name": "B", "center": [0, 0, 1], "radius": 0.5,
                           "color": "#00ff00"}])
    objs, h = cast(doc, [[0, 0, 5], [0.9, 0, 5]], [[0, 0, -1], [0, 0, -1]])
    assert h.t[0] == pytest.approx(4.5)
    assert h.ng[0].tolist() == pytest.approx([0, 0, 1])
    assert objs.color[h.sid[0]].tolist() == [0.0, 1.0, 0.0]
    # Off the bite (x = 0.9, outside B): A's own front surface and material.
    assert h.t[1] == pytest.approx(5 - math.sqrt(1 - 0.81))
    assert objs.color[h.sid[1]].tolist() == [1.0, 0.0, 0.0]
    # Operands are not drawn by themselves: only the csg tree is an object.
    assert objs.count == 1


def test_csg_intersection_and_union() -> None:
    box = {"name": "X", "center": [0, 0, 0], "size": [2, 2, 2]}
    ball = {"name": "S", "center": [0, 0, 0], "radius": 1.2}
    inter = csg_doc({"op": "intersection", "a": "X", "b": "S"}, box=[box], sphere=[ball])
    # Along the z axis the box [4, 6] lies inside the sphere [3.8, 6.2]: the box face.
    # At (0.9, 0.9) the box is hit but the sphere (0.9² + 0.9² > 1.2²) is not: a miss.
    _, h = cast(inter, [[0, 0, 5], [0.9, 0.9, 5]], [[0, 0, -1], [0, 0, -1]])
    assert h.t[0] == pytest.approx(4.0) and h.ng[0].tolist() == pytest.approx([0, 0, 1])
    assert h.sid[1] == -1
    # Union of two overlapping unit spheres at z = 0 and z = −1.5: from the origin along −z
    # the inner surfaces are gone and the first end with t > 0 is B's far side, t = 2.5.
    uni = csg_doc({"op": "union", "a": "A", "b": "B"},
                  sphere=[{"name": "A", "center": [0, 0, 0], "radius": 1},
                          {"name": "B", "center": [0, 0, -1.5], "radius": 1}])
    _, h = cast(uni, [[0, 0, 0], [0, 0, 5]], [[0, 0, -1], [0, 0, -1]])
    assert h.t == pytest.approx([2.5, 4.0])
    assert h.ng[0].tolist() == pytest.approx([0, 0, -1])


def test_csg_half_space_dome() -> None:
    # Unit sphere ∩ {−y ≤ 0} (y ≥ 0): from below the flat base at y = 0 with the plane's
    # outward normal +n = (0, −1, 0); from above the sphere's top; along a line parallel to
    # the plane, d·n = 0: everything when inside (y = ½), nothing when outside (y = −½).
    doc = csg_doc({"op": "intersection", "a": "S", "b": "H"},
                  sphere=[{"name": "S", "center": [0, 0, 0], "radius": 1}],
                  plane=[{"name": "H", "normal": [0, -1, 0], "offset": 0}])
    _, h = cast(doc, [[0, -5, 0], [0, 5, 0], [5, 0.5, 0], [5, -0.5, 0]],
                [[0, 1, 0], [0, -1, 0], [-1, 0, 0], [-1, 0, 0]])
    assert h.t[:3] == pytest.approx([5.0, 4.0, 5 - math.sqrt(0.75)])
    assert h.ng[0].tolist() == pytest.approx([0, -1, 0])
    assert h.ng[1].tolist() == pytest.approx([0, 1, 0])
    assert h.sid[3] == -1
    # The planes used as operands are not drawn: the ray from below sees nothing but the base.


def test_csg_nested_difference_parity() -> None:
    # A − (B − C), all spheres on the z axis: A r 2 at 0; B r 1 and C r ½ at z = 2. From
    # (0, 0, 2) along −z: A = [0, 4], B − C = [−1, −½] ∪ [½, 1], so A − (B − C) = [0, ½] ∪ [1, 4]:
    # the first end with t > 0 is t = ½, C's surface at z = 1.5, twice on a b side: its own
    # outward normal (0, 0, −1), not negated.
    doc = csg_doc({"name": "shell", "op": "difference", "a": "B", "b": "C"},
                  {"op": "difference", "a": "A", "b": "shell"},
                  sphere=[{"name": "A", "center": [0, 0, 0], "radius": 2},
                          {"name": "B", "center": [0, 0, 2], "radius": 1},
                          {"name": "C", "center": [0, 0, 2], "radius": 0.5, "color": "#0000ff"}])
    objs, h = cast(doc, [[0, 0, 2]], [[0, 0, -1]])
    assert h.t[0] == pytest.approx(0.5)
    assert h.ng[0].tolist() == pytest.approx([0, 0, -1])
    assert objs.color[h.sid[0]].tolist() == [0.0, 0.0, 1.0]


def test_csg_material_outermost_node_wins_and_replaces_whole() -> None:
    # Inner node sets a colour, outer node names a material: the outer one wins and replaces
    # the leaf's material whole (the leaf's own reflect 0.7 is gone, m's defaults remain).
    doc = csg_doc({"name": "inner", "op": "union", "a": "A", "b": "B", "color": "#ff0000"},
                  {"op": "union", "a": "inner", "b": "C", "material": "m"},
                  material=[{"name": "m", "color": "#00ff00", "specular": 0.5}],
                  sphere=[{"name": "A", "center": [0, 0, 0], "radius": 1, "reflect": 0.7},
                          {"name": "B", "center": [3, 0, 0], "radius": 1},
                          {"name": "C", "center": [-3, 0, 0], "radius": 1, "color": "#0000ff"}])
    objs, h = cast(doc, [[0, 0, 5], [-3, 0, 5]], [[0, 0, -1], [0, 0, -1]])
    for i in range(2):
        assert objs.color[h.sid[i]].tolist() == [0.0, 1.0, 0.0]
        assert objs.kr[h.sid[i]] == 0.0 and objs.ks[h.sid[i]] == 0.5
    # Without node materials each leaf keeps its own.
    for t in doc["csg"]:
        t.pop("color", None)
        t.pop("material", None)
    objs, h = cast(doc, [[0, 0, 5], [-3, 0, 5]], [[0, 0, -1], [0, 0, -1]])
    assert objs.kr[h.sid[0]] == 0.7
    assert objs.color[h.sid[1]].tolist() == [0.0, 0.0, 1.0]


def test_snell_into_and_out_of_a_sphere() -> None:
    # Glass ball (η = 1.5), ray parallel to −z at height ½: incidence sin θi = ½ at the entry
    # point; the transmitted ray has sin θt = ½/1.5 on the far side of the normal, unit length;
    # leaving through the far side it comes out again at θi (the sphere's symmetry).
    doc = scene_with(sphere=[{"center": [0, 0, 0], "radius": 1, "transparency": 1.0,
                              "diffuse": 0.0, "ior": 1.5}])
    objs = _Objects(load_scene(doc))
    o = np.array([[0.0, 0.5, 5.0]])
    d = np.array([[0.0, 0.0, -1.0]])
    h = objs.hit(o, d)
    p = o + h.t[:, None] * d
    n = h.ng  # facing = geometric here (d·n < 0: entering)
    to, td, tir = transmit(objs, h, d, n, p, 1e-9)
    assert not tir[0]
    assert np.linalg.norm(td[0]) == pytest.approx(1.0)
    sin_t = np.linalg.norm(np.cross(td[0], n[0]))
    assert sin_t == pytest.approx(0.5 / 1.5)
    assert td[0] @ n[0] < 0                      # into the ball
    assert td[0][1] < 0                          # bent towards the normal (down)
    h2 = objs.hit(to, td)
    p2 = to + h2.t[:, None] * td
    n2 = -h2.ng                                  # facing: the outward normal points along d
    assert td[0] @ h2.ng[0] > 0                  # leaving
    _, td2, tir2 = transmit(objs, h2, td, n2, p2, 1e-9)
    assert not tir2[0]
    assert np.linalg.norm(np.cross(td2[0], h2.ng[0])) == pytest.approx(0.5)


def test_total_internal_reflection_joins_the_reflection() -> None:
    # Camera inside a glass ball (radius 2) at (0, 1.8, 0) looking along −z: the ray meets the
    # surface at sin θ = 0.9 > 1/1.5, k = 1 − 2.25·(1 − c²) < 0: TIR. Every later bounce inside
    # a sphere has the same angle, so transparency kt acts exactly like reflect kt.
    base = {
        "render": {"width": 1, "height": 1, "ambient": 1.0, "max_bounces": 3, "shadows": False},
        "camera": {"position": [0.0, 1.8, 0.0], "look_at": [0.0, 1.8, -1.0]},
        "background": {"color": "#ffffff"},
    }
    ball = {"center": [0, 0, 0], "radius": 2, "checker": ["#ff0000", "#0000ff"],
            "checker_size": 0.7}
    glass = render({**base, "sphere": [{**ball, "transparency": 0.6, "ior": 1.5}]})
    mirror = render({**base, "sphere": [{**ball, "reflect": 0.6}]})
    assert glass.tolist() == mirror.tolist()
    objs = _Objects(load_scene({**base, "sphere": [{**ball, "transparency": 0.6}]}))
    o, d = np.array([[0.0, 1.8, 0.0]]), np.array([[0.0, 0.0, -1.0]])
    h = objs.hit(o, d)
    p = o + h.t[:, None] * d
    _, _, tir = transmit(objs, h, d, -h.ng, p, 0.01)
    assert tir[0]
    # With ior 1 there is no TIR and the ray leaves to the white background.
    air = render({**base, "sphere": [{**ball, "transparency": 0.6, "ior": 1.0}]})
    assert air.tolist() != mirror.tolist()


def test_flat_slab_shifts_a_ray_sideways() -> None:
    # A glass slab 1 thick (z in [−½, ½]): a ray at θ = 30° leaves parallel to itself,
    # displaced by thickness·sin(θ − θt)/cos θt along the perpendicular.
    eta = 1.5
    doc = scene_with(box=[{"center": [0, 0, 0], "size": [20, 20, 1], "transparency": 1.0,
                           "ior": eta}])
    objs = _Objects(load_scene(doc))
    th = math.radians(30)
    d = np.array([[math.sin(th), 0.0, -math.cos(th)]])
    o = np.array([[0.0, 0.0, 5.0]])
    bias = 1e-9
    h = objs.hit(o, d)
    p_in = o + h.t[:, None] * d
    to, td, _ = transmit(objs, h, d, h.ng, p_in, bias)
    h2 = objs.hit(to, td)
    p_out = to + h2.t[:, None] * td
    _, td2, _ = transmit(objs, h2, td, -h2.ng, p_out, bias)
    assert td2[0].tolist() == pytest.approx(d[0].tolist(), abs=1e-12)
    assert p_out[0][2] == pytest.approx(-0.5)
    tht = math.asin(math.sin(th) / eta)
    straight = p_in[0] + (1.0 / math.cos(th)) * d[0]  # where it would leave unbent
    off = p_out[0] - straight
    perp = off - (off @ d[0]) * d[0]
    assert np.linalg.norm(perp) == pytest.approx(math.sin(th - tht) / math.cos(tht), abs=1e-6)


def test_thin_pane_is_straight_through() -> None:
    # A fully transparent double-sided triangle (kt = 1, kr = 0) adds (1 − kt)·L = 0 and
    # passes the ray on unbent: the picture equals the one without it (gradient background).
    base = {
        "render": {"width": 8, "height": 8, "max_bounces": 1, "ambient": 0.5},
        "camera": {"position": [0.0, 0.0, 0.0], "look_at": [0.0, 0.3, -1.0]},
        "background": {"horizon": "#204060", "zenith": "#f0e0a0"},
    }
    pane = {"vertices": [[-9, -9, -2], [9, -9, -2], [0, 9, -2]], "transparency": 1.0,
            "color": "#ff0000"}
    assert render({**base, "triangle": [pane]}).tolist() == render(base).tolist()
    # A glass ball of ior 1 (two solid surfaces) is invisible too, given the bounces.
    ball = {"center": [0, 0.3, -3], "radius": 1, "transparency": 1.0, "ior": 1.0}
    base["render"]["max_bounces"] = 2
    assert render({**base, "sphere": [ball]}).tolist() == render(base).tolist()
    base["render"]["max_bounces"] = 1  # the second surface is then opaque (kt = 0 at the last)
    assert render({**base, "sphere": [ball]}).tolist() != render(base).tolist()


def lit_floor(**objects: object) -> dict:
    return {
        "render": {"width": 1, "height": 1, "ambient": 0.2, "max_bounces": 0},
        "camera": {"position": [0.0, 1.0, 3.0], "look_at": [0.0, 0.0, 0.0]},
        "light": [{"position": [0.0, 5.0, 0.0]}],
        "plane": [{"normal": [0.0, 1.0, 0.0], "color": "#c0c0c0"}],
        **objects,
    }


def pane_at(y: float, kt: float) -> dict:
    return {"vertices": [[-1, y, -1], [1, y, -1], [0, y, 1]], "transparency": kt}


def test_shadow_through_glass_multiplies_kt_per_surface() -> None:
    # The floor point under the light: L = 0.2·c + vis·c·(n·l = 1).
    c = dec("c0")
    want = {v: [enc(0.2 * c + v * c)] * 3 for v in (1.0, 0.6, 0.36, 0.25, 0.0)}
    assert render(lit_floor())[0, 0].tolist() == want[1.0]
    assert render(lit_floor(triangle=[pane_at(1, 0.6)]))[0, 0].tolist() == want[0.6]
    two = lit_floor(triangle=[pane_at(1, 0.6), pane_at(2, 0.6)])
    assert render(two)[0, 0].tolist() == want[0.36]
    ball = {"center": [0, 2.5, 0], "radius": 0.5, "transparency": 0.5}
    assert render(lit_floor(sphere=[ball]))[0, 0].tolist() == want[0.25]   # in and out
    assert render(lit_floor(sphere=[{**ball, "transparency": 0.0}]))[0, 0].tolist() == want[0.0]
    box = {"center": [0, 2.5, 0], "size": [1, 1, 1], "rotate": [10, 20, 30], "transparency": 0.5}
    assert render(lit_floor(box=[box]))[0, 0].tolist() == want[0.25]
    cyl = {"from": [-1, 2, 0.1], "to": [1, 3, -0.1], "radius": 0.3, "transparency": 0.6}
    assert render(lit_floor(cylinder=[cyl]))[0, 0].tolist() == want[0.36]
    beyond = {**ball, "center": [0, 7, 0]}                                   # past the light
    assert render(lit_floor(sphere=[beyond]))[0, 0].tolist() == want[1.0]
    # A one-sided pane facing up (n·l > 0 for the upward shadow ray) is not crossed.
    up = {**pane_at(1, 0.6), "double_sided": False,
          "vertices": [[-1, 1, -1], [0, 1, 1], [1, 1, -1]]}
    assert render(lit_floor(triangle=[up]))[0, 0].tolist() == want[1.0]
    # A glass csg lens crossed at each of its two interval ends, each with its leaf's kt.
    lens = lit_floor(
        sphere=[{"name": "A", "center": [0, 1.5, 0], "radius": 1, "transparency": 0.5},
                {"name": "B", "center": [0, 3.2, 0], "radius": 1, "transparency": 0.5}],
        csg=[{"op": "intersection", "a": "A", "b": "B"}])
    assert render(lens)[0, 0].tolist() == want[0.25]


def test_samples_are_the_mean_of_sub_pixel_renders() -> None:
    # samples = n² at W×H is, pixel by pixel, the mean of the n×n block of clamped colours of
    # the same scene at nW×nH with one sample: that image's pixel centres are exactly the
    # sub-pixel points (x + (i+½)/n, y + (j+½)/n). An over-bright light makes clamping matter.
    doc = {
        "render": {"width": 6, "height": 4, "max_bounces": 1},
        "camera": {"position": [0.0, 1.0, 4.0], "look_at": [0.0, 0.5, 0.0], "fov": 50},
        "background": {"horizon": "#102040", "zenith": "#80a0ff"},
        "light": [{"position": [2.0, 4.0, 3.0], "intensity": 3.0}],
        "plane": [{"normal": [0, 1, 0], "checker": ["#ffffff", "#202020"],
                   "checker_size": 0.3}],
        "sphere": [{"center": [0, 0.6, 0], "radius": 0.6, "specular": 2.0, "reflect": 0.3}],
    }
    for n in (2, 3):
        doc["render"]["samples"] = n * n
        sc = load_scene(doc)
        got = render_linear(sc, 6, 4)
        fine = render_linear(sc, 6 * n, 4 * n, samples=1)
        want = np.clip(fine, 0, 1).reshape(4, n, 6, n, 3).mean(axis=(1, 3))
        assert np.allclose(got, want, atol=1e-12, rtol=0)
        unclamped = fine.reshape(4, n, 6, n, 3).mean(axis=(1, 3))
        assert not np.allclose(np.clip(unclamped, 0, 1), want)  # the clamp is per sample
        assert render(sc).tolist() == [[[enc(v) for v in px] for px in row] for row in want]


def dither_by_hand(v8: int, bits: int, u: Fraction) -> int:
    """min(2^bits − 1, floor(v8·(2^bits − 1)/255 + u)) in exact rationals."""
    top = (1 << bits) - 1
    return min(top, math.floor(Fraction(v8 * top, 255) + u))


def test_dither_formula_exact_and_u_half_is_plain_rounding() -> None:
    bayer = [[0, 8, 2, 10], [12, 4, 14, 6], [3, 11, 1, 9], [15, 7, 13, 5]]
    # Every 8-bit value at each of the 16 positions: a 4×4 tile per value, (x, y) = (col, row).
    vals = np.arange(256)
    img = np.zeros((4, 4 * 256, 3), dtype=np.uint8)
    for k in range(3):
        img[:, :, k] = np.repeat(vals, 4)[None, :]
    got = rgb565_dither(img)
    for y in range(4):
        for x in range(4 * 256):
            v = x // 4
            u = Fraction(2 * bayer[y % 4][x % 4] + 1, 32)
            want = [dither_by_hand(v, 5, u), dither_by_hand(v, 6, u), dither_by_hand(v, 5, u)]
            assert got[y, x].tolist() == want, (x, y)
    # u = ½ everywhere is the plain rounding r5 = (r8·31 + 127)/255 etc.
    plain = rgb565(img[:1, ::4])[0]
    for v in range(256):
        half = Fraction(1, 2)
        assert [dither_by_hand(v, 5, half), dither_by_hand(v, 6, half),
                dither_by_hand(v, 5, half)] == plain[v].tolist()
    # The pattern repeats every 4 pixels and the image's y counts from the top row.
    big = np.full((9, 9, 3), 100, dtype=np.uint8)
    d = rgb565_dither(big)
    assert np.array_equal(d[:4, :4], d[4:8, 4:8]) and np.array_equal(d[0], d[8])
    assert d[0, 0, 1] == dither_by_hand(100, 6, Fraction(1, 32))


def test_render_rgb565_follows_the_scene_dither() -> None:
    doc = {"render": {"width": 8, "height": 8, "dither": True},
           "camera": {"position": [0.0, 0.0, 0.0], "look_at": [0.0, 1.0, -1.0]},
           "background": {"horizon": "#000000", "zenith": "#ffffff"}}
    img = render(doc)
    assert np.array_equal(render_rgb565(doc), rgb565_dither(img))
    assert np.array_equal(render_rgb565(doc, dither=False), rgb565(img))
    assert not np.array_equal(rgb565_dither(img), rgb565(img))


@pytest.mark.parametrize(
    "extra,where",
    [
        ({"csg": [{"op": "union", "a": "A", "b": "nope"}]}, "csg[0].b"),
        ({"csg": [{"op": "union", "a": "A", "b": "B"}, {"op": "union", "a": "A", "b": "B"}]},
         "csg[1].a"),
        ({"csg": [{"op": "xor", "a": "A", "b": "B"}]}, "csg[0].op"),
        ({"csg": [{"op": "union", "a": "A", "b": "T"}]}, "csg[0].b"),
        ({"csg": [{"name": "p", "op": "union", "a": "A", "b": "q"},
                  {"name": "q", "op": "union", "a": "B", "b": "p"}]}, "cycle"),
        ({"csg": [{"name": "A", "op": "union", "a": "A", "b": "B"}]}, "csg[0].name"),
        ({"render": {"samples": 3}}, "render.samples"),
        ({"box": [{"center": [0, 0, 0], "size": [1, 0, 1]}]}, "box[0].size"),
        ({"box": [{"center": [0, 0, 0], "size": [1, 1]}]}, "box[0].size"),
        ({"cylinder": [{"from": [0, 0, 0], "to": [0, 0, 0], "radius": 1}]}, "cylinder[0].to"),
        ({"cylinder": [{"from": [0, 0, 0], "to": [0, 1, 0], "radius": 0}]},
         "cylinder[0].radius"),
        ({"material": [{"name": "g", "ior": 3.5}]}, "material[0].ior"),
    ],
)
def test_reference_rejects_bad_new_scenes(extra: dict, where: str) -> None:
    doc = scene_with(sphere=[{"name": "A", "center": [0, 0, 0], "radius": 1},
                             {"name": "B", "center": [1, 0, 0], "radius": 1}],
                     triangle=[{"name": "T", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}])
    for k, v in extra.items():
        doc[k] = v
    with pytest.raises(SceneError, match=re.escape(where)):
        load_scene(doc)


def _inside(leaf_doc: tuple[str, dict], p: np.ndarray) -> np.ndarray:
    """Point membership of a leaf, straight from its definition (not from intervals)."""
    kind, t = leaf_doc
    if kind == "sphere":
        return np.linalg.norm(p - t["center"], axis=-1) <= t["radius"]
    if kind == "box":
        axes = rotation(*t["rotate"]).T
        q = (p - np.array(t["center"])) @ axes.T
        return np.all(np.abs(q) <= np.array(t["size"]) / 2, axis=-1)
    if kind == "cylinder":
        a, b = np.array(t["from"], float), np.array(t["to"], float)
        w = (b - a) / np.linalg.norm(b - a)
        q = p - a
        along = q @ w
        radial = np.linalg.norm(q - along[..., None] * w, axis=-1)
        return (along >= 0) & (along <= np.linalg.norm(b - a)) & (radial <= t["radius"])
    n = np.array(t["normal"], float)
    return p @ n <= t["offset"]


def _evaluate(formula: tuple | int, masks: list[np.ndarray]) -> np.ndarray:
    if isinstance(formula, int):
        return masks[formula]
    op, a, b = formula
    x, y = _evaluate(a, masks), _evaluate(b, masks)
    return x | y if op == "union" else (x & y if op == "intersection" else x & ~y)


def test_csg_intervals_agree_with_point_membership() -> None:
    # Random trees of 2-4 leaves: along random lines, a point is inside the tree's
    # intervals exactly when the Boolean formula of the leaves' own inside tests holds
    # (away from the ends); the first hit's normal points out of the combined solid.
    from reference.render import _Csg

    rng = np.random.default_rng(7)
    ops = ["union", "intersection", "difference"]
    for trial in range(40):
        leaves = []
        for k in range(int(rng.integers(2, 5))):
            kind = ["sphere", "box", "cylinder", "plane"][int(rng.integers(0, 4))]
            c = rng.uniform(-0.6, 0.6, 3).tolist()
            if kind == "sphere":
                t = {"center": c, "radius": float(rng.uniform(0.4, 1.0))}
            elif kind == "box":
                t = {"center": c, "size": rng.uniform(0.4, 1.5, 3).tolist(),
                     "rotate": rng.uniform(-90, 90, 3).tolist()}
            elif kind == "cylinder":
                a = (np.array(c) + rng.uniform(-0.8, 0.8, 3)).tolist()
                t = {"from": a, "to": (np.array(c) + rng.uniform(-0.8, 0.8, 3)).tolist(),
                     "radius": float(rng.uniform(0.2, 0.6))}
            else:
                n = rng.normal(size=3)
                n /= np.linalg.norm(n)
                t = {"normal": n.tolist(), "offset": float(n @ np.array(c))}
            leaves.append((kind, {"name": f"L{k}", **t}))
        names = [t["name"] for _, t in leaves]
        o1, o2, o3 = (ops[int(rng.integers(0, 3))] for _ in range(3))
        if len(leaves) == 2:
            csg = [{"op": o1, "a": names[0], "b": names[1]}]
            formula: tuple | int = (o1, 0, 1)
        elif len(leaves) == 3:
            csg = [{"name": "n0", "op": o1, "a": names[0], "b": names[1]},
                   {"op": o2, "a": names[2], "b": "n0"}]
            formula = (o2, 2, (o1, 0, 1))
        else:
            csg = [{"name": "n0", "op": o1, "a": names[0], "b": names[1]},
                   {"name": "n1", "op": o2, "a": names[2], "b": names[3]},
                   {"op": o3, "a": "n0", "b": "n1"}]
            formula = (o3, (o1, 0, 1), (o2, 2, 3))
        doc = scene_with(csg=csg)
        for kind, t in leaves:
            doc.setdefault(kind, []).append(t)
        sc = load_scene(doc)
        tree = _Csg(sc.csgs[0], 0)
        n_rays = 64
        o = rng.uniform(-3, 3, (n_rays, 3))
        d = rng.normal(size=(n_rays, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        iv = tree.intervals(o, d)
        ts = np.linspace(-6, 6, 1201)
        pts = o[:, None, :] + ts[None, :, None] * d[:, None, :]
        want = _evaluate(formula, [_inside(leaf, pts) for leaf in leaves])
        ends = np.where(iv.valid[:, :, None], iv.t, np.nan)
        got = np.zeros_like(want)
        near_end = np.zeros_like(want)
        for k in range(ends.shape[1]):
            lo, hi = ends[:, k, 0:1], ends[:, k, 1:2]
            got |= (ts[None, :] >= lo) & (ts[None, :] <= hi)
            near_end |= (np.abs(ts[None, :] - lo) < 1e-6) | (np.abs(ts[None, :] - hi) < 1e-6)
        # Points within 1e-6 of an interval end are not judged (rounding).
        assert np.array_equal(got[~near_end], want[~near_end]), f"trial {trial}: {csg}"
        # Sorted, disjoint, positive length.
        assert np.all(np.where(iv.valid, iv.t[:, :, 1] > iv.t[:, :, 0], True))
        both = iv.valid[:, 1:]
        assert np.all(iv.t[:, 1:, 0][both] > iv.t[:, :-1, 1][both])
        # Normals: at an interval's start the ray enters (d·n ≤ 0), at its end it leaves.
        fin = iv.valid[:, :, None] & np.isfinite(iv.t)
        dn = np.einsum("nkej,nj->nke", iv.n, d)
        assert np.all(dn[..., 0][fin[..., 0]] <= 1e-9), f"trial {trial}: entering normal"
        assert np.all(dn[..., 1][fin[..., 1]] >= -1e-9), f"trial {trial}: leaving normal"
