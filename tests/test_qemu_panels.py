"""The mps2-an385 firmware built for other panels and rotations: the driver
runs on the Cortex-M3 into the virtual panel decoder compiled for the target
(which rejects any protocol misuse and checks the window lies on the glass),
and the glass, streamed back by CAPTURE as the viewer sees it, equals the
simulator's render at the rotated panel size. Also: the stack the firmware
really used (the painted stack read back over QMP after the frames) is
within the worst-case bound `make size` computes."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import BUILD, ROOT, read_png, require_tool, run_cli
from qemu_helpers import Qmp, qemu_runner

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

PAINT = 0xC0FFEE11


@pytest.mark.parametrize("panel, rotation, size", [
    ("st7789-135x240", 1, (240, 135)),
    ("ili9341-240x320", 2, (240, 320)),
    ("st7789-240x240", 3, (240, 240)),
])
def test_target_driver_glass(sim: Path, tmp_path: Path, panel: str, rotation: int,
                             size: tuple[int, int]) -> None:
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    build = BUILD / "fw-variants" / f"{panel}-r{rotation}"
    subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT), "fw-mps2-an385",
                    f"BUILD={build}", f"PANEL={panel}", f"ROTATION={rotation}"], check=True,
                   capture_output=True)
    elf = build / "fw" / "mps2-an385" / "firmware.elf"
    qmp, log = tmp_path / "qmp.sock", tmp_path / "qemu.log"
    with qemu_runner(elf, log, "--qmp", str(qmp)) as url:
        info = run_cli("info", "--port", url, check=True).stdout
        assert f"panel: {size[0]} x {size[1]}" in info, info
        scene = ROOT / "scenes" / "classic.toml"
        run_cli("upload", str(scene), "--port", url, "--no-progress", check=True)
        frame = tmp_path / "glass.png"
        run_cli("capture", "--port", url, "-o", str(frame), "--no-progress", check=True)
        # the stack: how much of the paint the frames wore off
        syms = {p[2]: int(p[0], 16) for p in (ln.split() for ln in subprocess.run(
            ["arm-none-eabi-nm", str(elf)], capture_output=True, text=True,
            check=True).stdout.splitlines()) if len(p) == 3}
        lo, hi = syms["_sstack"], syms["_estack"]
        dump = tmp_path / "stack.bin"
        q = Qmp(qmp)
        q.run("pmemsave", val=lo, size=hi - lo, filename=str(dump))
        q.close()
        words = np.frombuffer(dump.read_bytes(), dtype="<u4")
        untouched = int(np.argmax(words != PAINT)) if (words != PAINT).any() else len(words)
        used = (hi - lo) - 4 * untouched
    assert "virtual panel:" not in log.read_text() and "fault" not in log.read_text()
    blob = tmp_path / "s.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(size[0]),
                    "--height", str(size[1]), "-o", str(ref)], check=True)
    g, d = read_png(frame), read_png(ref)
    assert g.shape == d.shape == (size[1], size[0], 3)
    assert np.array_equal(g, d), f"{int((g != d).any(axis=2).sum())} glass pixels differ"
    # "the glass" means the same to the simulator: upright, the rotated size
    simglass = tmp_path / "simglass.png"
    subprocess.run([str(sim), str(blob), "--panel", panel, "--rotation", str(rotation),
                    "-o", str(simglass)], check=True)
    assert np.array_equal(read_png(simglass), g), "scanray-sim --panel and the QEMU capture differ"
    report = subprocess.run([sys.executable, str(ROOT / "firmware/boards/size.py"), "--build",
                             str(build / "fw"), "mps2-an385"], capture_output=True, text=True,
                            check=False).stdout
    bound = int(re.search(r"worst-case stack\s+(\d+) B", report).group(1))
    print(f"stack used {used} B, static bound {bound} B")
    assert 200 < used <= bound, f"stack used {used} B, static bound {bound} B"
