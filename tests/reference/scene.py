"""Scene loading for the reference renderer, written from docs/scene-format.md.

This module deliberately shares nothing with the host package (host/scanray):
it parses TOML/JSON itself, applies the documented defaults itself and decodes
colours itself, so that a mistake in the host compiler cannot hide by being
made twice. It checks key names and types strictly (unknown keys are errors, as
the format says) so that a typo in an example scene cannot silently change the
reference picture; it does not try to replicate every range check of the host.
All numbers become Python floats / numpy float64 arrays in the user's units.

Meshes ([[mesh]], render-spec version 3) are read here too, by a small OBJ
reader of this module's own and numpy-stl for STL (never the host's meshio),
placed in world space and stored as arrays of faces; see `read_mesh_file`
and `place_mesh` for the rules and the readings they take.
"""
from __future__ import annotations

import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

# Documented defaults (docs/scene-format.md, "Sections").
RENDER_DEFAULTS = {
    "width": 240,
    "height": 240,
    "max_bounces": 1,
    "shadows": True,
    "ambient": 0.1,
    "bias": None,  # the extent E / 1000 (docs/render-spec.md, "Bias")
    "samples": 1,
    "dither": False,
    # How a device draws the picture, not what it is: the reference traces
    # every pixel (adaptive sampling approximates that) and has no panel to
    # draw passes on, so it checks their type and ignores them.
    "adaptive": False,
    "progressive": False,
}
CAMERA_DEFAULTS = {"up": [0.0, 1.0, 0.0], "fov": 60.0}
LIGHT_DEFAULTS = {"color": "#ffffff", "intensity": 1.0}
MATERIAL_DEFAULTS = {
    "color": "#cccccc",
    "diffuse": 1.0,
    "specular": 0.0,
    "shininess": 32,
    "reflect": 0.0,
    "transparency": 0.0,
    "ior": 1.5,
    "checker": None,
    "checker_size": 1.0,
}
MATERIAL_KEYS = set(MATERIAL_DEFAULTS)


class SceneError(ValueError):
    """A scene the reference cannot read; the message names the key path."""


def decode_color(value: Any, where: str) -> np.ndarray:
    """A colour C ("#rrggbb" or [r, g, b] in 0..1, sRGB-encoded) as linear RGB.

    Decoding is squaring (gamma 2.0), per the Render spec.
    """
    if isinstance(value, str):
        s = value
        if len(s) != 7 or s[0] != "#":
            raise SceneError(f"{where}: colour string must be '#rrggbb', got {value!r}")
        try:
            comps = [int(s[i : i + 2], 16) / 255.0 for i in (1, 3, 5)]
        except ValueError as exc:
            raise SceneError(f"{where}: bad hex colour {value!r}") from exc
    elif isinstance(value, list) and len(value) == 3:
        comps = [_num(v, f"{where}[{i}]") for i, v in enumerate(value)]
        for i, c in enumerate(comps):
            if not 0.0 <= c <= 1.0:
                raise SceneError(f"{where}[{i}]: colour component {c} outside 0..1")
    else:
        raise SceneError(f"{where}: colour must be '#rrggbb' or [r, g, b], got {value!r}")
    return np.array(comps, dtype=np.float64) ** 2


def _num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise SceneError(f"{where}: expected a number, got {v!r}")
    if not math.isfinite(v):
        raise SceneError(f"{where}: not finite")
    return float(v)


