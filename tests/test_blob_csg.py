"""The CSG section: trees in post-order, each contiguous and ending with
its root; every operand flagged and used once; the outermost material
replacing its leaves'; drawn objects before operands; and each bounded
tree's sphere covering its solid (sampled on a grid from the scene text)."""
from __future__ import annotations

import math
from typing import Any

import pytest

from blob_parse import (
    CSG_OP,
    CSG_TAG,
    MIN,
    NAMES,
    OPERAND_TAGS,
    Q16,
    Q30,
    Blob,
    compiled,
    dec,
    q,
    rotation,
)

CSG_SCENE = MIN + """
[[material]]
name = "red"
color = "#ff0000"

[[sphere]]          # an operand, listed before the drawn sphere
name = "s"
center = [0, 0, 0]
radius = 1
color = "#00ff00"
specular = 0.7
reflect = 0.25

[[box]]
name = "bx"
center = [0.5, 0.5, -0.5]
size = [1, 1, 1]
rotate = [0, 45, 0]

[[plane]]           # as an operand the half-space y <= 0.25
name = "floor"
normal = [0, 2, 0]
offset = 0.5

[[csg]]
name = "bite"
op = "difference"
a = "s"
b = "bx"
color = "#0000ff"

[[csg]]             # tree 1: (s - bx) n floor; the outermost material wins
name = "dome"
op = "intersection"
a = "bite"
b = "floor"
material = "red"

[[sphere]]          # drawn
center = [3, 0, 0]
radius = 0.5

[[cylinder]]
name = "cyl"
from = [-3, -1, 0]
to = [-3, 1, 0]
radius = 0.5
color = "#ffff00"

[[sphere]]
name = "s2"
center = [-3, 1, 0]
radius = 0.7

[[box]]
name = "bx2"
center = [-3, 1.2, 0]
size = [1, 1, 1]
rotate = [10, 20, 30]

[[csg]]
name = "cap"
op = "intersection"
a = "s2"
b = "bx2"
color = "#00ffff"

[[csg]]             # tree 2: cyl u (s2 n bx2); b is a node, the root sets no material
op = "union"
a = "cyl"
b = "cap"

[[plane]]           # drawn
normal = [0, 1, 0]
offset = -2

[[plane]]
name = "wall"
normal = [0, 0, 1]
offset = 4

[[sphere]]
name = "s3"
center = [2, 2, 2]
radius = 0.5

[[csg]]             # tree 3: a half-space in a union is unbounded
op = "union"
a = "s3"
b = "wall"

[[box]]             # drawn
center = [0, -1, 3]
size = [1, 1, 1]
"""


KIND_OF_TAG = {6: "sphere", 7: "plane", 9: "box", 10: "cylinder", 11: "csg"}


def check_csg_layout(b: Blob) -> list[int]:
    """The CSG section's structure as SCENE_BLOB.md states it; returns the roots."""
    nodes = b.sections.get("csg", [])
    size: list[int] = []
    used: set[tuple[int, int]] = set()
    for i, n in enumerate(nodes):
        assert n["op"] in CSG_OP and n["reserved"] == 0, i
        assert n["a_tag"] in KIND_OF_TAG and n["b_tag"] in KIND_OF_TAG, (i, "operand tag")
        sz = 1
        b_size = 0
        for side in ("b", "a"):
            tag, idx = n[f"{side}_tag"], n[side]
            assert (tag, idx) not in used, (i, side, "operand used twice")
            used.add((tag, idx))
            if tag == CSG_TAG:
                want = i - 1 if side == "b" else i - 1 - b_size
                assert idx == want, (i, side, "not post-order")
                sz += size[idx]
                if side == "b":
                    b_size = size[idx]
            else:
                recs = b.sections.get(NAMES[tag], [])
                assert idx < len(recs), (i, side, "index out of range")
                assert recs[idx]["flags"] & 1, (i, side, "leaf without the operand flag")
        size.append(sz)
        assert n["bradius"] == 0 or n["bradius"] > 0 and all(abs(c) <= 64 * Q16
                                                             for c in n["bcenter"])
        assert 0 <= n["bradius"] <= 128 * Q16
    for tag in OPERAND_TAGS:
        for idx, rec in enumerate(b.sections.get(NAMES[tag], [])):
            assert bool(rec["flags"] & 1) == ((tag, idx) in used), (NAMES[tag], idx)
    roots = [i for i in range(len(nodes)) if (CSG_TAG, i) not in used]
    # each tree contiguous and ending with its root: the roots' spans tile the section
    start = 0
    for r in roots:
        assert r - size[r] + 1 == start, ("tree not contiguous", r)
        start = r + 1
    assert start == len(nodes)
    return roots


