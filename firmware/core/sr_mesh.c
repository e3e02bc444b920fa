/*
 * sr_mesh.c - a ray against a mesh ([[mesh]]): the walk of its tree and
 * the normals of a face hit.
 *
 * One walk serves every ray (sr_mesh_walk): nearest face first with the
 * best t pruning the rest (primary, reflected and transmitted rays), the
 * first face at all (opaque shadow rays), or the number of faces crossed
 * (shadow rays through a transparent mesh, which is thin: kt per face).
 * Out of line, one copy: a mesh ray does tens of box and face tests, so a
 * call is nothing beside them, and flash is scarce on the small boards.
 *
 * The tree's layout and the loader's checks on it: SCENE_BLOB.md, "MESH (48 bytes)";
 * the face and box tests and their ranges: sr_mesh.h.
 */
#include "sr_mesh.h"
#include "sr_render.h"

/* A walk's constants for one axis of the fast box test (no axis parallel):
 * the byte offsets in a node of the grid values the ray meets first (near)
 * and last (far) along the axis, the constants c that make a corner less
 * the origin (q << shift) + c, and inv. */
typedef struct {
    uint8_t on, of;
    int32_t cn, cf, inv;
} axis_t;

/* The slab end of grid value at node byte p along axis a: its t in units of
 * 2^SR_MESH_T_SHIFT raw (sr_mesh.h, sr_mesh_ray_t). */
#define END_T(p, a, c, sh) \
    ((int32_t)(sr_mul64((int32_t)(sr_mesh_u16(p) << (sh)) + (c), (a)->inv) >> 32))

sr_fx_t sr_mesh_walk(const sr_mesh_t *m, const sr_ray_t *ray, sr_fx_t tmax, int mode,
                     uint32_t *face)
{
    return sr_mesh_walk_from(m, ray, tmax, mode, face, 0, NULL);
}

