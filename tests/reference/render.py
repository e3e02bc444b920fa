"""Double-precision reference implementation of the DESIGN.md Render spec.

Written from the spec text only; it shares no code with the C core or the host
package. Everything is vectorised with numpy: a "ray batch" is an (N, 3) array
of origins and one of unit directions, intersection tests run for a whole batch
against all objects of a kind at once ((N, objects) arrays, in chunks to bound
memory), and the bounce loop of the spec runs over the batch of still-active
rays, so one 240x240 frame is a handful of numpy passes, not 57,600 Python
iterations.

Readings of the spec where the text leaves a choice (each also noted at the
place it is implemented):
  R1  "t > 0" is strict for every kind of ray, and a plane or triangle is missed
      only when d·n is exactly 0 (in double).
  R2  Shadow rays start at p + bias·n (n the facing normal) and go along
      l = normalize(light − p); "0 < t < |light − p|" measures t along that
      offset ray against the un-offset distance, exactly as written.
  R3  One-sided triangles are hit only when d·n < 0 with n the triangle's own
      normal, for primary, shadow and reflection rays alike.
  R4  max(0, m·l)^shininess with shininess 0 is 1 (0^0 = 1, as pow does); the
      specular term of a light is skipped with the rest of it when n·l ≤ 0.
  R5  A checker picks A/B with the unflipped geometric normal (sphere: (p−c)/ρ;
      plane/triangle: the unit normal as given), argmax of |n_k| taking the
      lowest k on ties; floor() rounds towards −∞ (so the square at the origin
      straddles nothing: [0, s) is square 0, [−s, 0) is square −1).
  R6  Background uses d_y of the world frame (the ray direction's y component),
      for primary and reflected rays alike.
  R7  Ties between objects at exactly the same t go to the lower object index
      in the order spheres, planes, triangles (each in file order).
  R8  Where background is only half given (horizon without zenith or vice
      versa), the missing half is black, like the default background.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .scene import Scene, load_scene

CHUNK_ELEMENTS = 1 << 21  # rays x objects per intersection chunk


class _Objects:
    """All objects of a scene as flat arrays, with one global index each."""

    def __init__(self, scene: Scene) -> None:
        self.ns = len(scene.spheres)
        self.np_ = len(scene.planes)
        self.nt = len(scene.triangles)
        mats = [m for *_, m in scene.spheres] + [m for *_, m in scene.planes] + [
            m for *_, m in scene.triangles
        ]
        self.count = len(mats)
        if self.ns:
            self.sc = np.array([c for c, _, _ in scene.spheres])
            self.sr = np.array([r for _, r, _ in scene.spheres])
        if self.np_:
            self.pn = np.array([n for n, _, _ in scene.planes])
            self.pk = np.array([k for _, k, _ in scene.planes])
        if self.nt:
            v = np.array([vs for vs, _, _ in scene.triangles])  # (T, 3, 3)
            v0, v1, v2 = v[:, 0], v[:, 1], v[:, 2]
            n = np.cross(v1 - v0, v2 - v0)
            n /= np.linalg.norm(n, axis=1, keepdims=True)
            self.tv0, self.tv1, self.tv2 = v0, v1, v2
            self.tn = n
            self.tk = np.einsum("ij,ij->i", n, v0)
            self.tds = np.array([ds for _, ds, _ in scene.triangles], dtype=bool)
            self.te = []
            self.tae = []
            for a, b in ((v0, v1), (v1, v2), (v2, v0)):
                e = np.cross(n, b - a)
                self.te.append(e)
                self.tae.append(np.einsum("ij,ij->i", a, e))
        # Materials, per global object index.
        o = max(self.count, 1)
        self.color = np.zeros((o, 3))
        self.check_a = np.zeros((o, 3))
        self.check_b = np.zeros((o, 3))
        self.checker = np.zeros(o, dtype=bool)
        self.check_size = np.ones(o)
        self.kd = np.zeros(o)
        self.ks = np.zeros(o)
        self.shin = np.zeros(o)
        self.kr = np.zeros(o)
        for i, m in enumerate(mats):
            self.color[i] = m.color
            if m.checker is not None:
                self.checker[i] = True
                self.check_a[i], self.check_b[i] = m.checker
            self.check_size[i] = m.checker_size
            self.kd[i] = m.diffuse
            self.ks[i] = m.specular
            self.shin[i] = m.shininess
            self.kr[i] = m.reflect

    # -- intersection ------------------------------------------------------

    def _spheres(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        """(N, S) hit distances, inf where missed (geometric method)."""
        oc = self.sc[None, :, :] - o[:, None, :]  # c − o
        tca = np.einsum("nsk,nk->ns", oc, d)
        d2 = np.einsum("nsk,nsk->ns", oc, oc) - tca * tca
        r2 = self.sr * self.sr
        hit = d2 <= r2[None, :]  # miss if d² > ρ²
        thc = np.sqrt(np.where(hit, r2[None, :] - d2, 0.0))
        t0 = tca - thc
        t1 = tca + thc
        t = np.where(t0 > 0, t0, np.where(t1 > 0, t1, np.inf))  # R1: strictly > 0
        return np.where(hit, t, np.inf)

    def _planes(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        dn = d @ self.pn.T
        on = o @ self.pn.T
        ok = dn != 0  # R1: miss only if d·n is exactly 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.pk[None, :] - on) / np.where(ok, dn, 1.0)
        return np.where(ok & (t > 0), t, np.inf)

    def _triangles(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        dn = d @ self.tn.T
        on = o @ self.tn.T
        # R3: a one-sided triangle is hit only when d·n < 0, for every ray kind.
        ok = np.where(self.tds[None, :], dn != 0, dn < 0)
        t = (self.tk[None, :] - on) / np.where(ok, dn, 1.0)
        ok &= t > 0
        tt = np.where(ok, t, 0.0)
        # Edge test ((b − a) × (q − a))·n ≥ 0 for the edges (v0,v1), (v1,v2),
        # (v2,v0), with q = o + t·d. By the scalar triple product it equals
        # (q − a)·(n × (b − a)) = o·e + t·(d·e) − a·e with e = n × (b − a):
        # the same number (up to double rounding), but three (N,3)@(3,T)
        # products instead of an (N,T,3) cross product per edge.
        for e, ae in zip(self.te, self.tae, strict=True):
            ok &= (o @ e.T) + tt * (d @ e.T) - ae[None, :] >= 0
        return np.where(ok, t, np.inf)

    def nearest(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest t > 0 and the global object index (−1, inf on a miss)."""
        n = o.shape[0]
        t_best = np.full(n, np.inf)
        id_best = np.full(n, -1, dtype=np.int64)
        if n == 0 or self.count == 0:
            return t_best, id_best
        step = max(1, CHUNK_ELEMENTS // max(self.ns, self.np_, self.nt, 1))
        for s in range(0, n, step):
            oo, dd = o[s : s + step], d[s : s + step]
            parts = []
            if self.ns:
                parts.append(self._spheres(oo, dd))
            if self.np_:
                parts.append(self._planes(oo, dd))
            if self.nt:
                parts.append(self._triangles(oo, dd))
            allt = np.concatenate(parts, axis=1)
            # R7: argmin takes the first (lowest index) of equal minima.
            idx = np.argmin(allt, axis=1)
            tb = allt[np.arange(len(idx)), idx]
            t_best[s : s + step] = tb
            id_best[s : s + step] = np.where(np.isfinite(tb), idx, -1)
        return t_best, id_best

    def geometric_normal(self, ids: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Unflipped geometric normal at hit points p of objects ids."""
        ng = np.zeros_like(p)
        sph = ids < self.ns
        if self.ns and sph.any():
            i = ids[sph]
            ng[sph] = (p[sph] - self.sc[i]) / self.sr[i][:, None]
        pl = (ids >= self.ns) & (ids < self.ns + self.np_)
        if pl.any():
            ng[pl] = self.pn[ids[pl] - self.ns]
        tr = ids >= self.ns + self.np_
        if tr.any():
            ng[tr] = self.tn[ids[tr] - self.ns - self.np_]
        return ng


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("nk,nk->n", a, b)


def primary_rays(scene: Scene, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Origins and unit directions of the primary rays, row-major (y, x)."""
    f = scene.cam_look - scene.cam_pos
    f = f / np.linalg.norm(f)
    r = np.cross(f, scene.cam_up)
    r = r / np.linalg.norm(r)
    u = np.cross(r, f)
    t = math.tan(math.radians(scene.fov) / 2.0)
    xs = (2.0 * (np.arange(width) + 0.5) / width - 1.0) * t * (width / height)
    ys = (1.0 - 2.0 * (np.arange(height) + 0.5) / height) * t
    a = np.broadcast_to(xs[None, :], (height, width)).reshape(-1)
    b = np.broadcast_to(ys[:, None], (height, width)).reshape(-1)
    d = f[None, :] + a[:, None] * r[None, :] + b[:, None] * u[None, :]
    d = _normalize(d)
    o = np.broadcast_to(scene.cam_pos, d.shape).copy()
    return o, d


def background(scene: Scene, d: np.ndarray) -> np.ndarray:
    # R6: world-frame d_y.
    s = np.maximum(0.0, d[:, 1])[:, None]
    return scene.horizon[None, :] + (scene.zenith - scene.horizon)[None, :] * s


def base_color(objs: _Objects, ids: np.ndarray, p: np.ndarray, ng: np.ndarray) -> np.ndarray:
    c = objs.color[ids].copy()
    chk = objs.checker[ids]
    if chk.any():
        pc, nc, ic = p[chk], ng[chk], ids[chk]
        # R5: np.argmax returns the first maximum, i.e. the lowest k on a tie.
        k = np.argmax(np.abs(nc), axis=1)
        other = np.array([[1, 2], [0, 2], [0, 1]])[k]  # i < j, the other two axes
        rows = np.arange(len(k))
        s = objs.check_size[ic]
        fi = np.floor(pc[rows, other[:, 0]] / s)
        fj = np.floor(pc[rows, other[:, 1]] / s)
        even = np.mod(fi + fj, 2.0) == 0
        c[chk] = np.where(even[:, None], objs.check_a[ic], objs.check_b[ic])
    return c


def shade(
    scene: Scene, objs: _Objects, ids: np.ndarray, p: np.ndarray, d: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local colour L, facing normal n and mirror direction m at hits p."""
    ng = objs.geometric_normal(ids, p)
    n = np.where((_dot(ng, d) > 0)[:, None], -ng, ng)  # facing normal
    c = base_color(objs, ids, p, ng)
    m = d - 2.0 * _dot(d, n)[:, None] * n
    kd = objs.kd[ids][:, None]
    ks = objs.ks[ids]
    shin = objs.shin[ids]
    col = scene.ambient * c
    for light in scene.lights:
        lv = light.position[None, :] - p
        dist = np.linalg.norm(lv, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            ldir = lv / dist[:, None]
        ndl = _dot(n, ldir)
        lit = ndl > 0  # a light with n·l ≤ 0 adds nothing
        if scene.shadows and lit.any():
            idx = np.nonzero(lit)[0]
            so = p[idx] + scene.bias * n[idx]  # R2: from p + bias·n along l
            ts, _ = objs.nearest(so, ldir[idx])
            blocked = ts < dist[idx]  # nearest is already > 0
            lit[idx[blocked]] = False
        if not lit.any():
            continue
        ml = np.maximum(0.0, _dot(m[lit], ldir[lit]))
        spec = ks[lit] * np.power(ml, shin[lit])  # R4: 0^0 = 1
        term = kd[lit] * c[lit] * ndl[lit][:, None] + spec[:, None]
        col[lit] += light.color[None, :] * term
    return col, n, m


def render_linear(scene: Scene, width: int, height: int) -> np.ndarray:
    """Linear colour (H, W, 3) before clamping and encoding."""
    objs = _Objects(scene)
    o, d = primary_rays(scene, width, height)
    npix = o.shape[0]
    colour = np.zeros((npix, 3))
    w = np.ones(npix)
    active = np.arange(npix)
    for depth in range(scene.max_bounces + 1):
        if active.size == 0:
            break
        t, ids = objs.nearest(o, d)
        miss = ids < 0
        if miss.any():
            colour[active[miss]] += w[miss][:, None] * background(scene, d[miss])
        hit = ~miss
        active, o, d, t, ids, w = active[hit], o[hit], d[hit], t[hit], ids[hit], w[hit]
        p = o + t[:, None] * d
        L, n, m = shade(scene, objs, ids, p, d)
        kr = objs.kr[ids] if depth < scene.max_bounces else np.zeros(ids.size)
        colour[active] += (w * (1.0 - kr))[:, None] * L
        go = kr != 0
        active = active[go]
        w = w[go] * kr[go]
        o = p[go] + scene.bias * n[go]
        d = m[go]
    return colour.reshape(height, width, 3)


def encode(colour: np.ndarray) -> np.ndarray:
    """Linear colour → 8-bit sRGB-ish (gamma 2.0): floor(√clamp(c)·255 + ½)."""
    v = np.sqrt(np.clip(colour, 0.0, 1.0))
    return np.floor(v * 255.0 + 0.5).astype(np.uint8)


def rgb565(rgb8: np.ndarray) -> np.ndarray:
    """The spec's RGB565 conversion from 8-bit: (r5, g6, b5) as integer arrays."""
    v = rgb8.astype(np.int64)
    r5 = (v[..., 0] * 31 + 127) // 255
    g6 = (v[..., 1] * 63 + 127) // 255
    b5 = (v[..., 2] * 31 + 127) // 255
    return np.stack([r5, g6, b5], axis=-1)


def render(
    source: str | Path | dict | Scene, width: int | None = None, height: int | None = None
) -> np.ndarray:
    """Render a scene (path, parsed dict or Scene) to a uint8 (H, W, 3) RGB888 image."""
    scene = source if isinstance(source, Scene) else load_scene(source)
    w = scene.width if width is None else width
    h = scene.height if height is None else height
    return encode(render_linear(scene, w, h))
