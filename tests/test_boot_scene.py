"""`make firmware BOARD=mps2-an385 SCENE=scenes/mesh.toml` builds the
compiled scene into the image as its boot scene: the blob's bytes are in
the flash image, the running firmware reports that blob's length and CRC
before anything is uploaded, and a capture of it (read in place from
flash: the mesh is not copied) is bit-identical to the simulator's render
of the same blob. `SCENE=` (empty) goes back to the built-in scene."""
from __future__ import annotations

import subprocess
import zlib
from pathlib import Path

import pytest

from helpers import ROOT, read_png, require_tool, run_cli
from qemu_helpers import qemu_runner

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

SCENE = ROOT / "scenes" / "mesh.toml"
SIZE = 160


def _make(build: Path, *args: str) -> str:
    p = subprocess.run(["make", "--no-print-directory", f"BUILD={build}", "fw-mps2-an385", *args],
                       cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def test_a_scene_built_into_flash_boots_and_renders(tmp_path: Path, sim: Path) -> None:
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    build = tmp_path / "build"
    out = _make(build, f"SCENE={SCENE.relative_to(ROOT)}")
    assert "boot scene scenes/mesh.toml, in flash" in out
    blob = tmp_path / "mesh.srb"
    run_cli("compile", str(SCENE), "-o", str(blob), check=True)
    data = blob.read_bytes()
    image = (build / "fw" / "mps2-an385" / "firmware.bin").read_bytes()
    assert data in image, "the compiled blob is not in the flash image"
    elf = build / "fw" / "mps2-an385" / "firmware.elf"
    with qemu_runner(elf, tmp_path / "qemu.log", timeout=600) as url:
        info = run_cli("info", "--port", url, "--timeout", "60", check=True).stdout
        assert f"crc32 {zlib.crc32(data):08x}" in info, info
        frame = tmp_path / "device.png"
        run_cli("capture", "--port", url, "-o", str(frame), "--width", str(SIZE), "--height",
                str(SIZE), "--no-progress", "--timeout", "120", check=True)
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(SIZE), "--height",
                    str(SIZE), "-o", str(ref)], check=True)
    d, s = read_png(frame), read_png(ref)
    assert s.std() > 5, "the reference is flat; the comparison would prove nothing"
    assert int((d != s).any(axis=2).sum()) == 0, "the boot scene's capture differs from the sim"
    # remembered, then back to the built-in scene with SCENE=
    assert "SCENE=scenes/mesh.toml as last built" in _make(build)
    _make(build, "SCENE=")
    assert data not in (build / "fw" / "mps2-an385" / "firmware.bin").read_bytes()
