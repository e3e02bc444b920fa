"""Each compile-time knob in firmware/core/sr_config.h is read by the code
under exactly that spelling: the core is built with the knob set to a
non-default value, and a probe reports by behaviour (tests/c/knob_probe.c)
what the core does. A knob added to sr_config.h without a case here fails
test_every_knob_has_a_case."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from helpers import ROOT, require_tool

pytestmark = [pytest.mark.slow, pytest.mark.build]

CONFIG = ROOT / "firmware" / "core" / "sr_config.h"
CORE = sorted((ROOT / "firmware" / "core").glob("*.c"))
# knob -> (value to build with, what the probe must report for that knob)
CASES = {
    "SR_MAX_LIGHTS": ("3", "3"),
    "SR_MAX_MATERIALS": ("5", "5"),
    "SR_MAX_SPHERES": ("7", "7"),
    "SR_MAX_PLANES": ("2", "2"),
    "SR_MAX_TRIANGLES": ("9", "9"),
    "SR_MAX_SIZE": ("321", "321"),
    "SR_MAX_BOXES": ("4", "4"),
    "SR_MAX_CYLINDERS": ("3", "3"),
    "SR_MAX_CSG_NODES": ("7", "7"),  # >= 7: the leaves probe needs 7 nodes
    "SR_MAX_CSG_LEAVES": ("5", "5"),
    "SR_MAX_MESHES": ("3", "3"),
    "SR_MESH_STACK": ("9", "9"),  # the deepest tree (inner nodes on a path) that loads
    "SR_MUL_SPLIT": ("1", "1"),
    "SR_HAS_LONG_MUL": ("0", None),  # seen through the policies it sets
    "SR_HAS_CLZ": ("0", "0"),
    "SR_CAMERA_CONES": ("1", "1"),
    "SR_CULLING": ("0", "0"),
    "SR_SHADOW_PAIRS": ("5", "5"),
    "SR_ASSERTS": ("1", "1"),
}
DEFAULTS = {"SR_MAX_LIGHTS": "8", "SR_MAX_MATERIALS": "64", "SR_MAX_SPHERES": "64",
            "SR_MAX_PLANES": "16", "SR_MAX_TRIANGLES": "128", "SR_MAX_SIZE": "4096",
            "SR_CULLING": "1", "SR_ASSERTS": "0", "SR_MAX_BOXES": "16", "SR_MAX_CYLINDERS": "16",
            "SR_MAX_CSG_NODES": "16", "SR_MAX_CSG_LEAVES": "8", "SR_MUL_SPLIT": "0",
            "SR_SHADOW_PAIRS": "32", "SR_HAS_CLZ": "1", "SR_CAMERA_CONES": "0",
            "SR_MAX_MESHES": "4", "SR_MESH_STACK": "32"}
# Knobs whose defaults derive from another's: setting the one changes these.
DERIVED = {"SR_HAS_LONG_MUL": {"SR_MUL_SPLIT": "1", "SR_CAMERA_CONES": "1"},
           "SR_MUL_SPLIT": {"SR_CAMERA_CONES": "1"}}


def knobs() -> list[str]:
    return re.findall(r"^#ifndef (SR_\w+)\n#define \1\b", CONFIG.read_text(), re.M)


def probe(tmp_path: Path, *defines: str) -> dict[str, str]:
    cc = require_tool("cc")
    exe = tmp_path / "probe"
    subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Werror", f"-I{ROOT}/firmware/core",
                    f"-I{ROOT}/tests/c", f"-I{tmp_path}", *defines, "-o", str(exe),
                    str(ROOT / "tests" / "c" / "knob_probe.c"), *map(str, CORE)], check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    return dict(line.split(" ", 1) for line in out.splitlines())


def test_every_knob_has_a_case() -> None:
    found = set(knobs())
    assert found, "no knobs parsed from sr_config.h"
    assert found - {"SR_CONFIG_H"} == set(CASES), "sr_config.h knobs and the cases here differ"


def test_defaults(tmp_path: Path) -> None:
    assert probe(tmp_path) == DEFAULTS


@pytest.mark.parametrize("knob", sorted(CASES))
def test_knob(tmp_path: Path, knob: str) -> None:
    value, want = CASES[knob]
    got = probe(tmp_path, f"-D{knob}={value}")
    if want is not None:
        assert got[knob] == want
    expect = {**DEFAULTS, **DERIVED.get(knob, {})}
    others = {k: v for k, v in got.items() if k != knob}
    assert others == {k: v for k, v in expect.items() if k != knob}
    assert DERIVED.get(knob) or want is not None, f"{knob}: no behaviour checked"


def test_config_header_hook(tmp_path: Path) -> None:
    (tmp_path / "my_sr.h").write_text("#define SR_MAX_SIZE 777\n#define SR_MAX_PLANES 4\n")
    got = probe(tmp_path, '-DSR_CONFIG="my_sr.h"')
    assert got["SR_MAX_SIZE"] == "777" and got["SR_MAX_PLANES"] == "4"


def test_illegal_combination_is_stopped(tmp_path: Path) -> None:
    cc = require_tool("cc")
    r = subprocess.run([cc, "-std=c99", "-fsyntax-only", f"-I{ROOT}/firmware/core",
                        "-DSR_MAX_SPHERES=40000", "-DSR_MAX_TRIANGLES=30000",
                        str(ROOT / "firmware" / "core" / "sr_render.c")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "must be <= 65535" in r.stderr
