"""Double-precision reference implementation of docs/render-spec.md.

Written from the spec text only; it shares no code with the C core or the host
package. Everything is vectorised with numpy: a "ray batch" is an (N, 3) array
of origins and one of unit directions, intersection tests run for a whole batch
against all spheres / planes / triangles at once ((N, objects) arrays, in chunks
to bound memory) and against each box, cylinder and csg tree in turn, and the
ray tree of the spec is evaluated breadth-first over batches (every ray of one
depth at once), so one 240x240 frame is a few hundred numpy passes, not
57,600 Python iterations. CSG evaluates padded interval lists: an operand along
a batch is (N, K, 2) arrays of interval ends (t, outward normal, surface),
combined by sorting the ends and sweeping inside-counts. A mesh is a bounding-
volume tree over its faces, walked breadth-first by a whole batch of (ray, node)
pairs at once; the faces of the leaves reached are tested with the very
arithmetic of [[triangle]] (_face_hits), so a mesh face and the same triangle
give the same bits, and the tree only culls (it never changes the answer).

Readings of the spec where the text leaves a choice (each also noted at the
place it is implemented; docs/render-spec.md, "Readings this implementation
chose", restates them):
  R1  "t > 0" is strict for every kind of ray, and a plane or triangle is missed
      only when d·n is exactly 0 (in double).
  R2  Shadow rays start at p + bias·n (n the facing normal) and go along
      l = normalize(light − p); "0 < t < |light − p|" measures t along that
      offset ray against the un-offset distance, exactly as written.
  R3  One-sided triangles are hit only when d·n < 0 with n the triangle's own
      normal, for primary, shadow, reflected and transmitted rays alike.
  R4  max(0, m·l)^shininess with shininess 0 is 1 (0^0 = 1, as pow does); the
      specular term of a light is skipped with the rest of it when n·l ≤ 0.
  R5  A checker picks A/B with the unflipped geometric normal (sphere: (p−c)/ρ;
      plane/triangle: the unit normal as given; box/cylinder/csg: the outward
      normal of the surface hit), argmax of |n_k| taking the lowest k on ties;
      floor() rounds towards −∞ (so the square at the origin straddles
      nothing: [0, s) is square 0, [−s, 0) is square −1).
  R6  Background uses d_y of the world frame (the ray direction's y component),
      for primary, reflected and transmitted rays alike.
  R7  Ties between objects at exactly the same t go to the lower object index
      in the order spheres, planes, triangles, boxes, cylinders, csg trees
      (each in file order; a csg tree is ordered by its root node's place
      among the [[csg]] tables).
  R8  Where background is only half given (horizon without zenith or vice
      versa), the missing half is black, like the default background.
  R9  A solid's interval is closed: a drawn sphere, box or cylinder touched in
      a single point (t_in = t_out: tangent, an edge or corner grazed) is hit
      there ("miss if t_in > t_out"). Zero-length intervals are dropped only
      from a csg node's list (after each Boolean operation), as written, so a
      tangent leaf adds nothing inside a tree.
  R10 Boolean operations treat the intervals as closed sets: at equal t an
      interval start is taken before an interval end, so two intervals of a
      union that touch merge into one (no surface inside the union), and an
      intersection or difference that leaves only a point leaves a
      zero-length interval, which is dropped.
  R11 Interval ends at ±∞ (a half-space, or a slab / cylinder side parallel to
      the ray) are no surface: a csg tree whose first end with t > 0 is at +∞
      is missed there, and such ends are never crossed by a shadow ray.
  R12 A half-space operand `n·p ≤ offset` with d·n = 0 exactly is the whole
      line when n·o ≤ offset (the boundary counts as inside, like the closed
      intervals) and nothing otherwise; its outward normal is +n.
  R13 A csg hit is a solid hit for transmission (it refracts, entering or
      leaving by the sign of d·n_geom with n_geom the parity-corrected outward
      normal), whichever leaf kind made the surface, a half-space included. A
      plane or triangle drawn by itself is thin (straight through).
  R14 Shadows: each interval end of a solid crossed in 0 < t < |light − p|
      multiplies vis by the transparency of the material that end's surface
      shows (for a csg tree: its leaf's material after the outermost-node
      rule), so a ray passing through a glass ball of kt 0.8 gets 0.64; vis
      multiplies the whole light term (diffuse and specular).
  R15 The local term uses kr and kt as the material gives them (0, 0 at depth
      max_bounces): colour += w·(1 − kr − kt)·L; on total internal reflection
      the reflected ray then carries w·(kr + kt), in the pseudocode's order.
      Total internal reflection is k < 0 strictly; d·n_geom = 0 exactly
      counts as leaving (not "against the ray").
  R16 The transmitted direction e·d + (e·c − √k)·n is used as computed (unit
      length up to rounding, not renormalised); its origin is p − bias·n with
      the facing normal n, for thin and solid surfaces alike.
  R17 Cylinder side: |o⊥ + t·d⊥|² = ρ² is solved with the cancellation-free
      quadratic (q = −½(B + sign(B)√disc), roots q/A and C/q), the same roots
      as the textbook formula; "d⊥ = 0" is tested exactly (A = 0 in double)
      and "|o⊥| ≤ ρ" as |o⊥|² ≤ ρ². The side wins a tie with a cap at both
      t_in and t_out; a cap's normal is chosen by the sign of d·w (entering
      through a when d·w > 0).
  R18 Box: di = 0 is tested exactly, as written; rotation matrices are built in
      double from the degrees (cos 90° is 6e-17, not 0), so a slab of a
      rotated box is never exactly parallel — the same picture in the limit.
  R19 A csg node "sets a material key" when it has `material` or any inline
      material key; its material is built like an object's (defaults, then the
      named material, then its inline keys) and replaces the whole material of
      every leaf below it; the outermost such node wins. The material of a hit
      on a csg tree (colour, checker, reflect, transparency, ior) is that of
      the leaf surface hit, resolved this way.
  R20 Sampling: with samples = n² the sample (i, j) of pixel (x, y) is the ray
      through (x + (i+½)/n, y + (j+½)/n); each sample's colour is clamped to
      0..1 per channel, the mean of the n² is encoded once.
  R21 Dither is computed exactly in integers: floor(r8·31/255 + (M+½)/16) is
      (r8·31·32 + (2M+1)·255) // 8160 (and 63 for green), then min(31 or 63, ·),
      so no float rounding can move a value that lands on an integer.
      (x, y) are image coordinates, row 0 at the top.
  R22 The ray tree is evaluated breadth-first (all rays of one depth at once);
      the colour is the same sum as the spec's depth-first walk, up to the
      order of the double additions.
  R23 Shadow transmittance uses each material's transparency at every depth,
      also at a hit at depth max_bounces, where the ray tree itself takes
      kt = 0 (vis is defined by the surfaces' kt, not by the ray's depth).
  R24 Operands' names and object names share one namespace (unique across
      every object and csg node); material names are a separate namespace.
Meshes (render-spec version 3; docs/render-spec.md does not restate these yet):
  R25 Meshes come after every other kind in the tie order of R7 (sphere, plane,
      triangle, box, cylinder, csg, mesh; meshes in file order), and a tie
      between two faces of one mesh goes to the lower face index (file order
      after fanning). A mesh is one surface index with one material. A mesh
      is thin: vis gains kt^k for the k faces a shadow ray crosses.
  R26 A face has zero area, and is dropped, when
      |(v1 − v0) × (v2 − v0)| <= 1e-12 · (its longest edge)², computed on the
      world-space face divided by its largest |coordinate| (so no units and
      no overflow matter). A file without faces, or whose every face is
      dropped, is an error.
  R27 Smooth normals merge vertices whose world coordinates are exactly equal
      (−0 and +0 alike) over the faces kept. A vertex whose summed cross
      product is the zero vector gets the zero vector (it adds nothing to the
      mix); the barycentric weights are used as computed at q = o + t·d, not
      clamped or renormalised (the mix is normalised anyway); a mix of zero
      length falls back to the geometric normal.
  R28 The shading normal flips with the geometric one (only when
      n_geom·d > 0) and is used as it is, also where it then faces away from
      the ray: n·l, the cut-off n·l <= 0 and the mirror direction m (and so
      the reflected ray's direction) use it; the offsets of shadow, reflected
      and transmitted rays and the checker use the geometric normal.
  R29 Mesh files: an OBJ positive index may name a vertex defined further
      down (it is resolved against the whole file); index 0 or one out of
      range is an error. A `v` line takes its first three numbers (decimal or
      exponent notation, finite); more are ignored. Text after `#` is a
      comment; a leading UTF-8 byte-order mark is skipped. STL is read by
      numpy-stl, which tells binary from ASCII itself; its float32
      coordinates are widened to double. `file` is relative to the scene
      file's directory (a dict scene: load_scene's base_dir, default the
      current directory).
  R30 A mesh counts in the extent E by the box around the world vertices of
      the faces it keeps (a vertex no kept face uses does not count).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .scene import Box, CsgNode, Cylinder, Leaf, Material, Mesh, Scene, load_scene

CHUNK_ELEMENTS = 1 << 21  # rays x objects per intersection chunk
RAY_CHUNK = 1 << 15       # rays per chunk for boxes, cylinders, csg trees and meshes
MESH_LEAF = 8             # faces per leaf of a mesh's bounding-volume tree
MESH_CHUNK = 1 << 19      # (ray, face) tests per pass over a mesh's leaves
# A mesh's boxes are widened by MESH_PAD × (|o|∞ + the mesh's largest |coordinate|)
# for each ray: far more than the rounding of a face test or a slab test (about
# 1e-16 of the same size), so culling can never lose a hit the face test takes.
MESH_PAD = 1e-9

INF = np.inf
# A convex solid along a batch: t_in, t_out (N,), outward normals there (N, 3), hit mask (N,).
Span = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _normalize(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...k,...k->...", a, b)


# -- triangles, shared by [[triangle]] and the faces of [[mesh]] -----------------


def _vdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a·b over the last axis, written out: unlike a matrix product (whose BLAS
    kernel may sum differently at different sizes), the rounding of each element
    depends only on its own inputs, so a mesh face and the same [[triangle]]
    give bit-identical numbers whatever the batch shapes."""
    r = a[..., 0] * b[..., 0]
    r += a[..., 1] * b[..., 1]  # in place: the same (x0 + x1) + x2, fewer temporaries
    r += a[..., 2] * b[..., 2]
    return r


