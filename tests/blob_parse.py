"""An independent reader of the scene blob for the test_blob_*.py tests,
written from the tables in firmware/core/SCENE_BLOB.md (version 3), not
from host/scanray/blob.py, plus what those tests share: the rounding the
spec states (decode = c^2, Q16.16 / Q2.30, round to nearest with ties away
from zero), a minimal and a full scene, and the rotation R = Rz Ry Rx."""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any

from scanray.blob import compile_scene
from scanray.scene import load_text

Q16 = 65536
Q30 = 1 << 30
Q28 = 1 << 28  # tan(fov/2)

# record size and name of each tag (SCENE_BLOB.md, version 3)
REC = {1: 16, 2: 76, 3: 24, 4: 24, 5: 52, 6: 20, 7: 20, 8: 108, 9: 68, 10: 52, 11: 24, 12: 48}
NAMES = {1: "render", 2: "camera", 3: "background", 4: "light", 5: "material", 6: "sphere",
         7: "plane", 8: "triangle", 9: "box", 10: "cylinder", 11: "csg", 12: "mesh"}
MAJOR = 3
MINOR = 0
MINOR_DISPLAY = 1  # 3.1: a blob with the DISPLAY section
OPTIONAL = 0x80  # tags 0x80..0xFF: optional sections a loader that does not know skips
ORIGIN_TAG, CHECKER_TAG = 0x80, 0x81  # version 2.1's
DISPLAY_TAG = 0x82  # version 3.1's: count 1, 4 bytes, flag bits 0 adaptive, 1 progressive
#: MESHDATA: count 0, its body the bytes MESH records point into (no record size)
MESHDATA_TAG = 13
MESH_TAG = 12
#: object sections whose records carry flag bit 0 = csg operand
OPERAND_TAGS = (6, 7, 9, 10)
CSG_TAG = 11
CSG_OP = {1: "union", 2: "intersection", 3: "difference"}


def q(x: float, one: int = Q16) -> int:
    """Round x * one to nearest, ties away from zero."""
    v = abs(x) * one
    r = math.floor(v + 0.5)
    return -r if x < 0 else r


def srgb(c: str | list[float]) -> list[float]:
    if isinstance(c, str):
        return [int(c[i:i + 2], 16) / 255 for i in (1, 3, 5)]
    return list(c)


def dec(c: str | list[float]) -> list[int]:
    """Expected Q16.16 of a decoded colour."""
    return [q(x * x) for x in srgb(c)]


@dataclass
class Blob:
    version: int  # major
    minor: int
    length: int
    crc: int
    sections: dict[str, list[dict[str, Any]]]
    order: list[int]
    skipped: list[int]  # optional tags (bit 7) skipped, as a loader that does not know them
    #: ORIGIN (0x80): the translation taken off every position, raw Q16.16 scene space
    origin: tuple[int, int, int] = (0, 0, 0)
    #: CHECKER (0x81): each material's phase per axis, raw Q1.15 squares
    phases: list[tuple[int, int, int]] | None = None
    #: MESHDATA's body (None: no MESHDATA section)
    meshdata: bytes | None = None
    #: DISPLAY's flags byte (None: no DISPLAY section)
    display: int | None = None


def _vec(b: bytes, off: int) -> tuple[int, int, int]:
    return struct.unpack_from("<3i", b, off)


