"""The [[mesh]] file readers (scanray.meshio): OBJ, binary and ASCII STL.

Every file is written to tmp_path by the test that reads it: good files
(every OBJ index form, negative indices, fanned polygons, ignored line
kinds; binary and ASCII STL written by numpy-stl, and a binary STL whose
header starts with "solid"), the world transform against hand-computed
points, the zero-area rule, a table of bad files (each must raise a
SceneError with the given key path, naming the mesh file and its line or
facet), and a 100k-face OBJ read and placed (counts only; the time is
printed, for `pytest -s`, not asserted).
"""

from __future__ import annotations

import math
import os
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from stl import Mode, mesh

from scanray import meshio
from scanray.errors import SceneError
from scanray.meshio import MAX_MESH_BYTES, MAX_MESH_FACES, read_mesh, world_triangles

SOURCE = "scene.toml"
KEY = "mesh[3].file"

TRI = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]


def read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    return read_mesh(path, SOURCE, KEY)


def write(path: Path, data: str | bytes) -> Path:
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def numpy_stl(path: Path, facets: list[list[list[float]]], mode: Mode) -> Path:
    """Write `facets` with numpy-stl itself (its header, normals and layout)."""
    data = np.zeros(len(facets), dtype=mesh.Mesh.dtype)
    data["vectors"] = np.array(facets, dtype=np.float32)
    mesh.Mesh(data).save(str(path), mode=mode)
    return path


def binary_stl(facets: list[list[list[float]]], header: bytes = b"made by a test",
               count: int | None = None) -> bytes:
    """Binary STL bytes by hand, for files numpy-stl would not write: a
    chosen header, a count that may lie, coordinates that may be NaN."""
    out = header.ljust(80, b" ")[:80] + struct.pack("<I", len(facets) if count is None
                                                    else count)
    for f in facets:
        out += struct.pack("<12fH", 0.0, 0.0, 1.0, *(c for v in f for c in v), 0)
    return out


def ascii_facet(*vertices: str) -> str:
    return ("facet normal 0 0 1\n  outer loop\n"
            + "".join(f"    vertex {v}\n" for v in vertices) + "  endloop\nendfacet\n")


GOOD_FACET = ascii_facet("0 0 0", "1 0 0", "0 1 0")


# ---- good files


def test_obj_index_forms_and_ignored_lines(tmp_path: Path) -> None:
    text = "\r\n".join([
        "# a comment line", "mtllib things.mtl", "o thing", "g group", "s 1",
        "usemtl red", "", "v 0 0 0", "v 1 0 0   # a comment after a vertex",
        "v\t0 1 0\t", "v 1 1 0 1.0", "v 0 0 1 0.5 0.5 0.5", "vt 0 0", "vt 1 0",
        "vn 0 0 1", "vp 0.5", "l 1 2",
        "f 1 2 3", "f 1/1 2/2 3/1", "f 1//1 2//1 4//1", "f 1/1/1 2/2/1 5/1/1",
        "f 1 2/2 3//1 # mixed forms, one face", "f +1 +2 +3",
    ]) + "\r\n"
    v, f = read(write(tmp_path / "forms.obj", text))
    assert v.dtype == np.float64 and v.shape == (5, 3)
    assert f.dtype == np.int64
    assert v.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1]]
    assert f.tolist() == [[0, 1, 2], [0, 1, 2], [0, 1, 3], [0, 1, 4], [0, 1, 2], [0, 1, 2]]


def test_obj_negative_indices_count_from_last_so_far(tmp_path: Path) -> None:
    text = ("v 0 0 0\nv 1 0 0\nv 0 1 0\n"
            "f -3 -2 -1\n"  # the three so far: 0 1 2
            "v 1 1 0\n"
            "f -1 -2 -3\n"  # 3 2 1
            "f -4/-1 -3//-1 -1/-1/-1\n")  # 0 1 3
    _, f = read(write(tmp_path / "neg.obj", text))
    assert f.tolist() == [[0, 1, 2], [3, 2, 1], [0, 1, 3]]


def test_obj_positive_index_may_point_ahead(tmp_path: Path) -> None:
    _, f = read(write(tmp_path / "ahead.obj", "f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"))
    assert f.tolist() == [[0, 1, 2]]


