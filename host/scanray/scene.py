"""Scene files: load TOML or JSON, validate, fill in defaults.

The format is docs/scene-format.md (whose test reads SECTION_KEYS, the
table the validator checks against). `load_scene(path)` returns
a `Scene` whose every value has been type- and range-checked and whose
objects carry fully resolved materials (defaults, then the named material,
then the object's inline keys). Anything wrong raises `SceneError` naming
the file, the key path (``sphere[2].radius``) and the reason; the first
error found is reported.

Values stay in the user's units and sRGB encoding here; mapping into fixed
point (scale, decoding, quantisation) is `scanray.blob`'s job. The checks
here are the ones that do not depend on that mapping; blob.py refuses what
cannot be represented at the chosen scale.
"""

from __future__ import annotations

import datetime
import difflib
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import meshio
from .errors import SceneError
from .kinds import BY_PLURAL, KIND, KINDS, article, is_operand, operand_text

Vec3 = tuple[float, float, float]
RGB = tuple[float, float, float]  # sRGB-encoded, each 0..1

# Limits: what the simulator's core accepts (sim/sim_config.h), the most a
# scene may hold; and what a board built with the defaults of
# firmware/core/sr_config.h accepts (`check` notes a scene over those). Each
# object kind's pair is in its row of KINDS. A test checks both sets
# against the headers.
MAX_LIGHTS = 32
MAX_MATERIALS = 1024
MAX_CSG_LEAVES = 16  # solids and planes in one csg tree
SIM_MAX = {"lights": MAX_LIGHTS, "materials": MAX_MATERIALS,
           **{k.limit_key: k.limit for k in KINDS}, "csg_leaves": MAX_CSG_LEAVES}
BOARD_MAX = {"lights": 8, "materials": 64, **{k.limit_key: k.board for k in KINDS},
             "csg_leaves": 8}
#: the sr_config.h knob behind each BOARD_MAX entry (and sim_config.h's)
KNOB = {"lights": "SR_MAX_LIGHTS", "materials": "SR_MAX_MATERIALS",
        **{k.limit_key: k.knob for k in KINDS}, "csg_leaves": "SR_MAX_CSG_LEAVES"}
#: scene bytes a board built with the defaults holds (SR_APP_SCENE_CAPACITY in
#: firmware/app/sr_app.h); `check` notes a blob over it
BOARD_SCENE_CAPACITY = 16384
#: each bare-metal board's scene capacity as built by default (SCENE_CAPACITY
#: in the board's image.mk under firmware/boards/; tests/test_boards_capacity.py holds
#: them equal): `check` says which of them can take a scene by upload
BOARD_CAPACITY = {"mps2-an385": 1048576, "rp2040-pico": 81920, "stm32f411-blackpill": 32768,
                  "lm3s6965evb": 8192}
#: the largest scene file read (a valid scene at every limit is far smaller)
MAX_FILE_BYTES = 16 * 1024 * 1024
MAX_SIZE = 4096
MAX_BOUNCES = 8
MAX_FOV = 165.0  # degrees; tan(82.5 deg) = 7.6 <= 8, the blob's limit
MAX_AMBIENT = 16.0
MAX_K = 16.0  # diffuse, specular
MAX_LIGHT = 64.0  # decoded colour x intensity, per channel
MAX_SHININESS = 1024
MAX_IOR = 3.0
SAMPLES = (1, 4, 9, 16)
CSG_OPS = ("union", "intersection", "difference")

#: `up` closer than this (sine of the angle) to the view direction is refused.
PARALLEL_EPS = 1e-3
#: A triangle whose |(v1-v0)x(v2-v0)| is below this times its squared size
#: (after dividing by its largest coordinate) is degenerate.
AREA_EPS = 1e-12

_COLOR_RE = re.compile(r"#[0-9a-fA-F]{6}")


@dataclass(frozen=True)
class Material:
    """A fully resolved material (sRGB colours as written in the scene)."""

    color: RGB = (0.8, 0.8, 0.8)
    diffuse: float = 1.0
    specular: float = 0.0
    shininess: int = 32
    reflect: float = 0.0
    transparency: float = 0.0
    ior: float = 1.5
    checker: tuple[RGB, RGB] | None = None
    checker_size: float = 1.0
    #: where each field came from (key path), for error messages
    paths: dict[str, str] = field(default_factory=dict, compare=False, hash=False)


DEFAULT_MATERIAL = Material(color=(0xCC / 255, 0xCC / 255, 0xCC / 255))


@dataclass(frozen=True)
class Render:
    width: int = 240
    height: int = 240
    max_bounces: int = 1
    shadows: bool = True
    ambient: float = 0.1
    #: render.bias in the scene's units; None: the spec default, 1/1000 of the
    #: scene's extent E (the compiler computes it: extent.py)
    bias: float | None = None
    samples: int = 1  # 1, 4, 9 or 16 rays per pixel
    dither: bool = False  # ordered (Bayer 4x4) dither of RGB565 output
    #: interpolate smooth blocks from traced corners (changes the image a little)
    adaptive: bool = False
    #: draw on a panel in interlaced passes (the same final image)
    progressive: bool = False


@dataclass(frozen=True)
class Camera:
    position: Vec3
    look_at: Vec3
    up: Vec3 = (0.0, 1.0, 0.0)
    fov: float = 60.0


@dataclass(frozen=True)
class Background:
    horizon: RGB = (0.0, 0.0, 0.0)
    zenith: RGB = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Light:
    path: str
    position: Vec3
    color: RGB = (1.0, 1.0, 1.0)
    intensity: float = 1.0


@dataclass(frozen=True)
class Sphere:
    path: str
    center: Vec3
    radius: float
    material: Material
    name: str | None = None


