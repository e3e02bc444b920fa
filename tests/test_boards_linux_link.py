"""linux-spidev's link and device loop, without SPI or GPIO hardware: the
real scanray-spidev binary with --virtual (the panel driver into a virtual
panel instead of spidev) serves over TCP - one CLI connection after another,
which exercises its accept loop - and over a pty; upload + capture through
the host CLI must give the simulator's render at the rotated panel size."""
from __future__ import annotations

import re
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import BUILD, ROOT, free_port, read_png, require_all, run_cli

pytestmark = [pytest.mark.slow, pytest.mark.build]

EXE = BUILD / "fw" / "linux-spidev-v1" / "scanray-spidev"


@pytest.fixture(scope="module")
def exe() -> Path:
    r = subprocess.run(["pkg-config", "--exists", "libgpiod"], check=False)
    if r.returncode:
        if require_all():
            pytest.fail("libgpiod-dev not installed")
        pytest.skip("libgpiod-dev not installed")
    subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT), "fw-linux-spidev",
                    "GPIOD_API=1", f"LX_OUT={EXE.parent}"], check=True, capture_output=True)
    return EXE


@pytest.mark.parametrize("link", ["tcp", "pty"])
def test_virtual_board_over_the_link(exe: Path, sim: Path, tmp_path: Path, link: str) -> None:
    spec = f"tcp:{free_port()}" if link == "tcp" else "pty"
    proc = subprocess.Popen([str(exe), "--virtual", "--panel", "st7789-135x240", "--rotation",
                             "3", "--link", spec], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        m = re.match(r"link: (tcp 127\.0\.0\.1:(\d+)|pty (\S+))", line)
        assert m, line + proc.stderr.read()
        url = f"socket://127.0.0.1:{m.group(2)}" if m.group(2) else m.group(3)
        if m.group(2):
            deadline = time.monotonic() + 10
            while True:
                try:
                    socket.create_connection(("127.0.0.1", int(m.group(2))), timeout=1).close()
                    break
                except OSError:
                    assert time.monotonic() < deadline
                    time.sleep(0.05)
        scene = ROOT / "scenes" / "sky.toml"
        run_cli("upload", str(scene), "--port", url, "--no-progress", check=True)
        frame = tmp_path / "glass.png"
        run_cli("capture", "--port", url, "-o", str(frame), "--no-progress", check=True)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    blob = tmp_path / "s.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", "240", "--height",
                    "135", "-o", str(ref)], check=True)
    g, d = read_png(frame), read_png(ref)
    assert g.shape == d.shape == (135, 240, 3)
    assert np.array_equal(g, d), f"{int((g != d).any(axis=2).sum())} pixels differ"
