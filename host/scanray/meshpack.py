"""A mesh as the chip stores it: welded, quantised, with its BVH.

`pack(tris, smooth)` takes a mesh's triangles in the renderer's scene space
((m, 3, 3) float64, already scaled and centred with the rest of the scene)
and returns a `Packed` mesh: the arrays of the blob's MESHDATA and the
numbers of its MESH record (firmware/core/SCENE_BLOB.md, "MESH (48 bytes)", has the layout).

Steps:

1. Weld: vertices at exactly the same position are one vertex (the spec's
   rule for smooth normals; it also shares storage), faces become three
   indices into them.
2. Quantise vertices to a grid of 2^e raw Q16.16 steps from the base
   point `base` (the mesh's minimum, floored to whole raw steps), with the
   smallest e that fits the mesh's extent in 16 bits: a vertex is
   base + (q << e). Rounding to nearest moves a vertex by at most 2^(e-1)
   raw steps per axis (2^e = extent / 2^16 at most), under 8e-6 of the
   mesh's size.
3. Build the BVH on the quantised (decoded) triangles, so that its boxes
   hold exactly what the core will test; each box is stored on the same
   grid rounded outwards (lo down, hi up), so it still holds them.
4. Smooth normals (with `smooth`): per vertex, the normalised sum of the
   unnormalised cross products (v1 - v0) x (v2 - v0) of the faces using it,
   computed in double on the quantised vertices, stored as Q1.15.

Faces whose quantised vertices make them degenerate (zero area) are
dropped here too: the reader dropped zero-area faces of the file, but
quantising can collapse a sliver. Both counts are reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bvh import Bvh, build

FX_ONE = 1 << 16
Q15 = 1 << 15
#: node record: 6 u16 bounds, then a u32: the second child's index or the
#: first face (bits 0-23), the face count (bits 24-27, 0 for an inner node)
#: and the split axis (bits 28-29)
NODE_SIZE = 16
VERTEX_SIZE = 6
FACE_SIZE = 6
NORMAL_SIZE = 6
MAX_VERTICES = 65535
MAX_NODES = (1 << 24) - 1


class PackError(ValueError):
    """A mesh the blob cannot hold: `what` says why ("collapsed": no face is
    left on the grid, "vertices": too many after welding, "nodes": too many
    tree nodes) and `count` how many there were."""

    def __init__(self, what: str, count: int, message: str) -> None:
        super().__init__(message)
        self.what = what
        self.count = count


@dataclass(frozen=True)
class Packed:
    base: tuple[int, int, int]  # raw Q16.16 scene space
    shift: int  # e: a vertex is base + (q << e)
    q: np.ndarray  # (n, 3) uint16 quantised vertices
    faces: np.ndarray  # (m, 3) uint16 vertex indices, in leaf order
    normals: np.ndarray | None  # (n, 3) int16 Q1.15, with smooth
    bvh: Bvh
    node_lo: np.ndarray  # (nodes, 3) uint16 on the vertex grid
    node_hi: np.ndarray
    dropped: int  # faces collapsed by quantisation

    @property
    def bytes(self) -> int:
        n = len(self.q) * VERTEX_SIZE + len(self.faces) * FACE_SIZE + self.bvh.nodes * NODE_SIZE
        return n + (len(self.q) * NORMAL_SIZE if self.normals is not None else 0)

    def decoded(self) -> np.ndarray:
        """The (n, 3) vertices the core sees, raw Q16.16 as int64."""
        return np.array(self.base, dtype=np.int64) + (self.q.astype(np.int64) << self.shift)


def weld(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices at exactly the same position made one: (vertices, faces)."""
    flat = tris.reshape(-1, 3)
    verts, inv = np.unique(flat, axis=0, return_inverse=True)
    return verts, inv.reshape(-1, 3)


def _grid(raw_lo: np.ndarray, raw_hi: np.ndarray) -> tuple[np.ndarray, int]:
    """The base (whole raw steps, floored) and the smallest shift e such that
    every coordinate's offset from the base is below 2^16 grid steps."""
    base = np.floor(raw_lo).astype(np.int64)
    span = float(np.max(np.ceil(raw_hi) - base))
    e = 0
    while span / (1 << e) > 65535 - 1:
        e += 1
    return base, e


def smooth_normals(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Per vertex, the normalised sum of its faces' unnormalised cross products
    (a vertex whose sum is zero gets (0, 0, 0): no face of area uses it)."""
    v0, v1, v2 = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    cr = np.cross(v1 - v0, v2 - v0)
    acc = np.zeros_like(verts)
    for k in range(3):
        np.add.at(acc, faces[:, k], cr)
    ln = np.linalg.norm(acc, axis=1)
    out = np.zeros_like(acc)
    ok = ln > 0
    out[ok] = acc[ok] / ln[ok, None]
    return out


def pack(tris: np.ndarray, smooth: bool, leaf_max: int = 4) -> Packed:
    """The mesh of triangles `tris` (scene space) as the blob stores it."""
    raw = tris * FX_ONE
    base, e = _grid(raw.min(axis=(0, 1)), raw.max(axis=(0, 1)))
    qf = np.rint((raw - base) / (1 << e))
    qt = np.clip(qf, 0, 65535).astype(np.int64)  # (m, 3, 3) quantised
    # decoded in scene space, for areas, the tree and smooth normals
    dec = (base + (qt << e)) / FX_ONE
    cr = np.cross(dec[:, 1] - dec[:, 0], dec[:, 2] - dec[:, 0])
    keep = np.any(cr != 0, axis=1)
    dropped = int((~keep).sum())
    qt, dec = qt[keep], dec[keep]
    if len(qt) == 0:
        raise PackError("collapsed", dropped, "every face collapsed when quantised")
    verts_q, faces = weld(qt.astype(np.float64))
    if len(verts_q) > MAX_VERTICES:
        raise PackError("vertices", len(verts_q),
                        f"{len(verts_q)} distinct vertices, more than {MAX_VERTICES}")
    bvh = build(dec, leaf_max)
    if bvh.nodes > MAX_NODES:
        raise PackError("nodes", bvh.nodes, f"{bvh.nodes} tree nodes, more than {MAX_NODES}")
    # node boxes on the grid, outwards: they hold the decoded faces exactly
    glo = np.floor((bvh.lo * FX_ONE - base) / (1 << e))
    ghi = np.ceil((bvh.hi * FX_ONE - base) / (1 << e))
    node_lo = np.clip(glo, 0, 65535).astype(np.uint16)
    node_hi = np.clip(ghi, 0, 65535).astype(np.uint16)
    faces = faces[bvh.order]
    vq = verts_q.astype(np.uint16)
    normals = None
    if smooth:
        vd = (base + (vq.astype(np.int64) << e)) / FX_ONE
        n = smooth_normals(vd, faces)
        normals = np.clip(np.rint(n * Q15), -Q15 + 1, Q15 - 1).astype(np.int16)
    return Packed(tuple(int(b) for b in base), e, vq, faces.astype(np.uint16), normals, bvh,
                  node_lo, node_hi, dropped)