def test_byte_order_mark_is_skipped(tmp_path: Path) -> None:
    """A UTF-8 BOM before the first keyword (Windows tools write one)."""
    bom = "\ufeff"
    v, f = read(write(tmp_path / "bom.obj", bom + "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"))
    assert len(v) == 3 and f.tolist() == [[0, 1, 2]]
    text = bom + "solid x\n" + "".join(ascii_facet(*(" ".join(map(str, p)) for p in facet))
                                       for facet in FACETS) + "endsolid x\n"
    expect_facets(*read(write(tmp_path / "bom.stl", text)))


def test_obj_quad_and_pentagon_are_fanned(tmp_path: Path) -> None:
    verts = "".join(f"v {math.cos(a):.6f} {math.sin(a):.6f} 0\n"
                    for a in np.linspace(0, 2 * math.pi, 9)[:8])
    v, f = read(write(tmp_path / "fan.obj", verts + "f 1 2 3 4\nf 4 5 6 7 8\n"))
    assert len(v) == 8
    assert f.tolist() == [[0, 1, 2], [0, 2, 3], [3, 4, 5], [3, 5, 6], [3, 6, 7]]


def test_extension_in_any_case(tmp_path: Path) -> None:
    _, f = read(write(tmp_path / "upper.OBJ", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"))
    assert f.tolist() == [[0, 1, 2]]
    _, f = read(numpy_stl(tmp_path / "mixed.Stl", [TRI], Mode.BINARY))
    assert f.tolist() == [[0, 1, 2]]


FACETS = [TRI, [[0.0, 0.0, 1.0], [1.5, 0.0, 1.0], [0.0, -2.25, 1.0]],
          [[10.0, 20.0, 30.0], [11.0, 20.0, 30.0], [10.0, 21.0, 30.5]]]


def expect_facets(v: np.ndarray, f: np.ndarray) -> None:
    """Each facet as three rows of its own, in file order."""
    assert v.dtype == np.float64 and f.dtype == np.int64
    assert v.tolist() == [p for facet in FACETS for p in facet]
    assert f.tolist() == [[0, 1, 2], [3, 4, 5], [6, 7, 8]]


@pytest.mark.parametrize("mode", [Mode.BINARY, Mode.ASCII], ids=["binary", "ascii"])
def test_stl_written_by_numpy_stl(tmp_path: Path, mode: Mode) -> None:
    path = numpy_stl(tmp_path / "part.stl", FACETS, mode)
    head = path.read_bytes()[:5].lower()
    assert (head == b"solid") == (mode == Mode.ASCII)
    expect_facets(*read(path))


def test_binary_stl_whose_header_starts_with_solid(tmp_path: Path) -> None:
    path = numpy_stl(tmp_path / "solid.stl", FACETS, Mode.BINARY)
    data = bytearray(path.read_bytes())
    data[:80] = b"solid binary, as some exporters write it".ljust(80)
    write(path, bytes(data))
    expect_facets(*read(path))


def test_ascii_stl_by_hand(tmp_path: Path) -> None:
    """Several solids, keywords in any case, blank lines, indentation, CRLF."""
    text = ("  solid first\r\n\r\n" + ascii_facet("0 0 0", "1 0 0", "0 1 0")
            + "endsolid first\r\nSOLID second\r\n"
            + ascii_facet("0 0 1", "1.5e0 0 1", "0 -2.25 1").upper()
            + ascii_facet("10 20 30", "11 20 30", "10 21 30.5")
            + "ENDSOLID\r\n\r\n")
    expect_facets(*read(write(tmp_path / "hand.stl", text)))


# ---- the transform and zero-area faces


def place(v: list[list[float]], f: list[list[int]], position: list[float],
          scale: float | list[float], rotate: list[float]) -> tuple[np.ndarray, int]:
    return world_triangles(np.array(v, dtype=np.float64), np.array(f, dtype=np.int64),
                           position, scale, rotate)


def test_transform_by_hand() -> None:
    """p = position + Rz(90) Rx(90) (scale * p): by hand, Rx(90) takes
    (x, y, z) to (x, -z, y) (+y to +z) and Rz(90) takes it to (-y, x, z)."""
    v = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]]
    tris, dropped = place(v, [[0, 1, 2], [0, 1, 3]], [10, 20, 30], [2, 3, 4], [90, 0, 90])
    # scaled (2,0,0) (0,3,0) (0,0,4) (2,3,4); after Rx (2,0,0) (0,0,3) (0,-4,0)
    # (2,-4,3); after Rz (0,2,0) (0,0,3) (4,0,0) (4,2,3); then moved
    want = [[[10, 22, 30], [10, 20, 33], [14, 20, 30]],
            [[10, 22, 30], [10, 20, 33], [14, 22, 33]]]
    assert dropped == 0
    assert tris.shape == (2, 3, 3) and tris.dtype == np.float64
    np.testing.assert_allclose(tris, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("rotate", "point"), [
    ([90, 0, 0], [0, 0, 1]),  # +y to +z: right-handed
    ([0, 90, 0], [0, 1, 0]),  # Ry(90) (x,y,z) -> (z, y, -x) leaves +y
    ([0, 0, 90], [-1, 0, 0]),  # Rz(90) +y to -x
    ([90, 90, 90], [0, 1, 0]),  # Rx: (0,0,1); Ry: (1,0,0); Rz: (0,1,0)
])
def test_rotation_of_plus_y(rotate: list[float], point: list[float]) -> None:
    tris, _ = place([[0, 0, 0], [0, 1, 0], [1, 0, 0]], [[0, 1, 2]], [0, 0, 0], 1, rotate)
    np.testing.assert_allclose(tris[0, 1], point, rtol=0, atol=1e-12)


