"""scanray-sim's own options (issue 10, cosmetics): --version, --serve
refusing the render options it would ignore, every panel of the README's
table known to it (the grey ssd0323-128x64 too, also as a served panel), a
directory given as the scene."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from device_helpers import SimDevice
from helpers import ROOT, read_png, run_cli


def _sim(sim: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(sim), *args], capture_output=True, text=True, timeout=60,
                          check=False)


def test_version_is_the_release(sim: Path) -> None:
    r = _sim(sim, "--version")
    assert r.returncode == 0
    want = re.search(r'^version = "([^"]+)"', (ROOT / "host/pyproject.toml").read_text(),
                     re.M)
    assert want is not None
    assert r.stdout.startswith(f"scanray-sim {want.group(1)} (link protocol 1)"), r.stdout


@pytest.mark.parametrize("extra, named", [
    (["-o", "x.png"], "-o"),
    (["--demo"], "--demo"),
    (["scene.srb"], "scene file"),
    (["--width", "10"], "--width"),
    (["--format", "rgb565"], "--format"),
])
def test_serve_refuses_what_it_would_ignore(sim: Path, tmp_path: Path, extra: list[str],
                                            named: str) -> None:
    r = subprocess.run([str(sim), "--serve", "tcp:0", *extra], capture_output=True, text=True,
                       timeout=20, check=False, cwd=tmp_path)
    assert r.returncode == 2
    assert f"--serve takes no {named}" in r.stderr, r.stderr
    assert not (tmp_path / "x.png").exists()


def test_every_readme_panel_is_known(sim: Path, tmp_path: Path) -> None:
    readme = (ROOT / "README.md").read_text()
    names = re.findall(r"^\| `([a-z0-9]+-\d+x\d+)` \|", readme, re.M)
    assert "ssd0323-128x64" in names and len(names) >= 5, names
    for name in names:
        out = tmp_path / f"{name}.png"
        r = _sim(sim, "--demo", "--panel", name, "-o", str(out))
        assert r.returncode == 0, f"{name}: {r.stderr}"
        w, h = (int(v) for v in name.rsplit("-", 1)[1].split("x"))
        assert read_png(out).shape == (h, w, 3)


def test_directory_as_scene(sim: Path, tmp_path: Path) -> None:
    r = _sim(sim, str(tmp_path), "-o", str(tmp_path / "x.png"))
    assert r.returncode == 2
    assert "is a directory, not a scene blob" in r.stderr
    assert "read error" not in r.stderr


def test_served_grey_oled(sim: Path, tmp_path: Path) -> None:
    """--serve with the OLED: CAPTURE streams its glass (grey levels)."""
    with SimDevice("tcp", panel="ssd0323-128x64") as d:
        out = tmp_path / "oled.png"
        run_cli("capture", "--port", d.url, "-o", str(out), "--no-progress", timeout=60,
                check=True)
    a = read_png(out, int)
    assert a.shape == (64, 128, 3)
    assert a.std() > 5 and (abs(a[..., 0] - a[..., 2]) <= 8).all()  # grey, not flat
