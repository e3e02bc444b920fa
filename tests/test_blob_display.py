"""Issue 23: render.adaptive and render.progressive reach the blob as the
optional DISPLAY section (tag 0x82, version 3.1), written only when one of
them is on, so every other scene's blob keeps its bytes. The loader (the
simulator's, the same sr_scene.c as every board's) takes it and refuses a
malformed one with its own code; tests/c/test_scene_load.c checks the
scene flags it sets."""
from __future__ import annotations

import json
import struct
import subprocess
import tomllib
import zlib
from pathlib import Path

import pytest

from blob_parse import DISPLAY_TAG, MINOR, MINOR_DISPLAY, compile_text, parse
from helpers import SCENES, read_png
from scanray.blob import DISPLAY, compile_scene
from scanray.errors import SceneError
from scanray.scene import load_scene, load_text

SCENE = """
[render]
width = 32
height = 24
{keys}
[camera]
position = [0, 1, -6]
look_at = [0, 0, 0]
[[light]]
position = [3, 5, -3]
[[sphere]]
center = [0, 0, 0]
radius = 1.5
[[plane]]
normal = [0, 1, 0]
offset = -1.5
checker = ["#ffffff", "#202020"]
"""


def scene(**keys: bool) -> str:
    return SCENE.format(keys="".join(f"{k} = {str(v).lower()}\n" for k, v in keys.items()))


def test_the_compilers_section_is_the_specs() -> None:
    assert (DISPLAY.tag, DISPLAY.size) == (DISPLAY_TAG, 4)
    assert DISPLAY.tag & 0x80, "optional: a loader without it skips it"


@pytest.mark.parametrize("adaptive,progressive,flags", [
    (True, False, 1), (False, True, 2), (True, True, 3)])
def test_keys_give_the_flags_and_minor_1(adaptive: bool, progressive: bool, flags: int) -> None:
    b = parse(compile_text(scene(adaptive=adaptive, progressive=progressive)))
    assert b.display == flags
    assert (b.version, b.minor) == (3, MINOR_DISPLAY) == (3, 1)


@pytest.mark.parametrize("keys", [{}, {"adaptive": False}, {"progressive": False},
                                  {"adaptive": False, "progressive": False}])
def test_off_writes_no_section(keys: dict[str, bool]) -> None:
    blob = compile_text(scene(**keys))
    b = parse(blob)
    assert b.display is None and b.minor == MINOR == 0
    assert blob == compile_text(scene())


def without_display(blob: bytes) -> bytes:
    """blob with its DISPLAY section cut out and minor 0 (header fixed up)."""
    i = 16
    out = bytearray(blob[:16])
    while i < len(blob):
        tag, _, _, size = struct.unpack_from("<BBHI", blob, i)
        if tag != DISPLAY_TAG:
            out += blob[i:i + 8 + size]
        i += 8 + size
    struct.pack_into("<HII", out, 6, 0, len(out), zlib.crc32(bytes(out[16:])))
    return bytes(out)


def test_the_section_is_all_that_changes() -> None:
    on = compile_text(scene(adaptive=True, progressive=True))
    assert len(on) == len(compile_text(scene())) + 8 + 4
    assert without_display(on) == compile_text(scene())


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_repository_scenes_keep_their_blobs(path: Path) -> None:
    """Every scene of scenes/ that does not set the keys is still a 3.0 blob
    without DISPLAY, the same bytes as with both keys false."""
    data = tomllib.loads(path.read_text())
    r = data.get("render", {})
    if r.get("adaptive") or r.get("progressive"):
        pytest.skip("this scene asks for them")
    sc = load_scene(path)
    blob = compile_scene(sc).blob
    b = parse(blob)
    assert b.display is None and b.minor == 0
    data.setdefault("render", {}).update(adaptive=False, progressive=False)
    text = json.dumps(data)
    again = compile_scene(load_text(text, str(path), "json", base_dir=path.parent)).blob
    assert again == blob


def test_json_takes_the_keys_like_toml() -> None:
    data = tomllib.loads(scene(adaptive=True, progressive=True))
    assert compile_text(json.dumps(data), "json") == \
        compile_text(scene(adaptive=True, progressive=True))


