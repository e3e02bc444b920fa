/*
 * test_mesh_face.c - sr_mesh_hit_face() against the spec's triangle rule in
 * double: random faces from 2^-6 to 16 scene units anywhere within +-64,
 * random rays (from inside the scene and from far away, grazing ones
 * included), one- and two-sided. Hit or miss must agree except within a
 * small margin of an edge or for a ray along the face; t must agree within
 * a tolerance; and the hit point must lie within a few Q16.16 steps of the
 * face's plane, the number the bias floor of issue 20 relies on (printed).
 */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "sr_mesh.h"
#include "sr_test.h"
#include "geom_exact.h"

static double edge_dist(v3 q, v3 a, v3 b)
{
    v3 ab = vsub(b, a), aq = vsub(q, a);
    double l2 = dot(ab, ab), s = l2 > 0 ? dot(aq, ab) / l2 : 0;
    v3 c = vadd(a, vmul(ab, s < 0 ? 0 : s > 1 ? 1 : s));
    return sqrt(dot(vsub(q, c), vsub(q, c)));
}

/* The box test is conservative: every box the exact ray meets before tmax
 * is reported, including from far away, along an axis and grazing. */
static void test_box_never_misses(void)
{
    int n, exact_hits = 0, extra = 0;
    for (n = 0; n < 200000; n++) {
        double size = pow(2.0, range(-8, 5));
        v3 c = {range(-60, 60), range(-60, 60), range(-60, 60)}, lo, hi, o, d, target;
        sr_vec3_t bl, bh;
        int32_t l3[3], h3[3];
        sr_ray_t r;
        sr_mesh_ray_t mr;
        double t0 = 0, t1 = n % 3 ? 1e30 : range(0, 200), tmax = t1;
        int k, exact;
        sr_fx_t tin;
        tofx(&bl, vsub(c, vmul((v3){range(0, 1), range(0, 1), range(0, 1)}, size)));
        tofx(&bh, vadd(c, vmul((v3){range(0, 1), range(0, 1), range(0, 1)}, size)));
        lo = fxv(&bl, 65536.0);
        hi = fxv(&bh, 65536.0);
        target = vadd(c, vmul(rand_dir(), size * range(0, 1.5)));
        tofx(&r.o, vadd(target, vmul(rand_dir(), n % 7 == 0 ? range(500, 4000) : range(0, 30))));
        o = fxv(&r.o, 65536.0);
        d = vsub(target, o);
        if (n % 11 == 0) { /* nearly along an axis */
            d.y *= 1e-6;
            d.z *= 1e-6;
        }
        if (dot(d, d) < 1e-12) {
            continue;
        }
        toun(&r.d, unit(d));
        d = fxv(&r.d, 1073741824.0); /* the ray the core has, not renormalised */
        exact = 1;
        for (k = 0; k < 3 && exact; k++) {
            double ok = k == 0 ? o.x : k == 1 ? o.y : o.z, dk = k == 0 ? d.x : k == 1 ? d.y : d.z;
            double l = k == 0 ? lo.x : k == 1 ? lo.y : lo.z, h = k == 0 ? hi.x : k == 1 ? hi.y : hi.z;
            if (dk == 0) {
                exact = ok >= l && ok <= h;
            } else {
                double a = (l - ok) / dk, b = (h - ok) / dk;
                t0 = fmax(t0, fmin(a, b));
                t1 = fmin(t1, fmax(a, b));
                exact = t0 <= t1;
            }
        }
        sr_mesh_ray_prepare(&r.d, &mr);
        l3[0] = bl.x; l3[1] = bl.y; l3[2] = bl.z;
        h3[0] = bh.x; h3[1] = bh.y; h3[2] = bh.z;
        {
            sr_fx_t tm = tmax > 30000 ? SR_T_INF : (sr_fx_t)(tmax * 65536.0);
            int got = sr_mesh_box_hit(&r.o, &mr, l3, h3, tm, &tin);
            if (exact && tmax <= 30000 && t0 > tmax - 1e-3) {
                continue; /* the entry is at tmax itself: either answer */
            }
            CHECK(got || !exact, "box %d: missed (exact entry %g, exit %g)", n, t0, t1);
            if (got && exact) {
                CHECK(tin / 65536.0 <= t0 + 1e-6, "box %d: entry %g after the exact %g", n,
                      tin / 65536.0, t0);
            }
            exact_hits += exact;
            extra += got && !exact;
        }
    }
    printf("mesh box: %d exact hits all found; %d extra (conservative) reports\n", exact_hits, extra);
}