def _int(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise SceneError(f"{where}: expected an integer, got {v!r}")
    return int(v)


def _bool(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise SceneError(f"{where}: expected true or false, got {v!r}")
    return v


def _vec3(v: Any, where: str) -> np.ndarray:
    if not isinstance(v, list) or len(v) != 3:
        raise SceneError(f"{where}: expected [x, y, z], got {v!r}")
    return np.array([_num(c, f"{where}[{i}]") for i, c in enumerate(v)], dtype=np.float64)


def _table(doc: dict, key: str) -> dict:
    t = doc.get(key, {})
    if not isinstance(t, dict):
        raise SceneError(f"{key}: expected a table")
    return t


def _array_of_tables(doc: dict, key: str) -> list[dict]:
    a = doc.get(key, [])
    if not isinstance(a, list) or not all(isinstance(x, dict) for x in a):
        raise SceneError(f"{key}: expected an array of tables ([[{key}]])")
    return a


def _check_keys(t: dict, allowed: set[str], where: str) -> None:
    for k in t:
        if k not in allowed:
            raise SceneError(f"{where}.{k}: unknown key")


@dataclass
class Material:
    color: np.ndarray  # decoded base colour
    diffuse: float
    specular: float
    shininess: int
    reflect: float
    checker: tuple[np.ndarray, np.ndarray] | None  # decoded A, B or None
    checker_size: float
    transparency: float = 0.0
    ior: float = 1.5


@dataclass
class Light:
    position: np.ndarray
    color: np.ndarray  # decoded colour times intensity (I·Lc)


@dataclass
class Box:
    center: np.ndarray
    axes: np.ndarray  # (3, 3): row i is the axis e_i (column i of R = Rz·Ry·Rx)
    half: np.ndarray  # s/2 per axis
    material: Material
    name: str | None = None


@dataclass
class Cylinder:
    a: np.ndarray  # `from`
    b: np.ndarray  # `to`
    radius: float
    material: Material
    name: str | None = None


@dataclass
class Mesh:
    """A [[mesh]] in world space: its faces as arrays, one material for all.

    verts (F, 3, 3): the world vertices v0, v1, v2 of each kept face, in the
    file's face order after fanning (zero-area faces dropped). vnormals
    (F, 3, 3): with smooth, the unit vertex normal at each corner (the zero
    vector where the faces around a vertex cancel, R27); None without smooth.
    """
    verts: np.ndarray
    double_sided: bool
    material: Material
    vnormals: np.ndarray | None = None
    name: str | None = None
    dropped: int = 0  # faces of zero area left out


@dataclass
class Leaf:
    """A csg operand that is an object: kind 'sphere', 'box', 'cylinder' or 'plane'.

    geom: sphere (center, radius); box a Box; cylinder a Cylinder; plane (unit n, k)
    for the half-space n·p <= k. `material` is the one its surface shows inside
    the tree (already resolved by the outermost-node rule).
    """
    kind: str
    geom: Any
    material: Material
    name: str | None = None


@dataclass
class CsgNode:
    op: str  # union | intersection | difference
    a: CsgNode | Leaf
    b: CsgNode | Leaf
    material: Material | None  # set when the node itself has a material key
    name: str | None = None


@dataclass
class Scene:
    width: int
    height: int
    max_bounces: int
    shadows: bool
    ambient: float
    bias: float
    cam_pos: np.ndarray
    cam_look: np.ndarray
    cam_up: np.ndarray
    fov: float
    horizon: np.ndarray
    zenith: np.ndarray
    samples: int = 1
    dither: bool = False
    lights: list[Light] = field(default_factory=list)
    # Drawn objects (csg operands are not drawn by themselves and are not here).
    spheres: list[tuple[np.ndarray, float, Material]] = field(default_factory=list)
    planes: list[tuple[np.ndarray, float, Material]] = field(default_factory=list)  # unit n, k
    triangles: list[tuple[np.ndarray, bool, Material]] = field(default_factory=list)  # (3,3) verts
    boxes: list[Box] = field(default_factory=list)
    cylinders: list[Cylinder] = field(default_factory=list)
    csgs: list[CsgNode] = field(default_factory=list)  # roots: nodes no other node uses
    meshes: list[Mesh] = field(default_factory=list)


def _material_fields(t: dict, where: str, base: dict) -> dict:
    """Merge the material keys present in `t` over `base` (raw, undecoded values)."""
    out = dict(base)
    for k in MATERIAL_KEYS:
        if k in t:
            out[k] = t[k]
            out[k + "@"] = f"{where}.{k}"
    return out


def _make_material(raw: dict, where: str) -> Material:
    def at(k: str) -> str:
        return raw.get(k + "@", f"{where}.{k}")

    checker = raw["checker"]
    if checker is not None:
        if not isinstance(checker, list) or len(checker) != 2:
            raise SceneError(f"{at('checker')}: expected [C, C]")
        checker = (
            decode_color(checker[0], at("checker") + "[0]"),
            decode_color(checker[1], at("checker") + "[1]"),
        )
    size = _num(raw["checker_size"], at("checker_size"))
    if size <= 0:
        raise SceneError(f"{at('checker_size')}: must be > 0")
    ior = _num(raw["ior"], at("ior"))
    if not 1.0 <= ior <= 3.0:
        raise SceneError(f"{at('ior')}: must be in 1..3")
    kt = _num(raw["transparency"], at("transparency"))
    if not 0.0 <= kt <= 1.0:
        raise SceneError(f"{at('transparency')}: must be in 0..1")
    return Material(
        color=decode_color(raw["color"], at("color")),
        diffuse=_num(raw["diffuse"], at("diffuse")),
        specular=_num(raw["specular"], at("specular")),
        shininess=_int(raw["shininess"], at("shininess")),
        reflect=_num(raw["reflect"], at("reflect")),
        checker=checker,
        checker_size=size,
        transparency=kt,
        ior=ior,
    )


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """R = Rz(rz)·Ry(ry)·Rx(rx), angles in degrees, right-handed (Rx(90°): +y → +z)."""
    a, b, c = (math.radians(v) for v in (rx, ry, rz))
    mx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    my = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    mz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    return mz @ my @ mx


# -- mesh files ([[mesh]]) -----------------------------------------------------

# R26: a face is of zero area when |(v1 − v0) × (v2 − v0)| <= AREA_REL × (its
# longest edge)². Not an exact zero: three collinear file vertices give a cross
# product of rounding noise once rotated, and such a sliver would carry an
# arbitrary normal. Relative, so a scene's units do not matter.
AREA_REL = 1e-12

# An OBJ number: plain decimal or exponent notation (float() alone would also
# take "nan", "inf" and "1_0", none of which an OBJ writer means).
_OBJ_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
# A face vertex: "i", "i/t", "i//n" or "i/t/n"; only i (group 1) is used.
_OBJ_REF = re.compile(r"([+-]?[0-9]+)(?:/[+-]?[0-9]+|//[+-]?[0-9]+|/[+-]?[0-9]+/[+-]?[0-9]+)?")


def _read_obj(data: bytes, where: str, file: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and 0-based faces (m, 3) of an OBJ text.

    Only `v` and `f` lines count (file normals are ignored by the spec, so `vn`
    is skipped with every other line kind); text after `#` is a comment. A
    negative index counts back from the last vertex defined so far; a positive
    one counts from 1 and may name a vertex defined further down (R29), so
    those are checked once the whole file is read. Polygons are fanned from
    their first vertex: (v0, v1, v2), (v0, v2, v3), ...
    """
    try:
        text = data.decode("utf-8-sig")  # a leading BOM is not part of a keyword
    except UnicodeDecodeError as exc:
        raise SceneError(f"{where}: {file}: not UTF-8 text ({exc.reason})") from exc
    verts: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []
    ahead: list[tuple[int, int]] = []  # (0-based index, line) not yet defined when read
    for lineno, line in enumerate(text.split("\n"), 1):
        words = line.split("#", 1)[0].split()
        if not words:
            continue
        at = f"{where}: {file} line {lineno}"
        if words[0] == "v":
            if len(words) < 4:
                raise SceneError(f"{at}: a vertex needs three coordinates")
            xyz = []
            for w in words[1:4]:  # more numbers (w, vertex colours) are ignored
                if not _OBJ_NUMBER.fullmatch(w):
                    raise SceneError(f"{at}: bad number {w!r}")
                x = float(w)
                if not math.isfinite(x):
                    raise SceneError(f"{at}: coordinate {w!r} is not finite")
                xyz.append(x)
            verts.append((xyz[0], xyz[1], xyz[2]))
        elif words[0] == "f":
            if len(words) < 4:
                raise SceneError(f"{at}: a face needs at least three vertices")
            idx = []
            for w in words[1:]:
                m = _OBJ_REF.fullmatch(w)
                if not m:
                    raise SceneError(f"{at}: bad face vertex {w!r}")
                i = int(m.group(1))
                if i == 0:
                    raise SceneError(f"{at}: vertex index 0 (OBJ counts from 1)")
                j = len(verts) + i if i < 0 else i - 1
                if j < 0:
                    raise SceneError(f"{at}: index {i} reaches before the first vertex")
                if j >= len(verts):
                    ahead.append((j, lineno))
                idx.append(j)
            for k in range(1, len(idx) - 1):
                faces.append((idx[0], idx[k], idx[k + 1]))
    for j, lineno in ahead:
        if j >= len(verts):
            raise SceneError(f"{where}: {file} line {lineno}: index {j + 1} but the file "
                             f"has {len(verts)} vertices")
    return (np.array(verts, dtype=np.float64).reshape(-1, 3),
            np.array(faces, dtype=np.int64).reshape(-1, 3))


def _read_stl(path: Path, where: str, file: str) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a binary or ASCII STL, read by numpy-stl.

    numpy-stl tells the two apart itself. Its float32 coordinates become
    doubles; each facet has three vertices of its own (STL shares none), which
    only matters for smooth normals, and those merge by world position anyway.
    Imported here so that scenes without STL need no numpy-stl.
    """
    from stl import mesh as stl_mesh

    # numpy-stl reads a cut-off binary file silently (as fewer facets), so the
    # size is checked here: a file not starting with "solid" is binary, and a
    # binary file is exactly 84 + 50·count bytes.
    try:
        head = path.read_bytes()[:84]
        size = path.stat().st_size
    except OSError as exc:
        raise SceneError(f"{where}: {file}: cannot read ({exc.strerror})") from exc
    if not head.lstrip().lower().startswith(b"solid"):
        count = int.from_bytes(head[80:84], "little") if len(head) == 84 else -1
        if size != 84 + 50 * count:
            raise SceneError(f"{where}: {file}: a binary STL of {size} bytes is not "
                             f"84 + 50 × its facet count ({max(count, 0)})")
    try:
        m = stl_mesh.Mesh.from_file(str(path), calculate_normals=False)
    except Exception as exc:  # numpy-stl raises several kinds (ValueError, RuntimeError, ...)
        raise SceneError(f"{where}: {file}: not a readable STL file ({exc})") from exc
    tris = np.asarray(m.vectors, dtype=np.float64).reshape(-1, 3, 3)
    if not np.isfinite(tris).all():
        raise SceneError(f"{where}: {file}: a coordinate is not finite")
    return tris.reshape(-1, 3), np.arange(3 * len(tris), dtype=np.int64).reshape(-1, 3)


def read_mesh_file(path: Path, where: str) -> tuple[np.ndarray, np.ndarray]:
    """The file's vertices (n, 3) and faces (m, 3) of 0-based vertex rows.

    The extension (any case) picks the format: .obj or .stl. `where` is the
    key path of the mesh's `file`, for messages; a file without any face is
    an error like a missing one.
    """
    file = str(path)
    ext = path.suffix.lower()
    if ext not in (".obj", ".stl"):
        raise SceneError(f"{where}: {file}: mesh files are .obj or .stl")
    if not path.is_file():
        raise SceneError(f"{where}: {file}: no such mesh file")
    if ext == ".obj":
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise SceneError(f"{where}: {file}: cannot read ({exc.strerror})") from exc
        verts, faces = _read_obj(data, where, file)
    else:
        verts, faces = _read_stl(path, where, file)
    if len(faces) == 0:
        raise SceneError(f"{where}: {file}: the file has no faces")
    return verts, faces


def zero_area(tris: np.ndarray) -> np.ndarray:
    """(F,) True where a face (F, 3, 3) has zero area by the AREA_REL rule (R26).

    Each face is first divided by its largest |coordinate|: the rule is
    invariant under scaling, and this way neither the squares nor the cross
    product can overflow or underflow, whatever the scene's units.
    """
    m = np.abs(tris).max(axis=(1, 2))
    t = tris / np.where(m > 0, m, 1.0)[:, None, None]
    a, b, e = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0], t[:, 2] - t[:, 1]
    longest2 = np.maximum(np.maximum(_sq(a), _sq(b)), _sq(e))
    return np.sqrt(_sq(np.cross(a, b))) <= AREA_REL * longest2


def _sq(v: np.ndarray) -> np.ndarray:
    return v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2]


def place_mesh(verts: np.ndarray, faces: np.ndarray, position: np.ndarray, scale: np.ndarray,
               rot: np.ndarray) -> tuple[np.ndarray, int]:
    """World faces (F', 3, 3), p = position + R·(scale ⊙ p_file), zero-area faces dropped.

    Written out per column of R (R·x = x0·R[:, 0] + x1·R[:, 1] + x2·R[:, 2],
    then the position) so that an identity placement gives the file's numbers
    back exactly. Adding 0.0 turns −0.0 into +0.0: vertex merging (R27)
    compares coordinates, and the two zeros are one position.
    """
    loc = verts * scale[None, :]
    world = (loc[:, 0:1] * rot[None, :, 0] + loc[:, 1:2] * rot[None, :, 1]
             + loc[:, 2:3] * rot[None, :, 2]) + position[None, :]
    world = world + 0.0
    tris = world[faces]
    keep = ~zero_area(tris)
    return tris[keep], int(len(keep) - np.count_nonzero(keep))


def vertex_normals(tris: np.ndarray) -> np.ndarray:
    """Unit smooth normal at each corner (F, 3, 3): the normalised sum of the
    unnormalised world cross products (v1 − v0) × (v2 − v0) of the faces that use
    the vertex, vertices at exactly the same world position being one (R27).

    A vertex whose sum is the zero vector (its faces cancel) gets the zero
    vector, so it adds nothing to the mix of shading normals.
    """
    flat = tris.reshape(-1, 3)
    uniq, inv = np.unique(flat, axis=0, return_inverse=True)
    inv = inv.reshape(-1, 3)
    cr = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    acc = np.zeros((len(uniq), 3))
    for c in range(3):
        np.add.at(acc, inv[:, c], cr)
    ln = np.sqrt(_sq(acc))
    vn = np.where(ln[:, None] > 0, acc / np.where(ln > 0, ln, 1.0)[:, None], 0.0)
    return vn[inv]


def load_document(source: str | Path | dict) -> dict:
    """The raw document: a dict, or a .toml / .json file path."""
    if isinstance(source, dict):
        return source
    path = Path(source)
    data = path.read_bytes()
    if path.suffix.lower() == ".json":
        return json.loads(data.decode("utf-8"))
    return tomllib.loads(data.decode("utf-8"))


OBJECT_KINDS = ("sphere", "plane", "triangle", "box", "cylinder", "mesh")
CSG_OPS = ("union", "intersection", "difference")


def extent(scene: Scene, objects: list[tuple[str, str, dict, Any]]) -> float:
    """The spec's E: the largest side of the box around the camera position,
    the lights and the bounds of every object but planes, csg operands
    included (a box by its rotated corners, a cylinder by each end +- radius,
    a mesh by the world vertices of the faces it keeps, R30)."""
    pts = [scene.cam_pos] + [lt.position for lt in scene.lights]
    for kind, _, _, geom in objects:
        if kind == "sphere":
            pts += [geom[0] - geom[1], geom[0] + geom[1]]
        elif kind == "triangle":
            pts += list(geom[0])
        elif kind == "box":
            c, axes, half = geom
            reach = np.abs(axes).T @ half  # per world axis: sum_i |e_i,k| h_i
            pts += [c - reach, c + reach]
        elif kind == "cylinder":
            a, b, rad = geom
            pts += [a - rad, a + rad, b - rad, b + rad]
        elif kind == "mesh":
            v = geom[0].reshape(-1, 3)
            pts += [v.min(axis=0), v.max(axis=0)]
    box = np.array(pts)
    return float(np.max(box.max(axis=0) - box.min(axis=0)))


def load_scene(source: str | Path | dict, base_dir: str | Path | None = None) -> Scene:
    """Parse a scene (path to .toml/.json, or an already-parsed dict).

    A mesh's `file` is relative to the scene file's directory; a dict has no
    file, so its meshes are found relative to `base_dir` (default: the current
    directory). A `base_dir` given with a path replaces the path's directory.
    """
    doc = load_document(source)
    if base_dir is not None:
        base = Path(base_dir)
    elif isinstance(source, dict):
        base = Path.cwd()
    else:
        base = Path(source).parent
    _check_keys(
        doc,
        {"render", "camera", "background", "light", "material", *OBJECT_KINDS, "csg"},
        "<top>",
    )

    r = _table(doc, "render")
    _check_keys(r, set(RENDER_DEFAULTS), "render")
    rv = {**RENDER_DEFAULTS, **r}

    c = _table(doc, "camera")
    _check_keys(c, {"position", "look_at", "up", "fov"}, "camera")
    for req in ("position", "look_at"):
        if req not in c:
            raise SceneError(f"camera.{req}: required")
    cv = {**CAMERA_DEFAULTS, **c}

    b = _table(doc, "background")
    _check_keys(b, {"color", "horizon", "zenith"}, "background")
    black = np.zeros(3)
    if "color" in b:
        if "horizon" in b or "zenith" in b:
            raise SceneError("background: give either color or horizon/zenith, not both")
        horizon = zenith = decode_color(b["color"], "background.color")
    else:
        # Reading: a missing half of the gradient is black, like the default.
        horizon = decode_color(b["horizon"], "background.horizon") if "horizon" in b else black
        zenith = decode_color(b["zenith"], "background.zenith") if "zenith" in b else black

    _bool(rv["adaptive"], "render.adaptive")
    _bool(rv["progressive"], "render.progressive")
    samples = _int(rv["samples"], "render.samples")
    if samples not in (1, 4, 9, 16):
        raise SceneError("render.samples: must be 1, 4, 9 or 16")
    scene = Scene(
        width=_int(rv["width"], "render.width"),
        height=_int(rv["height"], "render.height"),
        max_bounces=_int(rv["max_bounces"], "render.max_bounces"),
        shadows=_bool(rv["shadows"], "render.shadows"),
        ambient=_num(rv["ambient"], "render.ambient"),
        bias=0.0 if rv["bias"] is None else _num(rv["bias"], "render.bias"),
        cam_pos=_vec3(cv["position"], "camera.position"),
        cam_look=_vec3(cv["look_at"], "camera.look_at"),
        cam_up=_vec3(cv["up"], "camera.up"),
        fov=_num(cv["fov"], "camera.fov"),
        horizon=horizon,
        zenith=zenith,
        samples=samples,
        dither=_bool(rv["dither"], "render.dither"),
    )

    for i, lt in enumerate(_array_of_tables(doc, "light")):
        w = f"light[{i}]"
        _check_keys(lt, {"position", "color", "intensity"}, w)
        if "position" not in lt:
            raise SceneError(f"{w}.position: required")
        lv = {**LIGHT_DEFAULTS, **lt}
        col = decode_color(lv["color"], f"{w}.color") * _num(lv["intensity"], f"{w}.intensity")
        scene.lights.append(Light(_vec3(lv["position"], f"{w}.position"), col))

    named: dict[str, dict] = {}
    for i, mt in enumerate(_array_of_tables(doc, "material")):
        w = f"material[{i}]"
        _check_keys(mt, MATERIAL_KEYS | {"name"}, w)
        if "name" not in mt or not isinstance(mt["name"], str):
            raise SceneError(f"{w}.name: required string")
        if mt["name"] in named:
            raise SceneError(f"{w}.name: duplicate material {mt['name']!r}")
        raw = _material_fields(mt, w, MATERIAL_DEFAULTS)
        _make_material(raw, w)  # validate now, so the error names the material
        named[mt["name"]] = raw

    def has_material(t: dict) -> bool:
        return "material" in t or any(k in t for k in MATERIAL_KEYS)

    def object_material(t: dict, w: str) -> Material:
        base = MATERIAL_DEFAULTS
        if "material" in t:
            name = t["material"]
            if not isinstance(name, str) or name not in named:
                raise SceneError(f"{w}.material: no material named {name!r}")
            base = named[name]
        return _make_material(_material_fields(t, w, base), w)

    common = {"name", "material"} | MATERIAL_KEYS

    def require(t: dict, w: str, *keys: str) -> None:
        for req in keys:
            if req not in t:
                raise SceneError(f"{w}.{req}: required")

    # Every object of every kind, in file order per kind: (kind, where, table, geometry).
    objects: list[tuple[str, str, dict, Any]] = []

    for i, st in enumerate(_array_of_tables(doc, "sphere")):
        w = f"sphere[{i}]"
        _check_keys(st, {"center", "radius"} | common, w)
        require(st, w, "center", "radius")
        rad = _num(st["radius"], f"{w}.radius")
        if rad <= 0:
            raise SceneError(f"{w}.radius: must be > 0")
        objects.append(("sphere", w, st, (_vec3(st["center"], f"{w}.center"), rad)))

    for i, pt in enumerate(_array_of_tables(doc, "plane")):
        w = f"plane[{i}]"
        _check_keys(pt, {"normal", "offset", "point"} | common, w)
        require(pt, w, "normal")
        n = _vec3(pt["normal"], f"{w}.normal")
        ln = float(np.linalg.norm(n))
        if ln == 0:
            raise SceneError(f"{w}.normal: zero vector")
        nu = n / ln
        if "point" in pt:
            if "offset" in pt:
                raise SceneError(f"{w}: give offset or point, not both")
            k = float(nu @ _vec3(pt["point"], f"{w}.point"))
        else:
            # n·p = offset with n not unit: normal and offset scale together.
            k = _num(pt.get("offset", 0.0), f"{w}.offset") / ln
        objects.append(("plane", w, pt, (nu, k)))

    for i, tt in enumerate(_array_of_tables(doc, "triangle")):
        w = f"triangle[{i}]"
        _check_keys(tt, {"vertices", "double_sided"} | common, w)
        require(tt, w, "vertices")
        vs = tt["vertices"]
        if not isinstance(vs, list) or len(vs) != 3:
            raise SceneError(f"{w}.vertices: expected three [x, y, z]")
        verts = np.array([_vec3(v, f"{w}.vertices[{j}]") for j, v in enumerate(vs)])
        ds = _bool(tt.get("double_sided", True), f"{w}.double_sided")
        objects.append(("triangle", w, tt, (verts, ds)))

    for i, bt in enumerate(_array_of_tables(doc, "box")):
        w = f"box[{i}]"
        _check_keys(bt, {"center", "size", "rotate"} | common, w)
        require(bt, w, "center", "size")
        size = _vec3(bt["size"], f"{w}.size")
        if np.any(size <= 0):
            raise SceneError(f"{w}.size: every edge length must be > 0")
        rot = _vec3(bt.get("rotate", [0.0, 0.0, 0.0]), f"{w}.rotate")
        axes = rotation(*rot).T.copy()  # rows = columns of R = e0, e1, e2
        objects.append(("box", w, bt, (_vec3(bt["center"], f"{w}.center"), axes, size / 2.0)))

    for i, ct in enumerate(_array_of_tables(doc, "cylinder")):
        w = f"cylinder[{i}]"
        _check_keys(ct, {"from", "to", "radius"} | common, w)
        require(ct, w, "from", "to", "radius")
        a = _vec3(ct["from"], f"{w}.from")
        bb = _vec3(ct["to"], f"{w}.to")
        if np.array_equal(a, bb):
            raise SceneError(f"{w}.to: the ends coincide")
        rad = _num(ct["radius"], f"{w}.radius")
        if rad <= 0:
            raise SceneError(f"{w}.radius: must be > 0")
        objects.append(("cylinder", w, ct, (a, bb, rad)))

    for i, mt in enumerate(_array_of_tables(doc, "mesh")):
        w = f"mesh[{i}]"
        _check_keys(mt, {"file", "position", "scale", "rotate", "smooth", "double_sided"}
                    | common, w)
        require(mt, w, "file")
        if not isinstance(mt["file"], str) or not mt["file"]:
            raise SceneError(f"{w}.file: expected a file name")
        pos = _vec3(mt.get("position", [0.0, 0.0, 0.0]), f"{w}.position")
        sc = mt.get("scale", 1.0)
        scale = _vec3(sc, f"{w}.scale") if isinstance(sc, list) else np.full(
            3, _num(sc, f"{w}.scale"))
        if np.any(scale <= 0):
            raise SceneError(f"{w}.scale: must be > 0")
        rot = rotation(*_vec3(mt.get("rotate", [0.0, 0.0, 0.0]), f"{w}.rotate"))
        smooth = _bool(mt.get("smooth", False), f"{w}.smooth")
        ds = _bool(mt.get("double_sided", True), f"{w}.double_sided")
        verts, faces = read_mesh_file(base / mt["file"], f"{w}.file")
        tris, dropped = place_mesh(verts, faces, pos, scale, rot)
        if len(tris) == 0:
            raise SceneError(f"{w}.file: {mt['file']}: every face has zero area")
        vn = vertex_normals(tris) if smooth else None
        objects.append(("mesh", w, mt, (tris, ds, vn, dropped)))

    csg_tables = _array_of_tables(doc, "csg")
    by_name: dict[str, tuple[str, int]] = {}  # name -> ("obj", index) | ("csg", index)
    for j, (_, w, t, _) in enumerate(objects):
        if "name" in t:
            nm = t["name"]
            if not isinstance(nm, str):
                raise SceneError(f"{w}.name: expected a string")
            if nm in by_name:
                raise SceneError(f"{w}.name: duplicate name {nm!r}")
            by_name[nm] = ("obj", j)
    for i, ct in enumerate(csg_tables):
        w = f"csg[{i}]"
        _check_keys(ct, {"op", "a", "b"} | common, w)
        require(ct, w, "op", "a", "b")
        if ct["op"] not in CSG_OPS:
            raise SceneError(f"{w}.op: must be one of {', '.join(CSG_OPS)}")
        if "name" in ct:
            nm = ct["name"]
            if not isinstance(nm, str):
                raise SceneError(f"{w}.name: expected a string")
            if nm in by_name:
                raise SceneError(f"{w}.name: duplicate name {nm!r}")
            by_name[nm] = ("csg", i)
    used: dict[tuple[str, int], str] = {}
    for i, ct in enumerate(csg_tables):
        for side in ("a", "b"):
            w = f"csg[{i}].{side}"
            ref = ct[side]
            if not isinstance(ref, str) or ref not in by_name:
                raise SceneError(f"{w}: no object or csg node named {ref!r}")
            target = by_name[ref]
            if target[0] == "obj" and objects[target[1]][0] in ("triangle", "mesh"):
                kind = objects[target[1]][0]
                raise SceneError(f"{w}: a {kind} cannot be a csg operand")
            if target in used:
                raise SceneError(f"{w}: {ref!r} is already an operand of {used[target]}")
            if target == ("csg", i):
                raise SceneError(f"{w}: a csg node cannot use itself")
            used[target] = f"csg[{i}]"

    def build(target: tuple[str, int], override: Material | None, trail: tuple[int, ...]):
        kind, idx = target
        if kind == "obj":
            okind, w, t, geom = objects[idx]
            mat = override if override is not None else object_material(t, w)
            if okind == "box":
                geom = Box(geom[0], geom[1], geom[2], mat, t.get("name"))
            elif okind == "cylinder":
                geom = Cylinder(geom[0], geom[1], geom[2], mat, t.get("name"))
            return Leaf(okind, geom, mat, t.get("name"))
        if idx in trail:
            raise SceneError(f"csg[{idx}]: the csg nodes form a cycle")
        ct = csg_tables[idx]
        w = f"csg[{idx}]"
        own = object_material(ct, w) if has_material(ct) else None
        # The outermost node that sets a material key wins, for every leaf below it.
        mat = override if override is not None else own
        sub = (*trail, idx)
        return CsgNode(ct["op"], build(by_name[ct["a"]], mat, sub),
                       build(by_name[ct["b"]], mat, sub), own, ct.get("name"))

    for i in range(len(csg_tables)):
        if ("csg", i) not in used:
            scene.csgs.append(build(("csg", i), None, ()))
    # A cycle can only hide among nodes that are all used (no root reaches them).
    for i in range(len(csg_tables)):
        if ("csg", i) in used:
            seen: set[int] = set()
            cur = i
            while cur not in seen:
                seen.add(cur)
                parent = used.get(("csg", cur))
                if parent is None:
                    break
                cur = int(parent[4:-1])
            else:
                raise SceneError(f"csg[{i}]: the csg nodes form a cycle")

    if rv["bias"] is None:
        scene.bias = extent(scene, objects) / 1000

    for j, (kind, w, t, geom) in enumerate(objects):
        if ("obj", j) in used:
            continue  # an operand is not drawn by itself
        mat = object_material(t, w)
        if kind == "sphere":
            scene.spheres.append((geom[0], geom[1], mat))
        elif kind == "plane":
            scene.planes.append((geom[0], geom[1], mat))
        elif kind == "triangle":
            scene.triangles.append((geom[0], geom[1], mat))
        elif kind == "box":
            scene.boxes.append(Box(geom[0], geom[1], geom[2], mat, t.get("name")))
        elif kind == "mesh":
            scene.meshes.append(Mesh(geom[0], geom[1], mat, geom[2], t.get("name"), geom[3]))
        else:
            scene.cylinders.append(Cylinder(geom[0], geom[1], geom[2], mat, t.get("name")))

    return scene
