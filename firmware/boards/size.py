#!/usr/bin/env python3
"""`make size`: flash and RAM of each board image, and its worst-case stack.

Flash = boot block + .text + .ARM.exidx + .data (initial values); the chip's
flash and RAM come from the board's linker script (the map file). Static RAM = .data +
.bss; the scene memory inside it (the app's two scene arenas and its two
blob buffers) is read from the image's .sr_info facts, and "RAM beyond the
scenes" is static RAM - scene memory + the reserved stack (which must hold
the worst case). The virtual panel's
GRAM (.vpanel, mps2-an385 only) stands for the LCD's own memory and is shown
apart.

Worst-case stack: GCC's call graph with frame sizes (-fcallgraph-info=su,
one .ci per object) is searched for the deepest path from Reset_Handler,
plus the deepest interrupt handler and the 32-byte exception frame (all
interrupts share one priority, so they do not nest). An indirect call (a
seam: transport, panel, bus, counter) is taken to reach the deepest of the
functions that are called only through pointers; a cycle through such an
edge is a product of that approximation and is cut (a cycle of direct calls
would be recursion and is reported). Library functions without a .ci
(memcpy, 64-bit division) count EXTERN_FRAME bytes each.
"""
from __future__ import annotations

import argparse
import re
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

EXTERN_FRAME = 64
#: 64 KiB: the smallest chip of a supported board has 256 KiB of flash; the
#: target keeps the renderer small enough for a 64 KiB part (it was 48 KiB
#: until meshes added about 5.7 KiB: their walk, loader checks and normals)
FLASH_TARGET = 64 * 1024
RAM_TARGET = 8 * 1024
ROOTS = ("Reset_Handler",)
ISRS = ("fault_handler", "systick_handler")
MEMORY = re.compile(r"^(FLASH|RAM)\s+0x[0-9a-fA-F]+\s+0x([0-9a-fA-F]+)", re.M)


def chip(elf: Path) -> tuple[int, int]:
    """The chip's flash and RAM, as the board's linker script gave them (the
    map file's memory configuration), so no list of boards is kept here."""
    found = dict(MEMORY.findall(elf.with_suffix(".map").read_text()))
    if set(found) != {"FLASH", "RAM"}:
        raise SystemExit(f"size: {elf.with_suffix('.map')}: no FLASH and RAM regions")
    return int(found["FLASH"], 16), int(found["RAM"], 16)


def tool(elf: Path, name: str) -> str:
    """Binutils program `name` for this image: the prefix its build recorded
    (binutils.txt, from the board family's family.mk), else arm-none-eabi-."""
    rec = elf.with_name("binutils.txt")
    prefix = rec.read_text().strip() if rec.exists() else "arm-none-eabi-"
    return prefix + name


def sections(elf: Path) -> dict[str, int]:
    out = subprocess.run([tool(elf, "size"), "-A", str(elf)], capture_output=True, text=True,
                         check=True).stdout
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)", out, re.M)}


def facts(elf: Path) -> tuple[int, int, int]:
    with tempfile.TemporaryDirectory() as tmp:
        dump = Path(tmp) / "info"
        subprocess.run([tool(elf, "objcopy"), f"--dump-section=.sr_info={dump}", str(elf),
                        str(Path(tmp) / "x.elf")], capture_output=True, check=True)
        magic, arena, staging, gram = struct.unpack("<4I", dump.read_bytes()[:16])
    if magic != 0x53524946:
        raise SystemExit(f"size: {elf}: no scanray facts in .sr_info")
    return arena, staging, gram


def linked(elf: Path) -> set[str]:
    out = subprocess.run([tool(elf, "nm"), str(elf)], capture_output=True, text=True,
                         check=True).stdout
    return {p[2] for p in (ln.split() for ln in out.splitlines()) if len(p) == 3 and
            p[1] in "tTwW"}


NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"\\]+)\\n[^"]*?\\n(\d+) bytes '
                  r'\(([^)]*)\)"')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')


def callgraph(obj_dir: Path, present: set[str]) -> tuple[dict, dict, dict, list[str]]:
    frame: dict[str, int] = {}
    name: dict[str, str] = {}
    calls: dict[str, set[str]] = {}
    notes: list[str] = []
    for ci in sorted(obj_dir.rglob("*.ci")):
        text = ci.read_text()
        for m in NODE.finditer(text):
            title, fn, size, kind = m.groups()
            frame[title] = int(size)
            name[title] = fn
            if "dynamic" in kind and "bounded" not in kind:
                notes.append(f"{fn} has a dynamic frame")
        for m in EDGE.finditer(text):
            calls.setdefault(m.group(1), set()).add(m.group(2))
    # keep only functions that survived --gc-sections
    live = {t for t in frame if name[t] in present}
    return frame, name, {k: v for k, v in calls.items() if k in live}, notes


#: on the search's stack, where a path went through an indirect call
VIA = "(via a pointer)"


