"""The device subcommands: ports, info, upload, capture, camera, stats, orbit.

One typed function per subcommand does the work over `client.Client` and
returns what happened (never prints, never exits); cli.py declares their
arguments and its `main()` is the only place that turns a `ScanrayError`
into `scanray: error: ...`.

`--port` takes a device path, `auto` (probe the ports that look like a
board), or any pyserial URL (socket://, rfc2217://, loop://); the default
is $SCANRAY_PORT, else auto.
"""

from __future__ import annotations

import io
import math
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy, Pillow and tqdm load on first use: every CLI call would pay for them
    import numpy as np
    from PIL import Image

from . import link
from .client import (
    DEFAULT_BAUD,
    DEFAULT_RETRIES,
    DEFAULT_TIMEOUT,
    FEAT_OPTIONS,
    Camera,
    Client,
    Info,
    LinkError,
    Stats,
    display_warnings,
)
from .errors import ScanrayError

#: USB vendor ids of serial bridges and MCU boards scanray runs on.
BOARD_VIDS = {
    0x0483: "STMicroelectronics", 0x1A86: "WCH (CH340)", 0x10C4: "Silicon Labs (CP210x)",
    0x0403: "FTDI", 0x2E8A: "Raspberry Pi", 0x239A: "Adafruit", 0x303A: "Espressif",
    0x1366: "SEGGER J-Link", 0x0D28: "Arm DAPLink", 0x1209: "pid.codes", 0x16C0: "Teensy",
}


#: What scanray firmware on a USB port calls itself (USB manufacturer string):
#: the rp2040-pico's own CDC-ACM port (VID:PID 2E8A:000A, shared with every
#: RP2040 CDC serial device, so the string tells it apart).
SCANRAY_USB_MANUFACTURER = "scanray"


@dataclass(frozen=True)
class PortInfo:
    device: str
    description: str
    hwid: str
    likely: bool
    #: the port is scanray firmware's own USB port (its manufacturer string)
    scanray: bool = False


@dataclass(frozen=True)
class Link:
    port: str
    timeout: float = DEFAULT_TIMEOUT
    retries: int = DEFAULT_RETRIES
    baud: int = DEFAULT_BAUD


# ------------------------------------------------------------ ports


def list_ports() -> list[PortInfo]:
    """Serial ports on this machine, scanray's own USB ports first; `likely`
    marks the ones that look like a board, `scanray` the ones whose USB
    manufacturer string says scanray firmware runs there."""
    from serial.tools import list_ports as lp

    out = []
    for p in lp.comports():
        name = os.path.basename(p.device)
        ours = (p.manufacturer or "").strip().lower() == SCANRAY_USB_MANUFACTURER
        likely = ours or (p.vid in BOARD_VIDS) or name.startswith(("ttyACM", "ttyUSB", "cu.usb",
                                                                   "tty.usb", "COM"))
        desc = p.description if p.description and p.description != "n/a" else ""
        if ours and p.product and p.product not in desc:
            desc = f"{p.product} {desc}".strip()
        if p.vid in BOARD_VIDS and BOARD_VIDS[p.vid] not in desc:
            desc = f"{desc} [{BOARD_VIDS[p.vid]}]".strip()
        out.append(PortInfo(p.device, desc, p.hwid or "", likely, ours))
    return sorted(out, key=lambda p: (not p.scanray, p.device))


def _auto_port(lk: Link) -> Client:
    candidates = [p.device for p in list_ports() if p.likely]  # scanray's own first
    if not candidates:
        raise LinkError("--port auto: no serial port looks like a board (no USB serial "
                        "device is plugged in); give --port PATH or a URL such as "
                        "socket://127.0.0.1:4444 for the simulator")
    problems = []
    for dev in candidates:
        try:
            return Client(dev, timeout=min(lk.timeout, 0.5), retries=1, baudrate=lk.baud)
        except ScanrayError as e:
            problems.append(f"{dev}: {e}")
    raise LinkError("--port auto: no scanray device answered on " +
                    ", ".join(candidates) + "\n  " + "\n  ".join(problems))


def _say_waiting(text: str) -> None:
    """The handshake's note that nothing has answered yet (within a second)."""
    print(f"scanray: {text}", file=sys.stderr, flush=True)