def _scene_leaf_key(kind: str, t: dict[str, Any]) -> tuple[Any, ...]:
    """A leaf by kind and position in user units (what identifies it in CSG_SCENE)."""
    if kind == "plane":
        n = t["normal"]
        ln = math.sqrt(sum(x * x for x in n))
        return (kind, tuple(round(x / ln, 4) for x in n), round(t.get("offset", 0) / ln, 4))
    where = t["from"] if kind == "cylinder" else t["center"]
    return (kind, tuple(round(float(x), 4) for x in where))


def _blob_leaf_key(kind: str, rec: dict[str, Any], k: float) -> tuple[Any, ...]:
    if kind == "plane":
        return (kind, tuple(round(x / Q30, 4) for x in rec["n"]), round(rec["k"] / Q16 / k, 4))
    where = rec["a"] if kind == "cylinder" else rec["center"]
    return (kind, tuple(round(x / Q16 / k, 4) for x in where))


def test_csg_layout_operands_and_materials() -> None:
    import tomllib

    b = compiled(CSG_SCENE)
    k = 2.0 ** b.sections["render"][0]["scale_log2"]
    roots = check_csg_layout(b)
    nodes = b.sections["csg"]
    assert len(roots) == 3 and len(nodes) == 5

    # the trees, from the scene text: {name: ("csg", op, a, b) | (leaf key)}
    d = tomllib.loads(CSG_SCENE)
    named: dict[str, Any] = {}
    for kind in ("sphere", "plane", "box", "cylinder"):
        for t in d[kind]:
            if "name" in t:
                named[t["name"]] = ("leaf", _scene_leaf_key(kind, t), t)
    for t in d["csg"]:
        if "name" in t:
            named[t["name"]] = ("csg", t)
    used = {t[s] for t in d["csg"] for s in ("a", "b")}
    scene_roots = [t for t in d["csg"] if t.get("name") not in used]

    def want(t: dict[str, Any], mat: str | None) -> tuple[Any, ...]:
        """(op, a, b) with leaves as (key, colour the leaf must get)."""
        if mat is None and ("material" in t or "color" in t):
            mat = d["material"][0]["color"] if t.get("material") == "red" else t["color"]
        out: list[Any] = [t["op"]]
        for side in ("a", "b"):
            o = named[t[side]]
            if o[0] == "csg":
                out.append(want(o[1], mat))
            else:
                out.append((o[1], tuple(dec(mat or o[2].get("color", "#cccccc")))))
        return tuple(out)

    mats = b.sections["material"]

    def got(i: int) -> tuple[Any, ...]:
        n = nodes[i]
        out: list[Any] = [CSG_OP[n["op"]]]
        for side in ("a", "b"):
            kind = KIND_OF_TAG[n[f"{side}_tag"]]
            if kind == "csg":
                out.append(got(n[side]))
            else:
                rec = b.sections[kind][n[side]]
                out.append((_blob_leaf_key(kind, rec, k), mats[rec["material"]]["a"]))
        return tuple(out)

    assert [got(r) for r in roots] == [want(t, None) for t in scene_roots]

    # the outermost node's material replaces each leaf's whole (s's specular and reflect
    # go too): the leaves of a tree below one material-setting node share one record
    def leaf_mats(i: int) -> list[int]:
        n, out = nodes[i], []
        for side in ("a", "b"):
            kind = KIND_OF_TAG[n[f"{side}_tag"]]
            out += leaf_mats(n[side]) if kind == "csg" else \
                [b.sections[kind][n[side]]["material"]]
        return out

    red = dict(a=tuple(dec("#ff0000")), b=(0, 0, 0), kd=Q16, ks=0, kr=0, checker_inv=0,
               shininess=32, flags=0, reserved=0, kt=0, ior=q(1.5))
    t1 = leaf_mats(roots[0])
    assert len(t1) == 3 and len(set(t1)) == 1 and mats[t1[0]] == red
    cyl_mat, *cap = leaf_mats(roots[1])
    assert len(set(cap)) == 1 and cap[0] != cyl_mat
    assert mats[cap[0]] == dict(red, a=tuple(dec("#00ffff")))
    assert mats[cyl_mat] == dict(red, a=tuple(dec("#ffff00")))

    # operands after the drawn objects of each kind; drawn counts as in the scene
    for kind in ("sphere", "plane", "box", "cylinder"):
        recs = b.sections.get(kind, [])
        drawn = [t for t in d[kind] if t.get("name") not in used]
        assert [r["flags"] & 1 for r in recs] == [0] * len(drawn) + [1] * (len(recs) -
                                                                           len(drawn)), kind
    assert b.sections["sphere"][0]["center"] == (q(3 * k), 0, 0)
    assert b.sections["plane"][0]["k"] == q(-2 * k)
    assert b.sections["box"][0]["center"] == (0, q(-k), q(3 * k))
    # tree 3 (s3 u wall) is unbounded; trees 1 and 2 are bounded
    assert nodes[roots[2]]["bradius"] == 0
    assert nodes[roots[0]]["bradius"] > 0 and nodes[roots[1]]["bradius"] > 0


