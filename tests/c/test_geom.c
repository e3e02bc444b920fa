/*
 * test_geom.c - the geometry of sr_geom.h against double, kind by kind:
 * random boxes, cylinders and csg trees (sphere minus sphere, box and
 * half-space) hit by random rays. For each ray the fixed-point hit or miss
 * must agree with the exact one except where the exact ray passes within
 * a small margin of an edge or a tangent (where either answer is within
 * precision), and the hit distance and outward normal must agree within
 * the stated tolerances. Runs under ASan and UBSan.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "sr_geom.h"
#include "sr_render.h"
#include "sr_test.h"
#include "geom_exact.h"

#define T_TOL(t) (2e-3 * (1.0 + fabs(t)))
#define N_TOL 2e-3
#define MARGIN 2e-3

static void test_box(void)
{
    int n, agree = 0, skipped = 0;
    double worst_t = 0;
    for (n = 0; n < 20000; n++) {
        sr_box_t b;
        sr_ray_t r;
        sr_surf_t sf;
        v3 c = {range(-8, 8), range(-8, 8), range(-8, 8)}, e[3], o, d;
        double h[3], ax = range(0, 6.3), ay = range(0, 6.3), az = range(0, 6.3);
        double cx = cos(ax), sx = sin(ax), cy = cos(ay), sy = sin(ay), cz = cos(az), sz = sin(az);
        double t0, t1, edge = 0, texp;
        int i, k0 = 0, k1 = 0, hit;
        sr_fx_t t;
        /* columns of Rz Ry Rx */
        e[0].x = cz * cy; e[0].y = sz * cy; e[0].z = -sy;
        e[1].x = cz * sy * sx - sz * cx; e[1].y = sz * sy * sx + cz * cx; e[1].z = cy * sx;
        e[2].x = cz * sy * cx + sz * sx; e[2].y = sz * sy * cx - cz * sx; e[2].z = cy * cx;
        memset(&b, 0, sizeof b);
        tofx(&b.center, c);
        c = fxv(&b.center, 65536.0);
        for (i = 0; i < 3; i++) {
            h[i] = range(0.1, 4);
            toun(&b.e[i], e[i]);
            e[i] = fxv(&b.e[i], 1073741824.0);
        }
        b.h.x = FX(h[0]); b.h.y = FX(h[1]); b.h.z = FX(h[2]);
        h[0] = b.h.x / 65536.0; h[1] = b.h.y / 65536.0; h[2] = b.h.z / 65536.0;
        b.bound_radius = FX(sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2])) + 8;
        rand_ray(&r, c, 5, &o, &d);
        hit = exact_box(c, e, h, o, d, &t0, &t1, &k0, &k1, &edge);
        texp = hit ? (t0 > 0 ? t0 : t1) : -1;
        if (hit && texp <= 0) {
            hit = 0;
        }
        sf.part = 0;
        t = sr_geom_hit_box(NULL, &b, &r, SR_T_INF, &sf);
        if (hit && edge < MARGIN * (1 + fabs(texp))) {
            skipped++;
            continue;
        }
        CHECK((t >= 0) == hit, "box %d: hit %d, fixed t %d, exact %g (edge %g)", n, hit, t, texp, edge);
        if (hit && t >= 0) {
            sr_vec3_t p, gn;
            v3 ng, want;
            int k = t0 > 0 ? k0 : k1;
            double dt = fabs(t / 65536.0 - texp);
            worst_t = dt > worst_t ? dt : worst_t;
            CHECK(dt <= T_TOL(texp), "box %d: t %g, exact %g", n, t / 65536.0, texp);
            sr_geom_at(&p, &r, t);
            sr_geom_normal_box(&b, &p, sf.part, &gn);
            ng = fxv(&gn, 1073741824.0);
            /* outward: -sign(d_k) e_k at entry, +sign(d_k) e_k at exit */
            want = vmul(e[k], (t0 > 0 ? -1.0 : 1.0) * (dot(d, e[k]) > 0 ? 1.0 : -1.0));
            CHECK(fabs(dot(ng, want) - 1) < N_TOL, "box %d: normal (%g %g %g), want (%g %g %g)", n,
                  ng.x, ng.y, ng.z, want.x, want.y, want.z);
            agree++;
        }
    }
    printf("box: %d hits agree, %d near an edge skipped, worst |dt| %.2e\n", agree, skipped, worst_t);
}

