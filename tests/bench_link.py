"""`make bench` figures for the serial link (issue 3).

Starts the simulator as a device, uploads scenes/classic.toml and captures
240x240 frames over a pseudo-terminal and over TCP, raw (4 rows per LINES
packet, the client's default, and 1 row per packet). Prints, per case:
frames per second, payload bytes (pixels) / bytes on the wire, and the
overhead per row in bytes. Then, with run-length coded rows (LINES_RLE, the
client's default when the device offers it), the compression ratio (pixel
bytes / bytes on the wire) and fps for each scene in scenes/ over the pty.
Run: .venv/bin/python tests/bench_link.py
"""

from __future__ import annotations

import sys
import time

from device_helpers import SimDevice
from helpers import ROOT, SIM
from scanray.blob import compile_scene
from scanray.client import Client
from scanray.scene import load_scene

W = H = 240
FRAMES = 20


def bench(kind: str, lpp: int, rle: bool = False, scene: str = "classic.toml",
          frames: int = FRAMES) -> tuple[float, float, float, int]:
    with SimDevice(kind) as dev, Client(dev.url, timeout=2.0) as c:
        c.upload(compile_scene(load_scene(ROOT / "scenes" / scene)).blob)
        c.capture(W, H, lines_per_packet=lpp, rle=rle)  # warm up
        payload = wire = 0
        t0 = time.monotonic()
        for _ in range(frames):
            f = c.capture(W, H, lines_per_packet=lpp, rle=rle)
            assert len(f.rows) == H and f.retries == 0
            payload += f.payload_bytes
            wire += f.wire_bytes
        dt = time.monotonic() - t0
        st = c.stats()
    render_s = st.ticks * max(1, st.scale) / 1e6
    return frames / dt, payload / wire, (wire - payload) / (frames * H), int(render_s * 1e6)


def main() -> int:
    if not SIM.exists():
        print(f"bench-link: {SIM} missing, run make first")
        return 1
    print(f"link: {W}x{H} RGB565 capture of scenes/classic.toml, {FRAMES} frames per case")
    print(f"  {'transport':10} {'rows/packet':>11} {'fps':>7} {'payload/wire':>13} "
          f"{'overhead/row':>13} {'render/frame':>13}")
    for kind in ("pty", "tcp"):
        for lpp in (4, 1):
            fps, eff, per_row, render_us = bench(kind, lpp)
            print(f"  {kind:10} {lpp:>11} {fps:>7.1f} {eff:>13.4f} {per_row:>11.2f} B "
                  f"{render_us / 1000:>10.2f} ms")
    print("  (payload = pixel bytes; wire = every byte the host received for the frame,"
          " final response included; target payload/wire >= 0.97)")
    print(f"run-length coded rows (LINES_RLE) over the pty, {W}x{H}, 5 frames per scene")
    print(f"  {'scene':16} {'ratio':>7} {'fps':>7}")
    for scene in sorted((ROOT / "scenes").glob("*.toml")):
        fps, ratio, _, _ = bench("pty", 1, rle=True, scene=scene.name, frames=5)
        print(f"  {scene.name:16} {ratio:>6.2f}x {fps:>7.1f}")
    print("  (ratio = pixel bytes / bytes on the wire; rows that would not shrink go raw)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
