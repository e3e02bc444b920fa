"""The real rp2040-pico firmware (Cortex-M0+, bare metal) under the rp2040js
emulator, driven by the real host CLI over socket://: the default image's
link is USB CDC-ACM, enumerated by rp2040js's USB CDC host model and bridged
to TCP by firmware/boards/rp2040-pico/runner.mjs; a LINK=uart image is
checked over UART0 too. Every scene in scenes/ is uploaded
and captured at 96x96 (a reduced size: the emulator runs some 40 M
instructions a second) and must be bit-identical to the simulator's RGB565
render of the same blob. The SPI stream the firmware sends to the panel
(DMA, 16-bit frames, each frame taking its SCK periods: timed mode) is
recorded and decoded by the virtual panel decoder on the host: the glass must
show the same picture. Emulator warnings and firmware faults end the runner
with a failing status, which the fixture checks."""
from __future__ import annotations

import re
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from helpers import SCENES, read_png, run_cli
from rp2040_helpers import DECODE, build, cli, emulator

pytestmark = [pytest.mark.slow, pytest.mark.rp2040, pytest.mark.cross]

SIZE = 96


@pytest.fixture(scope="module")
def board(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path, Path]]:
    build("fw-rp2040-pico", "rp2040-emulator")
    tmp = tmp_path_factory.mktemp("rp2040")
    log, spi = tmp / "runner.log", tmp / "spi.log"
    with emulator(log, "--spi-log", str(spi)) as (url, proc):
        yield url, log, spi
        assert proc.poll() is None, "the runner stopped: " + log.read_text()
    text = log.read_text()
    assert "emulator warning" not in text and "fault" not in text and "SPI:" not in text, text


def test_info_and_clocks(board: tuple[str, Path, Path]) -> None:
    url, log, _ = board
    out = cli("info", "--port", url).stdout
    assert "board: rp2040-pico" in out
    assert "panel: 240 x 240" in out
    assert "instruction-count" not in out  # it counts cycles, not instructions
    text = log.read_text()
    # The emulator derives the clocks from the firmware's XOSC/PLL/divider
    # settings: 125 MHz.
    m = re.search(r"clk_sys (\d+) Hz, clk_peri (\d+) Hz", text)
    assert m, text
    assert int(m.group(1)) == 125_000_000 and int(m.group(2)) == 125_000_000
    # Enumerated over USB: the runner read back the device descriptor (VID:PID),
    # both strings, SET/GET_LINE_CODING and the STALL for the device qualifier.
    assert 'USB 2e8a:000a "scanray" "scanray rp2040-pico", CDC-ACM' in text, text
    assert "(USB CDC-ACM)" in text, text


