"""Accuracy of [[mesh]]: the fixed-point simulator against the double-precision
reference (tests/reference) on mesh scenes, and images that must not change.

Every scene and model is generated here into a temporary directory (the
knot by tools/gen_models.py, the others by tests/mesh_helpers.py):

- knot_smooth, knot_flat: tools/gen_models.py's trefoil knot (3,072 faces),
  shaded smooth and flat, on a checker floor with its shadows;
- sheet_one, sheet_two: an open wavy heightfield sheet (1,800 faces) across
  the eye line, seen from above in its troughs and from below under its
  crests: one-sided the crests' undersides vanish, two-sided they show;
- glass: a transparent icosphere (1,280 faces) over a checker floor with a
  red ball behind it; its shadow is kt per face crossed;
- mirror: a smooth mirror icosphere among coloured objects in a room of
  four walls, 3 bounces;
- mirror_mm: the mirror scene with every length times 1000 (the same
  picture);
- stl: a torus written as binary STL (smooth) and an octahedron written as
  ASCII STL (flat);
- mesh: scenes/mesh.toml itself.

The bar (above test_accuracy.py's 40 dB / 99 %): PSNR >= 45 dB on RGB888
and >= 99.5 % of pixels within 8/255 on every channel, at 240x240 (and the
smooth knot at 320x200 too). The layouts keep primary rays off the core's
known far-plane limit (a test checks it), so what is left is precision at
silhouettes and checker edges. The mm twin must also match the metre
scene's simulator image to 45 dB. Identity: --no-cull, and the simulator
built with -DSR_MESH_BOXES=0 (every face of every mesh tested, sr_mesh.h),
give bit-identical images, and a closed mesh shows no background through
itself (no ray slips between two faces that share an edge). Figures are printed
(pytest -s); on a failure a side-by-side diff is saved under
build/accuracy/.
"""
from __future__ import annotations

import math
import resource
import struct
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from blob_parse import parse
from helpers import BUILD, SCENES_DIR, sim_variant
from mesh_helpers import icosphere, knot, obj_text, torus, wavy_sheet
from reference import load_scene as ref_load_scene
from reference import render
from reference.explain import classify, describe
from reference.harness import TOL_8BIT, Comparison, compare, diff_image, run_sim
from reference.render import primary_rays
from scanray.blob import compile_scene
from scanray.scene import load_scene

pytestmark = [pytest.mark.slow, pytest.mark.accuracy]

#: the mesh bar: above the whole-scene bar of test_accuracy.py
PSNR_MIN_DB = 45.0
WITHIN_MIN = 0.995
SIZE = 240
#: the size of the renders compared with the SR_MESH_BOXES=0 simulator
#: (about 30 times slower on meshes)
BOXES_SIZE = 120


def _v(p: list[float], s: float) -> str:
    """A point or length list in TOML, every coordinate times s."""
    return "[" + ", ".join(repr(round(c * s, 9)) for c in p) + "]"


def _n(x: float, s: float) -> str:
    return repr(round(x * s, 9))


def _floor(s: float, size: float = 0.8, extra: str = "") -> str:
    return (f'[[plane]]\nnormal = [0, 1, 0]\npoint = [0, 0, 0]\n'
            f'checker = ["#e8e4dc", "#4a4f58"]\nchecker_size = {_n(size, s)}\n{extra}\n')


def _walls(s: float) -> str:
    """Four plain walls around the mirror scene: every reflected ray that
    leaves near the horizontal meets one within the core's range (an open
    floor's far hits, at its horizon, are past it: render-spec, "Far plane
    hits")."""
    out = []
    for normal, offset, color in (([0, 0, 1], -4.5, "#c8b8a0"), ([1, 0, 0], -4.0, "#a0b8c8"),
                                  ([-1, 0, 0], -4.0, "#b8c8a0"), ([0, 0, -1], -9.0, "#c0a8b8")):
        out.append(f'[[plane]]\nnormal = {normal}\noffset = {_n(offset, s)}\n'
                   f'color = "{color}"\ndiffuse = 0.7\n')
    return "\n".join(out)


