/*
 * sr_geom.c - the geometry too large to inline: box slabs, capped
 * cylinders and csg trees (sr_geom.h has the contracts and the small kinds).
 *
 * Ranges. Ray origins are Q16.16 within +-8192 and scene objects within
 * +-64 (SR_COORD_MAX), so a difference of an origin and an object point is
 * below 8256 per component (raw < 2^30) and its projection on a unit axis
 * below 14300 (raw < 2^30: sr_dot_unit of three such products in 64 bits).
 * Numerators of slab and cap parameters (+-h - o_i with h <= 128) stay
 * below 2^31 raw. Every parameter t is a quotient by a direction component
 * (Q2.30) through sr_div_q, which saturates: a ray nearly parallel to a
 * face gets t near +-32768, which orders as "far away" - the right answer.
 *
 * Cylinder side. |o_perp + t d_perp|^2 = rho^2 is solved like the sphere
 * (geometric method) in the plane across the axis: with s = |d_perp| and
 * u = d_perp / s, the line o_perp + tau u meets the circle at
 * tau = tca -+ thc, and t = tau / s. This keeps the sphere's stability (no
 * difference of large squares) and needs one division per root.
 *
 * Csg. A tree of L leaves (L <= SR_MAX_CSG_LEAVES) is evaluated along the
 * whole line at once: each leaf's interval gives two ends, the 2L ends are
 * sorted by t (insertion sort; ties keep leaf order), and a sweep over them
 * keeps each leaf's inside bit in a mask. The node's set operations on
 * interval lists are then the boolean function of the tree on that mask
 * (union = or, intersection = and, difference = a and not b), evaluated in
 * post-order with a bit stack; an end of the combined list is where the
 * function changes. All ends at one t are applied together, so an interval
 * of zero length (or two leaves touching) changes nothing and is dropped,
 * as the spec says. The end is attributed to the first leaf (in tree
 * order) with an end at that t. No recursion, no list storage: RAM is the
 * 2L ends and L leaf intervals on the stack.
 */
#include <stddef.h>
#include "sr_geom.h"

static int32_t abs32(int32_t v)
{
    return v < 0 ? -v : v;
}

int sr_geom_span_box(const sr_box_t *b, const sr_ray_t *ray, sr_span_t *sp)
{
    sr_vec3_t oc;
    int i;
    sp->t0 = SR_T_NINF;
    sp->t1 = SR_T_INF;
    sp->p0 = sp->p1 = 0;
    oc.x = ray->o.x - b->center.x;
    oc.y = ray->o.y - b->center.y;
    oc.z = ray->o.z - b->center.z;
    for (i = 0; i < 3; i++) {
        sr_fx_t oi = sr_dot_unit(&oc, &b->e[i]);
        sr_unit_t di = sr_dot_unit(&ray->d, &b->e[i]);
        sr_fx_t hi = i == 0 ? b->h.x : i == 1 ? b->h.y : b->h.z;
        sr_fx_t ta, tb, tn, tf;
        if (di == 0) {
            if (abs32(oi) > hi) {
                return 0;
            }
            continue;
        }
        ta = sr_div_q(-hi - oi, di, 30);
        tb = sr_div_q(hi - oi, di, 30);
        tn = ta < tb ? ta : tb;
        tf = ta < tb ? tb : ta;
        /* strict comparisons: the lowest axis keeps a tie */
        if (tn > sp->t0) {
            sp->t0 = tn;
            sp->p0 = (uint8_t)(i | (di > 0 ? 4 : 0)); /* -sign(d_k) e_k */
        }
        if (tf < sp->t1) {
            sp->t1 = tf;
            sp->p1 = (uint8_t)(i | (di < 0 ? 4 : 0)); /* +sign(d_k) e_k */
        }
    }
    return sp->t0 <= sp->t1;
}

