"""Mesh files for [[mesh]]: read OBJ and STL, place the faces in the world.

`read_mesh(path, source, key)` returns the file's vertices, an (n, 3)
float64 array, and its faces, an (m, 3) int64 array of 0-based rows of
the vertices; `world_triangles(...)` turns them into the (m', 3, 3)
world-space triangles of the spec, p = position + R (scale * p_file) with
R = Rz(rz) Ry(ry) Rx(rx) (extent.box_axes, the rotation of a box), and
drops the faces of zero area. Nothing here knows the scene format: the
validator resolves `file` against the scene's directory and checks
position, scale and rotate; these functions take the values.

Formats (the extension picks one, in any case):

- OBJ (`.obj`). Only `v` and `f` lines count. A `v` line needs three
  numbers; more (the w or the vertex colours some writers add) are ignored.
  An `f` line has three or more vertices, each "i", "i/t", "i//n" or
  "i/t/n"; only i is used. A positive i counts from 1 and may name a vertex
  defined later in the file (readers of the format allow that); a negative
  i counts back from the last vertex defined so far (-1 is that vertex). A
  polygon of k > 3 vertices is fanned from its first vertex into the
  triangles (v0, v1, v2), (v0, v2, v3), ... Everything after a `#` is a
  comment; every other kind of line (vn, vt, o, g, s, usemtl, mtllib, ...)
  is ignored, as are texture and normal indices: the spec ignores file
  normals. Lines end at "\\n" (a "\\r" before it is whitespace), so the
  line numbers in messages are those an editor shows. Text files (OBJ and
  ASCII STL) are UTF-8; a leading byte-order mark, which some Windows
  tools write, is skipped rather than taken for part of the first keyword
  (which would silently lose a vertex).
- STL (`.stl`), binary or ASCII, told apart by content. A binary file is
  an 80-byte header, a uint32 facet count and 50 bytes a facet, so its
  size is exactly 84 + 50 count; an ASCII file never has that size (its
  bytes 80..83 are text, a count of at least 0x09090909, far more than a
  file within the size limit holds). The word "solid" at the start is not
  enough: binary writers put it in their header too. So a file of that size
  is binary; else a file starting with "solid" and holding no NUL byte is
  ASCII (every binary file of fewer than 2^24 facets has one, in the top
  byte of its count); else it is binary and its size is wrong, which is
  reported as truncation or a count that disagrees with the size. Binary
  facets are read with numpy-stl; ASCII is parsed here, line by line, so
  that an error can name its line and facet (numpy-stl's reader names
  neither and falls back to binary on any error). One or more
  `solid ... endsolid` blocks of `facet` / `outer loop` / three `vertex x y
  z` / `endloop` / `endfacet`, keywords in any case; the facet normal is
  not read (file normals are ignored). Facets share no vertices, so each
  facet gives three rows of its own (no welding here).

Errors. Anything wrong raises SceneError(source, key, reason): `source` the
scene file, `key` the key path of the mesh's `file` (``mesh[0].file``), and
the reason names the mesh file and, where there is one, the line (OBJ and
ASCII STL, from 1) and the facet (STL, from 1): a missing or unreadable
file, an unknown extension, a bad number or index, a face of fewer than
three vertices, a coordinate that is not finite (NaN or infinite values
would poison every bound computed from the mesh), a malformed STL, a file
without faces, and a file over the limits: MAX_MESH_BYTES (refused before
reading it) and MAX_MESH_FACES triangles (after fanning). The first error
found is reported, as for scene files.
"""

from __future__ import annotations

import codecs
import io
import math
import os
import re
import stat
import struct
from array import array
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

import numpy as np

from .errors import SceneError

#: the largest mesh file read (refused before reading, like a scene over
#: scene.MAX_FILE_BYTES)
MAX_MESH_BYTES = 64 * 1024 * 1024
#: the most triangles one mesh file may give, counted after fanning
MAX_MESH_FACES = 1_000_000

#: "i", "i/t", "i//n" or "i/t/n" (ASCII digits only: int() would take
#: other scripts' digits and "1_0")
_INDEX = re.compile(r"([+-]?[0-9]+)(?:/[+-]?[0-9]+|/[+-]?[0-9]*/[+-]?[0-9]+)?")

