/*
 * test_selfhit.c - the smallest offset that keeps a secondary ray off the
 * surface it starts from, measured on the renderer's own geometry.
 *
 * For each kind (sphere by its hit and by its csg span, plane, triangle,
 * box, cylinder): random objects of every size from 2^-6 to 16 scene units
 * anywhere in the scene range, random primary rays at them (from outside
 * and, for solids, from inside; grazing ones included), and at each hit
 * point p the renderer's steps: p = o + t d, the geometric normal, the
 * facing normal n, the origin p +- b n (sr_mul_small, as sr_trace.c does)
 * for each offset b of a ladder, and secondary directions on that side of
 * the surface (mostly grazing). A self-hit is a hit of the same object
 * where the exact geometry has none (a ray leaving a convex surface or a
 * flat one) or, for a ray inside a solid, one closer than half the exact
 * exit. Prints, per kind, the self-hits at each offset and the smallest
 * offset with none; fails when any appears at SR_BIAS_MIN, the floor the
 * compiler and the loader give the bias (docs/numerics.md, "Offsets and
 * self-hits"), or when that floor is less than twice the worst measured
 * need.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "sr_geom.h"
#include "sr_scene.h"
#include "sr_test.h"
#include "geom_exact.h"

enum { K_SPHERE, K_SPHERE_SPAN, K_PLANE, K_TRIANGLE, K_BOX, K_CYLINDER, N_KINDS };
static const char *const kind_name[N_KINDS] = {"sphere", "sphere (csg span)", "plane",
                                               "triangle", "box", "cylinder"};
static const int ladder[] = {0, 1, 2, 3, 4, 6, 8, 12, 16, 24, 32};
#define N_LADDER ((int)(sizeof ladder / sizeof ladder[0]))
#define N_OBJECTS 6000 /* per kind; SELFHIT_OBJECTS=n SELFHIT_SEED=s for a longer look */
#define N_PRIMARY 24
#define N_SECONDARY 6

static long selfhits[N_KINDS][N_LADDER];
static long tried[N_KINDS];

typedef struct {
    int kind;
    sr_sphere_t sp;
    sr_plane_t pl;
    sr_triangle_t tr;
    sr_box_t bx;
    sr_cylinder_t cy;
    /* the dequantised object, for the exact answers */
    v3 c, e[3], a, w;
    double r, h[3], len, size;
} object_t;

static sr_scene_t scene;
static sr_material_t material;

static int32_t inv_of(sr_fx_t r, uint8_t *shift)
{
    *shift = (uint8_t)(31 - sr_clz32((uint32_t)r));
    return sr_div_q(1, r, 30 + *shift);
}

