"""The Render spec on scenes nobody wrote by hand: seeded random scenes
(spheres, planes with non-unit normals, one- and double-sided triangles,
checkers, coloured lights, mirrors, 0-3 bounces, shadows on or off, scales
from centimetres to kilometres) rendered by the simulator and by the
double-precision reference (tests/reference), held to the same bar as the
example scenes: PSNR >= 40 dB and >= 99% of pixels within 8/255."""
from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parent))
from conftest import ROOT  # noqa: E402
from reference import render as reference_render  # noqa: E402

SCANRAY = ROOT / ".venv" / "bin" / "scanray"
SIZE = 96
SEEDS = range(1000, 1024)


def _col(r: random.Random) -> list[float]:
    return [round(r.random(), 3) for _ in range(3)]


def _material(r: random.Random, scale: float) -> str:
    keys = [f"color = {_col(r)}", f"diffuse = {round(r.uniform(0, 1), 2)}",
            f"specular = {round(r.uniform(0, 1), 2)}",
            f"shininess = {r.choice([0, 1, 5, 20, 64, 200])}",
            f"reflect = {r.choice([0, 0, 0.3, 0.8, 1.0])}"]
    if r.random() < 0.3:
        keys.append(f"checker = [{_col(r)}, {_col(r)}]")
        keys.append(f"checker_size = {round(r.uniform(0.2, 2), 2) * scale}")
    return "\n".join(keys)


def _vec(r: random.Random, s: float, *ranges: tuple[float, float]) -> list[float]:
    return [round(r.uniform(lo, hi), 2) * s for lo, hi in ranges]


def random_scene(seed: int) -> str:
    r = random.Random(seed)
    s = r.choice([0.01, 1.0, 1.0, 7.3, 1000.0])
    out = ["[render]", f"max_bounces = {r.randint(0, 3)}",
           f"shadows = {str(r.random() < 0.8).lower()}",
           f"ambient = {round(r.uniform(0, 0.3), 3)}", f"bias = {0.001 * s * r.choice([1, 10])}",
           "[camera]",
           f"position = {_vec(r, s, (-6, 6), (0.3, 5), (4, 9))}",
           f"look_at = {_vec(r, s, (-1, 1), (0, 1.5), (-1, 1))}",
           f"fov = {r.choice([30, 45, 60, 75, 90])}", "[background]"]
    out.append(f"color = {_col(r)}" if r.random() < 0.5
               else f"horizon = {_col(r)}\nzenith = {_col(r)}")
    for _ in range(r.randint(0, 3)):
        out += ["[[light]]",
                f"position = {_vec(r, s, (-6, 6), (1, 8), (-4, 8))}",
                f"color = {_col(r)}", f"intensity = {round(r.uniform(0.3, 1.5), 2)}"]
    for _ in range(r.randint(1, 6)):
        out += ["[[sphere]]",
                f"center = {_vec(r, s, (-3, 3), (0, 2.5), (-3, 3))}",
                f"radius = {round(r.uniform(0.1, 1.5), 2) * s}", _material(r, s)]
    for _ in range(r.randint(0, 2)):
        n = r.choice([[0, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0], [0.1, 1, 0.2], [0, 2, 1]])
        out += ["[[plane]]", f"normal = {n}", f"offset = {round(r.uniform(-3, 0), 2) * s}",
                _material(r, s)]
    for _ in range(r.randint(0, 4)):
        c = [r.uniform(-3, 3), r.uniform(0, 2), r.uniform(-3, 3)]
        vs = [[round((c[k] + r.uniform(-1.5, 1.5)) * s, 3) for k in range(3)] for _ in range(3)]
        out += ["[[triangle]]", f"vertices = {vs}",
                f"double_sided = {str(r.random() < 0.6).lower()}", _material(r, s)]
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("seed", SEEDS)
def test_random_scene_matches_reference(tmp_path: Path, sim: Path, seed: int) -> None:
    scene = tmp_path / f"random{seed}.toml"
    scene.write_text(random_scene(seed))
    blob, png = tmp_path / "s.srb", tmp_path / "s.png"
    subprocess.run([str(SCANRAY), "compile", str(scene), "-o", str(blob)], check=True,
                   capture_output=True)
    subprocess.run([str(sim), str(blob), "-o", str(png), "--width", str(SIZE), "--height",
                    str(SIZE)], check=True)
    got = np.asarray(Image.open(png).convert("RGB")).astype(np.float64)
    want = reference_render(scene, SIZE, SIZE).astype(np.float64)
    d = np.abs(got - want)
    mse = float((d ** 2).mean())
    psnr = 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)
    within = float((d.max(axis=2) <= 8).mean()) * 100
    print(f"seed {seed}: PSNR {psnr:.2f} dB, {within:.2f}% within 8/255")
    assert psnr >= 40 and within >= 99, (seed, psnr, within)
