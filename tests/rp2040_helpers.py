"""Shared pieces of the rp2040-pico tests (test_rp2040_*.py): the image and
the emulator built by make, and the emulator runner
(firmware/boards/rp2040-pico/runner.mjs) started and stopped around a block."""
from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from helpers import BUILD, ROOT, free_port, require_tool, run_cli

OUT = BUILD / "fw" / "rp2040-pico"
IMAGE = OUT / "firmware.bin"
UF2 = OUT / "firmware.uf2"
BOOTROM = OUT / "bootrom.bin"
DECODE = OUT / "spi_decode"
MODULES = BUILD / "rp2040-node" / "node_modules"
RUNNER = ROOT / "firmware" / "boards" / "rp2040-pico" / "runner.mjs"


def build(*targets: str) -> None:
    """make the targets (the image, the emulator), needing their tools."""
    require_tool("arm-none-eabi-gcc")
    if "rp2040-emulator" in targets:
        require_tool("node")
        require_tool("npm")
    r = subprocess.run(["make", "--no-print-directory", "-s", *targets], cwd=ROOT,
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stdout + r.stderr


def runner_command(image: Path, port: int, *options: str) -> list[str]:
    return ["node", str(RUNNER), "--modules", str(MODULES), "--bootrom", str(BOOTROM), "--port",
            str(port), *options, str(image)]


@contextmanager
def emulator(log: Path, *options: str, image: Path = IMAGE,
             timeout: int = 900) -> Iterator[tuple[str, subprocess.Popen]]:
    """The image under the emulator, serving client after client, booted (its
    first answer seen); yields its socket:// URL and the process. Stopped and
    waited for when the block ends."""
    port = free_port()
    with open(log, "w") as f:
        proc = subprocess.Popen(runner_command(image, port, "--keep", "--timeout", str(timeout),
                                               *options), stdout=f, stderr=f, cwd=ROOT)
    try:
        deadline = time.monotonic() + 20
        while "link on socket://" not in log.read_text():
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "rp2040 runner did not come up: " + log.read_text()
            time.sleep(0.05)
        url = f"socket://127.0.0.1:{port}"
        # The emulated chip runs only while a client is connected, and it
        # renders its boot scene before it serves the link: wait for its
        # own first answer (seconds of emulation, longer on a loaded
        # machine) once, so that no test's first command races the boot.
        run_cli("info", "--port", url, "--timeout", "30", check=True, timeout=600)
        yield url, proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
