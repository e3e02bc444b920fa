"""A bounding volume hierarchy over a mesh's triangles, built on the host.

`build(tris)` takes the (m, 3, 3) world-space triangles of one mesh and
returns a `Bvh`: nodes in depth-first order (a node's first child is the
next node, its second child is at `right`), each with its box, and the
faces reordered so that every leaf covers a run of them. The tree is what
the core walks on the chip (firmware/core/SCENE_BLOB.md, "MESH (48 bytes)"); the compiler quantises
its boxes outwards afterwards.

How it splits: binned SAH (the surface area heuristic over BINS buckets of
the face centroids on each axis, as in Wald's "On fast construction of
SAH-based bounding volume hierarchies", 2007; cost 1 per box test,
INTERSECT_COST per face). A node becomes a leaf when it holds at most
`leaf_max` faces, so a leaf never exceeds it (the core's leaf loop and the
blob's u8 count rely on that); a larger node whose centroids do not spread
(all at one point, or a box of zero area) is split in half by index. Nodes
of at most SMALL faces split at the centroid median of their widest axis:
there SAH gains little and numpy's per-call cost would dominate the build.
The build is iterative (an explicit stack) and vectorised per node with
numpy; it is deterministic: the same triangles give the same tree.

Depth. The chip walks the tree with a stack of SR_MESH_STACK entries and
its loader refuses a tree with more than that many inner nodes on a
root-to-leaf path, so no path here has more than MAX_DEPTH. SAH alone does
not promise that: faces spread very unevenly (e.g. along a line at
distances growing geometrically) make it peel one face off a node at a
time. So each node knows its depth d (the inner nodes above it), and the
budget is kept: halving n faces down to leaves takes levels(n) =
ceil(log2(ceil(n / leaf_max))) more inner nodes, and a node keeps d +
levels(n) <= MAX_DEPTH (the root does: levels(2^24) = 22). Where an SAH
split would leave a child beyond it (d + 1 + levels(child) > MAX_DEPTH),
the node is split at the centroid median instead, whose halves are each
one level cheaper, so the rule holds all the way down. Ordinary meshes
never get near the budget and are built as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BINS = 16
#: nodes of at most this many faces split at the centroid median instead
SMALL = 32
#: a face test costs this many box tests (the core's Moller-Trumbore test
#: is about twice a slab test)
INTERSECT_COST = 2.0
#: the most inner nodes on a root-to-leaf path: equals SR_MESH_STACK in
#: firmware/core/sr_config.h (the chip's walk stack; its loader refuses more)
MAX_DEPTH = 32


@dataclass(frozen=True)
class Bvh:
    """Nodes in depth-first order; node 0 is the root."""

    lo: np.ndarray  # (n, 3) float64: box minimum
    hi: np.ndarray  # (n, 3) float64: box maximum
    right: np.ndarray  # (n,) int64: an inner node's second child (-1 for a leaf)
    first: np.ndarray  # (n,) int64: a leaf's first face in `order` (-1 inner)
    count: np.ndarray  # (n,) int64: a leaf's face count (0 for an inner node)
    axis: np.ndarray  # (n,) int64: an inner node's split axis (for front-to-back order)
    order: np.ndarray  # (m,) int64: the faces in leaf order (indices into tris)

    @property
    def nodes(self) -> int:
        return len(self.count)

    def depth(self) -> int:
        """Nodes on the longest root-to-leaf path (the leaf included: one more
        than the inner nodes MAX_DEPTH bounds)."""
        best, stack = 0, [(0, 1)]
        while stack:
            i, d = stack.pop()
            best = max(best, d)
            if self.count[i] == 0:
                stack += [(i + 1, d + 1), (int(self.right[i]), d + 1)]
        return best


def _area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Half the surface area of boxes (the factor 2 cancels in SAH ratios)."""
    e = np.maximum(hi - lo, 0.0)
    return e[..., 0] * e[..., 1] + e[..., 1] * e[..., 2] + e[..., 2] * e[..., 0]


