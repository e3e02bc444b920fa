"""The device subcommands' errors, through the real CLI: every one a clear
`scanray: error: ...` sentence, never a traceback - port missing, busy, no
permission, nothing answers, nothing listening, protocol mismatch, scene too
large for the device, device error packets. A scripted fake device (a tiny
TCP server speaking the protocol) stands in where the simulator cannot
misbehave on purpose; `stats` on an instruction-counting board prints
`instructions per pixel`. Also what `orbit` circles (issue 22), with the
simulator as the device.
"""

from __future__ import annotations

import errno
import os
import re
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import serial
from PIL import Image

from device_helpers import FakeDevice, SimDevice, assert_user_error, hello_payload
from helpers import ROOT, SIM, read_png, require_file, require_tool, run_cli
from scanray.client import _open_error
from scanray.link import T

CLASSIC = ROOT / "scenes" / "classic.toml"


def test_port_missing() -> None:
    p = run_cli("info", "--port", "/dev/ttyscanray-nonexistent", "--timeout", "0.2")
    assert_user_error(p, "does not exist", "scanray ports")


def test_nothing_listening() -> None:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    p = run_cli("info", "--port", f"socket://127.0.0.1:{port}")
    assert_user_error(p, "nothing is listening")


def test_nothing_answers_on_a_silent_pty() -> None:
    master, slave = os.openpty()
    try:
        t0 = time.monotonic()
        p = run_cli("info", "--port", os.ttyname(slave), "--timeout", "0.1", "--retries", "2")
        took = time.monotonic() - t0
        assert_user_error(p, "nothing answers", "powered", "3 tries")
        assert took < 10
    finally:
        os.close(master)
        os.close(slave)


def test_port_busy() -> None:
    require_file(SIM, "run `make` first")
    with SimDevice("pty") as d:
        holder = serial.Serial(d.url, exclusive=True)
        try:
            p = run_cli("info", "--port", d.url)
            assert_user_error(p, "busy")
        finally:
            holder.close()
        assert run_cli("info", "--port", d.url).returncode == 0


def test_permission_message() -> None:
    msg = _open_error("/dev/ttyACM0", serial.SerialException(errno.EACCES, "Permission denied"))
    assert "dialout" in msg and "usermod" in msg
    master, slave = os.openpty()
    path = os.ttyname(slave)
    try:
        os.chmod(path, 0)
        if os.geteuid() == 0:
            # root opens anything: run the CLI without the capabilities that allow it
            setpriv = require_tool("setpriv")
            env = dict(os.environ)
            env.pop("SCANRAY_PORT", None)
            p = subprocess.run([setpriv, "--bounding-set=-dac_override,-dac_read_search", "--",
                                sys.executable, "-m", "scanray", "info", "--port", path],
                               capture_output=True, text=True, timeout=60, env=env,
                               check=False, stdin=subprocess.DEVNULL)
        else:
            p = run_cli("info", "--port", path)
        assert_user_error(p, "no permission", "dialout")
    finally:
        os.close(master)
        os.close(slave)


def test_protocol_mismatch(fake: Callable[..., FakeDevice]) -> None:
    d = fake(lambda t, s, p: [(t | 0x80, hello_payload(version=2))] if t == T.HELLO else [])
    p = run_cli("info", "--port", d.url, "--timeout", "0.3")
    assert_user_error(p, "version 2", "version 1", "mismatch")


def test_scene_larger_than_capacity(fake: Callable[..., FakeDevice]) -> None:
    d = fake(lambda t, s, p: [(t | 0x80, hello_payload(capacity=100))] if t == T.HELLO else [])
    p = run_cli("upload", str(CLASSIC), "--port", d.url, "--timeout", "0.3")
    assert_user_error(p, "larger than the 100 bytes", "fake-m3")
    size = int(p.stderr.split("scene is ")[1].split()[0])
    assert size > 100
    # it names the build option and the way round it
    assert f"SCENE_CAPACITY={size}" in p.stderr and "SCENE=" in p.stderr


def test_device_error_is_reported(fake: Callable[..., FakeDevice]) -> None:
    def h(t: int, s: int, p: bytes) -> list[tuple[int, bytes]]:
        if t == T.HELLO:
            return [(t | 0x80, hello_payload())]
        return [(T.ERROR, struct.pack("<Hh", 14, 0) + b"panel bus fault")]

    d = fake(h)
    p = run_cli("capture", "--port", d.url, "-o", "/tmp/never-written.png", "--timeout", "0.3")
    assert_user_error(p, "panel is missing or failed", "device said: panel bus fault")


