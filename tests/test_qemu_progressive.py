"""Progressive frames on the mps2-an385 firmware under QEMU (-icount): the
driver's sr_mipi_rows runs on the Cortex-M3 into the virtual panel decoder
compiled for the target. A glass CAPTURE with progressive on (option bits
9-10 = 2) leaves the glass bit-identical to one with it off and to the
simulator's render, with the same rays and the same rendering
instructions within 3 % (the whole frame also pays the emulated panel's
decoding of 2.5 times the pixels, printed). A progressive frame cut short right after its
end-of-pass-1 PROGRESS (by a CAPTURE with GLASS_NOW, which streams the
glass as it stands) shows the whole new picture: every row is the full
render's pass-1 row over it, or a later pass's row already drawn there,
none the previous scene's."""
from __future__ import annotations

import struct
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from helpers import BUILD, ROOT, SCENES_DIR, read_png, require_tool, run_cli
from qemu_helpers import qemu_runner
from scanray import link
from scanray.client import Client
from scanray.link import T

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

ELF = BUILD / "fw" / "mps2-an385" / "firmware.elf"
W = H = 240
OPT_OFF = link.OPT_OFF << link.OPT_PROGRESSIVE_SHIFT
OPT_ON = link.OPT_ON << link.OPT_PROGRESSIVE_SHIFT
WAIT = 600.0  # a hang guard on the device's own messages, not a speed limit


