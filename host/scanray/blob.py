"""Scene compiler: a validated Scene to the binary blob of SCENE_BLOB.md.

Steps, all in double precision until the last one:

1. Scale. Collect every finite coordinate (camera position and look_at,
   lights, and each object's extent: its kind's `_coords_<name>`) and pick
   the integer scale_log2 that is the largest with max|coordinate| *
   2^scale_log2 <= 16 (0 when all are 0). Multiplying by a power of two is
   exact, so a scene in millimetres and the same scene in metres x 1024
   give the same blob except for scale_log2. Every length (bias, radius,
   checker_size) scales the same way.
2. Decode colours: sRGB-encoded c becomes c^2 (gamma 2.0); a light stores
   decoded colour x intensity.
3. Resolve materials: each object's resolved material becomes one MATERIAL
   record; identical records are emitted once (dedupe), in order of first
   use (object kinds in table order, each kind's drawn objects before its
   csg operands). A csg leaf takes the material of the outermost node above
   it that sets one, else its own. Unused named materials are not emitted.
4. Lay out csg trees: nodes in post-order, tree by tree (roots in file
   order), each operand flagged and placed after its kind's drawn objects.
   Precompute what each kind's record holds (its `_Writer.<name>` says
   what), the camera basis f, r, u (Q2.30, in double from the user's
   values) and tan(fov/2) (Q4.28).
5. Quantise: Q16.16 (`fx`) and Q2.30 (`unit`) by rounding to nearest, ties
   away from zero (so mirror-symmetric scenes stay symmetric). Values that
   cannot be represented within the ranges of SCENE_BLOB.md are refused with
   the key path that caused them.
6. Meshes: each mesh's world triangles go to scene space like every other
   position (times 2^scale_log2, less the centring origin), are welded,
   quantised to the mesh's own grid and given their tree (meshpack.py);
   the arrays go to one MESHDATA section, each at a multiple of 4 bytes,
   and the MESH record points into it.
7. Write the 16-byte header and the sections in tag order; CRC-32 by zlib.

The output is deterministic: the same scene gives the same bytes.
"""

from __future__ import annotations

import math
import re
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import meshpack
from .bvh import MAX_DEPTH
from .errors import SceneError
from .extent import box_axes, choose_origin, extent, moved
from .kinds import KINDS, Kind
from .scene import (
    MAX_MATERIALS,
    PARALLEL_EPS,
    RGB,
    Box,
    Csg,
    Cylinder,
    Material,
    Mesh,
    Plane,
    Scene,
    Sphere,
    Triangle,
    Vec3,
)

MAGIC = b"SRAY"
VERSION = 3  # major; the u16 after it is the minor version
MINOR = 0  # 3.0: meshes (MESH and MESHDATA); every scene without DISPLAY is 3.0
MINOR_DISPLAY = 1  # 3.1: the optional DISPLAY section, written only when it says something
HEADER_SIZE = 16

@dataclass(frozen=True)
class Section:
    """A section of the blob that holds no drawable objects: its tag and
    record size (an object kind's are in its row of kinds.KINDS)."""

    name: str
    tag: int
    size: int
    plural: None = None  # an object kind's Scene attribute; none here


#: The sections, in tag order: the ones below, then the object kinds of
#: kinds.KINDS; firmware/core/sr_kinds.h holds the same in C
#: (tests/test_kinds_table.py checks that the two agree).
SECTIONS: tuple[Section | Kind, ...] = (
    Section("render", 1, 16),
    Section("camera", 2, 76),
    Section("background", 3, 24),
    Section("light", 4, 24),
    Section("material", 5, 52),
    *KINDS,
)
SECTION = {s.name: s for s in SECTIONS}
#: Optional sections (tag bit 7: a loader that does not know one skips it),
#: written only for a scene the compiler moved to the origin.
ORIGIN = Section("origin", 0x80, 24)
ORIGIN_MAX = 2.0 ** 62  # the loader's bound on |ORIGIN| (raw)
CHECKER = Section("checker", 0x81, 6)
#: Version 3.1: how the scene asks to be drawn (render.adaptive, .progressive),
#: written only when one is on, so every other scene stays a 3.0 blob; a
#: loader without it skips it and draws every pixel, top to bottom.
DISPLAY = Section("display", 0x82, 4)
#: The bytes the MESH records point into: count 0, the body the data itself
#: (a multiple of 4 bytes), so it has no record size (0 here); written once,
#: after the object sections, only for a scene with a mesh. Not in SECTIONS:
#: like ORIGIN and CHECKER it is no row of sr_kinds.h's SR_SECTIONS (the
#: loader gives it a slot of its own).
MESHDATA = Section("meshdata", 13, 0)

