"""Shadow cones (issue 8): with culling on, a shadow ray skips every object
whose bound a one-dot-product cone test proves cannot lie between the point
and the light (the argument is in docs/numerics.md, "Shadow cones"). The
argument claims the image never changes; here 520 seeded random scenes
(those of test_accuracy_random.py, with shadows forced on: spheres, planes,
triangles, boxes, cylinders, csg trees, glass, 0-4 bounces, scales from
centimetres to kilometres) and 150 triangle meshes (in the loader's
clusters of consecutive triangles, which every kind of ray skips when it
misses a cluster's ball; the argument is in docs/numerics.md, "Triangle clusters") are rendered
with culling on and off, and every pixel must agree. A second check builds
scenes whose lights sit next to, inside and far from an object's bound and
next to or on a wall plane, where the cone is widest or absent and a
plane's side of the light is unsure."""
from __future__ import annotations

import random
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_accuracy_random import _vec, random_scene, random_solid_scene  # noqa: E402

from conftest import ROOT  # noqa: E402

sys.path.insert(0, str(ROOT / "host"))
from scanray.blob import compile_scene  # noqa: E402
from scanray.scene import load_text  # noqa: E402

SIZE = 20
PLAIN_SEEDS = range(50000, 50260)
SOLID_SEEDS = range(60000, 60260)
MESH_SEEDS = range(70000, 70150)


def _shadowed(text: str) -> str:
    return text.replace("shadows = false", "shadows = true")


def _near_light_scene(i: int) -> str:
    """A light close to (sometimes inside) a sphere's or box's bound, and
    close to (sometimes on) a wall plane and a triangle's plane: where the
    cone is widest or absent and a plane's side of the light is unsure."""
    d = [0.3, 0.9, 1.05, 1.6, 3.0, 40.0][i % 6]
    lx = round(d * 0.6, 4)
    wall = lx + [0.0, 0.0005, -0.0005, 0.002, -0.004, 0.01, -0.03, 0.2][i % 8]
    ty = round(1 + d * 0.8 + [0.0, 0.0005, -0.0005, 0.003, -0.006, 0.02, -0.2][i % 7], 5)
    tri = [f"[{lx + 0.4}, {ty}, -1], [{lx - 2}, {ty}, 1.5]",   # normal -y
           f"[{lx - 2}, {ty}, 1.5], [{lx + 0.4}, {ty}, -1]"]   # normal +y
    kind = ["[[sphere]]\ncenter = [0, 1, 0]\nradius = 1",
            "[[box]]\ncenter = [0, 1, 0]\nsize = [1.2, 1.2, 1.2]\nrotate = [10, 30, 0]"][i % 2]
    return "\n".join([
        "[render]", "max_bounces = 1", "shadows = true", f"bias = {0.001 * (1 + i % 3)}",
        "[camera]", "position = [0, 2.5, 6]", "look_at = [0, 1, 0]", "fov = 60",
        "[[light]]", f"position = [{lx}, {1 + d * 0.8}, 0.0]", "color = [1, 1, 1]",
        "[[light]]", "position = [-3, 5, 2]", "color = [0.5, 0.5, 0.5]",
        kind, "color = [0.8, 0.3, 0.3]",
        "[[sphere]]", f"center = [{-1.5 + 0.1 * i}, 0.4, 1]", "radius = 0.4",
        "[[plane]]", "normal = [0, 1, 0]", "offset = 0", "checker = [[1, 1, 1], [0.2, 0.2, 0.2]]",
        "[[plane]]", f"normal = [{[1, -1][i % 2]}, 0, 0]", f"offset = {wall * [1, -1][i % 2]}",
        "color = [0.3, 0.6, 0.9]",
        # a horizontal triangle just above, on or just below the light
        "[[triangle]]", f"vertices = [[{lx - 2}, {ty}, -1], {tri[i % 2]}]",
        f"double_sided = {str(i % 3 == 0).lower()}", "color = [0.9, 0.9, 0.2]",
    ]) + "\n"