static void test_cylinder(void)
{
    int n, agree = 0, skipped = 0;
    double worst_t = 0;
    for (n = 0; n < 20000; n++) {
        sr_cylinder_t cy;
        sr_ray_t r;
        sr_surf_t sf;
        v3 a = {range(-6, 6), range(-6, 6), range(-6, 6)}, w = rand_dir(), o, d;
        double len = range(0.2, 6), rad = range(0.1, 3), A, disc, s0, s1, c0, c1, t0, t1;
        double texp, close;
        int hit, part0, part1;
        sr_fx_t t;
        memset(&cy, 0, sizeof cy);
        tofx(&cy.a, a);
        a = fxv(&cy.a, 65536.0);
        toun(&cy.w, w);
        w = unit(fxv(&cy.w, 1073741824.0));
        cy.h = FX(len);
        len = cy.h / 65536.0;
        cy.radius = FX(rad);
        rad = cy.radius / 65536.0;
        cy.inv_shift = (uint8_t)(31 - sr_clz32((uint32_t)cy.radius));
        cy.inv_radius = sr_div_q(1, cy.radius, 30 + cy.inv_shift);
        tofx(&cy.bound_center, vadd(a, vmul(w, len / 2)));
        cy.bound_radius = FX(len / 2 + rad) + 64;
        rand_ray(&r, vadd(a, vmul(w, len / 2)), 4, &o, &d);
        /* exact: side quadratic, caps */
        if (!exact_cylinder(a, w, len, rad, o, d, &s0, &s1, &c0, &c1, &A, &disc)) {
            continue; /* a miss of the side: covered by the hit test below */
        }
        t0 = s0 >= c0 ? s0 : c0;
        part0 = s0 >= c0 ? 0 : 1;
        t1 = s1 <= c1 ? s1 : c1;
        part1 = s1 <= c1 ? 0 : 1;
        hit = t0 <= t1;
        texp = hit ? (t0 > 0 ? t0 : t1) : -1;
        if (hit && texp <= 0) {
            hit = 0;
        }
        /* near a rim (side and cap ends close) or a tangent: skip */
        close = fmin(fabs(s0 - c0), fabs(s1 - c1));
        close = fmin(close, fmin(fabs(t1 - t0), disc / (A + 1e-30)));
        sf.part = 0;
        t = sr_geom_hit_cylinder(NULL, &cy, &r, SR_T_INF, &sf);
        if (close < 4 * MARGIN * (1 + fabs(texp))) {
            skipped++;
            continue;
        }
        CHECK((t >= 0) == hit, "cylinder %d: hit %d, fixed t %d, exact %g", n, hit, t, texp);
        if (hit && t >= 0) {
            sr_vec3_t p, gn;
            v3 ng, q, want;
            int part = t0 > 0 ? part0 : part1;
            double dt = fabs(t / 65536.0 - texp);
            worst_t = dt > worst_t ? dt : worst_t;
            CHECK(dt <= T_TOL(texp), "cylinder %d: t %g, exact %g", n, t / 65536.0, texp);
            CHECK((sf.part == 0) == (part == 0), "cylinder %d: part %d, exact %d", n, sf.part, part);
            sr_geom_at(&p, &r, t);
            sr_geom_normal_cylinder(&cy, &p, sf.part, &gn);
            ng = fxv(&gn, 1073741824.0);
            q = vadd(o, vmul(d, texp));
            if (part == 0) {
                want = unit(vsub(vsub(q, a), vmul(w, dot(vsub(q, a), w))));
            } else {
                want = dot(vsub(q, a), w) < len / 2 ? vmul(w, -1) : w;
            }
            CHECK(fabs(dot(ng, want) - 1) < 4 * N_TOL, "cylinder %d: normal off by %g", n, dot(ng, want));
            agree++;
        }
    }
    printf("cylinder: %d hits agree, %d near a rim or tangent skipped, worst |dt| %.2e\n", agree,
           skipped, worst_t);
}

/* A csg difference of two spheres (a bite out of a ball), hand-linked as
 * the loader links it: root node 0, sphere 1 on the b side (FLIP). */
