"""CLI: python -m tests.reference SCENE -o out.png [--width W] [--height H] [--rgb565]
[--dither | --no-dither] [--samples N]."""
from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib

from PIL import Image

from . import SceneError, expand565, load_scene, render, rgb565, rgb565_dither


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m tests.reference",
        description="Render a scene with the double-precision reference renderer.",
    )
    ap.add_argument("scene", help="scene file (.toml or .json)")
    ap.add_argument("-o", "--output", required=True, help="PNG to write")
    ap.add_argument("--width", type=int, default=None)
    ap.add_argument("--height", type=int, default=None)
    ap.add_argument("--samples", type=int, choices=(1, 4, 9, 16), default=None,
                    help="rays per pixel (default: the scene's)")
    ap.add_argument("--rgb565", action="store_true",
                    help="write the RGB565 output (expanded back to 8 bits), dithered when the "
                         "scene (or --dither) asks")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--dither", dest="dither", action="store_true", default=None,
                   help="dither the RGB565 output whatever the scene says")
    g.add_argument("--no-dither", dest="dither", action="store_false",
                   help="plain rounding to RGB565 whatever the scene says")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        scene = load_scene(args.scene)
        img = render(scene, args.width, args.height, args.samples)
    except (SceneError, OSError, tomllib.TOMLDecodeError, json.JSONDecodeError,
            UnicodeDecodeError) as exc:
        print(f"reference: error: {args.scene}: {exc}", file=sys.stderr)
        return 2
    dt = time.perf_counter() - t0
    kind = "RGB888"
    if args.rgb565:
        dith = scene.dither if args.dither is None else args.dither
        img = expand565(rgb565_dither(img) if dith else rgb565(img))
        kind = "RGB565 dithered" if dith else "RGB565"
    Image.fromarray(img, "RGB").save(args.output)
    print(f"{args.output}: {img.shape[1]}x{img.shape[0]} {kind} in {dt:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
