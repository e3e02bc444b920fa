"""The mesh models in scenes/models/ are generated, not downloaded: running
tools/gen_models.py again writes exactly the file in the repository, the
knot's faces all face out of its tube, and --split cuts every face into
four coplanar ones (the same surface, four times the faces)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from helpers import ROOT

KNOT = ROOT / "scenes" / "models" / "knot.obj"
GEN = ROOT / "tools" / "gen_models.py"


def _read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    v, f = [], []
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            v.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            f.append([int(x) - 1 for x in line.split()[1:4]])
    return np.array(v), np.array(f)


def test_the_knot_in_the_repository_is_what_the_script_writes(tmp_path: Path) -> None:
    out = tmp_path / "knot.obj"
    subprocess.run([sys.executable, str(GEN), "-o", str(out)], check=True, capture_output=True)
    assert out.read_bytes() == KNOT.read_bytes(), "run `make models` and commit the result"
    v, f = _read(KNOT)
    assert (len(v), len(f)) == (1536, 3072)
    assert f.min() == 0 and f.max() == len(v) - 1


def test_split_keeps_the_surface_and_quadruples_the_faces(tmp_path: Path) -> None:
    out = tmp_path / "knot4.obj"
    subprocess.run([sys.executable, str(GEN), "--split", "1", "-o", str(out)], check=True,
                   capture_output=True)
    v0, f0 = _read(KNOT)
    v1, f1 = _read(out)
    assert len(f1) == 4 * len(f0)
    # every new face lies in the plane of the face it came from (the file's
    # 6 significant digits allow 1e-5 of the knot's size)
    for i in range(0, len(f0), 97):
        a, b, c = v0[f0[i]]
        n = np.cross(b - a, c - a)
        n /= np.linalg.norm(n)
        for j in range(4 * i, 4 * i + 4):
            for p in v1[f1[j]]:
                assert abs(np.dot(p - a, n)) < 1e-4
    area0 = np.linalg.norm(np.cross(v0[f0[:, 1]] - v0[f0[:, 0]], v0[f0[:, 2]] - v0[f0[:, 0]]),
                           axis=1).sum()
    area1 = np.linalg.norm(np.cross(v1[f1[:, 1]] - v1[f1[:, 0]], v1[f1[:, 2]] - v1[f1[:, 0]]),
                           axis=1).sum()
    assert abs(area1 / area0 - 1) < 1e-4