sr_fx_t sr_mesh_walk_from(const sr_mesh_t *m, const sr_ray_t *ray, sr_fx_t tmax, int mode,
                          uint32_t *face, uint32_t first, uint32_t *leaf)
{
    sr_mesh_ray_t mr;
    axis_t ax[3];
    /* one entry more than a path needs: the root waits there while a
     * hinted first leaf is tried */
    uint32_t stack[SR_MESH_STACK + 1], node = first, best_face = 0;
    int sp = 0, two_sided = (m->flags & SR_MESH_DOUBLE_SIDED) != 0, k;
    sr_fx_t best = tmax, found = -1, crossed = 0;
    const int32_t dv[3] = {ray->d.x, ray->d.y, ray->d.z};
    const int32_t ov[3] = {ray->o.x, ray->o.y, ray->o.z};
    const int32_t bv[3] = {m->base.x, m->base.y, m->base.z};
    const unsigned shift = m->shift;
    /* a box corner less the origin is (q << shift) + c: c = base - o -+
     * the pad (|base - o| < 2^22 + 2^29, q << shift < 2^24: within 2^30) */
    int32_t clo[3], chi[3], bo[3];
    sr_mesh_shear_t sh;
    sr_mesh_ray_prepare(&ray->d, &mr);
    sr_mesh_shear_prepare(&ray->d, &sh);
    for (k = 0; k < 3; k++) {
        int up = dv[k] >= 0;
        bo[k] = bv[k] - ov[k];
        clo[k] = bv[k] - ov[k] - SR_MESH_BOX_PAD;
        chi[k] = bv[k] - ov[k] + SR_MESH_BOX_PAD;
        ax[k].on = (uint8_t)(up ? 2 * k : 6 + 2 * k);
        ax[k].of = (uint8_t)(up ? 6 + 2 * k : 2 * k);
        ax[k].cn = up ? clo[k] : chi[k];
        ax[k].cf = up ? chi[k] : clo[k];
        ax[k].inv = mr.inv[k];
    }
    if (first != 0) {
        stack[sp++] = 0;
    }
    for (;;) {
        const uint8_t *q = m->nodes + 16u * node;
        sr_fx_t tin;
        uint32_t w = sr_mesh_u16(q + 12) | (sr_mesh_u16(q + 14) << 16);
        uint32_t idx = w & 0xFFFFFFu, count = (w >> 24) & 15u;
        int hit;
        if (!mr.slow) {
            /* the fast slab test of sr_mesh_slab with the ends in ray order:
             * entry and exit of each axis without a compare */
            int32_t a0 = END_T(q + ax[0].on, &ax[0], ax[0].cn, shift);
            int32_t b0 = END_T(q + ax[0].of, &ax[0], ax[0].cf, shift);
            int32_t a1 = END_T(q + ax[1].on, &ax[1], ax[1].cn, shift);
            int32_t b1 = END_T(q + ax[1].of, &ax[1], ax[1].cf, shift);
            int32_t a2 = END_T(q + ax[2].on, &ax[2], ax[2].cn, shift);
            int32_t b2 = END_T(q + ax[2].of, &ax[2], ax[2].cf, shift);
            int32_t t0 = a0 > a1 ? a0 : a1, t1 = b0 < b1 ? b0 : b1, lim = best >> SR_MESH_T_SHIFT;
            t0 = t0 > a2 ? t0 : a2;
            t1 = t1 < b2 ? t1 : b2;
            /* widened as sr_mesh_slab does (|t| < 2^28) */
            t0 = t0 - ((t0 < 0 ? -t0 : t0) >> 12) - 2;
            t1 = t1 + ((t1 < 0 ? -t1 : t1) >> 12) + 2;
            t0 = t0 > 0 ? t0 : 0;
            hit = t0 <= lim && (t1 > lim || t0 <= t1);
            tin = (t0 < lim ? t0 : lim) << SR_MESH_T_SHIFT;
        } else {
            int32_t dlo[3], dhi[3];
            for (k = 0; k < 3; k++) {
                dlo[k] = (int32_t)(sr_mesh_u16(q + 2 * k) << shift) + clo[k];
                dhi[k] = (int32_t)(sr_mesh_u16(q + 6 + 2 * k) << shift) + chi[k];
            }
            hit = sr_mesh_slab(&mr, dlo, dhi, best, &tin);
        }
        if (hit || !SR_MESH_BOXES) {
            if (count == 0) {
                /* near child first: the first lies below the second on axis */
                uint32_t near = node + 1u, far = idx;
                if (dv[(w >> 28) & 3u] < 0) {
                    near = idx;
                    far = node + 1u;
                }
                /* (the loader proved no path has more than SR_MESH_STACK
                 * inner nodes, so this never drops a node) */
                if (sp < SR_MESH_STACK + 1) {
                    stack[sp++] = far;
                }
                node = near;
                continue;
            } else {
                uint32_t f;
                for (f = idx; f < idx + count; f++) {
                    const uint8_t *fq = m->faces + 6u * f;
                    int32_t a[3][3];
                    sr_vec3_t nf;
                    sr_fx_t t;
                    int j;
                    /* each vertex less the origin: (q << shift) + (base - o) */
                    for (j = 0; j < 3; j++) {
                        const uint8_t *vq = m->verts + 6u * sr_mesh_u16(fq + 2 * j);
                        a[j][0] = (int32_t)(sr_mesh_u16(vq) << shift) + bo[0];
                        a[j][1] = (int32_t)(sr_mesh_u16(vq + 2) << shift) + bo[1];
                        a[j][2] = (int32_t)(sr_mesh_u16(vq + 4) << shift) + bo[2];
                    }
                    t = sr_mesh_face_test(&sh, a[0], a[1], a[2], two_sided, best, &nf);
                    if (t < 0) {
                        continue;
                    }
                    if (mode == SR_MESH_ANY) {
                        if (leaf != NULL) {
                            *leaf = node;
                        }
                        return t;
                    }
                    if (mode == SR_MESH_COUNT) {
                        crossed++;
                    } else {
                        /* nearer than every face before (hit_face's bound);
                         * of two at the same t the first found stays */
                        best = t;
                        found = t;
                        best_face = f;
                    }
                }
            }
        }
        if (sp == 0) {
            break;
        }
        node = stack[--sp];
    }
    if (mode == SR_MESH_COUNT) {
        return crossed;
    }
    if (face != NULL) {
        *face = best_face;
    }
    return found;
}

