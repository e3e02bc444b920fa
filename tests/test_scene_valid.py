"""Valid scenes pass `scanray check`: the repository's and a few edge cases."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
REPO_SCENES = sorted((ROOT / "scenes").glob("*.toml")) + sorted((ROOT / "scenes").glob("*.json"))

EDGE_SCENES = {
    # ambient only: a scene without lights is valid
    "no_lights.toml": """
[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]
[[sphere]]
center = [0, 0, 0]
radius = 1
""",
    # every range at its inclusive bound
    "bounds.toml": """
[render]
width = 4096
height = 1
max_bounces = 8
ambient = 16
bias = 4
[camera]
position = [0, 0, -1]
look_at = [0, 0, 0]
fov = 165
up = [0, 0.002, 1]
[[light]]
position = [0, 16, 0]
color = "#FFFFFF"
intensity = 64
[[material]]
name = "m"
diffuse = 16
specular = 16
shininess = 1024
reflect = 1
checker = [[0, 0, 0], [1, 1, 1]]
checker_size = 1e-4
[[sphere]]
center = [0, 0, 0]
radius = 0.001
material = "m"
shininess = 0
""",
    # kilometres far from the origin, the same picture as any unit
    "km.json": """
{"render": {"bias": 0.01},
 "camera": {"position": [1200.5, 0.002, -3000.0], "look_at": [1200.5, 0.0, -2999.99]},
 "plane": [{"normal": [0, 5, 0], "point": [0, 0, 0], "checker": ["#ffffff", "#000000"],
            "checker_size": 0.05}],
 "triangle": [{"vertices": [[1200.5, 0, -2999], [1200.6, 0, -2999], [1200.5, 0.1, -2999]],
               "double_sided": false}]}
""",
}


def run_check(path: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "scanray", "check", str(path)],
                          capture_output=True, text=True, timeout=60, check=False)


@pytest.mark.parametrize("path", REPO_SCENES, ids=[p.name for p in REPO_SCENES])
def test_repo_scene_checks(path: Path) -> None:
    proc = run_check(path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"{path}: ok\n")
    assert proc.stderr == ""


def test_repo_has_scenes() -> None:
    if not REPO_SCENES:
        pytest.skip("scenes/ has no scenes yet")
    assert (ROOT / "scenes" / "demo.toml") in REPO_SCENES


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
