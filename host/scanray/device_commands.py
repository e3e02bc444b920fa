"""The device subcommands: ports, info, upload, capture, camera, stats, orbit.

One typed function per subcommand does the work over `client.Client` and
returns what happened (never prints, never exits); `add_subcommands()` at
the end declares their arguments for cli.py, whose `main()` is the only
place that turns a `ScanrayError` into `scanray: error: ...`.

`--port` takes a device path, `auto` (probe the ports that look like a
board), or any pyserial URL (socket://, rfc2217://, loop://); the default
is $SCANRAY_PORT, else auto.
"""

from __future__ import annotations

import argparse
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
from .client import DEFAULT_BAUD, DEFAULT_RETRIES, DEFAULT_TIMEOUT, Camera, Client, Info, LinkError
from .errors import ScanrayError

#: USB vendor ids of serial bridges and MCU boards scanray runs on.
BOARD_VIDS = {
    0x0483: "STMicroelectronics", 0x1A86: "WCH (CH340)", 0x10C4: "Silicon Labs (CP210x)",
    0x0403: "FTDI", 0x2E8A: "Raspberry Pi", 0x239A: "Adafruit", 0x303A: "Espressif",
    0x1366: "SEGGER J-Link", 0x0D28: "Arm DAPLink", 0x1209: "pid.codes", 0x16C0: "Teensy",
}


@dataclass(frozen=True)
class PortInfo:
    device: str
    description: str
    hwid: str
    likely: bool


@dataclass(frozen=True)
class Link:
    port: str
    timeout: float = DEFAULT_TIMEOUT
    retries: int = DEFAULT_RETRIES
    baud: int = DEFAULT_BAUD


# ------------------------------------------------------------ ports


def list_ports() -> list[PortInfo]:
    """Serial ports on this machine; `likely` marks the ones that look like a board."""
    from serial.tools import list_ports as lp

    out = []
    for p in sorted(lp.comports(), key=lambda p: p.device):
        name = os.path.basename(p.device)
        likely = (p.vid in BOARD_VIDS) or name.startswith(("ttyACM", "ttyUSB", "cu.usb",
                                                             "tty.usb", "COM"))
        desc = p.description if p.description and p.description != "n/a" else ""
        if p.vid in BOARD_VIDS and BOARD_VIDS[p.vid] not in desc:
            desc = f"{desc} [{BOARD_VIDS[p.vid]}]".strip()
        out.append(PortInfo(p.device, desc, p.hwid or "", likely))
    return out


def _auto_port(lk: Link) -> Client:
    candidates = [p.device for p in list_ports() if p.likely]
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


@contextmanager
def connect(lk: Link) -> Iterator[Client]:
    """An open, handshaken client for lk.port ('auto' probes)."""
    if lk.port == "auto":
        c = _auto_port(lk)
        c.timeout, c.retries = lk.timeout, lk.retries
    else:
        c = Client(lk.port, timeout=lk.timeout, retries=lk.retries, baudrate=lk.baud)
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
                              (link.FEAT_INSTRUCTIONS, "instruction-count"))
             if i.features & bit]
    panel = f"{i.panel_width} x {i.panel_height} RGB565" if i.has(link.FEAT_PANEL) else "none"
    return [
        ("port", port), ("board", i.board), ("firmware", i.firmware),
        ("protocol", str(i.protocol)), ("panel", panel),
        ("scene capacity", f"{i.capacity} bytes"),
        ("largest frame", f"{i.max_width} x {i.max_height}"),
        ("scene", f"{i.scene_width} x {i.scene_height}, crc32 {i.scene_crc:08x}"),
        ("features", ", ".join(feats) or "none"),
    ]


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
        elif s.counts_instructions:
            out += [("instructions", str(total)),
                    ("instructions per pixel", f"{total / px:.1f}" if px else "-")]
        else:
            out += [("render time", f"{total / 1000:.3f} ms"),
                    ("time per pixel", f"{total / px:.3f} us" if px else "-")]
            if s.frame_ticks:
                out.append(("frame time", f"{s.frame_ticks * max(1, s.scale) / 1000:.3f} ms "
                                          f"(render + panel/link)"))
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