def _knot_scene(smooth: bool, s: float = 1.0) -> str:
    return f"""# the trefoil knot, {'smooth' if smooth else 'flat'}
[render]
max_bounces = 1
shadows = true
ambient = 0.12

[camera]
position = {_v([0.5, 2.3, 6.6], s)}
look_at = {_v([0.0, 1.26, 0.0], s)}
fov = 48

[background]
horizon = "#dde6ee"
zenith = "#5a7ca8"

[[light]]
position = {_v([-4.0, 7.0, 5.0], s)}
intensity = 0.8

[[light]]
position = {_v([5.0, 4.0, 2.0], s)}
color = "#ffd8b0"
intensity = 0.4

{_floor(s)}
[[mesh]]
file = "knot.obj"
position = {_v([0.0, 1.55, 0.0], s)}
scale = {_n(0.42, s)}
rotate = [15, 25, 0]
smooth = {'true' if smooth else 'false'}
color = "#3a8fc8"
diffuse = 0.8
specular = 0.5
shininess = 40
"""


def _sheet_scene(double_sided: bool, s: float = 1.0) -> str:
    return f"""# an open wavy sheet across the eye line, {'two' if double_sided else 'one'}-sided
[render]
max_bounces = 1
shadows = true
ambient = 0.15

[camera]
position = {_v([0.3, 1.2, 4.6], s)}
look_at = {_v([0.0, 0.955, 0.0], s)}
fov = 55

[background]
horizon = "#e6e0d0"
zenith = "#7090b8"

[[light]]
position = {_v([-3.0, 6.0, 4.0], s)}
intensity = 0.75

[[light]]
position = {_v([3.0, -0.5, 5.0], s)}
color = "#c0d0ff"
intensity = 0.35

{_floor(s, 0.6)}
[[mesh]]
file = "sheet.obj"
position = {_v([0.0, 1.15, 0.0], s)}
scale = {_n(1.0, s)}
rotate = [0, 20, 0]
double_sided = {'true' if double_sided else 'false'}
smooth = true
color = "#d0a040"
specular = 0.3
shininess = 24
"""


def _glass_scene(s: float = 1.0) -> str:
    return f"""# a transparent faceted icosphere over a checker floor, a red ball behind it
[render]
max_bounces = 2
shadows = true
ambient = 0.15

[camera]
position = {_v([0.4, 2.0, 5.2], s)}
look_at = {_v([0.0, 0.9, 0.0], s)}
fov = 50

[background]
horizon = "#dfe8f0"
zenith = "#6d8fb5"

[[light]]
position = {_v([-2.5, 6.0, 3.0], s)}
intensity = 0.9

{_floor(s, 0.5)}
[[sphere]]
center = {_v([0.9, 0.6, -2.2], s)}
radius = {_n(0.6, s)}
color = "#d03020"
specular = 0.4
shininess = 30

[[mesh]]
file = "ico3.obj"
position = {_v([0.0, 1.05, 0.0], s)}
scale = {_n(1.0, s)}
rotate = [10, 30, 0]
color = "#60c0ff"
transparency = 0.6
ior = 1.5
specular = 0.6
shininess = 60
"""


