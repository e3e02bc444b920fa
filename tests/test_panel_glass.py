"""The simulator's virtual panel: for every panel x rotation, the glass that
`scanray-sim --panel NAME --rotation R` writes (rendered through the real
MIPI-DCS driver and decoded from its byte stream, then seen upright by a
viewer who turned the panel with the image, as CAPTURE streams it from a
board) equals the direct RGB565 render of the same scene at the rotated
panel's size. The view is read from the native glass by geometry alone, so a
wrong MADCTL in the driver shows as a turned or mirrored image. The grey
OLED (ssd0323-128x64) shows each pixel's 4-bit grey level g as g * 17."""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers import SCENES_DIR, read_png, run_cli

PANELS = {  # name: glass size at rotation 0 (width, height)
    "st7789-240x240": (240, 240),
    "st7789-135x240": (135, 240),
    "st7789-240x320": (240, 320),
    "ili9341-240x320": (240, 320),
}


@pytest.fixture(scope="module")
def classic_blob(tmp_path_factory: pytest.TempPathFactory, sim: Path) -> Path:
    out = tmp_path_factory.mktemp("blob") / "classic.srb"
    run_cli("compile", str(SCENES_DIR / "classic.toml"), "-o", str(out), check=True)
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
    g, d = read_png(glass), read_png(direct)
    assert g.shape == (h, w, 3)  # upright: the rotated panel's size
    assert d.std() > 10, "the direct render is flat; the comparison would prove nothing"
    assert np.array_equal(g, d), (
        f"{panel} rotation {rotation}: {int((g != d).any(axis=2).sum())} pixels differ")


def test_partial_frame_lands_top_left(sim: Path, tmp_path: Path) -> None:
    glass, direct = tmp_path / "glass.png", tmp_path / "direct.png"
    subprocess.run([str(sim), "--demo", "--panel", "st7789-240x240", "--rotation", "2",
                    "--width", "100", "--height", "60", "-o", str(glass)], check=True)
    subprocess.run([str(sim), "--demo", "--format", "rgb565", "--width", "100", "--height", "60",
                    "-o", str(direct)], check=True)
    g = read_png(glass)  # upright: the frame is at the viewer's top-left
    assert np.array_equal(g[:60, :100], read_png(direct))
    assert not g[60:, :].any() and not g[:, 100:].any(), "pixels outside the frame were written"


@pytest.mark.parametrize("args, message", [
    (["--panel", "st7789-999x1"], "not a known panel"),
    (["--panel", "st7789-240x240", "--rotation", "4"], "--rotation"),
    (["--panel", "st7789-240x240", "--rotation", "x"], "--rotation"),
    (["--panel", "st7789-135x240", "--width", "136"], "does not fit"),
    (["--panel", "ssd0323-128x64", "--rotation", "1"], "rotation 0 only"),
    (["--panel"], "needs a value"),
])
def test_bad_panel_options(sim: Path, tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "x.png"
    r = subprocess.run([str(sim), "--demo", "-o", str(out), *args], capture_output=True, text=True,
                       check=False)
    assert r.returncode != 0
    assert message in r.stderr
    assert not out.exists()


def grey4(rgb8: np.ndarray) -> np.ndarray:
    """sr_mipi_grey4 of the 8-bit expansion of RGB565 pixels."""
    c = rgb8.astype(np.int64)
    y = (77 * c[..., 0] + 150 * c[..., 1] + 29 * c[..., 2] + 128) >> 8
    return (y * 15 + 127) // 255


def test_grey_oled_glass(sim: Path, classic_blob: Path, tmp_path: Path) -> None:
    glass, direct = tmp_path / "oled.png", tmp_path / "direct.png"
    subprocess.run([str(sim), str(classic_blob), "--panel", "ssd0323-128x64", "-o", str(glass)],
                   check=True, capture_output=True)
    subprocess.run([str(sim), str(classic_blob), "--format", "rgb565", "--width", "128",
                    "--height", "64", "-o", str(direct)], check=True, capture_output=True)
    g, want = read_png(glass), grey4(read_png(direct))
    assert g.shape == (64, 128, 3)
    assert want.std() > 0.5, "flat reference"
    assert (g[..., 0] == g[..., 1]).all() and (g[..., 0] == g[..., 2]).all()
    assert np.array_equal(g[..., 0], want * 17)