@contextmanager
def connect(lk: Link) -> Iterator[Client]:
    """An open, handshaken client for lk.port ('auto' probes)."""
    if lk.port == "auto":
        c = _auto_port(lk)
        c.timeout, c.retries = lk.timeout, lk.retries
    else:
        c = Client(lk.port, timeout=lk.timeout, retries=lk.retries, baudrate=lk.baud,
                   on_wait=_say_waiting)
    try:
        yield c
    finally:
        c.close()


# ------------------------------------------------------------ info / stats


def info(lk: Link) -> tuple[str, Info]:
    with connect(lk) as c:
        assert c.info is not None
        return c.port_name, c.info


def info_lines(port: str, i: Info) -> list[tuple[str, str]]:
    feats = [n for bit, n in ((link.FEAT_CAPTURE, "capture"), (link.FEAT_PANEL, "panel"),
                              (link.FEAT_GLASS, "glass"), (link.FEAT_CAMERA, "camera"),
                              (link.FEAT_RLE, "rle"),
                              (link.FEAT_INSTRUCTIONS, "instruction-count"),
                              (FEAT_OPTIONS, "render-options"),
                              (link.FEAT_ADAPTIVE, "adaptive"),
                              (link.FEAT_PROGRESSIVE, "progressive"))
             if i.features & bit]
    panel = f"{i.panel_width} x {i.panel_height} RGB565" if i.has(link.FEAT_PANEL) else "none"
    return [
        ("port", port), ("board", i.board), ("firmware", i.firmware),
        ("protocol", str(i.protocol)), ("panel", panel),
        ("scene capacity", f"{i.capacity} bytes"),
        ("largest frame", f"{i.max_width} x {i.max_height}"
         + (" (capture reads the glass)" if i.has(link.FEAT_GLASS) else "")),
        ("scene", f"{i.scene_width} x {i.scene_height}, crc32 {i.scene_crc:08x}"),
        ("features", ", ".join(feats) or "none"),
    ]


def frame_time(cycles: int, px: int, mhz: int) -> str:
    """A frame's whole cycles (render, bus and link) as milliseconds and
    frames per second at the board's clock, e.g. "1,475 ms at 125 MHz =
    0.68 fps (184,350,000 cycles; 3,200 cycles/px)"."""
    per_px = f"; {cycles / px:,.0f} cycles/px" if px else ""
    if not mhz:
        return f"unknown: the device does not give its clock ({cycles:,} cycles{per_px})"
    ms = cycles / (mhz * 1000.0)
    fps = f" = {1000.0 / ms:.3g} fps" if ms > 0 else ""
    num = f"{ms:,.0f}" if ms >= 100 else f"{ms:.3g}"
    return f"{num} ms at {mhz} MHz{fps} ({cycles:,} cycles{per_px})"


def first_picture(s: Stats) -> str:
    """How long a progressive frame took to put its first full-screen
    picture (the end of pass 1) on the panel, in the board's counter, e.g.
    "23,000,000 cycles = 184 ms at 125 MHz (0.125 of the frame)"."""
    scale = max(1, s.scale)
    n = s.pass1_ticks * scale
    part = f" ({s.pass1_ticks / s.frame_ticks:.3f} of the frame)" if s.frame_ticks else ""
    if s.counts_instructions:
        return f"{n:,} instructions{part}"
    if s.counts_cycles:
        if not s.clock_mhz:
            return f"{n:,} cycles{part}"
        ms = n / (s.clock_mhz * 1000.0)
        return f"{n:,} cycles = {ms:,.0f} ms at {s.clock_mhz} MHz{part}" if ms >= 100 else \
            f"{n:,} cycles = {ms:.3g} ms at {s.clock_mhz} MHz{part}"
    return f"{n / 1000:.3f} ms{part}"