def upload(lk: Link, scene: Path, progress: bool = True, show: bool = False) -> UploadResult:
    """Compile `scene`, upload it in chunks and commit it atomically."""
    from .blob import compile_scene
    from .scene import load_scene

    blob = compile_scene(load_scene(scene)).blob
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
                            i.scene_height, i.scene_crc)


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
            show: bool = False, rle: bool | None = None) -> CaptureResult:
    """Render on the device, stream the frame back, write it as PNG."""
    from PIL import Image
    from tqdm import tqdm

    from .commands import write_atomic

    _check_output(output, (".png",))
    with connect(lk) as c:
        assert c.info is not None
        _check_size(c.info, width, height)
        h = height or (c.info.panel_height if c.info.has(link.FEAT_GLASS)
                       else c.info.scene_height)
        bar = tqdm(total=h, unit="line", desc="capture", disable=None if progress else True,
                   leave=False, file=sys.stderr)
        try:
            f = c.capture(width, height, show=show, progress=bar.update, rle=rle)
        finally:
            bar.close()
    write_atomic(output, _png_bytes(Image.fromarray(rgb565_to_rgb888(f.rows, f.width), "RGB")))
    return CaptureResult(c.port_name, output, f.width, f.height, f.retries, f.wire_bytes,
                         f.payload_bytes)


def _check_size(i: Info, width: int, height: int) -> None:
    if width and width > i.max_width:
        raise ScanrayError(f"--width {width}: this device ({i.board}) renders lines of at most "
                           f"{i.max_width} pixels")
    if height and height > i.max_height:
        raise ScanrayError(f"--height {height}: this device ({i.board}) renders at most "
                           f"{i.max_height} lines")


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


def _orbit_center(cam: Camera) -> tuple[float, float, float]:
    if cam.look_at is not None:
        return cam.look_at
    p, f = cam.position, cam.forward
    if f[1] < -0.05:  # looking down: where the view meets y = 0
        t = -p[1] / f[1]
    else:
        t = math.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2) or 1.0
    return (p[0] + t * f[0], p[1] + t * f[1], p[2] + t * f[2])


def orbit(lk: Link, frames: int, output: Path, width: int = 0, height: int = 0,
          center: tuple[float, float, float] | None = None, frame_ms: int = 80,
          progress: bool = True) -> OrbitResult:
    """Move the camera around a vertical axis through `center` (default: the
    camera's target) and capture each frame into an animated GIF or APNG. The
    camera is put back afterwards."""
    from PIL import Image
    from tqdm import tqdm

    from .commands import write_atomic

    if not 1 <= frames <= 720:
        raise ScanrayError(f"--frames must be 1..720, got {frames}")
    _check_output(output, (".gif", ".png", ".apng"))
    images = []
    with connect(lk) as c:
        assert c.info is not None
        _check_size(c.info, width, height)
        cam = c.camera()
        ctr = center if center is not None else _orbit_center(cam)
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
                f = c.capture(width, height)
                images.append(Image.fromarray(rgb565_to_rgb888(f.rows, f.width), "RGB"))
                bar.update(1)
        finally:
            bar.close()
            try:
                p = cam.position
                ahead = (p[0] + cam.forward[0], p[1] + cam.forward[1], p[2] + cam.forward[2])
                c.camera(p, cam.look_at or ahead, cam.up)
            except ScanrayError:
                pass
    buf = io.BytesIO()
    fmt = "GIF" if output.suffix.lower() == ".gif" else "PNG"
    images[0].save(buf, format=fmt, save_all=True, append_images=images[1:], duration=frame_ms,
                   loop=0)
    write_atomic(output, buf.getvalue())
    return OrbitResult(c.port_name, output, frames, images[0].width, images[0].height, ctr)


