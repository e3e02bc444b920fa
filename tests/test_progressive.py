"""Interlaced progressive display in the simulator: `scanray-sim --panel NAME
--progressive` draws the frame through the real driver (sr_mipi_rows) into
the virtual panel in the app's four passes. For several scenes and panels
(one of a height that is not a multiple of 8) the final glass equals the
glass of a plain top-down frame bit for bit; the glass after pass 1
(--first-pass) covers the whole screen, every row r showing the full
render's row 8*floor(r/8) (none left as the panel's previous content,
black); the rays are the same; and the frame's bus bytes are what
sr_panel.h predicts: 2.5 h lines of pixels when h is a multiple of 8."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from helpers import SCENES_DIR, read_png, run_cli

SPAN = (8, 4, 2, 1)  # glass rows a row is drawn into, by pass


def pass_of(y: int) -> int:
    return 0 if y % 8 == 0 else 1 if y % 8 == 4 else 2 if y % 4 == 2 else 3


def lines_sent(h: int) -> int:
    """Lines of pixels a progressive frame of h rows puts on the bus."""
    return sum(min(SPAN[pass_of(y)], h - y) for y in range(h))


def predicted_bytes(panel: str, w: int, h: int, progressive: bool) -> int:
    if panel.startswith("ssd0323"):  # 0x15 + 2, 0x75 + 2; rows: 0x75 + 2; 2 pixels a byte
        return 6 + (3 * h + w // 2 * lines_sent(h) if progressive else w // 2 * h)
    # CASET, RASET (+4 each), RAMWR; rows: RASET + 4, RAMWR
    return 11 + (6 * h + 2 * w * lines_sent(h) if progressive else 2 * w * h)


CASES = [  # scene, panel, rotation, frame (w, h)
    ("classic", "st7789-240x240", 0, (240, 240)),
    ("glass", "st7789-240x240", 0, (240, 240)),
    ("demo", "ili9341-240x320", 0, (240, 320)),
    ("classic", "st7789-135x240", 1, (240, 135)),
    ("demo", "ssd0323-128x64", 0, (128, 64)),
]


@pytest.fixture(scope="module")
def blobs(tmp_path_factory: pytest.TempPathFactory, sim: Path) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("blobs")
    out = {}
    for name in sorted({c[0] for c in CASES}):
        out[name] = d / f"{name}.srb"
        run_cli("compile", str(SCENES_DIR / f"{name}.toml"), "-o", str(out[name]), check=True)
    return out


def draw(sim: Path, blob: Path, panel: str, rotation: int, out: Path,
         *extra: str) -> dict[str, int]:
    r = subprocess.run([str(sim), str(blob), "--panel", panel, "--rotation", str(rotation),
                        "--stats", "-o", str(out), *extra],
                       check=True, capture_output=True, text=True)
    return {k: int(v) for k, v in re.findall(r"^([a-z ]+): (\d+)$", r.stderr, re.M)}


def test_lines_sent_is_two_and_a_half_frames() -> None:
    assert lines_sent(240) == 600 and lines_sent(320) == 800
    # pass 1 covers the 135 rows; passes 2 and 3 lose a row at the bottom edge
    assert lines_sent(135) == 135 + 67 + 67 + 67
    assert lines_sent(1) == 1


@pytest.mark.parametrize("scene,panel,rotation,size", CASES,
                         ids=[f"{c[0]}-{c[1]}-r{c[2]}" for c in CASES])
def test_progressive_glass(sim: Path, blobs: dict[str, Path], tmp_path: Path, scene: str,
                           panel: str, rotation: int, size: tuple[int, int]) -> None:
    w, h = size
    plain, prog, first = tmp_path / "plain.png", tmp_path / "prog.png", tmp_path / "first.png"
    s_plain = draw(sim, blobs[scene], panel, rotation, plain)
    s_prog = draw(sim, blobs[scene], panel, rotation, prog, "--progressive",
                  "--first-pass", str(first))
    g_plain, g_prog, g_first = read_png(plain), read_png(prog), read_png(first)
    assert g_plain.shape == (h, w, 3)
    assert g_plain.std() > 10, "the plain glass is flat; the comparison would prove nothing"
    assert np.array_equal(g_prog, g_plain), (
        f"final glass differs in {int((g_prog != g_plain).any(axis=2).sum())} pixels")
    # every row traced once: the same rays
    assert s_prog["rays"] == s_plain["rays"] and s_prog["pixels"] == w * h
    # after pass 1 every row shows its pass-1 row; none is still black
    want = g_plain[[8 * (r // 8) for r in range(h)]]
    bad = [r for r in range(h) if not np.array_equal(g_first[r], want[r])]
    assert not bad, f"rows {bad[:10]} of the first-pass glass are not their pass-1 row"
    assert all(g_first[r].any() for r in range(h)), "a row left black after pass 1"
    assert not np.array_equal(g_first, g_plain), "pass 1 already showed the final picture"
    assert s_plain["bus bytes"] == predicted_bytes(panel, w, h, False)
    assert s_prog["bus bytes"] == predicted_bytes(panel, w, h, True)


def test_first_pass_needs_progressive(sim: Path, tmp_path: Path) -> None:
    r = subprocess.run([str(sim), "--demo", "--panel", "st7789-240x240", "--first-pass",
                        str(tmp_path / "f.png"), "-o", str(tmp_path / "o.png")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--first-pass needs --progressive" in r.stderr
    r = subprocess.run([str(sim), "--demo", "--progressive", "-o", str(tmp_path / "o.png")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--progressive is for a panel" in r.stderr
    r = subprocess.run([str(sim), "--help"], capture_output=True, text=True, check=True)
    assert "--progressive" in r.stdout and "--first-pass" in r.stdout