def test_all_three_rotations_x_first() -> None:
    """(1,2,3) about x: (1,-3,2); about y: (2,-3,-1); about z: (3,2,-1)."""
    v = [[1, 2, 3], [0, 0, 0], [1, 0, 0]]
    tris, _ = place(v, [[0, 1, 2]], [0.5, 0, 0], 1, [90, 90, 90])
    np.testing.assert_allclose(tris[0, 0], [3.5, 2, -1], rtol=0, atol=1e-12)


def test_uniform_scale_is_three_equal_scales() -> None:
    v = [[1, 2, 3], [-1, 0.5, 2], [4, 4, -4]]
    a, _ = place(v, [[0, 1, 2]], [1, 2, 3], 2.5, [10, 20, 30])
    b, _ = place(v, [[0, 1, 2]], [1, 2, 3], [2.5, 2.5, 2.5], [10, 20, 30])
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(np.linalg.norm(a[0, 1] - a[0, 0]),
                               2.5 * math.dist(v[1], v[0]), rtol=1e-14)


def test_zero_area_faces_are_dropped() -> None:
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0],  # 0..3
         [1, 1, 1], [2, 2, 2], [3, 3, 3],  # 4..6 on a diagonal
         [1000, 1000, 1000], [1000.001, 1000, 1000], [1000, 1000.001, 1000]]  # small, far
    f = [[0, 1, 2],  # kept
         [0, 0, 1],  # a repeated vertex
         [0, 1, 3],  # collinear along x
         [4, 5, 6],  # collinear along the diagonal: not exactly 0 once rotated
         [7, 8, 9],  # small but not degenerate: kept
         [5, 5, 5]]  # a point
    tris, dropped = place(v, f, [1, 2, 3], 1.7, [30, 45, 60])
    assert dropped == 4
    assert len(tris) == 2
    kept, _ = place(v, [[0, 1, 2], [7, 8, 9]], [1, 2, 3], 1.7, [30, 45, 60])
    np.testing.assert_array_equal(tris, kept)


def test_nothing_left_after_dropping() -> None:
    with pytest.raises(SceneError) as info:
        world_triangles(np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2.0]]),
                        np.array([[0, 1, 2], [0, 0, 1]]), [0, 0, 0], 1, [0, 0, 0],
                        source=SOURCE, key=KEY, file="flat.obj")
    e = info.value
    assert (e.source, e.path) == (SOURCE, KEY)
    assert e.reason == "flat.obj: no faces left after dropping 2 of zero area"


