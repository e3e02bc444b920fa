"""`scanray render` through the real simulator (skips without it, fails in CI).

Besides the option plumbing this proves the loader (sr_scene_load inside the
simulator) accepts what the compiler writes, including scenes with every
value at the edge of its range.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from test_scene_valid import EDGE_SCENES

ROOT = Path(__file__).resolve().parent.parent
SCENES = sorted((ROOT / "scenes").glob("*.toml"))


def render(scene: Path, out: Path, sim: Path, *opts: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, SCANRAY_SIM=str(sim))
    return subprocess.run([sys.executable, "-m", "scanray", "render", str(scene), "-o", str(out),
                           *opts], capture_output=True, text=True, env=env, timeout=120,
                          check=False)


@pytest.mark.parametrize("name", sorted(EDGE_SCENES))
def test_edge_scenes_load_and_render(sim: Path, tmp_path: Path, name: str) -> None:
    scene = tmp_path / name
    scene.write_text(EDGE_SCENES[name])
    out = tmp_path / "out.png"
    proc = render(scene, out, sim, "--width", "32", "--height", "24")
    assert proc.returncode == 0, proc.stderr
    with Image.open(out) as im:
        assert im.size == (32, 24)


def test_size_and_format_pass_through(sim: Path, tmp_path: Path) -> None:
    if not SCENES:
        pytest.skip("no scenes in scenes/")
    scene = next((p for p in SCENES if p.name == "classic.toml"), SCENES[0])
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert render(scene, a, sim, "--width", "48", "--height", "32").returncode == 0
    proc = render(scene, b, sim, "--width", "48", "--height", "32", "--format", "rgb565",
                  "--no-cull")
    assert proc.returncode == 0, proc.stderr
    with Image.open(a) as ia, Image.open(b) as ib:
        assert ia.size == ib.size == (48, 32)
        pa = np.asarray(ia.convert("RGB"), dtype=np.int32)
        pb = np.asarray(ib.convert("RGB"), dtype=np.int32)
    # rgb565 pixels are 5/6/5-bit values expanded back to 8 bits: few distinct levels
    assert len(np.unique(pb[..., 0])) <= 32 and len(np.unique(pb[..., 1])) <= 64
    # and close to the rgb888 picture
    assert np.abs(pa - pb).max() <= 8