def test_sim_device_error_through_cli() -> None:
    require_file(SIM, "run `make` first")
    with SimDevice("tcp") as d:
        p = run_cli("camera", "--port", d.url, "--position", "1e9", "0", "0", "--look-at", "0", "0",
                    "0")
        assert_user_error(p, "outside the scene's range", "device said")
        p = run_cli("capture", "--port", d.url, "-o", "x.jpg")
        assert_user_error(p, ".png")
        p = run_cli("capture", "--port", d.url, "-o", "/nonexistent-dir/x.png")
        assert_user_error(p, "does not exist")
        p = run_cli("capture", "--port", d.url, "-o", "/tmp/x.png", "--width", "4000")
        assert_user_error(p, "at most 320")


def test_stats_counts_instructions(fake: Callable[..., FakeDevice]) -> None:
    stats = struct.pack("<BBBBHHHHIIIIIII", 1, 2, 1, 1, 240, 240, 240, 0, 60_000_000, 2,
                        70_000, 90_000, 3, 42, 0)

    def h(t: int, s: int, p: bytes) -> list[tuple[int, bytes]]:
        if t == T.HELLO:
            return [(t | 0x80, hello_payload())]
        if t == T.STATS:
            return [(t | 0x80, stats)]
        return []

    d = fake(h)
    p = run_cli("stats", "--port", d.url, "--timeout", "0.3")
    assert p.returncode == 0, p.stderr
    lines = dict(line.split(": ", 1) for line in p.stdout.splitlines())
    assert lines["instructions"] == str(120_000_000)
    assert lines["instructions per pixel"] == f"{120_000_000 / 57600:.1f}"
    assert lines["rays"] == "70000"
    assert lines["board"] == "fake-m3"


@pytest.mark.parametrize("mhz", [125, 200, 0])
def test_stats_gives_frame_time_at_the_clock(fake: Callable[..., FakeDevice], mhz: int) -> None:
    """A cycle-counting board (the RP2040) gives its clock at STATS offset
    10: the frame's whole cycles become milliseconds at that clock; a
    device that leaves the old reserved 0 there gets no milliseconds."""
    frame_ticks = 11_521_875  # x 16 = 184,350,000 cycles
    stats = struct.pack("<BBBBHHHHIIIIIII", 1, 2, 2, 1, 240, 240, 240, mhz, 11_000_000, 16,
                        70_000, 90_000, 0, 42, frame_ticks)

    def h(t: int, s: int, p: bytes) -> list[tuple[int, bytes]]:
        if t == T.HELLO:
            return [(t | 0x80, hello_payload())]
        if t == T.STATS:
            return [(t | 0x80, stats)]
        return []

    d = fake(h)
    p = run_cli("stats", "--port", d.url, "--timeout", "0.3")
    assert p.returncode == 0, p.stderr
    lines = dict(line.split(": ", 1) for line in p.stdout.splitlines())
    assert lines["cycles per pixel"] == f"{176_000_000 / 57600:.1f}"
    cycles = frame_ticks * 16
    if mhz:
        ms = cycles / (mhz * 1000)
        assert lines["frame time"].startswith(f"{ms:,.0f} ms at {mhz} MHz = "), lines
        assert f"{1000 / ms:.3g} fps" in lines["frame time"]
        assert f"({cycles:,} cycles; {cycles / 57600:,.0f} cycles/px)" in lines["frame time"]
    else:
        assert lines["frame time"].startswith("unknown: the device does not give its clock")
        assert " ms" not in lines["frame time"]


@pytest.mark.parametrize("counter", ["instructions", "cycles", "none"])
def test_stats_gives_the_first_full_picture(fake: Callable[..., FakeDevice],
                                            counter: str) -> None:
    """A progressive frame's pass-1 ticks (STATS offset 44) become the time
    to the first full-screen picture, in the board's counter (ms at the
    clock on a cycle-counting board) and as a part of the whole frame; a
    plain frame (0 there) gets no such line."""
    kind = {"instructions": 1, "cycles": 2, "none": 1}[counter]
    pass1 = 0 if counter == "none" else 1_500_000
    frame_ticks = 12_000_000
    stats = struct.pack("<BBBBHHHHIIIIIIIII", 1, 2, kind, 1, 240, 240, 240, 125,
                        11_000_000, 16, 70_000, 90_000, 0, 42, frame_ticks, 0, pass1)

    def h(t: int, s: int, p: bytes) -> list[tuple[int, bytes]]:
        if t == T.HELLO:
            return [(t | 0x80, hello_payload())]
        if t == T.STATS:
            return [(t | 0x80, stats)]
        return []

    d = fake(h)
    p = run_cli("stats", "--port", d.url, "--timeout", "0.3")
    assert p.returncode == 0, p.stderr
    lines = dict(line.split(": ", 1) for line in p.stdout.splitlines())
    if counter == "none":
        assert "first full picture" not in lines
        assert lines["frame instructions"] == f"{frame_ticks * 16} (render + panel/link)"
        return
    first = lines["first full picture"]
    assert first.endswith(" (0.125 of the frame)"), first
    if counter == "instructions":
        assert first.startswith(f"{pass1 * 16:,} instructions"), first
    else:
        ms = pass1 * 16 / 125_000
        assert first.startswith(f"{pass1 * 16:,} cycles = {ms:,.0f} ms at 125 MHz"), first


