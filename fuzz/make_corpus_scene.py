"""Write the mesh seeds of the scene fuzzer's corpus (fuzz/fuzz_scene.c).

Run: .venv/bin/python fuzz/make_corpus_scene.py DIR   (from the repository root)

`make fuzz-scene` and `make fuzz-simcfg` run it into their corpus
($(BUILD)/fuzz/corpus_scene), next to every scene of scenes/ compiled
(scenes/mesh.toml among them, the knot: its blob is the largest seed, which
is why the fuzzer's -max_len is FUZZ_SCENE_MAX_LEN and not a few KiB).
These seeds are small blobs with valid MESH and MESHDATA sections, so that
libFuzzer's mutations start from meshes the loader accepts: one-sided and
two-sided, flat and smooth (the normals array), a tree of one leaf and trees
of several levels, a transparent and a mirror mesh (the count and any-hit
walks of shadow rays, reflected rays), two meshes in one scene, and a mesh
beside spheres, a plane and a triangle; one of them (mixed) also asks
for adaptive and progressive drawing, so it carries the optional DISPLAY
section (blob 3.1). Each is written as mesh_<name>.srb in the directory given
and must stay below FUZZ_SCENE_MAX_LEN bytes (tests/test_mesh_fuzz.py checks
that and that each one loads and renders).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "host"), str(ROOT / "tests")]
from mesh_helpers import (  # noqa: E402
    CUBE_F,
    CUBE_V,
    TETRA_F,
    TETRA_V,
    icosphere,
    obj_text,
    torus,
    wavy_sheet,
)

from scanray.blob import compile_scene  # noqa: E402
from scanray.scene import load_text  # noqa: E402

HEAD = """[render]
width = 8
height = 6
max_bounces = 2
shadows = true
ambient = 0.2

[camera]
position = [0.3, 1.5, 4.0]
look_at = [0, 0.2, 0]
fov = 60

[[light]]
position = [-3, 5, 4]
"""

#: the models, by file name
MODELS = {
    "tetra.obj": (TETRA_V, TETRA_F),
    "cube.obj": (CUBE_V, CUBE_F),
    "ico1.obj": icosphere(1),
    "ico2.obj": icosphere(2),
    "sheet.obj": wavy_sheet(6, 1.0, 0.3),
    "torus.obj": torus(0.8, 0.3, 10, 6),
}


def mesh(file: str, **keys: str) -> str:
    return f'\n[[mesh]]\nfile = "{file}"\n' + "".join(f"{k} = {v}\n" for k, v in keys.items())


#: name -> the scene's objects (after HEAD)
SCENES = {
    "tetra_one": mesh("tetra.obj", double_sided="false", color='"#c06030"'),
    "cube_flat": mesh("cube.obj", scale="0.6", rotate="[20, 30, 0]"),
    "cube_smooth": mesh("cube.obj", scale="0.6", smooth="true", specular="0.5"),
    "ico1_smooth": mesh("ico1.obj", smooth="true", double_sided="false"),
    "ico1_glass": mesh("ico1.obj", transparency="0.6", ior="1.5") +
    '\n[[plane]]\nnormal = [0, 1, 0]\noffset = -1\nchecker = ["#ffffff", "#202020"]\n',
    "ico2_mirror": mesh("ico2.obj", smooth="true", reflect="0.8") +
    '\n[[sphere]]\ncenter = [1.5, 0, -1]\nradius = 0.5\ncolor = "#ff2020"\n',
    "sheet_two": mesh("sheet.obj", smooth="true", position="[0, -0.5, 0]"),
    "torus_smooth": mesh("torus.obj", smooth="true", rotate="[60, 0, 0]"),
    "two_meshes": mesh("tetra.obj", position="[-1, 0, 0]", double_sided="false") +
    mesh("cube.obj", position="[1, 0, 0]", scale="0.4", smooth="true", transparency="0.5"),
    "mixed": mesh("ico1.obj", scale="0.7", smooth="true") +
    '\n[[sphere]]\ncenter = [-1.5, 0, 0]\nradius = 0.5\n'
    '\n[[plane]]\nnormal = [0, 1, 0]\noffset = -1\n'
    '\n[[triangle]]\nvertices = [[1, -1, -1], [2, -1, -1], [1.5, 0.5, -1]]\n',
}


#: seeds whose [render] also takes these keys (the DISPLAY section)
RENDER_EXTRA = {"mixed": "adaptive = true\nprogressive = true\n"}


def write(out: Path) -> list[Path]:
    """Write the seeds into `out` (the models only into a temporary
    directory: libFuzzer reads a corpus directory recursively); their paths."""
    out.mkdir(parents=True, exist_ok=True)
    seeds = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, (v, f) in MODELS.items():
            (Path(tmp) / name).write_text(obj_text(v, f))
        for name, body in SCENES.items():
            head = HEAD.replace("[camera]", RENDER_EXTRA.get(name, "") + "\n[camera]", 1)
            blob = compile_scene(load_text(head + body, f"{name}.toml", base_dir=tmp)).blob
            path = out / f"mesh_{name}.srb"
            path.write_bytes(blob)
            seeds.append(path)
    return seeds


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    seeds = write(Path(sys.argv[1]))
    print(f"wrote {len(seeds)} mesh seeds to {sys.argv[1]}, the largest "
          f"{max(p.stat().st_size for p in seeds)} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