@dataclass
class _Faces:
    """Per-face constants of the triangle rule: unit normal n (F, 3), plane
    offset k = n·v0 (F,), and per edge (a, b) in (v0,v1), (v1,v2), (v2,v0) the
    vector e = n × (b − a) (F, 3) and a·e (F,)."""
    n: np.ndarray
    k: np.ndarray
    e: list[np.ndarray]
    ae: list[np.ndarray]


def _faces(v0: np.ndarray, v1: np.ndarray, v2: np.ndarray) -> _Faces:
    n = np.cross(v1 - v0, v2 - v0)
    n = n / np.sqrt(_vdot(n, n))[:, None]
    es, aes = [], []
    for a, b in ((v0, v1), (v1, v2), (v2, v0)):
        e = np.cross(n, b - a)
        es.append(e)
        aes.append(_vdot(a, e))
    return _Faces(n, _vdot(n, v0), es, aes)


def _face_hits(o: np.ndarray, d: np.ndarray, n: np.ndarray, k: np.ndarray,
               e: list[np.ndarray], ae: list[np.ndarray], ds: np.ndarray | bool) -> np.ndarray:
    """t of the triangle rule (inf where missed), every argument broadcast
    against the others: rays o, d (..., 3), faces n, e (..., 3), k, ae (...).

    Edge test ((b − a) × (q − a))·n ≥ 0 for the edges (v0,v1), (v1,v2), (v2,v0)
    with q = o + t·d: by the scalar triple product it equals (q − a)·(n × (b − a))
    = o·e + t·(d·e) − a·e with e = n × (b − a), the same number up to double
    rounding, from per-face constants. A zero normal (padding) never hits.
    """
    dn = _vdot(d, n)
    on = _vdot(o, n)
    # R3: a one-sided triangle is hit only when d·n < 0, for every ray kind.
    ok = np.where(ds, dn != 0, dn < 0)
    t = (k - on) / np.where(ok, dn, 1.0)
    ok &= t > 0
    tt = np.where(ok, t, 0.0)
    for ei, ai in zip(e, ae, strict=True):
        x = _vdot(d, ei)
        x *= tt
        x += _vdot(o, ei)  # o·e + t·(d·e) (a sum is the same either way round)
        x -= ai
        ok &= x >= 0
    return np.where(ok, t, INF)


