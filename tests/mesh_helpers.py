"""What the [[mesh]] scene and blob tests share: small models (a tetrahedron,
a cube), generated ones (an icosphere, a torus, a wavy open sheet, the knot
of tools/gen_models.py), writers of OBJ and binary STL files, and scenes
that place them.

Every model is written by the test that uses it, into its tmp_path; nothing
here reads scanray's own mesh code.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path

Vec = Sequence[float]

#: a tetrahedron, each face counter-clockwise seen from outside
TETRA_V = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
TETRA_F = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]

#: the cube [-1, 1]^3 as twelve triangles, counter-clockwise seen from outside
CUBE_V = [[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)]
CUBE_F = [
    [0, 1, 3], [0, 3, 2],  # x = -1
    [4, 6, 7], [4, 7, 5],  # x = +1
    [0, 4, 5], [0, 5, 1],  # y = -1
    [2, 3, 7], [2, 7, 6],  # y = +1
    [0, 2, 6], [0, 6, 4],  # z = -1
    [1, 5, 7], [1, 7, 3],  # z = +1
]

#: a camera and a light, the head of every mesh scene here
HEAD = """[camera]
position = [0, 1, -6]
look_at = [0, 0.5, 0]

[[light]]
position = [3, 5, -4]
"""


def obj_text(verts: Sequence[Vec], faces: Sequence[Sequence[int]]) -> str:
    """OBJ text: `v` lines, then `f` lines counting from 1."""
    return ("".join(f"v {v[0]!r} {v[1]!r} {v[2]!r}\n" for v in verts)
            + "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in faces))


def write_obj(path: Path, verts: Sequence[Vec], faces: Sequence[Sequence[int]]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(obj_text(verts, faces))
    return path


def binary_stl(facets: Sequence[Sequence[Vec]], count: int | None = None) -> bytes:
    """Binary STL bytes: an 80-byte header, the facet count (`count` if given,
    which may disagree with the facets) and 50 bytes a facet."""
    out = b"written by a scanray test".ljust(80, b" ")
    out += struct.pack("<I", len(facets) if count is None else count)
    for f in facets:
        out += struct.pack("<12fH", 0.0, 0.0, 1.0, *(c for v in f for c in v), 0)
    return out


def facets(verts: Sequence[Vec], faces: Sequence[Sequence[int]]) -> list[list[Vec]]:
    return [[verts[i] for i in f] for f in faces]


def mesh_table(file: str, **keys: str) -> str:
    """A [[mesh]] table: `file`, then each key = its TOML text as given."""
    return f'\n[[mesh]]\nfile = "{file}"\n' + "".join(f"{k} = {v}\n" for k, v in keys.items())


def write_scene(tmp_path: Path, body: str, name: str = "scene.toml") -> Path:
    """HEAD + body as a scene file in tmp_path."""
    p = tmp_path / name
    p.write_text(HEAD + body)
    return p


# ---- generated models (numpy): for the accuracy and fuzz tests


def icosphere(level: int) -> tuple[list[list[float]], list[list[int]]]:
    """The unit icosphere: the icosahedron, each face cut in four `level`
    times, every new vertex pushed out to the sphere; 20·4^level faces, each
    counter-clockwise seen from outside."""
    import numpy as np

    g = (1 + 5**0.5) / 2
    v = [np.array(p, float) / np.linalg.norm(p) for p in
         [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g), (0, -1, -g),
          (0, 1, -g), (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    def middle(a: int, b: int, mid: dict[tuple[int, int], int]) -> int:
        k = (min(a, b), max(a, b))
        if k not in mid:  # an edge's midpoint is made once, shared by its two faces
            p = v[a] + v[b]
            v.append(p / np.linalg.norm(p))
            mid[k] = len(v) - 1
        return mid[k]

    for _ in range(level):
        mid: dict[tuple[int, int], int] = {}
        nf = []
        for a, b, c in f:
            ab, bc, ca = middle(a, b, mid), middle(b, c, mid), middle(c, a, mid)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return [p.tolist() for p in v], [list(t) for t in f]


def torus(major: float, minor: float, nu: int, nv: int) -> tuple[list[list[float]],
                                                                  list[list[int]]]:
    """A torus about the y axis, nu steps around it and nv around the tube:
    2·nu·nv faces, counter-clockwise seen from outside."""
    import math

    verts = []
    for i in range(nu):
        u = 2 * math.pi * i / nu
        for j in range(nv):
            w = 2 * math.pi * j / nv
            r = major + minor * math.cos(w)
            verts.append([r * math.cos(u), minor * math.sin(w), -r * math.sin(u)])
    faces = []
    for i in range(nu):
        i2 = (i + 1) % nu
        for j in range(nv):
            j2 = (j + 1) % nv
            a, b, c, d = i * nv + j, i2 * nv + j, i2 * nv + j2, i * nv + j2
            faces += [[a, b, c], [a, c, d]]
    return verts, faces


def wavy_sheet(n: int, half: float, amp: float) -> tuple[list[list[float]], list[list[int]]]:
    """An open heightfield y = amp·sin(1.7x)·cos(1.3z) + amp/2·sin(2.3z) over
    [-half, half]² on an n×n grid of quads (2n² faces), front (+y side)
    counter-clockwise."""
    import math

    verts = []
    for i in range(n + 1):
        z = -half + 2 * half * i / n
        for j in range(n + 1):
            x = -half + 2 * half * j / n
            verts.append([x, amp * math.sin(1.7 * x) * math.cos(1.3 * z)
                          + amp / 2 * math.sin(2.3 * z), z])
    faces = []
    for i in range(n):
        for j in range(n):
            a, b = i * (n + 1) + j, i * (n + 1) + j + 1
            c, d = (i + 1) * (n + 1) + j + 1, (i + 1) * (n + 1) + j
            faces += [[a, d, c], [a, c, b]]  # seen from +y: counter-clockwise
    return verts, faces


def knot() -> tuple[list[list[float]], list[list[int]]]:
    """tools/gen_models.py's trefoil knot (3,072 faces), made afresh."""
    import importlib.util

    path = Path(__file__).resolve().parent.parent / "tools" / "gen_models.py"
    spec = importlib.util.spec_from_file_location("scanray_gen_models", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    v, f = mod.knot()
    return v.tolist(), f.tolist()
