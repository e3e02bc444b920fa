"""Meshes in the blob (version 3.0), read back by the independent parser
(blob_parse.py, written from firmware/core/SCENE_BLOB.md): the MESH record's
fields and flags, MESHDATA's arrays at offsets that are multiples of 4 and
inside it, vertices on the mesh's grid within one step of the world
vertices in scene space (x 2^scale_log2, less ORIGIN), each face's corners
in the file's order, the node words a preorder tree the loader accepts
(visited 0..N-1, leaves covering faces 0..F-1 in order, every box holding
its faces and children, at most 32 inner nodes on a path, each inner node's
axis one along which its first child lies below its second), smooth normals
only with `smooth`; and a scene without meshes has neither section.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from blob_parse import (
    MESH_TAG,
    MESHDATA_TAG,
    Blob,
    MeshArrays,
    mesh_arrays,
    parse,
    rotation,
)
from mesh_helpers import CUBE_F, CUBE_V, TETRA_F, TETRA_V, mesh_table, write_obj, write_scene
from scanray.blob import compile_scene
from scanray.scene import load_scene

Q16 = 65536
#: SR_COORD_MAX: the loader's bound on a grid corner, raw
COORD_MAX_RAW = 64 * Q16
#: SR_MESH_STACK in sr_config.h: inner nodes on a root-to-leaf path
MESH_STACK = 32


def compile_file(path: Path) -> tuple[Blob, Any]:
    c = compile_scene(load_scene(path))
    return parse(c.blob), c


def world(verts: list[list[float]], faces: list[list[int]], position: list[float],
          scale: list[float], rotate: list[float]) -> list[list[list[float]]]:
    """position + R (scale p), R = Rz Ry Rx, worked out here by hand."""
    r = rotation(*rotate)
    out = []
    for f in faces:
        tri = []
        for i in f:
            p = [verts[i][k] * scale[k] for k in range(3)]
            tri.append([position[j] + sum(r[j][k] * p[k] for k in range(3)) for j in range(3)])
        out.append(tri)
    return out


def check_tree(rec: dict[str, Any], arr: MeshArrays) -> int:
    """The loader's walk (SCENE_BLOB.md, Node): nodes in index order, each
    once; leaves cover faces 0..F-1 in order; counts 1..15; axis 0..2; bits
    30-31 zero; every box holds its faces and its children. Returns the
    most inner nodes on a root-to-leaf path."""
    nodes, nf = arr.nodes, rec["n_faces"]
    assert len(nodes) == rec["n_nodes"] >= 1
    visited, face, deepest = [], 0, 0
    stack = [(0, 0)]
    while stack:
        i, depth = stack.pop()
        visited.append(i)
        lo, hi, index, count, axis, top = nodes[i]
        assert top == 0 and axis <= 2, nodes[i]
        assert all(lo[k] <= hi[k] for k in range(3)), nodes[i]
        if count == 0:
            for child in (i + 1, index):
                assert child < len(nodes)
                clo, chi = nodes[child][0], nodes[child][1]
                assert all(lo[k] <= clo[k] and chi[k] <= hi[k] for k in range(3)), (i, child)
            assert index > i + 1
            stack += [(index, depth + 1), (i + 1, depth + 1)]
        else:
            assert index == face and 1 <= count <= 15 and face + count <= nf, nodes[i]
            for f in range(face, face + count):
                for v in arr.faces[f]:
                    q = arr.verts[v]
                    assert all(lo[k] <= q[k] <= hi[k] for k in range(3)), (i, f, q)
            face += count
            deepest = max(deepest, depth)
    assert visited == list(range(len(nodes))), "preorder: nodes visited in index order"
    assert face == nf, "leaves cover every face"
    assert all(v < rec["n_verts"] for f in arr.faces for v in f)
    return deepest


def check_axes(arr: MeshArrays) -> None:
    """An inner node's axis is one along which its first child lies below its
    second (the walk's near-first order): every face of the first subtree has
    a centroid no further along it than any face of the second."""
    nodes = arr.nodes

    def faces(i: int) -> tuple[int, int]:
        """The run of faces under node i (leaves cover faces in order)."""
        lo, hi = None, None
        stack = [i]
        while stack:
            j = stack.pop()
            _, _, index, count, _, _ = nodes[j]
            if count:
                lo = index if lo is None else min(lo, index)
                hi = index + count if hi is None else max(hi, index + count)
            else:
                stack += [j + 1, index]
        assert lo is not None and hi is not None
        return lo, hi

    sums = [[sum(arr.verts[v][k] for v in f) for k in range(3)] for f in arr.faces]
    for i, (_, _, index, count, axis, _) in enumerate(nodes):
        if count:
            continue
        a, b = faces(i + 1), faces(index)
        assert a[1] == b[0]
        assert max(sums[f][axis] for f in range(*a)) <= min(sums[f][axis] for f in range(*b)), i


def check_vertices(b: Blob, rec: dict[str, Any], arr: MeshArrays,
                   expected: list[list[list[float]]]) -> None:
    """Each blob face is one expected face, corner by corner in the file's
    order, within one grid step of its scene-space position."""
    s = b.sections["render"][0]["scale_log2"]
    want = np.array(expected) * 2.0 ** (s + 16) - np.array(b.origin, dtype=float)
    dec = np.array(arr.decoded(rec), dtype=float)
    step = 2 ** rec["shift"]
    free = np.ones(len(want), dtype=bool)
    for face in arr.faces:
        got = dec[list(face)]
        hit = np.nonzero(free & (np.abs(want - got).max(axis=(1, 2)) <= step))[0]
        assert len(hit) == 1, (face, got)
        free[hit[0]] = False
    assert not free.any()


def check_record(b: Blob, rec: dict[str, Any]) -> MeshArrays:
    assert rec["reserved"] == bytes(3) and rec["flags"] & ~0b110 == 0
    assert 0 <= rec["shift"] <= 15 and rec["material"] < len(b.sections["material"])
    assert 3 <= rec["n_verts"] <= 65535 and 1 <= rec["n_faces"] < 1 << 24
    for c in rec["base"]:
        assert -COORD_MAX_RAW <= c and c + (65535 << rec["shift"]) <= COORD_MAX_RAW
    for key in ("off_verts", "off_faces", "off_normals", "off_nodes"):
        assert rec[key] % 4 == 0, key
    if not rec["flags"] & 4:
        assert rec["off_normals"] == 0
    return mesh_arrays(b, b.sections["mesh"].index(rec))


PLACE = dict(position=[0.5, 1.0, -0.25], scale=[1.5, 0.75, 1.0], rotate=[20.0, 35.0, -10.0])


def test_cube_record_arrays_and_tree(tmp_path: Path) -> None:
    write_obj(tmp_path / "cube.obj", CUBE_V, CUBE_F)
    keys = {k: str(v) for k, v in PLACE.items()}
    b, c = compile_file(write_scene(tmp_path, mesh_table("cube.obj", smooth="true",
                                                         color='"#d8c8b0"', **keys)))
    assert (b.version, b.minor) == (3, 0)
    assert b.order[-2:] == [MESH_TAG, MESHDATA_TAG], "MESHDATA once, after the objects"
    assert b.meshdata is not None and len(b.meshdata) % 4 == 0
    (rec,) = b.sections["mesh"]
    arr = check_record(b, rec)
    assert rec["flags"] == 0b110  # double-sided (the default) and smooth
    assert (rec["n_verts"], rec["n_faces"]) == (8, 12)
    # the arrays in the order the compiler writes them, each padded to 4 bytes
    assert rec["off_verts"] == 0 and rec["off_faces"] == 48 and rec["off_normals"] == 48 + 72
    assert rec["off_nodes"] == 48 + 72 + 48 and len(b.meshdata) == 168 + 16 * rec["n_nodes"]
    assert check_tree(rec, arr) <= MESH_STACK
    check_axes(arr)
    check_vertices(b, rec, arr, world(CUBE_V, CUBE_F, **PLACE))
    mat = b.sections["material"][rec["material"]]
    assert mat["a"] == tuple(round((x / 255) ** 2 * Q16) for x in (0xD8, 0xC8, 0xB0))
    assert c.meshes[0].faces == 12 and c.meshes[0].vertices == 8


def test_smooth_normals_point_out_of_the_cube(tmp_path: Path) -> None:
    write_obj(tmp_path / "cube.obj", CUBE_V, CUBE_F)
    b, _ = compile_file(write_scene(tmp_path, mesh_table("cube.obj", smooth="true")))
    (rec,) = b.sections["mesh"]
    arr = check_record(b, rec)
    assert arr.normals is not None and len(arr.normals) == 8
    dec = arr.decoded(rec)
    centre = [sum(v[k] for v in dec) / len(dec) for k in range(3)]
    for v, n in zip(dec, arr.normals, strict=True):
        assert abs(math.hypot(*n) / 32768 - 1) < 2e-4, n
        assert sum((v[k] - centre[k]) * n[k] for k in range(3)) > 0  # outwards


def test_flags_follow_the_keys(tmp_path: Path) -> None:
    write_obj(tmp_path / "t.obj", TETRA_V, TETRA_F)
    body = (mesh_table("t.obj") + mesh_table("t.obj", double_sided="false")
            + mesh_table("t.obj", smooth="true", double_sided="false")
            + mesh_table("t.obj", smooth="false", double_sided="true"))
    b, _ = compile_file(write_scene(tmp_path, body))
    recs = b.sections["mesh"]
    assert [r["flags"] for r in recs] == [0b010, 0b000, 0b100, 0b010]
    for r in recs:
        arr = check_record(b, r)
        assert (arr.normals is not None) == bool(r["flags"] & 4)
        assert (r["off_normals"] == 0) == (not r["flags"] & 4)
    # one material for all four (deduplicated), the arrays of each its own, in order
    assert {r["material"] for r in recs} == {0} and len(b.sections["material"]) == 1
    spans = []
    for r in recs:
        end = r["off_nodes"] + 16 * r["n_nodes"]
        spans.append((r["off_verts"], end))
    assert spans == sorted(spans) and all(a[1] <= bb[0] for a, bb in zip(spans, spans[1:],
                                                                         strict=False))
    assert spans[-1][1] == len(b.meshdata or b"")


def test_odd_sizes_are_padded(tmp_path: Path) -> None:
    """One triangle: 3 vertices (18 bytes), 1 face (6) and 3 normals (18),
    each padded to a multiple of 4."""
    write_obj(tmp_path / "one.obj", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    b, _ = compile_file(write_scene(tmp_path, mesh_table("one.obj", smooth="true")))
    (rec,) = b.sections["mesh"]
    arr = check_record(b, rec)
    assert (rec["n_verts"], rec["n_faces"], rec["n_nodes"]) == (3, 1, 1)
    assert (rec["off_verts"], rec["off_faces"], rec["off_normals"], rec["off_nodes"]) == \
        (0, 20, 28, 48)
    assert len(b.meshdata or b"") == 64
    assert b.meshdata[18:20] == b.meshdata[26:28] == b.meshdata[46:48] == bytes(2)
    assert arr.nodes[0][2:] == (0, 1, 0, 0)  # a leaf: first face 0, one face
    assert arr.normals == [(0, 0, 32767)] * 3  # the face's normal, Q1.15


def test_face_order_is_the_files(tmp_path: Path) -> None:
    """A face keeps its corners in the file's order (its front is the side
    from which they run counter-clockwise): reversing every face in the file
    reverses every face in the blob."""
    write_obj(tmp_path / "a.obj", CUBE_V, CUBE_F)
    write_obj(tmp_path / "b.obj", CUBE_V, [f[::-1] for f in CUBE_F])
    b, _ = compile_file(write_scene(tmp_path, mesh_table("a.obj") + mesh_table("b.obj")))
    fronts = []
    for i in range(2):
        rec = b.sections["mesh"][i]
        arr = mesh_arrays(b, i)
        dec = arr.decoded(rec)
        for f in arr.faces:
            v0, v1, v2 = (np.array(dec[j], dtype=float) for j in f)
            n = np.cross(v1 - v0, v2 - v0)
            centre = (v0 + v1 + v2) / 3
            fronts.append(np.sign(n @ centre))
    assert fronts == [1.0] * 12 + [-1.0] * 12


def test_far_scene_mesh_is_moved_with_it(tmp_path: Path) -> None:
    """Centred: the vertices are the world's x 2^scale_log2 less ORIGIN."""
    write_obj(tmp_path / "t.obj", TETRA_V, TETRA_F)
    p = tmp_path / "far.toml"
    p.write_text("[camera]\nposition = [500, 1, 494]\nlook_at = [500, 0.5, 500]\n"
                 "[[light]]\nposition = [503, 5, 496]\n"
                 + mesh_table("t.obj", position="[500, 0, 500]", rotate="[0, 45, 0]"))
    b, c = compile_file(p)
    assert b.origin != (0, 0, 0) and c.origin != (0.0, 0.0, 0.0)
    (rec,) = b.sections["mesh"]
    arr = check_record(b, rec)
    check_tree(rec, arr)
    check_vertices(b, rec, arr, world(TETRA_V, TETRA_F, [500, 0, 500], [1, 1, 1], [0, 45, 0]))


