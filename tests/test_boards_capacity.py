"""The host's table of board scene capacities (scene.BOARD_CAPACITY, which
`scanray check` reports) is what each board's image.mk builds by default,
and `check` names the boards a scene fits and the options for the rest."""
from __future__ import annotations

import re
from pathlib import Path

from helpers import ROOT, run_cli
from scanray.cli import boards_line
from scanray.scene import BOARD_CAPACITY

BOARDS = ROOT / "firmware" / "boards"


def test_table_matches_the_image_files() -> None:
    found = {}
    for mk in sorted(BOARDS.glob("*/image.mk")):
        m = re.search(r"SCENE_CAPACITY=(\d+)", mk.read_text())
        if m:
            found[mk.parent.name] = int(m.group(1))
    assert found == BOARD_CAPACITY


def test_check_names_the_boards(tmp_path: Path) -> None:
    out = run_cli("check", str(ROOT / "scenes" / "classic.toml"), check=True).stdout
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("boards"))
    for board in BOARD_CAPACITY:
        assert board in line
    assert "too large" not in line
    text = boards_line(100_000)
    assert text.startswith("uploads to mps2-an385 (1 MiB)")
    assert "too large for rp2040-pico (80 KiB), stm32f411-blackpill (32 KiB), lm3s6965evb (8 KiB)" \
        in text and "SCENE_CAPACITY=" in text and "SCENE=" in text
    assert boards_line(10**9).startswith("uploads to none")
