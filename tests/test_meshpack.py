"""A mesh packed for the chip (host/scanray/meshpack.py): vertices within half
a grid step of where they were, node boxes that hold the decoded faces,
welded vertices, smooth normals of unit length, and the bytes a face
costs (the issue's goal: at most 32 with the tree)."""
from __future__ import annotations

import numpy as np

from scanray.meshpack import FX_ONE, pack, smooth_normals, weld


def uv_sphere(rings: int, segs: int, r: float = 1.0, c: float = 0.0) -> np.ndarray:
    """An indexed UV sphere as (m, 3, 3) triangles (shared vertices repeat)."""
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segs + 1)
    v = np.stack([np.sin(th)[:, None] * np.cos(ph)[None], np.cos(th)[:, None] * np.ones_like(ph),
                  np.sin(th)[:, None] * np.sin(ph)[None]], axis=-1) * r + c
    tris = []
    for i in range(rings):
        for j in range(segs):
            a, b, cc, d = v[i, j], v[i + 1, j], v[i + 1, j + 1], v[i, j + 1]
            if i > 0:
                tris.append((a, d, b))  # counter-clockwise seen from outside
            if i < rings - 1:
                tris.append((b, d, cc))
    return np.array(tris)


def test_vertices_within_half_a_step_and_boxes_hold_the_faces() -> None:
    tris = uv_sphere(40, 60, r=2.5, c=3.0)
    p = pack(tris, smooth=False)
    dec = p.decoded()
    # every original vertex is within 2^(e-1) raw steps of a decoded one
    raw = np.unique(tris.reshape(-1, 3), axis=0) * FX_ONE
    near = np.abs(raw[:, None, :] - dec[None, :, :]).max(axis=2).min(axis=1)
    assert near.max() <= 2 ** (p.shift - 1) + 1e-6
    grid = np.array(p.base) + (p.node_lo.astype(np.int64) << p.shift), \
        np.array(p.base) + (p.node_hi.astype(np.int64) << p.shift)
    b = p.bvh
    for i in range(b.nodes):
        if b.count[i]:
            f = p.faces[b.first[i]:b.first[i] + b.count[i]]
            pts = dec[f.reshape(-1)]
            assert np.all(pts >= grid[0][i]) and np.all(pts <= grid[1][i]), i


def test_bytes_per_face_with_the_tree() -> None:
    tris = uv_sphere(40, 60)
    flat, smooth = pack(tris, smooth=False), pack(tris, smooth=True)
    m = len(flat.faces)
    print(f"\n  {m} faces: {flat.bytes / m:.1f} bytes a face flat, "
          f"{smooth.bytes / m:.1f} smooth ({flat.bvh.nodes} nodes)")
    assert flat.bytes / m <= 32 and smooth.bytes / m <= 32


def test_weld_and_smooth_normals() -> None:
    quad = np.array([[[0.0, 0, 0], [1, 0, 0], [1, 1, 0]], [[0.0, 0, 0], [1, 1, 0], [0, 1, 0]]])
    verts, faces = weld(quad)
    assert len(verts) == 4 and np.array_equal(verts[faces], quad)
    tris = uv_sphere(8, 12)
    verts, faces = weld(tris)
    assert len(verts) < len(tris) and np.array_equal(verts[faces], tris)
    n = smooth_normals(verts, faces)
    ok = np.linalg.norm(n, axis=1) > 0
    assert np.allclose(np.linalg.norm(n[ok], axis=1), 1.0)
    # on a sphere the smooth normal points out along the position, roughly
    assert np.all(np.sum(n[ok] * verts[ok], axis=1) > 0.9)
