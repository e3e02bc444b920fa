/*
 * test_mesh_walk.c - sr_mesh_walk() walks a mesh's tree to the same face
 * the spec's rule finds in double over every face (and, asked for any face
 * or for the count of faces crossed, agrees with that too): a random soup of faces
 * (sizes 2^-4 to 2, a box of a few units anywhere in the range), quantised
 * and laid out as the blob holds a mesh (SCENE_BLOB.md, "MESH (48 bytes)"), its tree
 * built here by median splits in the same node format. Rays from near and
 * far; rays whose nearest exact hit lies within a small margin of an edge,
 * or whose two nearest faces are about as near, are skipped (either answer
 * is precision there).
 */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "sr_mesh.h"
#include "sr_test.h"
#include "geom_exact.h"

#define NF 600
static uint8_t verts[NF * 3 * 6], faces[NF * 6], nodes[2 * NF * 16];
static v3 dv[NF * 3];      /* decoded vertices, scene space */
static int order[NF];      /* faces in leaf order */
static int n_nodes;

static void put16(uint8_t *p, uint32_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }

/* the tree over faces order[s..e) with the decoded boxes, depth-first */
static int build(const sr_mesh_t *m, int s, int e, const v3 *cen)
{
    int me = n_nodes++, i, k, axis = 0;
    double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30}, clo[3] = {1e30, 1e30, 1e30},
           chi[3] = {-1e30, -1e30, -1e30};
    uint8_t *p = nodes + 16 * me;
    for (i = s; i < e; i++) {
        for (k = 0; k < 3; k++) {
            int j;
            double c = k == 0 ? cen[order[i]].x : k == 1 ? cen[order[i]].y : cen[order[i]].z;
            clo[k] = fmin(clo[k], c);
            chi[k] = fmax(chi[k], c);
            for (j = 0; j < 3; j++) {
                v3 v = dv[3 * order[i] + j];
                double x = k == 0 ? v.x : k == 1 ? v.y : v.z;
                lo[k] = fmin(lo[k], x);
                hi[k] = fmax(hi[k], x);
            }
        }
    }
    for (k = 0; k < 3; k++) {
        double b = (k == 0 ? m->base.x : k == 1 ? m->base.y : m->base.z) / 65536.0, step = (1 << m->shift) / 65536.0;
        put16(p + 2 * k, (uint32_t)floor((lo[k] - b) / step + 1e-9));
        put16(p + 6 + 2 * k, (uint32_t)ceil((hi[k] - b) / step - 1e-9));
        if (chi[k] - clo[k] > chi[axis] - clo[axis]) {
            axis = k;
        }
    }
    if (e - s <= 4) {
        uint32_t w = (uint32_t)s | ((uint32_t)(e - s) << 24);
        put16(p + 12, w & 0xFFFFu);
        put16(p + 14, w >> 16);
        return me;
    }
    /* sort order[s..e) by centroid on axis (insertion sort: small n) */
    for (i = s + 1; i < e; i++) {
        int x = order[i], j = i;
        double cx = axis == 0 ? cen[x].x : axis == 1 ? cen[x].y : cen[x].z;
        while (j > s) {
            int y = order[j - 1];
            double cy = axis == 0 ? cen[y].x : axis == 1 ? cen[y].y : cen[y].z;
            if (cy <= cx) {
                break;
            }
            order[j] = y;
            j--;
        }
        order[j] = x;
    }
    {
        int mid = (s + e) / 2, right;
        (void)build(m, s, mid, cen);
        right = build(m, mid, e, cen);
        {
            uint32_t w = (uint32_t)right | ((uint32_t)axis << 28);
            put16(p + 12, w & 0xFFFFu);
            put16(p + 14, w >> 16);
        }
    }
    return me;
}

/* The spec's rule in double: t of the face, or -1; *plane_t the plane's t
 * (or -1) and *edge the point's least signed distance to the edges
 * (negative: outside). */