def _mesh_scene(seed: int) -> str:
    """Many triangles (strips and fans of 12-40, sometimes far from the
    origin, some mirrors and some glass) and 1-3 lights: the loader puts
    them in clusters, which primary, reflected and shadow rays skip when
    they miss a cluster's ball or cone."""
    r = random.Random(seed)
    s = r.choice([0.05, 1.0, 1.0, 20.0])
    out = ["[render]", f"max_bounces = {r.randint(0, 2)}", "shadows = true",
           f"bias = {0.001 * s}", "[camera]", f"position = {[0, 3 * s, 7 * s]}",
           f"look_at = {[0, 0.5 * s, 0]}", "fov = 60"]
    for _ in range(r.randint(1, 3)):
        out += ["[[light]]", f"position = {_vec(r, s, (-5, 5), (2, 7), (-3, 6))}",
                "color = [0.7, 0.7, 0.7]"]
    out += ["[[plane]]", "normal = [0, 1, 0]", "offset = 0", "color = [0.6, 0.6, 0.6]"]
    for _ in range(r.randint(0, 3)):
        out += ["[[sphere]]", f"center = {_vec(r, s, (-2, 2), (0.3, 2), (-2, 2))}",
                f"radius = {round(r.uniform(0.1, 0.6), 2) * s}", "color = [0.9, 0.4, 0.3]",
                f"reflect = {r.choice([0, 0, 0.6])}"]
    n = r.randint(12, 40)
    c = [r.uniform(-2, 2), r.uniform(0.2, 1.5), r.uniform(-2, 1)]
    for k in range(n):
        if r.random() < 0.2:
            c = [r.uniform(-3, 3), r.uniform(0.2, 2.0), r.uniform(-3, 2)]
        vu = [[c[j] + r.uniform(-0.6, 0.6) for j in range(3)] for _ in range(3)]
        c = vu[2] if k % 2 else c  # strips wander
        vs = [[round(v * s, 3) for v in p] for p in vu]
        look = r.random()
        out += ["[[triangle]]", f"vertices = {vs}",
                f"double_sided = {str(r.random() < 0.7).lower()}",
                f"color = {[round(r.random(), 2) for _ in range(3)]}"]
        if look < 0.15:
            out += ["reflect = 0.7"]
        elif look < 0.25:
            out += ["transparency = 0.6"]
    return "\n".join(out) + "\n"


def compare_renders(tmp: Path, name: str, text: str, runs: list[tuple[Path, list[str]]],
                    size: int = SIZE) -> str | None:
    """Render scene `text` once per (simulator, extra arguments) in `runs`
    and compare every image with the first: None when all agree, else what
    differs (a pixel, or a simulator's error)."""
    blob = tmp / f"{name}.srb"
    blob.write_bytes(compile_scene(load_text(text, name)).blob)
    imgs = []
    for k, (exe, extra) in enumerate(runs):
        png = tmp / f"{name}_{k}.png"
        r = subprocess.run([str(exe), str(blob), "-o", str(png), "--width", str(size),
                            "--height", str(size), *extra], capture_output=True, text=True)
        if r.returncode != 0:
            return f"{name}: {exe.name} {' '.join(extra)}: {r.stderr.strip()}"
        imgs.append(np.asarray(Image.open(png).convert("RGB")))
    for k in range(1, len(imgs)):
        diff = np.any(imgs[0] != imgs[k], axis=2)
        if diff.any():
            return (f"{name}: {int(diff.sum())} pixels differ in run {k} ({' '.join(runs[k][1])}), "
                    f"e.g. (x, y) = {tuple(int(v) for v in np.argwhere(diff)[0][::-1])}")
    return None


def _render_pair(sim: Path, tmp: Path, name: str, text: str) -> str | None:
    """None when culling on and off agree, else what differs."""
    return compare_renders(tmp, name, text, [(sim, []), (sim, ["--no-cull"])])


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
    scenes = {f"mesh{s}": _mesh_scene(s) for s in MESH_SEEDS}
    bad = _run_all(sim, tmp_path, scenes)
    assert not bad, f"{len(bad)} of {len(scenes)} scenes differ:\n" + "\n".join(bad[:10])


def test_lights_near_and_inside_bounds(tmp_path: Path, sim: Path) -> None:
    scenes = {f"near{i}": _near_light_scene(i) for i in range(48)}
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