int sr_geom_span_cylinder(const sr_cylinder_t *c, const sr_ray_t *ray, sr_span_t *sp)
{
    sr_vec3_t oa, op, dp, u, q;
    sr_fx_t ow, s0, s1, c0, c1;
    sr_unit_t dw;
    int32_t s;
    int64_t r2 = sr_mul64(c->radius, c->radius);
    uint8_t cap0, cap1;
    oa.x = ray->o.x - c->a.x;
    oa.y = ray->o.y - c->a.y;
    oa.z = ray->o.z - c->a.z;
    ow = sr_dot_unit(&oa, &c->w);
    dw = sr_dot_unit(&ray->d, &c->w);
    op.x = oa.x - sr_mul_unit(ow, c->w.x);
    op.y = oa.y - sr_mul_unit(ow, c->w.y);
    op.z = oa.z - sr_mul_unit(ow, c->w.z);
    dp.x = ray->d.x - sr_mul_unit(dw, c->w.x);
    dp.y = ray->d.y - sr_mul_unit(dw, c->w.y);
    dp.z = ray->d.z - sr_mul_unit(dw, c->w.z);
    /* side */
    s = (dp.x == 0 && dp.y == 0 && dp.z == 0) ? 0 : sr_unit_normalize(&u, &dp);
    if (s == 0) {
        if (sr_dot_fx64(&op, &op) > r2) {
            return 0;
        }
        s0 = SR_T_NINF;
        s1 = SR_T_INF;
    } else {
        sr_fx_t tca = -sr_dot_unit(&op, &u), thc;
        int64_t d2;
        q.x = op.x + sr_mul_unit(tca, u.x);
        q.y = op.y + sr_mul_unit(tca, u.y);
        q.z = op.z + sr_mul_unit(tca, u.z);
        d2 = sr_dot_fx64(&q, &q);
        if (d2 > r2) {
            return 0;
        }
        thc = (sr_fx_t)sr_sqrt_u64((uint64_t)(r2 - d2));
        s0 = sr_div_q(tca - thc, s, 30);
        s1 = sr_div_q(tca + thc, s, 30);
    }
    /* caps: 0 <= ow + t dw <= h */
    if (dw == 0) {
        if (ow < 0 || ow > c->h) {
            return 0;
        }
        c0 = SR_T_NINF;
        c1 = SR_T_INF;
        cap0 = 1;
        cap1 = 2;
    } else {
        sr_fx_t ta = sr_div_q(-ow, dw, 30), tb = sr_div_q(c->h - ow, dw, 30);
        if (dw > 0) {
            c0 = ta;
            c1 = tb;
            cap0 = 1;
            cap1 = 2;
        } else {
            c0 = tb;
            c1 = ta;
            cap0 = 2;
            cap1 = 1;
        }
    }
    /* the side wins a tie */
    sp->t0 = s0 >= c0 ? s0 : c0;
    sp->p0 = s0 >= c0 ? 0 : cap0;
    sp->t1 = s1 <= c1 ? s1 : c1;
    sp->p1 = s1 <= c1 ? 0 : cap1;
    return sp->t0 <= sp->t1;
}

/* The interval of a csg leaf. */
static int leaf_span(const sr_scene_t *sc, uint8_t kind, uint16_t i, const sr_ray_t *ray,
                     sr_span_t *sp)
{
    switch (kind) {
#define SR_X_LEAF(NAME, name, plural, tag, size, max, solid, leaf, ...) \
    SR_IF_LEAF_##leaf(case SR_KIND_##NAME: return sr_geom_span_##name(&sc->plural[i], ray, sp);)
    SR_OBJECT_KINDS(SR_X_LEAF)
#undef SR_X_LEAF
    default: return 0;
    }
}

/* The flags byte (SR_OBJ_*) of csg leaf i of kind. */
static uint8_t leaf_flags(const sr_scene_t *sc, uint8_t kind, uint16_t i)
{
    switch (kind) {
#define SR_X_LEAF(NAME, name, plural, tag, size, max, solid, leaf, ...) \
    SR_IF_LEAF_##leaf(case SR_KIND_##NAME: return sc->plural[i].flags;)
    SR_OBJECT_KINDS(SR_X_LEAF)
#undef SR_X_LEAF
    default: return 0;
    }
}

static uint16_t leaf_material(const sr_scene_t *sc, uint8_t kind, uint16_t i)
{
    switch (kind) {
#define SR_X_LEAF(NAME, name, plural, tag, size, max, solid, leaf, ...) \
    SR_IF_LEAF_##leaf(case SR_KIND_##NAME: return sc->plural[i].material;)
    SR_OBJECT_KINDS(SR_X_LEAF)
#undef SR_X_LEAF
    default: return 0;
    }
}

/* The tree's boolean function on the leaves' inside mask: nodes lo..hi in
 * post-order, leaves numbered in the order the sweep below meets them. */
