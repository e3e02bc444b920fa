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

The RP2040 column: Cortex-M0+ cycles per pixel from the rp2040-pico
firmware's STATS (SysTick at the core clock) under the rp2040js emulator,
whose cycle model takes the ARMv6-M instruction timings and no wait states
(no XIP cache misses, no bus contention), and the render time of a
240x240 frame at 125 MHz from it (one core: the emulator has no core 1,
so the two-core build is not measured). Skipped, with the reason, when Node or
the emulator is missing.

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

    bench.py [--size 240] [--scenes scenes/*.toml] [--elf-m0 ELF] [--no-rp2040]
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
RP_HZ = 125e6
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
def serving(cmd: list[str], what: str) -> Iterator[None]:
    """A runner (QEMU's or the emulator's) that prints "link on socket://"
    when it listens; stopped when the block ends."""
    log = tempfile.NamedTemporaryFile("w+", suffix=".log")
    proc = subprocess.Popen(cmd, stdout=log, stderr=log)
    try:
        deadline = time.monotonic() + 20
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


def qemu_stats(elf: Path, scenes: list[Path], size: int) -> dict[str, tuple[float, float]]:
    """Instructions and rays per pixel of each scene from the STATS of the
    firmware `elf` under QEMU, after a capture at size x size."""
    port = free_port()
    url = f"socket://127.0.0.1:{port}"
    out = {}
    with serving([sys.executable, str(RUNNER), "--port", str(port), "--timeout", "1200",
                  str(elf)], "QEMU"), tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            # Waits are generous: QEMU's wall-clock speed varies with the
            # machine's load, and the counts do not depend on it.
            cli("upload", str(scene), "--port", url, "--no-progress", "--timeout", "10")
            cli("capture", "--port", url, "-o", str(Path(tmp) / "f.png"), "--width", str(size),
                "--height", str(size), "--no-progress", "--timeout", "60")
            st = cli("stats", "--port", url, "--timeout", "10")
            ipp = float(re.search(r"^instructions per pixel: ([0-9.]+)", st, re.M).group(1))
            rpp = float(re.search(r"^rays per pixel: ([0-9.]+)", st, re.M).group(1))
            out[scene.stem] = (ipp, rpp)
    return out


def rp2040_cycles(url: str, scenes: list[Path], size: int) -> dict[str, float]:
    """Cycles per pixel of each scene on the emulated RP2040 (STATS)."""
    out = {}
    # The chip renders its boot scene before it serves the link: wait for
    # its first answer as long as the emulation takes.
    cli("info", "--port", url, "--timeout", "30")
    with tempfile.TemporaryDirectory() as tmp:
        for scene in scenes:
            cli("upload", str(scene), "--port", url, "--no-progress", "--timeout", "10")
            # A row of a heavy scene takes seconds of emulation: wait long.
            cli("capture", "--port", url, "-o", str(Path(tmp) / "f.png"), "--width", str(size),
                "--height", str(size), "--no-progress", "--timeout", "60")
            st = cli("stats", "--port", url)
            out[scene.stem] = float(re.search(r"^cycles per pixel: ([0-9.]+)", st, re.M).group(1))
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


def rp2040_boot_cycles(scene: Path, size: int) -> float:
    """Cycles per pixel of `scene` built into an rp2040-pico image as its
    boot scene (in flash), from STATS after a capture."""
    build = BUILD / "bench-rp2040"
    subprocess.run(["make", "--no-print-directory", "-s", f"BUILD={build}", "fw-rp2040-pico",
                    f"SCENE={scene}"], cwd=ROOT, check=True, capture_output=True)
    out = build / "fw" / "rp2040-pico"
    port = free_port()
    url = f"socket://127.0.0.1:{port}"
    with serving(["node", str(RP_RUNNER), "--modules", str(RP_MODULES), "--bootrom",
                  str(RP_OUT / "bootrom.bin"), "--keep", "--port", str(port), "--timeout",
                  "3000", str(out / "firmware.bin")], "the rp2040 emulator"), \
            tempfile.TemporaryDirectory() as tmp:
        # it renders its boot scene first: wait as long as the emulation takes
        cli("info", "--port", url, "--timeout", "300")
        cli("capture", "--port", url, "-o", str(Path(tmp) / "f.png"), "--width", str(size),
            "--height", str(size), "--no-progress", "--timeout", "120")
        st = cli("stats", "--port", url)
    return float(re.search(r"^cycles per pixel: ([0-9.]+)", st, re.M).group(1))


def rp2040_skip_reason() -> str | None:
    if shutil.which("node") is None:
        return "node not found"
    for p, hint in ((RP_MODULES / "rp2040js", "make rp2040-emulator"),
                    (RP_OUT / "firmware.bin", "make firmware BOARD=rp2040-pico")):
        if not p.exists():
            return f"{p} missing ({hint})"
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=240)
    ap.add_argument("--scenes", nargs="*", type=Path,
                    default=sorted((ROOT / "scenes").glob("*.toml")))
    ap.add_argument("--no-rp2040", action="store_true", help="skip the RP2040 emulator column")
    ap.add_argument("--elf-m0", type=Path, default=None,
                    help="the mps2-an385 firmware built with CPU=cortex-m0, measured the same way")
    args = ap.parse_args()
    size = args.size
    rows = []
    work = Path(tempfile.mkdtemp(prefix="bench-"))
    scenes = list(args.scenes)
    if any(s.stem == "mesh" for s in scenes):
        scenes.append(split_scene(work))
    args.scenes = scenes
    m3 = qemu_stats(ELF, args.scenes, size)
    m0 = qemu_stats(args.elf_m0, args.scenes, size) if args.elf_m0 else {}
    with tempfile.TemporaryDirectory() as tmp:
        for scene in args.scenes:
            blob = Path(tmp) / (scene.stem + ".srb")
            cli("compile", str(scene), "-o", str(blob))
            hipp = host_instr_per_pixel(blob, size, Path(tmp) / "h.png")
            ns = host_ns_per_pixel(blob, size, Path(tmp) / "h.png") if hipp is None else 0
            ipp, rpp = m3[scene.stem]
            rows.append((scene.stem, ipp, rpp, hipp if hipp is not None else ns))
    rp: dict[str, float] = {}
    rp_skip = "--no-rp2040" if args.no_rp2040 else rp2040_skip_reason()
    if rp_skip is None:
        port = free_port()
        with serving(["node", str(RP_RUNNER), "--modules", str(RP_MODULES), "--bootrom",
                      str(RP_OUT / "bootrom.bin"), "--keep", "--port", str(port), "--timeout",
                      "3000", str(RP_OUT / "firmware.bin")], "the rp2040 emulator"):
            rp = rp2040_cycles(f"socket://127.0.0.1:{port}",
                               [s for s in args.scenes if s.stem != "mesh4"], size)
        for s in args.scenes:
            if s.stem == "mesh4":
                rp[s.stem] = rp2040_boot_cycles(s, size)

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

    if rp:
        print(f"\nRP2040 (rp2040-pico, rp2040js cycle model: M0+ timings, no XIP or bus wait "
              f"states) at {size}x{size}, from STATS, one core:")
        print(f"  {'scene':<12} {'M0+ cycles/px':>14} {'vs M3 instr':>12} "
              f"{'render s/frame @125MHz':>23}")
        for name, ipp, _rpp, _host in rows:
            cpp = rp[name]
            where = "  (boot scene, in flash)" if name == "mesh4" else ""
            print(f"  {name:<12} {cpp:14.0f} {cpp / ipp:11.2f}x "
                  f"{cpp * size * size / RP_HZ:23.2f}{where}")
        print("  two cores (CORES=2): not measured - rp2040js runs core 0 only")
    else:
        print(f"\nRP2040: SKIP: {rp_skip}")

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
