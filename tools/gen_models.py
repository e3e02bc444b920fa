#!/usr/bin/env python3
"""Write the generated mesh models that scenes/ uses (`make models`).

scenes/models/knot.obj: a trefoil knot, a tube of 16 sides swept along
the curve (sin t + 2 sin 2t, cos t - 2 cos 2t, -sin 3t) in 96 steps,
3,072 triangles; the tube's frame is carried along the curve by parallel
transport (no twist), closed up by spreading the last step's rotation over
the whole loop, so the seam has no crack. Faces run counter-clockwise seen
from outside the tube (their front).

With --split N (for the speed benchmark): every face cut into four
coplanar ones by its edge midpoints, N times (the same surface, 4^N times
the faces), written to the path given with -o.

The files are written as plain OBJ (v and f lines, 6 significant digits),
deterministically: running this again gives the same bytes, and a test
checks that the checked-in file matches.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
KNOT = ROOT / "scenes" / "models" / "knot.obj"
STEPS, SIDES, TUBE = 96, 16, 0.55


def _curve(t: np.ndarray) -> np.ndarray:
    return np.stack([np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t),
                     -np.sin(3 * t)], axis=-1)


def knot() -> tuple[np.ndarray, np.ndarray]:
    """(vertices (STEPS*SIDES, 3), faces (2*STEPS*SIDES, 3)) of the knot."""
    t = np.arange(STEPS) * (2 * np.pi / STEPS)
    p = _curve(t)
    tan = _curve(t + 1e-4) - _curve(t - 1e-4)
    tan /= np.linalg.norm(tan, axis=1)[:, None]
    # parallel transport of a normal along the curve
    n = np.zeros_like(p)
    a = np.cross(tan[0], [0.0, 0.0, 1.0])
    n[0] = a / np.linalg.norm(a)
    for i in range(1, STEPS):
        v = n[i - 1] - np.dot(n[i - 1], tan[i]) * tan[i]
        n[i] = v / np.linalg.norm(v)
    # the frame after a full loop is turned by some angle about the tangent:
    # spread that over the loop
    end = n[-1] - np.dot(n[-1], tan[0]) * tan[0]
    end /= np.linalg.norm(end)
    b0 = np.cross(tan[0], n[0])
    gap = np.arctan2(np.dot(end, b0), np.dot(end, n[0]))
    verts = np.zeros((STEPS, SIDES, 3))
    for i in range(STEPS):
        b = np.cross(tan[i], n[i])
        turn = -gap * i / STEPS
        ni = np.cos(turn) * n[i] + np.sin(turn) * b
        bi = np.cross(tan[i], ni)
        ang = np.arange(SIDES) * (2 * np.pi / SIDES)
        verts[i] = p[i] + TUBE * (np.cos(ang)[:, None] * ni + np.sin(ang)[:, None] * bi)
    faces = []
    for i in range(STEPS):
        j = (i + 1) % STEPS
        for k in range(SIDES):
            m = (k + 1) % SIDES
            a_, b_, c_, d_ = i * SIDES + k, j * SIDES + k, j * SIDES + m, i * SIDES + m
            faces.append((a_, d_, c_))
            faces.append((a_, c_, b_))
    return verts.reshape(-1, 3), np.array(faces)


def outward(verts: np.ndarray, faces: np.ndarray) -> bool:
    """Whether the faces' normals point out of the tube (away from the curve)."""
    t = np.arange(STEPS) * (2 * np.pi / STEPS)
    centre = np.repeat(_curve(t), SIDES, axis=0)
    v0, v1, v2 = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    nrm = np.cross(v1 - v0, v2 - v0)
    away = v0 - centre[faces[:, 0]]
    return bool(np.all(np.einsum("ij,ij->i", nrm, away) > 0))


def split(verts: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every face cut into four coplanar ones by its edge midpoints."""
    vs = [tuple(v) for v in verts]
    index: dict[tuple[float, float, float], int] = {v: i for i, v in enumerate(vs)}

    def mid(a: int, b: int) -> int:
        m = tuple((np.array(vs[a]) + np.array(vs[b])) / 2)
        if m not in index:
            index[m] = len(vs)
            vs.append(m)
        return index[m]

    out = []
    for a, b, c in faces:
        ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
        out += [(a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca)]
    return np.array(vs), np.array(out)


def obj_text(verts: np.ndarray, faces: np.ndarray, title: str) -> str:
    lines = [f"# {title}", f"# {len(verts)} vertices, {len(faces)} faces; written by "
             "tools/gen_models.py (do not edit)"]
    lines += [f"v {x:.6g} {y:.6g} {z:.6g}" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--split", type=int, default=0, metavar="N",
                    help="cut every face into four N times (the same surface)")
    ap.add_argument("-o", "--output", type=Path, default=KNOT,
                    help=f"where to write (default {KNOT.relative_to(ROOT)})")
    args = ap.parse_args()
    v, f = knot()
    assert outward(v, f), "faces must face out of the tube"
    title = "trefoil knot tube, 96 x 16 quads as triangles"
    for _ in range(args.split):
        v, f = split(v, f)
    if args.split:
        title += f", every face split in four {args.split} time(s)"
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(obj_text(v, f, title))
    print(f"{args.output}: {len(v)} vertices, {len(f)} faces")
    return 0


if __name__ == "__main__":
    sys.exit(main())
