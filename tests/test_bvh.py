"""The host's BVH over a mesh (host/scanray/bvh.py): every face in exactly one
leaf of at most four, every box holding what is under it, the depth-first
layout the core walks (first child next, second at `right`), no path of more
than MAX_DEPTH inner nodes (the chip's walk stack), the same tree for the
same faces, and the cases with nothing to split on. Build times for
4k and 100k faces are printed (`pytest -s`), not asserted: `make bench`
reports them."""
from __future__ import annotations

import time

import numpy as np
import pytest

from scanray import bvh
from scanray.bvh import Bvh, build


def shell(n: int, seed: int = 1) -> np.ndarray:
    """n small random triangles on the unit sphere."""
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(n, 3))
    c /= np.linalg.norm(c, axis=1)[:, None]
    return c[:, None, :] + rng.normal(scale=0.02, size=(n, 3, 3))


def check_tree(tris: np.ndarray, leaf_max: int = 4) -> None:
    b = build(tris, leaf_max)
    m = len(tris)
    assert sorted(b.order.tolist()) == list(range(m))
    leaf = b.count > 0
    assert b.count[leaf].sum() == m and b.count.max() <= leaf_max
    # leaves cover disjoint runs of `order` that tile it
    runs = sorted((int(f), int(f + c)) for f, c in zip(b.first[leaf], b.count[leaf], strict=True))
    assert runs[0][0] == 0 and runs[-1][1] == m
    assert all(a[1] == bb[0] for a, bb in zip(runs, runs[1:], strict=False))
    for i in range(b.nodes):
        if b.count[i]:
            faces = tris[b.order[b.first[i]:b.first[i] + b.count[i]]]
            assert np.all(faces.min(axis=(0, 1)) >= b.lo[i]) and \
                np.all(faces.max(axis=(0, 1)) <= b.hi[i])
        else:
            kids = (i + 1, int(b.right[i]))
            assert i < kids[0] < kids[1] < b.nodes  # depth-first, no cycle
            for k in kids:
                assert np.all(b.lo[k] >= b.lo[i]) and np.all(b.hi[k] <= b.hi[i])


@pytest.mark.parametrize("n", [1, 2, 4, 5, 33, 700])
def test_tree_invariants(n: int) -> None:
    check_tree(shell(n))


def test_same_faces_same_tree() -> None:
    a, b = build(shell(500)), build(shell(500))
    assert np.array_equal(a.order, b.order) and np.array_equal(a.right, b.right)


def test_nothing_to_split_on() -> None:
    """Faces that all share one centroid, and a flat mesh of zero-area boxes
    in one axis, still give leaves of at most four."""
    tri = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    check_tree(np.repeat(tri[None], 50, axis=0))
    flat = shell(200)
    flat[:, :, 2] = 0.0
    check_tree(flat)


def test_sah_beats_a_median_split_on_a_skewed_mesh() -> None:
    """A dense cluster and a few far faces: SAH isolates the far ones near the
    root, so the expected box tests per ray (sum of node areas over the
    root's) stay below those of a tree built by halving the face list."""
    dense = shell(400) * 0.1
    far = shell(8, seed=2) + 10.0
    tris = np.concatenate([dense, far])
    b = build(tris)

    def cost(lo: np.ndarray, hi: np.ndarray) -> float:
        e = hi - lo
        a = e[:, 0] * e[:, 1] + e[:, 1] * e[:, 2] + e[:, 2] * e[:, 0]
        return float(a.sum() / a[0])

    # halving by index: a balanced tree's boxes over the same faces
    lo, hi, stack = [], [], [(0, len(tris))]
    while stack:
        s, e = stack.pop()
        lo.append(tris[s:e].min(axis=(0, 1)))
        hi.append(tris[s:e].max(axis=(0, 1)))
        if e - s > 4:
            stack += [(s, (s + e) // 2), ((s + e) // 2, e)]
    assert cost(b.lo, b.hi) < cost(np.array(lo), np.array(hi))


def inner_depth(b: Bvh) -> int:
    """Inner nodes on the longest root-to-leaf path, walked from the arrays."""
    best, stack = 0, [(0, 0)]
    while stack:
        i, d = stack.pop()
        if b.count[i] == 0:
            stack += [(i + 1, d + 1), (int(b.right[i]), d + 1)]
        else:
            best = max(best, d)
    return best


def peeling_line(k: int) -> np.ndarray:
    """k faces along the x axis at x = 2^i, each as large as its distance:
    SAH cuts one face (or a few) off the far end at every level."""
    x = 2.0 ** np.arange(k)
    z = np.zeros(k)
    return np.stack([np.stack([x, z, z], 1), np.stack([x * 1.25, z, z], 1),
                     np.stack([x, x * 0.25, z], 1)], 1)


def test_depth_is_capped_on_a_peeling_mesh(monkeypatch: pytest.MonkeyPatch) -> None:
    """SR_MESH_STACK: the chip's walk and loader take at most MAX_DEPTH inner
    nodes on a path. Without the cap SAH goes past it here; with it the tree
    keeps to it and is still a valid tree."""
    assert bvh.MAX_DEPTH == 32
    tris = peeling_line(200)
    capped = build(tris)
    assert inner_depth(capped) <= bvh.MAX_DEPTH
    assert capped.depth() - 1 == inner_depth(capped)
    check_tree(tris)
    monkeypatch.setattr(bvh, "MAX_DEPTH", 10**6)
    assert inner_depth(build(tris)) > 40  # what SAH alone does


def test_the_cap_leaves_ordinary_meshes_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    tris = np.concatenate([shell(3000), shell(50, seed=3) * 0.01 + 4.0])
    a = build(tris)
    monkeypatch.setattr(bvh, "MAX_DEPTH", 10**6)
    b = build(tris)
    for f in ("lo", "hi", "right", "first", "count", "axis", "order"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert inner_depth(a) < 20


def test_levels() -> None:
    """ceil(log2(ceil(n / leaf_max))): inner levels that halving takes."""
    assert [bvh.levels(n, 4) for n in (1, 4, 5, 8, 9, 16, 17, 1 << 24)] == \
        [0, 0, 1, 1, 2, 2, 3, 22]
    assert [bvh.levels(n, 1) for n in (1, 2, 3, 4, 5)] == [0, 1, 2, 2, 3]


@pytest.mark.slow
def test_build_times_are_printed() -> None:
    for n in (4000, 100_000):
        tris = shell(n)
        t0 = time.perf_counter()
        b = build(tris)
        dt = time.perf_counter() - t0
        print(f"\n  bvh: {n} faces -> {b.nodes} nodes, depth {b.depth()}, {dt:.2f} s")
        assert b.count.sum() == n