def test_garbage_only_device(fake: Callable[..., FakeDevice]) -> None:
    """A port where something else talks (wrong baud rate): a clear error, soon."""
    d = fake(lambda t, s, p: [(t, b"")])  # echoes requests: never a response type
    t0 = time.monotonic()
    p = run_cli("info", "--port", d.url, "--timeout", "0.1", "--retries", "1")
    assert_user_error(p, "nothing answers")
    assert time.monotonic() - t0 < 10


def test_bad_url_and_ports() -> None:
    assert_user_error(run_cli("info", "--port", "nosuch://x"), "cannot open")
    p = run_cli("ports")
    assert p.returncode == 0 and "Traceback" not in p.stderr
    p = run_cli("capture", "--port", "socket://127.0.0.1:1", "-o", "x.png", "--retries", "-1")
    assert_user_error(p, "--retries")


def test_auto_without_boards(tmp_path: Path) -> None:
    from scanray.device_commands import list_ports

    if any(p.likely for p in list_ports()):
        pytest.skip("this machine has a USB serial port; auto would probe it")
    assert_user_error(run_cli("info", "--port", "auto"), "no serial port looks like a board")


def test_second_host_is_told_busy() -> None:
    """The simulator serves one host at a time; a second one hears BUSY at once."""
    require_file(SIM, "run `make` first")
    from scanray.client import Client

    with SimDevice("tcp") as d, Client(d.url) as first:
        t0 = time.monotonic()
        p = run_cli("info", "--port", d.url)
        assert_user_error(p, "busy", "another host")
        assert time.monotonic() - t0 < 10
        assert first.ping(b"still mine") == b"still mine"
    with SimDevice("tcp") as d:
        for _ in range(5):  # one host after another is not "busy"
            with Client(d.url) as c:
                assert c.ping(b"x") == b"x"


#: a camera whose look_at (0, 1, 0) is not where its view meets y = 0 (0, 0, 6)
ORBIT_SCENE = """
[render]
width = 24
height = 18
[camera]
position = [0, 2, -6]
look_at = [0, 1, 0]
[[light]]
position = [3, 5, -3]
[[sphere]]
center = [0, 1, 0]
radius = 1
[[box]]
center = [1.5, 0.5, 0]
size = [0.5, 1, 0.5]
[[plane]]
normal = [0, 1, 0]
offset = 0
"""


def _orbit(url: str, out: Path, *extra: str) -> tuple[list[float], str]:
    """Two frames (the camera, then across the centre) as APNG; the centre and
    the reason the summary line gives for it."""
    p = run_cli("orbit", "--port", url, "--frames", "2", "-o", str(out), "--no-progress", *extra,
                timeout=120)
    assert p.returncode == 0, p.stderr
    m = re.search(r"around (\S+) (\S+) (\S+) \((.*)\)$", p.stdout.strip())
    assert m, p.stdout
    return [float(m.group(i)) for i in (1, 2, 3)], m.group(4)


def _frames(apng: Path) -> list[np.ndarray]:
    with Image.open(apng) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")))
    return out


def _capture_from(url: str, out: Path, position: str, look_at: str) -> np.ndarray:
    for args in (["camera", "--position", *position.split(), "--look-at", *look_at.split()],
                 ["capture", "-o", str(out), "--no-progress"]):
        run_cli(*args, "--port", url, check=True, timeout=120)
    return read_png(out)