static uint32_t tree_value(const sr_csg_t *nodes, uint16_t lo, uint16_t hi, uint32_t mask)
{
    uint32_t stack = 0, a, b;
    uint16_t i;
    int leaf = 0;
    for (i = lo; i <= hi; i++) {
        const sr_csg_t *n = &nodes[i];
        uint32_t va = 0, vb;
        if (n->a_kind != SR_KIND_CSG) {
            va = (mask >> leaf++) & 1u;
        }
        if (n->b_kind != SR_KIND_CSG) {
            vb = (mask >> leaf++) & 1u;
        } else {
            vb = stack & 1u;
            stack >>= 1;
        }
        if (n->a_kind == SR_KIND_CSG) {
            va = stack & 1u;
            stack >>= 1;
        }
        a = va;
        b = vb;
        stack = (stack << 1) |
                (n->op == SR_CSG_UNION ? (a | b) : n->op == SR_CSG_INTERSECTION ? (a & b) : (a & ~b & 1u));
    }
    return stack & 1u;
}

sr_fx_t sr_geom_csg_walk(const sr_scene_t *sc, uint16_t root, const sr_ray_t *ray, sr_fx_t tmax,
                         sr_surf_t *sf, sr_fx_t *vis)
{
    sr_span_t span[SR_MAX_CSG_LEAVES];
    uint8_t kind[SR_MAX_CSG_LEAVES];
    uint16_t index[SR_MAX_CSG_LEAVES];
    sr_fx_t et[2 * SR_MAX_CSG_LEAVES];
    uint8_t ecode[2 * SR_MAX_CSG_LEAVES]; /* leaf << 1 | 1 at its exit */
    const sr_csg_t *nodes = sc->csgs;
    uint16_t lo = (uint16_t)(root + 1u - nodes[root].size), i;
    int nl = 0, ne = 0, e, j;
    uint32_t mask = 0, prev = 0;

    /* leaves in tree order, each with its interval; sorted ends */
    for (i = lo; i <= root; i++) {
        int side;
        for (side = 0; side < 2; side++) {
            uint8_t k = side ? nodes[i].b_kind : nodes[i].a_kind;
            uint16_t idx = side ? nodes[i].b : nodes[i].a;
            if (k == SR_KIND_CSG || nl >= SR_MAX_CSG_LEAVES) {
                continue;
            }
            kind[nl] = k;
            index[nl] = idx;
            if (leaf_span(sc, k, idx, ray, &span[nl])) {
                for (e = 0; e < 2; e++) {
                    sr_fx_t t = e ? span[nl].t1 : span[nl].t0;
                    /* insertion: after every end with t <= this one */
                    for (j = ne; j > 0 && et[j - 1] > t; j--) {
                        et[j] = et[j - 1];
                        ecode[j] = ecode[j - 1];
                    }
                    et[j] = t;
                    ecode[j] = (uint8_t)((nl << 1) | e);
                    ne++;
                }
            }
            nl++;
        }
    }
    /* sweep: all ends at one t together */
    for (e = 0; e < ne;) {
        sr_fx_t t = et[e];
        int first = e;
        uint32_t cur;
        while (e < ne && et[e] == t) {
            mask ^= 1u << (ecode[e] >> 1);
            e++;
        }
        if (t >= tmax || t == SR_T_INF) {
            break;
        }
        cur = tree_value(nodes, lo, root, mask);
        if (cur != prev && t > 0) {
            int leaf = ecode[first] >> 1;
            if (vis == NULL) {
                sf->kind = kind[leaf];
                sf->index = index[leaf];
                sf->part = (ecode[first] & 1u) ? span[leaf].p1 : span[leaf].p0;
                return t;
            }
            *vis = sr_fx_mul(*vis, sc->materials[leaf_material(sc, kind[leaf], index[leaf])].kt);
            if (*vis == 0) {
                return 0;
            }
        }
        prev = cur;
    }
    return vis == NULL ? -1 : 0;
}

uint16_t sr_geom_csg_normal(const sr_scene_t *sc, const sr_surf_t *sf, const sr_vec3_t *p,
                            sr_vec3_t *gn)
{
    uint16_t i = sf->index;
    switch (sf->kind) {
#define SR_X_LEAF(NAME, name, plural, tag, size, max, solid, leaf, ...) \
    SR_IF_LEAF_##leaf(case SR_KIND_##NAME: sr_geom_normal_##name(&sc->plural[i], p, sf->part, gn); break;)
    SR_OBJECT_KINDS(SR_X_LEAF)
#undef SR_X_LEAF
    default: gn->x = gn->y = 0; gn->z = SR_UNIT_ONE; break;
    }
    if (leaf_flags(sc, sf->kind, i) & SR_OBJ_FLIP) {
        gn->x = -gn->x;
        gn->y = -gn->y;
        gn->z = -gn->z;
    }
    return leaf_material(sc, sf->kind, i);
}
