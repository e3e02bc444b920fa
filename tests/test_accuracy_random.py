"""The Render spec on scenes nobody wrote by hand: seeded random scenes
(spheres, planes with non-unit normals, one- and double-sided triangles,
checkers, coloured lights, mirrors, 0-3 bounces, shadows on or off, scales
from centimetres to kilometres) rendered by the simulator and by the
double-precision reference (tests/reference), held to the same bar as the
example scenes: PSNR >= 40 dB and >= 99% of pixels within 8/255.

A second set of seeds (issue 7) adds rotated boxes, tilted cylinders, csg
trees of two to four leaves (every operation, nested, half-spaces, node
materials over leaf materials), glass (transparency with ior 1..2.4, on
solids and thin panes), up to four bounces and 4-sample anti-aliasing; those
are also rendered with culling off, which must give the identical image."""
from __future__ import annotations

import subprocess
import tomllib
from pathlib import Path

import numpy as np
import pytest

from helpers import read_png, run_cli
from reference import render as reference_render
from scene_texts import random_scene, random_solid_scene

pytestmark = [pytest.mark.slow, pytest.mark.accuracy]

SIZE = 96
SEEDS = range(1000, 1024)
SOLID_SEEDS = range(2000, 2024)


def _render(sim: Path, scene: Path, tmp: Path, *extra: str) -> np.ndarray:
    blob, png = tmp / f"{scene.stem}.srb", tmp / f"{scene.stem}{len(extra)}.png"
    if not blob.exists():
        run_cli("compile", str(scene), "-o", str(blob), check=True)
    r = subprocess.run([str(sim), str(blob), "-o", str(png), "--width", str(SIZE), "--height",
                        str(SIZE), *extra], capture_output=True, text=True)
    assert r.returncode == 0, f"{scene.name}: scanray-sim {' '.join(extra)}: {r.stderr.strip()}"
    return read_png(png)


def _check(seed: int, got: np.ndarray, scene: Path) -> None:
    want = reference_render(scene, SIZE, SIZE).astype(np.float64)
    d = np.abs(got.astype(np.float64) - want)
    mse = float((d ** 2).mean())
    psnr = 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)
    within = float((d.max(axis=2) <= 8).mean()) * 100
    print(f"seed {seed}: PSNR {psnr:.2f} dB, {within:.2f}% within 8/255")
    assert psnr >= 40 and within >= 99, (seed, psnr, within, str(scene))


@pytest.mark.parametrize("seed", SEEDS)
def test_random_scene_matches_reference(tmp_path: Path, sim: Path, seed: int) -> None:
    scene = tmp_path / f"random{seed}.toml"
    scene.write_text(random_scene(seed))
    _check(seed, _render(sim, scene, tmp_path), scene)


@pytest.mark.parametrize("seed", SOLID_SEEDS)
def test_random_solid_glass_csg_scene_matches_reference(tmp_path: Path, sim: Path,
                                                        seed: int) -> None:
    scene = tmp_path / f"solid{seed}.toml"
    scene.write_text(random_solid_scene(seed))
    got = _render(sim, scene, tmp_path)
    _check(seed, got, scene)
    full = _render(sim, scene, tmp_path, "--no-cull")
    diff = np.any(got != full, axis=2)
    assert not diff.any(), (f"seed {seed}: {diff.sum()} pixels differ with --no-cull, e.g. "
                            f"(x, y) = {tuple(np.argwhere(diff)[0][::-1])}")


def test_random_solid_scenes_cover_the_new_kinds() -> None:
    """The generator really makes what the docstring promises (seen by the reference)."""
    from reference import load_scene
    from reference.scene import CsgNode, Leaf

    def walk(n: object) -> list:
        return [n] if isinstance(n, Leaf) else [n, *walk(n.a), *walk(n.b)]

    seen: dict[str, int] = {}
    for seed in SOLID_SEEDS:
        sc = load_scene(tomllib.loads(random_solid_scene(seed)))
        nodes = [x for t in sc.csgs for x in walk(t)]
        mats = ([m for *_, m in sc.spheres + sc.triangles] + [b.material for b in sc.boxes]
                + [c.material for c in sc.cylinders] + [x.material for x in nodes
                                                        if isinstance(x, Leaf)])
        for key, ok in (
            ("box", bool(sc.boxes)), ("cylinder", bool(sc.cylinders)),
            ("glass", any(m.transparency > 0 and m.ior > 1.05 for m in mats)),
            ("half-space", any(isinstance(x, Leaf) and x.kind == "plane" for x in nodes)),
            ("nested", any(isinstance(t.a, CsgNode) or isinstance(t.b, CsgNode)
                           for t in sc.csgs)),
            ("node material", any(isinstance(x, CsgNode) and x.material is not None
                                  for x in nodes)),
            ("samples", sc.samples > 1), ("4 bounces", sc.max_bounces == 4),
        ):
            seen[key] = seen.get(key, 0) + ok
        for op in ("union", "intersection", "difference"):
            seen[op] = seen.get(op, 0) + any(isinstance(x, CsgNode) and x.op == op
                                             for x in nodes)
    missing = [k for k, v in seen.items() if v < 2]
    assert not missing, f"the random solid scenes rarely (< 2 of 24) have: {missing}"
