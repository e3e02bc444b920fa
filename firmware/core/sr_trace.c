/*
 * sr_trace.c - the Render spec for one primary ray: nearest hit, surface,
 * checker, local shading with shadows, background, and the ray tree of
 * reflected and transmitted rays (docs/render-spec.md). Nothing here only
 * makes it faster: culling and the loops over objects are behind the
 * acceleration seam (sr_accel.h, sr_accel_ray.h).
 *
 * Points and t are Q16.16 in scene space, directions and normals Q2.30,
 * colours linear Q16.16; products go through 64 bits. Why nothing
 * overflows: docs/numerics.md, "Formats and ranges" and "Far hits and the
 * t clamp". The readings of the spec chosen here are listed in
 * docs/render-spec.md, "Fixed-point renderer".
 */
#include <stddef.h>
#include "sr_trace.h"
#include "sr_accel_ray.h"

#define SR_MAX_BOUNCES 8                  /* the blob's limit on max_bounces */
#define SR_L_MAX ((sr_fx_t)16384 * SR_FX_ONE) /* cap on a local colour L */

/* 1 for the kinds that are solids (sr_kinds.h). */
static const uint8_t kind_solid[SR_KIND_END] = {
    0,
#define SR_X_SOLID(NAME, name, plural, tag, size, max, solid, ...) solid,
    SR_OBJECT_KINDS(SR_X_SOLID)
#undef SR_X_SOLID
};

