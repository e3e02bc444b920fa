"""What the [[mesh]] scene and blob tests share: small models (a tetrahedron,
a cube), writers of OBJ and binary STL files, and scenes that place them.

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