/* A random object of kind k whose size is about 2^lg scene units. */
static void make_object(object_t *ob, int k, double lg)
{
    double s = pow(2.0, lg), lim = 60 - 2 * s;
    v3 c = {range(-lim, lim), range(-lim, lim), range(-lim, lim)};
    int i;
    memset(ob, 0, sizeof *ob);
    ob->kind = k;
    ob->size = s;
    switch (k) {
    case K_SPHERE:
    case K_SPHERE_SPAN:
        tofx(&ob->sp.center, c);
        ob->c = fxv(&ob->sp.center, 65536.0);
        ob->sp.radius = FX(s * range(0.5, 1));
        ob->r = ob->sp.radius / 65536.0;
        ob->sp.inv_radius = inv_of(ob->sp.radius, &ob->sp.inv_shift);
        break;
    case K_PLANE:
        toun(&ob->pl.n, rand_dir());
        ob->w = fxv(&ob->pl.n, 1073741824.0);
        ob->pl.k = FX(dot(c, ob->w));
        ob->pl.axis = 0; /* a general normal */
        break;
    case K_TRIANGLE: {
        sr_vec3_t v[3];
        v3 q[3], n;
        double br = 0;
        for (i = 0; i < 3; i++) {
            tofx(&v[i], vadd(c, vmul(rand_dir(), s)));
            q[i] = fxv(&v[i], 65536.0);
        }
        n = cross(vsub(q[1], q[0]), vsub(q[2], q[0]));
        if (dot(n, n) < 1e-6 * s * s * s * s) {
            ob->kind = -1; /* too thin to place rays on */
            return;
        }
        n = unit(n);
        for (i = 0; i < 3; i++) {
            ob->tr.v[i] = v[i];
            tofx(&ob->tr.e[i], cross(n, vsub(q[(i + 1) % 3], q[i])));
        }
        toun(&ob->tr.n, n);
        ob->tr.k = FX(dot(n, q[0]));
        c = vmul(vadd(vadd(q[0], q[1]), q[2]), 1.0 / 3);
        for (i = 0; i < 3; i++) {
            double l = sqrt(dot(vsub(q[i], c), vsub(q[i], c)));
            br = l > br ? l : br;
        }
        tofx(&ob->tr.bound_center, c);
        ob->tr.bound_radius = FX(br) + 64;
        ob->tr.flags = SR_TRI_DOUBLE_SIDED;
        ob->c = c;
        ob->w = n;
        break;
    }
    case K_BOX: {
        double ax = range(0, 6.3), ay = range(0, 6.3), az = range(0, 6.3);
        double cx = cos(ax), sx = sin(ax), cy = cos(ay), sy = sin(ay), cz = cos(az), sz = sin(az);
        v3 e[3] = {{cz * cy, sz * cy, -sy},
                   {cz * sy * sx - sz * cx, sz * sy * sx + cz * cx, cy * sx},
                   {cz * sy * cx + sz * sx, sz * sy * cx - cz * sx, cy * cx}};
        tofx(&ob->bx.center, c);
        ob->c = fxv(&ob->bx.center, 65536.0);
        for (i = 0; i < 3; i++) {
            toun(&ob->bx.e[i], e[i]);
            ob->e[i] = fxv(&ob->bx.e[i], 1073741824.0);
        }
        ob->bx.h.x = FX(s * range(0.1, 0.5));
        ob->bx.h.y = FX(s * range(0.1, 0.5));
        ob->bx.h.z = FX(s * range(0.1, 0.5));
        ob->h[0] = ob->bx.h.x / 65536.0;
        ob->h[1] = ob->bx.h.y / 65536.0;
        ob->h[2] = ob->bx.h.z / 65536.0;
        ob->bx.bound_radius = FX(sqrt(ob->h[0] * ob->h[0] + ob->h[1] * ob->h[1] + ob->h[2] * ob->h[2])) + 8;
        break;
    }
    case K_CYLINDER:
        tofx(&ob->cy.a, c);
        ob->a = fxv(&ob->cy.a, 65536.0);
        toun(&ob->cy.w, rand_dir());
        ob->w = unit(fxv(&ob->cy.w, 1073741824.0));
        ob->cy.h = FX(s * range(0.2, 1));
        ob->len = ob->cy.h / 65536.0;
        ob->cy.radius = FX(s * range(0.1, 0.5));
        ob->r = ob->cy.radius / 65536.0;
        ob->cy.inv_radius = inv_of(ob->cy.radius, &ob->cy.inv_shift);
        tofx(&ob->cy.bound_center, vadd(ob->a, vmul(ob->w, ob->len / 2)));
        ob->cy.bound_radius = FX(ob->len / 2 + ob->r) + 64;
        ob->c = vadd(ob->a, vmul(ob->w, ob->len / 2));
        break;
    default:
        break;
    }
}

/* The renderer's first hit t > 0 of ray on ob (-1: none), and its part. */
static sr_fx_t hit(const object_t *ob, const sr_ray_t *ray, uint8_t *part)
{
    sr_surf_t sf;
    sr_span_t sp;
    sr_fx_t t;
    sf.part = 0;
    switch (ob->kind) {
    case K_SPHERE: t = sr_geom_hit_sphere(&scene, &ob->sp, ray, SR_T_INF, &sf); break;
    case K_SPHERE_SPAN:
        t = sr_geom_span_sphere(&ob->sp, ray, &sp) ? sr_geom_span_hit(&sp, SR_T_INF, &sf.part) : -1;
        break;
    case K_PLANE: t = sr_geom_hit_plane(&scene, &ob->pl, ray, SR_T_INF, &sf); break;
    case K_TRIANGLE: t = sr_geom_hit_triangle(&scene, &ob->tr, ray, SR_T_INF, &sf); break;
    case K_BOX: t = sr_geom_hit_box(&scene, &ob->bx, ray, SR_T_INF, &sf); break;
    default: t = sr_geom_hit_cylinder(&scene, &ob->cy, ray, SR_T_INF, &sf); break;
    }
    *part = sf.part;
    return t;
}