def _mirror_scene(s: float = 1.0) -> str:
    return f"""# a smooth mirror icosphere among coloured objects
[render]
max_bounces = 3
shadows = true
ambient = 0.12

[camera]
position = {_v([0.0, 1.6, 5.5], s)}
look_at = {_v([0.0, 1.0, 0.0], s)}
fov = 50

[background]
horizon = "#e0e8f0"
zenith = "#4060a0"

[[light]]
position = {_v([-3.0, 6.0, 5.0], s)}
intensity = 0.85

[[light]]
position = {_v([3.4, 3.0, -2.0], s)}
color = "#ffe0c0"
intensity = 0.4

{_floor(s, 0.7)}
{_walls(s)}
[[mesh]]
file = "ico3.obj"
position = {_v([0.0, 1.1, 0.0], s)}
scale = {_n(1.1, s)}
smooth = true
color = "#ffffff"
diffuse = 0.15
specular = 0.5
shininess = 90
reflect = 0.8

[[sphere]]
center = {_v([-1.9, 0.55, 1.0], s)}
radius = {_n(0.55, s)}
color = "#e04030"
specular = 0.3

[[sphere]]
center = {_v([1.7, 0.4, 1.6], s)}
radius = {_n(0.4, s)}
color = "#30b050"
specular = 0.3

[[box]]
center = {_v([1.4, 0.5, -1.6], s)}
size = {_v([1.0, 1.0, 1.0], s)}
rotate = [0, 30, 0]
color = "#3050d0"

[[sphere]]
center = {_v([-0.9, 0.3, -2.2], s)}
radius = {_n(0.3, s)}
color = "#e0c020"
"""


def _stl_scene(s: float = 1.0) -> str:
    return f"""# a torus read from binary STL (smooth) and an octahedron from ASCII STL
[render]
max_bounces = 1
shadows = true
ambient = 0.12

[camera]
position = {_v([0.0, 2.4, 5.6], s)}
look_at = {_v([0.0, 0.826, 0.0], s)}
fov = 50

[background]
horizon = "#dde6ee"
zenith = "#5a7ca8"

[[light]]
position = {_v([-4.0, 7.0, 4.0], s)}
intensity = 0.9

{_floor(s)}
[[mesh]]
file = "torus.stl"
position = {_v([-0.5, 1.0, 0.0], s)}
scale = {_n(1.0, s)}
rotate = [60, 0, 25]
smooth = true
color = "#d8a030"
specular = 0.5
shininess = 50

[[mesh]]
file = "octa.stl"
position = {_v([1.6, 0.0, 0.8], s)}
scale = {_n(0.6, s)}
rotate = [0, 20, 0]
color = "#40a0a0"
specular = 0.3
"""


def _ascii_stl(tris: list[list[list[float]]]) -> str:
    out = ["solid octa"]
    for t in tris:
        out += ["  facet normal 0 0 0", "    outer loop"]
        out += [f"      vertex {x!r} {y!r} {z!r}" for x, y, z in t]
        out += ["    endloop", "  endfacet"]
    return "\n".join(out + ["endsolid octa"]) + "\n"


def _binary_stl(tris: np.ndarray) -> bytes:
    out = bytearray(b"scanray test torus".ljust(80, b" "))
    out += struct.pack("<I", len(tris))
    for t in tris:
        out += struct.pack("<12fH", 0.0, 0.0, 0.0, *t.reshape(-1).tolist(), 0)
    return bytes(out)


def write_models(d: Path) -> None:
    """Every model the scenes use, into d."""
    d.mkdir(parents=True, exist_ok=True)
    (d / "knot.obj").write_text(obj_text(*knot()))
    (d / "ico3.obj").write_text(obj_text(*icosphere(3)))
    (d / "sheet.obj").write_text(obj_text(*wavy_sheet(30, 1.6, 0.5)))
    tv, tf = torus(0.9, 0.32, 48, 20)
    (d / "torus.stl").write_bytes(_binary_stl(np.array(tv)[np.array(tf)]))
    # an octahedron standing on a vertex at the file's origin, faces outwards
    ov = [[0, 0, 0], [1, 1, 0], [0, 1, 1], [-1, 1, 0], [0, 1, -1], [0, 2, 0]]
    of = [[0, 2, 1], [0, 3, 2], [0, 4, 3], [0, 1, 4], [5, 1, 2], [5, 2, 3], [5, 3, 4],
          [5, 4, 1]]
    (d / "octa.stl").write_text(_ascii_stl([[ov[i] for i in f] for f in of]))