static uint64_t mag64(int64_t v)
{
    return v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
}

/* (p - v0) x e and e x (p - v0)'s component k, in 64 bits: Q32.32, below
 * 2^48 for points and edges within +-64. */
static int64_t cross_k(const sr_vec3_t *a, const sr_vec3_t *b, int k)
{
    if (k == 0) {
        return sr_mul64(a->y, b->z) - sr_mul64(a->z, b->y);
    }
    if (k == 1) {
        return sr_mul64(a->z, b->x) - sr_mul64(a->x, b->z);
    }
    return sr_mul64(a->x, b->y) - sr_mul64(a->y, b->x);
}

/* The three vertices of face and its edges e1 = v1 - v0, e2 = v2 - v0. */
static void face_edges(const sr_mesh_t *m, uint32_t face, sr_vec3_t v[3], sr_vec3_t *e1,
                       sr_vec3_t *e2)
{
    sr_mesh_face(m, face, v);
    e1->x = v[1].x - v[0].x;
    e1->y = v[1].y - v[0].y;
    e1->z = v[1].z - v[0].z;
    e2->x = v[2].x - v[0].x;
    e2->y = v[2].y - v[0].y;
    e2->z = v[2].z - v[0].z;
}

void sr_mesh_normal_of(const sr_mesh_t *m, uint32_t face, sr_vec3_t *gn)
{
    sr_vec3_t v[3], e1, e2;
    face_edges(m, face, v, &e1, &e2);
    if (!sr_mesh_normal(&e1, &e2, gn)) {
        gn->x = gn->y = 0; /* (not reached: the walk hit this face) */
        gn->z = SR_UNIT_ONE;
    }
}

void sr_mesh_shading(const sr_mesh_t *m, uint32_t face, const sr_vec3_t *p, const sr_vec3_t *gn,
                     sr_vec3_t *sn)
{
    sr_vec3_t v[3], e1, e2, w;
    int32_t ax, ay, az;
    int k;
    *sn = *gn;
    if (m->normals == NULL) {
        return;
    }
    face_edges(m, face, v, &e1, &e2);
    /* Barycentric weights of p from the face projected along its largest
     * normal axis k: p - v0 = b1 e1 + b2 e2 in that plane, so b1 = ((p -
     * v0) x e2)_k / (e1 x e2)_k and b2 = (e1 x (p - v0))_k / (e1 x e2)_k:
     * the spec's area ratios for p on the face (p is off its plane by a
     * few steps at most, along n, which the projection ignores). The three
     * Q32.32 cross products are shifted together until the denominator
     * fits 31 bits (|numerators| stay near it: p is on the face, within
     * rounding), then divided to Q2.30. Weights are not clamped (R27). */
    ax = gn->x < 0 ? -gn->x : gn->x;
    ay = gn->y < 0 ? -gn->y : gn->y;
    az = gn->z < 0 ? -gn->z : gn->z;
    k = ax >= ay && ax >= az ? 0 : ay >= az ? 1 : 2;
    w.x = p->x - v[0].x;
    w.y = p->y - v[0].y;
    w.z = p->z - v[0].z;
    {
        int64_t den = cross_k(&e1, &e2, k), n1 = cross_k(&w, &e2, k), n2 = cross_k(&e1, &w, k);
        int64_t mix[3] = {0, 0, 0};
        int32_t b[3];
        sr_vec3_t s;
        int i;
        {
            /* one shift for the three, by the largest magnitude's bit
             * length past 30 (|values| < 2^49), so each fits 31 bits */
            uint64_t big = mag64(den) | mag64(n1) | mag64(n2);
            uint32_t hi = (uint32_t)(big >> 32);
            int bits = hi != 0 ? 64 - (int)sr_clz32(hi) : 32 - (int)sr_clz32((uint32_t)big | 1u);
            int sh = bits > 30 ? bits - 30 : 0;
            den = den >> sh;
            n1 = n1 >> sh;
            n2 = n2 >> sh;
        }
        if (den == 0) {
            return;
        }
        /* |b| < 2: a weight beyond that is a point far off the face */
        b[1] = sr_div_q((int32_t)n1, (int32_t)den, 30);
        b[2] = sr_div_q((int32_t)n2, (int32_t)den, 30);
        b[0] = (int32_t)((int64_t)SR_UNIT_ONE - b[1] - b[2]);
        for (i = 0; i < 3; i++) {
            const uint8_t *q = m->normals + 6u * sr_mesh_u16(m->faces + 6u * face + 2u * (uint32_t)i);
            int32_t nx = (int16_t)sr_mesh_u16(q), ny = (int16_t)sr_mesh_u16(q + 2);
            int32_t nz = (int16_t)sr_mesh_u16(q + 4);
            mix[0] += (int64_t)b[i] * nx; /* Q2.30 x Q1.15: below 2^47 */
            mix[1] += (int64_t)b[i] * ny;
            mix[2] += (int64_t)b[i] * nz;
        }
        /* Q17.45 to 2^-28 units (a direction: sr_unit_dir normalises it):
         * |mix| <= sum |b_i| < 4 for unit normals, below 2^30 */
        s.x = (int32_t)(mix[0] >> 17);
        s.y = (int32_t)(mix[1] >> 17);
        s.z = (int32_t)(mix[2] >> 17);
        if (!sr_unit_dir(sn, &s)) {
            *sn = *gn; /* a mix of zero length (R27) */
        }
    }
}

