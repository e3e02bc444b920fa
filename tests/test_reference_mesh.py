"""The reference renderer's [[mesh]] (render-spec version 3) on hand-made cases.

A mesh is defined as "every face is a triangle of the triangle rule", so the
strongest check is that a flat mesh and the same faces given as [[triangle]]
objects render bit-identically; the smooth normals are checked against the
spec's formula worked out by hand on a two-face roof, and against the
analytic sphere on a finely tessellated one. Every mesh file is written into
tmp_path by the test itself (OBJ by hand, STL by numpy-stl or by struct).
"""
from __future__ import annotations

import math
import re
import struct
import time
from pathlib import Path

import numpy as np
import pytest

from reference import SceneError, load_scene, render
from reference.harness import compare
from reference.render import _face_hits, _faces, _MeshTree, _Objects, primary_rays, shade
from reference.scene import rotation


def write_obj(path: Path, verts: list | np.ndarray, faces: list | np.ndarray) -> Path:
    """A plain OBJ: one `v` line a vertex (shortest round-trip repr), `f` lines from 1."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(verts, dtype=float).tolist()]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in np.asarray(faces).tolist()]
    path.write_text("\n".join(lines) + "\n")
    return path


def fan(faces: list[list[int]]) -> list[tuple[int, int, int]]:
    """The spec's fanning of polygons: (v0, v1, v2), (v0, v2, v3), ..."""
    return [(f[0], f[k], f[k + 1]) for f in faces for k in range(1, len(f) - 1)]


def cast(doc: dict, origins: list, dirs: list):  # noqa: ANN201 - (_Objects, Hit)
    """The reference's nearest hit for rays given by hand (directions normalised here)."""
    objs = _Objects(load_scene(doc))
    o = np.array(origins, dtype=float)
    d = np.array(dirs, dtype=float)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return objs, objs.hit(o, d)


CAMERA = {"position": [0.0, 0.0, 9.0], "look_at": [0.0, 0.0, 0.0]}


# --- (a) a flat mesh is its faces as triangles ---------------------------------------------

# A pyramid on a square base (base as one quad, fanned) and, beside it, a quad
# whose normal points away from the camera: hidden when one-sided.
PYR_V = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0, 0, 1.25],
         [1.5, 1.5, 0.25], [1.5, 2.5, 0.25], [2.5, 2.5, 1.25], [2.5, 1.5, 1.25]]
PYR_F = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [0, 3, 2, 1], [5, 6, 7, 8]]

# The same file text with every index form of the format: "i", "i/t", "i//n",
# "i/t/n", negative indices, comments and ignored line kinds.
PYR_OBJ = """\ufeff# pyramid and a quad
o pyramid
v -1 -1 0
v 1 -1 0
v 1 1 0
v -1 1 0
v 0 0 1.25
vt 0 0
vn 0 0 1
f 1 2/1 5//1
f 2/1/1 3 5
s off
f -3 -2 -1
f 4 1 5   # a comment after a face
usemtl stone
f 1 4 3 2
v 1.5 1.5 0.25
v 1.5 2.5 0.25
v 2.5 2.5 1.25
v 2.5 1.5 1.25
f -4 -3 -2 -1
"""


def pyramid_scene(**obj: object) -> dict:
    return {
        "render": {"width": 48, "height": 40, "max_bounces": 2, "ambient": 0.15},
        "camera": {"position": [1.0, -4.0, 3.0], "look_at": [0.6, 0.4, 0.4], "fov": 50},
        "light": [{"position": [3.0, -2.0, 5.0], "intensity": 0.8},
                  {"position": [-4.0, -1.0, 2.0], "color": "#80a0ff", "intensity": 0.5}],
        "plane": [{"normal": [0, 0, 1], "offset": -0.25,
                   "checker": ["#f0f0f0", "#303030"], "checker_size": 0.5}],
        **obj,
    }


PYR_MAT = {"color": "#c06030", "specular": 0.6, "shininess": 12, "reflect": 0.25,
           "transparency": 0.5}


@pytest.mark.parametrize("double_sided", [True, False])
def test_flat_mesh_is_bit_identical_to_its_triangles(tmp_path: Path,
                                                     double_sided: bool) -> None:
    # Half-transparent and reflecting: primary, shadow (kt per face crossed),
    # reflected and straight-on transmitted rays all meet the faces.
    (tmp_path / "pyr.obj").write_text(PYR_OBJ, encoding="utf-8")
    mesh = pyramid_scene(mesh=[{"file": str(tmp_path / "pyr.obj"),
                                "double_sided": double_sided, **PYR_MAT}])
    tris = pyramid_scene(triangle=[{"vertices": [PYR_V[i] for i in f],
                                    "double_sided": double_sided, **PYR_MAT}
                                   for f in fan(PYR_F)])
    sm, st = load_scene(mesh), load_scene(tris)
    assert sm.meshes[0].verts.tolist() == [[PYR_V[i] for i in f] for f in fan(PYR_F)]
    assert sm.bias == st.bias
    a, b = render(mesh), render(tris)
    assert np.array_equal(a, b)
    assert len(np.unique(a.reshape(-1, 3), axis=0)) > 100  # the picture shows something


