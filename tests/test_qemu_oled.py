"""A second panel family: the lm3s6965evb firmware (Cortex-M3 under
`qemu-system-arm -icount shift=0`) draws through the same driver into
QEMU's emulated SSD0323 128x64 4-bit grey OLED on SSI0. The host CLI
uploads a scene and captures it with --show (so the device also draws it
on the OLED); QMP `screendump` then takes the OLED headless, and every
pixel must be the grey level of the simulator's RGB565 render of the same
scene (sr_mipi_grey4: luma (77 R + 150 G + 29 B + 128) >> 8 of the 8-bit
expansion, to 4 bits by (Y*15 + 127) / 255; QEMU shows level g as g*17,
4x magnified). The frame captured over the link must equal the simulator's
render to the bit as well."""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import BUILD, ROOT, require_tool

SCANRAY = ROOT / ".venv" / "bin" / "scanray"
ELF = BUILD / "fw" / "lm3s6965evb" / "firmware.elf"
RUNNER = ROOT / "firmware" / "boards" / "mps2-an385" / "qemu_run.py"
SCENES = ["classic", "sky", "lights"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Qmp:
    def __init__(self, path: Path) -> None:
        deadline = time.monotonic() + 20
        while True:
            try:
                self.sock = socket.socket(socket.AF_UNIX)
                self.sock.connect(str(path))
                break
            except OSError:
                self.sock.close()
                assert time.monotonic() < deadline, "no QMP socket"
                time.sleep(0.05)
        self.f = self.sock.makefile("rw")
        assert "QMP" in json.loads(self.f.readline())
        self.run("qmp_capabilities")

    def run(self, cmd: str, **args: object) -> dict:
        self.f.write(json.dumps({"execute": cmd, "arguments": args}) + "\n")
        self.f.flush()
        while True:
            r = json.loads(self.f.readline())
            if "return" in r or "error" in r:
                assert "error" not in r, r
                return r


@pytest.fixture(scope="module")
def oled(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Qmp]]:
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT), "fw-lm3s6965evb"],
                   check=True, capture_output=True)
    tmp = tmp_path_factory.mktemp("oled")
    port, qmp_path, log = _free_port(), tmp / "qmp.sock", tmp / "qemu.log"
    with open(log, "w") as f:
        proc = subprocess.Popen([sys.executable, str(RUNNER), "--machine", "lm3s6965evb", "--keep",
                                 "--qmp", str(qmp_path), "--port", str(port), "--timeout", "300",
                                 str(ELF)], stdout=f, stderr=f)
    try:
        deadline = time.monotonic() + 20
        while "link on socket://" not in log.read_text():
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        url = f"socket://127.0.0.1:{port}"
        _cli("info", "--port", url)  # the guest starts with the first client
        yield url, Qmp(qmp_path)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _cli(*args: str) -> str:
    r = subprocess.run([str(SCANRAY), *args], capture_output=True, text=True, timeout=120,
                       check=False)
    assert r.returncode == 0, f"scanray {' '.join(args)}: {r.stderr}"
    return r.stdout


def _rgb(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB")).astype(np.int64)


def grey4(rgb8: np.ndarray) -> np.ndarray:
    y = (77 * rgb8[..., 0] + 150 * rgb8[..., 1] + 29 * rgb8[..., 2] + 128) >> 8
    return (y * 15 + 127) // 255


@pytest.mark.parametrize("name", SCENES)
def test_oled_shows_the_scene_in_grey(oled: tuple[str, Qmp], sim: Path, tmp_path: Path,
                                      name: str) -> None:
    url, qmp = oled
    scene = ROOT / "scenes" / f"{name}.toml"
    _cli("upload", str(scene), "--port", url, "--no-progress")
    frame = tmp_path / "frame.png"
    _cli("capture", "--show", "--port", url, "--width", "128", "--height", "64", "-o", str(frame),
         "--no-progress")
    shot = tmp_path / "oled.ppm"
    qmp.run("screendump", filename=str(shot))
    blob = tmp_path / "s.srb"
    _cli("compile", str(scene), "-o", str(blob))
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", "128", "--height", "64",
                    "-o", str(ref)], check=True)
    want = grey4(_rgb(ref))
    assert np.array_equal(_rgb(frame), _rgb(ref)), "the captured frame differs from the sim"
    screen = _rgb(shot)
    assert screen.shape == (256, 512, 3), screen.shape
    block = screen.reshape(64, 4, 128, 4, 3)
    assert (block == block[:, :1, :, :1, :]).all(), "pixels are not 4x4 blocks"
    got = block[:, 0, :, 0, 0]
    assert (got % 17 == 0).all() and (screen[..., 0] == screen[..., 2]).all()
    assert want.std() > 0.5, "flat reference"
    bad = int((got // 17 != want).sum())
    assert bad == 0, f"{name}: {bad} of {128 * 64} OLED pixels differ from the grey render"
