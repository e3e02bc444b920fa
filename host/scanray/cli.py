"""The `scanray` command line: every argparse definition of the tool.

Each subcommand is one `_add_<name>(subparsers)` function that declares its
arguments and sets `func` to a small runner taking the parsed arguments and
returning the exit status. The work is done by typed functions in
commands.py (scenes, the simulator) and device_commands.py (a board over a
serial link), which never print. To add a subcommand, write one such pair
and call it from `build_parser()`.

`main()` is the only place that turns exceptions into messages: a
`ScanrayError` prints `scanray: error: MESSAGE` on stderr and exits with its
status (2 for bad input, 1 when an outside tool such as the simulator fails).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path
from types import FrameType

from . import __version__, commands
from .blob import VERSION as BLOB_VERSION
from .blob import Compiled, MeshStats
from .errors import ScanrayError
from .kinds import KINDS
from .scene import BOARD_CAPACITY, BOARD_MAX, BOARD_SCENE_CAPACITY, KNOB, MAX_SIZE, SAMPLES, Scene

PROG = "scanray"
FORMAT_DOC = "docs/scene-format.md"

_EPILOG = f"""\
examples:
  scanray check scenes/classic.toml            validate, print a summary
  scanray compile my.toml -o my.srb            write the binary scene blob
  scanray compile scenes/demo.toml --c-array sr_demo_blob -o demo_blob.c
  scanray render scenes/classic.toml -o classic.png --width 320 --height 240
  scanray format                               the scene format reference

Scenes are TOML (or JSON with the same structure, by the .json extension).
Every key, its type, default and range is in {FORMAT_DOC} in the repository;
`scanray format` prints it. Errors name the file, the key path and the
reason, e.g.
  scanray: error: my.toml: sphere[2].radius: degenerate sphere: radius must be > 0, got 0