FX_ONE = 1 << 16
UNIT_ONE = 1 << 30
TARGET_COORD = 16.0  # the compiler's bound on |coordinate| in scene space
SCALE_MIN, SCALE_MAX = -64, 64
BIAS_MAX = 4.0
#: The floor under every bias, in Q16.16 steps of scene space: SR_BIAS_MIN of
#: firmware/core/sr_scene.h, which the loader applies too. Why this many:
#: docs/numerics.md, "Offsets and self-hits" (tests/c/test_selfhit.c measures it).
BIAS_MIN_RAW = 32
PHASE_ONE = 1 << 15  # a checker phase is Q1.15 squares, [0, 2)
RADIUS_MIN_RAW = FX_ONE >> 12  # 2^-12
CHECKER_INV_MAX = 32767.0
TAN_MAX = 7.99  # Q4.28 in the blob holds values below 8
TAN_ONE = 1 << 28  # tan(fov/2) is Q4.28
#: LSBs added to a triangle's bounding radius beyond the exact distance.
BOUND_SLACK_RAW = 2

RENDER_SHADOWS = 0x01
RENDER_DITHER = 0x02
DISPLAY_ADAPTIVE = 0x01  # DISPLAY's flags byte
DISPLAY_PROGRESSIVE = 0x02
MAT_CHECKER = 0x01
TRI_DOUBLE_SIDED = 0x01
OBJ_OPERAND = 0x01  # a csg operand: not drawn by itself
MESH_DOUBLE_SIDED = 0x02
MESH_SMOOTH = 0x04
#: a MESH record's counts: V <= 65535 (u16 vertex indices), F and N < 2^24
MESH_MAX_FACES = (1 << 24) - 1
#: the node word of a mesh's tree: index in bits 0-23, count 24-27, axis 28-29
NODE_COUNT_SHIFT, NODE_AXIS_SHIFT = 24, 28
CSG_OPS = {"union": 1, "intersection": 2, "difference": 3}
#: LSBs added to computed bounding radii (boxes, cylinders, csg trees).
BOUND_SLACK = 8


def rnd(x: float) -> int:
    """Round to nearest, ties away from zero."""
    return int(math.copysign(math.floor(abs(x) + 0.5), x))


def fx(x: float) -> int:
    """Q16.16 raw value of x."""
    return rnd(x * FX_ONE)


def unit(x: float) -> int:
    """Q2.30 raw value of x."""
    return rnd(x * UNIT_ONE)


def decode(c: RGB) -> RGB:
    """sRGB-encoded (gamma 2.0) to linear: c^2."""
    return (c[0] * c[0], c[1] * c[1], c[2] * c[2])


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _normalize(v: Vec3) -> Vec3:
    m = max(abs(c) for c in v)
    w = (v[0] / m, v[1] / m, v[2] / m)
    n = math.hypot(*w)
    return (w[0] / n, w[1] / n, w[2] / n)


def _scale(v: Vec3, s: float) -> Vec3:
    return (v[0] * s, v[1] * s, v[2] * s)


def _norm(v: Vec3) -> float:
    return math.hypot(*v)


Bound = tuple[Vec3, float] | None  # a bounding sphere, or None: unbounded


def _enclose(a: tuple[Vec3, float], b: tuple[Vec3, float]) -> tuple[Vec3, float]:
    """The smallest sphere holding spheres a and b."""
    (ca, ra), (cb, rb) = a, b
    d = _norm(_sub(cb, ca))
    if d + rb <= ra:
        return a
    if d + ra <= rb:
        return b
    r = (d + ra + rb) / 2
    t = (r - ra) / d
    return ((ca[0] + (cb[0] - ca[0]) * t, ca[1] + (cb[1] - ca[1]) * t,
             ca[2] + (cb[2] - ca[2]) * t), r)


@dataclass(frozen=True)
class MeshStats:
    """One mesh as compiled, for `scanray check`."""

    path: str  # mesh[0]
    file: str  # as the scene names it
    faces: int  # in the blob
    dropped: int  # faces of zero area in the file (world space)
    collapsed: int  # faces that lost their area on the fixed-point grid
    vertices: int  # after welding
    nodes: int
    depth: int  # inner nodes on the longest root-to-leaf path
    bytes: int  # its MESH record and its arrays in MESHDATA, padding included


@dataclass(frozen=True)
class Compiled:
    """The blob and what `scanray check` reports about it."""

    blob: bytes
    scale_log2: int
    n_lights: int
    n_materials: int
    #: objects of each kind (by kind name, csg operands included)
    counts: dict[str, int]
    width: int
    height: int
    max_bounces: int
    shadows: bool
    #: what the compiler changed from the scene (e.g. a default bias raised)
    notes: tuple[str, ...] = ()
    #: the bias in effect, in the scene's units, and where it came from
    bias: float = 0.0
    bias_source: str = ""
    #: what the user should change (e.g. a bias too small to honour)
    warnings: tuple[str, ...] = ()
    #: the translation the compiler subtracted from every position (0: none),
    #: and the scale the scene would have had where it stands
    origin: Vec3 = (0.0, 0.0, 0.0)
    scale_log2_unmoved: int = 0
    #: what each mesh became, in the scene's order of [[mesh]] tables
    meshes: tuple[MeshStats, ...] = ()