class _MeshTree:
    """One drawn mesh: its faces' constants and a bounding-volume tree over them.

    The tree is built by splitting the faces at the median centroid along the
    longest side of their centroids' box, down to MESH_LEAF faces a leaf. It
    only culls: a ray is tested against the faces of every leaf whose
    (widened, MESH_PAD) box it passes, with the triangle rule's own arithmetic
    (_face_hits), and the nearest hit is chosen by (t, face index), so the
    answer is that of testing every face in file order.

    Rays go down the tree breadth-first as (ray, node) pairs: every pair of a
    level is tested at once, the survivors at inner nodes become two pairs of
    the next level, those at leaves are kept for the face tests.
    """

    def __init__(self, mesh: Mesh, sid: int) -> None:
        self.sid = sid
        v = mesh.verts
        self.v = v
        self.ds = bool(mesh.double_sided)
        self.faces = _faces(v[:, 0], v[:, 1], v[:, 2])
        cr = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        self.area2 = np.sqrt(_vdot(cr, cr))  # |(v1 − v0) × (v2 − v0)|
        self.vn = mesh.vnormals
        self.size = float(np.abs(v).max())
        lo_f, hi_f, cen = v.min(axis=1), v.max(axis=1), v.mean(axis=1)
        # Breadth-first: node i's faces are under[i]; its children are appended.
        under: list[np.ndarray] = [np.arange(len(v))]
        kids: list[tuple[int, int]] = []
        leaves: list[np.ndarray] = []
        i = 0
        while i < len(under):
            idx = under[i]
            if len(idx) <= MESH_LEAF:
                kids.append((-1, len(leaves)))
                leaves.append(np.sort(idx))  # ascending: argmin keeps the lowest index
            else:
                c = cen[idx]
                axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
                order = idx[np.argsort(c[:, axis], kind="stable")]
                half = len(order) // 2
                kids.append((len(under), len(under) + 1))
                under += [order[:half], order[half:]]
            i += 1
        self.lo = np.array([lo_f[idx].min(axis=0) for idx in under])
        self.hi = np.array([hi_f[idx].max(axis=0) for idx in under])
        self.kid = np.array(kids, dtype=np.int64)  # (M, 2): children, or (−1, leaf)
        nl = len(leaves)
        self.leaf_face = np.full((nl, MESH_LEAF), -1, dtype=np.int64)
        for i, f in enumerate(leaves):
            self.leaf_face[i, : len(f)] = f
        # Leaf-major copies of the face constants, zero (never hit) in the padding.
        pad = self.leaf_face < 0
        fi = np.where(pad, 0, self.leaf_face)

        def lm(a: np.ndarray) -> np.ndarray:
            out = a[fi]
            out[pad] = 0.0
            return out

        f = self.faces
        self.ln, self.lk = lm(f.n), lm(f.k)
        self.le = [lm(e) for e in f.e]
        self.lae = [lm(a) for a in f.ae]

    def _pairs(self, o: np.ndarray, d: np.ndarray,
               limit: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(ray, leaf) pairs whose widened leaf box the ray passes with t_far ≥ 0
        (and t_near ≤ limit, for shadow rays)."""
        pad = MESH_PAD * (np.abs(o).max(axis=1, initial=0.0) + self.size)
        rays = np.arange(o.shape[0])
        nodes = np.zeros(o.shape[0], dtype=np.int64)
        out_r, out_l = [rays[:0]], [nodes[:0]]  # so that no rays give no pairs
        while rays.size:
            oo, dd, pp = o[rays], d[rays], pad[rays][:, None]
            lo, hi = self.lo[nodes] - pp, self.hi[nodes] + pp
            par = dd == 0
            dq = np.where(par, 1.0, dd)
            with np.errstate(divide="ignore", over="ignore"):
                ta, tb = (lo - oo) / dq, (hi - oo) / dq
            inside = (oo >= lo) & (oo <= hi)
            near = np.where(par, np.where(inside, -INF, INF), np.minimum(ta, tb)).max(axis=1)
            far = np.where(par, np.where(inside, INF, -INF), np.maximum(ta, tb)).min(axis=1)
            ok = (near <= far) & (far >= 0)
            if limit is not None:
                ok &= near <= limit[rays]
            rays, nodes = rays[ok], nodes[ok]
            kid = self.kid[nodes]
            leaf = kid[:, 0] < 0
            out_r.append(rays[leaf])
            out_l.append(kid[leaf, 1])
            inner = ~leaf
            rays = np.repeat(rays[inner], 2)
            nodes = kid[inner].reshape(-1)
        return np.concatenate(out_r), np.concatenate(out_l)

    def _tests(self, o: np.ndarray, d: np.ndarray, rays: np.ndarray, leaves: np.ndarray):
        """(P, MESH_LEAF) t of the faces of each pair's leaf, in slices of MESH_CHUNK tests."""
        step = max(1, MESH_CHUNK // MESH_LEAF)
        for s in range(0, len(rays), step):
            r, lf = rays[s : s + step], leaves[s : s + step]
            t = _face_hits(o[r][:, None, :], d[r][:, None, :], self.ln[lf], self.lk[lf],
                           [e[lf] for e in self.le], [a[lf] for a in self.lae], self.ds)
            yield r, lf, t

    def nearest(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest t > 0 (inf on a miss) and its face (−1), ties to the lower face."""
        n = o.shape[0]
        best_t = np.full(n, INF)
        best_f = np.full(n, -1, dtype=np.int64)
        rays, leaves = self._pairs(o, d, None)
        cand_r, cand_t, cand_f = [], [], []
        for r, lf, t in self._tests(o, d, rays, leaves):
            j = np.argmin(t, axis=1)  # first minimum: the lowest face of the leaf
            tj = t[np.arange(len(j)), j]
            hit = np.isfinite(tj)
            cand_r.append(r[hit])
            cand_t.append(tj[hit])
            cand_f.append(self.leaf_face[lf[hit], j[hit]])
        if cand_r:
            r, t, f = np.concatenate(cand_r), np.concatenate(cand_t), np.concatenate(cand_f)
            order = np.lexsort((f, t, r))  # by ray, then t, then face index (R25)
            r, t, f = r[order], t[order], f[order]
            first = np.ones(len(r), dtype=bool)
            first[1:] = r[1:] != r[:-1]
            best_t[r[first]] = t[first]
            best_f[r[first]] = f[first]
        return best_t, best_f

    def crossings(self, o: np.ndarray, d: np.ndarray, dist: np.ndarray) -> np.ndarray:
        """How many faces each shadow ray crosses with 0 < t < dist (each face once)."""
        count = np.zeros(o.shape[0])
        rays, leaves = self._pairs(o, d, dist)
        for r, _, t in self._tests(o, d, rays, leaves):
            count += np.bincount(r, weights=(t < dist[r][:, None]).sum(axis=1),
                                 minlength=o.shape[0])
        return count

    def normals(self, f: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Geometric (unit, unflipped) and shading normal of faces f at points p.

        Without smooth both are the face normal. With smooth the shading normal
        is normalize(b0·n0 + b1·n1 + b2·n2) with b0 = ((v2 − v1) × (p − v1))·n /
        |(v1 − v0) × (v2 − v0)| and so on round the face (b1 from the edge
        (v0, v2), b2 from (v0, v1)); a mix of zero length keeps the face normal
        (R27).
        """
        ng = self.faces.n[f]
        if self.vn is None:
            return ng, ng.copy()
        v0, v1, v2 = self.v[f, 0], self.v[f, 1], self.v[f, 2]
        ar = self.area2[f]
        b0 = _vdot(np.cross(v2 - v1, p - v1), ng) / ar
        b1 = _vdot(np.cross(v0 - v2, p - v2), ng) / ar
        b2 = _vdot(np.cross(v1 - v0, p - v0), ng) / ar
        vn = self.vn[f]
        mix = b0[:, None] * vn[:, 0] + b1[:, None] * vn[:, 1] + b2[:, None] * vn[:, 2]
        ln = np.sqrt(_vdot(mix, mix))
        ns = np.where((ln > 0)[:, None], mix / np.where(ln > 0, ln, 1.0)[:, None], ng)
        return ng, ns


# -- intervals along a batch of lines -----------------------------------------


@dataclass
class Ivals:
    """Sorted disjoint intervals along N lines, padded to K per line.

    t (N, K, 2) start/end; n (N, K, 2, 3) outward normal of the end's surface
    (already negated for an odd number of b-sides of a difference); sid (N, K, 2)
    the surface (material) index of the end; valid (N, K).
    """
    t: np.ndarray
    n: np.ndarray
    sid: np.ndarray
    valid: np.ndarray

    def ends(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(N, 2K) t, normals (N, 2K, 3), sid (N, 2K), valid (N, 2K) in line order."""
        n, k = self.t.shape[:2]
        return (self.t.reshape(n, 2 * k), self.n.reshape(n, 2 * k, 3),
                self.sid.reshape(n, 2 * k), np.repeat(self.valid, 2, axis=1))


def _single(t_in: np.ndarray, t_out: np.ndarray, n_in: np.ndarray, n_out: np.ndarray,
            sid: int, ok: np.ndarray) -> Ivals:
    """One interval per line (a convex leaf)."""
    n = t_in.shape[0]
    t = np.stack([t_in, t_out], axis=1)[:, None, :]
    t = np.where(ok[:, None, None], t, INF)
    nn = np.stack([n_in, n_out], axis=1)[:, None, :, :]
    return Ivals(t, nn, np.full((n, 1, 2), sid, dtype=np.int64), ok[:, None].copy())


def sphere_interval(c: np.ndarray, rad: float, o: np.ndarray, d: np.ndarray) -> Span:
    """[tca − thc, tca + thc] (geometric method), normals (q − c)/ρ; ok False on a miss."""
    oc = c[None, :] - o
    tca = _dot(oc, d)
    d2 = _dot(oc, oc) - tca * tca
    ok = d2 <= rad * rad  # miss if d² > ρ²
    thc = np.sqrt(np.where(ok, rad * rad - d2, 0.0))
    t_in, t_out = tca - thc, tca + thc
    n_in = (o + t_in[:, None] * d - c) / rad
    n_out = (o + t_out[:, None] * d - c) / rad
    return t_in, t_out, n_in, n_out, ok


def box_interval(box: Box, o: np.ndarray, d: np.ndarray) -> Span:
    """Slab interval of a (rotated) box; normals −sign(dk)·ek at t_in, +sign(dk)·ek at t_out."""
    e = box.axes  # rows e0, e1, e2
    oi = (o - box.center[None, :]) @ e.T
    di = d @ e.T
    h = box.half[None, :]
    par = di == 0  # R18: exactly as written
    inside = np.abs(oi) <= h
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (-h - oi) / np.where(par, 1.0, di)
        tb = (h - oi) / np.where(par, 1.0, di)
    near = np.where(par, np.where(inside, -INF, INF), np.minimum(ta, tb))
    far = np.where(par, np.where(inside, INF, -INF), np.maximum(ta, tb))
    k_in = np.argmax(near, axis=1)   # first maximum: lowest k on a tie
    k_out = np.argmin(far, axis=1)   # first minimum: lowest k on a tie
    rows = np.arange(o.shape[0])
    t_in, t_out = near[rows, k_in], far[rows, k_out]
    ok = t_in <= t_out  # miss if t_in > t_out (a slab missed in parallel gives +inf > −inf)
    s_in = np.sign(di[rows, k_in])
    s_out = np.sign(di[rows, k_out])
    n_in = -s_in[:, None] * e[k_in]
    n_out = s_out[:, None] * e[k_out]
    return t_in, t_out, n_in, n_out, ok


def cylinder_interval(cyl: Cylinder, o: np.ndarray, d: np.ndarray) -> Span:
    """Side range ∩ cap range; side normal (q − a − ((q−a)·w)w)/ρ, caps −w at a, +w at b."""
    a, rho = cyl.a, cyl.radius
    axis = cyl.b - a
    hgt = float(np.linalg.norm(axis))
    w = axis / hgt
    op = o - a[None, :]
    dw = d @ w
    ow = op @ w
    dp = d - dw[:, None] * w[None, :]
    opp = op - ow[:, None] * w[None, :]
    qa = _dot(dp, dp)
    qb = 2.0 * _dot(opp, dp)
    qc = _dot(opp, opp) - rho * rho
    disc = qb * qb - 4.0 * qa * qc
    para = qa == 0  # R17: d⊥ = 0 exactly
    side_ok = np.where(para, qc <= 0, disc >= 0)
    sq = np.sqrt(np.maximum(disc, 0.0))
    q = -0.5 * (qb + np.where(qb >= 0, sq, -sq))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = q / np.where(para, 1.0, qa)
        r2 = np.where(q != 0, qc / np.where(q != 0, q, 1.0), r1)
    s_in = np.where(para, -INF, np.minimum(r1, r2))
    s_out = np.where(para, INF, np.maximum(r1, r2))
    capz = dw == 0
    cap_ok = np.where(capz, (ow >= 0) & (ow <= hgt), True)
    with np.errstate(divide="ignore", invalid="ignore"):
        c1 = (0.0 - ow) / np.where(capz, 1.0, dw)
        c2 = (hgt - ow) / np.where(capz, 1.0, dw)
    c_in = np.where(capz, -INF, np.minimum(c1, c2))
    c_out = np.where(capz, INF, np.maximum(c1, c2))
    t_in = np.maximum(s_in, c_in)
    t_out = np.minimum(s_out, c_out)
    ok = side_ok & cap_ok & (t_in <= t_out)

    def side_normal(t: np.ndarray) -> np.ndarray:
        tt = np.where(np.isfinite(t), t, 0.0)
        qa_ = o + tt[:, None] * d - a[None, :]
        return (qa_ - (qa_ @ w)[:, None] * w[None, :]) / rho

    up = dw > 0
    cap_in_n = np.where(up[:, None], -w[None, :], w[None, :])    # entering through a when d·w > 0
    cap_out_n = np.where(up[:, None], w[None, :], -w[None, :])
    n_in = np.where((s_in >= c_in)[:, None], side_normal(t_in), cap_in_n)   # side wins a tie
    n_out = np.where((s_out <= c_out)[:, None], side_normal(t_out), cap_out_n)
    return t_in, t_out, n_in, n_out, ok


def halfspace_interval(nrm: np.ndarray, k: float, o: np.ndarray, d: np.ndarray) -> Span:
    """n·p ≤ k along the line: (−∞, t], [t, +∞), all or nothing (R12); normal +n."""
    dn = d @ nrm
    on = o @ nrm
    par = dn == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (k - on) / np.where(par, 1.0, dn)
    t_in = np.where(par, -INF, np.where(dn > 0, -INF, t0))
    t_out = np.where(par, INF, np.where(dn > 0, t0, INF))
    ok = np.where(par, on <= k, True)
    nn = np.broadcast_to(nrm, o.shape)
    return t_in, t_out, nn, nn, ok


def _rows(iv: Ivals, rows: np.ndarray) -> Ivals:
    return Ivals(iv.t[rows], iv.n[rows], iv.sid[rows], iv.valid[rows])


def combine(op: str, A: Ivals, B: Ivals) -> Ivals:
    """Set union / intersection / difference of two interval lists (R10), zero length dropped.

    Lines where the result is empty for certain (no interval in either operand; in
    a for an intersection or difference; in b for an intersection) skip the sort.
    """
    has_a, has_b = A.valid.any(axis=1), B.valid.any(axis=1)
    busy = has_a | has_b if op == "union" else (has_a & has_b if op == "intersection"
                                                  else has_a)
    if busy.all():
        return _combine(op, A, B)
    n = A.t.shape[0]
    rows = np.nonzero(busy)[0]
    if rows.size == 0:
        return Ivals(np.full((n, 1, 2), INF), np.zeros((n, 1, 2, 3)),
                     np.zeros((n, 1, 2), dtype=np.int64), np.zeros((n, 1), dtype=bool))
    sub = _combine(op, _rows(A, rows), _rows(B, rows))
    k = sub.t.shape[1]
    out = Ivals(np.full((n, k, 2), INF), np.zeros((n, k, 2, 3)),
                np.zeros((n, k, 2), dtype=np.int64), np.zeros((n, k), dtype=bool))
    out.t[rows], out.n[rows], out.sid[rows], out.valid[rows] = sub.t, sub.n, sub.sid, sub.valid
    return out


def _combine(op: str, A: Ivals, B: Ivals) -> Ivals:
    n = A.t.shape[0]

    def events(iv: Ivals, flip: bool):
        t, nn, sid, valid = iv.ends()
        k2 = t.shape[1]
        is_end = np.tile(np.array([0, 1], dtype=np.int8), k2 // 2)[None, :].repeat(n, 0)
        delta = np.where(valid, np.where(is_end == 1, -1, 1), 0)
        return np.where(valid, t, INF), (-nn if flip else nn), sid, is_end, delta

    ta, na, sa, ea, da = events(A, False)
    tb, nb, sb, eb, db = events(B, op == "difference")
    t = np.concatenate([ta, tb], axis=1)
    nn = np.concatenate([na, nb], axis=1)
    sid = np.concatenate([sa, sb], axis=1)
    is_end = np.concatenate([ea, eb], axis=1)
    delta_a = np.concatenate([da, np.zeros_like(db)], axis=1)
    delta_b = np.concatenate([np.zeros_like(da), db], axis=1)
    order = np.lexsort((is_end, t), axis=-1)  # by t; starts before ends at equal t (R10)
    t = np.take_along_axis(t, order, 1)
    sid = np.take_along_axis(sid, order, 1)
    nn = np.take_along_axis(nn, order[:, :, None], 1)
    in_a = np.cumsum(np.take_along_axis(delta_a, order, 1), axis=1) > 0
    in_b = np.cumsum(np.take_along_axis(delta_b, order, 1), axis=1) > 0
    if op == "union":
        pred = in_a | in_b
    elif op == "intersection":
        pred = in_a & in_b
    else:
        pred = in_a & ~in_b
    prev = np.concatenate([np.zeros((n, 1), dtype=bool), pred[:, :-1]], axis=1)
    start = pred & ~prev
    end = ~pred & prev
    count = start.sum(axis=1)
    kk = max(int(count.max()) if n else 0, 1)
    i_s = np.argsort(~start, axis=1, kind="stable")[:, :kk]
    i_e = np.argsort(~end, axis=1, kind="stable")[:, :kk]
    valid = np.arange(kk)[None, :] < count[:, None]
    ts = np.take_along_axis(t, i_s, 1)
    te = np.take_along_axis(t, i_e, 1)
    valid &= ts < te  # intervals of zero length are dropped
    out_t = np.stack([ts, te], axis=2)
    out_n = np.stack([np.take_along_axis(nn, i_s[:, :, None], 1),
                      np.take_along_axis(nn, i_e[:, :, None], 1)], axis=2)
    out_s = np.stack([np.take_along_axis(sid, i_s, 1), np.take_along_axis(sid, i_e, 1)], axis=2)
    # Compact: valid intervals first, in order.
    c2 = valid.sum(axis=1)
    k2 = max(int(c2.max()) if n else 0, 1)
    idx = np.argsort(~valid, axis=1, kind="stable")[:, :k2]
    out_t = np.take_along_axis(out_t, idx[:, :, None], 1)
    out_n = np.take_along_axis(out_n, idx[:, :, None, None], 1)
    out_s = np.take_along_axis(out_s, idx[:, :, None], 1)
    valid = np.arange(k2)[None, :] < c2[:, None]
    out_t = np.where(valid[:, :, None], out_t, INF)
    return Ivals(out_t, out_n, out_s, valid)


class _Csg:
    """One drawn csg tree, its leaves numbered as surfaces sid0, sid0 + 1, ..."""

    def __init__(self, root: CsgNode, sid0: int) -> None:
        self.root = root
        self.leaves: list[Leaf] = []
        self._collect(root)
        self.sid0 = sid0
        self._sid = {id(leaf): sid0 + i for i, leaf in enumerate(self.leaves)}

    def _collect(self, node: CsgNode | Leaf) -> None:
        if isinstance(node, Leaf):
            self.leaves.append(node)
        else:
            self._collect(node.a)
            self._collect(node.b)

    def intervals(self, o: np.ndarray, d: np.ndarray, node: CsgNode | Leaf | None = None) -> Ivals:
        node = self.root if node is None else node
        if isinstance(node, Leaf):
            sid = self._sid[id(node)]
            if node.kind == "sphere":
                r = sphere_interval(node.geom[0], node.geom[1], o, d)
            elif node.kind == "box":
                r = box_interval(node.geom, o, d)
            elif node.kind == "cylinder":
                r = cylinder_interval(node.geom, o, d)
            else:
                r = halfspace_interval(node.geom[0], node.geom[1], o, d)
            return _single(*r[:4], sid, r[4])
        return combine(node.op, self.intervals(o, d, node.a), self.intervals(o, d, node.b))


def _first_end(iv: Ivals) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hit of an interval list: the first end with t > 0 (finite, R11)."""
    t, nn, sid, valid = iv.ends()
    cond = valid & (t > 0) & np.isfinite(t)
    first = np.argmax(cond, axis=1)
    has = cond.any(axis=1)
    rows = np.arange(t.shape[0])
    return np.where(has, t[rows, first], INF), nn[rows, first], np.where(has, sid[rows, first], -1)


def _solid_hit(t_in: np.ndarray, t_out: np.ndarray, n_in: np.ndarray, n_out: np.ndarray,
               ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The solid rule: t_in if > 0, else t_out if > 0, else miss."""
    use_in = t_in > 0
    t = np.where(use_in, t_in, t_out)
    ok = ok & (t > 0) & np.isfinite(t)
    return np.where(ok, t, INF), np.where(use_in[:, None], n_in, n_out)


@dataclass
class Hit:
    t: np.ndarray      # (N,) inf on a miss
    sid: np.ndarray    # (N,) surface / material index, −1 on a miss
    ng: np.ndarray     # (N, 3) geometric (outward, unflipped) normal
    solid: np.ndarray  # (N,) bool: a solid's surface (refracts) rather than a thin one
    # (N, 3) shading normal, unflipped: a smooth mesh's interpolated normal, else ng.
    # None stands for ng (a Hit built by hand).
    ns: np.ndarray | None = None

    def take(self, sel: np.ndarray) -> Hit:
        """The hits of the rays selected by a mask or an index array."""
        return Hit(self.t[sel], self.sid[sel], self.ng[sel], self.solid[sel],
                   None if self.ns is None else self.ns[sel])


class _Objects:
    """All drawn objects of a scene, and one material per surface index (sid).

    Surfaces: spheres, planes, triangles, boxes, cylinders (one each, in that
    order), then the leaves of every csg tree, then the meshes (one each: a
    mesh has one material). Candidate columns of a nearest-hit pass follow the
    same kind order (R7, R25): spheres, planes, triangles, boxes, cylinders,
    csg trees, meshes.
    """

    def __init__(self, scene: Scene) -> None:
        self.ns = len(scene.spheres)
        self.np_ = len(scene.planes)
        self.nt = len(scene.triangles)
        self.boxes = list(scene.boxes)
        self.cyls = list(scene.cylinders)
        mats: list[Material] = (
            [m for *_, m in scene.spheres] + [m for *_, m in scene.planes]
            + [m for *_, m in scene.triangles] + [b.material for b in self.boxes]
            + [c.material for c in self.cyls]
        )
        self.box0 = self.ns + self.np_ + self.nt
        self.cyl0 = self.box0 + len(self.boxes)
        self.csgs: list[_Csg] = []
        for root in scene.csgs:
            tree = _Csg(root, len(mats))
            mats += [leaf.material for leaf in tree.leaves]
            self.csgs.append(tree)
        self.meshes: list[_MeshTree] = []
        for mesh in scene.meshes:
            self.meshes.append(_MeshTree(mesh, len(mats)))
            mats.append(mesh.material)
        self.nx = len(self.boxes) + len(self.cyls) + len(self.csgs)
        self.mesh_col0 = self.box0 + self.nx  # candidate column of the first mesh
        self.count = self.mesh_col0 + len(self.meshes)  # drawn objects
        self.nsurf = len(mats)
        if self.ns:
            self.sc = np.array([c for c, _, _ in scene.spheres])
            self.sr = np.array([r for _, r, _ in scene.spheres])
        if self.np_:
            self.pn = np.array([n for n, _, _ in scene.planes])
            self.pk = np.array([k for _, k, _ in scene.planes])
        if self.nt:
            v = np.array([vs for vs, _, _ in scene.triangles])  # (T, 3, 3)
            self.tv0, self.tv1, self.tv2 = v[:, 0], v[:, 1], v[:, 2]
            self.tri = _faces(self.tv0, self.tv1, self.tv2)
            self.tn = self.tri.n
            self.tds = np.array([ds for _, ds, _ in scene.triangles], dtype=bool)
        # Materials, per surface index.
        o = max(self.nsurf, 1)
        self.color = np.zeros((o, 3))
        self.check_a = np.zeros((o, 3))
        self.check_b = np.zeros((o, 3))
        self.checker = np.zeros(o, dtype=bool)
        self.check_size = np.ones(o)
        self.kd = np.zeros(o)
        self.ks = np.zeros(o)
        self.shin = np.zeros(o)
        self.kr = np.zeros(o)
        self.kt = np.zeros(o)
        self.ior = np.ones(o)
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
            self.kt[i] = m.transparency
            self.ior[i] = m.ior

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

    def _sphere_ends(self, o: np.ndarray, d: np.ndarray):
        oc = self.sc[None, :, :] - o[:, None, :]
        tca = np.einsum("nsk,nk->ns", oc, d)
        d2 = np.einsum("nsk,nsk->ns", oc, oc) - tca * tca
        r2 = self.sr * self.sr
        hit = d2 <= r2[None, :]
        thc = np.sqrt(np.where(hit, r2[None, :] - d2, 0.0))
        return tca - thc, tca + thc, hit

    def _planes(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        dn = d @ self.pn.T
        on = o @ self.pn.T
        ok = dn != 0  # R1: miss only if d·n is exactly 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.pk[None, :] - on) / np.where(ok, dn, 1.0)
        return np.where(ok & (t > 0), t, np.inf)

    def _triangles(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        """(N, T) hit distances of the triangle rule, inf where missed."""
        f = self.tri
        return _face_hits(o[:, None, :], d[:, None, :], f.n[None], f.k[None],
                          [e[None] for e in f.e], [a[None] for a in f.ae], self.tds[None, :])

    def _extras(self, o: np.ndarray, d: np.ndarray):
        """Boxes, cylinders, csg trees: (N, X) t, (N, X, 3) normals, (N, X) sid."""
        ts, ns, ss = [], [], []
        for j, box in enumerate(self.boxes):
            t, n = _solid_hit(*box_interval(box, o, d))
            ts.append(t)
            ns.append(n)
            ss.append(np.full(t.shape, self.box0 + j))
        for j, cyl in enumerate(self.cyls):
            t, n = _solid_hit(*cylinder_interval(cyl, o, d))
            ts.append(t)
            ns.append(n)
            ss.append(np.full(t.shape, self.cyl0 + j))
        for tree in self.csgs:
            t, n, s = _first_end(tree.intervals(o, d))
            ts.append(t)
            ns.append(n)
            ss.append(s)
        return np.stack(ts, axis=1), np.stack(ns, axis=1), np.stack(ss, axis=1)

    def hit(self, o: np.ndarray, d: np.ndarray) -> Hit:
        """Nearest hit with t > 0 of every ray of a batch."""
        n = o.shape[0]
        out = Hit(np.full(n, np.inf), np.full(n, -1, dtype=np.int64), np.zeros((n, 3)),
                  np.zeros(n, dtype=bool), np.zeros((n, 3)))
        if n == 0 or self.count == 0:
            return out
        nx = self.nx
        widest = max(self.ns, self.np_, self.nt, 1)
        step = max(1, min(CHUNK_ELEMENTS // widest,
                          RAY_CHUNK if nx or self.meshes else n))
        for s in range(0, n, step):
            oo, dd = o[s : s + step], d[s : s + step]
            parts = []
            if self.ns:
                parts.append(self._spheres(oo, dd))
            if self.np_:
                parts.append(self._planes(oo, dd))
            if self.nt:
                parts.append(self._triangles(oo, dd))
            if nx:
                xt, xn, xs = self._extras(oo, dd)
                parts.append(xt)
            mesh_f = []
            for mesh in self.meshes:
                mt, mf = mesh.nearest(oo, dd)
                parts.append(mt[:, None])
                mesh_f.append(mf)
            allt = np.concatenate(parts, axis=1)
            # R7: argmin takes the first (lowest index) of equal minima.
            idx = np.argmin(allt, axis=1)
            rows = np.arange(len(idx))
            tb = allt[rows, idx]
            found = np.isfinite(tb)
            sl = slice(s, s + len(idx))
            out.t[sl] = tb
            p = oo + np.where(found, tb, 0.0)[:, None] * dd
            sid = np.where(found, idx, -1)
            ng = np.zeros_like(oo)
            solid = np.zeros(len(idx), dtype=bool)
            sph = found & (idx < self.ns)
            if sph.any():
                i = idx[sph]
                ng[sph] = (p[sph] - self.sc[i]) / self.sr[i][:, None]
                solid[sph] = True
            pl = found & (idx >= self.ns) & (idx < self.ns + self.np_)
            if pl.any():
                ng[pl] = self.pn[idx[pl] - self.ns]
            tr = found & (idx >= self.ns + self.np_) & (idx < self.box0)
            if tr.any():
                ng[tr] = self.tn[idx[tr] - self.ns - self.np_]
            ex = found & (idx >= self.box0) & (idx < self.mesh_col0)
            if ex.any():
                j = idx[ex] - self.box0
                ng[ex] = xn[rows[ex], j]
                sid[ex] = xs[rows[ex], j]
                solid[ex] = True
            ns = ng.copy()
            for j, mesh in enumerate(self.meshes):
                me = found & (idx == self.mesh_col0 + j)
                if me.any():  # a mesh is thin: solid stays False
                    ng[me], ns[me] = mesh.normals(mesh_f[j][me], p[me])
                    sid[me] = mesh.sid
            out.sid[sl] = sid
            out.ng[sl] = ng
            out.ns[sl] = ns
            out.solid[sl] = solid
        return out

    def nearest(self, o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest t > 0 and the surface index (−1, inf on a miss)."""
        h = self.hit(o, d)
        return h.t, h.sid

    def geometric_normal(self, ids: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Unflipped geometric normal of spheres, planes and triangles at points p
        (the kinds whose normal follows from the surface and the point alone)."""
        ng = np.zeros_like(p)
        sph = ids < self.ns
        if self.ns and sph.any():
            i = ids[sph]
            ng[sph] = (p[sph] - self.sc[i]) / self.sr[i][:, None]
        pl = (ids >= self.ns) & (ids < self.ns + self.np_)
        if pl.any():
            ng[pl] = self.pn[ids[pl] - self.ns]
        tr = (ids >= self.ns + self.np_) & (ids < self.box0)
        if tr.any():
            ng[tr] = self.tn[ids[tr] - self.ns - self.np_]
        return ng

    # -- shadows -------------------------------------------------------------

    def transmittance(self, o: np.ndarray, d: np.ndarray, dist: np.ndarray) -> np.ndarray:
        """vis: the product of kt over every surface crossed with 0 < t < dist (R14)."""
        n = o.shape[0]
        vis = np.ones(n)
        if n == 0 or self.count == 0:
            return vis
        widest = max(self.ns, self.np_, self.nt, 1)
        step = max(1, min(CHUNK_ELEMENTS // widest, RAY_CHUNK))
        for s in range(0, n, step):
            oo, dd, dl = o[s : s + step], d[s : s + step], dist[s : s + step]
            v = np.ones(len(oo))
            lim = dl[:, None]
            if self.ns:
                t0, t1, ok = self._sphere_ends(oo, dd)
                cnt = (ok & (t0 > 0) & (t0 < lim)).astype(np.int64) + (
                    ok & (t1 > 0) & (t1 < lim))
                v *= np.prod(np.power(self.kt[: self.ns][None, :], cnt), axis=1)
            if self.np_:
                t = self._planes(oo, dd)
                cross = t < lim
                v *= np.prod(np.where(cross, self.kt[self.ns : self.ns + self.np_][None, :], 1.0),
                             axis=1)
            if self.nt:
                t = self._triangles(oo, dd)
                cross = t < lim
                v *= np.prod(np.where(cross, self.kt[self.ns + self.np_ : self.box0][None, :],
                                      1.0), axis=1)
            for j, box in enumerate(self.boxes):
                t_in, t_out, _, _, ok = box_interval(box, oo, dd)
                kt = self.kt[self.box0 + j]
                for t in (t_in, t_out):
                    v *= np.where(ok & (t > 0) & (t < dl), kt, 1.0)
            for j, cyl in enumerate(self.cyls):
                t_in, t_out, _, _, ok = cylinder_interval(cyl, oo, dd)
                kt = self.kt[self.cyl0 + j]
                for t in (t_in, t_out):
                    v *= np.where(ok & (t > 0) & (t < dl), kt, 1.0)
            for tree in self.csgs:
                t, _, sid, valid = tree.intervals(oo, dd).ends()
                cross = valid & (t > 0) & (t < lim)  # R11: ±inf ends never cross
                v *= np.prod(np.where(cross, self.kt[np.where(cross, sid, 0)], 1.0), axis=1)
            for mesh in self.meshes:
                # Thin faces, each crossed once like a triangle (one-sided: d·n < 0).
                v *= np.power(self.kt[mesh.sid], mesh.crossings(oo, dd, dl))
            vis[s : s + step] = v
        return vis


def _camera(scene: Scene):
    f = scene.cam_look - scene.cam_pos
    f = f / np.linalg.norm(f)
    r = np.cross(f, scene.cam_up)
    r = r / np.linalg.norm(r)
    u = np.cross(r, f)
    return f, r, u, math.tan(math.radians(scene.fov) / 2.0)


def primary_rays(scene: Scene, width: int, height: int, sx: float = 0.5,
                 sy: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Origins and unit directions of the rays through (x + sx, y + sy), row-major (y, x)."""
    f, r, u, t = _camera(scene)
    xs = (2.0 * (np.arange(width) + sx) / width - 1.0) * t * (width / height)
    ys = (1.0 - 2.0 * (np.arange(height) + sy) / height) * t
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


def shade(scene: Scene, objs: _Objects, ids: np.ndarray, p: np.ndarray, d: np.ndarray,
          ng: np.ndarray | None = None,
          ns: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local colour L, facing geometric normal n and mirror direction m at hits p.

    `ns` is the unflipped shading normal (a smooth mesh's; ng where None). Both
    normals flip together when ng·d > 0 (R28); the checker and the shadow rays'
    offset use the geometric normal, n·l, the light cut-off and m the shading
    one. The returned n is the geometric facing normal, for the offsets of the
    reflected and transmitted rays.
    """
    if ng is None:
        ng = objs.geometric_normal(ids, p)
    flip = (_dot(ng, d) > 0)[:, None]
    n = np.where(flip, -ng, ng)  # facing normal
    nsh = n if ns is None else np.where(flip, -ns, ns)  # facing shading normal
    c = base_color(objs, ids, p, ng)
    m = d - 2.0 * _dot(d, nsh)[:, None] * nsh
    kd = objs.kd[ids][:, None]
    ks = objs.ks[ids]
    shin = objs.shin[ids]
    col = scene.ambient * c
    for light in scene.lights:
        lv = light.position[None, :] - p
        dist = np.linalg.norm(lv, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            ldir = lv / dist[:, None]
        ndl = _dot(nsh, ldir)
        lit = ndl > 0  # a light with n·l ≤ 0 adds nothing (shading normal)
        vis = np.ones(len(p))
        if scene.shadows and lit.any():
            idx = np.nonzero(lit)[0]
            so = p[idx] + scene.bias * n[idx]  # R2: from p + bias·n along l
            vis[idx] = objs.transmittance(so, ldir[idx], dist[idx])
            lit &= vis > 0
        if not lit.any():
            continue
        ml = np.maximum(0.0, _dot(m[lit], ldir[lit]))
        spec = ks[lit] * np.power(ml, shin[lit])  # R4: 0^0 = 1
        term = kd[lit] * c[lit] * ndl[lit][:, None] + spec[:, None]
        col[lit] += vis[lit][:, None] * light.color[None, :] * term
    return col, n, m


def transmit(objs: _Objects, h: Hit, d: np.ndarray, n: np.ndarray, p: np.ndarray,
             bias: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Transmitted rays (origin, direction) and the total-internal-reflection mask."""
    eta = objs.ior[h.sid]
    entering = _dot(d, h.ng) < 0          # R15: d·n_geom = 0 counts as leaving
    e = np.where(entering, 1.0 / eta, eta)
    c = -_dot(d, n)
    k = 1.0 - e * e * (1.0 - c * c)
    tir = h.solid & (k < 0)
    sk = np.sqrt(np.maximum(k, 0.0))
    refr = e[:, None] * d + (e * c - sk)[:, None] * n   # R16: as computed
    tdir = np.where(h.solid[:, None], refr, d)            # thin: straight on
    return p - bias * n, tdir, tir


def trace(scene: Scene, objs: _Objects, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Colour (N, 3) of the ray tree of each ray: the spec's walk, breadth-first (R22)."""
    npix = o.shape[0]
    colour = np.zeros((npix, 3))
    pix = np.arange(npix)
    w = np.ones(npix)

    def add(where: np.ndarray, value: np.ndarray) -> None:
        for ch in range(3):
            colour[:, ch] += np.bincount(where, weights=value[:, ch], minlength=npix)

    for depth in range(scene.max_bounces + 1):
        if pix.size == 0:
            break
        h = objs.hit(o, d)
        miss = h.sid < 0
        if miss.any():
            add(pix[miss], w[miss][:, None] * background(scene, d[miss]))
        keep = ~miss
        pix, o, d, w = pix[keep], o[keep], d[keep], w[keep]
        h = h.take(keep)
        p = o + h.t[:, None] * d
        L, n, m = shade(scene, objs, h.sid, p, d, h.ng, h.ns)
        last = depth >= scene.max_bounces
        kr = np.zeros(pix.size) if last else objs.kr[h.sid]
        kt = np.zeros(pix.size) if last else objs.kt[h.sid]
        add(pix, (w * (1.0 - kr - kt))[:, None] * L)
        nxt_pix, nxt_o, nxt_d, nxt_w = [], [], [], []
        tr = kt > 0
        if tr.any():
            to, td, tir = transmit(objs, h.take(tr), d[tr], n[tr], p[tr], scene.bias)
            idx = np.nonzero(tr)[0]
            kr = kr.copy()
            kr[idx[tir]] += kt[idx[tir]]  # TIR: its weight joins the reflection
            go = ~tir
            nxt_pix.append(pix[idx[go]])
            nxt_o.append(to[go])
            nxt_d.append(td[go])
            nxt_w.append(w[idx[go]] * kt[idx[go]])
        rf = kr > 0
        if rf.any():
            nxt_pix.append(pix[rf])
            nxt_o.append(p[rf] + scene.bias * n[rf])
            nxt_d.append(m[rf])
            nxt_w.append(w[rf] * kr[rf])
        if not nxt_pix:
            break
        pix = np.concatenate(nxt_pix)
        o = np.concatenate(nxt_o)
        d = np.concatenate(nxt_d)
        w = np.concatenate(nxt_w)
    return colour


def sample_offsets(samples: int) -> list[tuple[float, float]]:
    """(sx, sy) in the pixel for each of the n² samples (R20)."""
    n = math.isqrt(samples)
    return [((i + 0.5) / n, (j + 0.5) / n) for j in range(n) for i in range(n)]


def render_linear(scene: Scene, width: int, height: int,
                  samples: int | None = None) -> np.ndarray:
    """Linear colour (H, W, 3) before encoding (unclamped when samples = 1, else the
    mean of the clamped samples)."""
    objs = _Objects(scene)
    ns = scene.samples if samples is None else samples
    if ns == 1:
        o, d = primary_rays(scene, width, height)
        return trace(scene, objs, o, d).reshape(height, width, 3)
    acc = np.zeros((height * width, 3))
    offs = sample_offsets(ns)
    for sx, sy in offs:
        o, d = primary_rays(scene, width, height, sx, sy)
        acc += np.clip(trace(scene, objs, o, d), 0.0, 1.0)
    return (acc / len(offs)).reshape(height, width, 3)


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


BAYER4 = np.array([[0, 8, 2, 10], [12, 4, 14, 6], [3, 11, 1, 9], [15, 7, 13, 5]])


def rgb565_dither(rgb8: np.ndarray) -> np.ndarray:
    """Ordered-dithered RGB565 of an (H, W, 3) 8-bit image: (r5, g6, b5) integers (R21).

    u = (M[y mod 4][x mod 4] + ½)/16; r5 = min(31, floor(r8·31/255 + u)) etc.,
    computed exactly as (r8·31·32 + (2M+1)·255) // 8160.
    """
    v = rgb8.astype(np.int64)
    h, w = v.shape[:2]
    m = BAYER4[np.arange(h)[:, None] % 4, np.arange(w)[None, :] % 4]
    u = (2 * m + 1) * 255
    r5 = np.minimum(31, (v[..., 0] * 31 * 32 + u) // 8160)
    g6 = np.minimum(63, (v[..., 1] * 63 * 32 + u) // 8160)
    b5 = np.minimum(31, (v[..., 2] * 31 * 32 + u) // 8160)
    return np.stack([r5, g6, b5], axis=-1)


def render(
    source: str | Path | dict | Scene, width: int | None = None, height: int | None = None,
    samples: int | None = None,
) -> np.ndarray:
    """Render a scene (path, parsed dict or Scene) to a uint8 (H, W, 3) RGB888 image."""
    scene = source if isinstance(source, Scene) else load_scene(source)
    w = scene.width if width is None else width
    h = scene.height if height is None else height
    return encode(render_linear(scene, w, h, samples))


def render_rgb565(
    source: str | Path | dict | Scene, width: int | None = None, height: int | None = None,
    dither: bool | None = None, samples: int | None = None,
) -> np.ndarray:
    """The RGB565 output (H, W, 3) as (r5, g6, b5): dithered when the scene (or `dither`)
    asks, else the plain rounding."""
    scene = source if isinstance(source, Scene) else load_scene(source)
    img = render(scene, width, height, samples)
    on = scene.dither if dither is None else dither
    return rgb565_dither(img) if on else rgb565(img)


def expand565(v: np.ndarray) -> np.ndarray:
    """(r5, g6, b5) back to 8 bits by round-to-nearest (for looking at it as a PNG)."""
    r = (v[..., 0] * 255 + 15) // 31
    g = (v[..., 1] * 255 + 31) // 63
    b = (v[..., 2] * 255 + 15) // 31
    return np.stack([r, g, b], axis=-1).astype(np.uint8)
