"""[[mesh]] in the scene validator (scanray.scene) and the compiler's errors.

Good meshes: the keys' defaults, `file` found relative to the scene file's
directory (or the given base directory), the world transform and the
zero-area count against the independent reference (tests/reference), the
mesh in the scene's extent and in the move to the origin. Bad meshes: a
table of scenes, each with the exact key path of its error and the gist of
its reason (the mesh file, and its line or facet where there is one), and
errors the compiler finds (too many vertices, faces lost on the grid).
Every model is written to tmp_path here.
"""
from __future__ import annotations

import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from helpers import run_cli
from mesh_helpers import (
    CUBE_F,
    CUBE_V,
    HEAD,
    TETRA_F,
    TETRA_V,
    binary_stl,
    facets,
    mesh_table,
    obj_text,
    write_obj,
    write_scene,
)
from reference import scene as ref
from scanray import blob, extent, meshio
from scanray.blob import compile_scene
from scanray.errors import SceneError
from scanray.scene import Mesh, load_scene, load_text

# ---- good meshes


def test_defaults_and_relative_file(tmp_path: Path) -> None:
    write_obj(tmp_path / "models" / "tet.obj", TETRA_V, TETRA_F)
    s = load_scene(write_scene(tmp_path, mesh_table("models/tet.obj")))
    (m,) = s.meshes
    assert isinstance(m, Mesh) and s.objects["mesh"] == (m,)
    assert (m.path, m.file, m.position, m.scale, m.rotate) == \
        ("mesh[0]", "models/tet.obj", (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (0.0, 0.0, 0.0))
    assert (m.smooth, m.double_sided, m.dropped, m.name) == (False, True, 0, None)
    assert m.material.color == pytest.approx((0xCC / 255,) * 3)
    assert np.array_equal(m.triangles, np.array(TETRA_V)[np.array(TETRA_F)])


def test_file_is_relative_to_the_scene_not_the_working_directory(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sub = tmp_path / "scenes"
    write_obj(sub / "tet.obj", TETRA_V, TETRA_F)
    path = write_scene(sub, mesh_table("tet.obj"))
    monkeypatch.chdir(tmp_path)
    assert len(load_scene(Path("scenes") / path.name).meshes) == 1
    # text has no file: the base directory is given, else the working directory
    text = HEAD + mesh_table("tet.obj")
    assert len(load_text(text, "t.toml", base_dir=sub).meshes) == 1
    with pytest.raises(SceneError) as e:
        load_text(text, "t.toml")
    assert e.value.path == "mesh[0].file" and "tet.obj: no such mesh file" in e.value.reason
    monkeypatch.chdir(sub)
    assert len(load_text(text, "t.toml").meshes) == 1
    # an absolute file stays as it is
    absolute = mesh_table(str(sub / "tet.obj"))
    assert len(load_text(HEAD + absolute, "t.toml", base_dir=tmp_path / "elsewhere").meshes) == 1


def test_json_scene_takes_meshes(tmp_path: Path) -> None:
    write_obj(tmp_path / "tet.obj", TETRA_V, TETRA_F)
    p = tmp_path / "s.json"
    p.write_text('{"camera": {"position": [0, 1, -6], "look_at": [0, 0, 0]},'
                 ' "mesh": [{"file": "tet.obj", "scale": [1, 2, 3], "smooth": true}]}')
    (m,) = load_scene(p).meshes
    assert m.scale == (1.0, 2.0, 3.0) and m.smooth


PLACEMENTS = [
    {},
    {"position": "[1.5, -2, 0.25]"},
    {"scale": "2.5"},
    {"scale": "[2, 0.5, 3]", "rotate": "[0, 30, 0]"},
    {"position": "[0, 1, 0]", "scale": "[1, 2, 1]", "rotate": "[90, 0, 0]"},
    {"position": "[-3, 0.5, 2]", "scale": "0.75", "rotate": "[10, -20, 130]"},
]


@pytest.mark.parametrize("keys", PLACEMENTS, ids=[str(i) for i in range(len(PLACEMENTS))])
def test_world_triangles_agree_with_the_reference(tmp_path: Path, keys: dict[str, str]) -> None:
    """p = position + R (scale p_file), R = Rz Ry Rx: the host's faces (and
    what it drops) are the independent reference's, and so is E, the default
    bias's extent (R30: a mesh counts by its kept faces' world vertices)."""
    # a cube with a zero-area face and a duplicate of one face appended
    faces = CUBE_F + [[0, 1, 1], [0, 1, 3]]
    write_obj(tmp_path / "cube.obj", CUBE_V, faces)
    path = write_scene(tmp_path, mesh_table("cube.obj", smooth="true", **keys))
    (m,) = load_scene(path).meshes
    r = ref.load_scene(path)
    (rm,) = r.meshes
    assert m.dropped == rm.dropped == 1
    assert m.triangles.shape == rm.verts.shape == (13, 3, 3)
    np.testing.assert_allclose(m.triangles, rm.verts, rtol=0, atol=1e-12)
    assert extent.extent(load_scene(path)) / 1000 == pytest.approx(r.bias, rel=1e-12)


def test_mesh_counts_in_the_extent_and_the_scale(tmp_path: Path) -> None:
    write_obj(tmp_path / "tet.obj", TETRA_V, TETRA_F)
    # the mesh reaches x = 40 (scale 10 from position 30), beyond every other point
    s = load_scene(write_scene(tmp_path, mesh_table("tet.obj", position="[30, 0, 0]",
                                                    scale="10")))
    lo, hi = extent._extent_mesh(s.meshes[0])
    assert lo == (30.0, 0.0, 0.0) and hi == (40.0, 10.0, 10.0)
    assert extent.extent(s) == pytest.approx(40.0 - 0.0)  # camera x = 0 .. mesh x = 40
    coords = blob.coordinates(s)
    assert max(abs(c) for c, _ in coords) == 40.0
    assert (40.0, "mesh[0].position") in coords
    # 40 * 2^s <= 16 with the largest s: 2^-2 unmoved; centred it gets finer
    c = compile_scene(s)
    assert c.scale_log2_unmoved == -2


def test_moving_the_scene_moves_the_mesh(tmp_path: Path) -> None:
    """Far from the origin the scene is moved by -T: the mesh's position and
    every world vertex go with it, as every other position does."""
    write_obj(tmp_path / "tet.obj", TETRA_V, TETRA_F)
    body = (mesh_table("tet.obj", position="[1000, 0, 1000]"))
    text = ("[camera]\nposition = [1000, 1, 994]\nlook_at = [1000, 0.5, 1000]\n"
            "[[light]]\nposition = [1003, 5, 996]\n" + body)
    s = load_text(text, "far.toml", base_dir=tmp_path)
    t = extent.choose_origin(s)
    assert t != (0.0, 0.0, 0.0)
    (m,) = extent.moved(s, t).meshes
    (m0,) = s.meshes
    assert m.position == tuple(p - q for p, q in zip(m0.position, t, strict=True))
    assert np.array_equal(m.triangles, m0.triangles - np.array(t))
    assert m0.triangles[0, 0, 0] == 1000.0  # the scene itself is left as it was
    c = compile_scene(s)
    assert c.origin == t and c.scale_log2 >= c.scale_log2_unmoved + 2


def test_stl_binary_and_ascii(tmp_path: Path) -> None:
    (tmp_path / "b.stl").write_bytes(binary_stl(facets(TETRA_V, TETRA_F)))
    ascii_stl = "solid t\n" + "".join(
        "facet normal 0 0 0\nouter loop\n" + "".join(f"vertex {x} {y} {z}\n" for x, y, z in f)
        + "endloop\nendfacet\n" for f in facets(TETRA_V, TETRA_F)) + "endsolid t\n"
    (tmp_path / "a.STL").write_text(ascii_stl)
    s = load_scene(write_scene(tmp_path, mesh_table("b.stl") + mesh_table("a.STL")))
    assert [len(m.triangles) for m in s.meshes] == [4, 4]
    assert np.array_equal(s.meshes[0].triangles, s.meshes[1].triangles)


def test_named_material_and_inline_keys(tmp_path: Path) -> None:
    write_obj(tmp_path / "tet.obj", TETRA_V, TETRA_F)
    body = ('[[material]]\nname = "gold"\ncolor = "#d4af37"\nspecular = 0.5\n'
            + mesh_table("tet.obj", material='"gold"', reflect="0.25", name='"m"'))
    (m,) = load_scene(write_scene(tmp_path, body)).meshes
    assert m.material.specular == 0.5 and m.material.reflect == 0.25 and m.name == "m"


# ---- bad meshes: (id, files, [[mesh]] keys or a whole body, key path, gist)

TET_OBJ = obj_text(TETRA_V, TETRA_F)
TET_STL = binary_stl(facets(TETRA_V, TETRA_F))
COLLINEAR = "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 2 1\n"


def _bad(name: str, files: dict[str, str | bytes | None], body: str, path: str,
         *gist: str) -> object:
    return pytest.param(files, body, path, gist, id=name)


BAD = [
    _bad("missing-file", {}, mesh_table("nope.obj"), "mesh[0].file",
         "nope.obj: no such mesh file"),
    _bad("a-directory", {"dir.obj": None}, mesh_table("dir.obj"), "mesh[0].file",
         "dir.obj: cannot read the mesh file: it is a directory"),
    _bad("obj-bad-number", {"m.obj": "v 0 0 0\nv 1 0 0\nv 0 1x 0\nf 1 2 3\n"},
         mesh_table("m.obj"), "mesh[0].file", "m.obj, line 3:", "malformed number '1x'"),
    _bad("obj-index-out-of-range", {"m.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"},
         mesh_table("m.obj"), "mesh[0].file", "m.obj, line 4:",
         "vertex index 7 is out of range"),
    _bad("obj-face-of-two", {"m.obj": TET_OBJ + "f 1 2\n"}, mesh_table("m.obj"),
         "mesh[0].file", "m.obj, line 9:", "a face needs at least 3 vertices, got 2"),
    _bad("obj-nan", {"m.obj": "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"}, mesh_table("m.obj"),
         "mesh[0].file", "m.obj, line 2:", "'nan' is not finite"),
    _bad("stl-inf", {"m.stl": binary_stl([[[0, 0, 0], [math.inf, 0, 0], [0, 1, 0]]])},
         mesh_table("m.stl"), "mesh[0].file", "m.stl, facet 1:", "not finite"),
    _bad("stl-truncated", {"m.stl": TET_STL[:-20]}, mesh_table("m.stl"), "mesh[0].file",
         "m.stl: truncated binary STL", "it ends inside facet 4"),
    _bad("stl-count-disagrees", {"m.stl": binary_stl(facets(TETRA_V, TETRA_F), count=2)},
         mesh_table("m.stl"), "mesh[0].file", "m.stl: binary STL whose facet count disagrees "
         "with its size"),
    _bad("all-zero-area", {"m.obj": COLLINEAR}, mesh_table("m.obj"), "mesh[0].file",
         "m.obj: no faces left after dropping 2 of zero area"),
    _bad("no-faces", {"m.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\n"}, mesh_table("m.obj"),
         "mesh[0].file", "m.obj: no faces in the file"),
    _bad("scale-0", {"t.obj": TET_OBJ}, mesh_table("t.obj", scale="0"), "mesh[0].scale",
         "degenerate mesh: scale must be > 0, got 0"),
    _bad("scale-negative", {"t.obj": TET_OBJ}, mesh_table("t.obj", scale="-1"),
         "mesh[0].scale", "scale must be > 0, got -1"),
    _bad("scale-axis-0", {"t.obj": TET_OBJ}, mesh_table("t.obj", scale="[1, 0, 1]"),
         "mesh[0].scale[1]", "every scale factor must be > 0, got 0"),
    _bad("scale-string", {"t.obj": TET_OBJ}, mesh_table("t.obj", scale='"big"'),
         "mesh[0].scale", "expected a number or [sx, sy, sz], got a string"),
    _bad("scale-two-numbers", {"t.obj": TET_OBJ}, mesh_table("t.obj", scale="[1, 2]"),
         "mesh[0].scale", "expected [x, y, z] (3 numbers), got 2 elements"),
    _bad("csg-operand", {"t.obj": TET_OBJ},
         mesh_table("t.obj", name='"m"') + '[[sphere]]\nname = "s"\ncenter = [0, 0, 0]\n'
         'radius = 1\n[[csg]]\nop = "union"\na = "s"\nb = "m"\n', "csg[0].b",
         "'m' is a mesh (mesh[0]); a csg operand must be a solid"),
    _bad("smooth-yes", {"t.obj": TET_OBJ}, mesh_table("t.obj", smooth='"yes"'),
         "mesh[0].smooth", "expected true or false, got a string"),
    _bad("double-sided-1", {"t.obj": TET_OBJ}, mesh_table("t.obj", double_sided="1"),
         "mesh[0].double_sided", "expected true or false, got an integer"),
    _bad("file-3", {}, "\n[[mesh]]\nfile = 3\n", "mesh[0].file",
         "expected a string, got an integer"),
    _bad("file-empty", {}, '\n[[mesh]]\nfile = ""\n', "mesh[0].file", "must not be empty"),
    _bad("file-missing", {}, "\n[[mesh]]\nposition = [0, 0, 0]\n", "mesh[0].file",
         "missing required key"),
    _bad("unknown-key", {"t.obj": TET_OBJ}, mesh_table("t.obj", normals="true"),
         "mesh[0].normals", "unknown key"),
    _bad("misspelt-key", {"t.obj": TET_OBJ}, mesh_table("t.obj", rotation="[0, 1, 0]"),
         "mesh[0].rotation", "unknown key (did you mean 'rotate'?)"),
    _bad("position-two", {"t.obj": TET_OBJ}, mesh_table("t.obj", position="[1, 2]"),
         "mesh[0].position", "expected [x, y, z] (3 numbers), got 2 elements"),
    _bad("rotate-string", {"t.obj": TET_OBJ}, mesh_table("t.obj", rotate='"y"'),
         "mesh[0].rotate", "expected [x, y, z] (3 numbers), got a string"),
    _bad("unknown-extension", {"m.ply": TET_OBJ}, mesh_table("m.ply"), "mesh[0].file",
         "m.ply: unknown mesh format: the extension must be .obj or .stl, got '.ply'"),
    _bad("second-mesh", {"t.obj": TET_OBJ}, mesh_table("t.obj") + mesh_table("u.obj"),
         "mesh[1].file", "u.obj: no such mesh file"),
    _bad("mesh-material-unknown", {"t.obj": TET_OBJ}, mesh_table("t.obj", material='"x"'),
         "mesh[0].material", "unknown material 'x'"),
]


@pytest.mark.parametrize("files,body,path,gist", BAD)
def test_bad_mesh(tmp_path: Path, files: dict[str, str | bytes | None], body: str, path: str,
                  gist: tuple[str, ...]) -> None:
    for name, data in files.items():
        f = tmp_path / name
        if data is None:
            f.mkdir()
        elif isinstance(data, bytes):
            f.write_bytes(data)
        else:
            f.write_text(data)
    scene = write_scene(tmp_path, body)
    with pytest.raises(SceneError) as e:
        compile_scene(load_scene(scene))
    assert e.value.path == path, str(e.value)
    assert e.value.source == str(scene)
    for g in gist:
        assert g in e.value.reason, str(e.value)


def test_mesh_that_is_not_a_table() -> None:
    with pytest.raises(SceneError) as e:
        load_text('{"camera": {"position": [0, 1, -6], "look_at": [0, 0, 0]}, "mesh": [1]}',
                  "s.json", "json")
    assert e.value.path == "mesh[0]" and e.value.reason == "expected a table, got an integer"


def test_too_many_meshes(tmp_path: Path) -> None:
    write_obj(tmp_path / "t.obj", TETRA_V, TETRA_F)
    with pytest.raises(SceneError) as e:
        load_scene(write_scene(tmp_path, mesh_table("t.obj") * 65))
    assert e.value.path == "mesh" and "too many: 65 given, at most 64 (SR_MAX_MESHES" in \
        e.value.reason


def test_too_many_vertices_is_a_scene_error(tmp_path: Path) -> None:
    """22,000 separate triangles: 66,000 vertices after welding, over the
    blob's 65,535 (u16 indices); the compiler names the mesh and says what
    to do."""
    n = 22_000
    rng = np.random.default_rng(5)
    c = rng.uniform(-1, 1, size=(n, 1, 3))
    tris = c + rng.uniform(-0.01, 0.01, size=(n, 3, 3))
    (tmp_path / "soup.stl").write_bytes(binary_stl(tris.tolist()))
    s = load_scene(write_scene(tmp_path, mesh_table("soup.stl")))
    with pytest.raises(SceneError) as e:
        compile_scene(s)
    assert e.value.path == "mesh[0].file"
    assert re.search(r"soup\.stl: too many vertices: 6\d,\d\d\d after welding .* at most "
                     r"65,535 in one mesh; simplify the model or split it", e.value.reason), \
        e.value.reason


def test_faces_lost_on_the_grid(tmp_path: Path) -> None:
    """A mesh far smaller than a fixed-point step at the scene's scale loses
    every face: an error naming the mesh, not a blob the loader refuses."""
    write_obj(tmp_path / "dust.obj", [[0, 0, 0], [1e-7, 0, 0], [0, 1e-7, 0]], [[0, 1, 2]])
    s = load_scene(write_scene(tmp_path, mesh_table("dust.obj")))
    with pytest.raises(SceneError) as e:
        compile_scene(s)
    assert e.value.path == "mesh[0].file"
    assert "dust.obj: every face has zero area once its vertices are on the fixed-point " \
        "grid" in e.value.reason


def test_error_through_the_cli(tmp_path: Path) -> None:
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1x 0\nf 1 2 3\n")
    scene = write_scene(tmp_path, mesh_table("m.obj"))
    out = tmp_path / "out.srb"
    p = run_cli("compile", str(scene), "-o", str(out))
    assert p.returncode == 2 and not out.exists()
    assert p.stderr.strip() == (f"scanray: error: {scene}: mesh[0].file: {tmp_path}/m.obj, "
                                f"line 3: malformed number '1x' in a vertex")


def test_world_triangles_keep_the_zero_area_rule_of_a_triangle(tmp_path: Path) -> None:
    """A face meshio drops is one a [[triangle]] with its vertices is refused for."""
    v = np.array([[0.0, 0, 0], [1, 0, 0], [2, 1e-13, 0], [0, 1, 0]])
    tris, dropped = meshio.world_triangles(v, np.array([[0, 1, 2], [0, 1, 3]]), (0, 0, 0), 1.0,
                                           (0, 0, 0))
    assert dropped == 1 and len(tris) == 1
    with pytest.raises(SceneError, match="degenerate triangle"):
        load_text(HEAD + "[[triangle]]\nvertices = [[0, 0, 0], [1, 0, 0], [2, 1e-13, 0]]\n")


def test_records_are_what_struct_says() -> None:
    """The MESH record is 48 bytes, as the kind's row says."""
    assert struct.calcsize("<3iHHB3xIIIIIII") == 48 == blob.SECTION["mesh"].size