def plane_k(normal: Vec3, offset: float | None, point: Vec3 | None) -> float:
    """k of the plane n^.p = k in the user's units (n^ the unit normal)."""
    if point is not None:
        return _dot(_normalize(normal), point)
    assert offset is not None
    m = max(abs(c) for c in normal)
    return (offset / m) / math.hypot(*(c / m for c in normal))


Coords = list[tuple[float, str]]  # coordinates with the key path each comes from


# ---- per kind: the coordinates the scale must fit, and a csg leaf's bound


def _coords_sphere(s: Sphere) -> Coords:
    """Centre +- radius."""
    return [(abs(c) + s.radius, f"{s.path}.center" if abs(c) >= s.radius
             else f"{s.path}.radius") for c in s.center]


def _coords_plane(p: Plane) -> Coords:
    """The offset k after normalising the normal."""
    where = f"{p.path}.point" if p.point is not None else f"{p.path}.offset"
    return [(plane_k(p.normal, p.offset, p.point), where)]


def _coords_triangle(t: Triangle) -> Coords:
    """The vertices."""
    return [(c, f"{t.path}.vertices[{i}]") for i, v in enumerate(t.vertices) for c in v]


def _coords_box(b: Box) -> Coords:
    """Centre +- half the diagonal."""
    half = _norm(b.size) / 2
    return [(abs(c) + half, f"{b.path}.center" if abs(c) >= half else f"{b.path}.size")
            for c in b.center]


def _coords_cylinder(cy: Cylinder) -> Coords:
    """Both ends +- radius."""
    return [(abs(c) + cy.radius, f"{cy.path}.{key}")
            for key, end in (("from", cy.a), ("to", cy.b)) for c in end]


def _coords_csg(node: Csg) -> Coords:
    return []  # a node has no geometry of its own


def _coords_mesh(m: Mesh) -> Coords:
    """Its world vertices: the largest |coordinate| on each axis, blamed on
    `position` where that is most of it, else on `scale`."""
    v = m.triangles.reshape(-1, 3)
    big = np.abs(v).max(axis=0)
    reach = np.abs(v - np.array(m.position)).max(axis=0)
    return [(float(big[k]), f"{m.path}.position" if abs(m.position[k]) >= reach[k]
             else f"{m.path}.scale") for k in range(3)]


def _bound_sphere(s: Sphere, k: float) -> Bound:
    return (_scale(s.center, k), s.radius * k)


def _bound_plane(p: Plane, k: float) -> Bound:
    return None  # a half-space


def _bound_box(b: Box, k: float) -> Bound:
    return (_scale(b.center, k), _norm(b.size) * k / 2)


def _bound_cylinder(c: Cylinder, k: float) -> Bound:
    mid = _scale((c.a[0] + c.b[0], c.a[1] + c.b[1], c.a[2] + c.b[2]), k / 2)
    return (mid, (_norm(_sub(c.b, c.a)) / 2 + c.radius) * k)


def _per_kind(prefix: str, kinds: tuple[Kind, ...]) -> dict[str, Callable[..., Any]]:
    """The function `prefix + name` of this module for each kind."""
    return {k.name: globals()[prefix + k.name] for k in kinds}


_COORDS = _per_kind("_coords_", KINDS)
_BOUND = _per_kind("_bound_", tuple(k for k in KINDS if k.leaf))


def coordinates(scene: Scene) -> Coords:
    """Every finite coordinate the scale must fit, with the key path it comes from."""
    out: Coords = []
    cam = scene.camera
    out += [(c, "camera.position") for c in cam.position]
    out += [(c, "camera.look_at") for c in cam.look_at]
    for light in scene.lights:
        out += [(c, f"{light.path}.position") for c in light.position]
    for kind in KINDS:
        for o in scene.objects[kind.name]:
            out += _COORDS[kind.name](o)
    return out


def choose_scale(scene: Scene) -> int:
    """The largest integer s with max|coordinate| * 2^s <= 16 (0 if all are 0)."""
    coords = coordinates(scene)
    big, where = max(((abs(c), p) for c, p in coords), default=(0.0, ""))
    if big == 0.0:
        return 0
    # frexp: big = m * 2^e, 0.5 <= m < 1; 16 = 2^4. Start near, then adjust exactly.
    _, e = math.frexp(big)
    s = 4 - e
    while big * 2.0 ** (s + 1) <= TARGET_COORD:
        s += 1
    while big * 2.0 ** s > TARGET_COORD:
        s -= 1
    if s < SCALE_MIN:
        raise scene.error(where, f"out of range: coordinate {big:g} is too large to represent "
                          f"(the scene must fit in +-{TARGET_COORD:g} x 2^{-SCALE_MIN} units)")
    return min(s, SCALE_MAX)


@dataclass(frozen=True)
class Bias:
    """render.bias as compiled: the raw Q16.16 value, what it is in the scene's
    units, where it came from, and a warning when the scene asked for less."""

    raw: int
    value: float
    source: str
    warning: str | None = None