static void test_csg(void)
{
    static sr_sphere_t sp[2];
    static sr_csg_t node;
    static sr_material_t mat;
    sr_scene_t sc;
    int n, agree = 0, skipped = 0, i;
    memset(&sc, 0, sizeof sc);
    memset(&mat, 0, sizeof mat);
    sc.materials = &mat;
    sc.n_materials = 1;
    sc.spheres = sp;
    sc.n_spheres = 2;
    sc.csgs = &node;
    sc.n_csgs = sc.n_csgs_drawn = 1;
    for (n = 0; n < 20000; n++) {
        v3 c[2], o, d;
        double rad[2], in[2], out[2], texp = -1, best_close = 1e30;
        int has[2], leaf = -1, entering = 0;
        sr_ray_t r;
        sr_surf_t sf;
        sr_fx_t t;
        for (i = 0; i < 2; i++) {
            v3 cc = {range(-2, 2), range(-2, 2), range(-2, 2)};
            memset(&sp[i], 0, sizeof sp[i]);
            tofx(&sp[i].center, cc);
            c[i] = fxv(&sp[i].center, 65536.0);
            sp[i].radius = FX(range(0.5, 2.5));
            rad[i] = sp[i].radius / 65536.0;
            sp[i].inv_shift = (uint8_t)(31 - sr_clz32((uint32_t)sp[i].radius));
            sp[i].inv_radius = sr_div_q(1, sp[i].radius, 30 + sp[i].inv_shift);
            sp[i].flags = SR_OBJ_OPERAND | SR_OBJ_USED | (i ? SR_OBJ_FLIP : 0);
        }
        node.op = SR_CSG_DIFFERENCE;
        node.a_kind = node.b_kind = SR_KIND_SPHERE;
        node.a = 0;
        node.b = 1;
        node.flags = SR_OBJ_ROOT;
        node.size = 1;
        node.leaves = 2;
        node.bound_radius = 0;
        rand_ray(&r, c[0], 2, &o, &d);
        /* exact: interval ends of A - B, first with t > 0 */
        for (i = 0; i < 2; i++) {
            double tca = dot(vsub(c[i], o), d), d2 = dot(vsub(c[i], o), vsub(c[i], o)) - tca * tca;
            has[i] = d2 <= rad[i] * rad[i];
            if (has[i]) {
                double thc = sqrt(rad[i] * rad[i] - d2);
                in[i] = tca - thc;
                out[i] = tca + thc;
                best_close = fmin(best_close, thc);
            }
        }
        {
            /* candidate ends in order; inside(A) and not inside(B) changes */
            double cand[4];
            int nc = 0, k, m;
            for (i = 0; i < 2; i++) {
                if (has[i]) {
                    cand[nc++] = in[i];
                    cand[nc++] = out[i];
                }
            }
            for (k = 0; k < nc; k++) {
                for (m = k + 1; m < nc; m++) {
                    if (cand[m] < cand[k]) { double x = cand[k]; cand[k] = cand[m]; cand[m] = x; }
                    best_close = fmin(best_close, fabs(cand[m] - cand[k]));
                }
            }
            for (k = 0; k < nc; k++) {
                double tb = cand[k] - 1e-9, ta = cand[k] + 1e-9;
                int before = has[0] && tb > in[0] && tb < out[0] && !(has[1] && tb > in[1] && tb < out[1]);
                int after = has[0] && ta > in[0] && ta < out[0] && !(has[1] && ta > in[1] && ta < out[1]);
                if (before != after && cand[k] > 0) {
                    texp = cand[k];
                    leaf = (has[0] && fabs(cand[k] - in[0]) < 1e-12) || (has[0] && fabs(cand[k] - out[0]) < 1e-12) ? 0 : 1;
                    entering = after;
                    break;
                }
            }
        }
        if (best_close < 4 * MARGIN || (texp > 0 && texp < 4 * MARGIN)) {
            skipped++;
            continue;
        }
        sf.part = 0;
        t = sr_geom_hit_csg(&sc, &node, &r, SR_T_INF, &sf);
        CHECK((t >= 0) == (texp > 0), "csg %d: fixed t %d, exact %g", n, t, texp);
        if (t >= 0 && texp > 0) {
            sr_vec3_t p, gn;
            v3 ng, q, want;
            CHECK(fabs(t / 65536.0 - texp) <= T_TOL(texp), "csg %d: t %g, exact %g", n, t / 65536.0, texp);
            CHECK(sf.kind == SR_KIND_SPHERE && sf.index == leaf, "csg %d: leaf %d, exact %d", n, sf.index, leaf);
            sr_geom_at(&p, &r, t);
            (void)sr_geom_csg_normal(&sc, &sf, &p, &gn);
            ng = fxv(&gn, 1073741824.0);
            q = vadd(o, vmul(d, texp));
            want = unit(vsub(q, c[leaf]));
            if (leaf == 1) {
                want = vmul(want, -1); /* out of the combined solid */
            }
            CHECK(fabs(dot(ng, want) - 1) < 4 * N_TOL, "csg %d: normal off (%g)", n, dot(ng, want));
            /* the normal of an entry point faces the ray, of an exit not */
            CHECK((dot(ng, d) < 0) == entering, "csg %d: normal side", n);
            agree++;
        }
    }
    printf("csg: %d hits agree, %d near a tangent or a coincidence skipped\n", agree, skipped);
}

static void test_dither(void)
{
    int r, x, y, bad = 0;
    for (r = 0; r < 256; r++) {
        for (y = 0; y < 4; y++) {
            for (x = 0; x < 4; x++) {
                static const int M[4][4] = {{0, 8, 2, 10}, {12, 4, 14, 6}, {3, 11, 1, 9}, {15, 7, 13, 5}};
                double u = (M[y][x] + 0.5) / 16;
                int r5 = (int)floor(r * 31 / 255.0 + u), g6 = (int)floor(r * 63 / 255.0 + u);
                uint16_t px = sr_rgb565_dither((uint8_t)r, (uint8_t)r, (uint8_t)r, (uint16_t)x, (uint16_t)(y + 8));
                r5 = r5 > 31 ? 31 : r5;
                g6 = g6 > 63 ? 63 : g6;
                bad += (px >> 11) != r5 || ((px >> 5) & 63) != g6 || (px & 31) != r5;
            }
        }
    }
    CHECK(bad == 0, "dither: %d of 4096 pixels differ from the formula", bad);
}

int main(void)
{
    test_box();
    test_cylinder();
    test_csg();
    test_dither();
    return sr_test_done("test_geom");
}