def test_orbit_circles_the_scenes_look_at(tmp_path: Path) -> None:
    require_file(SIM, "run `make` first")
    scene = tmp_path / "s.toml"
    scene.write_text(ORBIT_SCENE)
    with SimDevice("tcp") as d:
        run_cli("upload", str(scene), "--port", d.url, "--no-progress", check=True)
        # the device reports the view direction of an uploaded scene, no target: without
        # --scene, the fallback, and the summary says it is one
        centre, why = _orbit(d.url, tmp_path / "guess.png")
        assert np.allclose(centre, [0, 0, 6], atol=1e-3), centre
        assert why.startswith("where the view meets y = 0: the device knows no target"), why

        run_cli("upload", str(scene), "--port", d.url, "--no-progress", check=True)
        centre, why = _orbit(d.url, tmp_path / "orbit.png", "--scene", str(scene))
        assert np.allclose(centre, [0, 1, 0], atol=1e-3) and why == "the scene's look_at"
        frames = _frames(tmp_path / "orbit.png")
        # the camera put back: where it was, now with the look_at as its target
        cam = run_cli("camera", "--port", d.url, check=True)
        lines = dict(line.split(": ", 1) for line in cam.stdout.splitlines())
        assert np.allclose([float(x) for x in lines["position"].split()], [0, 2, -6], atol=1e-3)
        assert np.allclose([float(x) for x in lines["look at"].split()], [0, 1, 0], atol=1e-3)
        # so the next orbit circles the same point, as the device's target
        centre, why = _orbit(d.url, tmp_path / "again.png")
        assert np.allclose(centre, [0, 1, 0], atol=1e-3) and why == "the camera's target"
        # the frames are the camera looking at the look_at from both sides of it
        assert len(frames) == 2
        assert np.array_equal(frames[0], _capture_from(d.url, tmp_path / "a.png", "0 2 -6",
                                                       "0 1 0"))
        assert np.array_equal(frames[1], _capture_from(d.url, tmp_path / "b.png", "0 2 6",
                                                       "0 1 0"))
        # a target set by `camera --look-at` wins over the scene's
        run_cli("camera", "--port", d.url, "--look-at", "1", "0.5", "0", check=True)
        centre, why = _orbit(d.url, tmp_path / "box.png", "--scene", str(scene))
        assert np.allclose(centre, [1, 0.5, 0], atol=1e-3) and why == "the camera's target"
        # a compiled blob tells its look_at too
        blob = tmp_path / "s.srb"
        run_cli("compile", str(scene), "-o", str(blob), check=True)
        run_cli("upload", str(blob), "--port", d.url, "--no-progress", check=True)
        centre, why = _orbit(d.url, tmp_path / "blob.png", "--scene", str(blob))
        assert np.allclose(centre, [0, 1, 0], atol=1e-3) and why == "the scene's look_at"
        # --scene must be the scene the device runs
        p = run_cli("orbit", "--port", d.url, "-o", str(tmp_path / "x.gif"), "--scene",
                    str(CLASSIC), "--no-progress")
        assert_user_error(p, f"--scene {CLASSIC}: the device runs another scene",
                          "upload it first")
        assert not (tmp_path / "x.gif").exists()


def _fake_port(device: str, vid: int | None = None, pid: int | None = None,
               manufacturer: str | None = None, product: str | None = None):
    from serial.tools.list_ports_common import ListPortInfo

    p = ListPortInfo(device, skip_link_detection=True)
    p.vid, p.pid, p.manufacturer, p.product = vid, pid, manufacturer, product
    p.description = product or "n/a"
    if vid is not None:
        p.hwid = f"USB VID:PID={vid:04X}:{pid:04X}"
    return p


def test_ports_put_scanray_usb_first_and_auto_takes_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """A Pico on its own USB port (2E8A:000A, manufacturer 'scanray') is marked
    and listed first, ahead of other RP2040 serial devices and USB bridges,
    and --port auto tries it first (here the 'port' is the simulator's URL)."""
    require_file(SIM, "run `make` first")
    from serial.tools import list_ports as lp

    from scanray import device_commands as dc

    with SimDevice("tcp") as d:
        fake = [_fake_port("/dev/ttyUSB0", 0x1A86, 0x7523, None, "USB Serial"),
                _fake_port("/dev/ttyACM1", 0x2E8A, 0x000A, "Raspberry Pi", "Pico"),
                _fake_port(d.url, 0x2E8A, 0x000A, "scanray", "scanray rp2040-pico")]
        monkeypatch.setattr(lp, "comports", lambda *a, **k: fake)
        ports = dc.list_ports()
        assert [p.device for p in ports][0] == d.url and ports[0].scanray
        assert "scanray rp2040-pico" in ports[0].description
        assert all(p.likely for p in ports) and not any(p.scanray for p in ports[1:])
        with dc.connect(dc.Link("auto", timeout=2.0)) as c:
            assert c.port_name == d.url and c.info is not None
