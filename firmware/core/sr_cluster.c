/*
 * sr_cluster.c - the triangle clusters, built once when a scene loads.
 */
#include "sr_cluster.h"

/* ---- triangle clusters ------------------------------------------------ */

/* Clusters. A ray meets a run's ball with a probability about proportional
 * to the ball's cross-section, so testing a run of m triangles as one
 * costs about 1 + m r^2 / R^2 bound tests (r its ball's radius, R that of
 * all the triangles; a run of one costs 1: its own bound test). Starting
 * from one run of all the drawn triangles, the loader splits, again and
 * again, the run whose best split point saves the most, while one saves
 * anything and fewer than SR_MAX_CLUSTERS runs exist; the order of the
 * triangles is kept (it decides exact ties). Radii are measured by boxes
 * (the box around the member bounds: r^2 is its half-diagonal squared),
 * so the search needs no square root: for n triangles it takes at most
 * SR_MAX_CLUSTERS n^2 / 2 box steps, a few milliseconds on a Cortex-M0 at
 * 128 triangles, once per upload. */
typedef struct {
    sr_vec3_t lo, hi;
} box_t;

static void box_start(box_t *b, const sr_triangle_t *t)
{
    sr_fx_t r = t->bound_radius;
    b->lo.x = t->bound_center.x - r;
    b->lo.y = t->bound_center.y - r;
    b->lo.z = t->bound_center.z - r;
    b->hi.x = t->bound_center.x + r;
    b->hi.y = t->bound_center.y + r;
    b->hi.z = t->bound_center.z + r;
}

/* The box around the bounds of triangles first..end-1 (end > first).
 * Bound coordinates are within +-64 and radii within 128: sums fit. */
static void run_box(const sr_triangle_t *t, uint16_t first, uint16_t end, box_t *b)
{
    box_t o;
    box_start(b, &t[first]);
    while (++first < end) {
        box_start(&o, &t[first]);
        b->lo.x = o.lo.x < b->lo.x ? o.lo.x : b->lo.x;
        b->lo.y = o.lo.y < b->lo.y ? o.lo.y : b->lo.y;
        b->lo.z = o.lo.z < b->lo.z ? o.lo.z : b->lo.z;
        b->hi.x = o.hi.x > b->hi.x ? o.hi.x : b->hi.x;
        b->hi.y = o.hi.y > b->hi.y ? o.hi.y : b->hi.y;
        b->hi.z = o.hi.z > b->hi.z ? o.hi.z : b->hi.z;
    }
}

/* 4 x the box's half-diagonal squared, Q32.32 (extents < 2^25 raw: < 2^52). */
static int64_t box_d2(const box_t *b)
{
    int64_t x = (int64_t)b->hi.x - b->lo.x, y = (int64_t)b->hi.y - b->lo.y;
    int64_t z = (int64_t)b->hi.z - b->lo.z;
    return x * x + y * y + z * z;
}

/* Cost of testing triangles first..end-1 as one run, in units of 1/R^2
 * (d2_all: box_d2 of all of them). m <= 2^16, box_d2 < 2^52: the product
 * is capped well inside int64 (a cost that large is never the cheaper). */
static int64_t run_cost(const sr_triangle_t *t, uint16_t first, uint16_t end, int64_t d2_all)
{
    box_t b;
    int64_t d2;
    if (end - first == 1) {
        return d2_all;
    }
    run_box(t, first, end, &b);
    d2 = box_d2(&b) >> 8; /* the product below stays under 2^60 */
    return d2_all + (int64_t)(end - first) * d2;
}

/* The best split point of run c (in *split) and what it saves (<= 0: none). */
static int64_t best_split(const sr_triangle_t *t, const sr_cluster_t *c, int64_t d2_all,
                          uint16_t *split)
{
    int64_t whole = run_cost(t, c->first, c->end, d2_all), best = 0;
    uint16_t k;
    *split = c->first;
    for (k = (uint16_t)(c->first + 1); k < c->end; k++) {
        int64_t save = whole - run_cost(t, c->first, k, d2_all) - run_cost(t, k, c->end, d2_all);
        if (save > best) {
            best = save;
            *split = k;
        }
    }
    return best;
}

/* The ball of run c: one triangle's own bound, or centred at the middle
 * of the box around the member bounds, with the radius that reaches the
 * far side of every member's bound (each distance within 1 LSB + 2^-28
 * relative: 2 LSB are added) plus SR_CLUSTER_MARGIN, which sr_accel.h's
 * argument needs (it covers the bound tests' rounding). */
static void cluster_ball(const sr_triangle_t *t, sr_cluster_t *c)
{
    box_t b;
    sr_vec3_t v, u;
    uint16_t i;
    sr_fx_t r = 0;
    if (c->end - c->first == 1) {
        c->center = t[c->first].bound_center;
        c->radius = t[c->first].bound_radius;
        return;
    }
    run_box(t, c->first, c->end, &b);
    c->center.x = (sr_fx_t)(((int64_t)b.lo.x + b.hi.x) >> 1);
    c->center.y = (sr_fx_t)(((int64_t)b.lo.y + b.hi.y) >> 1);
    c->center.z = (sr_fx_t)(((int64_t)b.lo.z + b.hi.z) >> 1);
    for (i = c->first; i < c->end; i++) {
        sr_fx_t d;
        /* centres within +-64 of each other's box: differences fit */
        v.x = t[i].bound_center.x - c->center.x;
        v.y = t[i].bound_center.y - c->center.y;
        v.z = t[i].bound_center.z - c->center.z;
        d = (v.x | v.y | v.z) == 0 ? 0 : sr_unit_normalize(&u, &v);
        d = d + (d >> 27) + 2 + t[i].bound_radius;
        r = d > r ? d : r;
    }
    c->radius = r + SR_CLUSTER_MARGIN;
}

/* Fills cl[] (room for min(n, SR_MAX_CLUSTERS)) with runs covering
 * triangles 0..n-1 in order; returns how many. */
uint16_t sr_accel_build_clusters(sr_cluster_t *cl, const sr_triangle_t *t, uint16_t n)
{
    int64_t save[SR_MAX_CLUSTERS], d2_all;
    uint16_t split[SR_MAX_CLUSTERS], nc, i, j;
    box_t all;
    if (n == 0) {
        return 0;
    }
    run_box(t, 0, n, &all);
    d2_all = (box_d2(&all) >> 8) + 1;
    cl[0].first = 0;
    cl[0].end = n;
    save[0] = best_split(t, &cl[0], d2_all, &split[0]);
    for (nc = 1; nc < SR_MAX_CLUSTERS && nc < n; nc++) {
        for (i = 0, j = 0; i < nc; i++) {
            j = save[i] > save[j] ? i : j;
        }
        if (save[j] <= 0) {
            break;
        }
        for (i = nc; i > j + 1; i--) {
            cl[i] = cl[i - 1];
            save[i] = save[i - 1];
            split[i] = split[i - 1];
        }
        cl[j + 1].first = split[j];
        cl[j + 1].end = cl[j].end;
        cl[j].end = split[j];
        save[j] = best_split(t, &cl[j], d2_all, &split[j]);
        save[j + 1] = best_split(t, &cl[j + 1], d2_all, &split[j + 1]);
    }
    for (i = 0; i < nc; i++) {
        cluster_ball(t, &cl[i]);
    }
    return nc;
}