#: the largest index kept in a face row: beyond any file's vertex count (a
#: file within MAX_MESH_BYTES defines fewer than 2^24), within int64
_INDEX_CAP = 1 << 62

_STL_HEADER = 80
_STL_RECORD = 50  # 12 floats (normal, three vertices) and a uint16


def read_mesh(path: Path, source: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """The vertices (n, 3) float64 and faces (m, 3) int64 of the mesh file at
    `path` (already resolved against the scene's directory), m >= 1; every
    face row holds three valid 0-based vertex rows. Errors raise SceneError
    with `source` and `key`, the reason naming `path` as given."""
    file = str(path)
    ext = Path(file).suffix.lower()
    if ext not in (".obj", ".stl"):
        got = f"'{Path(file).suffix}'" if Path(file).suffix else "none"
        raise SceneError(source, key, f"{file}: unknown mesh format: the extension must "
                         f"be .obj or .stl, got {got}")
    data = _read_file(path, source, key)
    if ext == ".obj":
        return _read_obj(data, file, source, key)
    return _read_stl(data, file, source, key)


def world_triangles(vertices: np.ndarray, faces: np.ndarray, position: Sequence[float],
                    scale: float | Sequence[float], rotate: Sequence[float], *,
                    source: str = "<scene>", key: str = "",
                    file: str = "the mesh") -> tuple[np.ndarray, int]:
    """The (m', 3, 3) world-space triangles of `faces`, p = position +
    R (scale * p_file), without the faces of zero area, and how many were
    dropped. `scale` is a number or three; `rotate` is degrees about world
    x, then y, then z. `source`, `key` and `file` only name things in the
    SceneError raised when no face is left or a coordinate overflows.

    Zero area is the rule of a single [[triangle]] (scene.triangle_degenerate,
    vectorised): after dividing the face by its largest |coordinate| (so
    nothing overflows or underflows), |(v1-v0) x (v2-v0)| <= AREA_EPS (1e-12)
    times its longest edge squared. Not an exact zero: a face whose vertices
    are collinear in the file (a common artefact of exporters) has a cross
    product of rounding noise, not 0, once rotated by most angles, and would
    reach the renderer as a sliver with an arbitrary normal. The threshold
    is relative, so it does not depend on the scene's units, and small: a
    face at it has a smallest angle of about 1e-12 rad, far below what the
    fixed-point renderer resolves; and the faces dropped here are those a
    [[triangle]] with the same vertices is refused for."""
    # Imported here, not at the top: extent.py imports scene.py at its top,
    # and scene.py (the validator) is where meshes will be read, so a
    # top-level import would make `import scanray.scene` circular
    # (scene -> meshio -> extent -> scene, half-initialised).
    from .extent import box_axes
    from .scene import AREA_EPS

    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    s = np.broadcast_to(np.asarray(scale, dtype=np.float64), (3,))
    r = np.array(box_axes(tuple(float(a) for a in rotate)), dtype=np.float64).T  # columns e_i
    with np.errstate(over="ignore", invalid="ignore"):  # refused just below
        world = (v * s) @ r.T + np.asarray(position, dtype=np.float64)
    tris = world[f]
    if not np.isfinite(tris).all():
        raise SceneError(source, key, f"{file}: a coordinate overflows once placed "
                         f"(position, scale and rotate applied)")
    m = np.abs(tris).max(axis=(1, 2))
    # An all-zero face has m = 0; dividing by 1 keeps it all zero, and its
    # cross product and size are both 0, so it is dropped as it should be.
    t = tris / np.where(m > 0, m, 1.0)[:, None, None]
    a = t[:, 1] - t[:, 0]
    b = t[:, 2] - t[:, 0]
    e = t[:, 2] - t[:, 1]
    size2 = np.maximum(np.maximum((a * a).sum(axis=1), (b * b).sum(axis=1)), (e * e).sum(axis=1))
    area = np.linalg.norm(np.cross(a, b), axis=1)
    keep = area > AREA_EPS * size2
    dropped = int(len(keep) - np.count_nonzero(keep))
    if dropped == len(keep):
        raise SceneError(source, key, f"{file}: no faces left after dropping {dropped} of "
                         f"zero area")
    return tris[keep], dropped


# ---- reading the bytes


def _read_file(path: Path, source: str, key: str) -> bytes:
    """The file's bytes, refusing what is not a readable regular file of at
    most MAX_MESH_BYTES bytes. The size is checked before reading and again
    while reading (a file may grow; a device has no size)."""
    file = str(path)

    def fail(reason: str) -> NoReturn:
        raise SceneError(source, key, f"{file}: {reason}")

    try:
        st = os.stat(path)
    except FileNotFoundError:
        fail("no such mesh file")
    except OSError as e:
        fail(f"cannot read the mesh file: {e.strerror or e}")
    if stat.S_ISDIR(st.st_mode):
        fail("cannot read the mesh file: it is a directory")
    if not stat.S_ISREG(st.st_mode):
        fail("cannot read the mesh file: not a regular file")  # a FIFO would block
    limit = MAX_MESH_BYTES
    too_large = (f"mesh file too large: at most {limit} bytes ({limit // (1024 * 1024)} "
                 f"MiB)")
    if st.st_size > limit:
        fail(f"{too_large}, got {st.st_size}")
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as e:
        fail(f"cannot read the mesh file: {e.strerror or e}")
    if len(data) > limit:
        fail(f"{too_large}, got more")
    return data


# ---- OBJ


def _read_obj(data: bytes, file: str, source: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """Parse OBJ text (see the module docstring): v and f lines, fanned.

    One loop over the lines that checks each as it goes, so that an error
    names its line. It costs some microseconds a line (about 0.8 s for
    100k faces on a slow machine). A second, whole-file reader (bytes.split,
    numpy conversions, the slow one only to locate errors) was sketched and
    was at best 1.7 times faster even before its checks, since work per
    token stays in Python either way: not worth two readers that must agree."""

    def fail(line: int, reason: str) -> NoReturn:
        raise SceneError(source, key, f"{file}, line {line}: {reason}")

    text = data.decode("utf-8-sig", errors="replace")  # "-sig": drop a BOM
    coords = array("d")
    tris = array("q")
    max_entries = 3 * MAX_MESH_FACES  # read at call time: tests lower the limit
    nv = 0
    # positive indices beyond the vertices read so far, checked at the end:
    # (line, index) for each that is larger than every one before it. The
    # first index in the file beyond the final count is one of those (all
    # before it are within the count, so smaller), and the list stays short
    # even in a file that puts every face before its vertices.
    ahead: list[tuple[int, int]] = []
    ahead_max = 0
    for lineno, line in enumerate(text.split("\n"), 1):
        if "#" in line:
            line = line.partition("#")[0]
        parts = line.split()
        if not parts:
            continue
        kw = parts[0]
        if kw == "v":
            if len(parts) < 4:
                fail(lineno, f"a vertex needs 3 numbers (v x y z), got {len(parts) - 1}")
            xyz = parts[1:4]
            try:
                x, y, z = float(xyz[0]), float(xyz[1]), float(xyz[2])
            except ValueError:
                x = y = z = math.nan
            if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)) \
                    or "_" in "".join(xyz):
                fail(lineno, _bad_numbers(xyz, "vertex"))
            coords.extend((x, y, z))
            nv += 1
        elif kw == "f":
            if len(parts) < 4:
                fail(lineno, f"a face needs at least 3 vertices, got {len(parts) - 1}")
            rows = []
            for tok in parts[1:]:
                if tok.isascii() and tok.isdigit():
                    i = int(tok)
                else:
                    match = _INDEX.fullmatch(tok)
                    if match is None:
                        fail(lineno, f"malformed vertex index '{tok}': expected an integer "
                             f"i, i/t, i//n or i/t/n")
                    i = int(match[1])
                if i > 0:
                    if i > nv:
                        if i > ahead_max:
                            ahead.append((lineno, i))
                            ahead_max = i
                        # refused at the end in any case (no file defines
                        # that many vertices); capped so the row fits int64
                        i = min(i, _INDEX_CAP)
                    rows.append(i - 1)
                elif i < 0:
                    if nv + i < 0:
                        fail(lineno, f"vertex index {i} is out of range: only {nv} "
                             f"vertices are defined before this line")
                    rows.append(nv + i)
                else:
                    fail(lineno, "vertex index 0: OBJ indices start at 1 (or count back "
                         "from -1)")
            if len(rows) == 3:
                tris.extend(rows)
            else:
                v0 = rows[0]
                for k in range(1, len(rows) - 1):
                    tris.extend((v0, rows[k], rows[k + 1]))
            if len(tris) > max_entries:
                fail(lineno, f"too many faces: at most {MAX_MESH_FACES} triangles in a mesh "
                     f"(polygons count as the triangles they are fanned into)")
    for lineno, i in ahead:
        if i > nv:
            fail(lineno, f"vertex index {i} is out of range: the file defines {nv} "
                 f"vertices")
    if not tris:
        raise SceneError(source, key, f"{file}: no faces in the file (no f line; {nv} "
                         f"vertices)")
    vertices = np.frombuffer(coords, dtype=np.float64).reshape(-1, 3).copy()
    faces = np.frombuffer(tris, dtype=np.int64).reshape(-1, 3).copy()
    return vertices, faces