static void normal(const object_t *ob, const sr_vec3_t *p, uint8_t part, sr_vec3_t *gn)
{
    switch (ob->kind) {
    case K_SPHERE:
    case K_SPHERE_SPAN: sr_geom_normal_sphere(&ob->sp, p, part, gn); break;
    case K_PLANE: sr_geom_normal_plane(&ob->pl, p, part, gn); break;
    case K_TRIANGLE: sr_geom_normal_triangle(&ob->tr, p, part, gn); break;
    case K_BOX: sr_geom_normal_box(&ob->bx, p, part, gn); break;
    default: sr_geom_normal_cylinder(&ob->cy, p, part, gn); break;
    }
}

static int is_solid(const object_t *ob)
{
    return ob->kind != K_PLANE && ob->kind != K_TRIANGLE;
}

/* For a solid: the exact exit t of a line from o (inside) along d, or -1
 * when o is not inside by a clear margin. */
static double exact_exit(const object_t *ob, v3 o, v3 d)
{
    double t0, t1, edge, s0, s1, c0, c1, A, disc;
    int k0, k1;
    if (ob->kind == K_SPHERE || ob->kind == K_SPHERE_SPAN) {
        v3 oc = vsub(ob->c, o);
        double tca = dot(oc, d), d2 = dot(oc, oc) - tca * tca;
        if (dot(oc, oc) >= ob->r * ob->r) {
            return -1;
        }
        return tca + sqrt(ob->r * ob->r - d2);
    }
    if (ob->kind == K_BOX) {
        if (!exact_box(ob->c, ob->e, ob->h, o, d, &t0, &t1, &k0, &k1, &edge) || t0 >= 0) {
            return -1;
        }
        return t1;
    }
    if (!exact_cylinder(ob->a, ob->w, ob->len, ob->r, o, d, &s0, &s1, &c0, &c1, &A, &disc)) {
        return -1;
    }
    t0 = s0 > c0 ? s0 : c0;
    t1 = s1 < c1 ? s1 : c1;
    return t0 < 0 && t1 > 0 ? t1 : -1;
}

/* For a solid: how far o lies inside it (< 0: outside), exactly. */
static double exact_depth(const object_t *ob, v3 o)
{
    if (ob->kind == K_SPHERE || ob->kind == K_SPHERE_SPAN) {
        return ob->r - sqrt(dot(vsub(o, ob->c), vsub(o, ob->c)));
    }
    if (ob->kind == K_BOX) {
        double m = 1e30;
        int i;
        for (i = 0; i < 3; i++) {
            double di = ob->h[i] - fabs(dot(vsub(o, ob->c), ob->e[i]));
            m = di < m ? di : m;
        }
        return m;
    } else {
        v3 oa = vsub(o, ob->a), op;
        double ow = dot(oa, ob->w), m;
        op = vsub(oa, vmul(ob->w, ow));
        m = ob->r - sqrt(dot(op, op));
        m = ow < m ? ow : m;
        return ob->len - ow < m ? ob->len - ow : m;
    }
}

/* A direction on the side `side` (+1: along n) of unit n: mostly grazing. */
static void side_dir(v3 n, const sr_vec3_t *nq, int side, sr_vec3_t *d)
{
    v3 t = rand_dir(), dd;
    double u = urand(), c = u * u * u;
    t = vsub(t, vmul(n, dot(t, n)));
    if (dot(t, t) < 1e-6) {
        t = rand_dir();
        t = vsub(t, vmul(n, dot(t, n)));
    }
    t = unit(t);
    dd = vadd(vmul(n, side * c), vmul(t, sqrt(1 - c * c)));
    toun(d, unit(dd));
    sr_unit_dir(d, d);
    /* keep the quantised direction strictly on its side */
    if (side * (double)sr_dot_unit(d, nq) <= 0) {
        toun(d, unit(vadd(vmul(n, side * 1e-4), t)));
    }
}