def test_overflow_after_placing() -> None:
    with pytest.raises(SceneError, match="overflows"):
        world_triangles(np.array(TRI) * 1e300, np.array([[0, 1, 2]]), [0, 0, 0], 1e10,
                        [0, 0, 0], source=SOURCE, key=KEY, file="huge.obj")


# ---- bad files

Make = Callable[[Path, pytest.MonkeyPatch], None]


@dataclass(frozen=True)
class Bad:
    """A bad mesh file: its name, how to make it, a word of the reason and
    where in the file (None where no line or facet applies)."""

    id: str
    name: str
    make: str | bytes | Make | None  # None: no file at all
    reason: str
    where: str | None = None  # the "line 3:", "line 5 (facet 1):" or "facet 2:" after the file


def three_vertices(extra: str) -> str:
    return "v 0 0 0\nv 1 0 0\nv 0 1 0\n" + extra


def directory(path: Path, _: pytest.MonkeyPatch) -> None:
    path.mkdir()


def no_permission(path: Path, _: pytest.MonkeyPatch) -> None:
    if os.geteuid() == 0:
        pytest.skip("root reads a file of mode 000")
    write(path, three_vertices("f 1 2 3\n"))
    path.chmod(0)


def sparse(size: int, head: bytes = b"") -> Make:
    """A file of `size` bytes that takes no disk (the size is what counts)."""
    def make(path: Path, _: pytest.MonkeyPatch) -> None:
        with open(path, "wb") as fh:
            fh.write(head)
            fh.truncate(size)
    return make


def at_most_faces(n: int, data: str) -> Make:
    """The file, read with MAX_MESH_FACES lowered to n."""
    def make(path: Path, mp: pytest.MonkeyPatch) -> None:
        mp.setattr(meshio, "MAX_MESH_FACES", n)
        write(path, data)
    return make


TRUNCATED = binary_stl(FACETS)[:84 + 50 + 20]
SOLID_TRUNCATED = binary_stl(FACETS, header=b"solid but binary")[:84 + 100]

