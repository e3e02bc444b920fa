"""The same mps2-an385 firmware built for ARMv6-M (`CPU=cortex-m0`: no long
multiply, so the core's 64-bit products go through SR_MUL_SPLIT; no divide,
no CLZ) under QEMU: every scene captured at a small size must be
bit-identical to the simulator, as the Cortex-M3 build is (the M0 build runs
on QEMU's Cortex-M3, which executes the ARMv6-M subset)."""
from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from helpers import BUILD, ROOT, SCENES, read_png, require_tool, run_cli
from qemu_helpers import qemu_runner

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

M0_BUILD = BUILD / "m0"
ELF = M0_BUILD / "fw" / "mps2-an385" / "firmware.elf"
SIZE = 64


@pytest.fixture(scope="module")
def board(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    subprocess.run(["make", "--no-print-directory", "-s", f"BUILD={M0_BUILD}", "fw-mps2-an385",
                    "CPU=cortex-m0"], cwd=ROOT, check=True, capture_output=True)
    nm = subprocess.run(["arm-none-eabi-nm", str(ELF)], check=True, capture_output=True,
                        text=True).stdout
    assert "sr_mul64_m0" in nm, "the M0 build should use the split products"
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", str(ELF)], check=True,
                         capture_output=True, text=True).stdout
    for insn in ("\tumull", "\tsmull", "\tclz", "\tudiv", "\tsdiv"):
        assert insn not in dis, f"{insn.strip()} in an ARMv6-M image"
    log = tmp_path_factory.mktemp("qemu") / "qemu.log"
    with qemu_runner(ELF, log, timeout=900) as url:
        yield url
    assert "fault" not in log.read_text(), log.read_text()


@pytest.mark.parametrize("scene", SCENES, ids=[s.stem for s in SCENES])
def test_m0_capture_is_bit_identical_to_the_simulator(board: str, sim: Path, tmp_path: Path,
                                                      scene: Path) -> None:
    blob = tmp_path / "scene.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    run_cli("upload", str(scene), "--port", board, "--no-progress", check=True)
    frame = tmp_path / "device.png"
    run_cli("capture", "--port", board, "-o", str(frame), "--width", str(SIZE), "--height",
            str(SIZE), "--no-progress", check=True)
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(SIZE), "--height",
                    str(SIZE), "-o", str(ref)], check=True)
    d, s = read_png(frame), read_png(ref)
    assert d.shape == s.shape == (SIZE, SIZE, 3)
    assert s.std() > 5
    bad = int((d != s).any(axis=2).sum())
    assert bad == 0, f"{scene.name}: {bad} of {SIZE * SIZE} pixels differ between the M0 and sim"