def worst_stack(obj_dir: Path, elf: Path) -> tuple[int, str, list[str]]:
    present = linked(elf)
    frame, name, calls, notes = callgraph(obj_dir, present)
    by_name = {name[t]: t for t in frame if name[t] in present}
    called_directly = {t for srcs in calls.values() for t in srcs if t != "__indirect_call"}
    indirect = [t for t in by_name.values() if t not in called_directly and name[t] not in
                ROOTS + ISRS + ("main",)]
    externs: set[str] = set()
    memo: dict[str, tuple[int, list[str]]] = {}

    def depth(t: str, stack: tuple[str, ...]) -> tuple[int, list[str]]:
        if t in memo:
            return memo[t]
        if t == "__indirect_call":
            best = (0, [])
            for c in indirect:
                if c not in stack:
                    # the hop is marked on the stack: a cycle through it
                    # is the approximation's, not recursion (below)
                    d = depth(c, stack + (VIA,))
                    best = max(best, d, key=lambda x: x[0])
            return best
        if t not in frame:
            externs.add(t)
            return EXTERN_FRAME, [t + "(extern)"]
        best = (0, [])
        for c in sorted(calls.get(t, ())):
            if c in stack:
                if c != "__indirect_call" and VIA not in stack[stack.index(c):]:
                    notes.append(f"recursion: {name.get(t, t)} -> {name.get(c, c)}")
                continue
            d = depth(c, stack + (t,))
            if d[0] > best[0]:
                best = d
        r = (frame[t] + best[0], [name[t]] + best[1])
        if not any(s in stack for s in calls.get(t, ())):
            memo[t] = r
        return r

    main_d, main_path = max((depth(by_name[r], ()) for r in ROOTS if r in by_name),
                            key=lambda x: x[0])
    isr_d, isr_path = max((depth(by_name[r], ()) for r in ISRS if r in by_name),
                          key=lambda x: x[0])
    total = main_d + isr_d + 32
    path = " > ".join(main_path) + f"  (+ interrupt {isr_d} + 32 B exception frame)"
    if externs:
        notes.append(f"extern at {EXTERN_FRAME} B each: {', '.join(sorted(externs))}")
    return total, path, sorted(set(notes))


def kib(n: int) -> str:
    return f"{n / 1024:.1f} KiB"


def report(build: Path, board: str, verbose: bool) -> bool:
    elf = build / board / "firmware.elf"
    if not elf.exists():
        print(f"{board}: not built (make firmware BOARD={board})")
        return False
    s = sections(elf)
    arena, staging, gram = facts(elf)
    flash = s.get(".sr_boot", 0) + s.get(".text", 0) + s.get(".ARM.exidx", 0) + s.get(".data", 0)
    static = s.get(".data", 0) + s.get(".bss", 0)
    scenes = arena + staging
    stack, path, notes = worst_stack(build / board / "obj", elf)
    reserved = s.get(".stack", 0)
    beyond = static - scenes + reserved
    chip_flash, chip_ram = chip(elf)
    ram_total = static + s.get(".stack", 0) + s.get(".vpanel", 0)
    ok = flash <= FLASH_TARGET and beyond <= RAM_TARGET and flash <= chip_flash and \
        ram_total <= chip_ram and stack <= s.get(".stack", 0)
    print(f"{board}:")
    print(f"  flash            {flash:7d} B  {kib(flash):>10}   (target <= 64 KiB; chip "
          f"{kib(chip_flash)})")
    print(f"  static RAM       {static:7d} B  {kib(static):>10}   (.data + .bss)")
    print(f"    scene memory   {scenes:7d} B  {kib(scenes):>10}   (2 arenas {arena} B + 2 blob "
          f"buffers {staging} B: scenes up to {staging // 2 // 1024} KiB)")
    print(f"  worst-case stack {stack:7d} B  {kib(stack):>10}   (reserved {s.get('.stack', 0)} B)")
    print(f"  RAM beyond scenes{beyond:7d} B  {kib(beyond):>10}   (static - scenes + reserved "
          f"stack; target <= 8 KiB)")
    if gram:
        print(f"  virtual panel    {gram:7d} B  {kib(gram):>10}   (.vpanel: the LCD's GRAM, "
              "not board RAM)")
    print(f"  RAM in all       {ram_total:7d} B  {kib(ram_total):>10}   (chip {kib(chip_ram)})"
          f"  {'OK' if ok else 'OVER'}")
    if verbose:
        print(f"  deepest path: {path}")
        for n in notes:
            print(f"  note: {n}")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", type=Path, default=Path("build/fw"))
    ap.add_argument("--no-arm", action="store_true",
                    help="no board family's compiler is present: nothing to measure")
    ap.add_argument("-v", "--verbose", action="store_true", help="print the deepest call path")
    ap.add_argument("boards", nargs="*",
                    help="bare-metal boards (default: every image under --build)")
    args = ap.parse_args()
    if args.no_arm:
        print("size: no bare-metal board's compiler found, no image to measure")
        return 0
    boards = args.boards or sorted(p.parent.name for p in args.build.glob("*/firmware.elf"))
    ok = all([report(args.build, b, args.verbose) for b in boards])
    lx = args.build / "linux-spidev" / "scanray-spidev"
    if lx.exists():
        out = subprocess.run(["size", str(lx)], capture_output=True, text=True).stdout.split()
        if len(out) >= 9:
            print(f"linux-spidev: a Linux process; text {out[6]} B, data {out[7]} B, "
                  f"bss {out[8]} B")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