sr_fx_t sr_geom_hit_mesh(const sr_scene_t *sc, const sr_mesh_t *o, const sr_ray_t *ray,
                         sr_fx_t tmax, sr_surf_t *sf)
{
    uint32_t f;
    sr_fx_t t;
    (void)sc;
    if (sr_geom_misses_bound(&o->bound_center, o->bound_radius, ray, tmax)) {
        return -1;
    }
    t = sr_mesh_walk(o, ray, tmax, SR_MESH_NEAREST, &f);
    if (t >= 0 && sf != NULL) {
        sf->index = (uint16_t)f;
        sf->part = (uint8_t)(f >> 16);
    }
    return t;
}

int sr_geom_occludes_mesh(const sr_scene_t *sc, const sr_mesh_t *o, const sr_ray_t *ray,
                          sr_fx_t dist)
{
    (void)sc;
    return !sr_geom_misses_bound(&o->bound_center, o->bound_radius, ray, dist) &&
           sr_mesh_walk(o, ray, dist, SR_MESH_ANY, NULL) >= 0;
}

int sr_mesh_occludes_hinted(struct sr_render_s *rc, const sr_mesh_t *o, const sr_ray_t *ray,
                            sr_fx_t dist, uint16_t l)
{
    const sr_scene_t *sc = rc->scene;
    uint32_t me = (uint32_t)(o - sc->meshes), first = 0, leaf = 0;
    uint32_t *hint = rc->culling && l < 8 ? &rc->mesh_hint[l] : NULL;
    if (sr_geom_misses_bound(&o->bound_center, o->bound_radius, ray, dist)) {
        return 0;
    }
    if (hint != NULL && (*hint >> 24) == me && (*hint & 0xFFFFFFu) < o->n_nodes) {
        first = *hint & 0xFFFFFFu;
    }
    if (sr_mesh_walk_from(o, ray, dist, SR_MESH_ANY, NULL, first, &leaf) < 0) {
        return 0;
    }
    if (hint != NULL) {
        *hint = (me << 24) | leaf;
    }
    return 1;
}

sr_fx_t sr_geom_transmit_mesh(const sr_scene_t *sc, const sr_mesh_t *o, const sr_ray_t *ray,
                              sr_fx_t dist)
{
    sr_fx_t vis = SR_FX_ONE, kt = sc->materials[o->material].kt, k;
    if (sr_geom_misses_bound(&o->bound_center, o->bound_radius, ray, dist)) {
        return SR_FX_ONE;
    }
    k = sr_mesh_walk(o, ray, dist, SR_MESH_COUNT, NULL);
    while (k-- > 0 && vis != 0) {
        vis = sr_mul_frac(vis, kt);
    }
    return vis;
}
