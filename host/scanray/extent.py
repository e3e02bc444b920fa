"""The scene's extent and where it sits: the spec's E, and the move to the origin.

Extent. The Render spec's default bias is E/1000, E the largest side of the
axis-aligned box around the camera position, the light positions and the
bounds of every bounded object (csg operands included, planes excluded):
`extent(scene)`. Each kind says what it adds (`_extent_<name>`): a sphere
its centre +- radius, a box its eight rotated corners, a cylinder each end
+- radius on every axis (as the spec words it, a little more than the
exact bound), a triangle its vertices, a mesh the box around the world
vertices of the faces it keeps; planes and csg nodes nothing.

Origin. Fixed point has the same absolute step everywhere, so a scene far
from the origin (a table 1 km away) would spend its bits on the distance.
The compiler moves such a scene to the origin first: it subtracts a
translation T from every position (`moved`), planes included (n.p = k
becomes n.p = k - n.T), which changes nothing in the picture but the
checker, whose squares the spec counts from the user's origin; the blob
gives each checker material the phase (T_i / size) mod 2 on each axis so
the squares stay where they were (firmware/core/SCENE_BLOB.md, CHECKER).
`choose_origin` takes the centre of the box around every finite point
(camera position and look_at, lights, object bounds), on a grid of a
power of two (2^-8 of the box's size, rounded down to a power of two) so
that T is exact in the fixed-point format at the chosen scale. The
compiler moves the scene only when that makes the step at least 4 times
finer: a scene whose box holds the origin would gain at most 2 times, so
such a scene compiles as written.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import Any

import numpy as np

from .kinds import KINDS
from .scene import Box, Csg, Cylinder, Mesh, Plane, Scene, Sphere, Triangle, Vec3

Points = list[Vec3]


def box_axes(rotate: Vec3) -> tuple[Vec3, Vec3, Vec3]:
    """The columns e0, e1, e2 of R = Rz(rz) Ry(ry) Rx(rx) (degrees)."""
    ax, ay, az = (math.radians(a) for a in rotate)
    cx, sx, cy, sy, cz, sz = (math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay),
                              math.cos(az), math.sin(az))
    rows = ((cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx),
            (sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx),
            (-sy, cy * sx, cy * cx))
    return tuple((rows[0][j], rows[1][j], rows[2][j]) for j in range(3))  # type: ignore[return-value]


# ---- per kind: the points whose box the extent covers


def _extent_sphere(s: Sphere) -> Points:
    c, r = s.center, s.radius
    return [(c[0] - r, c[1] - r, c[2] - r), (c[0] + r, c[1] + r, c[2] + r)]


def _extent_plane(p: Plane) -> Points:
    return []  # unbounded: the spec leaves planes out


def _extent_triangle(t: Triangle) -> Points:
    return list(t.vertices)


def _extent_box(b: Box) -> Points:
    e = box_axes(b.rotate)
    half = [sum(abs(e[i][k]) * b.size[i] / 2 for i in range(3)) for k in range(3)]
    c = b.center
    return [(c[0] - half[0], c[1] - half[1], c[2] - half[2]),
            (c[0] + half[0], c[1] + half[1], c[2] + half[2])]


def _extent_cylinder(c: Cylinder) -> Points:
    r = c.radius
    return [(e[0] + s * r, e[1] + s * r, e[2] + s * r) for e in (c.a, c.b) for s in (-1, 1)]


def _extent_csg(n: Csg) -> Points:
    return []  # its operands are objects of their own kinds


def _extent_mesh(m: Mesh) -> Points:
    """The box around the world vertices of the faces it keeps (R30)."""
    v = m.triangles.reshape(-1, 3)
    lo, hi = v.min(axis=0), v.max(axis=0)
    return [(float(lo[0]), float(lo[1]), float(lo[2])), (float(hi[0]), float(hi[1]), float(hi[2]))]


# ---- per kind: the object with every position moved by -t


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _moved_sphere(s: Sphere, t: Vec3) -> Sphere:
    return replace(s, center=_sub(s.center, t))


def _moved_plane(p: Plane, t: Vec3) -> Plane:
    if p.point is not None:
        return replace(p, point=_sub(p.point, t))
    assert p.offset is not None
    n = p.normal
    return replace(p, offset=p.offset - (n[0] * t[0] + n[1] * t[1] + n[2] * t[2]))


def _moved_triangle(tr: Triangle, t: Vec3) -> Triangle:
    v0, v1, v2 = tr.vertices
    return replace(tr, vertices=(_sub(v0, t), _sub(v1, t), _sub(v2, t)))


def _moved_box(b: Box, t: Vec3) -> Box:
    return replace(b, center=_sub(b.center, t))


def _moved_cylinder(c: Cylinder, t: Vec3) -> Cylinder:
    return replace(c, a=_sub(c.a, t), b=_sub(c.b, t))


def _moved_csg(n: Csg, t: Vec3) -> Csg:
    return n


def _moved_mesh(m: Mesh, t: Vec3) -> Mesh:
    """Its position and every world vertex, less t (as a triangle's vertices)."""
    tris = m.triangles - np.array(t, dtype=np.float64)
    return replace(m, position=_sub(m.position, t), triangles=tris)


def _per_kind(prefix: str) -> dict[str, Callable[..., Any]]:
    return {k.name: globals()[prefix + k.name] for k in KINDS}


_EXTENT = _per_kind("_extent_")
_MOVED = _per_kind("_moved_")


def _box(points: Iterable[Vec3]) -> tuple[Vec3, Vec3] | None:
    pts = list(points)
    if not pts:
        return None
    lo = tuple(min(p[k] for p in pts) for k in range(3))
    hi = tuple(max(p[k] for p in pts) for k in range(3))
    return lo, hi  # type: ignore[return-value]


def _extent_points(scene: Scene) -> Points:
    pts: Points = [scene.camera.position]
    pts += [light.position for light in scene.lights]
    for kind in KINDS:
        for o in scene.objects[kind.name]:
            pts += _EXTENT[kind.name](o)
    return pts


def extent(scene: Scene) -> float:
    """The spec's E, in the scene's own units (0 for a camera alone)."""
    box = _box(_extent_points(scene))
    assert box is not None  # the camera is always there
    lo, hi = box
    return max(hi[k] - lo[k] for k in range(3))


def choose_origin(scene: Scene) -> Vec3:
    """The centre of the box around every finite point, on a power-of-two grid
    (2^-8 of the box's largest side, rounded down to a power of two)."""
    box = _box(_extent_points(scene) + [scene.camera.look_at])
    assert box is not None
    lo, hi = box
    side = max(hi[k] - lo[k] for k in range(3))
    if side == 0.0:
        return (0.0, 0.0, 0.0)
    grid = 2.0 ** (math.frexp(side)[1] - 9)
    return tuple(round((lo[k] + hi[k]) / 2 / grid) * grid for k in range(3))  # type: ignore[return-value]


def moved(scene: Scene, t: Vec3) -> Scene:
    """The scene with every position moved by -t (directions, sizes, colours and
    checker sizes unchanged; the checker's phase is the blob's business)."""
    cam = scene.camera
    camera = replace(cam, position=_sub(cam.position, t), look_at=_sub(cam.look_at, t))
    lights = tuple(replace(light, position=_sub(light.position, t)) for light in scene.lights)
    objects = {k.name: tuple(_MOVED[k.name](o, t) for o in scene.objects[k.name]) for k in KINDS}
    return replace(scene, camera=camera, lights=lights, objects=objects)

