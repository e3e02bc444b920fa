"""The emulated boards behave like boards (issue 10, items 3 and 4):

- `make qemu` / qemu_run.py serves client after client by default, and
  stops after the first link with --once (the old --keep is accepted);
- the firmware sleeps only in the idle wait: `wfi` appears in the image in
  the UART read path and nowhere else (never while rendering, so the
  instruction-count STATS stay exact; test_qemu_counter checks them);
- size limits agree: `info`'s largest frame is what capture takes, the
  default capture size is one the board can do (the lm3s6965evb's OLED is
  128 x 64 while its boot scene is 240 x 240), and a size error names the
  sizes that work, both in the CLI and in the device's own answer.
"""
from __future__ import annotations

import re
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from helpers import BUILD, ROOT, free_port, read_png, require_tool, run_cli
from qemu_helpers import RUNNER, qemu_runner

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

ELF = {b: BUILD / "fw" / b / "firmware.elf" for b in ("mps2-an385", "lm3s6965evb")}


@pytest.fixture(scope="module")
def firmware() -> dict[str, Path]:
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT), "fw-mps2-an385",
                    "fw-lm3s6965evb"], check=True, capture_output=True)
    return ELF


def _runner(elf: Path, log: Path, *opts: str) -> tuple[subprocess.Popen[bytes], str]:
    port = free_port()
    f = open(log, "w")  # noqa: SIM115 - closed with the process
    proc = subprocess.Popen([sys.executable, str(RUNNER), *opts, "--port", str(port),
                             "--timeout", "300", str(elf)], stdout=f, stderr=f, cwd=ROOT)
    deadline = time.monotonic() + 20
    while "link on socket://" not in log.read_text():
        assert proc.poll() is None, log.read_text()
        assert time.monotonic() < deadline, log.read_text()
        time.sleep(0.05)
    return proc, f"socket://127.0.0.1:{port}"


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        proc.wait(timeout=30)


@pytest.mark.parametrize("opts", [(), ("--keep",)], ids=["default", "old-keep"])
def test_runner_serves_client_after_client(firmware: dict[str, Path], tmp_path: Path,
                                           opts: tuple[str, ...]) -> None:
    proc, url = _runner(firmware["mps2-an385"], tmp_path / "q.log", *opts)
    try:
        for _ in range(3):
            assert "board: mps2-an385" in run_cli("info", "--port", url, check=True).stdout
        assert proc.poll() is None, "the runner stopped after a client left"
    finally:
        _stop(proc)


def test_runner_once_stops_after_the_first_link(firmware: dict[str, Path],
                                                tmp_path: Path) -> None:
    proc, url = _runner(firmware["mps2-an385"], tmp_path / "q.log", "--once")
    try:
        assert "board: mps2-an385" in run_cli("info", "--port", url, check=True).stdout
        assert proc.wait(timeout=60) == 0
        assert "stopped (client" in (tmp_path / "q.log").read_text()
    finally:
        _stop(proc)


def _functions_with_wfi(elf: Path) -> set[str]:
    objdump = require_tool("arm-none-eabi-objdump")
    asm = subprocess.run([objdump, "-d", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    found, func = set(), None
    for line in asm.splitlines():
        m = re.match(r"^[0-9a-f]+ <([^>]+)>:", line)
        if m:
            func = m.group(1)
        elif re.search(r"\twfi\b", line):
            found.add(func)
    return found


@pytest.mark.parametrize("board", ["mps2-an385", "lm3s6965evb"])
def test_wfi_only_in_the_idle_wait(firmware: dict[str, Path], board: str) -> None:
    funcs = _functions_with_wfi(firmware[board])
    assert funcs, f"{board}: the firmware never sleeps (no wfi)"
    assert funcs <= {"uart_read", "idle_until_rx"}, funcs


@pytest.fixture(scope="module")
def boards(firmware: dict[str, Path],
           tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    tmp = tmp_path_factory.mktemp("boards")
    with qemu_runner(firmware["mps2-an385"], tmp / "mps2.log") as mps2, \
            qemu_runner(firmware["lm3s6965evb"], tmp / "lm3s.log",
                        "--machine", "lm3s6965evb") as lm3s:
        yield {"mps2-an385": mps2, "lm3s6965evb": lm3s}


def test_lm3s_capture_default_is_the_oled(boards: dict[str, str], tmp_path: Path) -> None:
    url = boards["lm3s6965evb"]
    info = run_cli("info", "--port", url, check=True).stdout
    assert "scene: 240 x 240" in info  # the boot scene is larger than the line buffers
    out = tmp_path / "oled.png"
    run_cli("capture", "--port", url, "-o", str(out), "--no-progress", check=True)
    assert read_png(out).shape == (64, 128, 3)
    r = run_cli("capture", "--port", url, "-o", str(out), "--width", "200")
    assert r.returncode != 0
    assert "at most 128 x 4096" in r.stderr and "--width 128" in r.stderr, r.stderr


def test_mps2_limits_agree(boards: dict[str, str], tmp_path: Path) -> None:
    url = boards["mps2-an385"]
    info = run_cli("info", "--port", url, check=True).stdout
    assert "largest frame: 240 x 240" in info, info
    out = tmp_path / "f.png"
    r = run_cli("capture", "--port", url, "-o", str(out), "--width", "320", "--height", "240")
    assert r.returncode == 2, r.stderr
    assert "missing or failed" not in r.stderr
    assert "at most 240 x 240" in r.stderr and "--width 240 --height 240" in r.stderr, r.stderr
    run_cli("capture", "--port", url, "-o", str(out), "--width", "240", "--height", "120",
            "--no-progress", check=True)
    assert read_png(out).shape == (120, 240, 3)


def test_device_size_error_names_the_limit(boards: dict[str, str]) -> None:
    """The device's own answer, past the host's check."""
    from scanray.client import Client, DeviceError
    from scanray.link import Code

    with Client(boards["mps2-an385"]) as c:
        with pytest.raises(DeviceError) as e:
            c.capture(320, 240)
        assert e.value.code == Code.SIZE
        assert "does not fit the panel: at most 240x240" in e.value.text
    with Client(boards["lm3s6965evb"]) as c:
        with pytest.raises(DeviceError) as e:
            c.capture(129, 10)
        assert e.value.code == Code.SIZE
        assert "over the device's limit: at most 128x4096" in e.value.text