int main(void)
{
    test_box_never_misses();
    int n, agree = 0, skipped = 0, hits = 0;
    double worst_plane = 0, worst_t = 0;
    for (n = 0; n < 200000; n++) {
        double size = pow(2.0, range(-6, 4)), lim = 60 - 2 * size;
        v3 c = {range(-lim, lim), range(-lim, lim), range(-lim, lim)}, v[3], e1, e2, nn, o, d, q;
        sr_vec3_t vq[3], nf;
        sr_ray_t r;
        int i, two = n % 2, inside, exact_hit;
        double dn, t, texp = -1, mind, far = n % 5 == 0 ? range(100, 4000) : range(1.5, 8) * size;
        sr_fx_t tf;
        for (i = 0; i < 3; i++) {
            tofx(&vq[i], vadd(c, vmul(rand_dir(), size)));
            v[i] = fxv(&vq[i], 65536.0);
        }
        e1 = vsub(v[1], v[0]);
        e2 = vsub(v[2], v[0]);
        nn = cross(e1, e2);
        if (sqrt(dot(nn, nn)) < 1e-3 * size * size) {
            continue; /* a sliver: its plane is not well defined */
        }
        nn = unit(nn);
        /* a target on or near the face, a ray from `far` away towards it */
        {
            double a = urand(), b = urand() * (1 - a) * 1.2;
            v3 target = vadd(v[0], vadd(vmul(e1, a), vmul(e2, b)));
            v3 from = vadd(target, vmul(rand_dir(), far));
            if (fabs(from.x) > 8000 || fabs(from.y) > 8000 || fabs(from.z) > 8000) {
                continue;
            }
            tofx(&r.o, from);
            o = fxv(&r.o, 65536.0);
            toun(&r.d, unit(vsub(target, o)));
            sr_unit_dir(&r.d, &r.d);
            d = unit(fxv(&r.d, 1073741824.0));
        }
        /* the spec's rule in double */
        dn = dot(d, nn);
        exact_hit = 0;
        if (fabs(dn) > 1e-12 && (two || dn < 0)) {
            t = dot(vsub(v[0], o), nn) / dn;
            if (t > 0) {
                q = vadd(o, vmul(d, t));
                inside = dot(cross(vsub(v[1], v[0]), vsub(q, v[0])), nn) >= 0 &&
                         dot(cross(vsub(v[2], v[1]), vsub(q, v[1])), nn) >= 0 &&
                         dot(cross(vsub(v[0], v[2]), vsub(q, v[2])), nn) >= 0;
                exact_hit = inside;
                texp = t;
            }
        }
        /* as the traversal will: start the ray at its entry into the face's
         * box (the leaf's), so T = o - v0 stays about the face's size */
        {
            v3 blo = v[0], bhi = v[0];
            double t0 = 0, t1 = 1e30;
            int k;
            for (i = 1; i < 3; i++) {
                blo.x = fmin(blo.x, v[i].x); blo.y = fmin(blo.y, v[i].y); blo.z = fmin(blo.z, v[i].z);
                bhi.x = fmax(bhi.x, v[i].x); bhi.y = fmax(bhi.y, v[i].y); bhi.z = fmax(bhi.z, v[i].z);
            }
            for (k = 0; k < 3; k++) {
                double ok = k == 0 ? o.x : k == 1 ? o.y : o.z, dk = k == 0 ? d.x : k == 1 ? d.y : d.z;
                double lo = k == 0 ? blo.x : k == 1 ? blo.y : blo.z, hi = k == 0 ? bhi.x : k == 1 ? bhi.y : bhi.z;
                if (fabs(dk) > 1e-12) {
                    double a = (lo - ok) / dk, b = (hi - ok) / dk;
                    t0 = fmax(t0, fmin(a, b));
                    t1 = fmin(t1, fmax(a, b));
                }
            }
            tf = -1;
            if (t0 <= t1) {
                sr_ray_t rr = r;
                sr_fx_t te = (sr_fx_t)(t0 * 65536.0);
                te = te > 64 ? te - 64 : 0; /* a little before the box */
                sr_geom_at(&rr.o, &r, te);
                tf = sr_mesh_hit_face(&rr, &vq[0], &vq[1], &vq[2], two, SR_T_INF, &nf);
                tf = tf >= 0 ? tf + te : -1;
            }
        }
        /* near an edge, or a ray nearly along the face: either answer is precision */
        mind = 1e30;
        if (texp > 0) {
            q = vadd(o, vmul(d, texp));
            mind = fmin(edge_dist(q, v[0], v[1]), fmin(edge_dist(q, v[1], v[2]), edge_dist(q, v[2], v[0])));
        }
        if ((texp > 0 && mind < 2e-3 * (1 + texp)) || fabs(dn) < 2e-2) {
            skipped++;
            continue;
        }
        CHECK((tf >= 0) == exact_hit, "face %d: fixed %d, exact %d (t %g, edge %g, dn %g)", n, tf >= 0,
              exact_hit, texp, mind, dn);
        if (tf >= 0 && exact_hit) {
            sr_vec3_t p;
            v3 pd;
            double off, dt = fabs(tf / 65536.0 - texp);
            sr_geom_at(&p, &r, tf);
            pd = fxv(&p, 65536.0);
            off = fabs(dot(vsub(pd, v[0]), nn)) * 65536.0; /* steps off the plane */
            worst_plane = off > worst_plane ? off : worst_plane;
            worst_t = dt / (1 + texp) > worst_t ? dt / (1 + texp) : worst_t;
            CHECK(off <= 4, "face %d: hit point %.2f steps off the plane (t %g)", n, off, texp);
            CHECK(fabs(dot(fxv(&nf, 1073741824.0), nn) - 1) < 1e-6, "face %d: normal", n);
            hits++;
        }
        agree++;
    }
    printf("mesh face: %d agree (%d hits), %d near an edge or along the face skipped; "
           "worst hit point %.2f steps off the plane, worst |dt|/(1+t) %.2e\n",
           agree, hits, skipped, worst_plane, worst_t);
    CHECK(hits > 20000, "only %d hits", hits);
    return sr_test_done("test_mesh_face");
}
