"""The stm32f411-blackpill image's clock set-up does not hang when a clock
never comes up: every wait is bounded and ends in the fault blink
(sr_board_fault).

QEMU has no STM32F411, but its netduinoplus2 (an STM32F405: the same
Cortex-M4, flash at 0x08000000, SRAM at 0x20000000) models no clock
controller - RCC reads as 0 - so to the image HSE never becomes ready, as
with a missing or dead crystal. The image must then end up in
sr_board_fault, which QEMU's monitor shows as the program counter; an
unbounded wait would leave it spinning in main's clock set-up.
"""
from __future__ import annotations

import re
import subprocess
import time
from pathlib import Path

import pytest

from helpers import BUILD, ROOT, require_tool
from qemu_helpers import Qmp

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

ELF = BUILD / "fw" / "stm32f411-blackpill" / "firmware.elf"


def _range(nm: str, symbol: str) -> tuple[int, int]:
    out = subprocess.run([nm, "-S", str(ELF)], capture_output=True, text=True,
                         check=True).stdout
    for ln in out.splitlines():
        p = ln.split()
        if len(p) == 4 and p[3] == symbol:
            return int(p[0], 16), int(p[0], 16) + int(p[1], 16)
    raise AssertionError(f"{symbol} not in {ELF}")


def test_missing_clock_ends_in_the_fault_blink(tmp_path: Path) -> None:
    require_tool("arm-none-eabi-gcc")
    nm = require_tool("arm-none-eabi-nm")
    qemu = require_tool("qemu-system-arm")
    r = subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT),
                        "fw-stm32f411-blackpill"], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    lo, hi = _range(nm, "sr_board_fault")
    sock = tmp_path / "qmp.sock"
    proc = subprocess.Popen([qemu, "-M", "netduinoplus2", "-display", "none", "-monitor", "none",
                             "-serial", "null", "-qmp", f"unix:{sock},server=on,wait=off",
                             "-kernel", str(ELF)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        qmp = Qmp(sock)
        pcs = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            regs = qmp.run("human-monitor-command", **{"command-line": "info registers"})
            m = re.search(r"R15=([0-9a-f]{8})", regs["return"])
            assert m, regs
            pcs.append(int(m.group(1), 16))
            if lo <= pcs[-1] < hi:
                break
            time.sleep(0.2)
        qmp.close()
        assert lo <= pcs[-1] < hi, (f"the image never reached sr_board_fault "
                                    f"[{lo:#x}, {hi:#x}); PCs seen: {[hex(p) for p in pcs[-5:]]}")
    finally:
        proc.kill()
        proc.wait()
