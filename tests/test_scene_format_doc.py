"""docs/scene-format.md, the user's reference, against the validator itself.

The key list comes from scanray.scene's own tables (SECTION_KEYS,
REQUIRED_KEYS, MATERIAL_KEYS): every key the validator takes is documented
in its section, no documented key is unknown to it, required keys are marked
required, and every TOML example in the page is a valid scene (with a camera
added where the example is a fragment, and a small model written where it
names a mesh file). `scanray format` prints the page.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from helpers import ROOT, run_cli
from scanray import scene
from scanray.kinds import KIND

DOC = ROOT / "docs" / "scene-format.md"
MATERIAL_ROW = "*material keys*"


def documented() -> dict[str, dict[str, str]]:
    """{section: {key: default column}} from the '### [section]' tables."""
    out: dict[str, dict[str, str]] = {}
    current: str | None = None
    for line in DOC.read_text().splitlines():
        m = re.match(r"### \[\[?(\w+)\]\]?\s*$", line)
        if m:
            current = m.group(1)
            out[current] = {}
            continue
        if line.startswith("#"):
            current = None
            continue
        if current is None or not line.startswith("|"):
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0] == MATERIAL_ROW:
            for k in scene.MATERIAL_KEYS:
                out[current].setdefault(k, "")
            for k in ("name", "material"):  # "and `name`, `material` (see above)"
                out[current].setdefault(k, "")
            continue
        m = re.fullmatch(r"`(\w+)`", cells[0])
        if m:
            out[current][m.group(1)] = cells[2] if len(cells) > 2 else ""
    return out


def test_every_section_documented() -> None:
    assert set(documented()) == set(scene.SECTION_KEYS)


@pytest.mark.parametrize("section", sorted(scene.SECTION_KEYS))
def test_keys_match_the_validator(section: str) -> None:
    doc = documented()[section]
    known = set(scene.SECTION_KEYS[section])
    assert known - set(doc) == set(), f"[{section}]: keys the validator takes but the doc lacks"
    assert set(doc) - known == set(), f"[{section}]: documented keys the validator refuses"
    required = {k for k, d in doc.items() if "required" in d}
    assert required == set(scene.REQUIRED_KEYS.get(section, ())), section


def test_validator_refuses_what_is_not_in_its_table(tmp_path: Path) -> None:
    """The tables really are what the validator checks against (not a copy)."""
    text = "[camera]\nposition = [0, 0, -5]\nlook_at = [0, 0, 0]\n"
    for section, keys in scene.SECTION_KEYS.items():
        if section == "camera":
            continue
        head = f"[[{section}]]" if section in scene.ARRAY_SECTIONS else f"[{section}]"
        with pytest.raises(scene.SceneError, match="unknown key"):
            scene.load_text(text + f"{head}\nnot_a_key_{section} = 1\n")
        assert len(keys) == len(set(keys)), section


def examples() -> list[str]:
    return re.findall(r"```toml\n(.*?)```", DOC.read_text(), re.S)


#: a tetrahedron, for the mesh files the examples name
TETRAHEDRON = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def test_examples_are_valid_scenes(tmp_path: Path) -> None:
    blocks = examples()
    assert len(blocks) >= 8
    kinds = set()
    for block in blocks:
        data = tomllib.loads(block)
        if "camera" not in data:
            block = "[camera]\nposition = [0, 1, -6]\nlook_at = [0, 1, 0]\n" + block
        for mesh in data.get("mesh", []):
            model = tmp_path / mesh["file"]
            assert model.suffix == ".obj", model
            model.parent.mkdir(parents=True, exist_ok=True)
            model.write_text(TETRAHEDRON)
        s = scene.load_text(block, "example", base_dir=tmp_path)
        kinds |= {k for k, objs in s.objects.items() if objs}
    # one example at least for each kind of object
    assert set(KIND) <= kinds


def test_json_example_is_valid() -> None:
    (block,) = re.findall(r"```json\n(.*?)```", DOC.read_text(), re.S)
    scene.load_text(block, "example.json", "json")


def test_limits_table_matches_scene_tables() -> None:
    text = DOC.read_text()
    for kind, knob in scene.KNOB.items():
        row = next((r for r in text.splitlines() if r.startswith("|") and f"| {knob} |" in r),
                   None)
        assert row, knob
        assert f"| {scene.BOARD_MAX[kind]} |" in row, row
    assert f"| {scene.BOARD_SCENE_CAPACITY} bytes |" in text
    for kind, knob in scene.KNOB.items():
        row = next(r for r in text.splitlines() if f"| {knob} |" in r)
        assert f"| {scene.SIM_MAX[kind]} |" in row, row


def test_scanray_format_prints_it() -> None:
    proc = run_cli("format", timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == DOC.read_text()


def test_help_and_readme_point_at_the_doc() -> None:
    proc = run_cli("--help", timeout=60)
    assert "docs/scene-format.md" in proc.stdout and "scanray format" in proc.stdout
    readme = (ROOT / "README.md").read_text()
    assert "docs/scene-format.md" in readme
    for text in (proc.stdout, readme):
        assert "DESIGN.md" not in text  # a clone has no ../shared/