@dataclass(frozen=True)
class Plane:
    """n.p = offset, or the plane through `point` (exactly one is set)."""

    path: str
    normal: Vec3
    offset: float | None
    point: Vec3 | None
    material: Material
    name: str | None = None


@dataclass(frozen=True)
class Triangle:
    path: str
    vertices: tuple[Vec3, Vec3, Vec3]
    double_sided: bool
    material: Material
    name: str | None = None


@dataclass(frozen=True)
class Box:
    """Centre, edge lengths and rotation (degrees about x, then y, then z)."""

    path: str
    center: Vec3
    size: Vec3
    rotate: Vec3
    material: Material
    name: str | None = None


@dataclass(frozen=True)
class Cylinder:
    """The solid cylinder from `a` (key `from`) to `b` (key `to`), capped."""

    path: str
    a: Vec3
    b: Vec3
    radius: float
    material: Material
    name: str | None = None


@dataclass(frozen=True)
class Mesh:
    """A model from an OBJ or STL file, placed in the world.

    `triangles` holds the world-space faces the file gives, p = position +
    R (scale * p_file) with R = Rz Ry Rx as for a box, in the file's face
    order after fanning, without the faces of zero area (`dropped` counts
    those): an (m, 3, 3) float64 array, m >= 1. The other fields are the
    scene's keys as written (`file` not yet joined to the scene's
    directory), for messages and `check`.
    """

    path: str
    file: str
    position: Vec3
    scale: Vec3
    rotate: Vec3
    smooth: bool
    double_sided: bool
    triangles: Any = field(compare=False, repr=False)  # np.ndarray (m, 3, 3)
    dropped: int
    material: Material
    name: str | None = None


@dataclass(frozen=True)
class Csg:
    """A csg node: `a` op `b`, operands named by object or node name.

    `material` is None when the node sets no material key; else the node's
    resolved material (defaults, named material, inline keys), which
    replaces the materials of every leaf below it unless a node further out
    sets one too.
    """

    path: str
    op: str  # "union" | "intersection" | "difference"
    a: str
    b: str
    material: Material | None
    name: str | None = None


@dataclass(frozen=True)
class Scene:
    """A validated scene. Each object kind's objects, in file order, are
    `objects[kind name]`, also read as the kind's plural (`scene.spheres`)."""

    source: str  # the file name, as given, for messages
    render: Render
    camera: Camera
    background: Background
    lights: tuple[Light, ...]
    materials: dict[str, Material]  # the named [[material]] tables
    objects: dict[str, tuple[Any, ...]]  # by kind name, every kind of KINDS
    #: remarks for `check` that do not stop the scene (e.g. a key with no effect)
    notes: tuple[str, ...] = ()

    def __getattr__(self, attr: str) -> tuple[Any, ...]:
        kind = BY_PLURAL.get(attr)
        if kind is None:
            raise AttributeError(f"'Scene' object has no attribute '{attr}'")
        return self.objects[kind.name]

    @property
    def csgs(self) -> tuple[Csg, ...]:
        return self.objects["csg"]

    def objects_by_name(self) -> dict[str, Any]:
        """Every named object and csg node by its name (one namespace)."""
        out: dict[str, Any] = {}
        for group in self.objects.values():
            for o in group:
                if o.name is not None:
                    out[o.name] = o
        return out

    def operands(self) -> set[str]:
        """Names used as a csg operand (such objects are not drawn by themselves)."""
        return {n for c in self.csgs for n in (c.a, c.b)}

    def csg_roots(self) -> tuple[Csg, ...]:
        """The csg nodes no other node uses: each is one drawn tree."""
        used = self.operands()
        return tuple(c for c in self.csgs if c.name is None or c.name not in used)

    def csg_leaves(self, node: Csg) -> list[str]:
        """Names of the solids and planes below `node`, left to right."""
        by_name = self.objects_by_name()
        out: list[str] = []
        stack = [node.b, node.a]
        while stack:
            n = stack.pop()
            o = by_name[n]
            if isinstance(o, Csg):
                stack += [o.b, o.a]
            else:
                out.append(n)
        return out

    def error(self, path: str, reason: str) -> SceneError:
        return SceneError(self.source, path, reason)


# ---------------------------------------------------------------- loading


def _syntax_position(message: str) -> tuple[str, str]:
    """Split tomllib's "... (at line 3, column 7)" into (position, text)."""
    m = re.search(r"\s*\(at line (\d+), column (\d+)\)\s*$", message)
    if m:
        return f"line {m.group(1)}, column {m.group(2)}", message[: m.start()]
    m = re.search(r"\s*\(at end of document\)\s*$", message)
    if m:
        return "end of file", message[: m.start()]
    return "", message


def parse_text(text: str, source: str, fmt: str) -> dict[str, Any]:
    """Parse scene text in `fmt` ("toml" or "json") into raw tables."""
    if fmt == "json":
        try:
            data = json.loads(text, parse_constant=_json_constant,
                              object_pairs_hook=_JsonObject.from_pairs)
        except json.JSONDecodeError as e:
            raise SceneError(source, f"line {e.lineno}, column {e.colno}",
                             f"invalid JSON: {e.msg}") from None
        except ValueError as e:
            raise SceneError(source, "", f"invalid JSON: {e}") from None
        except RecursionError:
            raise SceneError(source, "", "invalid JSON: nested too deeply") from None
        if not isinstance(data, dict):
            raise SceneError(source, "", f"invalid scene: the top level must be an object, "
                             f"got {_kind(data)}")
        return data
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        where, text_ = _syntax_position(str(e))
        if text_.startswith(_TOML_CONFLICTS):
            found = _conflict(text, _error_line(where, text))
            if found is not None:
                path, line = found
                raise SceneError(source, path, f"duplicate key (given twice, the second time "
                                 f"at line {line})") from None
        raise SceneError(source, where, f"invalid TOML: {text_}") from None
    except RecursionError:
        raise SceneError(source, "", "invalid TOML: nested too deeply") from None
    if not data:
        raise SceneError(source, "", _EMPTY if not text.strip() else _EMPTY_COMMENTS)
    return data