def parse_record(tag: int, r: bytes) -> dict[str, Any]:
    if tag == 1:
        w, h, mb, fl, sc, samples, amb, bias = struct.unpack("<HHBBbBii", r)
        return dict(width=w, height=h, max_bounces=mb, flags=fl, scale_log2=sc, samples=samples,
                    ambient=amb, bias=bias)
    if tag == 2:
        return dict(position=_vec(r, 0), look_at=_vec(r, 12), up=_vec(r, 24), f=_vec(r, 36),
                    r=_vec(r, 48), u=_vec(r, 60), tan=struct.unpack_from("<i", r, 72)[0])
    if tag == 3:
        return dict(horizon=_vec(r, 0), zenith=_vec(r, 12))
    if tag == 4:
        return dict(position=_vec(r, 0), color=_vec(r, 12))
    if tag == 5:
        kd, ks, kr, inv = struct.unpack_from("<4i", r, 24)
        shin, fl, res = struct.unpack_from("<HBB", r, 40)
        kt, ior = struct.unpack_from("<ii", r, 44)
        return dict(a=_vec(r, 0), b=_vec(r, 12), kd=kd, ks=ks, kr=kr, checker_inv=inv,
                    shininess=shin, flags=fl, reserved=res, kt=kt, ior=ior)
    if tag == 6:
        rad, mat, fl = struct.unpack_from("<iHH", r, 12)
        return dict(center=_vec(r, 0), radius=rad, material=mat, flags=fl)
    if tag == 7:
        k, mat, fl = struct.unpack_from("<iHH", r, 12)
        return dict(n=_vec(r, 0), k=k, material=mat, flags=fl)
    if tag == 8:
        brad, mat, fl, res = struct.unpack_from("<iHBB", r, 100)
        return dict(v=[_vec(r, 0), _vec(r, 12), _vec(r, 24)], n=_vec(r, 36),
                    k=struct.unpack_from("<i", r, 48)[0],
                    e=[_vec(r, 52), _vec(r, 64), _vec(r, 76)], bcenter=_vec(r, 88), bradius=brad,
                    material=mat, flags=fl, reserved=res)
    if tag == 9:
        brad, mat, fl = struct.unpack_from("<iHH", r, 60)
        return dict(center=_vec(r, 0), e=[_vec(r, 12), _vec(r, 24), _vec(r, 36)], h=_vec(r, 48),
                    bradius=brad, material=mat, flags=fl)
    if tag == 10:
        h, rad = struct.unpack_from("<ii", r, 24)
        brad, mat, fl = struct.unpack_from("<iHH", r, 44)
        return dict(a=_vec(r, 0), w=_vec(r, 12), length=h, radius=rad, bcenter=_vec(r, 32),
                    bradius=brad, material=mat, flags=fl)
    if tag == 11:
        op, res, ta, tb, ia, ib = struct.unpack_from("<BBBBHH", r, 0)
        return dict(op=op, reserved=res, a_tag=ta, b_tag=tb, a=ia, b=ib, bcenter=_vec(r, 8),
                    bradius=struct.unpack_from("<i", r, 20)[0])
    if tag == 12:
        mat, fl, shift = struct.unpack_from("<HHB", r, 12)
        nv, nf, nn, off_v, off_f, off_n, off_t = struct.unpack_from("<7I", r, 20)
        return dict(base=_vec(r, 0), material=mat, flags=fl, shift=shift, reserved=r[17:20],
                    n_verts=nv, n_faces=nf, n_nodes=nn, off_verts=off_v, off_faces=off_f,
                    off_normals=off_n, off_nodes=off_t)
    raise AssertionError(f"unknown tag {tag}")


def parse(blob: bytes) -> Blob:
    assert blob[:4] == b"SRAY"
    version, minor, length, crc = struct.unpack_from("<HHII", blob, 4)
    assert length == len(blob)
    off = 16
    sections: dict[str, list[dict[str, Any]]] = {}
    order = []
    skipped = []
    origin = (0, 0, 0)
    phases = None
    meshdata = None
    display = None
    while off < length:
        assert length - off >= 8, "truncated section header"
        tag, res, count, size = struct.unpack_from("<BBHI", blob, off)
        assert res == 0
        assert off + 8 + size <= length
        if tag == ORIGIN_TAG:
            assert count == 1 and size == 24
            origin = struct.unpack_from("<3q", blob, off + 8)
            off += 8 + size
            continue
        if tag == CHECKER_TAG:
            assert size == 6 * count
            phases = [struct.unpack_from("<3H", blob, off + 8 + 6 * i) for i in range(count)]
            off += 8 + size
            continue
        if tag == DISPLAY_TAG:
            assert display is None, "duplicate DISPLAY"
            assert count == 1 and size == 4, (count, size)
            display = blob[off + 8]
            assert display & ~3 == 0 and blob[off + 9:off + 12] == bytes(3), "reserved bits"
            off += 8 + size
            continue
        if tag == MESHDATA_TAG:
            assert meshdata is None, "duplicate MESHDATA"
            assert count == 0 and size % 4 == 0, (count, size)
            meshdata = blob[off + 8: off + 8 + size]
            order.append(tag)
            off += 8 + size
            continue
        if tag not in REC:
            assert tag & OPTIONAL, f"unknown required tag {tag}"
            skipped.append(tag)
            off += 8 + size
            continue
        assert NAMES[tag] not in sections, "duplicate tag"
        assert size == count * REC[tag]
        body = blob[off + 8: off + 8 + size]
        sections[NAMES[tag]] = [parse_record(tag, body[i * REC[tag]:(i + 1) * REC[tag]])
                                for i in range(count)]
        order.append(tag)
        off += 8 + size
    assert off == length, "sections must end exactly at length"
    # objects drawn on their own first, csg operands (flag bit 0) in one run at the end
    for tag in OPERAND_TAGS:
        flags = [r["flags"] for r in sections.get(NAMES[tag], [])]
        assert all(f & ~1 == 0 for f in flags), (NAMES[tag], "reserved flag bits")
        operand = [f & 1 for f in flags]
        assert operand == sorted(operand), (NAMES[tag], "a drawn object after an operand")
    if phases is not None:
        assert len(phases) == len(sections.get("material", [])), "a phase per material"
    # MESHDATA is there exactly when there is a mesh
    assert (meshdata is not None) == bool(sections.get("mesh")), "MESHDATA without MESH or back"
    # the minor version is 1 exactly when DISPLAY is there, and DISPLAY says something
    assert minor == (MINOR_DISPLAY if display is not None else MINOR), (minor, display)
    assert display != 0, "a DISPLAY section with no flag on"
    return Blob(version, minor, length, crc, sections, order, skipped, origin, phases, meshdata,
                display)


