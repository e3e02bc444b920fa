"""The simulator's virtual panel: for every panel x rotation, the glass that
`scanray-sim --panel NAME --rotation R` writes (rendered through the real
MIPI-DCS driver and decoded from its byte stream) equals the direct RGB565
render of the same scene, turned R quarter turns clockwise."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT

PANELS = {  # name: glass size at rotation 0 (width, height)
    "st7789-240x240": (240, 240),
    "st7789-135x240": (135, 240),
    "st7789-240x320": (240, 320),
    "ili9341-240x320": (240, 320),
}


def _png(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


@pytest.fixture(scope="module")
def classic_blob(tmp_path_factory: pytest.TempPathFactory, sim: Path) -> Path:
    out = tmp_path_factory.mktemp("blob") / "classic.srb"
    subprocess.run([str(ROOT / ".venv/bin/scanray"), "compile", str(ROOT / "scenes/classic.toml"),
                    "-o", str(out)], check=True, capture_output=True)
    return out


@pytest.mark.parametrize("rotation", [0, 1, 2, 3])
@pytest.mark.parametrize("panel", sorted(PANELS))
def test_glass_is_the_render_turned(sim: Path, classic_blob: Path, tmp_path: Path, panel: str,
                                    rotation: int) -> None:
    gw, gh = PANELS[panel]
    w, h = (gh, gw) if rotation % 2 else (gw, gh)
    glass, direct = tmp_path / "glass.png", tmp_path / "direct.png"
    subprocess.run([str(sim), str(classic_blob), "--panel", panel, "--rotation", str(rotation),
                    "-o", str(glass)], check=True, capture_output=True)
    subprocess.run([str(sim), str(classic_blob), "--format", "rgb565", "--width", str(w),
                    "--height", str(h), "-o", str(direct)], check=True, capture_output=True)
    g, d = _png(glass), _png(direct)
    assert g.shape == (gh, gw, 3)
    assert d.std() > 10, "the direct render is flat; the comparison would prove nothing"
    expected = np.rot90(d, k=-rotation)  # k < 0: clockwise
    assert np.array_equal(g, expected), (
        f"{panel} rotation {rotation}: {int((g != expected).any(axis=2).sum())} pixels differ")


def test_partial_frame_lands_top_left(sim: Path, tmp_path: Path) -> None:
    glass, direct = tmp_path / "glass.png", tmp_path / "direct.png"
    subprocess.run([str(sim), "--demo", "--panel", "st7789-240x240", "--rotation", "2",
                    "--width", "100", "--height", "60", "-o", str(glass)], check=True)
    subprocess.run([str(sim), "--demo", "--format", "rgb565", "--width", "100", "--height", "60",
                    "-o", str(direct)], check=True)
    g = np.rot90(_png(glass), k=2)  # undo the half turn
    assert np.array_equal(g[:60, :100], _png(direct))
    assert not g[60:, :].any() and not g[:, 100:].any(), "pixels outside the frame were written"


@pytest.mark.parametrize("args, message", [
    (["--panel", "st7789-999x1"], "not a known panel"),
    (["--panel", "st7789-240x240", "--rotation", "4"], "--rotation"),
    (["--panel", "st7789-240x240", "--rotation", "x"], "--rotation"),
    (["--panel", "st7789-135x240", "--width", "136"], "does not fit"),
    (["--panel"], "needs a value"),
])
def test_bad_panel_options(sim: Path, tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "x.png"
    r = subprocess.run([str(sim), "--demo", "-o", str(out), *args], capture_output=True, text=True,
                       check=False)
    assert r.returncode != 0
    assert message in r.stderr
    assert not out.exists()