_NEEDS = ("a scene needs at least [camera] with position and look_at; `scanray format` "
          "shows every key")
_EMPTY = f"the file is empty ({_NEEDS})"
_EMPTY_COMMENTS = f"the file is empty: only comments and blank lines ({_NEEDS})"

#: The beginnings of tomllib's messages for a key or table given twice (or a
#: table over a value): "Cannot overwrite a value", "Cannot declare ('camera',)
#: twice", ... They name no key path, so _conflict finds it.
_TOML_CONFLICTS = ("Cannot overwrite", "Cannot declare", "Cannot mutate", "Cannot redefine")
#: A key no scene has, put where a statement stands to learn which table it is in.
_PROBE = "__scanray_probe__"
#: How far back from the error a statement may start (a long multi-line array).
_STATEMENT_LINES = 200


def _error_line(where: str, text: str) -> int:
    """The line of a tomllib error position ("line 7, column 3" or "end of file")."""
    m = re.match(r"line (\d+)", where)
    return int(m.group(1)) if m else max(1, len(text.splitlines()))


def _walk_keys(data: Any, keys: list[str]) -> str:
    """The key path of `keys` from the top of `data`, with the index of the last
    table of each array of tables on the way ("sphere[1].radius")."""
    out, node = "", data
    for i, k in enumerate(keys):
        out = _join(out, k)
        node = node.get(k) if isinstance(node, dict) else None
        if i < len(keys) - 1 and isinstance(node, list) and node:
            out += f"[{len(node) - 1}]"
            node = node[-1]
    return out


def _single_keys(data: Any) -> list[str]:
    """The keys of a statement parsed on its own: {'a': {'b': 1}} -> ['a', 'b']."""
    keys = []
    while isinstance(data, dict) and len(data) == 1:
        (k, data), = data.items()
        keys.append(k)
    return keys


def _probe_path(data: Any, path: str = "") -> str | None:
    """The key path of the table that holds _PROBE in `data`."""
    if isinstance(data, dict):
        if _PROBE in data:
            return path
        items = list(data.items())
    elif isinstance(data, list) and data:
        items = [(f"[{len(data) - 1}]", data[-1])]
    else:
        return None
    for k, v in reversed(items):  # the current table is the one declared last
        found = _probe_path(v, path + k if k.startswith("[") else _join(path, k))
        if found is not None:
            return found
    return None


def _conflict(text: str, end: int) -> tuple[str, int] | None:
    """(key path, first line) of the statement ending at line `end` that gives a
    key or table a second time, or None if it cannot be told. The statement
    starts at the latest line S such that the lines before S parse and lines
    S..end parse on their own; the table it is in is where a probe key lands
    when appended to the lines before S."""
    lines = text.splitlines(keepends=True)
    for start in range(min(end, len(lines)), max(0, end - _STATEMENT_LINES), -1):
        before, stmt = "".join(lines[:start - 1]), "".join(lines[start - 1:end])
        try:
            keys = _single_keys(tomllib.loads(stmt))
            prior = tomllib.loads(before)
        except (tomllib.TOMLDecodeError, RecursionError):
            continue
        if not keys:
            return None
        if stmt.lstrip().startswith("["):  # a [table] or [[array]] header: absolute
            return _walk_keys(prior, keys), start
        try:
            table = _probe_path(tomllib.loads(f"{before}\n{_PROBE} = 0\n"))
        except (tomllib.TOMLDecodeError, RecursionError):
            table = None
        return _join(table or "", ".".join(keys)), start
    return None


def _json_constant(name: str) -> float:
    raise ValueError(f"{name} is not allowed (numbers must be finite)")


class _JsonObject(dict):  # type: ignore[type-arg]
    """A JSON object that remembers keys given twice (TOML refuses those itself)."""

    duplicates: list[str]

    @classmethod
    def from_pairs(cls, pairs: list[tuple[str, Any]]) -> _JsonObject:
        obj = cls()
        obj.duplicates = []
        for k, v in pairs:
            if k in obj:
                obj.duplicates.append(k)
            obj[k] = v
        return obj