def resolve_bias(scene: Scene, e: float, k: float, s: int) -> Bias:
    """The spec's bias (render.bias, else E/1000 with E the extent) at scale
    k = 2^s, raised to BIAS_MIN_RAW steps where it is below that floor."""
    given = scene.render.bias
    want = given if given is not None else e / 1000
    src = "render.bias" if given is not None else f"1/1000 of the scene's extent {e:.4g}"
    if want * k > BIAS_MAX:
        assert given is not None  # E/1000 <= 32/1000 in scene space
        raise scene.error("render.bias", f"out of range: {given:g} is {given * k:.3g} in scene "
                          f"space (scale 2^{s}), more than {BIAS_MAX:g}; lower render.bias to "
                          f"suit the scene's size")
    raw = fx(want * k)
    if raw >= BIAS_MIN_RAW:
        return Bias(raw, raw / FX_ONE / k, src)
    floor = BIAS_MIN_RAW / FX_ONE / k
    why = (f"below the {floor:.3g} ({BIAS_MIN_RAW} fixed-point steps at this scene's scale, "
           f"2^{s}) that keeps rays off the surface they leave")
    if given is not None:
        return Bias(BIAS_MIN_RAW, floor, f"render.bias {given:g}, raised to the floor",
                    f"render.bias: {given:g} is {why}; the renderer uses {floor:.3g}")
    return Bias(BIAS_MIN_RAW, floor, f"{src} is {e / 1000:.3g}, {why}: the floor")


