"""Helpers for the device tests (test_device_*.py, test_fault_*.py, test_link_*.py):
the real simulator as a device on a pty or TCP, and the real CLI as a subprocess.

Every process started here is killed and reaped by its context manager or
fixture, also when a test fails.
"""

from __future__ import annotations

import os
import re
import select
import subprocess
import sys
import time
from pathlib import Path
from typing import Self

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
BUILD = Path(os.environ.get("BUILD", ROOT / "build"))
SIM = BUILD / "sim" / "scanray-sim"
SCENES = sorted((ROOT / "scenes").glob("*.toml"))


class SimDevice:
    """`scanray-sim --serve KIND` as a child process; `.url` is what --port takes."""

    def __init__(self, kind: str = "tcp", panel: str | None = None,
                 extra: tuple[str, ...] = ()) -> None:
        spec = "tcp:0" if kind == "tcp" else "pty"
        cmd = [str(SIM), "--serve", spec, *extra]
        if panel:
            cmd += ["--panel", panel]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        line = self._first_line(10.0)
        m = re.search(r"serving on (\S+)", line)
        if not m:
            err = self.proc.stderr.read() if self.proc.poll() is not None else ""
            self.stop()
            raise RuntimeError(f"simulator did not start: {line!r} {err}")
        where = m.group(1)
        if where.startswith("tcp:"):
            self.url = "socket://" + where[4:]
            self.host, port = where[4:].rsplit(":", 1)
            self.port = int(port)
        else:
            self.url = where
            self.host, self.port = "", 0

    def _first_line(self, timeout: float) -> str:
        assert self.proc.stdout is not None
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            r, _, _ = select.select([self.proc.stdout], [], [], 0.1)
            if r:
                return self.proc.stdout.readline()
            if self.proc.poll() is not None:
                return ""
        return ""

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
        for f in (self.proc.stdout, self.proc.stderr):
            if f:
                f.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """The real `scanray` command line, as a subprocess of this Python."""
    env = dict(os.environ, SCANRAY_SIM=str(SIM))
    env.pop("SCANRAY_PORT", None)
    return subprocess.run([sys.executable, "-m", "scanray", *args], capture_output=True,
                          text=True, env=env, timeout=timeout, check=False,
                          stdin=subprocess.DEVNULL)


def pixels(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int16)


def assert_user_error(proc: subprocess.CompletedProcess[str], *needles: str) -> None:
    """A clean `scanray: error: ...` with no traceback, containing every needle."""
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    assert "Traceback" not in out, out
    assert "scanray: error:" in proc.stderr, out
    for n in needles:
        assert n.lower() in proc.stderr.lower(), f"{n!r} not in: {proc.stderr}"
