"""`make bench` figures for the serial link (issue 3).

Starts the simulator as a device, uploads scenes/classic.toml and captures
240x240 frames over a pseudo-terminal and over TCP, with the client's
default of 4 rows per LINES packet and with 1 row per packet. Prints, per
case: frames per second, payload bytes (pixels) / bytes on the wire, and the
overhead per row in bytes. Run: .venv/bin/python tests/bench_link.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from device_helpers import ROOT, SIM, SimDevice
from scanray.blob import compile_scene
from scanray.client import Client
from scanray.scene import load_scene

W = H = 240
FRAMES = 20


def bench(kind: str, lpp: int) -> tuple[float, float, float, int]:
    with SimDevice(kind) as dev, Client(dev.url, timeout=2.0) as c:
        c.upload(compile_scene(load_scene(ROOT / "scenes" / "classic.toml")).blob)
        c.capture(W, H, lines_per_packet=lpp)  # warm up
        payload = wire = 0
        t0 = time.monotonic()
        for _ in range(FRAMES):
            f = c.capture(W, H, lines_per_packet=lpp)
            assert len(f.rows) == H and f.retries == 0
            payload += f.payload_bytes
            wire += f.wire_bytes
        dt = time.monotonic() - t0
        st = c.stats()
    render_s = st.ticks * max(1, st.scale) / 1e6
    return FRAMES / dt, payload / wire, (wire - payload) / (FRAMES * H), int(render_s * 1e6)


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
    return 0


if __name__ == "__main__":
    sys.exit(main())