static double exact_face(v3 o, v3 d, const v3 *v, double *plane_t, double *edge)
{
    v3 nn = unit(cross(vsub(v[1], v[0]), vsub(v[2], v[0]))), q;
    double dn = dot(d, nn), t;
    int i;
    *plane_t = -1;
    if (fabs(dn) < 1e-12) {
        return -1;
    }
    t = dot(vsub(v[0], o), nn) / dn;
    if (t <= 0) {
        return -1;
    }
    *plane_t = t;
    q = vadd(o, vmul(d, t));
    *edge = 1e30;
    for (i = 0; i < 3; i++) {
        v3 a = v[i], b = v[(i + 1) % 3], ab = vsub(b, a);
        *edge = fmin(*edge, dot(cross(ab, vsub(q, a)), nn) / sqrt(dot(ab, ab)));
    }
    return *edge >= 0 ? t : -1;
}

int main(void)
{
    static v3 cen[NF];
    sr_mesh_t m;
    int round, n, checked = 0, skipped = 0, two_sided = 0, counted = 0;
    for (round = 0; round < 6; round++) {
        double spread = pow(2.0, range(-2, 3));
        v3 c = {range(-40, 40), range(-40, 40), range(-40, 40)};
        double lo[3] = {1e30, 1e30, 1e30}, span = 0;
        v3 raw[NF * 3];
        int i, k;
        for (i = 0; i < NF; i++) {
            v3 fc = vadd(c, vmul((v3){range(-1, 1), range(-1, 1), range(-1, 1)}, spread));
            double fs = pow(2.0, range(-4, 1)) * spread / 4;
            for (k = 0; k < 3; k++) {
                raw[3 * i + k] = vadd(fc, vmul(rand_dir(), fs));
                lo[0] = fmin(lo[0], raw[3 * i + k].x);
                lo[1] = fmin(lo[1], raw[3 * i + k].y);
                lo[2] = fmin(lo[2], raw[3 * i + k].z);
            }
        }
        memset(&m, 0, sizeof m);
        m.base.x = (int32_t)floor(lo[0] * 65536.0);
        m.base.y = (int32_t)floor(lo[1] * 65536.0);
        m.base.z = (int32_t)floor(lo[2] * 65536.0);
        for (i = 0; i < NF * 3; i++) {
            span = fmax(span, fmax(raw[i].x * 65536.0 - m.base.x, fmax(raw[i].y * 65536.0 - m.base.y, raw[i].z * 65536.0 - m.base.z)));
        }
        while (span / (1 << m.shift) > 65534) {
            m.shift++;
        }
        for (i = 0; i < NF * 3; i++) {
            uint32_t q[3];
            q[0] = (uint32_t)lround((raw[i].x * 65536.0 - m.base.x) / (1 << m.shift));
            q[1] = (uint32_t)lround((raw[i].y * 65536.0 - m.base.y) / (1 << m.shift));
            q[2] = (uint32_t)lround((raw[i].z * 65536.0 - m.base.z) / (1 << m.shift));
            for (k = 0; k < 3; k++) {
                put16(verts + 6 * i + 2 * k, q[k]);
            }
            dv[i].x = (m.base.x + (double)(q[0] << m.shift)) / 65536.0;
            dv[i].y = (m.base.y + (double)(q[1] << m.shift)) / 65536.0;
            dv[i].z = (m.base.z + (double)(q[2] << m.shift)) / 65536.0;
        }
        for (i = 0; i < NF; i++) {
            cen[i] = vmul(vadd(vadd(dv[3 * i], dv[3 * i + 1]), dv[3 * i + 2]), 1.0 / 3);
            order[i] = i;
        }
        m.verts = verts;
        m.faces = faces;
        m.nodes = nodes;
        m.n_faces = NF;
        m.flags = round % 2 ? SR_MESH_DOUBLE_SIDED : 0;
        two_sided = round % 2;
        n_nodes = 0;
        (void)build(&m, 0, NF, cen);
        m.n_nodes = (uint32_t)n_nodes;
        for (i = 0; i < NF; i++) { /* faces in leaf order */
            for (k = 0; k < 3; k++) {
                put16(faces + 6 * i + 2 * k, (uint32_t)(3 * order[i] + k));
            }
        }
        for (n = 0; n < 4000; n++) {
            sr_ray_t r;
            v3 o, d, target = vadd(c, vmul(rand_dir(), spread * range(0, 1.2)));
            double best = -1, second = -1, edge_best = 0, worst_edge = 1e30;
            int crossed = 0;
            uint32_t face = 0;
            sr_vec3_t nf;
            sr_fx_t t;
            int bestf = -1;
            tofx(&r.o, vadd(target, vmul(rand_dir(), n % 5 ? range(2, 20) * spread : range(200, 2000))));
            o = fxv(&r.o, 65536.0);
            toun(&r.d, unit(vsub(target, o)));
            d = fxv(&r.d, 1073741824.0);
            double near_miss = -1; /* the nearest plane t of a face missed by a hair */
            for (i = 0; i < NF; i++) {
                double edge = 0, te, pt;
                v3 nn = cross(vsub(dv[3 * i + 1], dv[3 * i]), vsub(dv[3 * i + 2], dv[3 * i]));
                if (!two_sided && dot(nn, d) >= 0) {
                    continue;
                }
                te = exact_face(o, d, &dv[3 * i], &pt, &edge);
                if (te < 0 && pt > 0 && edge > -2e-3 * (1 + pt) && (near_miss < 0 || pt < near_miss)) {
                    near_miss = pt;
                }
                if (te > 0) {
                    crossed++;
                    worst_edge = fmin(worst_edge, edge / (1 + te));
                } else if (pt > 0 && edge > -2e-3 * (1 + pt)) {
                    worst_edge = -1; /* a face missed by a hair: count unsure */
                }
                if (te > 0 && (best < 0 || te < best)) {
                    second = best;
                    best = te;
                    bestf = i;
                    edge_best = edge;
                } else if (te > 0 && (second < 0 || te < second)) {
                    second = te;
                }
            }
            if ((best > 0 && (edge_best < 2e-3 * (1 + best) ||
                              (second > 0 && second - best < 2e-3 * (1 + best)))) ||
                (near_miss > 0 && (best < 0 || near_miss < best + 2e-3 * (1 + best)))) {
                skipped++;
                continue;
            }
            (void)nf;
            t = sr_mesh_walk(&m, &r, SR_T_INF, SR_MESH_NEAREST, &face);
            CHECK((sr_mesh_walk(&m, &r, SR_T_INF, SR_MESH_ANY, NULL) >= 0) == (t >= 0),
                  "round %d ray %d: any-hit walk disagrees with the nearest", round, n);
            if (worst_edge > 2e-3) {
                sr_fx_t kc = sr_mesh_walk(&m, &r, SR_T_INF, SR_MESH_COUNT, NULL);
                CHECK(kc == crossed, "round %d ray %d: %d faces crossed, exact %d", round, n, kc,
                      crossed);
                counted++;
            }
            CHECK((t >= 0) == (best > 0), "round %d ray %d: walk %d, exact %g", round, n, t, best);
            if (t >= 0 && best > 0) {
                CHECK(order[face] == bestf, "round %d ray %d: face %d, exact %d", round, n,
                      order[face], bestf);
                CHECK(fabs(t / 65536.0 - best) <= 2e-3 * (1 + best), "round %d ray %d: t %g, exact %g",
                      round, n, t / 65536.0, best);
            }
            checked++;
        }
    }
    printf("mesh walk: %d rays agree with every-face double, %d near an edge or a tie skipped;"
           " %d crossing counts agree\n", checked, skipped, counted);
    CHECK(counted > checked / 4, "too few crossing counts checked (%d)", counted);
    return sr_test_done("test_mesh_walk");
}
