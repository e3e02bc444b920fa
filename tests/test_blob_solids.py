"""BOX and CYLINDER records: a box's axes (the columns of its rotation),
half sizes and bounding sphere; a cylinder's base, unit axis, length,
radius and a bound that holds both end discs."""
from __future__ import annotations

import math

from blob_parse import MIN, Q16, Q30, compiled, q, rotation, unit_len


def _idot(a: tuple[int, ...], b: tuple[int, ...]) -> int:
    return sum(x * y for x, y in zip(a, b, strict=True))


BOXES = [([1, -0.5, 2], [2, 0.5, 1.25], [30, -45, 70]),
         ([-2, 1, 0], [1, 1, 1], [0, 0, 0]),
         ([0, 2, -1], [0.3, 1.7, 0.9], [90, 0, 0]),
         ([0.25, 0, 0.5], [1.5, 0.25, 3], [-120, 15.5, 200])]


def test_box_axes_half_sizes_and_bound() -> None:
    text = MIN + "".join(f"[[box]]\ncenter = {c}\nsize = {s}\nrotate = {r}\n"
                         for c, s, r in BOXES)
    b = compiled(text)
    k = 2.0 ** b.sections["render"][0]["scale_log2"]
    boxes = b.sections["box"]
    assert len(boxes) == len(BOXES)
    for (c, s, r), rec in zip(BOXES, boxes, strict=True):
        rot = rotation(*r)
        assert rec["center"] == tuple(q(x * k) for x in c)
        for j in range(3):  # e_j is column j of R
            want = [rot[i][j] for i in range(3)]
            assert all(abs(rec["e"][j][i] - want[i] * Q30) <= 1 for i in range(3)), (r, j)
            assert abs(unit_len(rec["e"][j]) - 1) <= 2 ** -20
        for i in range(3):
            for j in range(i + 1, 3):
                assert abs(_idot(rec["e"][i], rec["e"][j])) <= Q30 * Q30 * 2 ** -20
        assert rec["h"] == tuple(q(x / 2 * k) for x in s)
        hlen = math.sqrt(sum(x * x for x in rec["h"]))
        assert hlen <= rec["bradius"] <= hlen + 16  # covers every corner, a few LSB slack
        assert rec["bradius"] <= 128 * Q16
        assert rec["flags"] == 0
    # Rx(90) turns +y into +z: e1 = (0, 0, 1), e2 = (0, -1, 0)
    assert boxes[2]["e"][1] == (0, 0, Q30) and boxes[2]["e"][2] == (0, -Q30, 0)
    assert boxes[1]["e"] == [(Q30, 0, 0), (0, Q30, 0), (0, 0, Q30)]


CYLINDERS = [([1, -2, 0.5], [-1.5, 2, 3], 0.4),
             ([0, 0, 0], [0, 3, 0], 1.25),
             ([-3, 1, 1], [3, 1.5, -2], 0.05)]


def test_cylinder_axis_length_radius_and_bound() -> None:
    text = MIN + "".join(f"[[cylinder]]\nfrom = {a}\nto = {b_}\nradius = {r}\n"
                         for a, b_, r in CYLINDERS)
    b = compiled(text)
    k = 2.0 ** b.sections["render"][0]["scale_log2"]
    cyls = b.sections["cylinder"]
    assert len(cyls) == len(CYLINDERS)
    for (a, b_, r), rec in zip(CYLINDERS, cyls, strict=True):
        axis = [y - x for x, y in zip(a, b_, strict=True)]
        length = math.sqrt(sum(x * x for x in axis))
        assert rec["a"] == tuple(q(x * k) for x in a)
        assert all(abs(rec["w"][i] - axis[i] / length * Q30) <= 1 for i in range(3))
        assert abs(unit_len(rec["w"]) - 1) <= 2 ** -20
        assert rec["length"] == q(length * k)
        assert rec["radius"] == q(r * k)
        assert 0 < rec["length"] <= 128 * Q16 and Q16 >> 12 <= rec["radius"] <= 64 * Q16
        # both end discs inside the bound: |end - centre| + radius <= bound
        end_b = [rec["a"][i] + rec["length"] * rec["w"][i] / Q30 for i in range(3)]
        assert all(abs(x) <= 64 * Q16 for x in end_b)
        for end in (rec["a"], end_b):
            assert math.dist(end, rec["bcenter"]) + rec["radius"] <= rec["bradius"]
        # and not much more than the smallest such sphere
        assert rec["bradius"] <= rec["length"] / 2 + rec["radius"] + 16
        assert rec["bradius"] <= 128 * Q16 and rec["flags"] == 0