def stats(lk: Link) -> list[tuple[str, str]]:
    """The device's figures for the last frame, as (name, value) lines."""
    with connect(lk) as c:
        s = c.stats()
        assert c.info is not None
        board = c.info.board
    out = [("board", board)]
    if not s.valid:
        out.append(("frame", "none yet (run scanray capture first)"))
    else:
        px = s.width * s.lines
        out += [("frame", f"{s.width} x {s.height} ({s.kind})"), ("lines", str(s.lines)),
                ("pixels", str(px)), ("rays", str(s.rays)),
                ("rays per pixel", f"{s.rays / px:.3f}" if px else "-"),
                ("ray-object tests", str(s.tests))]
        total = s.ticks * max(1, s.scale)
        if not s.has_counter:
            out.append(("time", "not measured (the board has no counter)"))
        elif s.counts_cycles:
            out += [("cycles", str(total)),
                    ("cycles per pixel", f"{total / px:.1f}" if px else "-")]
            if s.frame_ticks:
                out.append(("frame cycles", f"{s.frame_ticks * max(1, s.scale)} "
                                            f"(render + panel/link)"))
                out.append(("frame time", frame_time(s.frame_ticks * max(1, s.scale), px,
                                                     s.clock_mhz)))
        elif s.counts_instructions:
            out += [("instructions", str(total)),
                    ("instructions per pixel", f"{total / px:.1f}" if px else "-")]
            if s.frame_ticks:
                out.append(("frame instructions", f"{s.frame_ticks * max(1, s.scale)} "
                                                  f"(render + panel/link)"))
        else:
            out += [("render time", f"{total / 1000:.3f} ms"),
                    ("time per pixel", f"{total / px:.3f} us" if px else "-")]
            if s.frame_ticks:
                out.append(("frame time", f"{s.frame_ticks * max(1, s.scale) / 1000:.3f} ms "
                                          f"(render + panel/link)"))
        if s.has_counter and s.pass1_ticks:
            out.append(("first full picture", first_picture(s)))
    out += [("damaged frames received", str(s.bad_frames)), ("packets handled", str(s.packets))]
    return out


# ------------------------------------------------------------ upload


@dataclass(frozen=True)
class UploadResult:
    port: str
    board: str
    size: int
    capacity: int
    width: int
    height: int
    crc: int
    #: what the scene asks for that the device cannot do (one sentence each)
    warnings: tuple[str, ...] = ()


def upload(lk: Link, scene: Path, progress: bool = True, show: bool = False) -> UploadResult:
    """Compile `scene`, upload it in chunks and commit it atomically."""
    from .commands import compile_file, read_blob

    blob = read_blob(scene)  # a blob compiled by `scanray compile` goes as it is
    if blob is None:
        blob = compile_file(scene).blob
    return upload_blob(lk, blob, progress, show)


def upload_blob(lk: Link, blob: bytes, progress: bool = True, show: bool = False) -> UploadResult:
    from tqdm import tqdm
    with connect(lk) as c:
        assert c.info is not None
        bar = tqdm(total=len(blob), unit="B", unit_scale=True, desc="upload",
                   disable=None if progress else True, leave=False, file=sys.stderr)
        try:
            c.upload(blob, bar.update)
        finally:
            bar.close()
        if show:
            c.render()
        i = c.info
        return UploadResult(c.port_name, i.board, len(blob), i.capacity, i.scene_width,
                            i.scene_height, i.scene_crc, tuple(display_warnings(blob, i)))


# ------------------------------------------------------------ capture


