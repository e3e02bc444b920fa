#!/usr/bin/env python3
"""`make bench` for the boards: Cortex-M3 instructions per pixel of every
scene in scenes/ at 240x240, from the mps2-an385 firmware's own STATS under
`qemu-system-arm -icount shift=0` (SysTick ticks x 40 instructions), next to
the host figure: x86-64 instructions per pixel of the simulator rendering
the same blob at the same size, counted by callgrind inside
sr_render_line_rgb565 only (the same function the firmware's STATS times),
or without valgrind the render time per pixel; then the time a
240x240 frame spends on the SPI bus versus rendering, per line, computed
from the bytes the driver sends (sr_mipi_frame_bytes: 2 bytes a pixel plus
11 window bytes a frame) at stated SPI clocks, with the render time of a
100 MHz Cortex-M at one instruction a cycle (a lower bound).

The RP2040 table: frame time and frames per second of every scene at
240x240 on the rp2040-pico firmware under the rp2040js emulator, at each
CLOCK_MHZ (125, 133, 150, 200), one core and two cores. A frame's time is
its whole-frame ticks from STATS (render, SPI bus waits and link: SysTick
at the core clock) at that clock. rp2040js's cycle model takes the ARMv6-M
instruction timings with no wait states, so the render's cycles should not
change with the clock while the SPI bus (a fixed panel limit over an even
divisor of clk_peri) does: both are measured at every clock, not assumed,
and the table says which changed. Two cores: the CORES=2 CORE1_INLINE=0
image under the runner's --core1 (a second emulated core), or "n/a" where
the runner has no such option. The XIP estimate: the one-core image at
125 MHz under --xip-cache (the runner's model of the 16 KiB XIP cache,
each miss charged the 03h transfer of a line), misses per pixel and the
frame's slowdown, for classic and sky (--xip-all: every scene). The
RP2040 phase waits for each emulated chip's own first answer (it renders
its boot scene first) with a generous deadline, and a scene that fails
is printed as failed; the rest go on. Skipped, with the reason, when Node
or the emulator is missing.

The mesh scene is measured twice: scenes/mesh.toml and `mesh4`, the same
surface with every face cut into four coplanar ones (tools/gen_models.py
--split 1, 12,288 faces, the same picture), and their ratio printed
(issue 21's goals: mesh <= 3,000 M3 instructions a pixel, mesh4 <= 1.25x
that). mesh4's blob is larger than the Pico's scene capacity, so on the
RP2040 it is built into the image as its boot scene (make firmware
SCENE=..., read in place from flash) and measured from there.

The Cortex-M0 column (with --elf-m0): the same mps2-an385 firmware built
with CPU=cortex-m0 (ARMv6-M: no long multiply, divide or CLZ), run by the
same QEMU and counted the same way, and its ratio to the M3.

Adaptive sampling and progressive display (issue 23), per scene: on the
M3 the same QEMU captures each scene three times, --no-adaptive (full,
the figure the tables above use), --adaptive, and --progressive (drawn on
the virtual panel in interlaced passes, the glass read back); it prints
full and adaptive instructions per pixel and their ratio (the goal,
adaptive <= 0.5 x full on classic, demo, lights, sky and mesh, met or
MISSED), and the progressive frame's first full-screen picture (the end
of pass 1, from STATS) in instructions, ms at 100 MHz and one instruction
a cycle, and as a part of its frame, with its render and whole-frame
instructions against the plain frame's (render within 3 % is the goal;
the whole frame includes the virtual panel's decoding of the 2.5x pixels
a progressive frame sends, which a real panel's controller does in
hardware). On the RP2040 the session at the first clock, one core, also
draws copies of each scene with render.adaptive = true and with
render.progressive = true (upload --show: RENDER takes the scene's keys),
for render cycles per pixel full and adaptive, and the first full-screen
picture in cycles and ms at the clock next to the whole frame's ms (mesh4,
a boot scene, is left out). --adaptive-only runs just these (the RP2040
at the first clock, one core); --no-adaptive leaves them out.

    bench.py [--size 240] [--scenes scenes/*.toml] [--elf-m0 ELF] [--no-rp2040]
             [--rp2040-only] [--rp2040-clocks 125,133,150,200] [--no-xip] [--xip-all]
             [--adaptive-only | --no-adaptive]
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCANRAY = ROOT / ".venv" / "bin" / "scanray"
BUILD = Path(os.environ.get("BUILD", ROOT / "build"))
SIM = BUILD / "sim" / "scanray-sim"
ELF = BUILD / "fw" / "mps2-an385" / "firmware.elf"
RUNNER = ROOT / "firmware" / "boards" / "mps2-an385" / "qemu_run.py"
RP_OUT = BUILD / "fw" / "rp2040-pico"
RP_MODULES = BUILD / "rp2040-node" / "node_modules"
RP_RUNNER = ROOT / "firmware" / "boards" / "rp2040-pico" / "runner.mjs"
TARGETS = {"classic": 650, "raycast": 750, "sky": 550, "demo": 1400, "lights": 2000,
           "triangles": 4000, "mirrors": 5000,  # M3 instructions per pixel (issue 8)
           "mesh": 3000}  # (issue 21)
SPLIT_TARGET = 1.25  # mesh4 / mesh, M3 instructions (issue 21)
CLOCKS = [("STM32F411 SPI1, ST7789 (100 MHz / 2)", 50e6),
          ("linux-spidev default cap", 32e6),
          ("ILI9341 datasheet limit", 10e6)]


def cli(*args: str) -> str:
    r = subprocess.run([str(SCANRAY), *args], capture_output=True, text=True, timeout=1800,
                       check=False)
    if r.returncode:
        raise SystemExit(f"bench: scanray {' '.join(args)}: {r.stderr.strip()}")
    return r.stdout


def host_instr_per_pixel(blob: Path, size: int, out: Path) -> float | None:
    if shutil.which("valgrind") is None:
        return None
    cg = out.with_suffix(".cg")
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}",
                    "--toggle-collect=sr_render_line_rgb565", str(SIM), str(blob), "--format",
                    "rgb565", "--width", str(size), "--height", str(size), "-o", str(out)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    m = re.search(r"^(?:summary|totals):\s+(\d+)", cg.read_text(), re.M)
    return int(m.group(1)) / (size * size) if m else None


def host_ns_per_pixel(blob: Path, size: int, out: Path) -> float:
    def best(w: int) -> float:
        times = []
        for _ in range(3):
            t = time.perf_counter()
            subprocess.run([str(SIM), str(blob), "--format", "rgb565", "--width", str(w),
                            "--height", str(w), "-o", str(out)], check=True)
            times.append(time.perf_counter() - t)
        return min(times)
    return max(0.0, best(size) - best(1)) / (size * size) * 1e9


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def serving(cmd: list[str], what: str, startup: float = 20) -> Iterator[None]:
    """A runner (QEMU's or the emulator's) that prints "link on socket://"
    when it listens (within `startup` seconds); stopped when the block ends."""
    log = tempfile.NamedTemporaryFile("w+", suffix=".log")
    proc = subprocess.Popen(cmd, stdout=log, stderr=log)
    try:
        deadline = time.monotonic() + startup
        while "link on socket://" not in Path(log.name).read_text():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"bench: {what} did not start:\n" + Path(log.name).read_text())
            time.sleep(0.05)
        yield
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _num(pattern: str, text: str) -> float | None:
    """The first group of `pattern` (a multiline regex) in text as a
    number (thousands commas allowed), or None."""
    m = re.search(pattern, text, re.M)
    return float(m.group(1).replace(",", "")) if m else None


def qemu_runs(elf: Path, scenes: list[Path], size: int,
              variants: dict[str, tuple[str, ...]]) -> dict[str, dict[str, dict[str, float]]]:
    """Per variant (a name and its capture options, e.g. ("--adaptive",)),
    per scene, the STATS of the firmware `elf` under QEMU after a capture
    at size x size: instructions per pixel ("ipp"), rays per pixel
    ("rpp"), the render's and the whole frame's instructions ("render",
    "frame": 0 where STATS has none) and the progressive frame's first
    pass ("pass1": 0 when not progressive). One QEMU, one upload a scene."""
    port = free_port()
    url = f"socket://127.0.0.1:{port}"
    out: dict[str, dict[str, dict[str, float]]] = {v: {} for v in variants}
    with serving([sys.executable, str(RUNNER), "--port", str(port), "--timeout", "3600",
                  str(elf)], "QEMU"), tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            # Waits are generous: QEMU's wall-clock speed varies with the
            # machine's load, and the counts do not depend on it.
            cli("upload", str(scene), "--port", url, "--no-progress", "--timeout", "10")
            for name, capture in variants.items():
                cli("capture", "--port", url, "-o", str(Path(tmp) / "f.png"), "--width",
                    str(size), "--height", str(size), "--no-progress", "--timeout", "60",
                    *capture)
                st = cli("stats", "--port", url, "--timeout", "10")
                ipp = _num(r"^instructions per pixel: ([0-9.]+)", st)
                rpp = _num(r"^rays per pixel: ([0-9.]+)", st)
                if ipp is None or rpp is None:
                    raise SystemExit(f"bench: {scene.stem} ({name}): no instruction count in "
                                     f"STATS:\n{st}")
                out[name][scene.stem] = {
                    "ipp": ipp, "rpp": rpp, "render": _num(r"^instructions: (\d+)", st) or 0.0,
                    "frame": _num(r"^frame instructions: (\d+)", st) or 0.0,
                    "pass1": _num(r"^first full picture: ([\d,]+) instructions", st) or 0.0}
    return out


def qemu_stats(elf: Path, scenes: list[Path], size: int,
               *capture: str) -> dict[str, tuple[float, float]]:
    """Instructions and rays per pixel of each scene from the STATS of the
    firmware `elf` under QEMU, after a capture at size x size (with the
    capture options given, e.g. --adaptive)."""
    rows = qemu_runs(elf, scenes, size, {"": capture})[""]
    return {n: (r["ipp"], r["rpp"]) for n, r in rows.items()}


#: the M3 runs of the adaptive and progressive tables: their capture options
M3_VARIANTS = {"full": ("--no-adaptive", "--no-progressive"),
               "adaptive": ("--adaptive", "--no-progressive"),
               "progressive": ("--no-adaptive", "--progressive")}
ADAPTIVE_TARGET = 0.5  # adaptive / full M3 instructions (issue 23) on these scenes:
ADAPTIVE_SCENES = ("classic", "demo", "lights", "sky", "mesh")
PROGRESSIVE_TARGET = 0.03  # progressive vs plain render instructions (issue 23)
M3_MHZ = 100  # the M3's ms: at 100 MHz, one instruction a cycle (a lower bound)


RP_CLOCKS = (125, 133, 150, 200)
RP_DEADLINE = 900  # s: the first answer of an emulated chip on a busy machine


def cli_try(*args: str, timeout: float = 1800) -> str | None:
    """scanray ARGS; None (and the reason on stderr) when it fails."""
    try:
        r = subprocess.run([str(SCANRAY), *args], capture_output=True, text=True,
                           timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        print(f"bench: scanray {args[0]}: no end after {timeout:.0f} s", file=sys.stderr)
        return None
    if r.returncode:
        print(f"bench: scanray {' '.join(args)}: {r.stderr.strip()}", file=sys.stderr)
        return None
    return r.stdout


def rp2040_image(mhz: int, cores: int) -> Path:
    """The rp2040-pico image at CLOCK_MHZ=mhz (CORES=2 CORE1_INLINE=0 for
    two cores), in a build directory of its own."""
    build = BUILD / f"bench-rp2040-{mhz}-{cores}"
    subprocess.run(["make", "--no-print-directory", "-s", f"BUILD={build}", "fw-rp2040-pico",
                    f"CLOCK_MHZ={mhz}", f"CORES={cores}", "CORE1_INLINE=0", "SCENE="],
                   cwd=ROOT, check=True, capture_output=True)
    return build / "fw" / "rp2040-pico" / "firmware.bin"


@contextmanager
def rp2040_serving(image: Path, *options: str) -> Iterator[tuple[str, Path] | None]:
    """The image under the emulator runner, its first answer seen; yields
    (url, log) or None when the runner refuses one of the options."""
    port = free_port()
    log = Path(tempfile.mkstemp(suffix=".log")[1])
    with open(log, "w") as f:
        proc = subprocess.Popen(["node", str(RP_RUNNER), "--modules", str(RP_MODULES),
                                 "--bootrom", str(RP_OUT / "bootrom.bin"), "--keep", "--port",
                                 str(port), "--timeout", "7200", *options, str(image)],
                                stdout=f, stderr=f)
    try:
        # The runner boots the chip (clocks, panel, USB enumeration) in
        # emulated time before it listens: as long as that takes here.
        deadline = time.monotonic() + RP_DEADLINE
        while "link on socket://" not in log.read_text():
            if proc.poll() is not None:
                if "unknown option" in log.read_text():
                    yield None
                    return
                raise SystemExit("bench: the rp2040 emulator did not start:\n" + log.read_text())
            if time.monotonic() > deadline:
                raise SystemExit("bench: the rp2040 emulator did not start:\n" + log.read_text())
            time.sleep(0.05)
        url = f"socket://127.0.0.1:{port}"
        # Its first answer (the boot frame answers HELLO between rows).
        deadline = time.monotonic() + RP_DEADLINE
        while cli_try("info", "--port", url, "--timeout", "30", timeout=RP_DEADLINE) is None:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise SystemExit("bench: the rp2040 emulator never answered:\n" + log.read_text())
        yield url, log
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.unlink(missing_ok=True)


def rp2040_frames(url: str, scenes: list[Path], size: int) -> dict[str, dict[str, float] | None]:
    """Per scene, from STATS after the scene is uploaded and drawn on the
    panel (RENDER: no pixels over the link) at the panel's size x size:
    render cycles, whole-frame cycles (the SPI bus included), the clock.
    None for a scene that failed."""
    out: dict[str, dict[str, float] | None] = {}
    for scene in scenes:
        out[scene.stem] = None
        # A frame of a heavy scene is minutes of emulation: wait long.
        if not cli_try("upload", str(scene), "--port", url, "--no-progress", "--show",
                       "--timeout", "300"):
            continue
        out[scene.stem] = _stats_row(cli_try("stats", "--port", url, "--timeout", "30") or "",
                                     scene.stem, size)
    return out


def _stats_row(st: str, name: str, size: int) -> dict[str, float] | None:
    m = re.search(r"^cycles: (\d+)$", st, re.M)
    f = re.search(r"^frame cycles: (\d+)", st, re.M)
    c = re.search(r"^frame time: .* at (\d+) MHz", st, re.M)
    if not (m and f and c and re.search(rf"^frame: {size} x {size} \(render\)", st, re.M)):
        print(f"bench: {name}: no {size}x{size} render in STATS:\n{st}", file=sys.stderr)
        return None
    return {"render": float(m.group(1)), "frame": float(f.group(1)), "mhz": float(c.group(1)),
            "pass1": _num(r"^first full picture: ([\d,]+) cycles", st) or 0.0}


def scene_variant(scene: Path, key: str, tmp: Path) -> Path:
    """A copy of `scene` (TOML) in tmp/key/ under the same name, with
    `key = true` in its [render] table (RENDER takes the scene's keys),
    and its relative model paths made absolute (they are relative to the
    scene's own directory)."""
    def absolute(m: re.Match[str]) -> str:
        return m.group(1) + str((scene.parent / m.group(2)).resolve()) + m.group(3)
    text = re.sub(r'^(\s*file\s*=\s*")([^"]+)(")', absolute, scene.read_text(), flags=re.M)
    lines = text.splitlines()
    head = next((i for i, ln in enumerate(lines) if re.match(r"\s*\[render\]\s*(#.*)?$", ln)),
                None)
    if head is None:
        lines += ["", "[render]", f"{key} = true"]
    else:
        end = next((i for i in range(head + 1, len(lines)) if re.match(r"\s*\[", lines[i])),
                   len(lines))
        at = next((i for i in range(head + 1, end) if re.match(rf"\s*{key}\s*=", lines[i])),
                  None)
        if at is None:
            lines.insert(head + 1, f"{key} = true")
        else:
            lines[at] = f"{key} = true"
    text = "\n".join(lines) + "\n"
    try:
        ok = tomllib.loads(text).get("render", {}).get(key) is True
    except tomllib.TOMLDecodeError as e:
        raise SystemExit(f"bench: {scene}: its copy with render.{key} is no TOML: {e}") from e
    if not ok:
        raise SystemExit(f"bench: {scene}: could not set render.{key} in a copy")
    out = tmp / key / scene.name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return out


def split_scene(tmp: Path) -> Path:
    """scenes/mesh.toml with its model's every face cut in four (mesh4)."""
    obj = tmp / "knot4.obj"
    subprocess.run([sys.executable, str(ROOT / "tools" / "gen_models.py"), "--split", "1", "-o",
                    str(obj)], check=True, capture_output=True)
    text = (ROOT / "scenes" / "mesh.toml").read_text()
    assert 'file = "models/knot.obj"' in text
    out = tmp / "mesh4.toml"
    out.write_text(text.replace('file = "models/knot.obj"', f'file = "{obj}"'))
    return out


def rp2040_boot_cycles(scene: Path, size: int) -> dict[str, float] | None:
    """Render and frame cycles of `scene` built into an rp2040-pico image
    (125 MHz, one core) as its boot scene (in flash), from STATS after it
    is drawn on the panel again."""
    build = BUILD / "bench-rp2040"
    subprocess.run(["make", "--no-print-directory", "-s", f"BUILD={build}", "fw-rp2040-pico",
                    f"SCENE={scene}", "CLOCK_MHZ=125", "CORES=1"], cwd=ROOT, check=True,
                   capture_output=True)
    out = build / "fw" / "rp2040-pico"
    port = free_port()
    url = f"socket://127.0.0.1:{port}"
    with serving(["node", str(RP_RUNNER), "--modules", str(RP_MODULES), "--bootrom",
                  str(RP_OUT / "bootrom.bin"), "--keep", "--port", str(port), "--timeout",
                  "3000", str(out / "firmware.bin")], "the rp2040 emulator", RP_DEADLINE):
        # the runner listens once the chip has booted; its boot frame answers
        # HELLO between rows
        cli("info", "--port", url, "--timeout", "300")
        cli("camera", "--show", "--port", url, "--timeout", "300")  # drawn on the panel again
        return _stats_row(cli("stats", "--port", url), scene.stem, size)


def rp2040_skip_reason() -> str | None:
    if shutil.which("node") is None:
        return "node not found"
    for p, hint in ((RP_MODULES / "rp2040js", "make rp2040-emulator"),
                    (RP_OUT / "bootrom.bin", "make rp2040-emulator"),
                    (RP_OUT / "firmware.bin", "make firmware BOARD=rp2040-pico")):
        if not p.exists():
            return f"{p} missing ({hint})"
    return None


Rows = dict[str, "dict[str, float] | None"]
XIP_MISS_CYCLES = (8 + 24 + 64) * 4  # the runner's charge per miss: a line by 03h at clk_sys / 4


RP_SUBSET = ("classic", "sky")  # the scenes measured at the clocks between the first and last


RP_VARIANTS = ("adaptive", "progressive")  # the scene keys of the RP2040's extra frames


def rp2040_phase(scenes: list[Path], size: int, clocks: list[int], xip: bool,
                 xip_all: bool = False, variants: bool = True, only_variants: bool = False
                 ) -> tuple[dict[tuple[int, int], Rows | None], Rows, dict[str, Rows]]:
    """Every scene at the first and the last clock, RP_SUBSET at those
    between, one and two cores (None: the runner has no --core1), and the
    XIP-cache run (the first clock, one core; RP_SUBSET unless xip_all).
    With variants, the same emulator session at the first clock, one core,
    also draws each scene's copies with render.adaptive and with
    render.progressive (RP_VARIANTS; not mesh4, a boot scene); with
    only_variants that session is all there is."""
    plain = [s for s in scenes if s.stem != "mesh4"]
    out: dict[tuple[int, int], Rows | None] = {}
    vrows: dict[str, Rows] = {}
    tmp = Path(tempfile.mkdtemp(prefix="bench-variants-"))
    try:
        for mhz in clocks[:1] if only_variants else clocks:
            some = plain if mhz in (clocks[0], clocks[-1]) else [s for s in plain
                                                                   if s.stem in RP_SUBSET]
            for cores in (1,) if only_variants else (1, 2):
                image = rp2040_image(mhz, cores)
                with rp2040_serving(image, *(["--core1"] if cores == 2 else [])) as served:
                    if served is None:
                        out[(mhz, cores)] = None
                        continue
                    out[(mhz, cores)] = rp2040_frames(served[0], some, size)
                    if variants and (mhz, cores) == (clocks[0], 1):
                        # one session for all: each frame is minutes of emulation
                        for key in RP_VARIANTS:
                            vrows[key] = rp2040_frames(
                                served[0], [scene_variant(s, key, tmp) for s in plain], size)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if only_variants:
        return out, {}, vrows
    if (125, 1) in out and out[(125, 1)] is not None:
        for s in scenes:
            if s.stem == "mesh4":
                try:
                    out[(125, 1)][s.stem] = rp2040_boot_cycles(s, size)
                except (subprocess.CalledProcessError, SystemExit) as e:
                    print(f"bench: mesh4 on the RP2040: {e}", file=sys.stderr)
                    out[(125, 1)][s.stem] = None
    xrows: Rows = {}
    if xip:
        with rp2040_serving(rp2040_image(clocks[0], 1), "--xip-cache") as served:
            if served is not None:
                xrows = rp2040_frames(served[0], plain if xip_all else
                                      [s for s in plain if s.stem in RP_SUBSET], size)
    return out, xrows, vrows


def _ms(row: dict[str, float] | None, mhz: int) -> str:
    if row is None:
        return "failed"
    ms = row["frame"] / (mhz * 1000.0)
    return f"{ms:,.0f} ms {1000.0 / ms:5.2f}"


def _cell(rows: Rows | None, name: str, mhz: int, base: dict[str, float] | None) -> str:
    """ms and fps; '*' where computed from the base clock's cycles (not run
    at this clock)."""
    if rows is None:
        return "n/a"
    if name in rows:
        return _ms(rows[name], mhz) + " "
    return _ms(base, mhz) + "*" if base else "-"


def print_rp2040(res: dict[tuple[int, int], Rows | None], xrows: Rows, names: list[str],
                 clocks: list[int], size: int) -> None:
    px = size * size
    print(f"\nRP2040 (rp2040-pico under rp2040js: Cortex-M0+ timings, no flash wait states, no "
          f"bus contention) at {size}x{size}: frame time and fps at each CLOCK_MHZ, from STATS's "
          "whole-frame ticks (render + SPI bus + link) at that clock:")
    for cores in (1, 2):
        cols = [(m, res.get((m, cores))) for m in clocks]
        label = "one core" if cores == 1 else "two cores (CORES=2, runner --core1)"
        if all(rows is None for _m, rows in cols):
            print(f"  {label}: n/a (emulator without core 1)")
            continue
        print(f"  {label}:")
        print(f"    {'scene':<10} {'cycles/px':>10}" + "".join(f"{f'{m} MHz: ms fps':>20}"
                                                           for m in clocks))
        for name in names:
            base = next((r[name] for _m, r in cols if r and r.get(name)), None)
            cpp = f"{base['frame'] / px:10,.0f}" if base else f"{'-':>10}"
            cells = "".join(f"{_cell(r, name, m, base):>20}" for m, r in cols)
            print(f"    {name:<10} {cpp}{cells}")
    print(f"  (* not run at that clock: the first clock's whole-frame cycles at it; the "
          f"clocks between {clocks[0]} and {clocks[-1]} MHz run {', '.join(RP_SUBSET)})")
    one = res.get((clocks[0], 1)) or {}
    for m in clocks[1:]:
        other = res.get((m, 1)) or {}
        both = [n for n in names if one.get(n) and other.get(n)]
        if not both:
            continue
        dr = max(abs(other[n]["render"] / one[n]["render"] - 1) for n in both)
        df = max(abs(other[n]["frame"] / one[n]["frame"] - 1) for n in both)
        print(f"  measured, {m} vs {clocks[0]} MHz: render cycles "
              + ("identical" if dr == 0 else f"differ by up to {dr:.3%}")
              + f", whole-frame cycles (SPI bus waits) by up to {df:.3%}")
    two = res.get((clocks[0], 2))
    if two:
        for n in names:
            if one.get(n) and two.get(n):
                print(f"  two-core speed-up {n}: {one[n]['frame'] / two[n]['frame']:.2f}x")
    if xrows:
        print(f"  XIP cache (runner --xip-cache at {clocks[0]} MHz, one core: 16 KiB, 2-way, "
              f"8-byte lines; a miss stalls {XIP_MISS_CYCLES} cycles):")
        print(f"    {'scene':<10} {'misses/px':>10} {'stall cycles/px':>16} {'frame slower':>13}")
        for n in names:
            a, b = one.get(n), xrows.get(n)
            if a and b:
                misses = (b["render"] - a["render"]) / XIP_MISS_CYCLES / px
                print(f"    {n:<10} {misses:10.2f} {misses * XIP_MISS_CYCLES:16.0f} "
                      f"{b['frame'] / a['frame'] - 1:13.1%}")
            elif n in xrows:
                print(f"    {n:<10} {'failed':>10}")


def _ratio(a: float, b: float) -> str:
    return f"{a / b:.3f}" if b else "-"


def print_m3_fast(runs: dict[str, dict[str, dict[str, float]]], names: list[str],
                  size: int) -> None:
    """The M3's adaptive and progressive tables (issue 23) from qemu_runs
    with M3_VARIANTS."""
    full, ad, pr = runs["full"], runs["adaptive"], runs["progressive"]
    print(f"\nCortex-M3 (mps2-an385, QEMU) at {size}x{size}, full vs adaptive sampling "
          "(capture --no-adaptive / --adaptive), instructions per pixel from STATS:")
    print(f"  {'scene':<12} {'full':>8} {'adaptive':>9} {'ratio':>6} {'rays/px full -> ad':>18}  "
          f"target (adaptive/full)")
    for n in names:
        f, a = full[n], ad[n]
        r = a["ipp"] / f["ipp"]
        verdict = (f"<= {ADAPTIVE_TARGET}: {'met' if r <= ADAPTIVE_TARGET else 'MISSED'}"
                   if n in ADAPTIVE_SCENES else "")
        print(f"  {n:<12} {f['ipp']:8.0f} {a['ipp']:9.0f} {r:6.3f}   "
              f"{f['rpp']:7.3f} -> {a['rpp']:<5.3f}  {verdict}".rstrip())
    print(f"\nCortex-M3 progressive display at {size}x{size} (capture --progressive on the "
          "virtual panel, --no-adaptive), first full-screen picture = the end of pass 1 "
          f"(every 8th row), ms at {M3_MHZ} MHz and one instruction a cycle (a lower bound):")
    print(f"  {'scene':<12} {'first picture: instr':>21} {'ms':>7} {'of frame':>9} "
          f"{'render prog/plain':>18} {'frame prog/plain':>17}  target (render)")
    for n in names:
        f, p = full[n], pr[n]
        rr = p["render"] / f["render"] if f["render"] else 0.0
        verdict = (f"within {PROGRESSIVE_TARGET:.0%}: "
                   f"{'met' if abs(rr - 1) <= PROGRESSIVE_TARGET else 'MISSED'}")
        if not p["pass1"]:
            print(f"  {n:<12} {'no pass 1 in STATS':>21}")
            continue
        print(f"  {n:<12} {p['pass1']:21,.0f} {p['pass1'] / (M3_MHZ * 1e3):7.1f} "
              f"{_ratio(p['pass1'], p['frame']):>9} {rr:18.4f} "
              f"{_ratio(p['frame'], f['frame']):>17}  {verdict}")
    print("  (render: the tracer's instructions, every row traced once either way; frame: the "
          "whole frame, which here includes the virtual panel decoding every pixel sent to it, "
          "2.5x a plain frame's when progressive (each row of a pass also fills the rows below "
          "it): a real panel's controller does that in hardware, though its SPI bus carries "
          "the 2.5x, which the RP2040's frame times below include)")


def print_rp2040_fast(plain: Rows, vrows: dict[str, Rows], names: list[str],
                      size: int) -> None:
    """The RP2040's adaptive and progressive tables (issue 23): the first
    clock, one core, the scene keys drawn on the panel."""
    px = size * size
    ad, pr = vrows.get("adaptive", {}), vrows.get("progressive", {})
    mesh4 = "mesh4" in names
    names = [n for n in names if n != "mesh4"]
    mhz = next((r["mhz"] for r in plain.values() if r), 0.0)
    print(f"\nRP2040 (rp2040-pico under rp2040js, {mhz:.0f} MHz, one core) at {size}x{size}, "
          "full vs render.adaptive (upload --show: RENDER to the panel), render cycles per "
          "pixel and whole-frame ms (render + SPI bus + link):")
    print(f"  {'scene':<12} {'full':>8} {'adaptive':>9} {'ratio':>6} {'full ms':>9} "
          f"{'adaptive ms':>12}")
    for n in names:
        f, a = plain.get(n), ad.get(n)
        if not f or not a:
            print(f"  {n:<12} {'failed':>8}" + ("" if f else " (full)") + ("" if a else
                                                                            " (adaptive)"))
            continue
        print(f"  {n:<12} {f['render'] / px:8.0f} {a['render'] / px:9.0f} "
              f"{a['render'] / f['render']:6.3f} {f['frame'] / (f['mhz'] * 1e3):9,.0f} "
              f"{a['frame'] / (a['mhz'] * 1e3):12,.0f}")
    print(f"\nRP2040 progressive display ({mhz:.0f} MHz, one core, render.progressive, "
          f"upload --show) at {size}x{size}: the first full-screen picture (end of pass 1) "
          "next to the whole frame:")
    print(f"  {'scene':<12} {'first picture: cycles':>22} {'ms':>7} {'of frame':>9} "
          f"{'frame ms':>9} {'plain ms':>9} {'render prog/plain':>18} {'frame prog/plain':>17}")
    for n in names:
        f, p = plain.get(n), pr.get(n)
        if not f or not p or not p["pass1"]:
            print(f"  {n:<12} {'failed' if not (f and p) else 'no pass 1 in STATS':>22}")
            continue
        print(f"  {n:<12} {p['pass1']:22,.0f} {p['pass1'] / (p['mhz'] * 1e3):7,.0f} "
              f"{p['pass1'] / p['frame']:9.3f} {p['frame'] / (p['mhz'] * 1e3):9,.0f} "
              f"{f['frame'] / (f['mhz'] * 1e3):9,.0f} {p['render'] / f['render']:18.4f} "
              f"{p['frame'] / f['frame']:17.4f}")
    if mesh4:
        print("  (mesh4, built in as the boot scene, is not measured adaptive or progressive)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=240)
    ap.add_argument("--scenes", nargs="*", type=Path,
                    default=sorted((ROOT / "scenes").glob("*.toml")))
    ap.add_argument("--no-rp2040", action="store_true", help="skip the RP2040 emulator column")
    ap.add_argument("--rp2040-only", action="store_true", help="only the RP2040 table")
    ap.add_argument("--rp2040-clocks", default=",".join(map(str, RP_CLOCKS)),
                    help="CLOCK_MHZ settings to measure, comma-separated (the first is the base)")
    ap.add_argument("--no-xip", action="store_true", help="skip the XIP cache estimate")
    ap.add_argument("--xip-all", action="store_true",
                    help="the XIP cache estimate for every scene (else classic and sky)")
    ap.add_argument("--elf-m0", type=Path, default=None,
                    help="the mps2-an385 firmware built with CPU=cortex-m0, measured the same way")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--adaptive-only", action="store_true",
                   help="only the full / adaptive / progressive tables: the M3, and the RP2040 "
                        "at the first clock, one core (no host, M0, other clocks, two cores, "
                        "XIP or bus figures)")
    g.add_argument("--no-adaptive", action="store_true",
                   help="skip the adaptive and progressive runs and their tables")
    args = ap.parse_args()
    size = args.size
    rows = []
    work = Path(tempfile.mkdtemp(prefix="bench-"))
    scenes = list(args.scenes)
    if any(s.stem == "mesh" for s in scenes):
        scenes.append(split_scene(work))
    args.scenes = scenes
    clocks = [int(c) for c in args.rp2040_clocks.split(",") if c]
    t0 = time.monotonic()
    fast = not args.no_adaptive
    runs = {} if args.rp2040_only else qemu_runs(ELF, args.scenes, size,
                                                  M3_VARIANTS if fast else {"full": ()})
    m3 = {n: (r["ipp"], r["rpp"]) for n, r in runs.get("full", {}).items()}
    m0 = qemu_stats(args.elf_m0, args.scenes, size) if args.elf_m0 and not args.adaptive_only \
        else {}
    with tempfile.TemporaryDirectory() as tmp:
        for scene in [] if args.rp2040_only or args.adaptive_only else args.scenes:
            blob = Path(tmp) / (scene.stem + ".srb")
            cli("compile", str(scene), "-o", str(blob))
            hipp = host_instr_per_pixel(blob, size, Path(tmp) / "h.png")
            ns = host_ns_per_pixel(blob, size, Path(tmp) / "h.png") if hipp is None else 0
            ipp, rpp = m3[scene.stem]
            rows.append((scene.stem, ipp, rpp, hipp if hipp is not None else ns))
    rp: dict[tuple[int, int], Rows | None] = {}
    xrows: Rows = {}
    vrows: dict[str, Rows] = {}
    rp_skip = "--no-rp2040" if args.no_rp2040 else rp2040_skip_reason()
    t1 = time.monotonic()
    if rp_skip is None:
        rp, xrows, vrows = rp2040_phase(args.scenes, size, clocks, not args.no_xip,
                                        args.xip_all, fast, args.adaptive_only)
    t2 = time.monotonic()
    names = [s.stem for s in args.scenes]
    if args.adaptive_only:
        if runs:
            print_m3_fast(runs, names, size)
        if rp_skip is None:
            print_rp2040_fast(rp.get((clocks[0], 1)) or {}, vrows, names, size)
        elif not args.no_rp2040:
            print(f"\nRP2040: SKIP: {rp_skip}")
        print(f"(QEMU phase {t1 - t0:.0f} s, the RP2040 phase {t2 - t1:.0f} s)")
        return 0
    if args.rp2040_only:
        if rp_skip is None:
            print_rp2040(rp, xrows, names, clocks, size)
            if fast:
                print_rp2040_fast(rp.get((clocks[0], 1)) or {}, vrows, names, size)
        else:
            print(f"RP2040: SKIP: {rp_skip}")
        print(f"(the RP2040 phase took {t2 - t1:.0f} s)")
        return 0

    print(f"Cortex-M3 (mps2-an385, QEMU -icount shift=0) at {size}x{size}, from STATS"
          + ("; Cortex-M0: the same firmware built for -mcpu=cortex-m0, counted the same way:"
             if m0 else ":"))
    host_label = "x86 instr/px" if shutil.which("valgrind") else "host ns/px"
    print(f"  {'scene':<12} {'M3 instr/px':>12} {'M0 instr/px':>12} {'M0/M3':>6} "
          f"{host_label:>13} {'rays/px':>8}  target (M3)")
    for name, ipp, rpp, host in rows:
        tgt = TARGETS.get(name)
        verdict = "" if tgt is None else f"<= {tgt}: {'met' if ipp <= tgt else 'MISSED'}"
        m0s = (f"{m0[name][0]:12.0f} {m0[name][0] / ipp:6.2f}" if name in m0
               else f"{'-':>12} {'-':>6}")
        print(f"  {name:<12} {ipp:12.0f} {m0s} {host:13.0f} {rpp:8.3f}  {verdict}")
    byname = {r[0]: r[1] for r in rows}
    if "mesh" in byname and "mesh4" in byname:
        ratio = byname["mesh4"] / byname["mesh"]
        print(f"  mesh4 (every face of mesh's model cut in four): {ratio:.3f}x mesh's M3 "
              f"instructions (<= {SPLIT_TARGET}: {'met' if ratio <= SPLIT_TARGET else 'MISSED'})")

    if rp_skip is None:
        rp1 = rp.get((clocks[0], 1)) or {}
        print(f"\nRP2040 Cortex-M0+ render cycles per pixel at {size}x{size} (STATS, "
              f"{clocks[0]} MHz, one core) vs the M3's instructions:")
        for name, ipp, _rpp, _host in rows:
            r = rp1.get(name)
            where = "  (boot scene, in flash)" if name == "mesh4" else ""
            print(f"  {name:<12} " + (f"{r['render'] / (size * size):14.0f} "
                                      f"{r['render'] / (size * size) / ipp:11.2f}x{where}"
                                      if r else f"{'failed':>14}"))
        print_rp2040(rp, xrows, [r[0] for r in rows], clocks, size)
    else:
        print(f"\nRP2040: SKIP: {rp_skip}")
    if fast:
        print_m3_fast(runs, names, size)
        if rp_skip is None:
            print_rp2040_fast(rp.get((clocks[0], 1)) or {}, vrows, names, size)
    print(f"(QEMU and host phases {t1 - t0:.0f} s, the RP2040 phase {t2 - t1:.0f} s)")

    line_bytes = 2 * size
    frame_bytes = 11 + line_bytes * size
    print(f"\nBus vs render per {size}-pixel line ({line_bytes} bytes a line, {frame_bytes} a "
          "frame with the window):")
    for label, hz in CLOCKS:
        bus_us = line_bytes * 8 / hz * 1e6
        print(f"  SPI {hz / 1e6:4.0f} MHz ({label}): bus {bus_us:6.1f} us/line, "
              f"{frame_bytes * 8 / hz * 1e3:6.1f} ms/frame")
    print("  render at 100 MHz, 1 instruction/cycle (lower bound), us/line:")
    for name, ipp, _rpp, _ns in rows:
        r_us = ipp * size / 100e6 * 1e6
        bus50 = line_bytes * 8 / 50e6 * 1e6
        bound = "render-bound" if r_us > bus50 else "bus-bound"
        print(f"    {name:<12} {r_us:8.0f} us/line = {r_us / bus50:5.1f}x the 50 MHz bus "
              f"time ({bound}; with DMA the bus time hides behind rendering)")
    shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