def test_one_sided_mesh_hides_faces_seen_from_behind(tmp_path: Path) -> None:
    (tmp_path / "pyr.obj").write_text(PYR_OBJ, encoding="utf-8")
    base = pyramid_scene(mesh=[{"file": "pyr.obj", "double_sided": False}])
    two = pyramid_scene(mesh=[{"file": "pyr.obj"}])
    sc1, sc2 = load_scene(base, base_dir=tmp_path), load_scene(two, base_dir=tmp_path)
    # The quad beside the pyramid faces away from the camera: (v1−v0)×(v2−v0) of its first
    # fan triangle is (0, 1, 0)×(1, 1, 1) = (1, 0, −1), and the camera sits at −y, +z.
    o = np.array([[1.0, -4.0, 3.0]])
    d = np.array([[2.0, 2.0, 0.75]]) - o
    d /= np.linalg.norm(d)
    assert _Objects(sc2).hit(o, d).sid[0] == 1         # the mesh (after the plane)
    assert _Objects(sc1).hit(o, d).sid[0] == 0         # through it to the floor
    assert not np.array_equal(render(sc1), render(sc2))


# --- (b) a smooth sphere mesh against the analytic sphere ----------------------------------


def icosphere(level: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit icosphere: the icosahedron, each face split in four `level` times, every new
    vertex pushed out to the sphere. 20·4^level faces, wound outwards."""
    g = (1 + 5**0.5) / 2
    v = [np.array(p, float) for p in
         [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g), (0, -1, -g),
          (0, 1, -g), (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]]
    v = [p / np.linalg.norm(p) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]

    def middle(a: int, b: int, mid: dict[tuple[int, int], int]) -> int:
        key = (min(a, b), max(a, b))
        if key not in mid:  # an edge's midpoint is made once, shared by its two faces
            p = v[a] + v[b]
            v.append(p / np.linalg.norm(p))
            mid[key] = len(v) - 1
        return mid[key]

    for _ in range(level):
        mid: dict[tuple[int, int], int] = {}
        nf = []
        for a, b, c in f:
            ab, bc, ca = middle(a, b, mid), middle(b, c, mid), middle(c, a, mid)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return np.array(v), np.array(f)


SPHERE_SCENE = {
    "render": {"width": 240, "height": 240, "ambient": 0.1},
    "camera": {"position": [0.0, 0.5, 4.0], "look_at": [0.0, 0.0, 0.0], "fov": 40},
    "light": [{"position": [4.0, 5.0, 6.0], "intensity": 0.8},
              {"position": [-5.0, 1.0, 3.0], "intensity": 0.4}],
}
SPHERE_MAT = {"color": "#d08040", "specular": 0.4, "shininess": 16}
# Measured: 58.1 dB in the interior (max error 2 steps) with 5120 faces; the same
# mesh flat-shaded gives 43.3 dB.
SMOOTH_SPHERE_PSNR_MIN = 56.0


@pytest.mark.slow
def test_smooth_sphere_mesh_matches_the_analytic_sphere(tmp_path: Path) -> None:
    v, f = icosphere(4)
    assert len(f) == 5120
    write_obj(tmp_path / "ball.obj", v, f)
    sphere = render({**SPHERE_SCENE, "sphere": [{"center": [0, 0, 0], "radius": 1,
                                                 **SPHERE_MAT}]})
    t0 = time.perf_counter()
    smooth = render({**SPHERE_SCENE, "mesh": [{"file": str(tmp_path / "ball.obj"),
                                               "smooth": True, **SPHERE_MAT}]})
    took = time.perf_counter() - t0
    flat = render({**SPHERE_SCENE, "mesh": [{"file": str(tmp_path / "ball.obj"),
                                             **SPHERE_MAT}]})
    # Interior: pixels whose primary ray passes within 0.95 of the centre, away from the
    # silhouette (where the polygon outline differs by design).
    o, d = primary_rays(load_scene(SPHERE_SCENE), 240, 240)
    tca = -np.einsum("ij,ij->i", o, d)
    inner = (np.einsum("ij,ij->i", o, o) - tca * tca < 0.95**2).reshape(240, 240)
    assert inner.sum() > 15000
    got = compare(smooth[inner][None], sphere[inner][None])
    faceted = compare(flat[inner][None], sphere[inner][None])
    print(f"smooth sphere mesh, 5120 faces at 240x240: {took:.1f} s; interior "
          f"{got.line()}; flat-shaded {faceted.psnr:.1f} dB")
    assert got.psnr >= SMOOTH_SPHERE_PSNR_MIN
    assert got.max_err <= 4
    assert faceted.psnr < got.psnr - 10  # the smoothing is what makes the match


# --- (c) placement: p = position + R·(scale ⊙ p_file) --------------------------------------

# (v1 − v0) × (v2 − v0) = (−1, 2, 0) × (−1, 0, 3) = (6, 3, 2), of length 7.
TRI = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]]


@pytest.mark.parametrize(
    ("keys", "want"),
    [
        ({}, TRI),
        ({"scale": 2}, [[2, 0, 0], [0, 4, 0], [0, 0, 6]]),
        ({"scale": [1, 2, 0.5]}, [[1, 0, 0], [0, 4, 0], [0, 0, 1.5]]),
        ({"rotate": [90, 0, 0]}, [[1, 0, 0], [0, 0, 2], [0, -3, 0]]),    # +y → +z, +z → −y
        ({"rotate": [0, 90, 0]}, [[0, 0, -1], [0, 2, 0], [3, 0, 0]]),    # +z → +x, +x → −z
        ({"rotate": [0, 0, 90]}, [[0, 1, 0], [-2, 0, 0], [0, 0, 3]]),    # +x → +y, +y → −x
        # About x first, then z: (0, 2, 0) → (0, 0, 2) → (0, 0, 2); z first would give
        # (−2, 0, 0).
        ({"rotate": [90, 0, 90]}, [[0, 1, 0], [0, 0, 2], [3, 0, 0]]),
        ({"position": [1, -2, 3], "scale": 2, "rotate": [0, 0, 90]},
         [[1, 0, 3], [-3, -2, 3], [1, -2, 9]]),
        ({"position": [0.5, 0, -1], "scale": [2, 1, 1]}, [[2.5, 0, -1], [0.5, 2, -1],
                                                          [0.5, 0, 2]]),
    ],
)
def test_placement_against_hand_computed_vertices(tmp_path: Path, keys: dict,
                                                  want: list) -> None:
    write_obj(tmp_path / "t.obj", TRI, [[0, 1, 2]])
    sc = load_scene({"camera": CAMERA, "mesh": [{"file": "t.obj", **keys}]}, base_dir=tmp_path)
    got = sc.meshes[0].verts[0]
    assert np.allclose(got, want, rtol=0, atol=1e-12), got.tolist()
    if "rotate" not in keys:
        assert got.tolist() == want  # exact: no rotation, only exact products and sums


def test_placed_mesh_renders_like_the_placed_triangle(tmp_path: Path) -> None:
    # Position and scale in powers of two place the face exactly, so the picture is that
    # of a [[triangle]] at the hand-computed vertices, bit for bit; its normal is still
    # normalize((v1 − v0) × (v2 − v0)) of the placed face.
    write_obj(tmp_path / "t.obj", TRI, [[0, 1, 2]])
    base = {"render": {"width": 24, "height": 24},
            "camera": {"position": [3.0, 2.0, 6.0], "look_at": [0.5, 0.5, 0.5]},
            "light": [{"position": [4.0, 4.0, 4.0]}]}
    mesh = {**base, "mesh": [{"file": str(tmp_path / "t.obj"), "position": [0.5, -0.25, 0],
                              "scale": [0.5, 0.25, 0.5], "color": "#40c080"}]}
    placed = [[1.0, -0.25, 0.0], [0.5, 0.25, 0.0], [0.5, -0.25, 1.5]]
    tri = {**base, "triangle": [{"vertices": placed, "color": "#40c080"}]}
    assert np.array_equal(render(mesh), render(tri))
    _, h = cast(mesh, [[0.6, -0.1, 9.0]], [[0, 0, -1]])
    a, b = np.subtract(placed[1], placed[0]), np.subtract(placed[2], placed[0])
    n = np.cross(a, b) / np.linalg.norm(np.cross(a, b))
    assert h.ng[0].tolist() == pytest.approx(n.tolist()) and np.isfinite(h.t[0])


def test_mesh_counts_in_the_default_bias(tmp_path: Path) -> None:
    # E: the box around the camera (0, 0, 0) and the world vertices (11, 0, 0),
    # (10, 2, 0), (10, 0, 3) is 11 × 2 × 3, so bias = 11/1000.
    write_obj(tmp_path / "t.obj", TRI, [[0, 1, 2]])
    doc = {"camera": {"position": [0, 0, 0], "look_at": [1, 0, 0]},
           "mesh": [{"file": str(tmp_path / "t.obj"), "position": [10, 0, 0]}]}
    assert load_scene(doc).bias == pytest.approx(0.011)


# --- (d) STL, binary and ASCII ------------------------------------------------------------

# A smooth "gem" in eighths (exact in float32): apex, a ring of four, a lower apex.
GEM_V = [[0, 0, 1.25], [1, 0, 0.25], [0, 1, 0.375], [-1, 0, 0.25], [0, -1, 0.125],
         [0.125, 0, -0.75]]
GEM_F = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [5, 2, 1], [5, 3, 2], [5, 4, 3],
         [5, 1, 4]]


def gem_scene(file: Path) -> dict:
    return {"render": {"width": 40, "height": 40, "ambient": 0.1},
            "camera": {"position": [1.5, -3.0, 2.0], "look_at": [0.0, 0.0, 0.25]},
            "light": [{"position": [2.0, -3.0, 4.0]}],
            "mesh": [{"file": str(file), "smooth": True, "rotate": [10, 20, 30],
                      "color": "#a0c0e0", "specular": 0.5}]}


def write_stl_by_hand(path: Path, tris: np.ndarray, header: bytes) -> Path:
    """Binary STL: 80-byte header, uint32 count, per facet normal, three vertices, uint16."""
    out = [header.ljust(80, b" "), struct.pack("<I", len(tris))]
    for t in tris:
        out.append(struct.pack("<12fH", 0, 0, 0, *t.reshape(-1).tolist(), 0))
    path.write_bytes(b"".join(out))
    return path


def test_stl_binary_and_ascii_read_the_same_picture_as_obj(tmp_path: Path) -> None:
    from stl import Mode
    from stl import mesh as stl_mesh

    tris = np.array(GEM_V, dtype=float)[np.array(GEM_F)]
    write_obj(tmp_path / "gem.obj", GEM_V, GEM_F)
    m = stl_mesh.Mesh(np.zeros(len(tris), dtype=stl_mesh.Mesh.dtype))
    m.vectors[:] = tris
    m.save(str(tmp_path / "bin.stl"), mode=Mode.BINARY)
    m.save(str(tmp_path / "asc.STL"), mode=Mode.ASCII)  # the extension in any case
    assert (tmp_path / "asc.STL").read_bytes().lstrip().lower().startswith(b"solid")
    # A binary file whose header starts with "solid", as some writers make them.
    write_stl_by_hand(tmp_path / "solid.stl", tris, b"solid but binary")
    want = render(gem_scene(tmp_path / "gem.obj"))
    obj_scene = load_scene(gem_scene(tmp_path / "gem.obj"))
    for name in ("bin.stl", "asc.STL", "solid.stl"):
        sc = load_scene(gem_scene(tmp_path / name))
        # STL shares no vertices; the smooth normals merge by position all the same.
        assert np.array_equal(sc.meshes[0].verts, obj_scene.meshes[0].verts), name
        assert np.array_equal(sc.meshes[0].vnormals, obj_scene.meshes[0].vnormals), name
        assert np.array_equal(render(sc), want), name
    assert len(np.unique(want.reshape(-1, 3), axis=0)) > 50


# --- (e) smooth normals on a two-face roof --------------------------------------------------

# Ridge R0 (0, 1, 0)–R1 (0, 1, −2), eaves L0 (−1, 0, 0) and E0 (1, 0, 0).
# F0 = (L0, R0, R1): (1, 1, 0) × (1, 1, −2) = (−2, 2, 0), n = (−1, 1, 0)/√2.
# F1 = (R0, E0, R1): (1, −1, 0) × (0, 0, −2) = (2, 2, 0), n = (1, 1, 0)/√2.
# Vertex normals: L0 (−1, 1, 0)/√2 (F0 alone); R0 and R1 normalize((−2, 2, 0) + (2, 2, 0))
# = (0, 1, 0); E0 (1, 1, 0)/√2.
# At q = (−0.5, 0.5, −0.5) on F0, |(v1 − v0) × (v2 − v0)| = 2√2 and
#   b0 = ((R1 − R0) × (q − R0))·n / 2√2 = (0, 0, −2) × (−½, −½, −½) = (−1, 1, 0) → √2/2√2 = ½
#   b1 = ((L0 − R1) × (q − R1))·n / 2√2 = (−1, −1, 2) × (−½, −½, 3/2) = (−½, ½, 0) → ¼
#   b2 = ((R0 − L0) × (q − L0))·n / 2√2 = (1, 1, 0) × (½, ½, −½) = (−½, ½, 0) → ¼
# mix = ½ (−1, 1, 0)/√2 + ¼ (0, 1, 0) + ¼ (0, 1, 0) = (−√2/4, √2/4 + ½, 0), whose
# direction is (−sin 22.5°, cos 22.5°, 0): halfway between the face and the ridge.
ROOF_V = [[-1, 0, 0], [0, 1, 0], [0, 1, -2], [1, 0, 0]]
ROOF_F = [[0, 1, 2], [1, 3, 2]]
Q = [-0.5, 0.5, -0.5]
S22, C22 = math.sin(math.radians(22.5)), math.cos(math.radians(22.5))


def roof(tmp_path: Path, smooth: bool = True, **extra: object) -> dict:
    write_obj(tmp_path / "roof.obj", ROOF_V, ROOF_F)
    return {"render": {"width": 4, "height": 4, "ambient": 0.0, "max_bounces": 0},
            "camera": CAMERA,
            "mesh": [{"file": str(tmp_path / "roof.obj"), "smooth": smooth,
                      "color": "#ffffff", "specular": 0.5, "shininess": 1}], **extra}


def test_roof_vertex_and_shading_normals(tmp_path: Path) -> None:
    doc = roof(tmp_path)
    vn = load_scene(doc).meshes[0].vnormals
    r = 1 / math.sqrt(2)
    assert vn[0] == pytest.approx(np.array([[-r, r, 0], [0, 1, 0], [0, 1, 0]]))
    assert vn[1] == pytest.approx(np.array([[0, 1, 0], [r, r, 0], [0, 1, 0]]))
    above = [Q[0], Q[1] + 5, Q[2]]
    below = [Q[0], Q[1] - 5, Q[2]]
    _, h = cast(doc, [above, below], [[0, -1, 0], [0, 1, 0]])
    assert h.t.tolist() == pytest.approx([5.0, 5.0])
    for i in range(2):  # stored unflipped, whichever side the ray came from
        assert h.ng[i].tolist() == pytest.approx([-r, r, 0])
        assert h.ns[i].tolist() == pytest.approx([-S22, C22, 0])
    # Flat, the shading normal is the face's.
    _, hf = cast(roof(tmp_path, smooth=False), [above], [[0, -1, 0]])
    assert hf.ns[0].tolist() == pytest.approx([-r, r, 0])
    # Next to the ridge (b0 about 1e-7) the shading normal is the ridge's, (0, 1, 0).
    _, hr = cast(doc, [[-1e-7, 6, -1]], [[0, -1, 0]])
    assert hr.ns[0].tolist() == pytest.approx([0, 1, 0], abs=1e-6)


def test_vertices_merge_by_world_position_and_cancelling_normals_fall_back(
        tmp_path: Path) -> None:
    # The roof again, each face with vertices of its own, the ridge spelled "-0" once:
    # the same positions, so the same vertex normals as the shared file.
    text = ("v -1 0 0\nv 0 1 0\nv 0 1 -2\nv -0 1 0\nv 1 0 0\nv -0.0 1 -2\n"
            "f 1 2 3\nf 4 5 6\n")
    (tmp_path / "split.obj").write_text(text)
    shared = load_scene(roof(tmp_path)).meshes[0].vnormals
    split = load_scene({"camera": CAMERA, "mesh": [{"file": str(tmp_path / "split.obj"),
                                                    "smooth": True}]}).meshes[0].vnormals
    assert np.array_equal(split, shared)
    # A face and its reverse on the same vertices: every vertex sum is the zero vector, so
    # the mix is zero and the shading normal is the geometric one (R27).
    write_obj(tmp_path / "two.obj", [[-1, -1, 0], [1, -1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 1]])
    doc = {"camera": CAMERA, "mesh": [{"file": str(tmp_path / "two.obj"), "smooth": True}]}
    assert not load_scene(doc).meshes[0].vnormals.any()
    _, h = cast(doc, [[0.1, 0, 5]], [[0, 0, -1]])
    assert h.ns[0].tolist() == h.ng[0].tolist() == [0.0, 0.0, 1.0]


def light_term(tmp_path: Path, light: list, ray_from: list, shadows: bool = True,
               smooth: bool = True) -> float:
    """The local colour (one channel: white) at q for one light, rays cast at q."""
    doc = roof(tmp_path, smooth, light=[{"position": light}],
               render={"width": 4, "height": 4, "ambient": 0.0, "shadows": shadows})
    objs, h = cast(doc, [ray_from], [np.subtract(Q, ray_from).tolist()])
    o = np.array([ray_from], float)
    d = (np.array([Q]) - o) / np.linalg.norm(np.subtract(Q, ray_from))
    p = o + h.t[:, None] * d
    col, n, m = shade(load_scene(doc), objs, h.sid, p, d, h.ng, h.ns)
    assert np.allclose(p, [Q])
    return float(col[0, 0])


def test_roof_lighting_uses_the_shading_normal(tmp_path: Path) -> None:
    r = 1 / math.sqrt(2)
    # Light straight above q, ray straight down: n·l = cos 22.5° (the face would give
    # 1/√2); m = d − 2(d·n)n = (0, −1, 0) + 2 cos 22.5°(−sin 22.5°, cos 22.5°, 0)
    # = (−1/√2, 1/√2, 0), so m·l = 1/√2 (the face would give m = (−1, 0, 0), m·l = 0).
    up = [Q[0], Q[1] + 10, Q[2]]
    assert light_term(tmp_path, up, up) == pytest.approx(C22 + 0.5 * r)
    assert light_term(tmp_path, up, up, smooth=False) == pytest.approx(r + 0.0)
    # From below both normals flip: the same numbers for a light below.
    down = [Q[0], Q[1] - 10, Q[2]]
    assert light_term(tmp_path, down, down) == pytest.approx(C22 + 0.5 * r)
    # l ∝ (−1, −½, 0): the face sees it (n_geom·l ∝ (1 − ½)/√2 > 0) but the shading
    # normal does not (−(−sin 22.5°) − ½ cos 22.5° < 0): it adds nothing.
    grazing = (np.array(Q) + 10 * np.array([-1, -0.5, 0])).tolist()
    assert light_term(tmp_path, grazing, up, shadows=False) == 0.0
    assert light_term(tmp_path, grazing, up, shadows=False, smooth=False) > 0.0
    # l ∝ (1, ½, 0): behind the face (n_geom·l < 0) yet n_s·l = (−sin + ½ cos)/|l| > 0. The
    # light counts with n_s·l when shadows are off; with shadows the ray from p + bias·n_geom
    # crosses the face itself on the way, so it is blocked.
    behind = np.array([1, 0.5, 0]) / math.hypot(1, 0.5)
    ndl = -S22 * behind[0] + C22 * behind[1]
    m = np.array([-r, r, 0])  # the mirror direction for the ray straight down, above
    spec = 0.5 * max(0.0, float(m @ behind))
    light = (np.array(Q) + 10 * behind).tolist()
    assert light_term(tmp_path, light, up, shadows=False) == pytest.approx(ndl + spec)
    assert light_term(tmp_path, light, up, shadows=True) == 0.0


def test_checker_and_offsets_keep_the_geometric_normal(tmp_path: Path) -> None:
    # The checker axis is argmax |n_geom|: F0's (−1, 1, 0)/√2 is a tie, so axis x and the
    # squares run in (y, z); the smooth normal at q, (−sin 22.5°, cos 22.5°, 0), would
    # pick y and squares in (x, z). At q: floor(0.5) + floor(−0.5) = −1 (odd: B) by the
    # geometric rule, floor(−0.5) + floor(−0.5) = −2 (even: A) by the smooth one.
    doc = roof(tmp_path)
    doc["mesh"][0].update(checker=["#ff0000", "#0000ff"], checker_size=1.0)
    doc["render"] = {"width": 4, "height": 4, "ambient": 1.0, "max_bounces": 0}
    objs, h = cast(doc, [[Q[0], 5.5, Q[2]]], [[0, -1, 0]])
    p = np.array([Q])
    col, n, _ = shade(load_scene(doc), objs, h.sid, p, np.array([[0.0, -1.0, 0.0]]),
                      h.ng, h.ns)
    assert col[0].tolist() == [0.0, 0.0, 1.0]
    r = 1 / math.sqrt(2)
    assert n[0].tolist() == pytest.approx([-r, r, 0])  # offsets: the geometric facing normal


# --- kind order, ties, transmission, shadows -----------------------------------------------


def test_mesh_loses_ties_to_every_other_kind_and_earlier_meshes(tmp_path: Path) -> None:
    # One face in the plane z = 0, as a plane, a triangle and two meshes: the ray along −z
    # meets all at t = 5; the plane wins, then the triangle, then the first mesh.
    face = [[-1, -1, 0], [1, -1, 0], [0, 1, 0]]
    write_obj(tmp_path / "f.obj", face, [[0, 1, 2]])
    m = {"file": str(tmp_path / "f.obj")}
    plane = {"normal": [0, 0, 1]}
    tri = {"vertices": face}
    box = {"center": [0, 0, -1], "size": [4, 4, 2]}  # its top face is z = 0
    for objs in ({"plane": [plane], "triangle": [tri], "mesh": [m, m]},
                 {"triangle": [tri], "mesh": [m, m]},
                 {"box": [box], "mesh": [m]},
                 {"mesh": [m, m]}):
        _, h = cast({"camera": CAMERA, **objs}, [[0, 0, 5]], [[0, 0, -1]])
        assert h.t[0] == 5.0 and h.sid[0] == 0, list(objs)
    # Between meshes, the earlier in the file: the red one, in either order.
    red = {**m, "color": "#ff0000"}
    for meshes in ([red, m], [m, red]):
        objs, h = cast({"camera": CAMERA, "mesh": meshes}, [[0, 0, 5]], [[0, 0, -1]])
        want = [1.0, 0.0, 0.0] if meshes[0] is red else [0.8**2] * 3  # #cccccc decoded
        assert objs.color[h.sid[0]].tolist() == pytest.approx(want)


def test_tie_between_faces_goes_to_the_lower_face(tmp_path: Path) -> None:
    # A face and its reverse coincide: equal t, so the first in the file gives the normal.
    face = [[-1, -1, 0], [1, -1, 0], [0, 1, 0]]
    for order, nz in (([[0, 1, 2], [0, 2, 1]], 1.0), ([[0, 2, 1], [0, 1, 2]], -1.0)):
        write_obj(tmp_path / "two.obj", face, order)
        _, h = cast({"camera": CAMERA, "mesh": [{"file": str(tmp_path / "two.obj")}]},
                    [[0.1, 0, 5], [0.1, 0, -5]], [[0, 0, -1], [0, 0, 1]])
        assert h.ng[:, 2].tolist() == [nz, nz]


def cube_obj(path: Path, half: float = 0.5, center: tuple = (0, 0, 0)) -> Path:
    """A closed cube of 6 outward quads (12 faces after fanning)."""
    c = np.array(center, float)
    v = [c + half * np.array([x, y, z]) for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)]
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2],
             [1, 3, 7, 5]]
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.array(v).tolist()]
    lines += ["f " + " ".join(str(i + 1) for i in q) for q in quads]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_mesh_is_thin_and_shadow_rays_count_every_face(tmp_path: Path) -> None:
    cube_obj(tmp_path / "cube.obj")
    doc = {"camera": CAMERA, "mesh": [{"file": str(tmp_path / "cube.obj"),
                                       "transparency": 0.5, "ior": 2.0}]}
    sc = load_scene(doc)
    assert len(sc.meshes[0].verts) == 12
    # Outward winding: from +z the ray meets the face z = 0.5 with n = +z.
    objs, h = cast(doc, [[0.1, 0.2, 5]], [[0, 0.01, -1]])
    assert h.ng[0].tolist() == pytest.approx([0, 0, 1]) and not h.solid[0]
    # Shadow rays: through the cube (in and out: 0.5²), from inside (one face: 0.5),
    # stopping short of it (1), and down the cube's axis, through the diagonal that each
    # of the top and bottom quads is fanned along: edges are inside, so both faces of
    # each quad count (exactly, in these numbers), 0.5⁴.
    o = np.array([[0.1, 0.2, 5.0], [0.1, 0.2, 0.0], [0.1, 0.2, 5.0], [0.0, 0.0, 5.0]])
    d = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])
    dist = np.array([10.0, 10.0, 4.0, 10.0])
    assert objs.transmittance(o, d, dist).tolist() == [0.25, 0.5, 1.0, 0.0625]
    # One-sided: only faces whose normal opposes the ray count (the near face).
    one = load_scene({**doc, "mesh": [{**doc["mesh"][0], "double_sided": False}]})
    assert _Objects(one).transmittance(o[:1], d[:1], dist[:1]).tolist() == [0.5]


def test_transparent_mesh_passes_rays_straight_on(tmp_path: Path) -> None:
    # A pane mesh of ior 2.5 before a small red triangle, seen obliquely: the ray goes
    # straight on through it and meets the triangle (refracted, it would miss).
    write_obj(tmp_path / "pane.obj", [[-2, -2, 1], [2, -2, 1], [2, 2, 1], [-2, 2, 1]],
              [[0, 1, 2, 3]])
    doc = {"render": {"width": 1, "height": 1, "ambient": 1.0, "max_bounces": 1,
                      "shadows": False},
           "camera": {"position": [2.3, 0.2, 5.0], "look_at": [0.3, 0.2, -1.0], "fov": 1},
           "mesh": [{"file": "pane.obj", "transparency": 1.0, "ior": 2.5, "color": "#000000"}],
           "triangle": [{"vertices": [[0.25, 0.15, -1], [0.35, 0.15, -1], [0.3, 0.25, -1]],
                         "color": "#ff0000"}]}
    assert render(load_scene(doc, base_dir=tmp_path))[0, 0].tolist() == [255, 0, 0]


def test_tree_culling_changes_nothing() -> None:
    # A soup of random faces (a mesh's tree) against testing every face in order.
    rng = np.random.default_rng(5)
    centers = rng.uniform(-2, 2, (600, 1, 3))
    verts = centers + rng.normal(scale=0.3, size=(600, 3, 3))
    from reference.scene import MATERIAL_DEFAULTS, Mesh, _make_material
    mat = _make_material(dict(MATERIAL_DEFAULTS), "m")
    for ds in (True, False):
        tree = _MeshTree(Mesh(verts, ds, mat), 0)
        f = _faces(verts[:, 0], verts[:, 1], verts[:, 2])
        o = rng.uniform(-4, 4, (3000, 3))
        # Aim a third of the rays exactly at vertices and a third at edge midpoints.
        aim = rng.uniform(-2, 2, (3000, 3))
        aim[:1000] = verts[rng.integers(0, 600, 1000), rng.integers(0, 3, 1000)]
        k = rng.integers(0, 600, 1000)
        aim[1000:2000] = (verts[k, 0] + verts[k, 1]) / 2
        d = aim - o
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        t_all = _face_hits(o[:, None, :], d[:, None, :], f.n[None], f.k[None],
                           [e[None] for e in f.e], [a[None] for a in f.ae], ds)
        t, face = tree.nearest(o, d)
        want_f = np.where(np.isfinite(t_all.min(axis=1)), np.argmin(t_all, axis=1), -1)
        assert np.array_equal(t, t_all.min(axis=1))
        assert np.array_equal(face, want_f)
        dist = rng.uniform(0, 8, 3000)
        want_c = (t_all < dist[:, None]).sum(axis=1)
        assert np.array_equal(tree.crossings(o, d, dist), want_c)
        assert (want_c > 1).sum() > 100


# --- reading files --------------------------------------------------------------------------


def test_obj_reader_forms_and_zero_area_faces(tmp_path: Path) -> None:
    text = ("v 0 0 0\nv 1 0 0 1.0 0.5 0.5 0.5\nv 0 1 0\nv 1e0 1E0 0\n"
            "f 1 2 3 4\n"                 # fanned: (1,2,3), (1,3,4)
            "f 1 2 2\n"                    # repeated vertex: zero area, dropped
            "v 2 2 0\nf 1 4 5\n"           # collinear: zero area, dropped
            "f -5 6 -3\nv 0 0 1\n")        # 6 is defined on the next line
    (tmp_path / "m.obj").write_bytes(text.replace("\n", "\r\n").encode())
    sc = load_scene({"camera": CAMERA, "mesh": [{"file": "m.obj"}]}, base_dir=tmp_path)
    m = sc.meshes[0]
    assert m.verts.tolist() == [[[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                                [[0, 0, 0], [0, 1, 0], [1, 1, 0]],
                                [[0, 0, 0], [0, 0, 1], [0, 1, 0]]]
    assert m.dropped == 2


def test_nearly_collinear_face_is_dropped_by_the_relative_rule(tmp_path: Path) -> None:
    # |cross| / longest² is about 1e-13 (dropped) or 1e-11 (kept), at any scale.
    for big in (1.0, 1e6):
        for eps, kept in ((1e-13, 1), (1e-11, 2)):
            v = np.array([[0, 0, 0], [1, 0, 0], [2, eps, 0], [0, 1, 0]]) * big
            write_obj(tmp_path / "s.obj", v, [[0, 1, 2], [0, 1, 3]])
            doc = {"camera": CAMERA, "mesh": [{"file": str(tmp_path / "s.obj")}]}
            assert len(load_scene(doc).meshes[0].verts) == kept, (big, eps)


@pytest.mark.parametrize(
    ("mesh", "text", "where"),
    [
        ({"file": "missing.obj"}, None, r"mesh\[0\]\.file: .*missing\.obj: no such mesh file"),
        ({"file": "m.ply"}, "", r"mesh\[0\].file: .*\.obj or \.stl"),
        ({}, "", r"mesh\[0\].file: required"),
        ({"file": "m.obj", "scale": 0}, "f 1 2 3\n", r"mesh\[0\].scale: must be > 0"),
        ({"file": "m.obj", "scale": [1, -1, 1]}, "", r"mesh\[0\].scale"),
        ({"file": "m.obj", "scale": [1, 1]}, "", r"mesh\[0\].scale"),
        ({"file": "m.obj", "rotate": 90}, "", r"mesh\[0\].rotate"),
        ({"file": "m.obj", "smooth": 1}, "", r"mesh\[0\].smooth"),
        ({"file": "m.obj", "normals": True}, "", r"mesh\[0\].normals: unknown key"),
        ({"file": "m.obj", "material": "nope"}, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
         r"mesh\[0\].material"),
        ({"file": "m.obj"}, "v 0 0 0\n", "no faces"),
        ({"file": "m.obj"}, "v 0 0 0\nv 1 0 0\nf 1 2\n", "line 3: .*three vertices"),
        ({"file": "m.obj"}, "v 0 0\n", "line 1: .*three coordinates"),
        ({"file": "m.obj"}, "v 0 0 nan\n", "line 1: bad number"),
        ({"file": "m.obj"}, "v 0 0 1e999\n", "line 1: .*not finite"),
        ({"file": "m.obj"}, "v 0 0 0\nf 0 1 1\n", "line 2: vertex index 0"),
        ({"file": "m.obj"}, "v 0 0 0\nf 1 1 4\n", "line 2: index 4 but the file has 1"),
        ({"file": "m.obj"}, "v 0 0 0\nf -2 1 1\n", "line 2: index -2 reaches before"),
        ({"file": "m.obj"}, "v 0 0 0\nf 1/ 1 1\n", "line 2: bad face vertex '1/'"),
        ({"file": "m.obj"}, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "zero area"),
        ({"file": "m.stl"}, "solid x\nfacet oops\n", r"mesh\[0\].file: .*no faces"),
        ({"file": "m.stl"}, "", r"mesh\[0\].file: .*binary STL of 0 bytes"),
        ({"file": "m.stl"}, "abc", r"mesh\[0\].file: .*binary STL of 3 bytes"),
    ],
)
def test_mesh_errors_name_the_key(tmp_path: Path, mesh: dict, text: str | None,
                                  where: str) -> None:
    if text is not None:
        (tmp_path / mesh.get("file", "m.obj")).write_text(text)
    doc = {"camera": CAMERA, "mesh": [mesh]}
    with pytest.raises(SceneError, match=where):
        load_scene(doc, base_dir=tmp_path)


def test_cut_off_binary_stl_is_refused(tmp_path: Path) -> None:
    # numpy-stl alone would read the one facet present and say nothing.
    tris = np.array(GEM_V, dtype=float)[np.array(GEM_F)]
    data = write_stl_by_hand(tmp_path / "m.stl", tris, b"binary").read_bytes()
    (tmp_path / "m.stl").write_bytes(data[: 84 + 50])
    with pytest.raises(SceneError, match=r"134 bytes is not 84 \+ 50 × its facet count \(8\)"):
        load_scene({"camera": CAMERA, "mesh": [{"file": "m.stl"}]}, base_dir=tmp_path)


def test_mesh_cannot_be_a_csg_operand(tmp_path: Path) -> None:
    write_obj(tmp_path / "t.obj", TRI, [[0, 1, 2]])
    for side in ("a", "b"):
        other = "b" if side == "a" else "a"
        doc = {"camera": CAMERA,
               "sphere": [{"name": "S", "center": [0, 0, 0], "radius": 1}],
               "mesh": [{"name": "M", "file": "t.obj"}],
               "csg": [{"op": "union", side: "M", other: "S"}]}
        with pytest.raises(SceneError, match=re.escape(f"csg[0].{side}: a mesh cannot be a "
                                                       "csg operand")):
            load_scene(doc, base_dir=tmp_path)
    # Names are shared with every other object (R24).
    dup = {"camera": CAMERA, "sphere": [{"name": "M", "center": [0, 0, 0], "radius": 1}],
           "mesh": [{"name": "M", "file": "t.obj"}]}
    with pytest.raises(SceneError, match=re.escape("mesh[0].name: duplicate")):
        load_scene(dup, base_dir=tmp_path)


def test_mesh_file_is_relative_to_the_scene_file(tmp_path: Path) -> None:
    (tmp_path / "models").mkdir()
    write_obj(tmp_path / "models" / "t.obj", TRI, [[0, 1, 2]])
    scene = tmp_path / "scene.toml"
    scene.write_text('[camera]\nposition = [0, 0, 9]\nlook_at = [0, 0, 0]\n\n'
                     '[[mesh]]\nfile = "models/t.obj"\nscale = 2\n')
    assert load_scene(scene).meshes[0].verts[0].tolist() == [[2, 0, 0], [0, 4, 0], [0, 0, 6]]
    with pytest.raises(SceneError, match="no such mesh file"):
        load_scene(scene, base_dir=tmp_path / "models")


def test_rotation_is_the_boxes_rotation() -> None:
    # The placement uses scene.rotation, the boxes' R = Rz·Ry·Rx: Rx(90°) takes +y to +z.
    assert (rotation(90, 0, 0) @ [0, 1, 0]).tolist() == pytest.approx([0, 0, 1])
