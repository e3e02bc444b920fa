"""The host package stands alone: it ships the scene format reference as
package data, and finds the simulator by one stated rule (host/README.md,
`scanray render --help`, and the error when none is found)."""
from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from helpers import ROOT
from scanray import commands
from scanray.errors import ScanrayError

PKG_DOC = ROOT / "host" / "scanray" / "scene-format.md"


def test_packaged_format_reference_is_docs_copy() -> None:
    assert PKG_DOC.read_bytes() == (ROOT / "docs" / "scene-format.md").read_bytes(), (
        "host/scanray/scene-format.md differs from docs/scene-format.md: "
        "cp docs/scene-format.md host/scanray/scene-format.md")
    assert commands.FORMAT_DOC.resolve() == PKG_DOC.resolve()


def test_pyproject_ships_it_as_package_data() -> None:
    pyproject = tomllib.loads((ROOT / "host" / "pyproject.toml").read_text())
    data = pyproject["tool"]["setuptools"]["package-data"]["scanray"]
    assert PKG_DOC.name in data


def test_scanray_format_works_without_the_checkout(tmp_path: Path) -> None:
    """A copy of the package outside any checkout (as site-packages holds it)
    still prints the reference, and looks for no checkout simulator."""
    site = tmp_path / "site-packages"
    shutil.copytree(ROOT / "host" / "scanray", site / "scanray",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, PYTHONPATH=str(site))
    proc = subprocess.run([sys.executable, "-m", "scanray", "format"], capture_output=True,
                          text=True, env=env, cwd=tmp_path, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == PKG_DOC.read_text()
    proc = subprocess.run([sys.executable, "-c", "import scanray.commands as c; "
                           "print(c.__file__, c.REPO_SIM)"], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=60, check=True)
    assert proc.stdout.startswith(str(site)) and proc.stdout.split()[-1] == "None", proc.stdout


def _exe(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("#!/bin/sh\nexit 0\n")
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


def test_simulator_rule_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    env_sim = _exe(tmp_path / "env" / "scanray-sim")
    repo_sim = _exe(tmp_path / "repo" / "build" / "sim" / "scanray-sim")
    path_sim = _exe(tmp_path / "bin" / "scanray-sim")
    monkeypatch.setenv("PATH", str(path_sim.parent))
    monkeypatch.setattr(commands, "REPO_SIM", repo_sim)
    monkeypatch.setenv("SCANRAY_SIM", str(env_sim))
    assert commands.find_simulator() == env_sim
    monkeypatch.delenv("SCANRAY_SIM")
    assert commands.find_simulator() == repo_sim
    repo_sim.unlink()
    assert commands.find_simulator() == path_sim
    monkeypatch.setattr(commands, "REPO_SIM", None)  # an installed package
    assert commands.find_simulator() == path_sim
    path_sim.unlink()
    with pytest.raises(ScanrayError) as e:
        commands.find_simulator()
    assert commands.SIM_RULE in str(e.value) and "SCANRAY_SIM is not set" in str(e.value)


def test_rule_is_stated_in_help_and_readme() -> None:
    proc = subprocess.run([sys.executable, "-m", "scanray", "render", "--help"],
                          capture_output=True, text=True, timeout=60, check=True)
    assert " ".join(commands.SIM_RULE.split()) in " ".join(proc.stdout.split())
    readme = " ".join((ROOT / "host" / "README.md").read_text().split())
    for part in ("`$SCANRAY_SIM` if set", "the checkout's `build/sim/scanray-sim`",
                 "`scanray-sim` on `PATH`"):
        assert part in readme
