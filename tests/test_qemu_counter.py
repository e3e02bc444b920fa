"""The mps2-an385 STATS counter counts instructions: under
`qemu-system-arm -icount shift=0` a loop of a known number of instructions
takes ticks x 40 = instructions of SysTick time (counter_scale = 40 in
firmware/boards/mps2-an385/board.c), within the few instructions of the
two readings. The same program reads the count back to back across two
SysTick wraps: no reading may run backwards or skip ahead (a wrap counted
late or twice)."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from helpers import ROOT, require_tool

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

B = ROOT / "firmware" / "boards"


def test_systick_ticks_are_40_instructions(tmp_path: Path) -> None:
    cc = require_tool("arm-none-eabi-gcc")
    qemu = require_tool("qemu-system-arm")
    elf = tmp_path / "calibrate.elf"
    subprocess.run([cc, "-mcpu=cortex-m3", "-mthumb", "-O2", "-std=c99", "-Wall", "-Wextra",
                    "-Werror", f"-I{B / 'cortex-m'}", f"-I{B / 'shared'}", "-nostartfiles",
                    "--specs=nano.specs", f"-L{B / 'cortex-m'}",
                    f"-T{B / 'mps2-an385' / 'mps2.ld'}",
                    "-Wl,--no-warn-rwx-segments", str(B / "mps2-an385" / "calibrate.c"),
                    str(B / "cortex-m" / "startup.c"), str(B / "cortex-m" / "systick.c"),
                    "-o", str(elf)], check=True)
    r = subprocess.run([qemu, "-M", "mps2-an385", "-icount", "shift=0", "-display", "none",
                        "-monitor", "none", "-serial", "null", "-semihosting-config",
                        "enable=on,target=native", "-kernel", str(elf)],
                       capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    m = re.search(r"ticks (\d+) for (\d+) instructions", r.stdout + r.stderr)
    assert m, r.stdout + r.stderr
    ticks, instr = int(m.group(1)), int(m.group(2))
    assert instr == 10_000_000
    assert abs(ticks * 40 - instr) <= 200, f"{ticks} ticks x 40 != {instr} instructions"
    m = re.search(r"steps back (\d+), jumps (\d+)", r.stdout + r.stderr)
    assert m, r.stdout + r.stderr
    assert (int(m.group(1)), int(m.group(2))) == (0, 0), m.group(0)
