"""`make size` reports what the images hold: its flash figure is the ELF's
boot block + .text + .ARM.exidx + .data, its chip figures are the linker
script's, the scene memory is each board's SCENE_CAPACITY's, and
the worst-case stack from the call graph fits the reserved stack and is at
least the deepest single frame."""
from __future__ import annotations

import re
import subprocess

import pytest

from helpers import BUILD, ROOT, require_tool

pytestmark = [pytest.mark.slow, pytest.mark.cross, pytest.mark.build]


def _bare_metal_boards() -> list[str]:
    """The bare-metal boards, from their board.mk facts (`make board-facts`)."""
    out = subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT), "board-facts"],
                         capture_output=True, text=True, check=True).stdout
    return [ln.split()[0] for ln in out.splitlines() if ln.split()[1:2] == ["bare-metal"]]


BOARDS = _bare_metal_boards()


def test_the_board_list_comes_from_the_folders() -> None:
    folders = {p.parent.name for p in (ROOT / "firmware" / "boards").glob("*/board.mk")}
    assert set(BOARDS) <= folders and {"mps2-an385", "rp2040-pico"} <= set(BOARDS)
    assert "linux-spidev" not in BOARDS  # native


@pytest.fixture(scope="module")
def report() -> str:
    require_tool("arm-none-eabi-gcc")
    subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT),
                    *[f"fw-{b}" for b in BOARDS]], check=True, capture_output=True)
    r = subprocess.run(["python3", str(ROOT / "firmware/boards/size.py"), "-v", "--build",
                        str(BUILD / "fw"), *BOARDS], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


@pytest.mark.parametrize("board", BOARDS)
def test_size_report_matches_the_elf(report: str, board: str) -> None:
    block = report.split(f"{board}:\n", 1)[1].split("\n\n")[0]
    out = subprocess.run(["arm-none-eabi-size", "-A", str(BUILD / "fw" / board / "firmware.elf")],
                         capture_output=True, text=True, check=True).stdout
    sec = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)", out, re.M)}
    flash = int(re.search(r"flash\s+(\d+) B", block).group(1))
    assert flash == sec.get(".sr_boot", 0) + sec[".text"] + sec.get(".ARM.exidx", 0) + sec[".data"]
    chip_flash = re.search(r"chip ([0-9.]+) KiB\)", block).group(1)
    mem = (BUILD / "fw" / board / "firmware.map").read_text()
    m = re.search(r"^FLASH\s+0x[0-9a-f]+\s+0x([0-9a-f]+)", mem, re.M)
    assert m and float(chip_flash) == int(m.group(1), 16) / 1024
    assert flash <= 64 * 1024
    cap = {'lm3s6965evb': 8, 'stm32f411-blackpill': 32, 'rp2040-pico': 80, 'mps2-an385': 1024}
    assert f"scenes up to {cap[board]} KiB" in block
    stack = int(re.search(r"worst-case stack\s+(\d+) B", block).group(1))
    reserved = int(re.search(r"reserved (\d+) B", block).group(1))
    assert reserved == sec[".stack"] and stack <= reserved
    frames = [int(x) for su in (BUILD / "fw" / board / "obj").rglob("*.su")
              for x in re.findall(r"\t(\d+)\t", su.read_text())]
    assert stack >= max(frames)
    assert "recursion" not in block
    assert re.search(r"RAM in all .* OK", block)