static void probe(const object_t *ob)
{
    int i, j, b;
    for (i = 0; i < N_PRIMARY; i++) {
        sr_ray_t r;
        sr_vec3_t p, gn, n;
        v3 o, target, nd;
        uint8_t part;
        sr_fx_t t;
        int inside = is_solid(ob) && i % 3 == 2;
        target = vadd(ob->c, vmul(rand_dir(), ob->size * range(0, 0.7)));
        if (inside) {
            o = ob->c; /* a solid's centre is inside it */
        } else {
            o = vadd(target, vmul(rand_dir(), ob->size * range(1.5, 8)));
        }
        tofx(&r.o, o);
        o = fxv(&r.o, 65536.0);
        if (dot(vsub(target, o), vsub(target, o)) < 1e-6) {
            continue;
        }
        toun(&r.d, unit(vsub(target, o)));
        sr_unit_dir(&r.d, &r.d);
        t = hit(ob, &r, &part);
        if (t <= 0 || t >= SR_T_NEAR) {
            continue;
        }
        sr_geom_at(&p, &r, t);
        normal(ob, &p, part, &gn);
        n = gn;
        if (sr_dot_unit(&n, &r.d) > 0) {
            n.x = -n.x;
            n.y = -n.y;
            n.z = -n.z;
        }
        nd = unit(fxv(&n, 1073741824.0));
        tried[ob->kind]++;
        for (j = 0; j < N_SECONDARY; j++) {
            int side = j % 2 ? -1 : 1; /* +1: reflection and shadow, -1: transmission */
            sr_vec3_t sd;
            side_dir(nd, &n, side, &sd);
            for (b = 0; b < N_LADDER; b++) {
                sr_ray_t s;
                sr_fx_t off = ladder[b];
                sr_fx_t ts;
                uint8_t sp;
                int bad;
                s.o.x = p.x + side * sr_mul_small(off, n.x);
                s.o.y = p.y + side * sr_mul_small(off, n.y);
                s.o.z = p.z + side * sr_mul_small(off, n.z);
                s.d = sd;
                ts = hit(ob, &s, &sp);
                /* the origin is inside the solid when it moved against the
                 * outward normal gn */
                if (is_solid(ob) && side * (double)sr_dot_unit(&n, &gn) < 0) {
                    v3 so = fxv(&s.o, 65536.0);
                    double tex = exact_exit(ob, so, unit(fxv(&sd, 1073741824.0)));
                    if (exact_depth(ob, so) < off / 2 / 65536.0 || tex < 64 / 65536.0) {
                        continue; /* next to another face (a rim), or an exit next to an edge */
                    }
                    bad = ts >= 0 && ts / 65536.0 < tex / 2;
                } else {
                    bad = ts >= 0;
                }
                selfhits[ob->kind][b] += bad;
            }
        }
    }
}

int main(void)
{
    int k, b, worst = 0;
    long n_objects = getenv("SELFHIT_OBJECTS") ? atol(getenv("SELFHIT_OBJECTS")) : N_OBJECTS;
    if (getenv("SELFHIT_SEED")) {
        rng ^= (uint64_t)atoll(getenv("SELFHIT_SEED")) * 0x9E3779B97F4A7C15u;
    }
    memset(&scene, 0, sizeof scene);
    material.kt = SR_FX_ONE / 2;
    scene.materials = &material;
    scene.n_materials = 1;
    for (k = 0; k < N_KINDS; k++) {
        long n;
        for (n = 0; n < n_objects; n++) {
            object_t ob;
            make_object(&ob, k, range(-6, 4));
            if (ob.kind >= 0) {
                probe(&ob);
            }
        }
    }
    printf("self-hits per offset (in Q16.16 steps) over N_SECONDARY rays at each hit:\n");
    printf("%-18s %7s", "kind", "hits");
    for (b = 0; b < N_LADDER; b++) {
        printf(" %6d", ladder[b]);
    }
    printf("  needs\n");
    for (k = 0; k < N_KINDS; k++) {
        int need = -1;
        for (b = N_LADDER - 1; b >= 0 && selfhits[k][b] == 0; b--) {
            need = ladder[b];
        }
        printf("%-18s %7ld", kind_name[k], tried[k]);
        for (b = 0; b < N_LADDER; b++) {
            printf(" %6ld", selfhits[k][b]);
        }
        printf("  %5d\n", need);
        CHECK(need >= 0, "%s: self-hits even at %d steps", kind_name[k], ladder[N_LADDER - 1]);
        CHECK(tried[k] > 10000, "%s: only %ld hits probed", kind_name[k], tried[k]);
        worst = need > worst ? need : worst;
    }
    printf("worst need %d steps; the floor SR_BIAS_MIN is %d steps: margin %.1fx\n", worst,
           (int)SR_BIAS_MIN, worst ? (double)SR_BIAS_MIN / worst : 0.0);
    CHECK(SR_BIAS_MIN >= 2 * worst, "SR_BIAS_MIN %d is less than twice the measured need %d",
          (int)SR_BIAS_MIN, worst);
    return sr_test_done("test_selfhit");
}
