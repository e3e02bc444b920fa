"""The mps2-an385 firmware built for other panels and rotations: the driver
runs on the Cortex-M3 into the virtual panel decoder compiled for the target
(which rejects any protocol misuse and checks the window lies on the glass),
and the glass, streamed back by CAPTURE as the viewer sees it, equals the
simulator's render at the rotated panel size. Also: the stack the firmware
really used (the painted stack read back over QMP after the frames) is
within the worst-case bound `make size` computes."""
from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import BUILD, ROOT, require_tool

SCANRAY = ROOT / ".venv" / "bin" / "scanray"
RUNNER = ROOT / "firmware" / "boards" / "mps2-an385" / "qemu_run.py"
PAINT = 0xC0FFEE11


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cli(*args: str) -> str:
    r = subprocess.run([str(SCANRAY), *args], capture_output=True, text=True, timeout=180,
                       check=False)
    assert r.returncode == 0, f"scanray {' '.join(args)}: {r.stderr}"
    return r.stdout


def _rgb(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def _qmp(path: Path, cmd: str, **args: object) -> dict:
    with socket.socket(socket.AF_UNIX) as s:
        s.connect(str(path))
        f = s.makefile("rw")
        f.readline()
        for c, a in (("qmp_capabilities", {}), (cmd, args)):
            f.write(json.dumps({"execute": c, "arguments": a}) + "\n")
            f.flush()
            while True:
                r = json.loads(f.readline())
                if "return" in r or "error" in r:
                    break
        assert "error" not in r, r
        return r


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
    port, qmp, log = _free_port(), tmp_path / "qmp.sock", tmp_path / "qemu.log"
    with open(log, "w") as f:
        proc = subprocess.Popen([sys.executable, str(RUNNER), "--keep", "--qmp", str(qmp),
                                 "--port", str(port), "--timeout", "300", str(elf)],
                                stdout=f, stderr=f)
    try:
        deadline = time.monotonic() + 20
        while "link on socket://" not in log.read_text():
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        url = f"socket://127.0.0.1:{port}"
        info = _cli("info", "--port", url)
        assert f"panel: {size[0]} x {size[1]}" in info, info
        scene = ROOT / "scenes" / "classic.toml"
        _cli("upload", str(scene), "--port", url, "--no-progress")
        frame = tmp_path / "glass.png"
        _cli("capture", "--port", url, "-o", str(frame), "--no-progress")
        # the stack: how much of the paint the frames wore off
        syms = {p[2]: int(p[0], 16) for p in (ln.split() for ln in subprocess.run(
            ["arm-none-eabi-nm", str(elf)], capture_output=True, text=True,
            check=True).stdout.splitlines()) if len(p) == 3}
        lo, hi = syms["_sstack"], syms["_estack"]
        dump = tmp_path / "stack.bin"
        _qmp(qmp, "pmemsave", val=lo, size=hi - lo, filename=str(dump))
        words = np.frombuffer(dump.read_bytes(), dtype="<u4")
        untouched = int(np.argmax(words != PAINT)) if (words != PAINT).any() else len(words)
        used = (hi - lo) - 4 * untouched
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    assert "virtual panel:" not in log.read_text() and "fault" not in log.read_text()
    blob = tmp_path / "s.srb"
    _cli("compile", str(scene), "-o", str(blob))
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(size[0]),
                    "--height", str(size[1]), "-o", str(ref)], check=True)
    g, d = _rgb(frame), _rgb(ref)
    assert g.shape == d.shape == (size[1], size[0], 3)
    assert np.array_equal(g, d), f"{int((g != d).any(axis=2).sum())} glass pixels differ"
    report = subprocess.run([sys.executable, str(ROOT / "firmware/boards/size.py"), "--build",
                             str(build / "fw"), "mps2-an385"], capture_output=True, text=True,
                            check=False).stdout
    bound = int(re.search(r"worst-case stack\s+(\d+) B", report).group(1))
    print(f"stack used {used} B, static bound {bound} B")
    assert 200 < used <= bound, f"stack used {used} B, static bound {bound} B"
