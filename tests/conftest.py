"""Shared pytest helpers for scanray's test suites."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BUILD = Path(os.environ.get("BUILD", ROOT / "build"))
SIM = BUILD / "sim" / "scanray-sim"
SCENES = sorted((ROOT / "scenes").glob("*.toml"))


def require_all() -> bool:
    """True where every test must run (CI): a missing tool is then a failure."""
    return os.environ.get("SCANRAY_REQUIRE_ALL", "") not in ("", "0")


def require_tool(name: str) -> str:
    """Path of tool `name`; skip (or, under SCANRAY_REQUIRE_ALL, fail) without it."""
    path = shutil.which(name)
    if path is None:
        msg = f"{name} not found on PATH"
        if require_all():
            pytest.fail(msg + " (SCANRAY_REQUIRE_ALL is set)")
        pytest.skip(msg)
    return path


def require_file(path: Path, hint: str) -> Path:
    """`path` if it exists; skip (or fail under SCANRAY_REQUIRE_ALL) otherwise."""
    if not path.exists():
        msg = f"{path} is missing ({hint})"
        if require_all():
            pytest.fail(msg + " (SCANRAY_REQUIRE_ALL is set)")
        pytest.skip(msg)
    return path


@pytest.fixture(scope="session")
def sim() -> Path:
    """The simulator binary, built by `make`."""
    return require_file(SIM, "run `make` first")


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
