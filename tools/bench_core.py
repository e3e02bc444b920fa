#!/usr/bin/env python3
"""Benchmarks of the renderer core (issue 2), printed, never asserted:

1. Host instructions per pixel for every scene in scenes/ at 240x240,
   counted by callgrind inside sr_render_line_rgb888 only (no PNG work),
   with per-scanline culling on and off, and the ratio; rays per pixel.
2. Core code size with arm-none-eabi-gcc -Os for Cortex-M0 and Cortex-M3.
3. The render path's worst-case stack (GCC -fcallgraph-info=su, the deepest
   call chain from sr_render_line_rgb888) and sizeof(sr_render_t): the
   renderer's own RAM for a frame beyond the scene and the line buffer.

usage: tools/bench_core.py [--size 240] [--scenes scenes/*.toml]
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BUILD = Path(os.environ.get("BUILD", ROOT / "build"))
SIM = BUILD / "sim" / "scanray-sim"
SCANRAY = ROOT / ".venv" / "bin" / "scanray"
CORE = sorted(p.name for p in (ROOT / "firmware" / "core").glob("*.c") if p.name != "sr_link.c")
WARN = ("-std=c99 -Wall -Wextra -pedantic -Wshadow -Wconversion -Wdouble-promotion -Wundef "
        "-Wstrict-prototypes -Wmissing-prototypes -Werror").split()


def callgrind_ir(args: list[str], out: Path) -> int:
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                    "--toggle-collect=sr_render_line_rgb888", *args],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    text = out.read_text()
    m = re.search(r"^(?:summary|totals):\s+(\d+)", text, re.M)
    if not m:
        raise RuntimeError(f"no totals in {out}")
    return int(m.group(1))


def sim_stats(args: list[str]) -> dict[str, int]:
    r = subprocess.run([*args, "--stats"], check=True, capture_output=True,
                       text=True)
    return {k: int(v) for k, v in re.findall(r"^(\w+): (\d+)$", r.stderr, re.M)}


def host_table(scenes: list[Path], size: int, tmp: Path) -> None:
    print(f"## Host instructions per pixel at {size}x{size} "
          "(callgrind, x86-64, -O2, render only)")
    print(f"{'scene':<16}{'cull on':>10}{'cull off':>10}{'off/on':>8}{'rays/px':>9}"
          f"{'tests/px':>10}")
    for scene in scenes:
        blob = tmp / (scene.stem + ".srb")
        subprocess.run([str(SCANRAY), "compile", str(scene), "-o", str(blob)], check=True,
                       capture_output=True)
        base = [str(SIM), str(blob), "-o", str(tmp / "out.png"), "--width", str(size),
                "--height", str(size)]
        on = callgrind_ir(base, tmp / "cg.on")
        off = callgrind_ir(base + ["--no-cull"], tmp / "cg.off")
        st = sim_stats(base)
        px = size * size
        print(f"{scene.stem:<16}{on / px:>10.0f}{off / px:>10.0f}{off / on:>8.2f}"
              f"{st['rays'] / px:>9.2f}{st['tests'] / px:>10.2f}")
    print()


def arm_size(tmp: Path) -> None:
    cc = shutil.which("arm-none-eabi-gcc")
    if cc is None:
        print("## Core code size: SKIP (arm-none-eabi-gcc not found)\n")
        return
    print("## Core code size (arm-none-eabi-gcc -Os, bytes; text includes rodata)")
    print(f"{'cpu':<12}{'text':>8}{'data':>8}{'bss':>8}   target: text <= 24576 on Cortex-M3")
    for cpu in ("cortex-m0", "cortex-m3"):
        objs = []
        for src in CORE:
            o = tmp / f"{cpu}-{src}.o"
            subprocess.run([cc, *WARN, "-Os", "-mthumb", f"-mcpu={cpu}", "-ffunction-sections",
                            "-fdata-sections", f"-I{ROOT}/firmware/core", "-c",
                            str(ROOT / "firmware/core" / src), "-o", str(o)], check=True)
            objs.append(str(o))
        r = subprocess.run(["arm-none-eabi-size", "-t", *objs], check=True, capture_output=True,
                           text=True)
        tot = r.stdout.strip().splitlines()[-1].split()
        print(f"{cpu:<12}{tot[0]:>8}{tot[1]:>8}{tot[2]:>8}")
    print()


def parse_ci(paths: list[Path]) -> tuple[dict[str, int], dict[str, set[str]]]:
    frames: dict[str, int] = {}
    calls: dict[str, set[str]] = {}
    for p in paths:
        text = p.read_text()
        for m in re.finditer(r'node: \{ title: "([^"]+)" label: "([^"]*)"', text):
            title, label = m.group(1), m.group(2)
            sm = re.search(r"(\d+) bytes \((static|dynamic|dynamic,bounded)\)", label)
            if sm:
                frames[title] = int(sm.group(1))
            else:
                frames.setdefault(title, 0)
        for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', text):
            calls.setdefault(m.group(1), set()).add(m.group(2))
    return frames, calls


def worst_stack(fn: str, frames: dict[str, int], calls: dict[str, set[str]],
                seen: tuple[str, ...] = ()) -> tuple[int, list[str]]:
    if fn in seen:
        raise RuntimeError("recursion on the render path: " + " -> ".join(seen + (fn,)))
    best, chain = 0, []
    for callee in sorted(calls.get(fn, ())):
        s, c = worst_stack(callee, frames, calls, seen + (fn,))
        if s > best:
            best, chain = s, c
    return frames.get(fn, 0) + best, [fn] + chain


def stack_and_ram(tmp: Path) -> None:
    cc = shutil.which("arm-none-eabi-gcc")
    if cc is None:
        print("## Render-path stack and RAM: SKIP (arm-none-eabi-gcc not found)\n")
        return
    cis = []
    for src in CORE:
        o = tmp / f"su-{src}.o"
        subprocess.run([cc, *WARN, "-Os", "-mthumb", "-mcpu=cortex-m3", "-fcallgraph-info=su",
                        f"-I{ROOT}/firmware/core", "-c", str(ROOT / "firmware/core" / src),
                        "-o", str(o)], check=True, cwd=tmp)
        cis.append(o.with_suffix(".ci"))
    frames, calls = parse_ci([c for c in cis if c.exists()])
    total, chain = worst_stack("sr_render_line_rgb888", frames, calls)
    largest = max((frames[f], f) for f in chain)
    probe = tmp / "probe.c"
    probe.write_text('#include "sr_render.h"\nchar sr_probe_render[sizeof(sr_render_t)];\n')
    subprocess.run([cc, "-Os", "-mthumb", "-mcpu=cortex-m3", f"-I{ROOT}/firmware/core", "-c",
                    str(probe), "-o", str(tmp / "probe.o")], check=True)
    nm = subprocess.run(["arm-none-eabi-nm", "-S", str(tmp / "probe.o")], check=True,
                        capture_output=True, text=True).stdout
    ctx = int(re.search(r"^\S+ (\S+) \S sr_probe_render$", nm, re.M).group(1), 16)
    print("## Renderer RAM on Cortex-M3 (-Os), beyond the scene and the line buffer")
    print(f"render context sizeof(sr_render_t): {ctx} bytes")
    print(f"worst-case render-path stack:       {total} bytes "
          f"({' -> '.join(f'{f} {frames.get(f, 0)}' for f in chain)})")
    print(f"largest single frame:               {largest[0]} bytes ({largest[1]})")
    print(f"total:                              {ctx + total} bytes (target <= 2048)")
    print()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=240)
    ap.add_argument("--scenes", nargs="*", type=Path,
                    default=sorted((ROOT / "scenes").glob("*.toml")))
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        if shutil.which("valgrind"):
            host_table(a.scenes, a.size, tmp)
        else:
            print("## Host instructions per pixel: SKIP (valgrind not found)\n")
        arm_size(tmp)
        stack_and_ram(tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
