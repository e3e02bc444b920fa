"""`scanray check` on scenes with meshes: a line per mesh (faces, what was
dropped, vertices, tree nodes, depth, bytes and bytes a face), the note for
a blob over a default board's scene capacity saying how much of it is mesh
data, the note for more meshes than such a board takes; and `compile`
printing nothing new. Every model is written to tmp_path here.
"""
from __future__ import annotations

import re
from pathlib import Path

from helpers import run_cli
from mesh_helpers import CUBE_F, CUBE_V, TETRA_F, TETRA_V, mesh_table, write_obj, write_scene
from scanray.blob import compile_scene
from scanray.scene import load_scene


def test_check_prints_a_line_per_mesh(tmp_path: Path) -> None:
    models = tmp_path / "models"
    write_obj(models / "tet.obj", TETRA_V, TETRA_F + [[0, 1, 1], [1, 2, 1]])
    write_obj(models / "cube.obj", CUBE_V, CUBE_F)
    scene = write_scene(tmp_path, mesh_table("models/tet.obj", position="[-2, 0, 0]")
                        + mesh_table("models/cube.obj", smooth="true", scale="0.5"))
    p = run_cli("check", str(scene))
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[2].endswith(", 2 meshes")
    # tet: 4 faces, 4 vertices, one leaf; 48 + 24 + 24 + 16 bytes
    assert lines[3] == ("  mesh[0]    models/tet.obj: 4 faces (2 dropped: zero area), 4 "
                        "vertices, 1 tree node, depth 0, 112 bytes (28.0 a face)")
    # cube: 12 faces, 8 vertices with normals, 3 leaves under 2 inner nodes
    m = re.fullmatch(r"  mesh\[1\]    models/cube\.obj: 12 faces, 8 vertices, (\d+) tree "
                     r"nodes, depth (\d+), (\d+) bytes \((\d+\.\d) a face\)", lines[4])
    assert m, lines[4]
    nodes, depth, size = int(m[1]), int(m[2]), int(m[3])
    assert size == 48 + 48 + 72 + 48 + 16 * nodes and m[4] == f"{size / 12:.1f}"
    assert nodes >= 3 and 1 <= depth <= 3
    compiled = compile_scene(load_scene(scene))
    assert [s.bytes for s in compiled.meshes] == [112, size]
    # MESH records and MESHDATA are all the blob has beyond the other sections
    assert sum(s.bytes for s in compiled.meshes) + 8 + 8 <= len(compiled.blob)


def test_check_line_counts_with_separators(tmp_path: Path) -> None:
    """Thousands get commas: a 2,048-face grid of quads."""
    n = 32
    verts = [[x, y, 0.0] for y in range(n + 1) for x in range(n + 1)]
    faces = []
    for y in range(n):
        for x in range(n):
            a = y * (n + 1) + x
            faces += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    write_obj(tmp_path / "grid.obj", verts, faces)
    p = run_cli("check", str(write_scene(tmp_path, mesh_table("grid.obj", scale="0.1"))))
    assert p.returncode == 0, p.stderr
    line = next(x for x in p.stdout.splitlines() if x.startswith("  mesh[0]"))
    assert re.fullmatch(r"  mesh\[0\]    grid\.obj: 2,048 faces, 1,089 vertices, [\d,]+ tree "
                        r"nodes, depth \d+, [\d,]+ bytes \(\d+\.\d a face\)", line), line


def test_compile_and_render_print_nothing_new(tmp_path: Path) -> None:
    """compile's one stdout line is what it always was; check's mesh line is
    check's alone."""
    write_obj(tmp_path / "tet.obj", TETRA_V, TETRA_F + [[0, 1, 1]])
    scene = write_scene(tmp_path, mesh_table("tet.obj"))
    out = tmp_path / "s.srb"
    p = run_cli("compile", str(scene), "-o", str(out))
    assert p.returncode == 0, p.stderr
    size = out.stat().st_size
    assert p.stdout == f"{scene} -> {out}: blob, {size} bytes, scale 2^1\n"
    assert p.stderr == ""


def test_over_a_boards_capacity_names_the_mesh_bytes(tmp_path: Path) -> None:
    """A mesh scene over SR_APP_SCENE_CAPACITY: the note says so and how much
    of the blob is its meshes; five meshes are over a default board's four."""
    n = 40
    verts = [[x / n, y / n, 0.0] for y in range(n + 1) for x in range(n + 1)]
    faces = []
    for y in range(n):
        for x in range(n):
            a = y * (n + 1) + x
            faces += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    write_obj(tmp_path / "sheet.obj", verts, faces)
    write_obj(tmp_path / "tet.obj", TETRA_V, TETRA_F)
    scene = write_scene(tmp_path, mesh_table("sheet.obj") + mesh_table("tet.obj") * 4)
    compiled = compile_scene(load_scene(scene))
    meshes = sum(m.bytes for m in compiled.meshes)
    assert len(compiled.blob) > 16384
    p = run_cli("check", str(scene))
    assert p.returncode == 0, p.stderr
    assert (f"note       the blob is {len(compiled.blob)} bytes ({meshes} of them for its "
            f"meshes), more than the 16384 a board built with the defaults holds") in p.stdout
    assert ("note       5 meshes: more than a board built with the defaults takes (4, "
            "SR_MAX_MESHES in firmware/core/sr_config.h)") in p.stdout
