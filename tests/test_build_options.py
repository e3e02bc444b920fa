"""Build options stick (issue 10, item 2): what `make firmware` was given
(PANEL, ROTATION, LINK_BAUD) is what `make flash` and `make qemu` run,
unless it is given again; a FLASH_TOOL that is not known is refused with
the list before anything is built.

Each test builds into its own temporary BUILD directory, and checks the
flags the image was really compiled with (defs.txt) and that the dry run
of `make flash` / `make qemu` compiles nothing.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from helpers import ROOT, require_file, require_tool

pytestmark = [pytest.mark.slow, pytest.mark.cross, pytest.mark.build]


def _make(build: Path, *args: str, dry: bool = False) -> subprocess.CompletedProcess[str]:
    cmd = ["make", "--no-print-directory", "-C", str(ROOT), f"BUILD={build}"]
    if dry:
        cmd.append("-n")
    r = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=600, check=False)
    return r


def _ok(r: subprocess.CompletedProcess[str]) -> str:
    assert r.returncode == 0, f"{r.args}:\n{r.stdout}\n{r.stderr}"
    return r.stdout + r.stderr


@pytest.fixture()
def build(tmp_path: Path) -> Path:
    require_tool("arm-none-eabi-gcc")
    return tmp_path


def _defs(build: Path, board: str) -> str:
    return (build / "fw" / board / "defs.txt").read_text()


def _compiles(out: str) -> list[str]:
    return [line for line in out.splitlines() if "arm-none-eabi-gcc" in line and " -c " in line]


def test_mps2_panel_sticks_for_qemu(build: Path) -> None:
    _ok(_make(build, "firmware", "BOARD=mps2-an385", "PANEL=st7789-135x240", "ROTATION=1"))
    assert "-DSR_BOARD_PANEL=st7789-135x240" in _defs(build, "mps2-an385")
    # `make qemu` (dry run): no rebuild, and it says which options it keeps
    out = _ok(_make(build, "qemu", dry=True))
    assert _compiles(out) == [], out
    assert "PANEL=st7789-135x240 ROTATION=1 as last built" in out
    assert "qemu_run.py" in out
    # the same for qemu-oled's board is unaffected (it takes no options)
    # a plain rebuild of the board keeps them too
    _ok(_make(build, "fw-mps2-an385"))
    d = _defs(build, "mps2-an385")
    assert "-DSR_BOARD_PANEL=st7789-135x240" in d and "-DSR_BOARD_ROTATION=1" in d
    # given again, an option wins (and is what would be built), the other stays
    out = _ok(_make(build, "qemu", "ROTATION=2", dry=True))
    compiles = _compiles(out)
    assert compiles and all("-DSR_BOARD_ROTATION=2" in c for c in compiles)
    assert all("st7789-135x240" in c for c in compiles)
    # back to the default when given empty
    out = _ok(_make(build, "qemu", "PANEL=", "ROTATION=", dry=True))
    compiles = _compiles(out)
    assert compiles and all("st7789-240x240" in c and "-DSR_BOARD_ROTATION=0" in c
                            for c in compiles)


def test_stm32_options_stick_for_flash(build: Path) -> None:
    board = "stm32f411-blackpill"
    _ok(_make(build, "firmware", f"BOARD={board}", "PANEL=st7789-135x240", "ROTATION=1",
              "LINK_BAUD=921600"))
    d = _defs(build, board)
    assert "-DSR_BOARD_BAUD=921600u" in d and "st7789-135x240" in d
    for tool in ("dfu-util", "st-flash", "openocd"):
        out = _ok(_make(build, "flash", f"BOARD={board}", f"FLASH_TOOL={tool}", dry=True))
        assert _compiles(out) == [], out
        assert "LINK_BAUD=921600" in out
        assert f"{tool} " in out  # the flash command of that tool, not dfu-util's
    out = _ok(_make(build, "flash", f"BOARD={board}", "FLASH_TOOL=openocd", dry=True))
    assert "dfu-util -a" not in out and "target/stm32f4x.cfg" in out


def test_unknown_flash_tool_is_refused(build: Path) -> None:
    r = _make(build, "flash", "BOARD=stm32f411-blackpill", "FLASH_TOOL=jlink")
    assert r.returncode != 0
    assert "FLASH_TOOL=jlink is not one of: dfu-util st-flash openocd" in r.stderr
    assert not (build / "fw" / "stm32f411-blackpill").exists()  # refused before building


def test_option_a_board_does_not_take_is_named(build: Path) -> None:
    out = _ok(_make(build, "fw-lm3s6965evb", "PANEL=st7789-135x240", dry=True))
    assert "lm3s6965evb: PANEL ignored: this board takes SCENE_CAPACITY SCENE" in out


def test_venv_is_a_plain_pth_editable_install() -> None:
    """`make venv` prints no setuptools warning block: that block comes with
    the meta-path-finder kind of editable install, which writes an
    `import ...finder` line into its .pth; the plain kind (package-dir in
    host/pyproject.toml) writes the path of host/ and says nothing."""
    require_file(ROOT / ".venv" / ".stamp", "run `make venv`")
    pths = sorted((ROOT / ".venv").glob("lib/python3*/site-packages/__editable__*scanray*.pth"))
    assert len(pths) == 1, f"no single editable .pth for scanray in .venv: {pths}"
    lines = pths[0].read_text().split()
    assert lines == [str(ROOT / "host")], lines