Exit status: 0 ok, 2 bad scene or arguments (no output file is written),
1 the simulator or the device is missing or failed, 130 interrupted (Ctrl-C)
and 143 stopped by SIGTERM (no output file is written either).
"""


def _plural(n: int, word: str, words: str) -> str:
    return f"{n} {word if n == 1 else words}"


def _count(n: int, word: str, words: str) -> str:
    """n with thousands separators and its word: "4,968 faces", "1 face"."""
    return f"{n:,} {word if n == 1 else words}"


def mesh_line(m: MeshStats) -> str:
    """One mesh for `check`: "models/bunny.obj: 4,968 faces (2 dropped: zero
    area), 2,503 vertices, 2,481 tree nodes, depth 14, 97,332 bytes (19.6 a
    face)". Depth is the inner nodes on the longest root-to-leaf path (what
    SR_MESH_STACK bounds); bytes are its MESH record and its arrays."""
    lost = []
    if m.dropped:
        lost.append(f"{m.dropped:,} dropped: zero area")
    if m.collapsed:
        lost.append(f"{m.collapsed:,} lost: zero area on the fixed-point grid")
    why = f" ({'; '.join(lost)})" if lost else ""
    return (f"{m.file}: {_count(m.faces, 'face', 'faces')}{why}, "
            f"{_count(m.vertices, 'vertex', 'vertices')}, "
            f"{_count(m.nodes, 'tree node', 'tree nodes')}, depth {m.depth}, "
            f"{_count(m.bytes, 'byte', 'bytes')} ({m.bytes / m.faces:.1f} a face)")


def summary(source: str, c: Compiled, scene: Scene | None = None) -> str:
    """The `check` report for a compiled scene."""
    shadows = "on" if c.shadows else "off"
    scale = 2.0 ** c.scale_log2
    objects = ", ".join(_plural(c.counts[k.name], k.noun, k.nouns) for k in KINDS)
    image = f"{c.width} x {c.height}, max_bounces {c.max_bounces}, shadows {shadows}"
    if scene is not None:
        r = scene.render
        image += f", samples {r.samples}, dither {'on' if r.dither else 'off'}"
        image += ", adaptive on" if r.adaptive else ""  # (only when on: the line stays as it was)
        image += ", progressive on" if r.progressive else ""
    return "\n".join([
        f"{source}: ok",
        f"  image      {image}",
        f"  objects    {objects}",
        *(f"  {m.path:<10} {mesh_line(m)}" for m in c.meshes),
        f"  lights     {c.n_lights}",
        f"  materials  {c.n_materials} (distinct, after inline overrides)",
        f"  scale      2^{c.scale_log2} (scene space = units x {scale:g})",
        *([f"  centred    every position moved by -({', '.join(f'{x:.6g}' for x in c.origin)}) "
           f"for a finer scale (2^{c.scale_log2_unmoved} where it stands); the picture is "
           f"the same"] if c.origin != (0.0, 0.0, 0.0) else []),
        f"  bias       {c.bias:.3g} ({c.bias_source})",
        f"  blob       {len(c.blob)} bytes",
        f"  boards     {boards_line(len(c.blob))}",
        *(f"  warning    {w}" for w in c.warnings),
        *(f"  note       {n}" for n in _notes(c, scene)),
    ])


def _kib(n: int) -> str:
    return f"{n // 1048576} MiB" if n % 1048576 == 0 else f"{n // 1024} KiB"


def boards_line(size: int) -> str:
    """Which boards (as built by default) take a blob of `size` bytes by
    upload, and what to do for the others."""
    fit = [f"{b} ({_kib(c)})" for b, c in BOARD_CAPACITY.items() if size <= c]
    over = [f"{b} ({_kib(c)})" for b, c in BOARD_CAPACITY.items() if size > c]
    text = f"uploads to {', '.join(fit)}" if fit else "uploads to none of the boards"
    if over:
        text += (f"; too large for {', '.join(over)}: build those with SCENE_CAPACITY= "
                 f"(RAM allowing) or SCENE= (the scene in flash)")
    return text


def _notes(c: Compiled, scene: Scene | None) -> list[str]:
    out = list(scene.notes) if scene is not None else []
    out += list(getattr(c, "notes", ()))  # the compiler's (e.g. a raised default bias)
    return out + board_notes(c, scene)


def board_notes(c: Compiled, scene: Scene | None = None) -> list[str]:
    """Where a scene is over a default board's limits (the simulator renders
    it; such a board refuses the upload)."""
    counts = {"lights": c.n_lights, "materials": c.n_materials,
              **{k.limit_key: c.counts[k.name] for k in KINDS}}
    out = [f"{n} {kind.replace('_', ' ')}: more than a board built with the defaults takes "
           f"({BOARD_MAX[kind]}, {KNOB[kind]} in firmware/core/sr_config.h); the simulator "
           f"renders it" for kind, n in counts.items() if n > BOARD_MAX[kind]]
    if scene is not None:
        for root in scene.csg_roots():
            n = len(scene.csg_leaves(root))
            if n > BOARD_MAX["csg_leaves"]:
                out.append(f"{root.path}: a csg tree of {n} solids and planes, more than a "
                           f"board built with the defaults takes ({BOARD_MAX['csg_leaves']}, "
                           f"SR_MAX_CSG_LEAVES in firmware/core/sr_config.h); the simulator "
                           f"renders it")
    if len(c.blob) > BOARD_SCENE_CAPACITY:
        meshes = sum(m.bytes for m in c.meshes)
        of_it = f" ({meshes} of them for its meshes)" if meshes else ""
        out.append(f"the blob is {len(c.blob)} bytes{of_it}, more than the "
                   f"{BOARD_SCENE_CAPACITY} a board built with the defaults holds "
                   f"(SR_APP_SCENE_CAPACITY in firmware/app/sr_app.h): `scanray upload` to "
                   f"such a board fails; `scanray render` renders it")
    return out


# ------------------------------------------------------------ argument types


def _size(text: str) -> int:
    """An image width or height."""
    try:
        v = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got '{text}'") from None
    if not 1 <= v <= MAX_SIZE:
        raise argparse.ArgumentTypeError(f"must be 1..{MAX_SIZE}, got {v}")
    return v


def _samples(text: str) -> int:
    try:
        v = int(text, 10)
    except ValueError:
        v = -1
    if v not in SAMPLES:
        raise argparse.ArgumentTypeError(f"must be one of 1, 4, 9, 16 (n x n rays per pixel), "
                                         f"got '{text}'")
    return v


def _c_name(text: str) -> str:
    try:
        return commands.check_c_name(text)
    except ScanrayError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _out(text: str) -> Path:
    """An output path ('-' is standard output where the command allows it)."""
    if not text:
        raise argparse.ArgumentTypeError("the file name is empty")
    return Path(text)


def _number(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got '{text}'") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got '{text}'")
    return v


def _positive(text: str) -> float:
    v = _number(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return v


def _int_range(lo: int, hi: int):  # type: ignore[no-untyped-def]
    def parse(text: str) -> int:
        try:
            v = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got '{text}'") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be {lo}..{hi}, got {v}")
        return v
    return parse


def _dither_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--samples", type=_samples, metavar="N",
                   help="rays per pixel, 1, 4, 9 or 16 (n x n supersampling; default: the "
                        "scene's render.samples)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--dither", dest="dither", action="store_const", const=True, default=None,
                   help="ordered dither of RGB565 output (default: the scene's render.dither)")
    g.add_argument("--no-dither", dest="dither", action="store_const", const=False,
                   help="plain rounding to RGB565, whatever the scene says")


def _adaptive_arg(p: argparse.ArgumentParser, where: str) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--adaptive", dest="adaptive", action="store_const", const=True,
                   default=None,
                   help="adaptive sampling: trace every 4th pixel of every 4th row and fill "
                        "a block from its corners where they see the same thing (object, "
                        "checker square, lights, reflections), tracing the other blocks in "
                        "full: much faster on smooth scenes, a close approximation of the "
                        f"full picture (default: the scene's render.adaptive){where}")
    g.add_argument("--no-adaptive", dest="adaptive", action="store_const", const=False,
                   help="trace every pixel, whatever the scene says")


def _progressive_arg(p: argparse.ArgumentParser, help_on: str) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--progressive", dest="progressive", action="store_const", const=True,
                   default=None, help=help_on)
    g.add_argument("--no-progressive", dest="progressive", action="store_const", const=False,
                   help="draw the panel top to bottom, whatever the scene says")


# ------------------------------------------------------------ scene subcommands


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions (one paragraph) are wrapped; epilogs (examples) stay as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return super()._fill_text(text, width, indent)
        return textwrap.fill(text, width, initial_indent=indent, subsequent_indent=indent,
                             break_on_hyphens=False)


_RAW = _Formatter


def _run_check(args: argparse.Namespace) -> int:
    scene, compiled = commands.check(args.scene)
    print(summary(str(args.scene), compiled, scene))
    return 0


def _add_check(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check", help="validate a scene and print a summary",
        description="Load and validate a scene, compile it in memory (so everything the "
                    "blob cannot represent is reported too) and print a summary, with a note "
                    "for whatever a board built with the defaults would refuse. Writes "
                    "nothing.",
        epilog="example:\n  scanray check scenes/classic.toml", formatter_class=_RAW)
    p.add_argument("scene", type=Path, metavar="FILE", help="scene file (.toml or .json)")
    p.set_defaults(func=_run_check)


def _run_compile(args: argparse.Namespace) -> int:
    res = commands.compile_(args.scene, args.output, args.c_array)
    kind = f"C array {args.c_array}" if args.c_array else "blob"
    print(f"{args.scene} -> {res.output}: {kind}, {len(res.compiled.blob)} bytes, "
          f"scale 2^{res.compiled.scale_log2}")
    return 0


def _add_compile(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compile", help="compile a scene to a binary blob (.srb) or a C array",
        description="Compile a scene to the binary scene blob (firmware/core/SCENE_BLOB.md) "
                    "that the simulator and boards load. Nothing is written when the scene "
                    "has an error.",
        epilog="examples:\n"
               "  scanray compile my.toml -o my.srb\n"
               "  scanray compile scenes/demo.toml --c-array sr_demo_blob -o demo_blob.c",
        formatter_class=_RAW)
    p.add_argument("scene", type=Path, metavar="FILE", help="scene file (.toml or .json)")
    p.add_argument("-o", "--output", type=_out, required=True, metavar="OUT",
                   help="output file: OUT.srb (the blob), or OUT.c / OUT.h with --c-array")
    p.add_argument("--c-array", type=_c_name, metavar="NAME",
                   help="write C source instead: const uint8_t NAME[] and "
                        "const uint32_t NAME_len")
    p.set_defaults(func=_run_compile)


#: `render --progressive`: what it does to a PNG (nothing), in one line.
RENDER_PROGRESSIVE_NOTE = ("a PNG render has no panel to draw passes on, so the picture is "
                           "the same either way (a board draws them: scanray capture --show "
                           "--progressive)")


def _run_render(args: argparse.Namespace) -> int:
    if args.progressive is not None:
        flag = "--progressive" if args.progressive else "--no-progressive"
        print(f"{PROG}: note: {flag}: {RENDER_PROGRESSIVE_NOTE}", file=sys.stderr)
    res = commands.render(args.scene, args.output, args.width, args.height, args.format,
                          not args.no_cull, samples=args.samples, dither=args.dither,
                          progress=not args.no_progress, adaptive=args.adaptive)
    print(f"{args.scene} -> {'standard output' if str(res.output) == '-' else res.output}: "
          f"{res.width} x {res.height} {res.fmt}",
          file=sys.stderr if str(res.output) == "-" else sys.stdout)
    return 0


def _add_render(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "render", help="render a scene to PNG with the native simulator",
        description="Compile a scene (or take a compiled .srb blob) and render it with the "
                    f"native simulator, found as: {commands.SIM_RULE}. Run `make` first to "
                    "build the simulator. On a terminal a progress bar shows the lines done.",
        epilog="examples:\n"
               "  scanray render scenes/classic.toml -o classic.png\n"
               "  scanray render scenes/classic.toml -o panel.png --width 320 --height 240 "
               "--format rgb565 --dither\n"
               "  scanray render scenes/classic.toml -o - --samples 4 > classic.png\n"
               "  scanray render scenes/classic.toml -o fast.png --adaptive",
        formatter_class=_RAW)
    p.add_argument("scene", type=Path, metavar="FILE",
                   help="scene file (.toml or .json), or a blob compiled by `scanray compile`")
    p.add_argument("-o", "--output", type=_out, required=True, metavar="OUT.png",
                   help="PNG file to write ('-': standard output)")
    p.add_argument("--width", type=_size, metavar="W", help="image width (default: the scene's)")
    p.add_argument("--height", type=_size, metavar="H",
                   help="image height (default: the scene's)")
    p.add_argument("--format", choices=commands.FORMATS, default="rgb888",
                   help="rgb888 (default), or rgb565: the picture as a 16-bit panel shows it")
    _dither_arg(p)
    _adaptive_arg(p, "")
    _progressive_arg(p, "a panel's interlaced passes (render.progressive) change nothing in a "
                        "PNG: accepted, with a note saying so")
    p.add_argument("--no-cull", action="store_true",
                   help="test every object for every primary ray (same image, slower)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run_render)


def _run_format(args: argparse.Namespace) -> int:
    sys.stdout.write(commands.format_reference())
    return 0


def _add_format(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "format", help="print the scene format reference (every key, default and range)",
        description=f"Print {FORMAT_DOC}: every section and key of a scene file with its "
                    "type, default, range and meaning, the colour forms, units, the board "
                    "limits and an example of each kind of object.",
        epilog="example:\n  scanray format | less", formatter_class=_RAW)
    p.set_defaults(func=_run_format)


# ------------------------------------------------------------ device subcommands


def _link_args(p: argparse.ArgumentParser) -> None:
    from .client import DEFAULT_BAUD, DEFAULT_RETRIES, DEFAULT_TIMEOUT

    p.add_argument("--port", default=os.environ.get("SCANRAY_PORT") or "auto",
                   help="device path (/dev/ttyACM0), 'auto', or a pyserial URL "
                        "(socket://127.0.0.1:4444, rfc2217://, loop://); default "
                        "$SCANRAY_PORT, else auto")
    p.add_argument("--timeout", type=_positive, default=DEFAULT_TIMEOUT, metavar="S",
                   help=f"seconds to wait for an answer before resending (default "
                        f"{DEFAULT_TIMEOUT}; it grows 1.5x with each retry)")
    p.add_argument("--retries", type=int, default=DEFAULT_RETRIES, metavar="N",
                   help=f"resends before giving up (default {DEFAULT_RETRIES})")
    p.add_argument("--baud", type=_int_range(50, 20_000_000), default=DEFAULT_BAUD,
                   help="baud rate of a UART link")


def _lk(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from .device_commands import Link

    if args.retries < 0:
        raise ScanrayError(f"--retries must be >= 0, got {args.retries}")
    return Link(args.port, args.timeout, args.retries, args.baud)


def _print_lines(lines: list[tuple[str, str]]) -> None:
    for k, v in lines:
        print(f"{k}: {v}")


def _run_ports(args: argparse.Namespace) -> int:
    from .device_commands import list_ports

    ports = list_ports()
    if not ports:
        print("no serial ports found (the simulator is a port too: "
              "build/sim/scanray-sim --serve tcp:4444, then --port socket://127.0.0.1:4444)")
        return 0
    for p in ports:
        mark = "S" if p.scanray else "*" if p.likely else " "
        print(f"{mark} {p.device}  {p.description}  {p.hwid}".rstrip())
    print("(S scanray firmware's own USB port; * looks like a board; --port auto tries "
          "those, S first)")
    return 0


def _run_info(args: argparse.Namespace) -> int:
    from .device_commands import info, info_lines

    port, i = info(_lk(args))
    _print_lines(info_lines(port, i))
    return 0


def _run_upload(args: argparse.Namespace) -> int:
    from .device_commands import upload

    r = upload(_lk(args), args.scene, not args.no_progress, args.show)
    for w in r.warnings:
        print(f"{PROG}: warning: {args.scene}: {w}", file=sys.stderr)
    print(f"{args.scene} -> {r.port} ({r.board}): {r.size} of {r.capacity} bytes, "
          f"committed; scene {r.width} x {r.height}, crc32 {r.crc:08x}")
    return 0


def _run_capture(args: argparse.Namespace) -> int:
    from .device_commands import capture

    r = capture(_lk(args), args.output, args.width or 0, args.height or 0,
                not args.no_progress, args.show, False if args.raw else None,
                samples=args.samples, dither=args.dither, adaptive=args.adaptive,
                progressive=args.progressive)
    extra = f", {r.retries} resent range(s)" if r.retries else ""
    print(f"{r.port} -> {r.output}: {r.width} x {r.height} RGB565{extra}")
    return 0


def _run_camera(args: argparse.Namespace) -> int:
    from .device_commands import camera, camera_lines

    pos = tuple(args.position) if args.position else None
    look = tuple(args.look_at) if args.look_at else None
    up = tuple(args.up) if args.up else None
    cam = camera(_lk(args), pos, look, up, args.fov, args.show)
    _print_lines(camera_lines(cam))
    return 0


def _run_stats(args: argparse.Namespace) -> int:
    from .device_commands import stats

    _print_lines(stats(_lk(args)))
    return 0


def _run_orbit(args: argparse.Namespace) -> int:
    from .device_commands import orbit

    r = orbit(_lk(args), args.frames, args.output, args.width or 0, args.height or 0,
              tuple(args.center) if args.center else None, args.frame_ms,
              not args.no_progress, samples=args.samples, dither=args.dither,
              scene=args.scene, adaptive=args.adaptive)
    print(f"{r.port} -> {r.output}: {r.frames} frames of {r.width} x {r.height} around "
          f"{' '.join(f'{x:.6g}' for x in r.center)} ({r.source})")
    return 0


def _add_devices(sub: argparse._SubParsersAction) -> None:
    """ports, info, upload, capture, camera, stats, orbit."""
    from .scene import MAX_FOV

    p = sub.add_parser(
        "ports", help="list serial ports, marking those that look like a board",
        description="List this machine's serial ports. S marks scanray firmware's own USB "
                    "port (a Pico built with LINK=usb: USB 2E8A:000A, manufacturer "
                    "'scanray'); * the ones that look like a board (a USB serial bridge or "
                    "MCU). --port auto tries those in turn, S first.",
        epilog="example:\n  scanray ports", formatter_class=_RAW)
    p.set_defaults(func=_run_ports)

    p = sub.add_parser(
        "info", help="board, panel, scene capacity, protocol, firmware version",
        description="Ask the device who it is (the HELLO handshake): board, firmware and "
                    "protocol version, panel, the largest scene and frame it takes, the "
                    "scene it holds, and its features.",
        epilog="example:\n  scanray info --port auto", formatter_class=_RAW)
    _link_args(p)
    p.set_defaults(func=_run_info)

    p = sub.add_parser(
        "upload", help="compile a scene, upload it to the device and commit it",
        description="Compile the scene (or take a blob compiled by `scanray compile`), send "
                    "it in chunks and commit it. The device checks it and swaps it in only "
                    "if it is valid, so a failed upload leaves the old scene running. A "
                    "scene with render.adaptive or render.progressive goes to any device; "
                    "one without the feature draws it in full, top to bottom, and a warning "
                    "says so.",
        epilog="example:\n  scanray upload scenes/classic.toml --port /dev/ttyACM0",
        formatter_class=_RAW)
    p.add_argument("scene", type=Path, metavar="FILE",
                   help="scene file (.toml or .json) or compiled blob (.srb)")
    _link_args(p)
    p.add_argument("--show", action="store_true", help="render it to the panel afterwards")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run_upload)

    p = sub.add_parser(
        "capture", help="render on the device and stream the frame back to PNG",
        description="Have the device render its scene and stream the frame back, row by "
                    "row (rows lost on the way are asked for again), and write it as PNG: "
                    "the RGB565 picture the panel shows.",
        epilog="examples:\n"
               "  scanray capture --port /dev/ttyACM0 -o frame.png\n"
               "  scanray capture --port socket://127.0.0.1:4444 -o f.png "
               "--width 240 --height 240 --samples 4\n"
               "  scanray capture --port /dev/ttyACM0 -o f.png --show --adaptive "
               "--progressive",
        formatter_class=_RAW)
    p.add_argument("-o", "--output", type=_out, required=True, metavar="OUT.png")
    p.add_argument("--width", type=_size, metavar="W", help="default: the scene's (or the "
                   "panel's on boards that stream their glass)")
    p.add_argument("--height", type=_size, metavar="H")
    _dither_arg(p)
    _adaptive_arg(p, "; only on a device that has it: `scanray info` lists 'adaptive'")
    _progressive_arg(p, "draw the frame on the panel in interlaced passes, every 8th row "
                        "first, each stretched over the rows below it, so the whole picture "
                        "shows after an eighth of the time (with --show, or on a board that "
                        "streams its glass; the rows streamed are the same; default: the "
                        "scene's render.progressive; only on a device that has it: `scanray "
                        "info` lists 'progressive')")
    p.add_argument("--show", action="store_true", help="also draw the frame on the panel")
    p.add_argument("--raw", action="store_true",
                   help="no run-length coding of rows (used by default when the device "
                        "offers it)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _link_args(p)
    p.set_defaults(func=_run_capture)

    p = sub.add_parser(
        "camera", help="move the device's camera (in the scene's own units)",
        description="Set any of the camera's position, target, up direction and field of "
                    "view on the device, in the units of the scene it holds, and print the "
                    "camera. With no pose options it prints the current camera.",
        epilog="example:\n  scanray camera --port socket://127.0.0.1:4444 "
               "--position 0 2 -6 --look-at 0 1 0",
        formatter_class=_RAW)
    p.add_argument("--position", type=_number, nargs=3, metavar=("X", "Y", "Z"))
    p.add_argument("--look-at", type=_number, nargs=3, metavar=("X", "Y", "Z"))
    p.add_argument("--up", type=_number, nargs=3, metavar=("X", "Y", "Z"))
    p.add_argument("--fov", type=_positive, metavar="DEG",
                   help=f"vertical field of view in degrees, (0, {MAX_FOV:g}] as in a scene")
    p.add_argument("--show", action="store_true", help="render to the panel afterwards")
    _link_args(p)
    p.set_defaults(func=_run_camera)

    p = sub.add_parser(
        "stats", help="figures of the last frame: time or instructions, rays",
        description="The device's figures for the last frame it rendered: size, rays, "
                    "ray-object tests, render time (or instructions on a board that counts "
                    "them), damaged frames received and packets handled.",
        epilog="example:\n  scanray stats --port socket://127.0.0.1:4444", formatter_class=_RAW)
    _link_args(p)
    p.set_defaults(func=_run_stats)

    p = sub.add_parser(
        "orbit", help="capture frames on a camera path into an animated GIF/APNG",
        description="Move the device's camera around a vertical axis through a point, "
                    "capture a frame at each step and write them as an animated GIF or APNG. "
                    "The point is --center if given, else the camera's target when the "
                    "device knows one (set by `scanray camera --look-at` or an earlier "
                    "orbit), else the look_at of the scene given with --scene (the one the "
                    "device runs; a device reports the view direction of an uploaded scene, "
                    "not its look_at), else where the view meets the ground plane y = 0. "
                    "The camera is put back afterwards, looking the same way, with that "
                    "point as its target.",
        epilog="examples:\n"
               "  scanray orbit --port /dev/ttyACM0 --frames 36 -o orbit.gif\n"
               "  scanray upload my.toml --port /dev/ttyACM0 && "
               "scanray orbit --port /dev/ttyACM0 --scene my.toml -o orbit.png",
        formatter_class=_RAW)
    p.add_argument("--frames", type=_int_range(1, 720), default=36,
                   help="frames in one turn, 1..720 (default 36)")
    p.add_argument("-o", "--output", type=_out, required=True, metavar="OUT.gif|OUT.png")
    p.add_argument("--width", type=_size, metavar="W")
    p.add_argument("--height", type=_size, metavar="H")
    p.add_argument("--center", type=_number, nargs=3, metavar=("X", "Y", "Z"),
                   help="the point to circle (default: see above)")
    p.add_argument("--scene", type=Path, metavar="FILE",
                   help="the scene the device runs (.toml, .json or .srb; its crc32 must be "
                        "the device's): circle its camera's look_at when the device knows "
                        "no target")
    p.add_argument("--frame-ms", type=_int_range(1, 65535), default=80, metavar="MS",
                   help="milliseconds per frame, 1..65535 (default 80)")
    _dither_arg(p)
    _adaptive_arg(p, "; only on a device that has it")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _link_args(p)
    p.set_defaults(func=_run_orbit)


# ------------------------------------------------------------ entry point


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="scanray host tool: validate scenes, compile them to the binary blob the "
                    "fixed-point renderer loads, render them with the simulator, and drive a "
                    "board (or the simulator as one) over a serial link.",
        epilog=_EPILOG, formatter_class=_RAW)
    parser.add_argument("--version", action="version",
                        version=f"{PROG} {__version__} (scene blob version {BLOB_VERSION})")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_check(sub)
    _add_compile(sub)
    _add_render(sub)
    _add_format(sub)
    _add_devices(sub)
    return parser


class _Stopped(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is, as Ctrl-C raises KeyboardInterrupt."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_stop(signum: int, frame: FrameType | None) -> None:
    # Unwind like Ctrl-C: every `finally` and context manager cleans up (temporary
    # files, the simulator child), then main() reports and exits.
    raise _Stopped(signum)


#: Signals that stop the tool as Ctrl-C does (SIGINT is Python's KeyboardInterrupt).
_STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the tool; the exit status is 0, a ScanrayError's status (2 or 1), or
    128 + the signal's number when a signal stopped it (130 Ctrl-C, 143 SIGTERM)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    old = {s: signal.signal(s, _on_stop) for s in _STOP_SIGNALS}
    try:
        return int(args.func(args))
    except ScanrayError as e:
        sys.stdout.flush()
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return e.status
    except KeyboardInterrupt as e:
        signum = e.signum if isinstance(e, _Stopped) else signal.SIGINT
        name = "" if signum == signal.SIGINT else f" ({signal.Signals(signum).name})"
        print(f"{PROG}: interrupted{name}", file=sys.stderr)
        return 128 + signum
    except BrokenPipeError:
        # e.g. `scanray info | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    finally:
        for s, h in old.items():
            signal.signal(s, h)


if __name__ == "__main__":
    sys.exit(main())
