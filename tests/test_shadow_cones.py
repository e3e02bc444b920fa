"""Shadow cones (issue 8): with culling on, a shadow ray skips every object
whose bound a one-dot-product cone test proves cannot lie between the point
and the light (the argument is in docs/numerics.md, "Shadow cones"). The
argument claims the image never changes; here 520 seeded random scenes
(those of scene_texts.py, with shadows forced on: spheres, planes,
triangles, boxes, cylinders, csg trees, glass, 0-4 bounces, scales from
centimetres to kilometres) and 150 triangle meshes (in the loader's
clusters of consecutive triangles, which every kind of ray skips when it
misses a cluster's ball; the argument is in docs/numerics.md, "Triangle clusters") are rendered
with culling on and off, and every pixel must agree. A second check builds
scenes whose lights sit next to, inside and far from an object's bound and
next to or on a wall plane, where the cone is widest or absent and a
plane's side of the light is unsure."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from helpers import compare_renders
from scanray.blob import compile_scene
from scanray.scene import load_text
from scene_texts import mesh_scene, near_light_scene, random_scene, random_solid_scene

pytestmark = pytest.mark.slow

SIZE = 20
PLAIN_SEEDS = range(50000, 50260)
SOLID_SEEDS = range(60000, 60260)
MESH_SEEDS = range(70000, 70150)


def _shadowed(text: str) -> str:
    return text.replace("shadows = false", "shadows = true")


def _render_pair(sim: Path, tmp: Path, name: str, text: str) -> str | None:
    """None when culling on and off agree, else what differs."""
    return compare_renders(tmp, name, text, [(sim, []), (sim, ["--no-cull"])], SIZE)


def _run_all(sim: Path, tmp: Path, scenes: dict[str, str]) -> list[str]:
    with ThreadPoolExecutor(max_workers=4) as ex:
        found = ex.map(lambda kv: _render_pair(sim, tmp, *kv), scenes.items())
        return [f for f in found if f is not None]


def test_random_scenes_identical_with_and_without_shadow_cones(tmp_path: Path,
                                                               sim: Path) -> None:
    scenes = {f"plain{s}": _shadowed(random_scene(s)) for s in PLAIN_SEEDS}
    scenes.update({f"solid{s}": _shadowed(random_solid_scene(s)) for s in SOLID_SEEDS})
    assert len(scenes) >= 500
    bad = _run_all(sim, tmp_path, scenes)
    assert not bad, f"{len(bad)} of {len(scenes)} scenes differ:\n" + "\n".join(bad[:10])


def test_triangle_clusters_on_meshes(tmp_path: Path, sim: Path) -> None:
    scenes = {f"mesh{s}": mesh_scene(s) for s in MESH_SEEDS}
    bad = _run_all(sim, tmp_path, scenes)
    assert not bad, f"{len(bad)} of {len(scenes)} scenes differ:\n" + "\n".join(bad[:10])


def test_lights_near_and_inside_bounds(tmp_path: Path, sim: Path) -> None:
    scenes = {f"near{i}": near_light_scene(i) for i in range(48)}
    bad = _run_all(sim, tmp_path, scenes)
    assert not bad, "\n".join(bad)


def test_most_random_scenes_have_a_light_and_a_bounded_object() -> None:
    """The cones are exercised: shadows on, a light, something bounded."""
    n = 0
    for seed in [*PLAIN_SEEDS, *SOLID_SEEDS]:
        text = _shadowed(random_scene(seed) if seed < 60000 else random_solid_scene(seed))
        c = compile_scene(load_text(text, "s"))
        bounded = sum(n for kind, n in c.counts.items() if kind != "plane")
        n += c.shadows and c.n_lights > 0 and bounded > 0
    assert n >= 400, n