class _Writer:
    def __init__(self, scene: Scene) -> None:
        self.e = extent(scene)
        # Move the scene to the origin when that makes the step at least 4
        # times finer (a scene whose box holds the origin gains at most 2x:
        # it stays as written).
        s0 = self.s_unmoved = choose_scale(scene)
        t = choose_origin(scene)
        #: ORIGIN's record: T as raw Q16.16 scene space, within +-2^62 (SCENE_BLOB.md)
        self.origin_raw: tuple[int, ...] | None = None
        there = moved(scene, t) if t != (0.0, 0.0, 0.0) else None
        s1 = choose_scale(there) if there is not None else s0
        if there is not None and s1 >= s0 + 2:
            raw = [c * 2.0 ** (s1 + 16) for c in t]  # whole: T is on a power-of-two grid
            if any(abs(r) >= ORIGIN_MAX for r in raw):
                far = max(abs(c) for c in t)
                raise scene.error("camera.position", f"out of range: the scene lies {far:.3g} "
                                  f"units from the origin, farther than the blob can move it "
                                  f"back ({ORIGIN_MAX / 2.0 ** (s1 + 16):.3g} units at this "
                                  f"scene's size); subtract a common offset from its "
                                  f"coordinates")
            if all(r.is_integer() for r in raw):
                scene, s0 = there, s1
                self.origin_raw = tuple(int(r) for r in raw)
        self.origin = t if self.origin_raw is not None else (0.0, 0.0, 0.0)
        self.scene = scene
        self.s = s0
        self.k = 2.0 ** self.s  # user units -> scene space
        self.materials: list[bytes] = []
        self.phases: list[bytes] = []  # each material's checker phase (CHECKER)
        self.material_index: dict[bytes, int] = {}
        self.notes: list[str] = []
        self.bias = resolve_bias(scene, self.e, self.k, self.s)
        self.meshdata = bytearray()  # MESHDATA's body
        self.mesh_stats: dict[str, MeshStats] = {}  # by key path

    def err(self, path: str, reason: str) -> SceneError:
        return self.scene.error(path, reason)

    def pos(self, v: Vec3) -> list[int]:
        return [fx(c * self.k) for c in v]

    # ---- records

    def render(self) -> bytes:
        r = self.scene.render
        flags = (RENDER_SHADOWS if r.shadows else 0) | (RENDER_DITHER if r.dither else 0)
        return struct.pack("<HHBBbBii", r.width, r.height, r.max_bounces, flags, self.s,
                           r.samples, fx(r.ambient), self.bias.raw)

    def camera(self) -> bytes:
        c = self.scene.camera
        pos = self.pos(c.position)
        look = self.pos(c.look_at)
        if pos == look:
            raise self.err("camera.look_at", "degenerate camera: look_at and position are "
                           "equal at the fixed-point scale (the camera is at its target)")
        # The basis is computed here in double from the user's values (not from the
        # quantised points): near the horizon t = (k - o.n)/(d.n) magnifies any
        # direction error. Directions do not depend on the scale.
        up = _normalize(c.up)
        fd = _normalize(_sub(c.look_at, c.position))
        rc = _cross(fd, up)
        if math.hypot(*rc) < PARALLEL_EPS:
            raise self.err("camera.up", "degenerate camera: up is parallel to the view "
                           "direction (look_at - position)")
        rd = _normalize(rc)
        ud = _cross(rd, fd)
        t = math.tan(math.radians(c.fov) / 2)
        tq = rnd(t * TAN_ONE)
        if tq < 1:
            raise self.err("camera.fov", f"out of range: {c.fov:g} degrees is too small "
                           f"(tan(fov/2) rounds to 0 in Q4.28)")
        if t > TAN_MAX:
            raise self.err("camera.fov", f"out of range: tan(fov/2) = {t:g} > {TAN_MAX:g}")
        return struct.pack("<3i3i3i3i3i3ii", *pos, *look, *(unit(x) for x in up),
                           *(unit(x) for x in fd), *(unit(x) for x in rd),
                           *(unit(x) for x in ud), tq)

    def background(self) -> bytes:
        b = self.scene.background
        return struct.pack("<3i3i", *(fx(x) for x in decode(b.horizon)),
                           *(fx(x) for x in decode(b.zenith)))

    def light(self, i: int) -> bytes:
        light = self.scene.lights[i]
        col = [fx(x * light.intensity) for x in decode(light.color)]
        return struct.pack("<3i3i", *self.pos(light.position), *col)

    def material(self, m: Material, obj_path: str) -> int:
        """Index of m's record, adding it if new."""
        if m.checker is not None:
            a, b = (decode(c) for c in m.checker)
            size = m.checker_size * self.k
            inv = 1.0 / size
            where = m.paths.get("checker_size") or m.paths.get("checker", obj_path)
            if inv > CHECKER_INV_MAX:
                dflt = "" if "checker_size" in m.paths else " (the default)"
                raise self.err(where, f"out of range: checker_size {m.checker_size:g}{dflt} is "
                               f"{size:.3g} in scene space (scale 2^{self.s}); 1/checker_size "
                               f"must be <= {CHECKER_INV_MAX:g}; use larger squares")
            # A square larger than 65536 scene units is one colour per sign of the
            # coordinate anyway (|p| <= 64), so the smallest raw step gives the same image.
            inv_raw = max(1, fx(inv))
            flags = MAT_CHECKER
            # the squares are counted from the user's origin: floor(p / size)
            # at p = p_moved + T is floor(p_moved / size + T / size), and only
            # its parity counts (docs/numerics.md, "Moving the scene")
            phase = struct.pack("<3H", *(rnd((c / m.checker_size) % 2.0 * PHASE_ONE)
                                         % (2 * PHASE_ONE) for c in self.origin))
        else:
            a, b = decode(m.color), (0.0, 0.0, 0.0)
            inv_raw = 0
            flags = 0
            phase = bytes(6)
        kr = fx(m.reflect)
        kt = min(fx(m.transparency), FX_ONE - kr)  # kr + kt <= 1 after rounding too
        rec = struct.pack("<3i3iiiiiHBBii", *(fx(x) for x in a), *(fx(x) for x in b),
                          fx(m.diffuse), fx(m.specular), kr, inv_raw, m.shininess,
                          flags, 0, kt, fx(m.ior))
        idx = self.material_index.get(rec + phase)
        if idx is None:
            if len(self.materials) >= MAX_MATERIALS:
                raise self.err(obj_path, f"too many materials: this object needs material "
                               f"number {MAX_MATERIALS + 1} after expanding inline overrides, "
                               f"at most {MAX_MATERIALS} (SR_MAX_MATERIALS)")
            idx = len(self.materials)
            self.materials.append(rec)
            self.phases.append(phase)
            self.material_index[rec + phase] = idx
        return idx

    def sphere(self, sp: Sphere) -> bytes:
        r = fx(sp.radius * self.k)
        if r < RADIUS_MIN_RAW:
            raise self.err(f"{sp.path}.radius", f"out of range: radius {sp.radius:g} is "
                           f"{sp.radius * self.k:.3g} in scene space (scale 2^{self.s}), below "
                           f"2^-12; the sphere is too small next to the rest of the scene")
        m = self.material(self.leaf_material(sp), sp.path)
        return struct.pack("<3iiHH", *self.pos(sp.center), r, m, self.flags(sp))

    def plane(self, p: Plane) -> bytes:
        """The unit normal and k."""
        n = _normalize(p.normal)
        k = plane_k(p.normal, p.offset, p.point) * self.k
        m = self.material(self.leaf_material(p), p.path)
        return struct.pack("<3iiHH", *(unit(x) for x in n), fx(k), m, self.flags(p))

    def box(self, b: Box) -> bytes:
        """The axes (the columns of Rz Ry Rx), half sizes and a bounding sphere."""
        h = [fx(c * self.k / 2) for c in b.size]
        if min(h) < 1:
            raise self.err(f"{b.path}.size", f"out of range: size {list(b.size)} is below one "
                           f"Q16.16 step in scene space (scale 2^{self.s}); the box is too "
                           f"small next to the rest of the scene")
        axes = box_axes(b.rotate)
        brad = math.ceil(math.sqrt(sum(x * x for x in h))) + BOUND_SLACK
        m = self.material(self.leaf_material(b), b.path)
        return struct.pack("<3i9i3iiHH", *self.pos(b.center),
                           *(unit(x) for e in axes for x in e), *h, brad, m, self.flags(b))

    def cylinder(self, c: Cylinder) -> bytes:
        """The unit axis, length and a bounding sphere."""
        a = self.pos(c.a)
        axis = _sub(c.b, c.a)
        w = _normalize(axis)
        h = fx(_norm(axis) * self.k)
        r = fx(c.radius * self.k)
        if h < 1:
            raise self.err(f"{c.path}.to", f"degenerate cylinder: from and to coincide at "
                           f"the fixed-point scale (scale 2^{self.s})")
        if r < RADIUS_MIN_RAW:
            raise self.err(f"{c.path}.radius", f"out of range: radius {c.radius:g} is "
                           f"{c.radius * self.k:.3g} in scene space (scale 2^{self.s}), below "
                           f"2^-12; the cylinder is too thin next to the rest of the scene")
        wq = [unit(x) for x in w]
        bc = [a[j] + rnd(h * wq[j] / UNIT_ONE / 2) for j in range(3)]
        brad = math.ceil(h / 2 + r) + BOUND_SLACK
        m = self.material(self.leaf_material(c), c.path)
        return struct.pack("<3i3iii3iiHH", *a, *wq, h, r, *bc, brad, m, self.flags(c))

    def triangle(self, t: object) -> bytes:
        """Normal, k and edge normals from the quantised vertices (so the blob
        is self-consistent), and a bounding sphere: the centroid and the
        largest distance to a quantised vertex, rounded up by 2 LSB."""
        assert isinstance(t, Triangle)
        raw = [self.pos(v) for v in t.vertices]
        v = [tuple(c / FX_ONE for c in r) for r in raw]
        v0, v1, v2 = v  # type: ignore[misc]
        c = _cross(_sub(v1, v0), _sub(v2, v0))
        if c == (0.0, 0.0, 0.0):
            raise self.err(f"{t.path}.vertices", "degenerate triangle: zero area at the "
                           f"fixed-point scale (scale 2^{self.s}); the triangle is too small "
                           "next to the rest of the scene")
        n = _normalize(c)
        k = _dot(n, v0)
        e = [_cross(n, _sub(v1, v0)), _cross(n, _sub(v2, v1)), _cross(n, _sub(v0, v2))]
        if any(max(abs(fx(x)) for x in ei) == 0 for ei in e):
            raise self.err(f"{t.path}.vertices", "degenerate triangle: an edge vanishes at "
                           f"the fixed-point scale (scale 2^{self.s})")
        cen = [rnd(sum(r[j] for r in raw) / 3) for j in range(3)]
        dist = max(math.sqrt(sum((r[j] - cen[j]) ** 2 for j in range(3))) for r in raw)
        brad = math.ceil(dist) + BOUND_SLACK_RAW
        m = self.material(t.material, t.path)
        flags = TRI_DOUBLE_SIDED if t.double_sided else 0
        return struct.pack("<9i3ii9i3iiHBB", *raw[0], *raw[1], *raw[2],
                           *(unit(x) for x in n), fx(k),
                           *(fx(x) for ei in e for x in ei),
                           *cen, brad, m, flags, 0)

    def mesh(self, m: object) -> bytes:
        """The mesh packed on its grid (meshpack.py), its arrays appended to
        MESHDATA, and its MESH record pointing at them."""
        assert isinstance(m, Mesh)
        p = f"{m.path}.file"
        try:
            pk = meshpack.pack(m.triangles * self.k, m.smooth)
        except meshpack.PackError as e:
            raise self.err(p, self.pack_error(m, e)) from None
        faces = len(pk.faces)
        if faces > MESH_MAX_FACES:
            raise self.err(p, f"{m.file}: too many faces: {faces:,}, at most "
                           f"{MESH_MAX_FACES:,} in one mesh")
        b = pk.bvh
        depth = b.depth() - 1
        assert depth <= MAX_DEPTH, (m.path, depth)  # bvh.build keeps to it
        start = len(self.meshdata)
        off_v = self.put(pk.q.astype("<u2"))
        off_f = self.put(pk.faces.astype("<u2"))
        off_n = self.put(pk.normals.astype("<i2")) if pk.normals is not None else 0
        nodes = np.zeros(b.nodes, dtype=[("lo", "<u2", 3), ("hi", "<u2", 3), ("w", "<u4")])
        nodes["lo"] = pk.node_lo
        nodes["hi"] = pk.node_hi
        leaf = b.count > 0
        index = np.where(leaf, b.first, b.right)
        assert np.all(index >= 0) and np.all(b.count <= 15)
        nodes["w"] = (index.astype(np.uint32) | (b.count.astype(np.uint32) << NODE_COUNT_SHIFT)
                      | (b.axis.astype(np.uint32) << NODE_AXIS_SHIFT))
        off_t = self.put(nodes)
        mat = self.material(m.material, m.path)
        flags = (MESH_DOUBLE_SIDED if m.double_sided else 0) | (MESH_SMOOTH if m.smooth else 0)
        rec = struct.pack("<3iHHB3xIIIIIII", *pk.base, mat, flags, pk.shift, len(pk.q), faces,
                          b.nodes, off_v, off_f, off_n, off_t)
        self.mesh_stats[m.path] = MeshStats(
            m.path, m.file, faces, m.dropped, pk.dropped, len(pk.q), b.nodes, depth,
            len(rec) + len(self.meshdata) - start)
        return rec

    def put(self, arr: np.ndarray) -> int:
        """Append arr's bytes (already little-endian) to MESHDATA, padded to a
        multiple of 4; its offset from MESHDATA's start."""
        off = len(self.meshdata)
        self.meshdata += arr.tobytes()
        self.meshdata += bytes(-len(self.meshdata) % 4)
        return off

    def pack_error(self, m: Mesh, e: meshpack.PackError) -> str:
        if e.what == "vertices":
            return (f"{m.file}: too many vertices: {e.count:,} after welding (vertices at "
                    f"the same place on the fixed-point grid are one), at most "
                    f"{meshpack.MAX_VERTICES:,} in one mesh; simplify the model or split it "
                    f"into several [[mesh]] tables")
        if e.what == "collapsed":
            return (f"{m.file}: every face has zero area once its vertices are on the "
                    f"fixed-point grid (scale 2^{self.s}); the mesh is too small next to the "
                    f"rest of the scene")
        return (f"{m.file}: too many tree nodes: {e.count:,}, at most "
                f"{meshpack.MAX_NODES:,} in one mesh")

    # ---- csg trees

    def plan_csg(self) -> None:
        """Order every kind's objects (drawn first, csg operands last), lay the
        csg nodes out in post-order tree by tree, and resolve each leaf's
        material (the outermost node on the way down that sets one)."""
        sc = self.scene
        by_name: dict[str, tuple[str, object]] = {}
        for kind in KINDS:
            for o in sc.objects[kind.name]:
                name = getattr(o, "name", None)
                if name is not None:
                    by_name[name] = (kind.name, o)
        used = {n.a for n in sc.csgs} | {n.b for n in sc.csgs}
        self.operand_ids = {id(by_name[n][1]) for n in used if n in by_name}
        self.leaf_mat: dict[int, Material] = {}
        self.csg_order: list[Csg] = []
        roots = [n for n in sc.csgs if n.name is None or n.name not in used]

        def visit(node: Csg, override: Material | None) -> None:
            inner = override if override is not None else node.material
            for operand in (node.a, node.b):
                kind, obj = by_name[operand]
                if kind == "csg":
                    assert isinstance(obj, Csg)
                    visit(obj, inner)
                elif inner is not None:
                    self.leaf_mat[id(obj)] = inner
            self.csg_order.append(node)

        for root in roots:
            visit(root, None)
        self.by_name = by_name
        self.ordered: dict[str, list[object]] = {}
        self.index: dict[int, int] = {}
        for kind in KINDS:
            objs = list(sc.objects[kind.name])
            if kind.name == "csg":
                objs = list(self.csg_order)
            else:
                objs = ([o for o in objs if id(o) not in self.operand_ids] +
                        [o for o in objs if id(o) in self.operand_ids])
            self.ordered[kind.name] = objs
            for i, o in enumerate(objs):
                self.index[id(o)] = i

    def flags(self, obj: object) -> int:
        return OBJ_OPERAND if id(obj) in self.operand_ids else 0

    def leaf_material(self, obj: Any) -> Material:
        return self.leaf_mat.get(id(obj), obj.material)

    def bound(self, kind: str, obj: object) -> Bound:
        """A bounding sphere (scene space) of a csg operand, None if unbounded."""
        if kind != "csg":
            return _BOUND[kind](obj, self.k)
        assert isinstance(obj, Csg)
        a = self.bound(*self.by_name[obj.a])
        b = self.bound(*self.by_name[obj.b])
        if obj.op == "union":
            return None if a is None or b is None else _enclose(a, b)
        if obj.op == "intersection":
            if a is None or b is None:
                return a if b is None else b
            return a if a[1] <= b[1] else b
        return a

    def csg(self, node: object) -> bytes:
        """The operands' tags and indices and the tree's bounding sphere
        (radius 0: unbounded, a half-space in a union)."""
        assert isinstance(node, Csg)
        ops = []
        for operand in (node.a, node.b):
            kind, obj = self.by_name[operand]
            ops.append((SECTION[kind].tag, self.index[id(obj)]))
        bnd = self.bound("csg", node)
        if bnd is None:
            cen, rad = [0, 0, 0], 0
        else:
            cen = [fx(c) for c in bnd[0]]
            rad = math.ceil(bnd[1] * FX_ONE) + BOUND_SLACK
        return struct.pack("<BBBBHH3ii", CSG_OPS[node.op], 0, ops[0][0], ops[1][0], ops[0][1],
                           ops[1][1], *cen, rad)

    # ---- assembly

    def build(self) -> bytes:
        sc = self.scene
        self.plan_csg()
        recs: dict[str, list[bytes]] = {
            "render": [self.render()],
            "camera": [self.camera()],
            "background": [self.background()],
            "light": [self.light(i) for i in range(len(sc.lights))],
        }
        # Objects first: they fill self.materials; MATERIAL still goes in tag order.
        for kind in KINDS:
            write = _RECORD[kind.name]
            recs[kind.name] = [write(self, o) for o in self.ordered[kind.name]]
        recs["material"] = self.materials
        sections: list[Section | Kind] = list(SECTIONS)
        if self.meshdata:
            sections.append(MESHDATA)  # after the object sections, in tag order
        if self.origin_raw is not None:
            recs["origin"] = [struct.pack("<3q", *self.origin_raw)]
            sections.append(ORIGIN)
            if any(p != bytes(6) for p in self.phases):
                recs["checker"] = self.phases
                sections.append(CHECKER)
        r = sc.render
        display = (DISPLAY_ADAPTIVE if r.adaptive else 0) | \
            (DISPLAY_PROGRESSIVE if r.progressive else 0)
        if display:
            recs["display"] = [struct.pack("<B3x", display)]
            sections.append(DISPLAY)
        body = bytearray()
        for sec in sections:
            if sec is MESHDATA:
                assert len(self.meshdata) % 4 == 0
                body += struct.pack("<BBHI", sec.tag, 0, 0, len(self.meshdata))
                body += self.meshdata
                continue
            rs = recs[sec.name]
            if not rs:
                continue
            assert all(len(r) == sec.size for r in rs), sec.name
            body += struct.pack("<BBHI", sec.tag, 0, len(rs), sec.size * len(rs))
            for r in rs:
                body += r
        length = HEADER_SIZE + len(body)
        minor = MINOR_DISPLAY if display else MINOR
        header = MAGIC + struct.pack("<HHII", VERSION, minor, length, zlib.crc32(body))
        return bytes(header + body)


