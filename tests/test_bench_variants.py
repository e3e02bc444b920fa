"""make bench-boards' scene copies with render.adaptive / render.progressive
(firmware/boards/bench.py scene_variant): the key lands in the scene's own
[render] table (set where the scene had it, a table added where it had
none), the rest of the scene is unchanged, and a model path relative to the
scene still names the same file from the copy's directory."""
from __future__ import annotations

import importlib.util
import tomllib
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "firmware" / "boards" / "bench.py"


def _bench() -> ModuleType:
    spec = importlib.util.spec_from_file_location("scanray_bench", SCRIPT)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("scene", sorted((ROOT / "scenes").glob("*.toml")), ids=lambda p: p.stem)
@pytest.mark.parametrize("key", ["adaptive", "progressive"])
def test_every_scene_gets_the_key(tmp_path: Path, scene: Path, key: str) -> None:
    out = _bench().scene_variant(scene, key, tmp_path)
    assert out.parent.parent == tmp_path and out.name == scene.name
    want = tomllib.loads(scene.read_text())
    got = tomllib.loads(out.read_text())
    assert got["render"].pop(key) is True
    want["render"].pop(key, None)
    for obj in got.get("mesh", []):
        # the model path, absolute in the copy, names the scene's own file
        assert Path(obj["file"]).is_absolute()
        assert Path(obj["file"]).exists()
        obj["file"] = str(Path(obj["file"]).relative_to(scene.parent.resolve()))
    assert got == want


@pytest.mark.parametrize("text, render", [
    ('[camera]\nfov = 40.0\n', {}),  # no [render]: one is added
    ('[render]\nadaptive = false  # off\nshadows = true\n\n[camera]\nfov = 40.0\n',
     {"shadows": True}),  # the scene's own value is replaced, not doubled
    ('[render] # settings\nshadows = true\n[camera]\nadaptive = 3\n',
     {"shadows": True}),  # a key of that name in another table stays
])
def test_the_key_goes_into_the_render_table(tmp_path: Path, text: str,
                                            render: dict[str, object]) -> None:
    src = tmp_path / "s.toml"
    src.write_text(text)
    got = tomllib.loads(_bench().scene_variant(src, "adaptive", tmp_path / "v").read_text())
    assert got["render"] == {**render, "adaptive": True}
    assert got["camera"] == tomllib.loads(text)["camera"]