def _inside(kind: str, t: dict[str, Any], p: list[float]) -> bool:
    """Point p (user units) inside leaf t (the scene's own description)."""
    if kind == "sphere":
        return math.dist(p, t["center"]) <= t["radius"]
    if kind == "plane":
        return sum(n * x for n, x in zip(t["normal"], p, strict=True)) <= t.get("offset", 0)
    if kind == "box":
        rot = rotation(*t.get("rotate", [0, 0, 0]))
        rel = [x - c for x, c in zip(p, t["center"], strict=True)]
        local = [sum(rot[i][j] * rel[i] for i in range(3)) for j in range(3)]  # R^T rel
        return all(abs(local[j]) <= t["size"][j] / 2 for j in range(3))
    a, b_ = t["from"], t["to"]
    axis = [y - x for x, y in zip(a, b_, strict=True)]
    h = math.sqrt(sum(x * x for x in axis))
    w = [x / h for x in axis]
    rel = [x - c for x, c in zip(p, a, strict=True)]
    s = sum(x * y for x, y in zip(rel, w, strict=True))
    perp = [rel[i] - s * w[i] for i in range(3)]
    return 0 <= s <= h and math.sqrt(sum(x * x for x in perp)) <= t["radius"]


@pytest.mark.slow
def test_csg_bounds_cover_the_solid() -> None:
    """Every grid point inside a bounded tree's solid (evaluated here from the
    scene text) lies in the node's bounding sphere."""
    import tomllib

    b = compiled(CSG_SCENE)
    k = 2.0 ** b.sections["render"][0]["scale_log2"]
    roots = check_csg_layout(b)
    d = tomllib.loads(CSG_SCENE)
    named: dict[str, tuple[str, dict[str, Any]]] = {}
    for kind in ("sphere", "plane", "box", "cylinder", "csg"):
        for t in d[kind]:
            if "name" in t:
                named[t["name"]] = (kind, t)
    used = {t[s] for t in d["csg"] for s in ("a", "b")}
    scene_roots = [t for t in d["csg"] if t.get("name") not in used]

    def member(t: dict[str, Any], p: list[float]) -> bool:
        ins = []
        for side in ("a", "b"):
            kind, o = named[t[side]]
            ins.append(member(o, p) if kind == "csg" else _inside(kind, o, p))
        return {"union": ins[0] or ins[1], "intersection": ins[0] and ins[1],
                "difference": ins[0] and not ins[1]}[t["op"]]

    boxes = [((-1.2, -1.2, -1.2), (1.2, 1.2, 1.2)), ((-4, -1.5, -1.2), (-2, 2.2, 1.2))]
    for i, (lo, hi) in enumerate(boxes):
        node = b.sections["csg"][roots[i]]
        cen = [c / Q16 / k for c in node["bcenter"]]
        rad = node["bradius"] / Q16 / k
        n_in = 0
        steps = 24
        for ix in range(steps + 1):
            for iy in range(steps + 1):
                for iz in range(steps + 1):
                    p = [lo[j] + (hi[j] - lo[j]) * (ix, iy, iz)[j] / steps for j in range(3)]
                    if member(scene_roots[i], p):
                        n_in += 1
                        assert math.dist(p, cen) <= rad, (i, p)
        assert n_in > 100, (i, "the grid must sample the solid")