#: name -> scene text, each at 240x240 against the reference
SCENE_TEXTS: dict[str, Callable[[], str]] = {
    "knot_smooth": lambda: _knot_scene(True),
    "knot_flat": lambda: _knot_scene(False),
    "sheet_one": lambda: _sheet_scene(False),
    "sheet_two": lambda: _sheet_scene(True),
    "glass": _glass_scene,
    "mirror": _mirror_scene,
    "mirror_mm": lambda: _mirror_scene(1000.0),
    "stl": _stl_scene,
}
NAMES = [*SCENE_TEXTS, "mesh"]
#: the scenes also rendered by the SR_MESH_BOXES=0 simulator
BOXES_NAMES = NAMES


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("mesh_accuracy")
    write_models(d)
    for name, text in SCENE_TEXTS.items():
        (d / f"{name}.toml").write_text(text())
    return d


def scene_path(work: Path, name: str) -> Path:
    return SCENES_DIR / "mesh.toml" if name == "mesh" else work / f"{name}.toml"


#: the frames each scene is rendered at here
FRAMES = {name: [(SIZE, SIZE), (BOXES_SIZE, BOXES_SIZE)] for name in SCENE_TEXTS}
FRAMES["knot_smooth"].append((320, 200))


def blob_path(work: Path, name: str) -> Path:
    out = work / f"{name}.srb"
    if not out.exists():
        out.write_bytes(compile_scene(load_scene(scene_path(work, name))).blob)
    return out


_images: dict[tuple, np.ndarray] = {}


def sim_image(sim: Path, work: Path, name: str, w: int = SIZE, h: int = SIZE,
              *extra: str) -> np.ndarray:
    key = (str(sim), name, w, h, extra)
    if key not in _images:
        tag = "_".join([sim.parent.parent.name, str(w), str(h), *(e.strip("-") for e in extra)])
        img = run_sim(blob_path(work, name), work / f"{name}_{tag}.png", w, h, *extra, sim=sim)
        assert img.shape == (h, w, 3)
        _images[key] = img
    return _images[key]


def ref_image(work: Path, name: str, w: int = SIZE, h: int = SIZE) -> np.ndarray:
    key = ("reference", name, w, h)
    if key not in _images:
        _images[key] = render(scene_path(work, name), w, h)
    return _images[key]


def save_diff(name: str, a: np.ndarray, b: np.ndarray) -> Path:
    out = BUILD / "accuracy"
    out.mkdir(parents=True, exist_ok=True)
    return diff_image(a, b, out / f"diff_mesh_{name}.png")


def meets(c: Comparison) -> bool:
    return c.psnr >= PSNR_MIN_DB and c.within >= WITHIN_MIN


def figures(c: Comparison) -> str:
    ps = "inf" if math.isinf(c.psnr) else f"{c.psnr:.2f}"
    return (f"PSNR {ps} dB (need >= {PSNR_MIN_DB}), {100 * c.within:.3f}% within "
            f"{TOL_8BIT}/255 (need >= {100 * WITHIN_MIN}), max err {c.max_err}, "
            f"{c.bad_pixels} bad px")


def check_against_reference(work: Path, name: str, got: np.ndarray, want: np.ndarray,
                            label: str) -> None:
    c = compare(got, want)
    print(f"\nmesh accuracy {label:22s} {c.line()}")
    if not meets(c):
        path = save_diff(label, got, want)
        where = describe(classify(ref_load_scene(scene_path(work, name)), got, want))
        pytest.fail(f"{label}: {figures(c)}; sim | reference | diff: {path}; where: {where}")


# ---- against the reference