def _bad_numbers(tokens: Sequence[str], what: str) -> str:
    """The reason for the first of `tokens` that is not a finite number."""
    for tok in tokens:
        try:
            value = float(tok)
        except ValueError:
            return f"malformed number '{tok}' in a {what}"
        if "_" in tok:
            return f"malformed number '{tok}' in a {what}"
        if not math.isfinite(value):
            return f"{what} coordinate '{tok}' is not finite"
    raise AssertionError(f"no bad number in {tokens}")  # pragma: no cover


# ---- STL


def _read_stl(data: bytes, file: str, source: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """Tell binary from ASCII by content (see the module docstring), read it
    and give each facet three vertex rows of its own."""
    size = len(data)
    if size >= _STL_HEADER + 4:
        (count,) = struct.unpack_from("<I", data, _STL_HEADER)
        if size == _STL_HEADER + 4 + _STL_RECORD * count:
            vectors = _read_binary_stl(data, count, file, source, key)
            return _facets(vectors)
    if data.removeprefix(codecs.BOM_UTF8).lstrip()[:5].lower() == b"solid" \
            and b"\0" not in data:
        return _facets(_read_ascii_stl(data, file, source, key))
    _refuse_binary_size(data, file, source, key)


def _facets(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, 3, 3) facets as vertices (3m, 3) and faces (m, 3) = rows 3i..3i+2."""
    m = len(vectors)
    return (vectors.reshape(-1, 3).astype(np.float64),
            np.arange(3 * m, dtype=np.int64).reshape(m, 3))


def _refuse_binary_size(data: bytes, file: str, source: str, key: str) -> NoReturn:
    """The error for a binary STL whose size is not 84 + 50 count."""
    size = len(data)
    head = _STL_HEADER + 4
    if size == 0:
        reason = "empty file (not a binary or ASCII STL)"
    elif size < head:
        reason = (f"truncated binary STL: {size} bytes, shorter than the 84 bytes of its "
                  f"header and facet count (and not ASCII STL: that starts with 'solid')")
    else:
        (count,) = struct.unpack_from("<I", data, _STL_HEADER)
        want = head + _STL_RECORD * count
        facets = "facet" if count == 1 else "facets"
        says = f"its header says {count} {facets}, {want} bytes, but the file has {size} bytes"
        whole, part = divmod(size - head, _STL_RECORD)
        if size < want:
            where = (f"it ends inside facet {whole + 1}" if part else
                     f"it ends after facet {whole}")
            reason = f"truncated binary STL: {says}; {where}"
        else:
            room = f" (room for {whole} facets)" if part == 0 else ""
            reason = (f"binary STL whose facet count disagrees with its size: "
                      f"{says}{room}")
    raise SceneError(source, key, f"{file}: {reason}")


def _read_binary_stl(data: bytes, count: int, file: str, source: str,
                     key: str) -> np.ndarray:
    """The (count, 3, 3) float64 facets of a binary STL of the right size."""
    if count == 0:
        raise SceneError(source, key, f"{file}: no faces in the file (a binary STL of 0 "
                         f"facets)")
    if count > MAX_MESH_FACES:
        raise SceneError(source, key, f"{file}: too many faces: at most {MAX_MESH_FACES} "
                         f"triangles in a mesh, the binary STL has {count} facets")
    # numpy-stl imported here: it takes a tenth of a second, which a scene
    # without STL meshes need not pay. The size is checked above and the mode
    # forced, so none of its guessing (and asserting) applies.
    from stl import Mode, mesh

    m = mesh.Mesh.from_file(file, calculate_normals=False, fh=io.BytesIO(data),
                            mode=Mode.BINARY, speedups=False)
    with np.errstate(invalid="ignore"):  # a signalling NaN: refused just below, silently
        vectors = np.asarray(m.vectors, dtype=np.float64)
    finite = np.isfinite(vectors).all(axis=(1, 2))
    if not finite.all():
        k = int(np.argmin(finite))
        bad = vectors[k][~np.isfinite(vectors[k])][0]
        raise SceneError(source, key, f"{file}, facet {k + 1}: a vertex coordinate is "
                         f"not finite ({bad})")
    return vectors


def _read_ascii_stl(data: bytes, file: str, source: str, key: str) -> np.ndarray:
    """The (m, 3, 3) facets of an ASCII STL, checked line by line."""
    facet = 0  # the facet being read, from 1 (0 before the first)
    inside = False  # between `facet` and `endfacet`

    def fail(line: int, reason: str) -> NoReturn:
        where = f"line {line} (facet {facet})" if inside else f"line {line}"
        raise SceneError(source, key, f"{file}, {where}: {reason}")

    text = data.decode("utf-8-sig", errors="replace")
    coords = array("d")
    # what the next line must be: "solid" (before a block), "facet" (or
    # endsolid), "outer", "vertex" (n_vertex < 3, or endloop: an error),
    # "endloop", "endfacet"; "end" after an endsolid (another solid may follow)
    state = "solid"
    n_vertex = 0
    last_line = 0
    for lineno, line in enumerate(text.split("\n"), 1):
        parts = line.split()
        if not parts:
            continue
        last_line = lineno
        kw = parts[0].lower()
        if state in ("solid", "end"):
            if kw != "solid":
                fail(lineno, f"expected 'solid', got '{parts[0]}'")
            state = "facet"
        elif state == "facet":
            if kw == "facet":
                facet += 1
                inside = True
                if facet > MAX_MESH_FACES:
                    fail(lineno, f"too many faces: at most {MAX_MESH_FACES} triangles in a "
                         f"mesh")
                state = "outer"
            elif kw == "endsolid":
                state = "end"
            else:
                fail(lineno, f"expected 'facet' or 'endsolid', got '{parts[0]}'")
        elif state == "outer":
            if kw != "outer" or len(parts) < 2 or parts[1].lower() != "loop":
                fail(lineno, f"expected 'outer loop', got '{' '.join(parts)}'")
            state = "vertex"
            n_vertex = 0
        elif state == "vertex":
            if kw == "vertex":
                if len(parts) != 4:
                    fail(lineno, f"a vertex needs 3 numbers (vertex x y z), got "
                         f"{len(parts) - 1}")
                xyz = parts[1:]
                try:
                    x, y, z = float(xyz[0]), float(xyz[1]), float(xyz[2])
                except ValueError:
                    x = y = z = math.nan
                if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)) \
                        or "_" in "".join(xyz):
                    fail(lineno, _bad_numbers(xyz, "vertex"))
                coords.extend((x, y, z))
                n_vertex += 1
                if n_vertex == 3:
                    state = "endloop"
            elif kw == "endloop":
                fail(lineno, f"a facet needs 3 vertices, this one has {n_vertex}")
            else:
                fail(lineno, f"expected 'vertex', got '{parts[0]}'")
        elif state == "endloop":
            if kw == "vertex":
                fail(lineno, "a facet has 3 vertices, this one has more")
            if kw != "endloop":
                fail(lineno, f"expected 'endloop', got '{parts[0]}'")
            state = "endfacet"
        else:  # endfacet
            if kw != "endfacet":
                fail(lineno, f"expected 'endfacet', got '{parts[0]}'")
            inside = False
            state = "facet"
    if state != "end":
        missing = "endfacet" if inside else "endsolid"
        fail(last_line, f"the file ends before its '{missing}' (truncated ASCII STL?)")
    if facet == 0:
        raise SceneError(source, key, f"{file}: no faces in the file (an ASCII STL of 0 "
                         f"facets)")
    return np.frombuffer(coords, dtype=np.float64).reshape(-1, 3, 3).copy()
