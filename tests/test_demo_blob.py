"""The boot scene is checked in, and current.

firmware/app/sr_demo_blob.c is scenes/demo.toml compiled by the host tool
and committed, so that a firmware image builds with a cross compiler alone
(no virtualenv, no pytest, no ruff). These tests hold it to what the host
tool makes of the scene today, and hold the firmware build to needing no
Python package.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from helpers import ROOT

BLOB_C = ROOT / "firmware" / "app" / "sr_demo_blob.c"


def test_checked_in_demo_blob_is_current(tmp_path: Path) -> None:
    out = tmp_path / "sr_demo_blob.c"
    subprocess.run([sys.executable, "-m", "scanray", "compile", str(ROOT / "scenes" / "demo.toml"),
                    "--c-array", "sr_demo_blob", "-o", str(out)],
                   check=True, capture_output=True, cwd=ROOT)
    assert out.read_bytes() == BLOB_C.read_bytes(), (
        "firmware/app/sr_demo_blob.c is not what scenes/demo.toml compiles to now: "
        "run `make demo-blob` and commit the result")


def test_firmware_build_needs_no_venv(tmp_path: Path) -> None:
    """A dry run of every bare-metal image with a virtualenv that does not
    exist: nothing would create it or run the host tool."""
    venv = tmp_path / "no-venv"
    for board in ("mps2-an385", "lm3s6965evb", "stm32f411-blackpill", "rp2040-pico"):
        r = subprocess.run(["make", "--no-print-directory", "-n", "-C", str(ROOT),
                            f"BUILD={tmp_path / 'build'}", f"VENV={venv}", "firmware",
                            f"BOARD={board}"], capture_output=True, text=True, check=False)
        assert r.returncode == 0, f"{board}:\n{r.stdout}\n{r.stderr}"
        assert str(venv) not in r.stdout, f"{board}:\n{r.stdout}"
        assert "scanray compile" not in r.stdout, f"{board}:\n{r.stdout}"
        assert "sr_demo_blob.c" in r.stdout, f"{board}: the boot scene is not compiled in"
