"""What every test module may share: the checkout's paths, the tools a test
needs (it skips without them, or fails under SCANRAY_REQUIRE_ALL), the one
PNG reader and the one way to run the scanray command line.

Test modules import shared code from here and from the other *_helpers.py
modules and scene_texts.py, never from another test module.
"""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pytest
from PIL import Image

from scanray.blob import compile_scene
from scanray.scene import load_text

ROOT = Path(__file__).resolve().parent.parent
BUILD = Path(os.environ.get("BUILD", ROOT / "build"))
SIM = BUILD / "sim" / "scanray-sim"
#: the console script `make venv` installs (run_cli runs the same package
#: from this Python); $SCANRAY names another
SCANRAY = Path(os.environ.get("SCANRAY", ROOT / ".venv" / "bin" / "scanray"))
SCENES_DIR = ROOT / "scenes"
SCENES = sorted(SCENES_DIR.glob("*.toml"))


def require_all() -> bool:
    """True where every test must run (CI): a missing tool is then a failure."""
    return os.environ.get("SCANRAY_REQUIRE_ALL", "") not in ("", "0")


def missing(msg: str) -> NoReturn:
    """Skip the test for a missing tool or file (fail under SCANRAY_REQUIRE_ALL)."""
    if require_all():
        pytest.fail(msg + " (SCANRAY_REQUIRE_ALL is set)")
    pytest.skip(msg)


def require_tool(name: str) -> str:
    """Path of tool `name` on PATH; skip (or, under SCANRAY_REQUIRE_ALL, fail) without it."""
    path = shutil.which(name)
    if path is None:
        missing(f"{name} not found on PATH")
    return path


def require_file(path: Path, hint: str) -> Path:
    """`path` if it exists; skip (or fail under SCANRAY_REQUIRE_ALL) otherwise."""
    if not path.exists():
        missing(f"{path} is missing ({hint})")
    return path


def sim_variant(name: str, cflags: str) -> Path:
    """The simulator built into BUILD/name with CFLAGS=cflags (a variant of
    the core, e.g. -DSR_MUL_SPLIT=1, to hold against the default one)."""
    require_tool("cc")
    build = BUILD / name
    subprocess.run(["make", "--no-print-directory", "-s", f"BUILD={build}", "sim",
                    f"CFLAGS={cflags}"], cwd=ROOT, check=True, capture_output=True)
    exe = build / "sim" / "scanray-sim"
    assert exe.exists()
    return exe


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def read_png(path: Path, dtype: type = np.uint8) -> np.ndarray:
    """The image at `path` as an (H, W, 3) RGB array of `dtype` (a signed
    type such as np.int16 lets two images be subtracted)."""
    with Image.open(path) as im:
        return np.array(im.convert("RGB"), dtype=dtype)


def run_cli(*args: str, check: bool = False, timeout: float = 180,
            env: dict[str, str] | None = None, **kw: Any) -> subprocess.CompletedProcess[str]:
    """`scanray ARGS...` from this Python's host package, as a subprocess
    with its output captured as text and no stdin (unless `input` is given).

    Without `env` it runs in this environment minus SCANRAY_PORT, with
    SCANRAY_SIM naming the simulator under test (SIM). With check=True it
    asserts the exit status is 0, showing the output when it is not."""
    if env is None:
        env = dict(os.environ, SCANRAY_SIM=str(SIM))
        env.pop("SCANRAY_PORT", None)
    if "input" not in kw:
        kw["stdin"] = subprocess.DEVNULL
    proc = subprocess.run([sys.executable, "-m", "scanray", *args], capture_output=True,
                          text=True, env=env, timeout=timeout, check=False, **kw)
    if check:
        assert proc.returncode == 0, (f"scanray {' '.join(args)} exited {proc.returncode}:\n"
                                      f"{proc.stdout}\n{proc.stderr}")
    return proc


def compare_renders(tmp: Path, name: str, text: str, runs: list[tuple[Path, list[str]]],
                    size: int) -> str | None:
    """Render scene `text` at size x size once per (simulator, extra
    arguments) in `runs` and compare every image with the first: None when
    all agree, else what differs (a pixel, or a simulator's error)."""
    blob = tmp / f"{name}.srb"
    blob.write_bytes(compile_scene(load_text(text, name)).blob)
    imgs = []
    for k, (exe, extra) in enumerate(runs):
        png = tmp / f"{name}_{k}.png"
        r = subprocess.run([str(exe), str(blob), "-o", str(png), "--width", str(size),
                            "--height", str(size), *extra], capture_output=True, text=True)
        if r.returncode != 0:
            return f"{name}: {exe.name} {' '.join(extra)}: {r.stderr.strip()}"
        imgs.append(read_png(png))
    for k in range(1, len(imgs)):
        diff = np.any(imgs[0] != imgs[k], axis=2)
        if diff.any():
            return (f"{name}: {int(diff.sum())} pixels differ in run {k} ({' '.join(runs[k][1])}), "
                    f"e.g. (x, y) = {tuple(int(v) for v in np.argwhere(diff)[0][::-1])}")
    return None