def load_scene(path: str | Path, base_dir: str | Path | None = None) -> Scene:
    """Read, parse and validate the scene file at `path` (.json is JSON, else TOML).
    A mesh's `file` is relative to the scene file's directory, or to
    `base_dir` when given."""
    source = str(path)
    data = read_limited(path)
    if data.startswith(BLOB_MAGIC):
        raise SceneError(source, "", "this is a compiled scene blob (made by `scanray "
                         "compile`), not a scene file: `scanray render` and `scanray upload` "
                         "take it as it is; check and compile need the .toml or .json it was "
                         "compiled from")
    fmt = "json" if str(path).lower().endswith(".json") else "toml"
    if Path(path).suffix.lower() == BLOB_SUFFIX:
        why = "the file is empty" if not data else \
            f"it does not start with the blob magic {BLOB_MAGIC.decode()}"
        raise SceneError(source, "", f"not a scene blob: {why} (a {BLOB_SUFFIX} file is what "
                         f"`scanray compile SCENE.toml -o FILE{BLOB_SUFFIX}` writes)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        if Path(path).suffix.lower() in (".toml", ".json"):
            raise SceneError(source, "", f"not UTF-8 text (byte {e.start})") from None
        raise SceneError(source, "", f"not a scene blob (no {BLOB_MAGIC.decode()} magic) and "
                         f"not a TOML scene (not UTF-8 text: byte {e.start})") from None
    if fmt == "json" and not text.strip():
        raise SceneError(source, "", _EMPTY)
    base = Path(path).parent if base_dir is None else base_dir
    return validate(parse_text(text, source, fmt), source, base)


#: The first bytes of a compiled scene blob (SCENE_BLOB.md).
BLOB_MAGIC = b"SRAY"
#: The name ending of a blob file: such a file is read as a blob, never as a scene.
BLOB_SUFFIX = ".srb"


def read_limited(path: str | Path, limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of the file at `path`, refusing one larger than `limit` bytes
    without reading it all (a device such as /dev/zero never ends)."""
    source = str(path)
    try:
        with open(path, "rb") as f:
            try:
                size = os.fstat(f.fileno()).st_size
            except OSError:
                size = 0
            if size > limit:
                data = b""
            else:
                data = f.read(limit + 1)
    except OSError as e:
        raise SceneError(source, "", f"cannot read: {e.strerror or e}") from None
    if size > limit or len(data) > limit:
        got = f"got {size}" if size > limit else "got more"
        raise SceneError(source, "", f"too large for a scene file: at most {limit} bytes "
                         f"({limit // (1024 * 1024)} MiB), {got}; a scene at every limit "
                         f"is far smaller")
    return data


def load_text(text: str, source: str = "<string>", fmt: str = "toml",
              base_dir: str | Path | None = None) -> Scene:
    """Parse and validate scene text (for tests and tools); mesh files are
    found relative to `base_dir`, by default the current directory."""
    return validate(parse_text(text, source, fmt), source, base_dir)


# ------------------------------------------------------------- validation


def _kind(v: object) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, (datetime.date, datetime.time)):
        return "a date/time"
    if v is None:
        return "null"
    return type(v).__name__


def _fmt(x: float) -> str:
    return f"{x:g}"


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


#: Material keys, in a [[material]] table and inline in any object or csg node.
MATERIAL_KEYS = ("color", "diffuse", "specular", "shininess", "reflect", "transparency", "ior",
                 "checker", "checker_size")
_MAT_KEYS = MATERIAL_KEYS
_OBJ = ("name", "material", *MATERIAL_KEYS)  # keys every object and csg node takes

#: Every section of a scene and the keys it takes: the one table the validator
#: checks against (and the test of docs/scene-format.md reads).
SECTION_KEYS: dict[str, tuple[str, ...]] = {
    "render": ("width", "height", "max_bounces", "shadows", "ambient", "bias", "samples",
               "dither", "adaptive", "progressive"),
    "camera": ("position", "look_at", "up", "fov"),
    "background": ("color", "horizon", "zenith"),
    "light": ("position", "color", "intensity"),
    "material": ("name", *MATERIAL_KEYS),
    **{k.name: (*k.keys, *_OBJ) for k in KINDS},
}
#: The required keys of each section (the scene itself requires [camera]).
REQUIRED_KEYS: dict[str, tuple[str, ...]] = {
    "camera": ("position", "look_at"),
    "light": ("position",),
    "material": ("name",),
    **{k.name: k.required for k in KINDS},
}
#: Sections that are arrays of tables ([[light]]); the others are single tables.
ARRAY_SECTIONS = ("light", "material", *KIND)
_TOP_KEYS = tuple(SECTION_KEYS)
#: The most of each array section a scene may hold (the simulator's limits).
SECTION_LIMIT = {"light": ("lights", MAX_LIGHTS), **{k.name: (k.limit_key, k.limit) for k in KINDS}}


def limit_text(kind: str, limit: int) -> str:
    """Where a limit comes from, for messages: the simulator's, and a default board's."""
    return (f"at most {limit} ({KNOB[kind]} in sim/sim_config.h, the simulator's limit; a "
            f"board built with the defaults of firmware/core/sr_config.h takes "
            f"{BOARD_MAX[kind]})")


class _Validator:
    """Turns the raw parsed tables into a Scene, raising on the first error."""

    def __init__(self, source: str, base_dir: str | Path | None = None) -> None:
        self.source = source
        #: where a mesh's relative `file` is found (Path(""): the current directory)
        self.base_dir = Path(base_dir) if base_dir is not None else Path("")

    def err(self, path: str, reason: str) -> SceneError:
        return SceneError(self.source, path, reason)

    # ---- primitive checks

    def table(self, raw: object, path: str, allowed: tuple[str, ...],
              required: tuple[str, ...] = ()) -> dict[str, Any]:
        if not isinstance(raw, dict):
            raise self.err(path, f"expected a table, got {_kind(raw)}")
        for key in getattr(raw, "duplicates", ()):
            raise self.err(_join(path, key), "duplicate key (given twice)")
        for key in raw:
            if key not in allowed:
                hint = difflib.get_close_matches(str(key), allowed, n=1)
                more = f" (did you mean '{hint[0]}'?)" if hint else \
                    f" (allowed: {', '.join(allowed)})"
                raise self.err(_join(path, str(key)), "unknown key" + more)
        for key in required:
            if key not in raw:
                raise self.err(_join(path, key), "missing required key")
        return raw

    def array_of_tables(self, raw: object, path: str) -> list[Any]:
        if not isinstance(raw, list):
            raise self.err(path, f"expected an array of tables ([[{path}]]), got {_kind(raw)}")
        return raw

    def number(self, v: object, path: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.err(path, f"expected a number, got {_kind(v)}")
        try:
            f = float(v)
        except OverflowError:
            raise self.err(path, "number too large") from None
        if not math.isfinite(f):
            raise self.err(path, f"must be a finite number, got {v}")
        return f

    def integer(self, v: object, path: str, lo: int, hi: int) -> int:
        # 240.0 is an integer too (JSON writers often give whole numbers that way)
        if isinstance(v, float) and math.isfinite(v) and v.is_integer():
            v = int(v)
        if isinstance(v, bool) or not isinstance(v, int):
            what = f"a number with a fraction ({v:g})" if isinstance(v, float) else _kind(v)
            raise self.err(path, f"expected an integer, got {what}")
        if not lo <= v <= hi:
            raise self.err(path, f"out of range: must be {lo}..{hi}, got {v}")
        return v

    def ranged(self, v: object, path: str, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False) -> float:
        f = self.number(v, path)
        if lo is not None and (f < lo or (lo_open and f == lo)):
            if hi is None:
                rel = ">" if lo_open else ">="
                raise self.err(path, f"out of range: must be {rel} {_fmt(lo)}, got {_fmt(f)}")
            left = "(" if lo_open else "["
            raise self.err(path, f"out of range: must be in {left}{_fmt(lo)}, {_fmt(hi)}], "
                           f"got {_fmt(f)}")
        if hi is not None and f > hi:
            left = "(" if lo_open else "["
            lo_s = _fmt(lo) if lo is not None else "-inf"
            raise self.err(path, f"out of range: must be in {left}{lo_s}, {_fmt(hi)}], "
                           f"got {_fmt(f)}")
        return f

    def boolean(self, v: object, path: str) -> bool:
        if not isinstance(v, bool):
            raise self.err(path, f"expected true or false, got {_kind(v)}")
        return v

    def string(self, v: object, path: str) -> str:
        if not isinstance(v, str):
            raise self.err(path, f"expected a string, got {_kind(v)}")
        if not v:
            raise self.err(path, "must not be empty")
        return v

    def vec3(self, v: object, path: str) -> Vec3:
        if not isinstance(v, list) or len(v) != 3:
            got = f"{len(v)} elements" if isinstance(v, list) else _kind(v)
            raise self.err(path, f"expected [x, y, z] (3 numbers), got {got}")
        x, y, z = (self.number(c, f"{path}[{i}]") for i, c in enumerate(v))
        return (x, y, z)

    def color(self, v: object, path: str) -> RGB:
        if isinstance(v, str):
            if not _COLOR_RE.fullmatch(v):
                raise self.err(path, f"expected a colour \"#rrggbb\" or [r, g, b], got '{v}'")
            return (int(v[1:3], 16) / 255, int(v[3:5], 16) / 255, int(v[5:7], 16) / 255)
        if not isinstance(v, list) or len(v) != 3:
            got = f"{len(v)} elements" if isinstance(v, list) else _kind(v)
            raise self.err(path, f"expected a colour \"#rrggbb\" or [r, g, b] (0..1), got {got}")
        r, g, b = (self.ranged(c, f"{path}[{i}]", 0.0, 1.0) for i, c in enumerate(v))
        return (r, g, b)

    # ---- sections

    def section(self, raw: object, name: str, path: str | None = None) -> dict[str, Any]:
        """Table `raw` checked against SECTION_KEYS[name] and REQUIRED_KEYS[name]."""
        return self.table(raw, name if path is None else path, SECTION_KEYS[name],
                          REQUIRED_KEYS.get(name, ()))

    def render(self, raw: object) -> Render:
        t = self.section(raw, "render")
        d = Render()
        samples = d.samples
        if "samples" in t:
            samples = self.integer(t["samples"], "render.samples", 1, SAMPLES[-1])
            if samples not in SAMPLES:
                raise self.err("render.samples", f"must be one of 1, 4, 9, 16 (n x n rays per "
                               f"pixel), got {samples}")
        return Render(
            width=self.integer(t["width"], "render.width", 1, MAX_SIZE)
            if "width" in t else d.width,
            height=self.integer(t["height"], "render.height", 1, MAX_SIZE)
            if "height" in t else d.height,
            max_bounces=self.integer(t["max_bounces"], "render.max_bounces", 0, MAX_BOUNCES)
            if "max_bounces" in t else d.max_bounces,
            shadows=self.boolean(t["shadows"], "render.shadows")
            if "shadows" in t else d.shadows,
            ambient=self.ranged(t["ambient"], "render.ambient", 0.0, MAX_AMBIENT)
            if "ambient" in t else d.ambient,
            bias=self.ranged(t["bias"], "render.bias", 0.0, lo_open=True)
            if "bias" in t else d.bias,
            samples=samples,
            dither=self.boolean(t["dither"], "render.dither") if "dither" in t else d.dither,
            adaptive=self.boolean(t["adaptive"], "render.adaptive")
            if "adaptive" in t else d.adaptive,
            progressive=self.boolean(t["progressive"], "render.progressive")
            if "progressive" in t else d.progressive,
        )

    def camera(self, raw: object) -> Camera:
        t = self.section(raw, "camera")
        pos = self.vec3(t["position"], "camera.position")
        look = self.vec3(t["look_at"], "camera.look_at")
        up = self.vec3(t["up"], "camera.up") if "up" in t else (0.0, 1.0, 0.0)
        fov = self.ranged(t["fov"], "camera.fov", 0.0, MAX_FOV, lo_open=True) \
            if "fov" in t else 60.0
        f = _sub(look, pos)
        if f == (0.0, 0.0, 0.0):
            raise self.err("camera.look_at", "degenerate camera: look_at equals position "
                           "(the camera is at its target)")
        if math.hypot(*up) == 0.0:
            raise self.err("camera.up", "zero vector: up must have a direction")
        if _sin_angle(f, up) < PARALLEL_EPS:
            raise self.err("camera.up", "degenerate camera: up is parallel to the view "
                           "direction (look_at - position)")
        return Camera(pos, look, up, fov)

    def background(self, raw: object) -> Background:
        t = self.section(raw, "background")
        if "color" in t:
            if "horizon" in t or "zenith" in t:
                other = "horizon" if "horizon" in t else "zenith"
                raise self.err(f"background.{other}",
                               "conflicting keys: give either color or horizon/zenith, not both")
            c = self.color(t["color"], "background.color")
            return Background(c, c)
        black = (0.0, 0.0, 0.0)
        return Background(
            self.color(t["horizon"], "background.horizon") if "horizon" in t else black,
            self.color(t["zenith"], "background.zenith") if "zenith" in t else black,
        )

    def light(self, raw: object, path: str) -> Light:
        t = self.section(raw, "light", path)
        pos = self.vec3(t["position"], _join(path, "position"))
        color = self.color(t["color"], _join(path, "color")) if "color" in t else (1.0, 1.0, 1.0)
        inten = self.ranged(t["intensity"], _join(path, "intensity"), 0.0) \
            if "intensity" in t else 1.0
        peak = max(color) ** 2 * inten
        if peak > MAX_LIGHT:
            where = _join(path, "intensity" if "intensity" in t else "color")
            raise self.err(where, f"out of range: decoded colour x intensity is {_fmt(peak)}, "
                           f"must be <= {_fmt(MAX_LIGHT)}")
        return Light(path, pos, color, inten)

    def material_keys(self, t: dict[str, Any], path: str) -> dict[str, tuple[Any, str]]:
        """The inline material keys present in table t, checked: {key: (value, path)}."""
        out: dict[str, tuple[Any, str]] = {}
        for key in _MAT_KEYS:
            if key not in t:
                continue
            p = _join(path, key)
            v = t[key]
            if key == "color":
                val: Any = self.color(v, p)
            elif key in ("diffuse", "specular"):
                val = self.ranged(v, p, 0.0, MAX_K)
            elif key in ("reflect", "transparency"):
                val = self.ranged(v, p, 0.0, 1.0)
            elif key == "ior":
                val = self.ranged(v, p, 1.0, MAX_IOR)
            elif key == "shininess":
                val = self.integer(v, p, 0, MAX_SHININESS)
            elif key == "checker":
                if not isinstance(v, list) or len(v) != 2:
                    got = f"{len(v)} elements" if isinstance(v, list) else _kind(v)
                    raise self.err(p, f"expected two colours [A, B], got {got}")
                val = (self.color(v[0], f"{p}[0]"), self.color(v[1], f"{p}[1]"))
            else:  # checker_size
                val = self.ranged(v, p, 0.0, lo_open=True)
            out[key] = (val, p)
        return out

    def resolve(self, base: Material, over: dict[str, tuple[Any, str]]) -> Material:
        if not over:
            return base
        vals = {k: getattr(base, k) for k in _MAT_KEYS}
        paths = dict(base.paths)
        for k, (v, p) in over.items():
            vals[k] = v
            paths[k] = p
        return Material(paths=paths, **vals)

    def check_kr_kt(self, m: Material, t: dict[str, Any], path: str) -> None:
        """reflect + transparency <= 1 on a resolved material; blame what was written
        last: the object's inline key, else its `material` name, else the key itself."""
        total = m.reflect + m.transparency
        if total <= 1.0 + 1e-12:
            return
        if "transparency" in t:
            where = _join(path, "transparency")
        elif "reflect" in t:
            where = _join(path, "reflect")
        elif "material" in t:
            where = _join(path, "material")
        else:
            where = m.paths.get("transparency", path)
        src = ", ".join(f"{m.paths.get(k, k + ' (default)')} = {_fmt(getattr(m, k))}"
                        for k in ("reflect", "transparency"))
        raise self.err(where, f"out of range: reflect + transparency must be <= 1, got "
                       f"{_fmt(total)} ({src})")

    def object_material(self, t: dict[str, Any], path: str,
                        named: dict[str, Material]) -> Material:
        base = DEFAULT_MATERIAL
        if "material" in t:
            p = _join(path, "material")
            name = self.string(t["material"], p)
            if name not in named:
                known = ", ".join(sorted(named)) or "none defined"
                raise self.err(p, f"unknown material '{name}' (known: {known})")
            base = named[name]
        m = self.resolve(base, self.material_keys(t, path))
        self.check_kr_kt(m, t, path)
        if m.checker is None and "checker_size" in m.paths:
            self.note(m.paths["checker_size"], "checker_size has no effect without checker")
        return m

    def note(self, path: str, text: str) -> None:
        line = f"{path}: {text}"
        if line not in self.notes:
            self.notes.append(line)

    def name(self, t: dict[str, Any], path: str) -> str | None:
        """The object's `name`, registered in the one object namespace."""
        if "name" not in t:
            return None
        p = _join(path, "name")
        n = self.string(t["name"], p)
        if n in self.names:
            raise self.err(p, f"duplicate object name '{n}' (also the name of "
                           f"{self.names[n]}; object names are one namespace across every "
                           f"kind of object and csg node)")
        self.names[n] = path
        return n

    def positive(self, v: object, path: str, what: str) -> float:
        f = self.number(v, path)
        if f <= 0:
            raise self.err(path, f"degenerate {what}: must be > 0, got {_fmt(f)}")
        return f

    def sphere(self, raw: object, path: str, named: dict[str, Material]) -> Sphere:
        t = self.section(raw, "sphere", path)
        c = self.vec3(t["center"], _join(path, "center"))
        r = self.number(t["radius"], _join(path, "radius"))
        if r <= 0:
            raise self.err(_join(path, "radius"), f"degenerate sphere: radius must be > 0, "
                           f"got {_fmt(r)}")
        return Sphere(path, c, r, self.object_material(t, path, named), self.name(t, path))

    def plane(self, raw: object, path: str, named: dict[str, Material]) -> Plane:
        t = self.section(raw, "plane", path)
        n = self.vec3(t["normal"], _join(path, "normal"))
        if math.hypot(*n) == 0.0:
            raise self.err(_join(path, "normal"), "degenerate plane: zero normal")
        if "offset" in t and "point" in t:
            raise self.err(_join(path, "point"),
                           "conflicting keys: give either offset or point, not both")
        offset = self.number(t["offset"], _join(path, "offset")) if "offset" in t else None
        point = self.vec3(t["point"], _join(path, "point")) if "point" in t else None
        if offset is None and point is None:
            offset = 0.0
        return Plane(path, n, offset, point, self.object_material(t, path, named),
                     self.name(t, path))

    def triangle(self, raw: object, path: str, named: dict[str, Material]) -> Triangle:
        t = self.section(raw, "triangle", path)
        p = _join(path, "vertices")
        v = t["vertices"]
        if not isinstance(v, list) or len(v) != 3:
            got = f"{len(v)} elements" if isinstance(v, list) else _kind(v)
            raise self.err(p, f"expected three vertices [[x,y,z],[x,y,z],[x,y,z]], got {got}")
        v0, v1, v2 = (self.vec3(x, f"{p}[{i}]") for i, x in enumerate(v))
        if triangle_degenerate(v0, v1, v2):
            raise self.err(p, "degenerate triangle: zero area (the vertices coincide or "
                           "are collinear)")
        ds = self.boolean(t["double_sided"], _join(path, "double_sided")) \
            if "double_sided" in t else True
        return Triangle(path, (v0, v1, v2), ds, self.object_material(t, path, named),
                        self.name(t, path))

    def box(self, raw: object, path: str, named: dict[str, Material]) -> Box:
        t = self.section(raw, "box", path)
        c = self.vec3(t["center"], _join(path, "center"))
        p = _join(path, "size")
        size = self.vec3(t["size"], p)
        for i, s in enumerate(size):
            if s <= 0:
                raise self.err(f"{p}[{i}]", f"degenerate box: every edge length must be > 0, "
                               f"got {_fmt(s)}")
        rot = self.vec3(t["rotate"], _join(path, "rotate")) if "rotate" in t else (0.0, 0.0, 0.0)
        return Box(path, c, size, rot, self.object_material(t, path, named), self.name(t, path))

    def cylinder(self, raw: object, path: str, named: dict[str, Material]) -> Cylinder:
        t = self.section(raw, "cylinder", path)
        a = self.vec3(t["from"], _join(path, "from"))
        b = self.vec3(t["to"], _join(path, "to"))
        if a == b:
            raise self.err(_join(path, "to"), "degenerate cylinder: from and to are the same "
                           "point (the axis has no length)")
        r = self.number(t["radius"], _join(path, "radius"))
        if r <= 0:
            raise self.err(_join(path, "radius"), f"degenerate cylinder: radius must be > 0, "
                           f"got {_fmt(r)}")
        return Cylinder(path, a, b, r, self.object_material(t, path, named), self.name(t, path))

    def mesh(self, raw: object, path: str, named: dict[str, Material]) -> Mesh:
        t = self.section(raw, "mesh", path)
        p = _join(path, "file")
        file = self.string(t["file"], p)
        pos = self.vec3(t["position"], _join(path, "position")) if "position" in t \
            else (0.0, 0.0, 0.0)
        scale = self.mesh_scale(t["scale"], _join(path, "scale")) if "scale" in t \
            else (1.0, 1.0, 1.0)
        rot = self.vec3(t["rotate"], _join(path, "rotate")) if "rotate" in t else (0.0, 0.0, 0.0)
        smooth = self.boolean(t["smooth"], _join(path, "smooth")) if "smooth" in t else False
        ds = self.boolean(t["double_sided"], _join(path, "double_sided")) \
            if "double_sided" in t else True
        mat = self.object_material(t, path, named)
        name = self.name(t, path)
        where = self.base_dir / file  # an absolute `file` stays as it is
        verts, faces = meshio.read_mesh(where, self.source, p)
        tris, dropped = meshio.world_triangles(verts, faces, pos, scale, rot, source=self.source,
                                               key=p, file=str(where))
        return Mesh(path, file, pos, scale, rot, smooth, ds, tris, dropped, mat, name)

    def mesh_scale(self, v: object, path: str) -> Vec3:
        """A mesh's `scale`: one number for every axis, or [sx, sy, sz]; each > 0."""
        if isinstance(v, list):
            s = self.vec3(v, path)
            for i, c in enumerate(s):
                if c <= 0:
                    raise self.err(f"{path}[{i}]", f"degenerate mesh: every scale factor must "
                                   f"be > 0, got {_fmt(c)}")
            return s
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.err(path, f"expected a number or [sx, sy, sz], got {_kind(v)}")
        f = self.number(v, path)
        if f <= 0:
            raise self.err(path, f"degenerate mesh: scale must be > 0, got {_fmt(f)}")
        return (f, f, f)

    def csg(self, raw: object, path: str, named: dict[str, Material]) -> Csg:
        t = self.section(raw, "csg", path)
        p = _join(path, "op")
        op = self.string(t["op"], p)
        if op not in CSG_OPS:
            hint = difflib.get_close_matches(op, CSG_OPS, n=1)
            more = f"did you mean '{hint[0]}'? " if hint else ""
            raise self.err(p, f"unknown op '{op}' ({more}one of {', '.join(CSG_OPS)})")
        a = self.string(t["a"], _join(path, "a"))
        b = self.string(t["b"], _join(path, "b"))
        has_mat = "material" in t or any(k in t for k in MATERIAL_KEYS)
        mat = self.object_material(t, path, named) if has_mat else None
        return Csg(path, op, a, b, mat, self.name(t, path))

    def check_csg(self, csgs: tuple[Csg, ...], kinds: dict[str, str]) -> None:
        """Operands exist, are solids, planes or nodes, each is used once, no
        cycles, and no tree has more leaves than the simulator takes."""
        user: dict[str, str] = {}  # operand name -> the key path that uses it
        node = {c.name: c for c in csgs if c.name is not None}
        for c in csgs:
            for side in ("a", "b"):
                n = getattr(c, side)
                p = f"{c.path}.{side}"
                if n not in kinds:
                    hint = difflib.get_close_matches(n, list(kinds), n=1)
                    more = f" (did you mean '{hint[0]}'?)" if hint else \
                        " (give the object a `name = ...` to use it here)"
                    raise self.err(p, f"unknown object name '{n}'{more}")
                if not is_operand(KIND[kinds[n]]):
                    raise self.err(p, f"'{n}' is {article(kinds[n])} ({self.names[n]}); a csg "
                                   f"operand must be {operand_text()}")
                if n == c.name:
                    raise self.err(p, f"cycle: csg node '{n}' uses itself")
                if n in user:
                    raise self.err(p, f"operand used twice: '{n}' is already used by "
                                   f"{user[n]}; an object can be an operand of one csg node "
                                   f"only (give a copy another name)")
                user[n] = p
        # With every operand used once, a cycle is a loop of nodes no root reaches:
        # walk from each node to the node using it; each node is walked once.
        by_path = {c.path: c for c in csgs}
        done: set[str] = set()
        for c in csgs:
            trail: list[str] = []
            cur = c.path
            while cur not in done:
                if cur in trail:
                    loop = trail[trail.index(cur):] + [cur]
                    raise self.err(user[by_path[trail[-1]].name or ""],
                                   f"cycle: csg nodes use each other in a loop "
                                   f"({' used by '.join(loop)})")
                trail.append(cur)
                here = by_path[cur]
                if here.name is None or here.name not in user:
                    break
                cur = user[here.name].rsplit(".", 1)[0]
            done.update(trail)
        used = set(user)
        for c in csgs:
            if c.name is not None and c.name in used:
                continue
            leaves = 0
            stack = [c.a, c.b]
            while stack:
                n = stack.pop()
                if n in node:
                    stack += [node[n].a, node[n].b]
                else:
                    leaves += 1
            if leaves > MAX_CSG_LEAVES:
                raise self.err(c.path, f"too many leaves: this csg tree has {leaves} solids "
                               f"and planes, {limit_text('csg_leaves', MAX_CSG_LEAVES)}")

    def scene(self, raw: dict[str, Any]) -> Scene:
        t = self.table(raw, "", _TOP_KEYS, ("camera",))
        self.notes: list[str] = []
        self.names: dict[str, str] = {}  # object name -> key path of its object
        render = self.render(t["render"]) if "render" in t else Render()
        camera = self.camera(t["camera"])
        background = self.background(t["background"]) if "background" in t else Background()

        named: dict[str, Material] = {}
        first: dict[str, str] = {}
        for i, m in enumerate(self.array_of_tables(t.get("material", []), "material")):
            path = f"material[{i}]"
            mt = self.section(m, "material", path)
            name = self.string(mt["name"], f"{path}.name")
            if name in named:
                raise self.err(f"{path}.name", f"duplicate material name '{name}' "
                               f"(first defined in {first[name]})")
            named[name] = self.resolve(DEFAULT_MATERIAL, self.material_keys(mt, path))
            first[name] = path
            m = named[name]
            if m.reflect + m.transparency > 1.0 + 1e-12:
                self.note(path, f"reflect + transparency is {_fmt(m.reflect + m.transparency)}"
                          f", more than 1: every object using '{name}' must lower one inline")

        def objects(key: str) -> list[Any]:
            items = self.array_of_tables(t.get(key, []), key)
            kind, limit = SECTION_LIMIT[key]
            if len(items) > limit:
                raise self.err(key, f"too many: {len(items)} given, {limit_text(kind, limit)}")
            return items

        lights = tuple(self.light(x, f"light[{i}]") for i, x in enumerate(objects("light")))
        objs: dict[str, tuple[Any, ...]] = {}
        for kind in KINDS:
            read = _READ[kind.name]
            objs[kind.name] = tuple(read(self, x, f"{kind.name}[{i}]", named)
                                    for i, x in enumerate(objects(kind.name)))
        kinds = {n: p.split("[", 1)[0] for n, p in self.names.items()}
        self.check_csg(objs["csg"], kinds)
        if not lights:
            self.note("light", "the scene has no lights: only ambient light and the "
                      "background show")
        return Scene(self.source, render, camera, background, lights, named, objs,
                     tuple(self.notes))


#: Each kind's reader: the _Validator method named after it.
_READ = {k.name: getattr(_Validator, k.name) for k in KINDS}


def validate(raw: dict[str, Any], source: str, base_dir: str | Path | None = None) -> Scene:
    """Check raw parsed tables against the scene format; return the Scene. A
    mesh's `file` is relative to `base_dir` (default: the current directory)."""
    return _Validator(source, base_dir).scene(raw)


# ----------------------------------------------------------- vector helpers


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _scaled_unit(v: Vec3) -> Vec3:
    """v divided by its largest |component| (no overflow or underflow later)."""
    m = max(abs(c) for c in v)
    return (v[0] / m, v[1] / m, v[2] / m)


def _sin_angle(a: Vec3, b: Vec3) -> float:
    """|sin| of the angle between two non-zero vectors."""
    a = _scaled_unit(a)
    b = _scaled_unit(b)
    return math.hypot(*_cross(a, b)) / (math.hypot(*a) * math.hypot(*b))


def triangle_degenerate(v0: Vec3, v1: Vec3, v2: Vec3) -> bool:
    """True when the triangle has (numerically) zero area, at any scale."""
    m = max(abs(c) for v in (v0, v1, v2) for c in v)
    if m == 0.0:
        return True
    a = tuple(c / m for c in _sub(v1, v0))
    b = tuple(c / m for c in _sub(v2, v0))
    e = tuple(c / m for c in _sub(v2, v1))
    size = max(math.hypot(*a), math.hypot(*b), math.hypot(*e))
    if size == 0.0:
        return True
    return math.hypot(*_cross(a, b)) <= AREA_EPS * size * size  # type: ignore[arg-type]
