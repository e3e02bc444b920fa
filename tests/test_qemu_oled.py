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

import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from helpers import BUILD, ROOT, read_png, require_tool, run_cli
from qemu_helpers import Qmp, qemu_runner

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

ELF = BUILD / "fw" / "lm3s6965evb" / "firmware.elf"
SCENES = ["classic", "sky", "lights"]


@pytest.fixture(scope="module")
def oled(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Qmp]]:
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT), "fw-lm3s6965evb"],
                   check=True, capture_output=True)
    tmp = tmp_path_factory.mktemp("oled")
    qmp_path, log = tmp / "qmp.sock", tmp / "qemu.log"
    with qemu_runner(ELF, log, "--machine", "lm3s6965evb", "--qmp", str(qmp_path)) as url:
        run_cli("info", "--port", url, check=True)  # the guest starts with the first client
        qmp = Qmp(qmp_path)
        yield url, qmp
        qmp.close()


def grey4(rgb8: np.ndarray) -> np.ndarray:
    c = rgb8.astype(np.int64)
    y = (77 * c[..., 0] + 150 * c[..., 1] + 29 * c[..., 2] + 128) >> 8
    return (y * 15 + 127) // 255


@pytest.mark.parametrize("name", SCENES)
def test_oled_shows_the_scene_in_grey(oled: tuple[str, Qmp], sim: Path, tmp_path: Path,
                                      name: str) -> None:
    url, qmp = oled
    scene = ROOT / "scenes" / f"{name}.toml"
    run_cli("upload", str(scene), "--port", url, "--no-progress", check=True)
    frame = tmp_path / "frame.png"
    run_cli("capture", "--show", "--port", url, "--width", "128", "--height", "64", "-o",
            str(frame), "--no-progress", check=True)
    shot = tmp_path / "oled.ppm"
    qmp.run("screendump", filename=str(shot))
    blob = tmp_path / "s.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", "128", "--height", "64",
                    "-o", str(ref)], check=True)
    want = grey4(read_png(ref))
    assert np.array_equal(read_png(frame), read_png(ref)), "the captured frame differs from the sim"
    screen = read_png(shot)
    assert screen.shape == (256, 512, 3), screen.shape
    block = screen.reshape(64, 4, 128, 4, 3)
    assert (block == block[:, :1, :, :1, :]).all(), "pixels are not 4x4 blocks"
    got = block[:, 0, :, 0, 0]
    assert (got % 17 == 0).all() and (screen[..., 0] == screen[..., 2]).all()
    assert want.std() > 0.5, "flat reference"
    bad = int((got // 17 != want).sum())
    assert bad == 0, f"{name}: {bad} of {128 * 64} OLED pixels differ from the grey render"
    simglass = tmp_path / "simglass.png"  # the simulator's OLED shows the same
    subprocess.run([str(sim), str(blob), "--panel", "ssd0323-128x64", "-o", str(simglass)],
                   check=True)
    assert np.array_equal(read_png(simglass), block[:, 0, :, 0, :])
