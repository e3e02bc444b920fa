"""A scene over a board's default limits (sr_config.h) but within the
simulator's (sim/sim_config.h): 300 spheres, 400 triangles, 12 lights. The
host compiles it and `check` says which limits a default board would
refuse; the simulator renders it to the double reference's bar, and
identically with culling off (the cull list then needs 16-bit indices)."""
from __future__ import annotations

import random
import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers import read_png, run_cli
from reference import render as reference_render

pytestmark = [pytest.mark.slow, pytest.mark.accuracy]

SIZE = 96


def big_scene() -> str:
    r = random.Random(7)
    out = ["[render]\nmax_bounces = 1\nbias = 0.002",
           "[camera]\nposition = [0, 6, 14]\nlook_at = [0, 0, 0]\nfov = 55",
           '[background]\nhorizon = "#a0b8d0"\nzenith = "#203050"',
           '[[plane]]\nnormal = [0, 1, 0]\nchecker = ["#d0d0d0", "#404040"]\nreflect = 0.2']
    for _ in range(12):
        out.append(f"[[light]]\nposition = [{r.uniform(-8, 8):.2f}, {r.uniform(4, 9):.2f}, "
                   f"{r.uniform(-8, 8):.2f}]\nintensity = 0.2")
    for _ in range(300):
        out.append(f"[[sphere]]\ncenter = [{r.uniform(-9, 9):.2f}, {r.uniform(0.2, 2):.2f}, "
                   f"{r.uniform(-9, 5):.2f}]\nradius = {r.uniform(0.1, 0.4):.2f}\n"
                   f"color = [{r.random():.2f}, {r.random():.2f}, {r.random():.2f}]\n"
                   f"specular = 0.3\nreflect = {r.choice([0, 0, 0.5])}")
    for i in range(400):
        c = (r.uniform(-9, 9), r.uniform(0.5, 3), r.uniform(-9, 5))
        vs = [[round(c[k] + r.uniform(-0.4, 0.4), 3) for k in range(3)] for _ in range(3)]
        out.append(f"[[triangle]]\nvertices = {vs}\ndouble_sided = {str(i % 2 == 0).lower()}\n"
                   f"color = [{r.random():.2f}, {r.random():.2f}, {r.random():.2f}]")
    return "\n".join(out) + "\n"


def test_big_scene(tmp_path: Path, sim: Path) -> None:
    scene = tmp_path / "big.toml"
    scene.write_text(big_scene())
    check = run_cli("check", str(scene), check=True)
    for n, kind in ((300, "spheres"), (400, "triangles"), (12, "lights")):
        assert f"note       {n} {kind}: more than a board" in check.stdout, check.stdout
    blob = tmp_path / "big.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    imgs = []
    for extra in ([], ["--no-cull"]):
        png = tmp_path / f"big{len(extra)}.png"
        subprocess.run([str(sim), str(blob), "-o", str(png), "--width", str(SIZE), "--height",
                        str(SIZE), *extra], check=True)
        imgs.append(read_png(png))
    assert np.array_equal(imgs[0], imgs[1]), "culling changed the image"
    want = reference_render(scene, SIZE, SIZE).astype(np.float64)
    d = np.abs(imgs[0].astype(np.float64) - want)
    mse = float((d ** 2).mean())
    psnr = 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)
    within = float((d.max(axis=2) <= 8).mean()) * 100
    print(f"big scene: PSNR {psnr:.2f} dB, {within:.2f}% within 8/255")
    assert psnr >= 40 and within >= 99, (psnr, within)