BAD = [
    # the file itself
    Bad("missing", "gone.obj", None, "no such mesh file"),
    Bad("directory", "dir.obj", directory, "is a directory"),
    Bad("no-permission", "secret.obj", no_permission, "Permission denied"),
    Bad("unknown-extension", "part.ply", three_vertices("f 1 2 3\n"), "unknown mesh format"),
    Bad("no-extension", "part", three_vertices("f 1 2 3\n"), "got none"),
    Bad("too-large", "big.obj", sparse(MAX_MESH_BYTES + 1, b"v 0 0 0\n"),
        f"at most {MAX_MESH_BYTES} bytes (64 MiB)"),
    # OBJ
    Bad("obj-bad-number", "a.obj", "v 0 0 0\nv 1 x 0\n", "malformed number 'x'", "line 2:"),
    Bad("obj-underscore", "a.obj", "# x\nv 1_0 0 0\n", "malformed number '1_0'", "line 2:"),
    Bad("obj-two-numbers", "a.obj", "v 0 0\n", "needs 3 numbers", "line 1:"),
    Bad("obj-nan", "a.obj", "v 0 0 0\nv nan 0 0\n", "'nan' is not finite", "line 2:"),
    Bad("obj-inf", "a.obj", "v 0 0 0\n\nv 0 -inf 0\n", "'-inf' is not finite", "line 3:"),
    Bad("obj-index-zero", "a.obj", three_vertices("f 0 1 2\n"), "index 0", "line 4:"),
    Bad("obj-index-high", "a.obj", three_vertices("f 1 2 3\nf 1 2 4\n"),
        "index 4 is out of range: the file defines 3", "line 5:"),
    Bad("obj-index-ahead", "a.obj", "f 1 2 5\nf 1 2 3\nf 4 5 9\n" + "v 0 0 0\n" * 5,
        "index 9 is out of range: the file defines 5", "line 3:"),
    Bad("obj-index-ahead-first", "a.obj", "f 1 2 7\nf 1 2 9\n" + "v 0 0 0\n" * 5,
        "index 7 is out of range: the file defines 5", "line 1:"),
    Bad("obj-index-negative", "a.obj", three_vertices("f -1 -2 -4\n"),
        "index -4 is out of range", "line 4:"),
    Bad("obj-index-negative-so-far", "a.obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n",
        "only 2 vertices are defined before", "line 3:"),
    Bad("obj-index-float", "a.obj", three_vertices("f 1 2.0 3\n"),
        "malformed vertex index '2.0'", "line 4:"),
    Bad("obj-index-word", "a.obj", three_vertices("f 1 two 3\n"),
        "malformed vertex index 'two'", "line 4:"),
    Bad("obj-index-form", "a.obj", three_vertices("f 1 2/1/1/1 3\n"),
        "malformed vertex index '2/1/1/1'", "line 4:"),
    Bad("obj-two-vertices", "a.obj", three_vertices("f 1 2\n"), "at least 3 vertices",
        "line 4:"),
    Bad("obj-no-faces", "a.obj", three_vertices("vn 0 0 1\n"), "no faces"),
    Bad("obj-empty", "a.obj", "", "no faces"),
    Bad("obj-too-many-faces", "a.obj",
        at_most_faces(4, three_vertices("v 1 1 0\nf 1 2 3 4\nf 1 2 3 4\nf 1 2 3\n")),
        "at most 4 triangles", "line 7:"),
    # binary STL
    Bad("stl-empty", "a.stl", b"", "empty file"),
    Bad("stl-short", "a.stl", b"\0" * 40, "shorter than the 84 bytes"),
    Bad("stl-truncated", "a.stl", TRUNCATED, "truncated binary STL: its header says 3 "
        "facets, 234 bytes, but the file has 154 bytes; it ends inside facet 2"),
    Bad("stl-truncated-solid", "a.stl", SOLID_TRUNCATED, "truncated binary STL: its header "
        "says 3 facets, 234 bytes, but the file has 184 bytes; it ends after facet 2"),
    Bad("stl-count-disagrees", "a.stl", binary_stl(FACETS, count=1),
        "says 1 facet, 134 bytes, but the file has 234 bytes (room for 3 facets)"),
    Bad("stl-count-disagrees-odd", "a.stl", binary_stl(FACETS, count=1) + b"\0" * 7,
        "disagrees with its size"),
    Bad("stl-binary-nan", "a.stl",
        binary_stl([TRI, [[0, 0, 0], [1, math.nan, 0], [0, 1, 0]], TRI]),
        "not finite (nan)", "facet 2:"),
    Bad("stl-binary-inf", "a.stl", binary_stl([TRI, TRI, [[0, 0, math.inf], *TRI[1:]]]),
        "not finite (inf)", "facet 3:"),
    Bad("stl-binary-no-faces", "a.stl", binary_stl([]), "no faces"),
    Bad("stl-binary-too-many-faces", "a.stl",
        sparse(84 + 50 * (MAX_MESH_FACES + 1), struct.pack("<80xI", MAX_MESH_FACES + 1)),
        f"at most {MAX_MESH_FACES} triangles"),
    # ASCII STL
    Bad("stl-ascii-two-numbers", "a.stl",
        "solid x\n" + GOOD_FACET + ascii_facet("0 0 0", "1 0", "0 1 0") + "endsolid x\n",
        "needs 3 numbers", "line 12 (facet 2):"),
    Bad("stl-ascii-two-vertices", "a.stl",
        "solid x\n" + ascii_facet("0 0 0", "1 0 0") + "endsolid x\n",
        "needs 3 vertices, this one has 2", "line 6 (facet 1):"),
    Bad("stl-ascii-four-vertices", "a.stl",
        "solid x\n" + ascii_facet("0 0 0", "1 0 0", "0 1 0", "1 1 0") + "endsolid x\n",
        "has more", "line 7 (facet 1):"),
    Bad("stl-ascii-nan", "a.stl",
        "solid x\n" + ascii_facet("0 0 0", "1 NaN 0", "0 1 0") + "endsolid x\n",
        "'NaN' is not finite", "line 5 (facet 1):"),
    Bad("stl-ascii-bad-number", "a.stl",
        "solid x\n" + ascii_facet("0 0 0", "1 0 0", "0 1,5 0") + "endsolid x\n",
        "malformed number '1,5'", "line 6 (facet 1):"),
    Bad("stl-ascii-keyword", "a.stl",
        "solid x\n" + GOOD_FACET.replace("outer loop", "outer space") + "endsolid x\n",
        "expected 'outer loop'", "line 3 (facet 1):"),
    Bad("stl-ascii-truncated", "a.stl", "solid x\n" + GOOD_FACET + GOOD_FACET[:66],
        "ends before its 'endfacet'", "line 12 (facet 2):"),
    Bad("stl-ascii-no-endsolid", "a.stl", "solid x\n" + GOOD_FACET + "\n\n",
        "ends before its 'endsolid'", "line 8:"),
    Bad("stl-ascii-trailing", "a.stl", "solid x\n" + GOOD_FACET + "endsolid x\nhello\n",
        "expected 'solid', got 'hello'", "line 10:"),
    Bad("stl-ascii-no-faces", "a.stl", "solid x\nendsolid x\n", "no faces"),
    Bad("stl-ascii-too-many-faces", "a.stl",
        at_most_faces(1, "solid x\n" + GOOD_FACET * 2 + "endsolid x\n"),
        "at most 1 triangles", "line 9 (facet 2):"),
]