def sphere(rings: int, segs: int) -> tuple[list[list[float]], list[list[int]]]:
    """A UV sphere of radius 1: shared vertices, faces counter-clockwise from outside."""
    verts = [[0.0, 1.0, 0.0]]
    for i in range(1, rings):
        th = math.pi * i / rings
        verts += [[math.sin(th) * math.cos(2 * math.pi * j / segs), math.cos(th),
                   math.sin(th) * math.sin(2 * math.pi * j / segs)] for j in range(segs)]
    verts.append([0.0, -1.0, 0.0])
    faces = []
    for j in range(segs):
        faces.append([0, 1 + (j + 1) % segs, 1 + j])
    for i in range(rings - 2):
        a, b = 1 + i * segs, 1 + (i + 1) * segs
        for j in range(segs):
            j1 = (j + 1) % segs
            faces += [[a + j, a + j1, b + j], [a + j1, b + j1, b + j]]
    last = len(verts) - 1
    faces += [[last - segs + j, last - segs + (j + 1) % segs, last] for j in range(segs)]
    return verts, faces


def test_a_larger_mesh(tmp_path: Path) -> None:
    """3,960 faces: a deep tree, still valid and within the stack; every
    vertex welded once; MESHDATA is exactly the arrays."""
    verts, faces = sphere(34, 60)
    write_obj(tmp_path / "ball.obj", verts, faces)
    b, c = compile_file(write_scene(tmp_path, mesh_table("ball.obj", scale="2",
                                                         smooth="true")))
    (rec,) = b.sections["mesh"]
    arr = check_record(b, rec)
    assert rec["n_faces"] == len(faces) and rec["n_verts"] == len(verts)
    depth = check_tree(rec, arr)
    assert 8 <= depth <= MESH_STACK and c.meshes[0].depth == depth
    check_axes(arr)
    check_vertices(b, rec, arr, world(verts, faces, [0, 0, 0], [2, 2, 2], [0, 0, 0]))
    n_v, n_f, n_n = rec["n_verts"], rec["n_faces"], rec["n_nodes"]
    pad = [(6 * x + 3) // 4 * 4 for x in (n_v, n_f, n_v)]
    assert len(b.meshdata or b"") == sum(pad) + 16 * n_n
    assert c.meshes[0].bytes == 48 + len(b.meshdata or b"")


@pytest.mark.parametrize("text", [
    "",
    "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\n",
    "[[triangle]]\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\n",
])
def test_a_scene_without_meshes_has_no_mesh_sections(tmp_path: Path, text: str) -> None:
    b, c = compile_file(write_scene(tmp_path, text))
    assert (b.version, b.minor) == (3, 0)
    assert "mesh" not in b.sections and b.meshdata is None
    assert MESH_TAG not in b.order and MESHDATA_TAG not in b.order
    assert c.meshes == ()