def test_scenes_show_what_they_are_for(work: Path) -> None:
    """Each scene really has the feature it is named for (the reference's view)."""
    sc = {n: ref_load_scene(scene_path(work, n)) for n in NAMES}
    for n in ("knot_smooth", "knot_flat"):
        (m,) = sc[n].meshes
        assert len(m.verts) == 3072
    assert sc["knot_smooth"].meshes[0].vnormals is not None
    assert sc["knot_flat"].meshes[0].vnormals is None
    assert not sc["sheet_one"].meshes[0].double_sided and sc["sheet_two"].meshes[0].double_sided
    assert sc["glass"].meshes[0].material.transparency == pytest.approx(0.6)
    assert sc["glass"].shadows
    assert sc["mirror"].meshes[0].material.reflect == pytest.approx(0.8)
    assert sc["mirror"].meshes[0].vnormals is not None and sc["mirror"].max_bounces >= 2
    a, b = sc["mirror_mm"], sc["mirror"]
    assert a.cam_pos == pytest.approx(1000 * b.cam_pos)
    assert a.meshes[0].verts == pytest.approx(1000 * b.meshes[0].verts)
    assert [r for _, r, _ in a.spheres] == pytest.approx([1000 * r for _, r, _ in b.spheres])
    assert [len(m.verts) for m in sc["stl"].meshes] == [1920, 8]


def test_no_primary_ray_meets_a_plane_past_the_cores_range(work: Path) -> None:
    """A fair layout: the scenes keep every plane hit of a primary ray within
    half the core's near range (t < 4096 scene units: render-spec, "Far
    plane hits"), at every frame they are rendered at. Past it the core
    places the hit at t = 24000 on purpose, a known limit that
    test_accuracy.py holds to exactly what it is; the rows next to an open
    floor's horizon would otherwise carry that limit into every figure here
    (the mirror scene has walls for its reflections' sake)."""
    for name, frames in FRAMES.items():
        sc = ref_load_scene(scene_path(work, name))
        scale = 2.0 ** parse(blob_path(work, name).read_bytes()).sections["render"][0][
            "scale_log2"]
        for w, h in frames:
            o, d = primary_rays(sc, w, h)
            near = np.full(len(d), np.inf)  # the nearest plane along each ray
            for n, k, _ in sc.planes:
                dn = d @ n
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (k - o @ n) / dn
                near = np.where((t > 0) & (t < near), t, near)
            far = near[np.isfinite(near)].max() * scale
            assert far < 2048, f"{name} at {w}x{h}: a plane hit at {far:.0f} scene units"


def test_one_sided_sheet_hides_its_underside(sim: Path, work: Path) -> None:
    """The sheet scenes differ where the camera sees the sheet from below, and
    that is a fair part of the frame (else they would test nothing)."""
    one = sim_image(sim, work, "sheet_one")
    two = sim_image(sim, work, "sheet_two")
    differ = np.any(one != two, axis=2).mean()
    assert 0.05 < differ < 0.6, f"{100 * differ:.1f}% of pixels differ"


@pytest.mark.parametrize("name", NAMES)
def test_mesh_scene_matches_reference(name: str, sim: Path, work: Path) -> None:
    check_against_reference(work, name, sim_image(sim, work, name), ref_image(work, name), name)


def test_knot_at_320x200(sim: Path, work: Path) -> None:
    """A non-square frame: the camera's aspect term on a mesh scene."""
    got = sim_image(sim, work, "knot_smooth", 320, 200)
    want = ref_image(work, "knot_smooth", 320, 200)
    assert got.shape == want.shape == (200, 320, 3)
    check_against_reference(work, "knot_smooth", got, want, "knot_smooth 320x200")


def test_millimetres_give_the_metres_picture(sim: Path, work: Path) -> None:
    mm = sim_image(sim, work, "mirror_mm")
    m = sim_image(sim, work, "mirror")
    c = compare(mm, m)
    print(f"\nmesh mirror mm vs m {c.line()}")
    if c.psnr < PSNR_MIN_DB:
        path = save_diff("mirror_mm_vs_m", mm, m)
        pytest.fail(f"mirror_mm vs mirror (simulator): {figures(c)}; mm | m | diff: {path}")


# ---- images that must not change


def _identical(name: str, a: np.ndarray, b: np.ndarray, what: str) -> None:
    if not np.array_equal(a, b):
        diff = np.any(a != b, axis=2)
        ys, xs = np.nonzero(diff)
        path = save_diff(f"{name}_{what.replace(' ', '_')}", a, b)
        pytest.fail(f"{name}: {int(diff.sum())} pixels differ with {what}, e.g. "
                    f"(x={xs[0]}, y={ys[0]}); default | {what} | diff: {path}")


