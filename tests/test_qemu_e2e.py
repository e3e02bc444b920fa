"""The real mps2-an385 firmware (arm-none-eabi-gcc, Cortex-M3) under
`qemu-system-arm -icount shift=0`, driven by the real host CLI over
socket://: every scene in scenes/ is uploaded, captured at 240x240 (the
device renders through the MIPI-DCS driver into the virtual panel decoder
compiled for the target, and streams back what the glass shows), and the
frame must be bit-identical to the simulator's RGB565 render of the same
blob. The Cortex-M3 and x86-64 agree to the bit because everything is
fixed point; the driver's byte stream is checked on the target on the way.
"""
from __future__ import annotations

import re
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from helpers import BUILD, ROOT, SCENES, read_png, require_tool, run_cli
from qemu_helpers import qemu_runner

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

ELF = BUILD / "fw" / "mps2-an385" / "firmware.elf"
SIZE = 240


@pytest.fixture(scope="module")
def board(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path]]:
    """The firmware running in QEMU; yields its socket:// URL. QEMU is
    stopped (and waited for) when the module ends, pass or fail."""
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    subprocess.run(["make", "--no-print-directory", "-s", "fw-mps2-an385"], cwd=ROOT, check=True,
                   capture_output=True)
    log = tmp_path_factory.mktemp("qemu") / "qemu.log"
    with qemu_runner(ELF, log, timeout=600) as url:
        yield url, log
    text = log.read_text()
    assert "fault" not in text and "virtual panel:" not in text, text


def test_info_reports_the_board(board: tuple[str, Path]) -> None:
    url, _ = board
    out = run_cli("info", "--port", url, check=True).stdout
    assert "board: mps2-an385" in out
    assert "panel: 240 x 240" in out
    assert "glass" in out and "instruction-count" in out


@pytest.mark.parametrize("scene", SCENES, ids=[s.stem for s in SCENES])
def test_capture_is_bit_identical_to_the_simulator(board: tuple[str, Path], sim: Path,
                                                   tmp_path: Path, scene: Path) -> None:
    url, _ = board
    blob = tmp_path / "scene.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    run_cli("upload", str(scene), "--port", url, "--no-progress", check=True)
    frame = tmp_path / "device.png"
    run_cli("capture", "--port", url, "-o", str(frame), "--width", str(SIZE), "--height", str(SIZE),
            "--no-progress", check=True)
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(SIZE), "--height",
                    str(SIZE), "-o", str(ref)], check=True)
    d, s = read_png(frame), read_png(ref)
    assert d.shape == s.shape == (SIZE, SIZE, 3)
    assert s.std() > 5, "the reference is flat; the comparison would prove nothing"
    bad = int((d != s).any(axis=2).sum())
    assert bad == 0, f"{scene.name}: {bad} of {SIZE * SIZE} pixels differ between QEMU and sim"
    stats = run_cli("stats", "--port", url, check=True).stdout
    m = re.search(r"^instructions per pixel: ([0-9.]+)$", stats, re.MULTILINE)
    assert m and float(m.group(1)) > 50, stats
    assert f"frame: {SIZE} x {SIZE}" in stats


@pytest.mark.parametrize("name", ["classic", "glass", "mesh", "aa"])
@pytest.mark.parametrize("progressive", [False, True], ids=["plain", "progressive"])
def test_adaptive_capture_is_bit_identical_to_the_simulator(
        board: tuple[str, Path], sim: Path, tmp_path: Path, name: str, progressive: bool) -> None:
    """Adaptive sampling on the Cortex-M3 gives the simulator's adaptive
    image, bit for bit, also when the frame goes to the panel in the
    progressive passes' row order (its samples in the spare scene arena,
    16 rows of them: some are traced twice, the pixels are the same)."""
    url, _ = board
    scene = next(s for s in SCENES if s.stem == name)
    blob = tmp_path / "scene.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    run_cli("upload", str(scene), "--port", url, "--no-progress", check=True)
    frame = tmp_path / "device.png"
    run_cli("capture", "--port", url, "-o", str(frame), "--width", str(SIZE), "--height", str(SIZE),
            "--no-progress", "--adaptive", *(["--progressive"] if progressive else []),
            check=True)
    ref, full = tmp_path / "sim.png", tmp_path / "full.png"
    for out, extra in ((ref, "--adaptive"), (full, "--no-adaptive")):
        subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(SIZE),
                        "--height", str(SIZE), extra, "-o", str(out)], check=True)
    d, s = read_png(frame), read_png(ref)
    assert not (s == read_png(full)).all(), "adaptive changed nothing in the simulator"
    bad = int((d != s).any(axis=2).sum())
    assert bad == 0, f"{name}: {bad} of {SIZE * SIZE} pixels differ between QEMU and sim --adaptive"
    stats = run_cli("stats", "--port", url, check=True).stdout
    assert ("first full picture" in stats) == progressive, stats