@pytest.mark.parametrize("key,value,kind", [("adaptive", "1", "an integer"),
                                            ("progressive", '"yes"', "a string"),
                                            ("adaptive", "[true]", "an array")])
def test_wrong_types_name_the_key(key: str, value: str, kind: str) -> None:
    text = SCENE.format(keys=f"{key} = {value}\n")
    with pytest.raises(SceneError) as e:
        load_text(text, "s.toml")
    assert str(e.value) == f"s.toml: render.{key}: expected true or false, got {kind}"
    with pytest.raises(SceneError) as e:
        load_text(json.dumps({"render": {key: tomllib.loads(f"v = {value}")["v"]},
                              "camera": {"position": [0, 0, -1], "look_at": [0, 0, 0]}}),
                  "s.json", "json")
    assert str(e.value) == f"s.json: render.{key}: expected true or false, got {kind}"


# ---- the loader (the simulator's sr_scene.c)

def patch_display(blob: bytes, count: int | None = None, size: int | None = None,
                  body: bytes | None = None, twice: bool = False) -> bytes:
    """blob's DISPLAY section rewritten (header, body, or a second copy),
    its CRC fixed so the loader gets as far as the section."""
    b = bytearray(blob)
    i = 16
    while i < len(b):
        tag, _, c, s = struct.unpack_from("<BBHI", b, i)
        if tag == DISPLAY_TAG:
            break
        i += 8 + s
    assert i < len(b), "no DISPLAY section"
    old = bytes(b[i:i + 12])
    new = bytearray(old[:8]) + (body if body is not None else old[8:])
    struct.pack_into("<HI", new, 2, c if count is None else count,
                     len(new) - 8 if size is None else size)
    b[i:i + 12] = new + (old if twice else b"")
    struct.pack_into("<II", b, 8, len(b), zlib.crc32(bytes(b[16:])))
    return bytes(b)


def run_sim(sim: Path, tmp: Path, blob: bytes, name: str) -> subprocess.CompletedProcess[str]:
    f = tmp / f"{name}.srb"
    f.write_bytes(blob)
    return subprocess.run([str(sim), str(f), "-o", str(tmp / f"{name}.png")],
                          capture_output=True, text=True, timeout=120)


def test_the_simulator_loads_it_and_progressive_changes_no_pixel(sim: Path,
                                                                 tmp_path: Path) -> None:
    plain = run_sim(sim, tmp_path, compile_text(scene()), "plain")
    prog = run_sim(sim, tmp_path, compile_text(scene(progressive=True)), "prog")
    both = run_sim(sim, tmp_path, compile_text(scene(adaptive=True, progressive=True)), "both")
    assert plain.returncode == prog.returncode == both.returncode == 0, \
        (plain.stderr, prog.stderr, both.stderr)
    assert (read_png(tmp_path / "prog.png") == read_png(tmp_path / "plain.png")).all()


@pytest.mark.parametrize("how,want", [
    (dict(body=b"\x04\0\0\0"), "reserved field not zero (error -15)"),
    (dict(body=b"\x81\0\0\0"), "reserved field not zero (error -15)"),
    (dict(body=b"\x01\0\x01\0"), "reserved field not zero (error -15)"),
    (dict(count=0, size=0, body=b""), "section count over the limit (error -12)"),
    (dict(count=2, size=8, body=b"\x01\0\0\0\x01\0\0\0"),
     "section count over the limit (error -12)"),
    (dict(size=8, body=b"\x01\0\0\0\x01\0\0\0"),
     "section size does not match its count (error -11)"),
    (dict(size=3, body=b"\x01\0\0"), "section size does not match its count (error -11)"),
    (dict(twice=True), "duplicate section (error -10)"),
], ids=["flag-bit-2", "flag-bit-7", "reserved-byte", "count-0", "count-2", "size-8", "size-3",
        "twice"])
def test_the_loader_refuses_a_bad_section(sim: Path, tmp_path: Path, how: dict[str, object],
                                          want: str) -> None:
    good = compile_text(scene(adaptive=True))
    bad = patch_display(good, **how)  # type: ignore[arg-type]
    assert bad != good
    r = run_sim(sim, tmp_path, bad, "bad")
    assert r.returncode != 0
    assert f"not a valid scene blob: {want}" in r.stderr, r.stderr