# ------------------------------------------------------------ command line


def _vec(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got '{text}'") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got '{text}'")
    return v


def _dim(text: str) -> int:
    try:
        v = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got '{text}'") from None
    if not 1 <= v <= 4096:
        raise argparse.ArgumentTypeError(f"must be 1..4096, got {v}")
    return v


def _positive(text: str) -> float:
    v = _vec(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return v


def _link_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--port", default=os.environ.get("SCANRAY_PORT") or "auto",
                   help="device path (/dev/ttyACM0), 'auto', or a pyserial URL "
                        "(socket://127.0.0.1:4444, rfc2217://, loop://); default "
                        "$SCANRAY_PORT, else auto")
    p.add_argument("--timeout", type=_positive, default=DEFAULT_TIMEOUT, metavar="S",
                   help=f"seconds to wait for an answer before resending (default "
                        f"{DEFAULT_TIMEOUT}; it grows 1.5x with each retry)")
    p.add_argument("--retries", type=int, default=DEFAULT_RETRIES, metavar="N",
                   help=f"resends before giving up (default {DEFAULT_RETRIES})")
    p.add_argument("--baud", type=int, default=DEFAULT_BAUD, help="baud rate of a UART link")


def _lk(args: argparse.Namespace) -> Link:
    if args.retries < 0:
        raise ScanrayError(f"--retries must be >= 0, got {args.retries}")
    return Link(args.port, args.timeout, args.retries, args.baud)


def _print_lines(lines: list[tuple[str, str]]) -> None:
    for k, v in lines:
        print(f"{k}: {v}")


def _run_ports(args: argparse.Namespace) -> int:
    ports = list_ports()
    if not ports:
        print("no serial ports found (the simulator is a port too: "
              "build/sim/scanray-sim --serve tcp:4444, then --port socket://127.0.0.1:4444)")
        return 0
    for p in ports:
        mark = "*" if p.likely else " "
        print(f"{mark} {p.device}  {p.description}  {p.hwid}".rstrip())
    print("(* looks like a board; --port auto tries those)")
    return 0


def _run_info(args: argparse.Namespace) -> int:
    port, i = info(_lk(args))
    _print_lines(info_lines(port, i))
    return 0


def _run_upload(args: argparse.Namespace) -> int:
    r = upload(_lk(args), args.scene, not args.no_progress, args.show)
    print(f"{args.scene} -> {r.port} ({r.board}): {r.size} of {r.capacity} bytes, "
          f"committed; scene {r.width} x {r.height}, crc32 {r.crc:08x}")
    return 0


def _run_capture(args: argparse.Namespace) -> int:
    r = capture(_lk(args), args.output, args.width or 0, args.height or 0,
                not args.no_progress, args.show, False if args.raw else None)
    extra = f", {r.retries} resent range(s)" if r.retries else ""
    print(f"{r.port} -> {r.output}: {r.width} x {r.height} RGB565{extra}")
    return 0


def _run_camera(args: argparse.Namespace) -> int:
    pos = tuple(args.position) if args.position else None
    look = tuple(args.look_at) if args.look_at else None
    up = tuple(args.up) if args.up else None
    cam = camera(_lk(args), pos, look, up, args.fov, args.show)
    _print_lines(camera_lines(cam))
    return 0


def _run_stats(args: argparse.Namespace) -> int:
    _print_lines(stats(_lk(args)))
    return 0