@dataclass
class MeshArrays:
    """A MESH record's arrays, read from MESHDATA at its offsets."""

    verts: list[tuple[int, int, int]]  # grid values q
    faces: list[tuple[int, int, int]]  # vertex indices
    normals: list[tuple[int, int, int]] | None  # Q1.15, with smooth
    #: nodes: (lo grid, hi grid, index bits 0-23, count bits 24-27, axis bits 28-29,
    #: bits 30-31)
    nodes: list[tuple[tuple[int, int, int], tuple[int, int, int], int, int, int, int]]

    def decoded(self, rec: dict[str, Any]) -> list[tuple[int, int, int]]:
        """The vertices in raw Q16.16 scene space: base + q * 2^shift."""
        b, e = rec["base"], rec["shift"]
        return [tuple(b[k] + (v[k] << e) for k in range(3)) for v in self.verts]  # type: ignore[misc]


def mesh_arrays(b: Blob, i: int) -> MeshArrays:
    """Mesh i's arrays; each offset a multiple of 4 and its array inside MESHDATA."""
    rec = b.sections["mesh"][i]
    data = b.meshdata
    assert data is not None

    def arr(off: int, count: int, size: int, fmt: str) -> list[Any]:
        assert off % 4 == 0 and off + count * size <= len(data), (off, count, size, len(data))
        return [struct.unpack_from(fmt, data, off + size * j) for j in range(count)]

    nv, nf, nn = rec["n_verts"], rec["n_faces"], rec["n_nodes"]
    verts = arr(rec["off_verts"], nv, 6, "<3H")
    faces = arr(rec["off_faces"], nf, 6, "<3H")
    normals = arr(rec["off_normals"], nv, 6, "<3h") if rec["flags"] & 4 else None
    nodes = []
    for lo0, lo1, lo2, hi0, hi1, hi2, w in arr(rec["off_nodes"], nn, 16, "<6HI"):
        nodes.append(((lo0, lo1, lo2), (hi0, hi1, hi2), w & 0xFFFFFF, (w >> 24) & 15,
                      (w >> 28) & 3, w >> 30))
    return MeshArrays(verts, faces, normals, nodes)


def compile_text(text: str, fmt: str = "toml") -> bytes:
    return compile_scene(load_text(text, "test.toml", fmt)).blob


def compiled(text: str) -> Blob:
    return parse(compile_text(text))


def unit_len(v: tuple[int, int, int]) -> float:
    return math.sqrt(sum(c * c for c in v)) / Q30


#: the smallest scene: a camera (every other section at its default)
MIN = """
[camera]
position = [0, 0, -8]
look_at = [0, 0, 0]
"""


#: a scene that sets every key of render, camera, background, light and
#: material, with spheres, planes and a triangle (test_every_field's)
FULL = """
[render]
width = 320
height = 200
max_bounces = 3
shadows = false
ambient = 0.25
bias = 0.004

[camera]
position = [1, 2, -6]
look_at = [0, 1, 0]
up = [0, 3, 0.5]
fov = 40

[background]
horizon = "#80a0c0"
zenith = [0.1, 0.2, 0.9]

[[light]]
position = [4, 6, -2]
color = "#ffe0c0"
intensity = 2.5

[[material]]
name = "floor"
checker = ["#ffffff", [0.2, 0.3, 0.4]]
checker_size = 0.5
diffuse = 0.9
specular = 0.25
shininess = 7
reflect = 0.125

[[sphere]]
center = [-1.5, 1, 0.5]
radius = 0.75
color = "#ff8000"
specular = 1.5
shininess = 100
reflect = 0.5

[[plane]]
normal = [0, 2, 0]
offset = -1
material = "floor"

[[plane]]
normal = [1, 1, 0]
point = [3, 0, 0]

[[triangle]]
vertices = [[-2, 0, 2], [2, 0, 2.5], [0, 3, 3]]
double_sided = false
diffuse = 2
"""


def _matmul(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _rx(deg: float) -> list[list[float]]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def _ry(deg: float) -> list[list[float]]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def _rz(deg: float) -> list[list[float]]:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def rotation(rx: float, ry: float, rz: float) -> list[list[float]]:
    """R = Rz(rz) Ry(ry) Rx(rx), right-handed (the Render spec)."""
    return _matmul(_rz(rz), _matmul(_ry(ry), _rx(rx)))
