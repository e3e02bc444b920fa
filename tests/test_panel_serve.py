"""The simulator as a device with a virtual panel (`scanray-sim --serve
tcp:PORT --panel NAME --rotation R`): the app draws through the real driver
into the virtual panel and CAPTURE streams the glass as the viewer sees it,
which must equal the simulator's direct RGB565 render at the rotated
panel size."""
from __future__ import annotations

import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT, free_port, read_png, run_cli


@pytest.mark.slow
@pytest.mark.parametrize("panel, rotation, size", [
    ("st7789-135x240", 1, (240, 135)),
    ("ili9341-240x320", 2, (240, 320)),
])
def test_served_glass_is_the_render(sim: Path, tmp_path: Path, panel: str, rotation: int,
                                    size: tuple[int, int]) -> None:
    port = free_port()
    proc = subprocess.Popen([str(sim), "--serve", f"tcp:{port}", "--panel", panel, "--rotation",
                             str(rotation)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        url = f"socket://127.0.0.1:{port}"
        deadline = time.monotonic() + 10
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                assert proc.poll() is None and time.monotonic() < deadline
                time.sleep(0.05)
        scene = ROOT / "scenes" / "classic.toml"
        for args in (["upload", str(scene), "--no-progress"],
                     ["capture", "-o", str(tmp_path / "glass.png"), "--no-progress"]):
            run_cli(*args, "--port", url, timeout=120, check=True)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    blob = tmp_path / "s.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(size[0]),
                    "--height", str(size[1]), "-o", str(tmp_path / "direct.png")], check=True)
    g, d = read_png(tmp_path / "glass.png"), read_png(tmp_path / "direct.png")
    assert g.shape == d.shape == (size[1], size[0], 3)
    assert d.std() > 5
    assert np.array_equal(g, d), f"{int((g != d).any(axis=2).sum())} pixels differ"
