"""Shading sums at the simulator's limits (issue: 17 white lights of
intensity 64 on a white sphere with diffuse = specular = 16, shininess 0,
overflowed a signed sum in shade()). The scene is valid; rendered by the
simulator built under UBSan and ASan (build/san/scanray-sim) it must run
clean and come out white where lit."""

from __future__ import annotations

import subprocess
from pathlib import Path

from helpers import BUILD, read_png, require_file
from scanray.blob import compile_scene
from scanray.scene import load_text

SIM_SAN = BUILD / "san" / "scanray-sim"


def scene_text(lights: int) -> str:
    text = """
[render]
width = 32
height = 32
[camera]
position = [0, 0, 5]
look_at = [0, 0, 0]
[[sphere]]
center = [0, 0, 0]
radius = 1.5
color = "#ffffff"
diffuse = 16
specular = 16
shininess = 0
reflect = 0.5
"""
    for i in range(lights):
        text += f"""
[[light]]
position = [{(i % 5) - 2}, {(i // 5) - 2}, 6]
intensity = 64
"""
    return text


def test_many_bright_lights_render_clean_under_ubsan(tmp_path: Path) -> None:
    sim = require_file(SIM_SAN, "make all builds it")
    for lights in (17, 32):
        blob = tmp_path / f"l{lights}.srb"
        blob.write_bytes(compile_scene(load_text(scene_text(lights))).blob)
        out = tmp_path / f"l{lights}.png"
        r = subprocess.run([str(sim), str(blob), "-o", str(out)], capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 0, r.stderr
        assert "runtime error" not in r.stderr, r.stderr
        assert read_png(out)[16, 16].tolist() == [255, 255, 255]
