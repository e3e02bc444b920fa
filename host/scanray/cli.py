"""The `scanray` command line: a thin argparse front end over commands.py.

Each subcommand is one `_add_<name>(subparsers)` function that declares its
arguments and sets `func` to a small runner taking the parsed arguments and
returning the exit status. To add a subcommand, write one such pair and call
it from `build_parser()`.

`main()` is the only place that turns exceptions into messages: a
`ScanrayError` prints `scanray: error: MESSAGE` on stderr and exits with its
status (2 for bad input, 1 when an outside tool such as the simulator fails).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from . import __version__, commands
from .blob import VERSION as BLOB_VERSION
from .blob import Compiled
from .errors import ScanrayError
from .scene import BOARD_MAX

PROG = "scanray"

_EPILOG = """\
examples:
  scanray check scenes/classic.toml            validate, print a summary
  scanray compile my.toml -o my.srb            write the binary scene blob
  scanray compile scenes/demo.toml --c-array sr_demo_blob -o demo_blob.c
  scanray render scenes/classic.toml -o classic.png --width 320 --height 240

Scenes are TOML (or JSON with the same structure, by the .json extension);
the format is described in DESIGN.md, "Scene format". Errors name the file,
the key path and the reason, e.g.
  scanray: error: my.toml: sphere[2].radius: degenerate sphere: radius must be > 0, got 0
Exit status: 0 ok, 2 bad scene or arguments (no output file is written),
1 the simulator is missing or failed.
"""


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def summary(source: str, c: Compiled) -> str:
    """The `check` report for a compiled scene."""
    shadows = "on" if c.shadows else "off"
    scale = 2.0 ** c.scale_log2
    return "\n".join([
        f"{source}: ok",
        f"  image      {c.width} x {c.height}, max_bounces {c.max_bounces}, shadows {shadows}",
        f"  objects    {_plural(c.n_spheres, 'sphere')}, {_plural(c.n_planes, 'plane')}, "
        f"{_plural(c.n_triangles, 'triangle')}",
        f"  lights     {c.n_lights}",
        f"  materials  {c.n_materials} (distinct, after inline overrides)",
        f"  scale      2^{c.scale_log2} (scene space = units x {scale:g})",
        f"  blob       {len(c.blob)} bytes",
        *board_notes(c),
    ])


def board_notes(c: Compiled) -> list[str]:
    """Lines saying where a scene is over a default board's limits (the
    simulator renders it; such a board refuses the upload)."""
    counts = {"lights": c.n_lights, "materials": c.n_materials, "spheres": c.n_spheres,
              "planes": c.n_planes, "triangles": c.n_triangles}
    return [f"  note       {n} {kind}: more than a board built with the defaults takes "
            f"({BOARD_MAX[kind]}, SR_MAX_{kind.upper()}); the simulator renders it"
            for kind, n in counts.items() if n > BOARD_MAX[kind]]


def _size(text: str) -> int:
    try:
        v = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got '{text}'") from None
    if not 1 <= v <= 4096:
        raise argparse.ArgumentTypeError(f"must be 1..4096, got {v}")
    return v


def _c_name(text: str) -> str:
    from .blob import is_c_identifier

    if not is_c_identifier(text):
        raise argparse.ArgumentTypeError(f"'{text}' is not a C identifier")
    return text


# ------------------------------------------------------------ subcommands


def _run_check(args: argparse.Namespace) -> int:
    compiled = commands.check(args.scene)
    print(summary(str(args.scene), compiled))
    return 0


def _add_check(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check", help="validate a scene and print a summary",
        description="Load and validate a scene, compile it in memory (so everything the "
                    "blob cannot represent is reported too) and print a summary. Writes "
                    "nothing.",
        epilog="example:\n  scanray check scenes/classic.toml",
        formatter_class=argparse.RawDescriptionHelpFormatter)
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
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", type=Path, metavar="FILE", help="scene file (.toml or .json)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                   help="output file (blob, or C source with --c-array)")
    p.add_argument("--c-array", type=_c_name, metavar="NAME",
                   help="write C source instead: const uint8_t NAME[] and "
                        "const uint32_t NAME_len")
    p.set_defaults(func=_run_compile)


def _run_render(args: argparse.Namespace) -> int:
    res = commands.render(args.scene, args.output, args.width, args.height, args.format,
                          not args.no_cull)
    print(f"{args.scene} -> {res.output}: {res.width} x {res.height} {res.fmt}")
    return 0


def _add_render(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "render", help="render a scene to PNG with the native simulator",
        description="Compile a scene and render it with the native simulator "
                    "(build/sim/scanray-sim; $SCANRAY_SIM overrides, else scanray-sim on "
                    "PATH). Run `make` first to build the simulator.",
        epilog="examples:\n"
               "  scanray render scenes/classic.toml -o classic.png\n"
               "  scanray render scenes/classic.toml -o panel.png --width 320 --height 240 "
               "--format rgb565",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scene", type=Path, metavar="FILE", help="scene file (.toml or .json)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.png",
                   help="PNG file to write")
    p.add_argument("--width", type=_size, metavar="W", help="image width (default: the scene's)")
    p.add_argument("--height", type=_size, metavar="H",
                   help="image height (default: the scene's)")
    p.add_argument("--format", choices=commands.FORMATS, default="rgb888",
                   help="rgb888 (default), or rgb565: the picture as a 16-bit panel shows it")
    p.add_argument("--no-cull", action="store_true",
                   help="test every object for every primary ray (same image, slower)")
    p.set_defaults(func=_run_render)


# ------------------------------------------------------------ entry point


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="scanray host tool: validate scenes, compile them to the binary blob the "
                    "fixed-point renderer loads, render them with the simulator.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version",
                        version=f"{PROG} {__version__} (scene blob version {BLOB_VERSION})")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_check(sub)
    _add_compile(sub)
    _add_render(sub)
    from .device_commands import add_subcommands as _add_device_commands

    _add_device_commands(sub)  # ports, info, upload, capture, camera, stats, orbit
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ScanrayError as e:
        sys.stdout.flush()
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return e.status
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # e.g. `scanray info | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
