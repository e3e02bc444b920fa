"""Randomly broken scenes: loading and compiling raise SceneError or succeed, nothing else.

A seeded random walk mutates valid scenes (the repository's and a built-in
one): values replaced by other types, extreme or non-finite numbers, arrays
of the wrong length, keys deleted or added. Every outcome must be either a
blob whose header and sections are consistent, or a SceneError with a key
path; any other exception is a crash the CLI would show as a traceback.
"""

from __future__ import annotations

import copy
import json
import random
import struct
import tomllib
import zlib
from typing import Any

import pytest

from helpers import SCENES
from scanray.blob import compile_scene
from scanray.errors import SceneError
from scanray.scene import validate

pytestmark = pytest.mark.slow

BUILTIN = """
[render]
width = 64
height = 48
bias = 0.01
adaptive = true
progressive = false
[camera]
position = [0, 1, -5]
look_at = [0, 1, 0]
up = [0, 1, 0]
fov = 60
[background]
horizon = "#102030"
zenith = [0.1, 0.2, 0.3]
[[light]]
position = [3, 5, -3]
color = "#ffffff"
intensity = 1.0
[[material]]
name = "m"
checker = ["#ffffff", "#000000"]
checker_size = 0.5
[[sphere]]
center = [0, 1, 0]
radius = 1
material = "m"
reflect = 0.5
[[plane]]
normal = [0, 1, 0]
offset = 0
[[triangle]]
vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
double_sided = false
"""

ODD_VALUES: list[Any] = [
    True, False, 0, -1, 1, 2, 7, 9, 65, 1025, 4097, 10**30, -(10**30), 0.0, -0.0, 1e-300,
    1e300, -1e300, 1e-7, 0.5, 1.5, 16.0, 64.0, float("inf"), float("-inf"), float("nan"),
    "", "x", "#zzzzzz", "#ffffff", "m", [], [0], [0, 0], [0, 0, 0], [1, 1, 1], [0, 0, 0, 0],
    ["a", "b", "c"], [[0, 0, 0], [0, 0, 0], [0, 0, 0]], [True, 0, 0], {}, {"a": 1}, None,
]


def seeds() -> list[tuple[str, dict[str, Any]]]:
    out = [("builtin", tomllib.loads(BUILTIN))]
    for p in SCENES:
        out.append((p.name, tomllib.loads(p.read_text())))
    return out


def paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every place in the tree (dict keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += paths(v, (*prefix, i))
    return out


def mutate(tree: dict[str, Any], rng: random.Random) -> None:
    place = rng.choice(paths(tree))
    parent = tree
    for step in place[:-1]:
        parent = parent[step]
    last = place[-1]
    action = rng.random()
    if action < 0.6:
        parent[last] = copy.deepcopy(rng.choice(ODD_VALUES))
    elif action < 0.75:
        if isinstance(parent, dict):
            del parent[last]
        else:
            parent.pop(last)
    elif action < 0.9 and isinstance(parent, dict):
        parent[rng.choice(["colour", "radius", "name", "material", "zz", "offset", "point"])] = \
            copy.deepcopy(rng.choice(ODD_VALUES))
    else:
        v = parent[last]
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            parent[last] = v * rng.choice([-1, 0, 1e-9, 1e9, 3, 1000])


def check_blob(blob: bytes) -> None:
    assert blob[:4] == b"SRAY"
    version, minor, length, crc = struct.unpack_from("<HHII", blob, 4)
    assert (version, length) == (3, len(blob))
    # minor 1 exactly when the optional DISPLAY section (0x82) is there
    tags, off = [], 16
    while off < length:
        tag, _, _, size = struct.unpack_from("<BBHI", blob, off)
        tags.append(tag)
        off += 8 + size
    assert off == length
    assert minor == (1 if 0x82 in tags else 0), (minor, tags)
    assert crc == zlib.crc32(blob[16:])


@pytest.mark.parametrize("name,tree", seeds(), ids=[s[0] for s in seeds()])
def test_mutations_never_crash(name: str, tree: dict[str, Any]) -> None:
    rng = random.Random(f"scanray-{name}")
    outcomes = {"ok": 0, "error": 0}
    for _ in range(300):
        t = copy.deepcopy(tree)
        for _ in range(rng.choice([1, 1, 2, 3])):
            if not paths(t):
                break
            mutate(t, rng)
        # the JSON route too (JSON cannot hold inf/nan: those go through TOML-like dicts)
        try:
            compiled = compile_scene(validate(t, "fuzz.toml"))
        except SceneError as e:
            assert e.source == "fuzz.toml" and e.reason
            assert str(e).startswith("fuzz.toml: ")
            outcomes["error"] += 1
        else:
            check_blob(compiled.blob)
            outcomes["ok"] += 1
    assert outcomes["error"] > 0, outcomes  # the mutations do break scenes
    assert outcomes["ok"] > 0, outcomes  # and some survive (harmless changes)


def test_json_text_mutations_never_crash() -> None:
    """Byte-level damage to JSON text: a SceneError (syntax or content), never a crash."""
    from scanray.scene import parse_text

    text = json.dumps(tomllib.loads(BUILTIN))
    rng = random.Random("scanray-json-text")
    for _ in range(300):
        chars = list(text)
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(chars))
            chars[i] = rng.choice('{}[]",:0123456789.eE-+ ntrufals\\')
        try:
            compile_scene(validate(parse_text("".join(chars), "fuzz.json", "json"), "fuzz.json"))
        except SceneError as e:
            assert str(e).startswith("fuzz.json")


def test_toml_text_mutations_never_crash() -> None:
    from scanray.scene import parse_text

    rng = random.Random("scanray-toml-text")
    for _ in range(300):
        chars = list(BUILTIN)
        for _ in range(rng.randint(1, 4)):
            i = rng.randrange(len(chars))
            chars[i] = rng.choice('[]{}"=,.#0123456789-+e \n\tabcxyz')
        try:
            compile_scene(validate(parse_text("".join(chars), "fuzz.toml", "toml"), "fuzz.toml"))
        except SceneError as e:
            assert str(e).startswith("fuzz.toml")