@pytest.mark.parametrize("case", BAD, ids=[c.id for c in BAD])
def test_bad_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, case: Bad) -> None:
    path = tmp_path / case.name
    if isinstance(case.make, (str, bytes)):
        write(path, case.make)
    elif case.make is not None:
        case.make(path, monkeypatch)
    with pytest.raises(SceneError) as info:
        read(path)
    e = info.value
    assert (e.source, e.path) == (SOURCE, KEY)
    assert str(e).startswith(f"{SOURCE}: {KEY}: {path}")  # the file, first in the reason
    assert case.reason in e.reason
    if case.where is not None:  # a "line 3:" or "facet 2:" right after the file
        assert e.reason.startswith(f"{path}, {case.where}")
    assert e.status == 2


def test_bad_table_is_large_enough() -> None:
    assert len(BAD) >= 15
    assert len({c.id for c in BAD}) == len(BAD)


def test_permission_error_while_opening(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An unreadable file even when the tests run as root (where mode 000
    does not stop a read): the error open() raises becomes a SceneError."""
    path = write(tmp_path / "locked.stl", binary_stl([TRI]))

    def refuse(*args: object, **kwargs: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(meshio, "open", refuse, raising=False)
    with pytest.raises(SceneError) as info:
        read(path)
    assert info.value.reason == f"{path}: cannot read the mesh file: Permission denied"


# ---- a large mesh


def grid_obj(path: Path, nx: int, ny: int) -> int:
    """An nx x ny grid of quads as 2 nx ny triangles, in every index form."""
    lines = [f"v {i * 0.01:.4f} {j * 0.01:.4f} {((i * j) % 7) * 0.001:.4f}"
             for j in range(ny + 1) for i in range(nx + 1)]
    forms = ("{}", "{}/{}", "{}//{}", "{}/{}/{}")
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i + 1
            b, c, d = a + 1, a + nx + 2, a + nx + 1
            form = forms[(i + j) % 4]
            lines.append("f " + " ".join(form.format(k, k, k) for k in (a, b, c)))
            lines.append("f " + " ".join(form.format(k, k, k) for k in (a, c, d)))
    path.write_text("\n".join(lines) + "\n")
    return 2 * nx * ny


def test_100k_face_obj(tmp_path: Path) -> None:
    """Read and place a 100,000-face OBJ: counts only (the time is printed)."""
    path = tmp_path / "grid.obj"
    n = grid_obj(path, 250, 200)
    assert n == 100_000
    t0 = time.perf_counter()
    v, f = read(path)
    t1 = time.perf_counter()
    tris, dropped = world_triangles(v, f, [1, 2, 3], [1, 2, 0.5], [10, 20, 30])
    t2 = time.perf_counter()
    print(f"\n100k-face OBJ ({path.stat().st_size} bytes): read {t1 - t0:.3f} s, "
          f"placed {t2 - t1:.3f} s, total {t2 - t0:.3f} s")
    assert v.shape == (251 * 201, 3)
    assert f.shape == (n, 3)
    assert dropped == 0
    assert tris.shape == (n, 3, 3)