def _best_split(c: np.ndarray, flo: np.ndarray, fhi: np.ndarray,
                parent_area: float) -> tuple[float, int, float] | None:
    """The cheapest binned split of faces with centroids c and boxes flo..fhi:
    (cost, axis, position), or None when the centroids do not spread."""
    n = len(c)
    cmin, cmax = c.min(axis=0), c.max(axis=0)
    best: tuple[float, int, float] | None = None
    for ax in range(3):
        span = cmax[ax] - cmin[ax]
        if span <= 0.0:
            continue
        b = np.minimum(((c[:, ax] - cmin[ax]) * (BINS / span)).astype(np.int64), BINS - 1)
        cnt = np.bincount(b, minlength=BINS)
        blo = np.full((BINS, 3), np.inf)
        bhi = np.full((BINS, 3), -np.inf)
        # each bin's box: sort the faces by bin, reduce each run (faster than ufunc.at)
        ob = np.argsort(b, kind="stable")
        full = cnt > 0
        starts = np.searchsorted(b[ob], np.nonzero(full)[0])
        blo[full] = np.minimum.reduceat(flo[ob], starts, axis=0)
        bhi[full] = np.maximum.reduceat(fhi[ob], starts, axis=0)
        # prefix (left of each boundary) and suffix (right) boxes and counts
        llo = np.minimum.accumulate(blo, axis=0)[:-1]
        lhi = np.maximum.accumulate(bhi, axis=0)[:-1]
        rlo = np.minimum.accumulate(blo[::-1], axis=0)[::-1][1:]
        rhi = np.maximum.accumulate(bhi[::-1], axis=0)[::-1][1:]
        lc = np.cumsum(cnt)[:-1]
        rc = n - lc
        ok = (lc > 0) & (rc > 0)
        if not ok.any():
            continue
        cost = 1.0 + INTERSECT_COST * (np.where(ok, lc * _area(llo, lhi), np.inf) +
                                       np.where(ok, rc * _area(rlo, rhi), np.inf)) / parent_area
        k = int(np.argmin(cost))
        if best is None or cost[k] < best[0]:
            best = (float(cost[k]), ax, cmin[ax] + span * (k + 1) / BINS)
    return best


def levels(n: int, leaf_max: int) -> int:
    """Inner levels that halving n faces takes to reach leaves of at most
    leaf_max: ceil(log2(ceil(n / leaf_max))), 0 for a leaf."""
    leaves = -(-n // leaf_max)
    return (leaves - 1).bit_length()


def build(tris: np.ndarray, leaf_max: int = 4) -> Bvh:
    """The BVH of triangles `tris` ((m, 3, 3), m >= 1), no root-to-leaf path
    with more than MAX_DEPTH inner nodes."""
    m = len(tris)
    assert m >= 1 and tris.shape[1:] == (3, 3)
    assert levels(m, leaf_max) <= MAX_DEPTH, m
    flo, fhi = tris.min(axis=1), tris.max(axis=1)
    cen = tris.mean(axis=1)
    order = np.arange(m)
    lo: list[np.ndarray] = []
    hi: list[np.ndarray] = []
    right: list[int] = []
    first: list[int] = []
    count: list[int] = []
    axis: list[int] = []
    # (start, end, parent whose `right` this node is or -1, inner nodes above it)
    stack: list[tuple[int, int, int, int]] = [(0, m, -1, 0)]
    while stack:
        s, e, parent, d = stack.pop()
        me = len(count)
        if parent >= 0:
            right[parent] = me
        idx = order[s:e]
        nlo, nhi = flo[idx].min(axis=0), fhi[idx].max(axis=0)
        lo.append(nlo)
        hi.append(nhi)
        n = e - s
        split = None
        median = False
        if n > SMALL:
            area = float(_area(nlo, nhi))
            split = _best_split(cen[idx], flo[idx], fhi[idx], area) if area > 0 else None
            if split is not None:
                left = cen[idx, split[1]] < split[2]
                nl = int(left.sum())
                # the SAH split, unless a child could not be finished within the
                # depth budget (or rounding left a side empty: the bins and `<`
                # disagree on a centroid at the boundary)
                median = d + 1 + levels(max(nl, n - nl), leaf_max) > MAX_DEPTH or \
                    nl in (0, n)
        if leaf_max < n <= SMALL or median:
            # small nodes: the centroid median on the widest axis (SAH's gain
            # there is small, and a node's numpy set-up would dominate); and
            # nodes an SAH split would take past MAX_DEPTH
            c = cen[idx]
            ax = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
            part = np.argsort(c[:, ax], kind="stable")
            order[s:e] = idx[part]
            mid = s + n // 2
            right.append(-1)
            first.append(-1)
            count.append(0)
            axis.append(ax)
            stack.append((mid, e, me, d + 1))
            stack.append((s, mid, -1, d + 1))
            continue
        if n <= leaf_max:
            right.append(-1)
            first.append(s)
            count.append(n)
            axis.append(0)
            continue
        if split is None:
            # no split separates the centroids (or a tiny area): halve by index
            mid = s + n // 2
            ax = 0
        else:
            ax = split[1]
            # stable partition: the left side first, each side in its old order
            order[s:e] = np.concatenate([idx[left], idx[~left]])
            mid = s + int(left.sum())
        right.append(-1)  # filled when the second child is made
        first.append(-1)
        count.append(0)
        axis.append(ax)
        # depth-first: the first child is made next (pushed last)
        stack.append((mid, e, me, d + 1))
        stack.append((s, mid, -1, d + 1))
    return Bvh(np.array(lo), np.array(hi), np.array(right), np.array(first), np.array(count),
               np.array(axis), order)