#: Each kind's record writer: the _Writer method named after it.
_RECORD = {k.name: getattr(_Writer, k.name) for k in KINDS}


def compile_scene(scene: Scene) -> Compiled:
    """Compile a validated scene; raises SceneError for what cannot be represented."""
    w = _Writer(scene)
    blob = w.build()
    r = scene.render
    counts = {k.name: len(scene.objects[k.name]) for k in KINDS}
    meshes = tuple(w.mesh_stats[m.path] for m in scene.objects["mesh"])
    return Compiled(blob, w.s, len(scene.lights), len(w.materials), counts, r.width, r.height,
                    r.max_bounces, r.shadows, tuple(w.notes), w.bias.value, w.bias.source,
                    (w.bias.warning,) if w.bias.warning else (), w.origin, w.s_unmoved, meshes)


def camera_look_at(blob: bytes) -> Vec3 | None:
    """The camera's look_at of a compiled blob in the scene's own units (what
    the TOML said, to the blob's Q16.16 step), or None when the blob has no
    RENDER and CAMERA sections to read it from."""
    found: dict[int, bytes] = {}
    pos = HEADER_SIZE
    while pos + 8 <= len(blob):
        tag, _, _, size = struct.unpack_from("<BBHI", blob, pos)
        found.setdefault(tag, blob[pos + 8:pos + 8 + size])
        pos += 8 + size
    render, camera = found.get(SECTION["render"].tag), found.get(SECTION["camera"].tag)
    if render is None or camera is None or len(render) < 8 or len(camera) < 24:
        return None
    scale = struct.unpack_from("<b", render, 6)[0]
    origin = found.get(ORIGIN.tag, b"")
    shift = struct.unpack_from("<3q", origin) if len(origin) >= 24 else (0, 0, 0)
    look = struct.unpack_from("<3i", camera, 12)
    x, y, z = ((v + t) / (FX_ONE * 2.0 ** scale) for v, t in zip(look, shift, strict=True))
    return (x, y, z)


_C_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def is_c_identifier(name: str) -> bool:
    return bool(_C_IDENT.fullmatch(name))


def c_array(blob: bytes, name: str, source: str = "") -> str:
    """C source defining `const uint8_t NAME[]` and `const uint32_t NAME_len`."""
    if not is_c_identifier(name):
        raise ValueError(f"not a C identifier: {name!r}")
    lines = [
        f"/* Scene blob{' compiled from ' + source if source else ''} by the scanray host "
        "tool. Generated: do not edit. */",
        "#include <stdint.h>",
        "",
        f"const uint8_t {name}[] = {{",
    ]
    for i in range(0, len(blob), 12):
        lines.append("    " + " ".join(f"0x{b:02x}," for b in blob[i:i + 12]))
    lines += ["};", f"const uint32_t {name}_len = {len(blob)}u;", ""]
    return "\n".join(lines)