@pytest.mark.parametrize("name", NAMES)
def test_culling_does_not_change_the_image(name: str, sim: Path, work: Path) -> None:
    _identical(name, sim_image(sim, work, name), sim_image(sim, work, name, SIZE, SIZE,
                                                           "--no-cull"), "--no-cull")


@pytest.fixture(scope="module")
def boxes_off_sim() -> Path:
    return sim_variant("meshboxes0", "-O2 -g -DSR_MESH_BOXES=0")


@pytest.mark.build
@pytest.mark.parametrize("name", BOXES_NAMES)
def test_the_tree_does_not_change_the_image(name: str, sim: Path, boxes_off_sim: Path,
                                            work: Path) -> None:
    """Every face tested (no box ever rejects a ray) gives the same pixels as
    the tree's walk: its boxes never lose a face, nor does the order in which
    leaves are visited change which of two faces at one t is kept."""
    a = sim_image(sim, work, name, BOXES_SIZE, BOXES_SIZE)
    b = sim_image(boxes_off_sim, work, name, BOXES_SIZE, BOXES_SIZE)
    _identical(name, a, b, "SR_MESH_BOXES=0")


def _cpu_seconds(cmd: list[str]) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)


def test_boxes_off_simulator_tests_every_face(sim: Path, boxes_off_sim: Path, work: Path) -> None:
    """The variant really walks every box (else the identity above proves
    nothing): on the knot it takes several times the CPU time (about 30
    times; 4 is asked, so a loaded machine cannot fail it)."""
    blob = blob_path(work, "knot_smooth")
    args = [str(blob), "-o", str(work / "cpu.png"), "--width", "120", "--height", "120"]
    fast = min(_cpu_seconds([str(sim), *args]) for _ in range(2))
    slow = _cpu_seconds([str(boxes_off_sim), *args])
    print(f"\nknot_smooth 120x120 CPU: {fast:.3f} s with the tree, {slow:.3f} s without")
    assert slow > 4 * fast, (fast, slow)


# ---- a known defect


def _holes_scene() -> str:
    return """# the knot one-sided against a flat magenta background: nothing else to see
[render]
max_bounces = 0
shadows = false
ambient = 0.3

[camera]
position = [0.5, 1.0, 9.0]
look_at = [0, 0, 0]
fov = 45

[background]
horizon = "#ff00ff"
zenith = "#ff00ff"

[[light]]
position = [-4, 7, 5]

[[mesh]]
file = "knot.obj"
double_sided = false
color = "#20c020"
"""


def test_closed_mesh_has_no_holes(sim: Path, work: Path) -> None:
    """The spec counts a face's edges as inside, so a ray through an edge that
    two faces of a closed mesh share hits one of them: no pixel inside the
    knot's outline (the reference's, one pixel in from every silhouette)
    may show the background. The face test's edge functions are exact on
    sheared vertices (sr_mesh.h), so two faces compute opposite values for
    the edge they share; the Moller-Trumbore form it replaced let 9 rays
    at 480x480 through (e.g. (269, 179), 5e-5 of an edge's length from the
    edge between faces 2071 and 2102)."""
    scene = work / "holes.toml"
    scene.write_text(_holes_scene())
    got = sim_image(sim, work, "holes", 480, 480)
    want = render(scene, 480, 480)
    bg = np.array([255, 0, 255])
    hit = np.any(want != bg, axis=2)
    inner = hit.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            inner &= np.roll(np.roll(hit, dy, 0), dx, 1)
    holes = inner & np.all(got == bg, axis=2)
    ys, xs = np.nonzero(holes)
    assert inner.sum() > 50000
    assert not holes.any(), (f"{int(holes.sum())} of {int(inner.sum())} pixels inside the "
                             f"knot show the background, e.g. (x, y) = "
                             f"{list(zip(xs.tolist(), ys.tolist(), strict=True))[:5]}")
