"""The Cortex-M0 code paths on random scenes. Where a chip has no long
multiply the core forms 64-bit products from 16-bit ones (SR_MUL_SPLIT)
and takes a few shortcuts that are exact only by argument (a plane whose
normal is an axis takes the dot product as one component; the argument is
at sr_geom_plane_dot). test_qemu_m0.py holds the real M0 firmware to the
simulator on the shipped scenes; here the simulator itself is built with
SR_MUL_SPLIT=1 and must agree, pixel for pixel, with the default one on
seeded random scenes (planes along +-x, +-y, +-z and tilted, csg
half-spaces, triangles, glass, 0-4 bounces, centimetres to kilometres)."""
from __future__ import annotations

import os
import re
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from helpers import BUILD, ROOT, compare_renders, require_tool, sim_variant
from scene_texts import mesh_scene, near_light_scene, random_scene, random_solid_scene

pytestmark = [pytest.mark.slow, pytest.mark.build]

SPLIT_BUILD = BUILD / "split"
SIZE = 24


@pytest.fixture(scope="module")
def split_sim() -> Path:
    return sim_variant("split", "-O2 -g -DSR_MUL_SPLIT=1")


def test_split_build_uses_the_split_products(split_sim: Path) -> None:
    syms = subprocess.run(["nm", str(split_sim)], capture_output=True, text=True).stdout
    if not syms:
        pytest.skip("nm gave no symbols")
    assert "sr_mul64_m0" in syms


def _fx_digest(build: Path, cflags: list[str]) -> str:
    """Build test_fx into `build` and return the digest line it prints."""
    rel = os.path.relpath(build, ROOT)  # (the object rules want BUILD relative)
    subprocess.run(["make", "--no-print-directory", "-s", f"BUILD={rel}", f"{rel}/tests/test_fx",
                    *cflags], cwd=ROOT, check=True, capture_output=True)
    out = subprocess.run([str(build / "tests" / "test_fx")], capture_output=True, text=True,
                         check=True).stdout
    m = re.search(r"fx digest: ([0-9a-f]{8}) \(SR_MUL_SPLIT=(\d)\)", out)
    assert m, out[:500]
    return m.group(1) + "/" + m.group(2)


def test_newton_steps_identical_with_split_products() -> None:
    """rsqrt, sqrt, divide and normalise over 2^20 inputs of every
    magnitude: the digest test_fx prints must not depend on SR_MUL_SPLIT."""
    require_tool("cc")
    plain = _fx_digest(BUILD, [])
    split = _fx_digest(SPLIT_BUILD, ["CFLAGS=-O2 -g -DSR_MUL_SPLIT=1"])
    assert plain.endswith("/0") and split.endswith("/1"), (plain, split)
    assert plain.split("/")[0] == split.split("/")[0], (plain, split)


def test_random_scenes_identical_with_split_products(tmp_path: Path, sim: Path,
                                                     split_sim: Path) -> None:
    scenes = {f"plain{s}": random_scene(s) for s in range(80000, 80260)}
    scenes.update({f"solid{s}": random_solid_scene(s) for s in range(81000, 81260)})
    scenes.update({f"mesh{s}": mesh_scene(s) for s in range(82000, 82040)})
    scenes.update({f"near{i}": near_light_scene(i) for i in range(48)})
    with ThreadPoolExecutor(max_workers=4) as ex:
        found = [f for f in ex.map(
            lambda kv: compare_renders(tmp_path, *kv, [(sim, []), (split_sim, [])], SIZE),
            scenes.items()) if f is not None]
    assert not found, f"{len(found)} of {len(scenes)} scenes differ:\n" + "\n".join(found[:10])
