"""Say where two renders of a scene differ, in terms of the scene.

Given a scene and two images of it (simulator and reference), classify each
pixel that is off by more than the tolerance by what the reference's ray path
does around it:
  edge@depthD     the object hit at bounce D (0 = primary) changes within the
                  pixel's 3x3 neighbourhood (a silhouette, the horizon, a
                  mirror showing one); D is the first bounce where it changes
  checker@depthD  same objects, but the checker square changes at bounce D
  shadow@depthD   same objects and squares, but a light's visibility changes
  smooth          none of these: the shading itself differs (e.g. a
                  highlight, a gradient) - the interesting case
Used by accuracy_report.py --explain and in test_accuracy's failure messages.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .harness import TOL_8BIT
from .render import _dot, _Objects, base_color, primary_rays, transmit
from .scene import Scene


@dataclass
class Paths:
    ids: np.ndarray      # (H, W, D) object hit at each bounce, −1 miss, −2 not traced
    square: np.ndarray   # (H, W, D) checker square parity (0/1), −1 where no checker
    visible: np.ndarray  # (H, W, D, lights) light reaches the hit point (n·l > 0, unshadowed)


def trace_paths(scene: Scene, width: int, height: int) -> Paths:
    """The reference's ray tree along one path per pixel, recording what it hit.

    The path follows the heavier child at each hit: the transmitted ray when
    kt > kr (and it is not totally reflected), else the reflected one.
    """
    objs = _Objects(scene)
    o, d = primary_rays(scene, width, height)
    n_pix, depths, nl = o.shape[0], scene.max_bounces + 1, max(len(scene.lights), 1)
    ids = np.full((n_pix, depths), -2)
    square = np.full((n_pix, depths), -1)
    visible = np.zeros((n_pix, depths, nl), dtype=np.int8)
    active = np.arange(n_pix)
    for depth in range(depths):
        if active.size == 0:
            break
        h = objs.hit(o, d)
        ids[active, depth] = h.sid
        hit = h.sid >= 0
        active, o, d = active[hit], o[hit], d[hit]
        h = h.take(hit)
        hid, ng = h.sid, h.ng
        p = o + h.t[:, None] * d
        flip = (_dot(ng, d) > 0)[:, None]
        n = np.where(flip, -ng, ng)
        ns = n if h.ns is None else np.where(flip, -h.ns, h.ns)  # a smooth mesh's (R28)
        c = base_color(objs, hid, p, ng)
        chk = objs.checker[hid]
        is_a = np.all(c == objs.check_a[hid], axis=1)
        square[active, depth] = np.where(chk, np.where(is_a, 0, 1), -1)
        for li, light in enumerate(scene.lights):
            lv = light.position[None, :] - p
            dist = np.linalg.norm(lv, axis=1)
            ldir = lv / dist[:, None]
            lit = _dot(ns, ldir) > 0
            if scene.shadows:
                lit &= objs.transmittance(p + scene.bias * n, ldir, dist) > 0
            visible[active, depth, li] = lit
        last = depth >= scene.max_bounces
        kr = np.zeros(hid.size) if last else objs.kr[hid]
        kt = np.zeros(hid.size) if last else objs.kt[hid]
        to, td, tir = transmit(objs, h, d, n, p, scene.bias)
        through = (kt > kr) & ~tir
        go = (kr > 0) | (kt > 0)
        m = d - 2.0 * _dot(d, ns)[:, None] * ns
        no = np.where(through[:, None], to, p + scene.bias * n)
        nd = np.where(through[:, None], td, m)
        active, o, d = active[go], no[go], nd[go]
    shape = (height, width)
    return Paths(ids.reshape(*shape, depths), square.reshape(*shape, depths),
                 visible.reshape(*shape, depths, nl))


def _changes_nearby(a: np.ndarray) -> np.ndarray:
    """(H, W): True where a's value (any trailing axes) differs within the 3x3 neighbourhood."""
    h, w = a.shape[:2]
    pad = np.pad(a, [(1, 1), (1, 1)] + [(0, 0)] * (a.ndim - 2), mode="edge")
    out = np.zeros((h, w), dtype=bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            sh = pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
            out |= np.any((sh != a).reshape(h, w, -1), axis=2)
    return out


def _first_depth(a: np.ndarray) -> np.ndarray:
    """(H, W): first bounce at which a[..., depth] changes nearby, −1 if never."""
    out = np.full(a.shape[:2], -1)
    for depth in range(a.shape[2] - 1, -1, -1):
        out[_changes_nearby(a[:, :, depth])] = depth
    return out


@dataclass
class Category:
    pixels: int
    sq_share: float  # share of the image's total squared error
    max_err: int
    mean_signed: tuple[float, float, float]  # mean (got − want) per channel
    example: tuple[int, int]  # (x, y)


def classify(scene: Scene, got: np.ndarray, want: np.ndarray) -> dict[str, Category]:
    """Categories of the pixels where got and want differ by more than TOL_8BIT."""
    h, w = want.shape[:2]
    paths = trace_paths(scene, w, h)
    diff = got.astype(np.int64) - want.astype(np.int64)
    err = np.abs(diff).max(axis=2)
    sq = (diff.astype(np.float64) ** 2).sum(axis=2)
    total = sq.sum() or 1.0
    e_obj = _first_depth(paths.ids)
    e_chk = _first_depth(paths.square)
    e_vis = _first_depth(paths.visible.reshape(h, w, paths.ids.shape[2], -1))
    label = np.full((h, w), "", dtype=object)
    for y, x in zip(*np.nonzero(err > TOL_8BIT), strict=True):
        if e_obj[y, x] >= 0:
            label[y, x] = f"edge@depth{e_obj[y, x]}"
        elif e_chk[y, x] >= 0:
            label[y, x] = f"checker@depth{e_chk[y, x]}"
        elif e_vis[y, x] >= 0:
            label[y, x] = f"shadow@depth{e_vis[y, x]}"
        else:
            label[y, x] = "smooth"
    out = {}
    for name in sorted(set(label[label != ""])):
        mask = label == name
        ys, xs = np.nonzero(mask)
        out[name] = Category(
            pixels=int(mask.sum()), sq_share=float(sq[mask].sum() / total),
            max_err=int(err[mask].max()),
            mean_signed=tuple(float(v) for v in diff[mask].mean(axis=0)),
            example=(int(xs[0]), int(ys[0])),
        )
    return out


def describe(cats: dict[str, Category]) -> str:
    if not cats:
        return "no pixel beyond tolerance"
    return "; ".join(
        f"{k}: {c.pixels} px ({100 * c.sq_share:.0f}% of sq. err, max {c.max_err}, "
        f"mean got−want {c.mean_signed[0]:+.0f}/{c.mean_signed[1]:+.0f}/{c.mean_signed[2]:+.0f}, "
        f"e.g. x={c.example[0]} y={c.example[1]})"
        for k, c in cats.items()
    )