def rgb565_to_rgb888(rows: list[bytes], width: int) -> np.ndarray:
    """Rows of little-endian RGB565 to an (h, w, 3) uint8 array, expanded as the
    simulator's --format rgb565 does: r8 = (r5*255+15)//31, g8 = (g6*255+31)//63."""
    import numpy as np
    a = np.frombuffer(b"".join(rows), dtype="<u2").astype(np.uint32).reshape(len(rows), width)
    r = ((a >> 11) & 31) * 255 + 15
    g = ((a >> 5) & 63) * 255 + 31
    b = (a & 31) * 255 + 15
    return np.stack([r // 31, g // 63, b // 31], axis=-1).astype(np.uint8)


def _png_bytes(img: Image.Image) -> bytes:
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


def _check_output(output: Path, exts: tuple[str, ...]) -> None:
    if output.suffix.lower() not in exts:
        raise ScanrayError(f"-o {output}: the file name must end in {' or '.join(exts)}")
    parent = output.parent if str(output.parent) else Path(".")
    if not parent.is_dir():
        raise ScanrayError(f"-o {output}: the folder {parent} does not exist")


@dataclass(frozen=True)
class CaptureResult:
    port: str
    output: Path
    width: int
    height: int
    retries: int
    wire_bytes: int
    payload_bytes: int


def capture(lk: Link, output: Path, width: int = 0, height: int = 0, progress: bool = True,
            show: bool = False, rle: bool | None = None, samples: int | None = None,
            dither: bool | None = None, adaptive: bool | None = None,
            progressive: bool | None = None) -> CaptureResult:
    """Render on the device, stream the frame back, write it as PNG. `samples`,
    `dither`, `adaptive` and `progressive` override the scene's render keys."""
    from PIL import Image
    from tqdm import tqdm

    from .commands import write_atomic

    _check_output(output, (".png",))
    with connect(lk) as c:
        assert c.info is not None
        _check_size(c.info, width, height, show)
        h = height or c.info.default_frame(show)[1]
        bar = tqdm(total=h, unit="line", desc="capture", disable=None if progress else True,
                   leave=False, file=sys.stderr)
        try:
            f = c.capture(width, height, show=show, progress=bar.update, rle=rle,
                          samples=samples, dither=dither, adaptive=adaptive,
                          progressive=progressive)
        finally:
            bar.close()
    write_atomic(output, _png_bytes(Image.fromarray(rgb565_to_rgb888(f.rows, f.width), "RGB")))
    return CaptureResult(c.port_name, output, f.width, f.height, f.retries, f.wire_bytes,
                         f.payload_bytes)


def _check_size(i: Info, width: int, height: int, show: bool = False) -> None:
    mw, mh = i.frame_limit(show)
    if (width and width > mw) or (height and height > mh):
        where = " (the panel's glass)" if i.has(link.FEAT_GLASS) or show else ""
        raise ScanrayError(f"--width {width or i.default_frame(show)[0]} --height "
                           f"{height or i.default_frame(show)[1]}: this device ({i.board}) "
                           f"renders frames of at most {mw} x {mh}{where}; e.g. --width "
                           f"{min(width or mw, mw)} --height {min(height or mh, mh)}")


# ------------------------------------------------------------ camera / orbit


def camera(lk: Link, position: tuple[float, float, float] | None,
           look_at: tuple[float, float, float] | None,
           up: tuple[float, float, float] | None = None, fov: float | None = None,
           show: bool = False) -> Camera:
    with connect(lk) as c:
        cam = c.camera(position, look_at, up, fov)
        if show:
            c.render()
        return cam


def camera_lines(cam: Camera) -> list[tuple[str, str]]:
    def v(t: tuple[float, float, float]) -> str:
        return " ".join(f"{x:.6g}" for x in t)

    out = [("position", v(cam.position))]
    if cam.look_at is not None:
        out.append(("look at", v(cam.look_at)))
    out += [("forward", v(cam.forward)), ("up", v(cam.up)),
            ("fov", f"{math.degrees(2 * math.atan(cam.tan_half_fov)):.4g} degrees")]
    return out


@dataclass(frozen=True)
class OrbitResult:
    port: str
    output: Path
    frames: int
    width: int
    height: int
    center: tuple[float, float, float]
    #: where the centre came from, for the summary line ("the camera's target", ...)
    source: str


Vec3 = tuple[float, float, float]


def _ground_point(cam: Camera) -> tuple[Vec3, str]:
    """A point on the view line when nothing says what the camera looks at:
    where it meets the ground plane y = 0 when the camera looks down, else as
    far ahead as the camera is from the scene's origin."""
    p, f = cam.position, cam.forward
    if f[1] < -0.05:
        t, why = -p[1] / f[1], "where the view meets y = 0"
    else:
        t = math.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2) or 1.0
        why = "a point on the view line as far ahead as the camera is from the origin"
    return (p[0] + t * f[0], p[1] + t * f[1], p[2] + t * f[2]), why


def scene_look_at(c: Client, scene: Path) -> Vec3:
    """The camera look_at of `scene` (a scene file or blob), which must be the
    scene the device runs (the crc32 of what it compiles to is the device's)."""
    from .blob import camera_look_at, compile_scene
    from .commands import read_blob
    from .scene import load_scene

    assert c.info is not None
    blob = read_blob(scene)
    if blob is None:
        sc = load_scene(scene)
        blob, look = compile_scene(sc).blob, sc.camera.look_at
    else:
        got = camera_look_at(blob)
        if got is None:
            raise ScanrayError(f"--scene {scene}: not a scene blob with a camera")
        look = got
    crc = link.crc32(blob)
    if crc != c.info.scene_crc:
        raise ScanrayError(f"--scene {scene}: the device runs another scene (crc32 "
                           f"{c.info.scene_crc:08x}; {scene} compiles to {crc:08x}): upload "
                           f"it first (scanray upload {scene} --port {c.port_name}), or leave "
                           f"--scene out")
    return look


def orbit_center(cam: Camera, scene_target: Vec3 | None = None) -> tuple[Vec3, str]:
    """What orbit circles, and why: the target the device reports (a CAMERA
    set it), else the scene's own look_at when the caller has it (--scene),
    else a point of the view line (_ground_point): the device does not tell a
    scene's look_at, only the view direction."""
    if cam.look_at is not None:
        return cam.look_at, "the camera's target"
    if scene_target is not None:
        return scene_target, "the scene's look_at"
    point, why = _ground_point(cam)
    return point, (f"{why}: the device knows no target; give --scene FILE for the scene's "
                   f"look_at, or --center")


def _on_view_line(cam: Camera, point: Vec3) -> Vec3:
    """The point of the camera's view line nearest `point` (ahead of it), to put
    the pose back with the same view direction and a target where it was."""
    p, f = cam.position, cam.forward
    t = sum((point[i] - p[i]) * f[i] for i in range(3))
    if not t > 1e-6:
        return _ground_point(cam)[0]
    return (p[0] + t * f[0], p[1] + t * f[1], p[2] + t * f[2])


def orbit(lk: Link, frames: int, output: Path, width: int = 0, height: int = 0,
          center: Vec3 | None = None, frame_ms: int = 80,
          progress: bool = True, samples: int | None = None,
          dither: bool | None = None, scene: Path | None = None,
          adaptive: bool | None = None) -> OrbitResult:
    """Move the camera around a vertical axis through `center` (default: see
    orbit_center; `scene` is the file of the scene the device runs, for its
    look_at) and capture each frame into an animated GIF or APNG. The camera
    is put back afterwards (looking the same way, with the circled point, or
    the point of its view line nearest it, as its target)."""
    from PIL import Image
    from tqdm import tqdm

    from .commands import write_atomic

    if not 1 <= frames <= 720:
        raise ScanrayError(f"--frames must be 1..720, got {frames}")
    if not 1 <= frame_ms <= 65535:
        raise ScanrayError(f"--frame-ms must be 1..65535, got {frame_ms}")
    _check_output(output, (".gif", ".png", ".apng"))
    images = []
    with connect(lk) as c:
        assert c.info is not None
        _check_size(c.info, width, height)
        cam = c.camera()
        if center is not None:
            ctr, source = center, "--center"
        else:
            target = scene_look_at(c, scene) if scene is not None else None
            ctr, source = orbit_center(cam, target)
        dx, dz = cam.position[0] - ctr[0], cam.position[2] - ctr[2]
        radius = math.hypot(dx, dz)
        if radius < 1e-9:
            raise ScanrayError("orbit: the camera is right above its target; give --center")
        a0 = math.atan2(dz, dx)
        bar = tqdm(total=frames, unit="frame", desc="orbit", disable=None if progress else True,
                   leave=False, file=sys.stderr)
        try:
            for k in range(frames):
                a = a0 + 2 * math.pi * k / frames
                pos = (ctr[0] + radius * math.cos(a), cam.position[1],
                       ctr[2] + radius * math.sin(a))
                c.camera(pos, ctr, (0.0, 1.0, 0.0))
                f = c.capture(width, height, samples=samples, dither=dither,
                              adaptive=adaptive)
                images.append(Image.fromarray(rgb565_to_rgb888(f.rows, f.width), "RGB"))
                bar.update(1)
        finally:
            bar.close()
            try:
                c.camera(cam.position, cam.look_at or _on_view_line(cam, ctr), cam.up)
            except ScanrayError:
                pass
    buf = io.BytesIO()
    fmt = "GIF" if output.suffix.lower() == ".gif" else "PNG"
    images[0].save(buf, format=fmt, save_all=True, append_images=images[1:], duration=frame_ms,
                   loop=0)
    write_atomic(output, buf.getvalue())
    return OrbitResult(c.port_name, output, frames, images[0].width, images[0].height, ctr,
                       source)
