"""A fault-injecting proxy between the host client and the simulator device:
500 seeded runs of bit flips, dropped, duplicated and inserted bytes,
truncated packets, stalls and disconnects (many in the middle of an upload).

Each run: put the device in a known state over a direct connection, run one
command (upload, capture, camera + capture, ping) through the proxy with the
run's faults, then check over a direct connection:
- the command succeeded with the right result (the committed scene's CRC,
  the exact frame, the echoed bytes), or failed with a ScanrayError whose
  message is a sentence, within a bounded time;
- the device's scene is one of the two known blobs - never a corrupted one -
  and after a failed upload whose COMMIT was never sent it is still the old
  one, and it renders exactly that scene's frame;
- the device still answers.
A few runs use the real CLI as a subprocess instead of the client library,
and must end with exit 0 or a `scanray: error:` line and no traceback.

SCANRAY_FAULT_RUNS overrides the number of runs (default 500).
"""

from __future__ import annotations

import os
import random
import select
import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from device_helpers import SimDevice
from helpers import ROOT, SIM, require_file, run_cli
from scanray import link
from scanray.blob import compile_scene
from scanray.client import Client
from scanray.errors import ScanrayError
from scanray.link import T
from scanray.scene import load_scene

pytestmark = pytest.mark.slow

RUNS = int(os.environ.get("SCANRAY_FAULT_RUNS", "500"))
W, H = 32, 24
POSE = ((0.5, 1.5, -4.0), (0.0, 0.8, 0.0), (0.0, 1.0, 0.0), 50.0)
RUN_BOUND_S = 15.0
KINDS = ["flip", "drop", "dup", "insert", "truncate", "stall", "disconnect"]


@dataclass
class Fault:
    direction: str  # "h2d" (host to device) or "d2h"
    at: int         # byte offset in that direction's stream
    kind: str
    arg: int = 0
    done: bool = False


@dataclass
class Plan:
    faults: list[Fault] = field(default_factory=list)


class FaultProxy:
    """127.0.0.1 TCP proxy; applies the current plan to one connection at a time."""

    def __init__(self, upstream: tuple[str, int]) -> None:
        self.upstream = upstream
        self.srv = socket.socket()
        self.srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.srv.bind(("127.0.0.1", 0))
        self.srv.listen(4)
        self.srv.settimeout(0.1)
        self.url = f"socket://127.0.0.1:{self.srv.getsockname()[1]}"
        self.plan = Plan()
        self.rng = random.Random(0)
        self.stop_flag = False
        self.idle = threading.Event()
        self.idle.set()
        self.t = threading.Thread(target=self._run, daemon=True)
        self.t.start()

    def _run(self) -> None:
        while not self.stop_flag:
            try:
                c, _ = self.srv.accept()
            except OSError:
                continue
            self.idle.clear()
            try:
                self._serve(c)
            finally:
                self.idle.set()

    def _apply(self, data: bytes, direction: str, pos: int, now: float,
               hold: dict[str, float]) -> tuple[bytes, bool]:
        """Faults whose offset falls in data; returns (data, disconnect)."""
        out = bytearray(data)
        cut = False
        for f in self.plan.faults:
            if f.done or f.direction != direction or not pos <= f.at < pos + len(data):
                continue
            f.done = True
            i = f.at - pos
            if i >= len(out):
                i = len(out) - 1
            if f.kind == "flip":
                out[i] ^= 1 << (f.arg % 8)
            elif f.kind == "drop":
                del out[i:i + 1 + f.arg % 8]
            elif f.kind == "dup":
                out[i:i] = out[i:i + 1 + f.arg % 8]
            elif f.kind == "insert":
                out[i:i] = bytes(self.rng.randrange(256) for _ in range(1 + f.arg % 8))
            elif f.kind == "truncate":
                end = out.find(0, i)
                del out[i:end if end >= 0 else len(out)]
            elif f.kind == "stall":
                hold[direction] = now + 0.05 + (f.arg % 60) / 100.0
            elif f.kind == "disconnect":
                del out[i:]
                cut = True
        return bytes(out), cut

    def _serve(self, c: socket.socket) -> None:
        try:
            up = socket.create_connection(self.upstream, timeout=2)
        except OSError:
            c.close()
            return
        pos = {"h2d": 0, "d2h": 0}
        hold = {"h2d": 0.0, "d2h": 0.0}
        queue: dict[str, list[bytes]] = {"h2d": [], "d2h": []}
        dst = {"h2d": up, "d2h": c}
        src = {c: "h2d", up: "d2h"}
        try:
            while not self.stop_flag:
                r, _, _ = select.select([c, up], [], [], 0.02)
                now = time.monotonic()
                for s in r:
                    d = src[s]
                    data = s.recv(65536)
                    if not data:
                        return
                    data2, cut = self._apply(data, d, pos[d], now, hold)
                    pos[d] += len(data)
                    queue[d].append(data2)
                    if cut:
                        self._flush(queue, dst, d)
                        return
                for d in ("h2d", "d2h"):
                    if queue[d] and now >= hold[d]:
                        self._flush(queue, dst, d)
        except OSError:
            return
        finally:
            c.close()
            up.close()

    @staticmethod
    def _flush(queue: dict[str, list[bytes]], dst: dict[str, socket.socket], d: str) -> None:
        data = b"".join(queue[d])
        queue[d].clear()
        if data:
            dst[d].sendall(data)

    def close(self) -> None:
        self.stop_flag = True
        self.t.join(timeout=3)
        self.srv.close()