@pytest.fixture(scope="module")
def board(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    require_tool("arm-none-eabi-gcc")
    require_tool("qemu-system-arm")
    subprocess.run(["make", "--no-print-directory", "-s", "fw-mps2-an385"], cwd=ROOT,
                   check=True, capture_output=True)
    log = tmp_path_factory.mktemp("qemu") / "qemu.log"
    with qemu_runner(ELF, log, timeout=1200) as url:
        yield url
    text = log.read_text()
    assert "fault" not in text and "virtual panel:" not in text, text


def capture_req(flags: int = 0, opts: int = 0) -> bytes:
    return struct.pack("<HHHHBBH", W, H, 0, 0, 1, flags, opts)


def collect(c: Client, seqs: set[int], rows: dict[int, bytes],
            on_packet: Callable[[link.Packet], None] | None = None) -> dict[int, link.Packet]:
    """Packets for seqs until each has its response or ERROR; LINES rows go
    into rows. on_packet(pkt) may send more requests (and add to seqs)."""
    done: dict[int, link.Packet] = {}
    deadline = time.monotonic() + WAIT
    while seqs - done.keys():
        pkt = c._packets("test", deadline)
        assert pkt is not None, "the device went silent"
        if pkt.seq not in seqs:
            continue
        if on_packet is not None:
            on_packet(pkt)
        if pkt.type == T.LINES:
            (y,) = struct.unpack_from("<H", pkt.payload)
            rows[y] = pkt.payload[2:2 + 2 * W]
        elif pkt.type in (T.ERROR, T.CAPTURE | T.RESPONSE):
            done[pkt.seq] = pkt
    return done


def glass_capture(c: Client, opts: int) -> np.ndarray:
    seq = c._next_seq()
    rows: dict[int, bytes] = {}
    c._send("test", T.CAPTURE, seq, capture_req(0, opts))
    done = collect(c, {seq}, rows)
    assert done[seq].type == T.CAPTURE | T.RESPONSE, done[seq]
    assert sorted(rows) == list(range(H))
    return np.frombuffer(b"".join(rows[y] for y in range(H)), dtype="<u2").reshape(H, W)


def to565(png: np.ndarray) -> np.ndarray:
    r, g, b = (png[..., i].astype(np.uint32) for i in range(3))
    return (((r * 31 + 127) // 255) << 11 | ((g * 63 + 127) // 255) << 5
            | ((b * 31 + 127) // 255)).astype(np.uint16)


def test_progressive_glass_under_qemu(board: str, sim: Path, tmp_path: Path) -> None:
    blob = tmp_path / "classic.srb"
    run_cli("compile", str(SCENES_DIR / "classic.toml"), "-o", str(blob), check=True)
    ref = tmp_path / "sim.png"
    subprocess.run([str(sim), str(blob), "--format", "rgb565", "--width", str(W), "--height",
                    str(H), "-o", str(ref)], check=True)
    full = to565(read_png(ref))
    demo_blob = tmp_path / "demo.srb"
    run_cli("compile", str(SCENES_DIR / "demo.toml"), "-o", str(demo_blob), check=True)
    with Client(board, timeout=30.0) as c:
        assert c.info is not None and c.info.has(link.FEAT_GLASS)
        c.upload(blob.read_bytes())
        plain = glass_capture(c, OPT_OFF)
        s_plain = c.stats()
        prog = glass_capture(c, OPT_ON)
        s_prog = c.stats()
        assert np.array_equal(plain, full), "the plain glass is not the simulator's render"
        assert np.array_equal(prog, plain), (
            f"progressive glass differs in {int((prog != plain).sum())} pixels")
        assert s_prog.rays == s_plain.rays and s_prog.ticks > 0
        assert s_plain.pass1_ticks == 0 and 0 < s_prog.pass1_ticks < s_prog.frame_ticks
        ratio = s_prog.frame_ticks / s_plain.frame_ticks
        render = s_prog.ticks / s_plain.ticks
        print(f"classic {W}x{H} instructions: render plain {s_plain.ticks * s_plain.scale}, "
              f"progressive {s_prog.ticks * s_prog.scale} (ratio {render:.4f}); whole frame "
              f"plain {s_plain.frame_ticks * s_plain.scale}, progressive "
              f"{s_prog.frame_ticks * s_prog.scale} (ratio {ratio:.4f}); first full picture "
              f"after {s_prog.pass1_ticks * s_prog.scale} "
              f"({s_prog.pass1_ticks / s_prog.frame_ticks:.3f} of the frame)")
        # the rendering work is the same, and the whole frame (which here
        # includes the virtual panel decoding 2.5 x the pixels on the same
        # CPU) within 3 % of the plain one: the goal; the first full
        # picture comes after about an eighth of the frame (pass 1's rows
        # plus their copies on the bus)
        assert abs(render - 1.0) <= 0.03, f"progressive render work {render:.4f} x the plain one"
        assert 1.0 <= ratio <= 1.03, f"a progressive frame takes {ratio:.4f} x the plain one"
        assert s_prog.pass1_ticks / s_prog.frame_ticks < 0.16

        # the glass after pass 1: first show another scene, then cut a
        # progressive frame of classic short at its end-of-pass-1 PROGRESS
        c.upload(demo_blob.read_bytes())
        before = glass_capture(c, OPT_OFF)
        c.upload(blob.read_bytes())
        seq = c._next_seq()
        seqs = {seq}
        rows: dict[int, bytes] = {}
        pass1_last = (H + 7) // 8 - 1  # PROGRESS counts rows rendered, less one
        now = []

        def on_packet(pkt: link.Packet) -> None:
            if (pkt.seq == seq and pkt.type == T.PROGRESS and not now
                    and struct.unpack_from("<H", pkt.payload)[0] == pass1_last):
                now.append(c._next_seq())
                seqs.add(now[0])
                c._send("test", T.CAPTURE, now[0], capture_req(link.CAPTURE_GLASS_NOW))

        c._send("test", T.CAPTURE, seq, capture_req(0, OPT_ON))
        done = collect(c, seqs, rows, on_packet)
        assert now, "no end-of-pass-1 PROGRESS"
        assert done[seq].type == T.ERROR, "the progressive frame was not cut short"
        assert struct.unpack_from("<H", done[seq].payload)[0] == link.Code.INTERRUPTED
        assert done[now[0]].type == T.CAPTURE | T.RESPONSE
        glass = np.frombuffer(b"".join(rows[y] for y in range(H)), dtype="<u2").reshape(H, W)
    bad, later = [], 0
    for r in range(H):
        cands = [8 * (r // 8)]
        if r % 8 >= 4:
            cands.append(8 * (r // 8) + 4)
        if r % 4 >= 2:
            cands.append(4 * (r // 4) + 2)
        if r % 2:
            cands.append(r)
        hit = [k for k in cands if np.array_equal(glass[r], full[k])]
        if not hit:
            bad.append(r)
        elif hit[0] != cands[0]:
            later += 1
    assert not bad, f"glass rows {bad[:10]} are not the new frame's (previous scene left?)"
    assert (before != full).any(axis=1).sum() > H // 2, "the scenes look alike: proves nothing"
    print(f"after pass 1: every row covered; {later} rows already from later passes")
