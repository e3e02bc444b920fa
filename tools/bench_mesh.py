#!/usr/bin/env python3
"""`make bench-mesh`: what a mesh costs the host and the blob.

For generated meshes of about 5k and 100k faces (subdivided icosahedra,
written as an OBJ file and read back as a user's would be):
the time to read the file, to place it in the world, to build the tree
and pack it (weld, quantise, boxes, smooth normals), and the bytes a face
the blob gives it, tree included. Times are wall-clock on this machine,
printed, never asserted (issue 21's goals: under 1 s for 4k faces, under
15 s for 100k; at most 32 bytes a face).
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "host"))

from scanray.meshio import read_mesh, world_triangles  # noqa: E402
from scanray.meshpack import pack  # noqa: E402


def icosphere(levels: int) -> tuple[np.ndarray, np.ndarray]:
    """A unit icosphere: 20 * 4^levels faces, counter-clockwise from outside."""
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
         (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, dtype=float) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(levels):
        mid: dict[tuple[int, int], int] = {}
        nxt = []
        for a, b, c in faces:
            k = []
            for p, q in ((a, b), (b, c), (c, a)):
                key = (min(p, q), max(p, q))
                if key not in mid:
                    m = (verts[p] + verts[q]) / 2
                    verts.append(m / np.linalg.norm(m))
                    mid[key] = len(verts) - 1
                k.append(mid[key])
            ab, bc, ca = k
            nxt += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = nxt
    return np.array(verts), np.array(faces)


def main() -> int:
    print("## Meshes: host time and blob bytes (generated icospheres read from OBJ)")
    print(f"  {'faces':>7}  {'read s':>7}  {'place s':>7}  {'tree+pack s':>11}  {'total s':>7}  "
          f"{'nodes':>6}  {'depth':>5}  {'B/face flat':>11}  {'B/face smooth':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        for levels in (4, 6):  # 5,120 faces, and 81,920 + 20,000 = 101,920
            v, f = icosphere(levels)
            if levels == 6:  # a second, partial sphere beside it: over 100k faces
                v2 = v + np.array([3.0, 0, 0])
                f = np.concatenate([f, f[: 20_000] + len(v)])
                v = np.concatenate([v, v2])
            obj = Path(tmp) / f"mesh{levels}.obj"
            with obj.open("w") as out:
                out.writelines(f"v {float(a)!r} {float(b)!r} {float(c)!r}\n" for a, b, c in v)
                out.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f)
            t0 = time.perf_counter()
            verts, faces = read_mesh(obj, "bench.toml", "mesh[0].file")
            t1 = time.perf_counter()
            tris, _ = world_triangles(verts, faces, (0.0, 0.0, 0.0), 2.0, (0.0, 30.0, 0.0))
            t2 = time.perf_counter()
            flat = pack(tris, smooth=False)
            t3 = time.perf_counter()
            smooth = pack(tris, smooth=True)
            m = len(flat.faces)
            print(f"  {m:>7}  {t1 - t0:7.2f}  {t2 - t1:7.2f}  {t3 - t2:11.2f}  {t3 - t0:7.2f}  "
                  f"{flat.bvh.nodes:>6}  {flat.bvh.depth():>5}  {flat.bytes / m:11.1f}  "
                  f"{smooth.bytes / m:13.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