@pytest.fixture(scope="module")
def uart_board(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The same firmware built with LINK=uart (its own build directory)."""
    tmp = tmp_path_factory.mktemp("rp2040-uart")
    build("rp2040-emulator")
    build(f"BUILD={tmp}", "fw-rp2040-pico", "LINK=uart")
    log = tmp / "runner.log"
    with emulator(log, image=tmp / "fw" / "rp2040-pico" / "firmware.bin") as (url, proc):
        yield url
        assert proc.poll() is None, "the runner stopped: " + log.read_text()
    text = log.read_text()
    assert "(UART0)" in text and "USB" not in text, text
    # 115200 baud within the PL011 divider's 0.01%
    m = re.search(r"UART0 (\d+) baud", text)
    assert m and abs(int(m.group(1)) - 115200) < 115200 * 1e-3, text


def test_the_uart_link_still_works(uart_board: str, sim: Path, tmp_path: Path) -> None:
    scene = next(s for s in SCENES if s.stem == "classic")
    blob = tmp_path / "scene.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    cli("upload", str(scene), "--port", uart_board, "--no-progress")
    frame, ref = tmp_path / "device.png", tmp_path / "sim.png"
    cli("capture", "--port", uart_board, "-o", str(frame), "--width", "48", "--height", "32",
        "--no-progress")
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", "48", "--height", "32",
                    "-o", str(ref)], check=True)
    assert (read_png(frame) == read_png(ref)).all()


@pytest.mark.parametrize("scene", SCENES, ids=[s.stem for s in SCENES])
def test_capture_is_bit_identical_to_the_simulator(board: tuple[str, Path, Path], sim: Path,
                                                   tmp_path: Path, scene: Path) -> None:
    url, _, _ = board
    blob = tmp_path / "scene.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    cli("upload", str(scene), "--port", url, "--no-progress")
    frame = tmp_path / "device.png"
    cli("capture", "--port", url, "-o", str(frame), "--width", str(SIZE), "--height", str(SIZE),
            "--no-progress")
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(SIZE), "--height",
                    str(SIZE), "-o", str(ref)], check=True)
    d, s = read_png(frame), read_png(ref)
    assert d.shape == s.shape == (SIZE, SIZE, 3)
    assert s.std() > 5, "the reference is flat; the comparison would prove nothing"
    bad = int((d != s).any(axis=2).sum())
    assert bad == 0, f"{scene.name}: {bad} of {SIZE * SIZE} pixels differ between RP2040 and sim"
    stats = cli("stats", "--port", url).stdout
    m = re.search(r"^cycles per pixel: ([0-9.]+)$", stats, re.MULTILINE)
    assert m and float(m.group(1)) > 50, stats
    assert f"frame: {SIZE} x {SIZE}" in stats


def test_glass_from_the_spi_stream_is_the_render(board: tuple[str, Path, Path], sim: Path,
                                                 tmp_path: Path) -> None:
    from scanray.device_commands import rgb565_to_rgb888
    url, _, spi = board
    scene = next(s for s in SCENES if s.stem == "classic")
    blob = tmp_path / "scene.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    cli("upload", str(scene), "--port", url, "--no-progress")
    cli("capture", "--port", url, "-o", str(tmp_path / "device.png"), "--width", str(SIZE),
            "--height", str(SIZE), "--show", "--no-progress")
    # The runner writes the log when a client leaves: it now holds the boot
    # (reset, init sequence) and every frame shown since.
    glass = tmp_path / "glass.raw"
    r = subprocess.run([str(DECODE), "st7789-240x240", "0", str(spi), str(glass), str(SIZE),
                        str(SIZE)], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    raw = glass.read_bytes()
    rows = [raw[y * SIZE * 2:(y + 1) * SIZE * 2] for y in range(SIZE)]
    g = rgb565_to_rgb888(rows, SIZE)
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(SIZE), "--height",
                    str(SIZE), "-o", str(ref)], check=True)
    s = read_png(ref)
    assert s.std() > 5
    bad = int((np.asarray(g) != s).any(axis=2).sum())
    assert bad == 0, f"{bad} of {SIZE * SIZE} glass pixels differ from the render"


def test_usb_flow_control_holds_the_host_off_and_loses_nothing(tmp_path: Path) -> None:
    """32 PINGs of 500 bytes sent at once (16 KB, far more than the device's
    256-byte receive ring): the device parks its bulk OUT endpoint while the ring
    is full, so the host model is held off (NAKed), and every PING is answered
    with its bytes intact, in order."""
    import socket

    from scanray import link
    from scanray.link import T

    build("fw-rp2040-pico", "rp2040-emulator")
    log = tmp_path / "runner.log"
    pings = [bytes((i * 7 + k) & 0xFF for k in range(500)) for i in range(32)]
    with emulator(log) as (url, _proc):
        host, port = url.removeprefix("socket://").rsplit(":", 1)
        with socket.create_connection((host, int(port)), timeout=120) as s:
            s.sendall(b"".join(link.encode(T.PING, 100 + i, p) for i, p in enumerate(pings)))
            dec, got = link.Decoder(), []
            while len(got) < len(pings):
                data = s.recv(65536)
                assert data, "the link closed"
                got += [p for p in dec.feed(data) if not isinstance(p, link.FrameError)]
    assert [(p.type, p.seq, p.payload) for p in got] == \
        [(T.PING | T.RESPONSE, 100 + i, p) for i, p in enumerate(pings)]
    m = re.search(r"host held off (\d+) times", log.read_text())
    assert m and int(m.group(1)) > 0, log.read_text()


@pytest.mark.parametrize("name", ["classic", "mesh"])
def test_adaptive_capture_is_bit_identical_to_the_simulator(board: tuple[str, Path, Path],
                                                            sim: Path, tmp_path: Path,
                                                            name: str) -> None:
    """Adaptive sampling on the Cortex-M0+ gives the simulator's adaptive
    image, bit for bit, with fewer rays than the full capture."""
    url, _, _ = board
    scene = next(s for s in SCENES if s.stem == name)
    blob = tmp_path / "scene.srb"
    run_cli("compile", str(scene), "-o", str(blob), check=True)
    cli("upload", str(scene), "--port", url, "--no-progress")
    rays = {}
    for flag in ("--no-adaptive", "--adaptive"):
        frame = tmp_path / f"device{flag}.png"
        cli("capture", "--port", url, "-o", str(frame), "--width", str(SIZE), "--height",
            str(SIZE), "--no-progress", flag)
        ref = tmp_path / f"sim{flag}.png"
        subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(SIZE),
                        "--height", str(SIZE), flag, "-o", str(ref)], check=True)
        bad = int((read_png(frame) != read_png(ref)).any(axis=2).sum())
        assert bad == 0, f"{name} {flag}: {bad} of {SIZE * SIZE} pixels differ from the sim"
        m = re.search(r"^rays: (\d+)$", cli("stats", "--port", url).stdout, re.MULTILINE)
        assert m, "no rays in STATS"
        rays[flag] = int(m.group(1))
    assert rays["--adaptive"] < 0.75 * rays["--no-adaptive"], rays
