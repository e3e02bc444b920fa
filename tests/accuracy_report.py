#!/usr/bin/env python3
"""Print the accuracy table: each scene's simulator image against the reference.

Usage: python tests/accuracy_report.py [--size N] [--diff DIR] [--explain] [--strict] [SCENE ...]

For every scene (default: scenes/*.toml) it compiles with the host tool,
renders with build/sim/scanray-sim at N×N (default 240), renders the same
scene with the double-precision reference (tests/reference) and prints PSNR
on RGB888, the share of pixels within 8/255 on every channel, the largest
channel error, and whether the issue-2 criteria hold. `make bench` calls it.
--explain adds, per scene, where the out-of-tolerance pixels lie (object
edges, checker boundaries, shadow edges at which bounce, or smooth shading).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference import load_scene, render  # noqa: E402
from reference.explain import classify, describe  # noqa: E402
from reference.harness import (  # noqa: E402
    PSNR_MIN_DB,
    SCANRAY,
    SCENES_DIR,
    SIM,
    TOL_8BIT,
    WITHIN_MIN,
    ToolError,
    compare,
    compile_scene,
    diff_image,
    run_sim,
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*", type=Path, help="scene files (default: scenes/*.toml)")
    ap.add_argument("--size", type=int, default=240, help="image width and height (240)")
    ap.add_argument("--diff", type=Path, help="save sim | reference | diff PNGs here")
    ap.add_argument("--explain", action="store_true",
                    help="say where the out-of-tolerance pixels are")
    ap.add_argument("--strict", action="store_true", help="exit 1 when a scene fails")
    args = ap.parse_args(argv)
    for tool, hint in ((SIM, "run `make`"), (SCANRAY, "run `make venv`")):
        if not tool.exists():
            print(f"accuracy_report: {tool} is missing ({hint})", file=sys.stderr)
            return 2
    scenes = args.scenes or sorted(SCENES_DIR.glob("*.toml"))
    if args.diff:
        args.diff.mkdir(parents=True, exist_ok=True)
    print(f"accuracy at {args.size}x{args.size}: simulator vs double reference "
          f"(need PSNR >= {PSNR_MIN_DB:.0f} dB, >= {100 * WITHIN_MIN:.0f}% within {TOL_8BIT}/255)")
    print(f"{'scene':12s} {'PSNR dB':>8s} {'within %':>9s} {'max err':>8s} {'bad px':>7s} "
          f"{'ref s':>6s}  result")
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            try:
                blob = compile_scene(scene, Path(tmp) / "s.srb")
                got = run_sim(blob, Path(tmp) / "s.png", args.size, args.size)
            except ToolError as exc:
                print(f"{scene.stem:12s} ERROR {exc}")
                failed += 1
                continue
            t0 = time.perf_counter()
            sc = load_scene(scene)
            want = render(sc, args.size, args.size)
            dt = time.perf_counter() - t0
            c = compare(got, want)
            ps = "inf" if c.psnr == float("inf") else f"{c.psnr:.2f}"
            print(f"{scene.stem:12s} {ps:>8s} {100 * c.within:9.3f} {c.max_err:8d} "
                  f"{c.bad_pixels:7d} {dt:6.2f}  {'ok' if c.ok else 'FAIL'}")
            failed += not c.ok
            if args.explain and c.bad_pixels:
                print(f"{'':12s} {describe(classify(sc, got, want))}")
            if args.diff:
                diff_image(got, want, args.diff / f"diff_{scene.stem}.png")
    return 1 if (failed and args.strict) else 0


if __name__ == "__main__":
    sys.exit(main())
