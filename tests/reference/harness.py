"""Run the real toolchain (host compiler + simulator) and compare with the reference.

Shared by tests/test_accuracy.py and tests/accuracy_report.py. Only this
module knows how to call the tools; nothing here renders (that is render.py)
and nothing here is shared with the C core or the host package: they are run
as programs, the way a user runs them.
"""
from __future__ import annotations

import math
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from helpers import SCANRAY, SIM, read_png

# Acceptance (issue 2, "What must hold": Accuracy).
PSNR_MIN_DB = 40.0
TOL_8BIT = 8          # per-channel tolerance, in 8-bit steps
WITHIN_MIN = 0.99     # fraction of pixels with every channel within TOL_8BIT


class ToolError(RuntimeError):
    """The compiler or the simulator failed; the message carries its stderr."""


def compile_scene(scene: Path, out: Path, scanray: Path = SCANRAY) -> Path:
    r = subprocess.run([str(scanray), "compile", str(scene), "-o", str(out)],
                       capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise ToolError(f"scanray compile {scene.name} failed ({r.returncode}): {r.stderr.strip()}")
    return out


def run_sim(blob: Path, out: Path, width: int, height: int, *extra: str,
            sim: Path = SIM) -> np.ndarray:
    """Render `blob` with the simulator and return the PNG as uint8 (H, W, 3)."""
    cmd = [str(sim), str(blob), "-o", str(out), "--width", str(width), "--height", str(height),
           *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if r.returncode != 0:
        raise ToolError(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    return read_png(out)


def scanray_render(scene: Path, out: Path, width: int, height: int, *extra: str,
                   scanray: Path = SCANRAY) -> np.ndarray:
    """`scanray render SCENE -o OUT --width W --height H EXTRA...`, the PNG as uint8 (H, W, 3)."""
    cmd = [str(scanray), "render", str(scene), "-o", str(out), "--width", str(width),
           "--height", str(height), *extra]
    env = dict(os.environ)
    env.setdefault("SCANRAY_SIM", str(SIM))
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    if r.returncode != 0:
        raise ToolError(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()}")
    return read_png(out)


def sim_image(scene: Path, width: int = 240, height: int = 240, *extra: str,
              workdir: Path | None = None) -> np.ndarray:
    """Compile `scene` and render it with the simulator."""
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        blob = compile_scene(scene, Path(tmp) / "scene.srb")
        return run_sim(blob, Path(tmp) / "out.png", width, height, *extra)


@dataclass
class Comparison:
    psnr: float          # dB on RGB888, inf when identical
    within: float        # fraction of pixels with every channel within TOL_8BIT
    max_err: int         # largest per-channel difference, 8-bit steps
    bad_pixels: int      # pixels with some channel off by more than TOL_8BIT
    mean_err: float      # mean absolute per-channel difference

    @property
    def ok(self) -> bool:
        return self.psnr >= PSNR_MIN_DB and self.within >= WITHIN_MIN

    def line(self) -> str:
        ps = "inf" if math.isinf(self.psnr) else f"{self.psnr:.2f}"
        return (f"PSNR {ps:>6} dB  within {TOL_8BIT}/255: {100 * self.within:7.3f}%  "
                f"max err {self.max_err:3d}  bad px {self.bad_pixels:5d}  "
                f"mean err {self.mean_err:.3f}")


def compare(a: np.ndarray, b: np.ndarray) -> Comparison:
    if a.shape != b.shape:
        raise ValueError(f"image sizes differ: {a.shape} vs {b.shape}")
    diff = np.abs(a.astype(np.int64) - b.astype(np.int64))
    mse = float(np.mean(diff.astype(np.float64) ** 2))
    psnr = math.inf if mse == 0 else 10 * math.log10(255.0**2 / mse)
    bad = diff.max(axis=2) > TOL_8BIT
    npix = bad.size
    return Comparison(psnr=psnr, within=1 - bad.sum() / npix, max_err=int(diff.max()),
                      bad_pixels=int(bad.sum()), mean_err=float(diff.mean()))


@dataclass
class Comparison565:
    within1: float   # fraction of pixels with every channel within 1 step of 5/6 bits
    equal: float     # fraction of pixels exactly equal
    max_err: int     # largest per-channel difference, in 5/6-bit steps

    @property
    def ok(self) -> bool:
        return self.within1 >= WITHIN_MIN

    def line(self) -> str:
        return (f"RGB565 within 1 step: {100 * self.within1:7.3f}%  equal: "
                f"{100 * self.equal:7.3f}%  max err {self.max_err} steps")


def compare565(a: np.ndarray, b: np.ndarray) -> Comparison565:
    """Two (H, W, 3) arrays of (r5, g6, b5) values."""
    if a.shape != b.shape:
        raise ValueError(f"image sizes differ: {a.shape} vs {b.shape}")
    diff = np.abs(a.astype(np.int64) - b.astype(np.int64)).max(axis=2)
    return Comparison565(within1=float((diff <= 1).mean()), equal=float((diff == 0).mean()),
                         max_err=int(diff.max()))


def worst_pixels(a: np.ndarray, b: np.ndarray, count: int = 10) -> list[tuple]:
    """The `count` pixels with the largest channel difference: (x, y, a_rgb, b_rgb, err)."""
    diff = np.abs(a.astype(np.int64) - b.astype(np.int64)).max(axis=2)
    flat = np.argsort(-diff, axis=None, kind="stable")[:count]
    out = []
    for f in flat:
        y, x = divmod(int(f), a.shape[1])
        if diff[y, x] == 0:
            break
        out.append((x, y, a[y, x].tolist(), b[y, x].tolist(), int(diff[y, x])))
    return out


def diff_image(a: np.ndarray, b: np.ndarray, path: Path) -> Path:
    """Save a side-by-side: a | b | |a − b| amplified ×8 (red: beyond tolerance)."""
    diff = np.abs(a.astype(np.int64) - b.astype(np.int64))
    amp = np.clip(diff * 8, 0, 255).astype(np.uint8)
    bad = diff.max(axis=2) > TOL_8BIT
    amp[bad] = [255, 0, 0]
    Image.fromarray(np.concatenate([a, b, amp], axis=1), "RGB").save(path)
    return path