def _run_orbit(args: argparse.Namespace) -> int:
    r = orbit(_lk(args), args.frames, args.output, args.width or 0, args.height or 0,
              tuple(args.center) if args.center else None, args.frame_ms,
              not args.no_progress)
    print(f"{r.port} -> {r.output}: {r.frames} frames of {r.width} x {r.height} around "
          f"{' '.join(f'{x:g}' for x in r.center)}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Declare the device subcommands on cli.py's subparsers."""
    raw = argparse.RawDescriptionHelpFormatter

    p = sub.add_parser("ports", help="list serial ports, marking those that look like a board",
                       formatter_class=raw)
    p.set_defaults(func=_run_ports)

    p = sub.add_parser("info", help="board, panel, scene capacity, protocol, firmware version",
                       epilog="example:\n  scanray info --port auto", formatter_class=raw)
    _link_args(p)
    p.set_defaults(func=_run_info)

    p = sub.add_parser("upload", help="compile a scene, upload it to the device and commit it",
                       description="Compile the scene, send it in chunks and commit it. The "
                                   "device checks it and swaps it in only if it is valid, so a "
                                   "failed upload leaves the old scene running.",
                       epilog="example:\n  scanray upload scenes/classic.toml --port /dev/ttyACM0",
                       formatter_class=raw)
    p.add_argument("scene", type=Path, metavar="FILE", help="scene file (.toml or .json)")
    _link_args(p)
    p.add_argument("--show", action="store_true", help="render it to the panel afterwards")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run_upload)

    p = sub.add_parser("capture", help="render on the device and stream the frame back to PNG",
                       epilog="examples:\n"
                              "  scanray capture --port /dev/ttyACM0 -o frame.png\n"
                              "  scanray capture --port socket://127.0.0.1:4444 -o f.png "
                              "--width 240 --height 240",
                       formatter_class=raw)
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.png")
    p.add_argument("--width", type=_dim, metavar="W", help="default: the scene's (or the panel's "
                   "on boards that stream their glass)")
    p.add_argument("--height", type=_dim, metavar="H")
    p.add_argument("--show", action="store_true", help="also draw the frame on the panel")
    p.add_argument("--raw", action="store_true",
                   help="no run-length coding of rows (used by default when the device "
                        "offers it)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _link_args(p)
    p.set_defaults(func=_run_capture)

    p = sub.add_parser("camera", help="move the device's camera (in the scene's own units)",
                       epilog="example:\n  scanray camera --port socket://127.0.0.1:4444 "
                              "--position 0 2 -6 --look-at 0 1 0\n"
                              "With no pose options it prints the current camera.",
                       formatter_class=raw)
    p.add_argument("--position", type=_vec, nargs=3, metavar=("X", "Y", "Z"))
    p.add_argument("--look-at", type=_vec, nargs=3, metavar=("X", "Y", "Z"))
    p.add_argument("--up", type=_vec, nargs=3, metavar=("X", "Y", "Z"))
    p.add_argument("--fov", type=_positive, metavar="DEG", help="vertical field of view")
    p.add_argument("--show", action="store_true", help="render to the panel afterwards")
    _link_args(p)
    p.set_defaults(func=_run_camera)

    p = sub.add_parser("stats", help="figures of the last frame: time or instructions, rays",
                       epilog="example:\n  scanray stats --port socket://127.0.0.1:4444",
                       formatter_class=raw)
    _link_args(p)
    p.set_defaults(func=_run_stats)

    p = sub.add_parser("orbit", help="capture frames on a camera path into an animated GIF/APNG",
                       epilog="example:\n  scanray orbit --port /dev/ttyACM0 --frames 36 "
                              "-o orbit.gif",
                       formatter_class=raw)
    p.add_argument("--frames", type=int, default=36, help="frames in one turn (default 36)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.gif|OUT.png")
    p.add_argument("--width", type=_dim, metavar="W")
    p.add_argument("--height", type=_dim, metavar="H")
    p.add_argument("--center", type=_vec, nargs=3, metavar=("X", "Y", "Z"),
                   help="the point to circle (default: the camera's target)")
    p.add_argument("--frame-ms", type=int, default=80, help="milliseconds per frame (default 80)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _link_args(p)
    p.set_defaults(func=_run_orbit)