/* Geometric normal and material of hit h at p. */
static const sr_material_t *surface(const sr_scene_t *s, const hit_t *h, const sr_vec3_t *p,
                                    sr_vec3_t *gn)
{
    switch (h->kind) {
#define SR_X_SURF(NAME, name, plural, ...)                                             \
    case SR_KIND_##NAME:                                                               \
        return &s->materials[sr_geom_surface_##name(s, &s->plural[h->index], p, &h->sf, gn)];
    SR_OBJECT_KINDS(SR_X_SURF)
#undef SR_X_SURF
    default:
        break;
    }
    SR_ASSERT(0);
    gn->x = gn->y = 0;
    gn->z = SR_UNIT_ONE;
    return &s->materials[0];
}

/* Base colour of material m at p whose geometric normal is gn. The phase
 * (Q16.16 squares) puts back where the compiler moved the scene from
 * (docs/numerics.md, "Moving the scene"). */
/* ---- adaptive sampling's signature ------------------------------------ */

/* With adaptive sampling on, every fact about a pixel's rays that can make
 * an edge in the image is folded into rc->sig (FNV-1a on 32-bit words):
 * what each ray of the tree hit (kind, object, surface part, csg leaf,
 * mesh face group), whether the hit was beyond the far limit, the checker
 * square, which lights lit the point (and whether through glass), and
 * total internal reflection. sr_render.c interpolates a block only when
 * its corners' signatures agree (docs/adaptive.md). */
#define SIG_PRIME 16777619u
static inline void sig_mix(sr_render_t *rc, uint32_t v)
{
    rc->sig = (rc->sig ^ v) * SIG_PRIME;
}

/* A mesh's faces are stored in leaf order (host/scanray/bvh.py), so a face
 * index >> SR_ADAPTIVE_FACE_SHIFT names a group of faces that lie together:
 * the "face neighbourhood" a smooth mesh may be interpolated across. A
 * flat mesh's faces each have their own normal: their index is mixed
 * whole. */
#ifndef SR_ADAPTIVE_FACE_SHIFT
#define SR_ADAPTIVE_FACE_SHIFT 4
#endif

static void sig_hit(sr_render_t *rc, const hit_t *h, int far, uint8_t depth)
{
    uint32_t v = (uint32_t)h->kind | ((uint32_t)h->index << 8) | ((uint32_t)far << 7);
    if (h->kind == SR_KIND_MESH) {
        uint32_t face = (uint32_t)h->sf.index | ((uint32_t)h->sf.part << 16);
        sig_mix(rc, v);
        if (rc->scene->meshes[h->index].normals == NULL) {
            sig_mix(rc, face);
        } else if (depth == 0u) {
            /* a primary ray on a smooth mesh: its depth, not its face,
             * tells a strand in front of another (sr_render.c) */
            if (rc->sig_depth < 0) {
                rc->sig_depth = h->t;
            }
        } else {
            sig_mix(rc, face >> SR_ADAPTIVE_FACE_SHIFT | 0x80000000u);
        }
        return;
    }
    sig_mix(rc, v ^ ((uint32_t)h->sf.part << 24));
    if (h->kind == SR_KIND_CSG) {
        sig_mix(rc, (uint32_t)h->sf.kind | ((uint32_t)h->sf.index << 8));
    }
}

/* ---- shading ---------------------------------------------------------- */

static const sr_vec3_t *base_color(sr_render_t *rc, const sr_material_t *m, const sr_vec3_t *p,
                                   const sr_vec3_t *gn)
{
    int64_t ci, cj;
    int32_t ax = gn->x < 0 ? -gn->x : gn->x;
    int32_t ay = gn->y < 0 ? -gn->y : gn->y;
    int32_t az = gn->z < 0 ? -gn->z : gn->z;
    sr_fx_t pi, pj;
    int i, j;
    if (!(m->flags & SR_MAT_CHECKER)) {
        return &m->color[0];
    }
    /* k = axis of the largest |n_k|, lowest on a tie; i < j the others */
    if (ax >= ay && ax >= az) {
        pi = p->y;
        pj = p->z;
        i = 1;
        j = 2;
    } else if (ay >= az) {
        pi = p->x;
        pj = p->z;
        i = 0;
        j = 2;
    } else {
        pi = p->x;
        pj = p->y;
        i = 0;
        j = 1;
    }
    ci = sr_mul_floor32(pi, m->checker_inv, m->phase[i]);
    cj = sr_mul_floor32(pj, m->checker_inv, m->phase[j]);
    if (rc->sig_on) {
        sig_mix(rc, (uint32_t)ci ^ ((uint32_t)i << 30));
        sig_mix(rc, (uint32_t)cj ^ ((uint32_t)j << 30));
    }
    return ((ci + cj) & 1) ? &m->color[1] : &m->color[0];
}

static void background(const sr_scene_t *s, const sr_vec3_t *d, sr_vec3_t *out)
{
    sr_unit_t dy = d->y > 0 ? d->y : 0;
    out->x = s->horizon.x + sr_mul_diff(s->zenith.x - s->horizon.x, dy);
    out->y = s->horizon.y + sr_mul_diff(s->zenith.y - s->horizon.y, dy);
    out->z = s->horizon.z + sr_mul_diff(s->zenith.z - s->horizon.z, dy);
}

/* Shading sums fit Q16.16 with up to 15 lights; with more they saturate
 * and L is capped (docs/numerics.md, "Shading sums"). */
#define SR_SHADE_SATURATE (SR_MAX_LIGHTS > 15)
#if SR_SHADE_SATURATE
static sr_fx_t add_sat(sr_fx_t a, sr_fx_t b)
{
    return a > INT32_MAX - b ? INT32_MAX : a + b;
}
#define SHADE_ADD(a, b) ((a) = add_sat((a), (b)))
#else
#define SHADE_ADD(a, b) ((a) += (b))
#endif

/* n.lv below this (Q18.46) proves n.l < 0 before l is normalised
 * (docs/numerics.md, "Lights behind the surface"). */
#define BEHIND (-((int64_t)1 << 37))

/* The diffuse cosine n.l (Q2.30) from 16-bit halves where that is clearly
 * away from 0, else the exact dot product, so a light's on/off is always
 * exact (docs/numerics.md, "Diffuse cosine from 16-bit halves"). */
#define NDL_NEAR ((int32_t)1 << 18)
static inline sr_unit_t ndl_of(const sr_halves_t *a, const sr_vec3_t *n, const sr_vec3_t *l)
{
    uint32_t g = sr_dot_halves_prepared(a, n, l);
    if ((int32_t)g > NDL_NEAR || (int32_t)g < -NDL_NEAR) {
        return (int32_t)g;
    }
    return sr_dot_unit(n, l);
}

/* Local shading L at p with facing geometric normal gn (the shadow rays'
 * offset), facing shading normal n (n.l and the light's cut-off; gn but
 * for a smooth mesh), base colour c, mirror m. */
static SR_INLINE void shade(sr_render_t *rc, const sr_material_t *mat, const sr_vec3_t *c,
                  const sr_vec3_t *p, const sr_vec3_t *gn, const sr_vec3_t *n, const sr_vec3_t *m,
                  int far, sr_vec3_t *L)
{
    const sr_scene_t *s = rc->scene;
    ray_t sh;
    uint16_t i;
    int shadows = (s->flags & SR_SCENE_SHADOWS) && !far;
    sr_halves_t a; /* n's halves, for ndl_of */
    /* adaptive: 2 bits a light: 1 in shadow, 2 lit through glass, 0 lit
     * or facing away (its term goes to 0 at the terminator either way: no
     * edge there); set on those paths only, so a lit light costs nothing */
    uint32_t seen = 0;
    sr_halves_prepare(&a, n);
    L->x = sr_mul_frac(s->ambient, c->x);
    L->y = sr_mul_frac(s->ambient, c->y);
    L->z = sr_mul_frac(s->ambient, c->z);
    if (shadows) {
        sh.o.x = p->x + sr_mul_small(s->bias, gn->x);
        sh.o.y = p->y + sr_mul_small(s->bias, gn->y);
        sh.o.z = p->z + sr_mul_small(s->bias, gn->z);
    }
    for (i = 0; i < s->n_lights; i++) {
        const sr_light_t *lt = &s->lights[i];
        sr_vec3_t lv, term;
        sr_fx_t dist, diff, spec, vis = SR_FX_ONE;
        sr_unit_t ndl, mdl;
        lv.x = lt->position.x - p->x;
        lv.y = lt->position.y - p->y;
        lv.z = lt->position.z - p->z;
        if (sr_dot_fx64_cheaply_below(n, &lv, BEHIND)) {
            continue; /* ndl <= 0 below, without the normalisation */
        }
        dist = sr_unit_normalize(&sh.d, &lv);
        ndl = ndl_of(&a, n, &sh.d);
        if (ndl <= 0) {
            continue;
        }
        if (shadows) {
            const int16_t *cone =
                rc->culling && i < rc->cone_lights ? rc->cone[(uint32_t)i * rc->cone_stride] : NULL;
            rc->rays++;
            if (s->flags & SR_SCENE_GLASS) {
                vis = visibility(rc, &sh, dist, cone, i);
                if (vis == 0) {
                    seen |= 1u << (2u * (i & 15u));
                    continue;
                }
                if (vis != SR_FX_ONE) {
                    seen |= 2u << (2u * (i & 15u));
                }
            } else if (occluded(rc, &sh, dist, cone, i)) {
                seen |= 1u << (2u * (i & 15u));
                continue;
            }
        }
        diff = sr_mul_small(mat->kd, ndl);
        spec = 0;
        if (mat->ks != 0) {
            mdl = sr_dot_unit(m, &sh.d);
            /* m.l <= 1 exactly; in fixed point a normal of a tiny sphere
             * far away can be a few % long, and (m.l)^shininess of a value
             * above 1 would leave Q2.30 (found by fuzz-simcfg) */
            mdl = mdl > SR_UNIT_ONE ? SR_UNIT_ONE : mdl;
            if (mat->shininess == 0) {
                spec = mat->ks;
            } else if (mdl > 0 && (mdl >> 22) >= mat->spec_zero) {
                /* below spec_zero 2^22 the power is 0 (sr_material_t) */
                spec = sr_mul_small(mat->ks, sr_pow_unit(mdl, mat->shininess));
            }
        }
        term.x = sr_mul_light(sr_mul_frac(diff, c->x) + spec, lt->color.x);
        term.y = sr_mul_light(sr_mul_frac(diff, c->y) + spec, lt->color.y);
        term.z = sr_mul_light(sr_mul_frac(diff, c->z) + spec, lt->color.z);
        if (vis != SR_FX_ONE) {
            term.x = sr_mul_frac(term.x, vis);
            term.y = sr_mul_frac(term.y, vis);
            term.z = sr_mul_frac(term.z, vis);
        }
        SHADE_ADD(L->x, term.x);
        SHADE_ADD(L->y, term.y);
        SHADE_ADD(L->z, term.z);
    }
    if (rc->sig_on) {
        sig_mix(rc, seen);
    }
#if SR_SHADE_SATURATE
    L->x = L->x > SR_L_MAX ? SR_L_MAX : L->x;
    L->y = L->y > SR_L_MAX ? SR_L_MAX : L->y;
    L->z = L->z > SR_L_MAX ? SR_L_MAX : L->z;
#endif
}

/* m = d - 2 (d.n) n, in 64 bits: 2 (d.n) n alone reaches -2^31 when
 * d = -n, though m itself is a unit vector. */
static void mirror(sr_vec3_t *m, const sr_vec3_t *d, const sr_vec3_t *n, sr_unit_t dn)
{
    m->x = (int32_t)(d->x - (sr_mul64(dn, n->x) >> 29));
    m->y = (int32_t)(d->y - (sr_mul64(dn, n->y) >> 29));
    m->z = (int32_t)(d->z - (sr_mul64(dn, n->z) >> 29));
}

/* shade() and the mirror direction m at a hit h on a smooth mesh at p
 * (geometric normal gn, n facing the ray along d): the shading normal of
 * the vertex normals flips with the geometric one and is used as it is,
 * also where it faces away from the ray, for n.l, the light's cut-off and
 * m; the shadow rays leave along n (the spec's reading R28,
 * docs/render-spec.md). Out of line: the other hits do not pay for it. */
SR_NOINLINE
static void smooth_shade(sr_render_t *rc, const sr_material_t *mat, const hit_t *h,
                         const sr_vec3_t *p, const sr_vec3_t *gn, const sr_vec3_t *n,
                         const sr_vec3_t *d, sr_vec3_t *m, int far, sr_vec3_t *L)
{
    const sr_mesh_t *o = &rc->scene->meshes[h->index];
    sr_vec3_t sn;
    sr_mesh_shading(o, (uint32_t)h->sf.index | ((uint32_t)h->sf.part << 16), p, gn, &sn);
    if (n->x != gn->x || n->y != gn->y || n->z != gn->z) {
        sn.x = -sn.x;
        sn.y = -sn.y;
        sn.z = -sn.z;
    }
    mirror(m, d, &sn, sr_dot_unit(&sn, d));
    shade(rc, mat, base_color(rc, mat, p, gn), p, n, &sn, m, far, L);
}

/* colour += w bg(d) */
static void add_background(const sr_scene_t *s, const sr_vec3_t *d, sr_fx_t w, sr_vec3_t *colour)
{
    sr_vec3_t bg;
    background(s, d, &bg);
    colour->x += sr_mul_frac(bg.x, w);
    colour->y += sr_mul_frac(bg.y, w);
    colour->z += sr_mul_frac(bg.z, w);
}

/* The transmitted direction through a solid's surface (the spec's
 * Transmission): facing normal n, dn = d.n <= 0, e = eta_in/eta_out in
 * Q16.16 (1/3..3). Returns 0 on total internal reflection. With c = -dn
 * in [0, 1], k = 1 - e^2 (1 - c^2) is computed in 64 bits (e^2 <= 9), and
 * T = e d + (e c - sqrt k) n (|T| = 1 in exact arithmetic; renormalised). */
static int refract(const sr_vec3_t *d, const sr_vec3_t *n, sr_unit_t dn, sr_fx_t e, sr_vec3_t *t)
{
    /* every factor fits 32 bits (docs/numerics.md, "Refraction products") */
    int32_t c = -dn;                                                /* Q2.30 */
    int64_t one_c2 = SR_UNIT_ONE - (sr_mul64(c, c) >> 30);         /* Q2.30, 0..1 */
    int32_t e2 = (int32_t)(sr_mul64(e, e) >> 16);                  /* Q16.16, <= 9 */
    int64_t k = SR_UNIT_ONE - (sr_mul64(e2, (int32_t)one_c2) >> 16); /* Q2.30 */
    int64_t coef;
    sr_vec3_t v;
    if (k < 0) {
        return 0;
    }
    coef = (sr_mul64(e, c) >> 16) - (int64_t)sr_sqrt_u64((uint64_t)k << 30);
    if (coef >= INT32_MIN && coef <= INT32_MAX) {
        /* (coef is below 3 in Q2.30: above 2 only for e > 2) */
        int32_t cf = (int32_t)coef;
        v.x = (int32_t)((sr_mul64(e, d->x) >> 16) + (sr_mul64(cf, n->x) >> 30));
        v.y = (int32_t)((sr_mul64(e, d->y) >> 16) + (sr_mul64(cf, n->y) >> 30));
        v.z = (int32_t)((sr_mul64(e, d->z) >> 16) + (sr_mul64(cf, n->z) >> 30));
    } else {
        v.x = (int32_t)((sr_mul64(e, d->x) >> 16) + ((coef * n->x) >> 30));
        v.y = (int32_t)((sr_mul64(e, d->y) >> 16) + ((coef * n->y) >> 30));
        v.z = (int32_t)((sr_mul64(e, d->z) >> 16) + ((coef * n->z) >> 30));
    }
    if (sr_unit_dir(t, &v) == 0) {
        return 0;
    }
    return 1;
}

/* One ray of the ray tree: where it starts, its weight and depth. */
typedef struct {
    ray_t ray;
    sr_fx_t w;     /* Q16.16, (0, 1] */
    uint8_t depth; /* 0..max_bounces */
} node_t;

/* Linear colour of the primary ray along dv (any length, not 0): the
 * spec's ray tree, walked depth-first with an explicit stack. A node's
 * reflected child is walked next without a push (it would be pushed last
 * and popped first), its transmitted child is pushed; so the stack holds
 * at most one pending child per depth 1..max_bounces, and a mirror chain
 * never touches it. */
void sr_trace(sr_render_t *rc, const sr_vec3_t *dv, sr_vec3_t *colour)
{
    const sr_scene_t *s = rc->scene;
    node_t stack[SR_MAX_BOUNCES], node, *cur = &node;
    int sp = 0;
    node.ray.o = s->camera.position;
    node.w = SR_FX_ONE;
    node.depth = 0;
    (void)sr_unit_dir(&node.ray.d, dv);
    colour->x = colour->y = colour->z = 0;
    for (;;) {
        const ray_t *ray = &cur->ray;
        hit_t h;
        sr_vec3_t p, gn, n, m, L;
        const sr_material_t *mat;
        sr_unit_t dn;
        sr_fx_t kr, kt, wl;
        int far;
        h.t = SR_T_INF;
        h.kind = SR_KIND_NONE;
        h.sf.part = 0;
        h.index = 0;
        rc->rays++;
        if (cur->depth == 0) {
            nearest_active(rc, ray, &h);
        } else {
            nearest_all(rc, ray, &h);
        }
        if (h.kind == SR_KIND_NONE) {
            if (rc->sig_on) {
                sig_mix(rc, 0xB6u); /* the background */
            }
            add_background(s, &ray->d, cur->w, colour);
            goto next;
        }
        sr_geom_at(&p, ray, h.t);
        far = h.t >= SR_T_NEAR || p.x > SR_FAR || p.x < -SR_FAR || p.y > SR_FAR ||
              p.y < -SR_FAR || p.z > SR_FAR || p.z < -SR_FAR;
        SR_ASSERT(!far || h.kind == SR_KIND_PLANE || h.kind == SR_KIND_CSG);
        if (rc->sig_on) {
            sig_hit(rc, &h, far, cur->depth);
        }
        mat = surface(s, &h, &p, &gn);
        n = gn;
        dn = sr_dot_unit(&n, &ray->d);
        if (dn > 0) {
            n.x = -n.x;
            n.y = -n.y;
            n.z = -n.z;
            dn = -dn;
        }
        kr = 0;
        kt = 0;
        if (cur->depth < s->max_bounces) {
            kr = mat->kr;
            kt = mat->kt;
        }
        if (h.kind == SR_KIND_MESH && s->meshes[h.index].normals != NULL) {
            smooth_shade(rc, mat, &h, &p, &gn, &n, &ray->d, &m, far, &L);
        } else {
            /* m (for highlights and the reflected ray) only when used */
            if (mat->ks != 0 || kr > 0 || kt > 0) {
                mirror(&m, &ray->d, &n, dn);
            }
            shade(rc, mat, base_color(rc, mat, &p, &gn), &p, &n, &n, &m, far, &L);
        }
        wl = sr_mul_frac(cur->w, SR_FX_ONE - kr - kt);
        colour->x += sr_mul_frac(L.x, wl);
        colour->y += sr_mul_frac(L.y, wl);
        colour->z += sr_mul_frac(L.z, wl);
        if (kt > 0) {
            node_t *c = &stack[sp];
            int go = 1;
            if (far) {
                /* no ray can start out there: take what it would see */
                add_background(s, &ray->d, sr_mul_frac(cur->w, kt), colour);
                go = 0;
            } else if (!kind_solid[h.kind]) {
                c->ray.d = ray->d; /* no thickness: straight on */
            } else if (!refract(&ray->d, &n, dn,
                                sr_dot_unit(&ray->d, &gn) < 0 ? mat->inv_ior : mat->ior,
                                &c->ray.d)) {
                kr += kt; /* total internal reflection */
                go = 0;
                if (rc->sig_on) {
                    sig_mix(rc, 0x7127u);
                }
            }
            if (go) {
                c->ray.o.x = p.x - sr_mul_small(s->bias, n.x);
                c->ray.o.y = p.y - sr_mul_small(s->bias, n.y);
                c->ray.o.z = p.z - sr_mul_small(s->bias, n.z);
                c->w = sr_mul_frac(cur->w, kt);
                c->depth = (uint8_t)(cur->depth + 1);
                sp++;
            }
        }
        if (kr > 0) {
            sr_fx_t w = sr_mul_frac(cur->w, kr);
            if (far) {
                add_background(s, &m, w, colour);
                goto next;
            }
            cur->ray.o.x = p.x + sr_mul_small(s->bias, n.x);
            cur->ray.o.y = p.y + sr_mul_small(s->bias, n.y);
            cur->ray.o.z = p.z + sr_mul_small(s->bias, n.z);
            cur->ray.d = m;
            cur->w = w;
            cur->depth++;
            continue;
        }
    next:
        if (sp == 0) {
            return;
        }
        *cur = stack[--sp];
    }
}
