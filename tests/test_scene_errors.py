"""Bad scenes through the real CLI: status 2, `FILE: KEYPATH: REASON`, no output.

Every case is a whole scene file written to tmp_path and run through both
`scanray check` and `scanray compile -o OUT`; the message must name the file
and the exact key path (delimited by ": " on both sides, so `camera.up`
does not match `camera.up[1]`), contain a word of the reason, leave no
output file and show no Python traceback.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def scanray_cmd() -> list[str]:
    """The installed console script of the venv running the tests."""
    for cand in (Path(sys.executable).parent / "scanray", ROOT / ".venv" / "bin" / "scanray"):
        if cand.exists():
            return [str(cand)]
    msg = "the scanray console script is not installed (run `make venv`)"
    if os.environ.get("SCANRAY_REQUIRE_ALL", "") not in ("", "0"):
        pytest.fail(msg)
    pytest.skip(msg)


CAM = """
[camera]
position = [0, 1, -5]
look_at = [0, 1, 0]
"""

SPHERE = """
[[sphere]]
center = [0, 1, 0]
radius = 1
"""


def spheres(n: int) -> str:
    return "".join(f"[[sphere]]\ncenter = [{i % 8}, 0, {i // 8}]\nradius = 0.25\n"
                   for i in range(n))


def lights(n: int) -> str:
    return "".join(f"[[light]]\nposition = [{i}, 5, 0]\n" for i in range(n))


def planes(n: int) -> str:
    return "".join(f"[[plane]]\nnormal = [0, 1, 0]\noffset = {-i}\n" for i in range(n))


def coloured_triangles(n: int) -> str:
    return "".join(
        f"[[triangle]]\nvertices = [[{i % 8}, 0, 0], [{i % 8 + 1}, 0, 0], [{i % 8}, 1, {i // 8}]]\n"
        f"color = [{i % 32 / 31:.4f}, {i // 32 % 33 / 32:.4f}, 0.5]\n" for i in range(n))


# (id, file name, scene text, key path, reason word)
CASES: list[tuple[str, str, str, str, str]] = [
    # --- unknown keys, at every level
    ("unknown-top", "s.toml", CAM + "[[lights]]\nposition = [0, 5, 0]\n", "lights", "unknown key"),
    ("unknown-render", "s.toml", CAM + "[render]\nwidht = 100\n", "render.widht", "unknown key"),
    ("unknown-camera", "s.toml", CAM.replace("look_at", "fov_deg = 40\nlook_at"),
     "camera.fov_deg", "unknown key"),
    ("unknown-sphere", "s.toml", CAM + SPHERE + 'colour = "#ff0000"\n', "sphere[0].colour",
     "unknown key"),
    ("unknown-material", "s.toml", CAM + '[[material]]\nname = "m"\nshine = 3\n',
     "material[0].shine", "unknown key"),
    ("unknown-background", "s.toml", CAM + "[background]\nsky = [0, 0, 1]\n", "background.sky",
     "unknown key"),
    ("unknown-light", "s.toml", CAM + "[[light]]\nposition = [0, 5, 0]\npower = 2\n",
     "light[0].power", "unknown key"),
    ("unknown-second-triangle", "s.toml", CAM
     + "[[triangle]]\nvertices = [[0,0,0],[1,0,0],[0,1,0]]\n"
     + "[[triangle]]\nvertices = [[0,0,0],[1,0,0],[0,1,0]]\ntwo_sided = true\n",
     "triangle[1].two_sided", "unknown key"),
    # --- wrong types
    ("string-width", "s.toml", CAM + '[render]\nwidth = "240"\n', "render.width",
     "expected an integer"),
    ("bool-width", "s.toml", CAM + "[render]\nwidth = true\n", "render.width",
     "expected an integer"),
    ("bool-radius", "s.toml", CAM + "[[sphere]]\ncenter = [0, 0, 0]\nradius = true\n",
     "sphere[0].radius", "expected a number"),
    ("bool-ambient", "s.toml", CAM + "[render]\nambient = false\n", "render.ambient",
     "expected a number"),
    ("float-shininess", "s.toml", CAM + '[[material]]\nname = "m"\nshininess = 3.5\n',
     "material[0].shininess", "expected an integer"),
    ("string-position", "s.toml", CAM.replace("[0, 1, -5]", '"origin"'), "camera.position",
     "expected"),
    ("short-vector", "s.toml", CAM + "[[light]]\nposition = [1, 2]\n", "light[0].position",
     "expected"),
    ("vector-element", "s.toml", CAM.replace("[0, 1, 0]", '[0, "1", 0]'), "camera.look_at[1]",
     "expected a number"),
    ("int-shadows", "s.toml", CAM + "[render]\nshadows = 1\n", "render.shadows",
     "expected true or false"),
    ("render-array", "s.toml", CAM + "[[render]]\nwidth = 10\n", "render", "expected a table"),
    ("sphere-table", "s.toml", CAM + "[sphere]\ncenter = [0, 0, 0]\nradius = 1\n", "sphere",
     "expected an array of tables"),
    ("material-ref-type", "s.toml", CAM + SPHERE + "material = 3\n", "sphere[0].material",
     "expected a string"),
    ("date-fov", "s.toml", CAM + "fov = 1979-05-27\n", "camera.fov", "expected a number"),
    ("bad-hex", "s.toml", CAM + '[[material]]\nname = "m"\ncolor = "#12345"\n',
     "material[0].color", "expected a colour"),
    ("checker-three", "s.toml", CAM
     + '[[material]]\nname = "m"\nchecker = ["#ffffff", "#000000", "#ff0000"]\n',
     "material[0].checker", "expected two colours"),
    ("two-vertices", "s.toml", CAM + "[[triangle]]\nvertices = [[0,0,0],[1,0,0]]\n",
     "triangle[0].vertices", "expected three vertices"),
    ("bad-vertex", "s.toml", CAM + "[[triangle]]\nvertices = [[0,0,0],[1,0],[0,1,0]]\n",
     "triangle[0].vertices[1]", "expected"),
    ("inf-radius", "s.toml", CAM + "[[sphere]]\ncenter = [0, 0, 0]\nradius = inf\n",
     "sphere[0].radius", "finite"),
    ("nan-offset", "s.toml", CAM + "[[plane]]\nnormal = [0, 1, 0]\noffset = nan\n",
     "plane[0].offset", "finite"),
    # --- missing required keys
    ("no-camera", "s.toml", SPHERE, "camera", "missing"),
    ("no-look-at", "s.toml", "[camera]\nposition = [0, 0, -5]\n", "camera.look_at", "missing"),
    ("no-radius", "s.toml", CAM + "[[sphere]]\ncenter = [0, 0, 0]\n", "sphere[0].radius",
     "missing"),
    ("no-light-position", "s.toml", CAM + "[[light]]\nintensity = 2\n", "light[0].position",
     "missing"),
    ("no-material-name", "s.toml", CAM + "[[material]]\ncolor = [1, 0, 0]\n",
     "material[0].name", "missing"),
    ("no-normal", "s.toml", CAM + "[[plane]]\noffset = 1\n", "plane[0].normal", "missing"),
    ("no-vertices", "s.toml", CAM + "[[triangle]]\ndouble_sided = false\n",
     "triangle[0].vertices", "missing"),
    # --- out of range
    ("width-0", "s.toml", CAM + "[render]\nwidth = 0\n", "render.width", "out of range"),
    ("height-5000", "s.toml", CAM + "[render]\nheight = 5000\n", "render.height",
     "out of range"),
    ("bounces-9", "s.toml", CAM + "[render]\nmax_bounces = 9\n", "render.max_bounces",
     "out of range"),
    ("bounces-neg", "s.toml", CAM + "[render]\nmax_bounces = -1\n", "render.max_bounces",
     "out of range"),
    ("fov-170", "s.toml", CAM + "fov = 170\n", "camera.fov", "out of range"),
    ("fov-0", "s.toml", CAM + "fov = 0\n", "camera.fov", "out of range"),
    ("ambient-17", "s.toml", CAM + "[render]\nambient = 17\n", "render.ambient", "out of range"),
    ("bias-0", "s.toml", CAM + "[render]\nbias = 0\n", "render.bias", "out of range"),
    ("colour-component", "s.toml", CAM + "[background]\nhorizon = [1.5, 0, 0]\n",
     "background.horizon[0]", "out of range"),
    ("intensity-neg", "s.toml", CAM + "[[light]]\nposition = [0, 5, 0]\nintensity = -1\n",
     "light[0].intensity", "out of range"),
    ("light-too-bright", "s.toml", CAM + "[[light]]\nposition = [0, 5, 0]\nintensity = 65\n",
     "light[0].intensity", "out of range"),
    ("diffuse-17", "s.toml", CAM + SPHERE + "diffuse = 17\n", "sphere[0].diffuse",
     "out of range"),
    ("specular-neg", "s.toml", CAM + '[[material]]\nname = "m"\nspecular = -0.5\n',
     "material[0].specular", "out of range"),
    ("reflect-1.5", "s.toml", CAM + '[[material]]\nname = "m"\nreflect = 1.5\n',
     "material[0].reflect", "out of range"),
    ("shininess-2000", "s.toml", CAM + SPHERE + "shininess = 2000\n", "sphere[0].shininess",
     "out of range"),
    ("checker-size-0", "s.toml", CAM + '[[material]]\nname = "m"\nchecker_size = 0\n',
     "material[0].checker_size", "out of range"),
    ("empty-name", "s.toml", CAM + '[[material]]\nname = ""\n', "material[0].name",
     "must not be empty"),
    # --- materials
    ("duplicate-material", "s.toml", CAM + '[[material]]\nname = "m"\n[[material]]\nname = "n"\n'
     '[[material]]\nname = "m"\n', "material[2].name", "duplicate"),
    ("unknown-material-ref", "s.toml", CAM + '[[material]]\nname = "gold"\n' + SPHERE
     + 'material = "golld"\n', "sphere[0].material", "unknown material"),
    # --- degenerate geometry
    ("radius-0", "s.toml", CAM + "[[sphere]]\ncenter = [0, 0, 0]\nradius = 0\n",
     "sphere[0].radius", "degenerate"),
    ("radius-neg", "s.toml", CAM + SPHERE + SPHERE.replace("radius = 1", "radius = -2"),
     "sphere[1].radius", "degenerate"),
    ("collinear-triangle", "s.toml", CAM + "[[triangle]]\nvertices = [[0,0,0],[1,1,1],[3,3,3]]\n",
     "triangle[0].vertices", "degenerate"),
    ("coincident-vertices", "s.toml", CAM
     + "[[triangle]]\nvertices = [[1,2,3],[1,2,3],[0,1,0]]\n", "triangle[0].vertices",
     "degenerate"),
    ("zero-normal", "s.toml", CAM + "[[plane]]\nnormal = [0, 0, 0]\n", "plane[0].normal",
     "zero normal"),
    ("offset-and-point", "s.toml", CAM
     + "[[plane]]\nnormal = [0, 1, 0]\noffset = 1\npoint = [0, 1, 0]\n", "plane[0].point",
     "conflicting"),
    ("camera-at-target", "s.toml", "[camera]\nposition = [1, 2, 3]\nlook_at = [1, 2, 3]\n",
     "camera.look_at", "camera is at its target"),
    ("up-parallel", "s.toml", CAM.replace("look_at = [0, 1, 0]", "look_at = [0, 1, 0]\n"
                                          "up = [0, 0, 2]"), "camera.up", "parallel"),
    ("up-zero", "s.toml", CAM + "up = [0, 0, 0]\n", "camera.up", "zero"),
    ("background-both", "s.toml", CAM + '[background]\ncolor = "#000000"\nzenith = [0, 0, 1]\n',
     "background.zenith", "conflicting"),
    # --- limits of the simulator's core (sim/sim_config.h)
    ("33-lights", "s.toml", CAM + lights(33), "light", "too many"),
    ("1025-spheres", "s.toml", CAM + spheres(1025), "sphere", "too many"),
    ("65-planes", "s.toml", CAM + planes(65), "plane", "too many"),
    ("4097-triangles", "s.toml", CAM + "[[triangle]]\nvertices = [[0,0,0],[1,0,0],[0,1,0]]\n"
     * 4097, "triangle", "too many"),
    ("1025-materials", "s.toml", CAM + coloured_triangles(1025), "triangle[1024]",
     "too many materials"),
    # --- not representable in fixed point (compiler)
    ("bias-below-lsb", "s.toml", CAM + "[render]\nbias = 1e-9\n", "render.bias",
     "out of range"),
    ("bias-above-4", "s.toml", "[camera]\nposition = [0, 0, -0.01]\nlook_at = [0, 0, 0]\n",
     "render.bias", "out of range"),
    ("tiny-radius", "s.toml", CAM + "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1e-6\n",
     "sphere[0].radius", "out of range"),
    ("tiny-checker", "s.toml", CAM + SPHERE + 'checker = ["#ffffff", "#000000"]\n'
     "checker_size = 1e-6\n", "sphere[0].checker_size", "out of range"),
    ("tiny-default-checker", "s.toml", "[camera]\nposition = [0, 0, -5e5]\nlook_at = [0, 0, 0]\n"
     "[render]\nbias = 100\n" + '[[material]]\nname = "floor"\nchecker = ["#ffffff", "#000000"]\n'
     '[[plane]]\nnormal = [0, 1, 0]\nmaterial = "floor"\n', "material[0].checker",
     "out of range"),
    ("huge-coordinate", "s.toml", CAM + "[[light]]\nposition = [0, 1e30, 0]\n",
     "light[0].position", "out of range"),
    ("tiny-triangle", "s.toml", CAM + "[[triangle]]\nvertices = [[0,0,0],[1e-7,0,0],[0,1e-7,0]]\n",
     "triangle[0].vertices", "degenerate"),
    # --- syntax errors and JSON
    ("toml-syntax", "s.toml", CAM + "[render\nwidth = 3\n", "line 5, column 8", "invalid TOML"),
    ("toml-bad-value", "s.toml", CAM + "[render]\nwidth = \n", "line 6, column 9",
     "invalid TOML"),
    ("json-syntax", "s.json", ('{"camera": {"position": [0, 0, -5], "look_at": [0, 0, 0]},\n'
                              '  "render": {"width": 10,}}'), "line 2, column 26", "invalid JSON"),
    ("json-unknown", "s.json", json.dumps({"camera": {"position": [0, 0, -5], "look_at": [0, 0, 0]},
                                          "sphere": [{"center": [0, 0, 0], "radius": 1,
                                                      "radus": 2}]}),
     "sphere[0].radus", "unknown key"),
    ("json-bool", "s.json", json.dumps({"camera": {"position": [0, 0, -5], "look_at": [0, 0, 0]},
                                       "render": {"max_bounces": True}}),
     "render.max_bounces", "expected an integer"),
    ("json-missing", "s.json", json.dumps({"camera": {"position": [0, 0, -5]}}),
     "camera.look_at", "missing"),
    ("json-degenerate", "s.json", json.dumps({"camera": {"position": [0, 0, -5],
                                                         "look_at": [0, 0, 0]},
                                              "plane": [{"normal": [0, 0, 0]}]}),
     "plane[0].normal", "zero normal"),
    ("json-overflow", "s.json", '{"camera": {"position": [0, 0, 1e999], "look_at": [0, 0, 0]}}',
     "camera.position[2]", "finite"),
    ("json-duplicate", "s.json", ('{"camera": {"position": [0, 0, -5], "look_at": [0, 0, 0]},'
                                 ' "sphere": [{"center": [0, 0, 0], "radius": 1, "radius": 2}]}'),
     "sphere[0].radius", "duplicate key"),
    ("json-deep", "s.json", "[" * 100000 + "]" * 100000, "", "nested too deeply"),
    ("toml-duplicate", "s.toml", CAM + "[render]\nwidth = 3\nwidth = 4\n", "line 7, column 10",
     "invalid TOML"),
    ("json-null", "s.json", ('{"camera": {"position": [0, 0, -5], "look_at": [0, 0, 0]},'
                            ' "render": {"ambient": null}}'),
     "render.ambient", "expected a number"),
]


@pytest.mark.parametrize("name,text,keypath,reason", [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_bad_scene(tmp_path: Path, name: str, text: str, keypath: str, reason: str) -> None:
    scene = tmp_path / name
    scene.write_text(text)
    out = tmp_path / "out.srb"
    runs = [["check", str(scene)], ["compile", str(scene), "-o", str(out)]]
    # both at once: independent processes, and the suite stays fast
    procs = [subprocess.Popen(scanray_cmd() + args, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for args in runs]
    results = [p.communicate(timeout=60) for p in procs]
    prefix = f"scanray: error: {scene}: {keypath}: " if keypath else f"scanray: error: {scene}: "
    for args, proc, (stdout, err) in zip(runs, procs, results, strict=True):
        assert proc.returncode == 2, (args, proc.returncode, err)
        assert "Traceback" not in err, err
        assert prefix in err, f"expected {prefix!r} in {err!r}"
        assert reason in err.split(prefix, 1)[1], err
        assert err.count("\n") == 1, err  # one line, nothing else
        assert stdout == "", stdout
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [name], "stray output files"


def test_case_table_is_large_and_distinct() -> None:
    assert len(CASES) >= 30
    assert len({c[0] for c in CASES}) == len(CASES)
    assert len({c[2] for c in CASES}) == len(CASES), "two cases with the same scene text"


def test_error_keeps_old_output(tmp_path: Path) -> None:
    """A failing compile must leave an existing output file untouched."""
    scene = tmp_path / "bad.toml"
    scene.write_text(CAM + "[render]\nwidth = 0\n")
    out = tmp_path / "old.srb"
    out.write_bytes(b"previous")
    proc = subprocess.run(scanray_cmd() + ["compile", str(scene), "-o", str(out)],
                          capture_output=True, text=True, timeout=60,
                          check=False)
    assert proc.returncode == 2
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "old.srb"]
