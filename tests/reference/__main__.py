"""CLI: python -m tests.reference SCENE -o out.png [--width W] [--height H]."""
from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib

from PIL import Image

from . import SceneError, render


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m tests.reference",
        description="Render a scene with the double-precision reference renderer.",
    )
    ap.add_argument("scene", help="scene file (.toml or .json)")
    ap.add_argument("-o", "--output", required=True, help="PNG to write")
    ap.add_argument("--width", type=int, default=None)
    ap.add_argument("--height", type=int, default=None)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        img = render(args.scene, args.width, args.height)
    except (SceneError, OSError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        print(f"reference: error: {args.scene}: {exc}", file=sys.stderr)
        return 2
    Image.fromarray(img, "RGB").save(args.output)
    dt = time.perf_counter() - t0
    print(f"{args.output}: {img.shape[1]}x{img.shape[0]} in {dt:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
