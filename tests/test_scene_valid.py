"""Valid scenes pass `scanray check`: the repository's and a few edge cases."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from helpers import SCENES_DIR, run_cli
from scene_texts import EDGE_SCENES

REPO_SCENES = sorted(SCENES_DIR.glob("*.toml")) + sorted(SCENES_DIR.glob("*.json"))


def run_check(path: Path) -> subprocess.CompletedProcess[str]:
    return run_cli("check", str(path), timeout=60)


@pytest.mark.parametrize("path", REPO_SCENES, ids=[p.name for p in REPO_SCENES])
def test_repo_scene_checks(path: Path) -> None:
    proc = run_check(path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{path}: ok\n")
    assert proc.stderr == ""


def test_repo_has_scenes() -> None:
    if not REPO_SCENES:
        pytest.skip("scenes/ has no scenes yet")
    assert (SCENES_DIR / "demo.toml") in REPO_SCENES


@pytest.mark.parametrize("name", sorted(EDGE_SCENES))
def test_edge_scene_checks(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    path.write_text(EDGE_SCENES[name])
    proc = run_check(path)
    assert proc.returncode == 0, proc.stderr
    assert f"{path}: ok" in proc.stdout


def test_summary_counts(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text("""
[render]
width = 64
height = 48
max_bounces = 3
shadows = false
[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]
[[light]]
position = [0, 5, 0]
[[light]]
position = [0, 5, 1]
[[sphere]]
center = [0, 0, 0]
radius = 1
color = "#ff0000"
[[sphere]]
center = [2, 0, 0]
radius = 1
[[plane]]
normal = [0, 1, 0]
[[triangle]]
vertices = [[0,0,0],[1,0,0],[0,1,0]]
""")
    out = run_check(path).stdout
    assert "64 x 48, max_bounces 3, shadows off" in out
    assert "2 spheres, 1 plane, 1 triangle" in out
    assert "lights     2" in out
    assert "materials  2 " in out  # red, and the default shared by three objects
    assert "scale      2^1 " in out


# ---------------------------------------------------------- issue 7: new keys

CAM = '[camera]\nposition = [0, 1, -5]\nlook_at = [0, 1, 0]\n'

NEW_KINDS = CAM + """
[[light]]
position = [0, 5, -5]
[[material]]
name = "glass"
transparency = 0.9
reflect = 0.1
ior = 1.5
[[sphere]]
name = "ball"
center = [0, 1, 0]
radius = 1
[[box]]
name = "cube"
center = [0, 1, 0]
size = [1.5, 1.5, 1.5]
rotate = [10, 20, 30]
[[box]]
center = [3, 1, 0]
size = [1, 2, 3]
[[cylinder]]
name = "rod"
from = [0, 0, 0]
to = [0, 2, 0]
radius = 0.25
[[plane]]
name = "cut"
normal = [0, 1, 0]
offset = 1.5
[[csg]]
name = "bite"
op = "difference"
a = "ball"
b = "cube"
[[csg]]
name = "dome"
op = "intersection"
a = "bite"
b = "cut"
material = "glass"
transparency = 0.5
[[csg]]
op = "union"
a = "dome"
b = "rod"
"""


def test_new_kinds_values_and_defaults() -> None:
    from scanray.scene import load_text

    s = load_text(NEW_KINDS)
    assert [b.name for b in s.boxes] == ["cube", None]
    assert s.boxes[0].rotate == (10.0, 20.0, 30.0) and s.boxes[1].rotate == (0.0, 0.0, 0.0)
    assert s.boxes[1].size == (1.0, 2.0, 3.0)
    cyl = s.cylinders[0]
    assert (cyl.a, cyl.b, cyl.radius, cyl.name) == ((0, 0, 0), (0, 2, 0), 0.25, "rod")
    bite, dome, top = s.csgs
    assert (bite.op, bite.a, bite.b, bite.material) == ("difference", "ball", "cube", None)
    assert top.material is None
    assert dome.material is not None
    assert (dome.material.reflect, dome.material.transparency, dome.material.ior) == \
        (0.1, 0.5, 1.5)  # the named glass, transparency overridden inline
    assert s.materials["glass"].transparency == 0.9
    assert s.spheres[0].material.transparency == 0.0 and s.spheres[0].material.ior == 1.5
    assert s.csg_roots() == (top,)
    assert s.csg_leaves(top) == ["ball", "cube", "cut", "rod"]
    assert s.operands() == {"ball", "cube", "cut", "bite", "dome", "rod"}
    assert s.render.samples == 1 and s.render.dither is False
    assert s.notes == ()


def test_render_samples_dither_bias_given() -> None:
    from scanray.scene import load_text

    for n in (1, 4, 9, 16):
        r = load_text(CAM + f"[render]\nsamples = {n}\ndither = true\n").render
        assert (r.samples, r.dither, r.bias) == (n, True, None)  # None: E/1000
    r = load_text(CAM + "[render]\nbias = 0.01\n").render
    assert r.bias == 0.01


def test_csg_forward_reference_and_sixteen_leaves() -> None:
    """Operands may be named later in the file; 16 leaves (the simulator's limit) pass."""
    from scanray.scene import MAX_CSG_LEAVES, load_text

    text = CAM
    for i in range(MAX_CSG_LEAVES - 1):
        a = "s0" if i == 0 else f"n{i - 1}"
        text += f'[[csg]]\nname = "n{i}"\nop = "union"\na = "{a}"\nb = "s{i + 1}"\n'
    text += "".join(f'[[sphere]]\nname = "s{i}"\ncenter = [{i}, 0, 0]\nradius = 0.5\n'
                    for i in range(MAX_CSG_LEAVES))
    s = load_text(text)
    (root,) = s.csg_roots()
    assert len(s.csg_leaves(root)) == MAX_CSG_LEAVES


def test_kr_kt_bounds_inclusive() -> None:
    from scanray.scene import load_text

    s = load_text(CAM + "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nreflect = 0.25\n"
                  "transparency = 0.75\nior = 3\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n"
                  "ior = 1\ntransparency = 1\n")
    assert s.spheres[0].material.ior == 3.0 and s.spheres[1].material.transparency == 1.0


def test_integral_float_is_an_integer() -> None:
    """`width = 240.0` (as JSON writers give it) is the integer 240."""
    from scanray.scene import load_text

    s = load_text('{"camera": {"position": [0, 0, -5], "look_at": [0, 0, 0]},'
                  ' "render": {"width": 240.0, "max_bounces": 2.0}}', fmt="json")
    assert s.render.width == 240 and isinstance(s.render.width, int)
    assert s.render.max_bounces == 2


def test_notes_no_lights_and_lonely_checker_size() -> None:
    from scanray.scene import load_text

    s = load_text(CAM + "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nchecker_size = 2\n")
    assert any(n.startswith("light:") and "no lights" in n for n in s.notes), s.notes
    assert any(n.startswith("sphere[0].checker_size:") and "without checker" in n
               for n in s.notes), s.notes
    s = load_text(CAM + "[[light]]\nposition = [0, 5, 0]\n[[sphere]]\ncenter = [0, 0, 0]\n"
                  'radius = 1\nchecker = ["#ffffff", "#000000"]\nchecker_size = 2\n')
    assert s.notes == ()


def test_named_material_over_one_is_noted_and_fixed_inline() -> None:
    """kr + kt is checked on each object's material after inline overrides: a named
    material over 1 is valid when every user lowers one, and gets a note."""
    from scanray.scene import load_text

    s = load_text(CAM + '[[light]]\nposition = [0, 5, 0]\n[[material]]\nname = "m"\n'
                  "reflect = 0.7\ntransparency = 0.7\n[[sphere]]\ncenter = [0, 0, 0]\n"
                  'radius = 1\nmaterial = "m"\nreflect = 0.3\n')
    assert s.spheres[0].material.reflect + s.spheres[0].material.transparency == 1.0
    assert len(s.notes) == 1 and s.notes[0].startswith("material[0]: reflect + transparency")
