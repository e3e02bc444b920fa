"""Secondary rays skip a sphere that lies behind their origin along an axis
before its hit test (sr_geom_behind_sphere, with the argument next to it in
sr_geom.h). That shortcut must never change a pixel: the simulator built
with SR_SPHERE_AXES=0 (every sphere tested in full) must agree with the
default one on seeded random scenes (0-4 bounces, centimetres to
kilometres) and on mirror-heavy ones, where most rays are secondary."""
from __future__ import annotations

import random
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from helpers import compare_renders, sim_variant
from scene_texts import random_scene, random_solid_scene

pytestmark = [pytest.mark.slow, pytest.mark.build]

SIZE = 24


@pytest.fixture(scope="module")
def noaxes_sim() -> Path:
    return sim_variant("noaxes", "-O2 -g -DSR_SPHERE_AXES=0")


def _mirror_scene(seed: int) -> str:
    """Reflective spheres close around a camera, up to 4 bounces: rays
    leave every sphere in all directions, many with spheres behind them."""
    r = random.Random(seed)
    s = r.choice([0.01, 1.0, 1.0, 25.0])
    out = ["[render]", f"max_bounces = {r.randint(1, 4)}", "shadows = true", "ambient = 0.1",
           f"bias = {0.002 * s}", "[camera]",
           f"position = [{0.3 * s}, {1.2 * s}, {r.uniform(2.5, 5) * s}]",
           f"look_at = [0, {0.6 * s}, 0]", f"fov = {r.choice([45, 60, 90])}",
           "[background]", "horizon = \"#203040\"", "zenith = \"#a0c0e0\"",
           "[[light]]", f"position = [{-2 * s}, {4 * s}, {3 * s}]"]
    for _ in range(r.randint(3, 8)):
        c = [round(r.uniform(-2.5, 2.5) * s, 4), round(r.uniform(0.2, 2) * s, 4),
             round(r.uniform(-2.5, 2.5) * s, 4)]
        out += ["[[sphere]]", f"center = {c}", f"radius = {round(r.uniform(0.1, 0.9) * s, 4)}",
                f"color = \"#{r.randint(0, 0xFFFFFF):06x}\"",
                f"reflect = {r.choice([0.5, 0.8, 1.0])}", "specular = 0.4", "shininess = 40"]
    out += ["[[plane]]", "normal = [0, 1, 0]", "offset = 0", "checker = [\"#e0e0e0\", \"#303030\"]",
            f"checker_size = {0.5 * s}", f"reflect = {r.choice([0, 0.3])}"]
    return "\n".join(out) + "\n"


def test_random_scenes_identical_without_the_sphere_axis_test(tmp_path: Path, sim: Path,
                                                              noaxes_sim: Path) -> None:
    scenes = {f"plain{s}": random_scene(s) for s in range(83000, 83260)}
    scenes.update({f"solid{s}": random_solid_scene(s) for s in range(84000, 84200)})
    scenes.update({f"mirror{s}": _mirror_scene(s) for s in range(85000, 85080)})
    assert len(scenes) >= 500
    with ThreadPoolExecutor(max_workers=4) as ex:
        found = [f for f in ex.map(
            lambda kv: compare_renders(tmp_path, *kv, [(sim, []), (noaxes_sim, [])], SIZE),
            scenes.items()) if f is not None]
    assert not found, f"{len(found)} of {len(scenes)} scenes differ:\n" + "\n".join(found[:10])
