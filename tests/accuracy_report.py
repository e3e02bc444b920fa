#!/usr/bin/env python3
"""Print the accuracy table: each scene's simulator image against the reference.

Usage: python tests/accuracy_report.py [--size N] [--diff DIR] [--explain] [--strict] [SCENE ...]
       python tests/accuracy_report.py SCENE --png SIM.png [--worst K] [--rgb565] [--diff DIR]

For every scene (default: scenes/*.toml) it compiles with the host tool,
renders with build/sim/scanray-sim at N×N (default 240), renders the same
scene with the double-precision reference (tests/reference) and prints PSNR
on RGB888, the share of pixels within 8/255 on every channel, the largest
channel error, and whether the issue-2 criteria hold. `make bench` calls it.
--explain adds, per scene, where the out-of-tolerance pixels lie (object
edges, checker boundaries, shadow edges at which bounce, or smooth shading).

With --png the simulator is not run: the given PNG (e.g. from `scanray render`
or scanray-sim, any size) is compared with the reference render of the one
SCENE at that PNG's size, and the report adds the K worst pixels (x, y, got,
want, error) and where the bad pixels lie. --rgb565 treats the PNG as RGB565
output (`--format rgb565`): it is compared in 5/6-bit steps with the
reference's RGB565, dithered when the scene says dither = true (or --dither).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from helpers import SCANRAY, SCENES_DIR, SIM, read_png
from reference import load_scene, render, rgb565, rgb565_dither
from reference.explain import classify, describe
from reference.harness import (
    PSNR_MIN_DB,
    TOL_8BIT,
    WITHIN_MIN,
    ToolError,
    compare,
    compare565,
    compile_scene,
    diff_image,
    run_sim,
    worst_pixels,
)


def compare_png(scene: Path, png: Path, worst: int, as565: bool, dither: bool | None,
                diff_dir: Path | None) -> int:
    """Report one simulator PNG against the reference; 0 when the bar is met, 1 if not."""
    got = read_png(png)
    h, w = got.shape[:2]
    sc = load_scene(scene)
    t0 = time.perf_counter()
    want = render(sc, w, h)
    dt = time.perf_counter() - t0
    print(f"{scene.name} vs {png.name} at {w}x{h} (reference {dt:.2f} s, samples {sc.samples})")
    if as565:
        on = sc.dither if dither is None else dither
        ref = rgb565_dither(want) if on else rgb565(want)
        c5 = compare565(rgb565(got), ref)
        print(f"  {'dithered ' if on else ''}{c5.line()}  {'ok' if c5.ok else 'FAIL'}")
        diff = np.abs(rgb565(got) - ref).max(axis=2)
        ys, xs = np.nonzero(diff > 1)
        for x, y in list(zip(xs.tolist(), ys.tolist(), strict=True))[:worst]:
            print(f"  x={x:4d} y={y:4d}  got565 {rgb565(got)[y, x].tolist()}  "
                  f"want565 {ref[y, x].tolist()}")
        return 0 if c5.ok else 1
    c = compare(got, want)
    print(f"  {c.line()}  {'ok' if c.ok else 'FAIL'}")
    rows = worst_pixels(got, want, worst)
    if rows:
        print(f"  worst {len(rows)} pixels (x, y: got / want, max channel error):")
        for x, y, a, b, e in rows:
            print(f"    x={x:4d} y={y:4d}  {a} / {b}  {e}")
    if c.bad_pixels:
        print(f"  where: {describe(classify(sc, got, want))}")
    if diff_dir:
        diff_dir.mkdir(parents=True, exist_ok=True)
        path = diff_image(got, want, diff_dir / f"diff_{scene.stem}.png")
        print(f"  sim | reference | diff: {path}")
    return 0 if c.ok else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*", type=Path, help="scene files (default: scenes/*.toml)")
    ap.add_argument("--size", type=int, default=240, help="image width and height (240)")
    ap.add_argument("--diff", type=Path, help="save sim | reference | diff PNGs here")
    ap.add_argument("--explain", action="store_true",
                    help="say where the out-of-tolerance pixels are")
    ap.add_argument("--strict", action="store_true", help="exit 1 when a scene fails")
    ap.add_argument("--png", type=Path,
                    help="compare this simulator PNG with the reference of the one SCENE "
                         "(no simulator run); exit 1 below the bar")
    ap.add_argument("--worst", type=int, default=10, metavar="K",
                    help="with --png: list the K worst pixels (10)")
    ap.add_argument("--rgb565", action="store_true",
                    help="with --png: the PNG is RGB565 output; compare in 5/6-bit steps")
    ap.add_argument("--dither", action="store_true", default=None,
                    help="with --png --rgb565: the PNG was dithered although the scene is not")
    args = ap.parse_args(argv)
    if args.png:
        if len(args.scenes) != 1:
            ap.error("--png takes exactly one SCENE")
        try:
            return compare_png(args.scenes[0], args.png, args.worst, args.rgb565, args.dither,
                               args.diff)
        except (OSError, ValueError) as exc:
            print(f"accuracy_report: error: {exc}", file=sys.stderr)
            return 2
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