class RecordingClient(Client):
    """A Client that remembers which request types it put on the wire."""

    def __init__(self, *a: object, **kw: object) -> None:
        self.sent: list[int] = []
        super().__init__(*a, **kw)  # type: ignore[arg-type]

    def _send(self, what: str, type_: int, seq: int, payload: bytes) -> None:
        self.sent.append(type_)
        super()._send(what, type_, seq, payload)


@pytest.fixture(scope="module")
def device() -> Iterator[SimDevice]:
    require_file(SIM, "run `make` first")
    with SimDevice("tcp") as d:
        yield d


def direct(dev: SimDevice) -> Client:
    """A fault-free connection, retried while the sim finishes the previous one."""
    last: Exception | None = None
    for _ in range(50):
        try:
            return Client(dev.url, timeout=0.5, retries=2)
        except ScanrayError as e:
            last = e
            time.sleep(0.05)
    raise AssertionError(f"the device stopped answering: {last}")


def frame_of(c: Client) -> bytes:
    return b"".join(c.capture(W, H).rows)


def test_fault_injection(device: SimDevice, tmp_path: Path) -> None:
    blobs = {name: compile_scene(load_scene(ROOT / "scenes" / name)).blob
             for name in ("classic.toml", "sky.toml")}
    crc = {name: link.crc32(b) for name, b in blobs.items()}
    by_crc = {v: k for k, v in crc.items()}
    expect: dict[tuple[str, bool], bytes] = {}
    with direct(device) as c:
        for name, b in blobs.items():
            c.upload(b)
            expect[(name, False)] = frame_of(c)
            c.camera(*POSE)
            expect[(name, True)] = frame_of(c)
        c.upload(blobs["classic.toml"])
    assert expect[("classic.toml", False)] != expect[("sky.toml", False)]
    assert expect[("classic.toml", False)] != expect[("classic.toml", True)]
    scene_files = {name: tmp_path / name for name in blobs}
    for name, path in scene_files.items():
        path.write_text((ROOT / "scenes" / name).read_text())

    proxy = FaultProxy((device.host, device.port))
    current = "classic.toml"
    camera_moved = False
    outcomes: dict[str, int] = {}
    problems: list[str] = []
    t_start = time.monotonic()
    longest = 0.0
    try:
        for seed in range(RUNS):
            rng = random.Random(seed)
            proxy.rng = random.Random(seed + 100_000)
            command = rng.choice(["upload", "upload", "capture", "camera", "ping"])
            use_cli = seed % 25 == 7
            # known state, over a fault-free connection
            if camera_moved:
                with direct(device) as c:
                    c.upload(blobs[current])
                camera_moved = False
            target = "sky.toml" if current == "classic.toml" else "classic.toml"
            h2d = {"upload": len(blobs[target]) + 120, "capture": 40, "camera": 90,
                   "ping": 40}[command]
            d2h = {"upload": 120, "capture": W * H * 2 + 200, "camera": W * H * 2 + 300,
                   "ping": 120}[command]
            faults = []
            for _ in range(rng.choice([1, 1, 2, 3])):
                kind = rng.choice(KINDS)
                if command == "upload" and rng.random() < 0.3:
                    kind = "disconnect"
                d = "h2d" if (command == "upload" or rng.random() < 0.5) else "d2h"
                if command != "upload" and rng.random() < 0.5:
                    d = "d2h"
                faults.append(Fault(d, rng.randrange(h2d if d == "h2d" else d2h), kind,
                                    rng.randrange(1 << 16)))
            proxy.plan = Plan(faults)
            desc = f"seed {seed}: {command}{' (cli)' if use_cli else ''} with " + ", ".join(
                f"{f.kind}@{f.direction}:{f.at}" for f in faults)

            t0 = time.monotonic()
            ok = False
            err = ""
            commit_sent = False
            result: bytes | None = None
            try:
                if use_cli:
                    args = {"upload": ["upload", str(scene_files[target])],
                            "capture": ["capture", "-o", str(tmp_path / "f.png"), "--width",
                                        str(W), "--height", str(H)],
                            "camera": ["camera", "--position", "0", "2", "-6", "--look-at",
                                       "0", "1", "0"],
                            "ping": ["info"]}[command]
                    p = run_cli(*args, "--port", proxy.url, "--timeout", "0.2", "--retries", "4",
                                timeout=60)
                    out = p.stdout + p.stderr
                    if "Traceback" in out or (p.returncode != 0 and
                                              "scanray: error:" not in p.stderr):
                        problems.append(f"{desc}: CLI did not fail cleanly: {out[-500:]}")
                    ok = p.returncode == 0
                    err = p.stderr.strip()
                    commit_sent = True  # unknown for a subprocess: accept either scene
                    if command == "camera":
                        camera_moved = True
                else:
                    with RecordingClient(proxy.url, timeout=0.15, retries=4) as c:
                        try:
                            if command == "upload":
                                c.upload(blobs[target])
                            elif command == "capture":
                                result = b"".join(c.capture(W, H, line_timeout=0.3).rows)
                            elif command == "camera":
                                camera_moved = True
                                c.camera(*POSE)
                                result = b"".join(c.capture(W, H, line_timeout=0.3).rows)
                            else:
                                data = bytes(rng.randrange(256) for _ in range(20))
                                if c.ping(data) != data:
                                    problems.append(f"{desc}: PING echoed other bytes")
                            ok = True
                        finally:
                            commit_sent = T.UPLOAD_COMMIT in c.sent
            except ScanrayError as e:
                err = str(e)
                if command == "camera":
                    camera_moved = True
            except Exception as e:  # noqa: BLE001 - anything else is a bug: no clear error
                problems.append(f"{desc}: raised {type(e).__name__}: {e}")
            took = time.monotonic() - t0
            longest = max(longest, took)
            if took > RUN_BOUND_S:
                problems.append(f"{desc}: took {took:.1f} s")
            if not ok and not err.strip():
                problems.append(f"{desc}: failed without a message")
            if not ok and os.environ.get("SCANRAY_FAULT_VERBOSE"):
                print(f"{desc}: {err[:150]}")
            outcome = f"{command}: {'ok' if ok else 'clear error'}"
            outcomes[outcome] = outcomes.get(outcome, 0) + 1

            # check the device over a fault-free connection
            proxy.idle.wait(5)
            with direct(device) as c:
                assert c.info is not None
                now = by_crc.get(c.info.scene_crc)
                if now is None:
                    problems.append(f"{desc}: the device runs an unknown scene "
                                    f"(crc {c.info.scene_crc:08x})")
                    break
                if command == "upload" and ok and now != target:
                    problems.append(f"{desc}: upload succeeded but {now} is running")
                if command == "upload" and not ok and not commit_sent and now != current:
                    problems.append(f"{desc}: an interrupted upload changed the scene")
                if command != "upload" and now != current:
                    problems.append(f"{desc}: the scene changed without an upload")
                if command == "upload" and now != current:
                    camera_moved = False  # a fresh commit resets the camera
                want = expect[(now, camera_moved)]
                if ok and result is not None and result != want:
                    problems.append(f"{desc}: the captured frame is wrong")
                if c.ping(b"alive") != b"alive":
                    problems.append(f"{desc}: the device no longer answers")
                if not camera_moved and frame_of(c) != want:
                    problems.append(f"{desc}: the device renders a wrong frame")
                current = now
            if len(problems) > 10:
                break
    finally:
        proxy.close()
    total = time.monotonic() - t_start
    summary = ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
    print(f"\nfault runs: {RUNS} in {total:.1f} s (longest run {longest:.2f} s): {summary}")
    assert not problems, "\n".join(problems)
