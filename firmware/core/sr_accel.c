/*
 * sr_accel.c - the acceleration seam's per-frame and per-row data: the
 * shadow and camera cone table, the plane sides of the lights, and each
 * row's cull list of the objects a primary ray of that row can hit. Each
 * test here only rules out what cannot change a result; the arguments are
 * in docs/numerics.md ("Shadow cones", "Camera cones", "Plane sides",
 * "Scanline culling"), and the culling tests compare every image with
 * culling off.
 */
#include "sr_accel.h"

/* Shadow cones: for each light and bounded object, a Q2.14 axis and
 * cosine such that a shadow ray whose direction fails the test cannot meet
 * the object (docs/numerics.md, "Shadow cones"). An unbounded csg root is
 * always tested (CONE_ALWAYS); a csg operand, never drawn by itself, never
 * (CONE_NEVER). */
#define CONE_ALWAYS INT16_MIN
#define CONE_NEVER INT16_MAX

/* The cone entry of an object with bound (c, rho) for light position lp. */
SR_COLD static void cone_entry(const sr_scene_t *s, const sr_vec3_t *lp, const sr_vec3_t *c,
                               sr_fx_t rho, int16_t *e)
{
    sr_vec3_t v, u;
    sr_fx_t big = rho + 4 * s->bias + SR_CULL_MARGIN, d, cs;
    int64_t d2, r2;
    e[0] = e[1] = e[2] = 0;
    e[3] = CONE_ALWAYS;
    v.x = lp->x - c->x; /* scene coordinates within +-64: no overflow */
    v.y = lp->y - c->y;
    v.z = lp->z - c->z;
    d2 = sr_dot_fx64(&v, &v);
    r2 = sr_mul64(big, big);
    if (d2 <= r2) {
        return; /* the light is inside the ball */
    }
    d = sr_unit_normalize(&u, &v);
    cs = sr_div_q((int32_t)sr_sqrt_u64((uint64_t)(d2 - r2)), d, 14) - 8;
    e[0] = (int16_t)((u.x + (1 << 15)) >> 16);
    e[1] = (int16_t)((u.y + (1 << 15)) >> 16);
    e[2] = (int16_t)((u.z + (1 << 15)) >> 16);
    e[3] = (int16_t)cs; /* (-8, 2^14] */
}

/* One row of the cone table, for a light (or the camera) at lp: an entry
 * per bounded object, for triangles per cluster (a cone miss skips the
 * cluster). */
SR_COLD static void cone_row(const sr_scene_t *s, const sr_vec3_t *lp, int16_t (*e)[4])
{
    uint16_t i;
    sr_vec3_t c;
    sr_fx_t r;
#define SR_X_CONE(NAME, name, plural, ...)                                                \
    if (SR_KIND_##NAME == SR_KIND_TRIANGLE) {                                             \
        for (i = 0; i < s->n_clusters; i++, e++) {                                        \
            cone_entry(s, lp, &s->clusters[i].center, s->clusters[i].radius, *e);         \
        }                                                                                 \
    } else {                                                                              \
        for (i = 0; CONE_KIND(NAME) && i < s->n_##plural##_drawn; i++, e++) {             \
            int b_ = sr_geom_bound_##name(&s->plural[i], &c, &r);                         \
            if (b_ > 0) {                                                                 \
                cone_entry(s, lp, &c, r, *e);                                             \
            } else {                                                                      \
                (*e)[0] = (*e)[1] = (*e)[2] = 0;                                          \
                (*e)[3] = b_ < 0 ? CONE_NEVER : CONE_ALWAYS;                              \
            }                                                                             \
        }                                                                                 \
    }
    SR_OBJECT_KINDS(SR_X_CONE)
#undef SR_X_CONE
}

/* The cone table: a row for each light while rows fit (with shadows on),
 * then one for the camera if it fits too (primary rays, nearest_active). */
SR_COLD static void setup_cones(sr_render_t *rc)
{
    const sr_scene_t *s = rc->scene;
    uint16_t l, n = 0;
    rc->cone_lights = 0;
    rc->cone_camera = 0;
#define SR_X_COUNT(NAME, name, plural, ...)                                               \
    if (CONE_KIND(NAME)) {                                                                \
        n = (uint16_t)(n + (SR_KIND_##NAME == SR_KIND_TRIANGLE ? s->n_clusters            \
                                                               : s->n_##plural##_drawn)); \
    }
    SR_OBJECT_KINDS(SR_X_COUNT)
#undef SR_X_COUNT
    rc->cone_stride = n;
    if (n == 0) {
        return;
    }
    for (l = 0; (s->flags & SR_SCENE_SHADOWS) && l < s->n_lights &&
                (uint32_t)(l + 1) * n <= SR_SHADOW_PAIRS;
         l++) {
        cone_row(s, &s->lights[l].position, &rc->cone[(uint32_t)l * n]);
        rc->cone_lights = (uint8_t)(l + 1);
    }
    /* camera cones: the argument with the camera as the light
     * (docs/numerics.md, "Camera cones") */
    if (SR_CAMERA_CONES && (uint32_t)(l + 1) * n <= SR_SHADOW_PAIRS) {
        /* A primary ray runs from the camera towards the object: its cone
         * axis is -u (rounded u negated: still within 1/2 LSB). */
        int16_t(*e)[4] = &rc->cone[(uint32_t)l * n];
        cone_row(s, &s->camera.position, e);
        for (l = 0; l < n; l++) {
            e[l][0] = (int16_t)-e[l][0];
            e[l][1] = (int16_t)-e[l][1];
            e[l][2] = (int16_t)-e[l][2];
        }
        rc->cone_camera = 1;
    }
}

/* Plane sides: a light clearly off a plane (beyond SR_SIDE_MARGIN) decides
 * a shadow ray's crossing by the sign of k - o.n alone (docs/numerics.md,
 * "Plane sides"). */
SR_COLD static void setup_sides(sr_render_t *rc)
{
    const sr_scene_t *s = rc->scene;
    uint16_t l, i;
    sr_fx_t margin = SR_SIDE_MARGIN(s->bias);
    for (l = 0; l < 8; l++) {
        rc->plane_known[l] = rc->plane_below[l] = 0;
        rc->mesh_hint[l] = 0xFFFFFFFFu;
        if (l >= s->n_lights) {
            continue;
        }
        for (i = 0; i < 16 && i < s->n_planes_drawn; i++) {
            const sr_plane_t *pl = &s->planes[i];
            sr_fx_t side = pl->k - sr_dot_unit(&s->lights[l].position, &pl->n);
            if (side > margin || side < -margin) {
                rc->plane_known[l] = (uint16_t)(rc->plane_known[l] | (1u << i));
            }
            if (side > margin) {
                rc->plane_below[l] = (uint16_t)(rc->plane_below[l] | (1u << i));
            }
        }
    }
}

/* ---- scanlines -------------------------------------------------------- */

/* Which objects can a primary ray of row y hit? Those whose bounding
 * sphere, grown by SR_CULL_MARGIN, meets the plane of the row's rays
 * (docs/numerics.md, "Scanline culling"). Planes are always kept. */
static int cull_keep(const sr_render_t *rc, const sr_vec3_t *c, sr_fx_t rho, sr_fx_t sigma,
                     int64_t one_sigma2)
{
    sr_vec3_t oc;
    sr_fx_t cu, cf, e, rr;
    int64_t r2;
    oc.x = c->x - rc->scene->camera.position.x;
    oc.y = c->y - rc->scene->camera.position.y;
    oc.z = c->z - rc->scene->camera.position.z;
    cu = sr_dot_unit(&oc, &rc->scene->camera.u);
    cf = sr_dot_unit(&oc, &rc->scene->camera.f);
    e = cu - sr_fx_mul(sigma, cf);
    rr = rho + SR_CULL_MARGIN;
    r2 = ((int64_t)rr * rr >> 16) + 1; /* Q16.16, rounded up */
    return (int64_t)e * e <= r2 * one_sigma2;
}

/* sigma of ray-grid row yy (0..n H - 1), Q16.16: b t / H' (t Q4.28). */
static sr_fx_t row_sigma(const sr_render_t *rc, int32_t yy)
{
    int64_t hh = (int64_t)rc->height * rc->n;
    int64_t b = hh - 2 * (int64_t)yy - 1;
    return (sr_fx_t)((b * rc->scene->camera.tan_half_fov / hh) >> 12);
}

/* cull_keep() for the band of a pixel row's n sub-rows (sigma of the first
 * s0 >= last s1): kept when near either face or between them. */
static int cull_keep_band(const sr_render_t *rc, const sr_vec3_t *c, sr_fx_t rho,
                          sr_fx_t s0, int64_t q0, sr_fx_t s1, int64_t q1)
{
    sr_vec3_t oc;
    sr_fx_t cu, cf, e0, e1;
    if (cull_keep(rc, c, rho, s0, q0) || (s1 != s0 && cull_keep(rc, c, rho, s1, q1))) {
        return 1;
    }
    if (s1 == s0) {
        return 0;
    }
    oc.x = c->x - rc->scene->camera.position.x;
    oc.y = c->y - rc->scene->camera.position.y;
    oc.z = c->z - rc->scene->camera.position.z;
    cu = sr_dot_unit(&oc, &rc->scene->camera.u);
    cf = sr_dot_unit(&oc, &rc->scene->camera.f);
    e0 = cu - sr_fx_mul(s0, cf);
    e1 = cu - sr_fx_mul(s1, cf);
    return (e0 <= 0) != (e1 <= 0);
}

/* 1 when one-sided triangle t turns its back to the camera, so that no
 * primary ray can meet it (the plane test's numerator has the wrong sign
 * for every ray from the camera). */
static int back_to_camera(const sr_scene_t *s, const sr_triangle_t *t)
{
    return !(t->flags & SR_TRI_DOUBLE_SIDED) &&
           t->k - sr_dot_unit(&s->camera.position, &t->n) >= 0;
}

/* The triangles' run of the cull list from active[n] on, cluster by
 * cluster; returns the new end. With culling, a cluster whose ball misses
 * the row's band is left out whole (its ball holds its members' bounds),
 * so is a triangle that turns its back to the camera, and a cluster of two
 * or more triangles that keeps two or more is written as its code, their
 * count and their indices. */
static uint16_t cull_triangles(sr_render_t *rc, uint16_t n, sr_fx_t s0, int64_t q0, sr_fx_t s1,
                               int64_t q1)
{
    const sr_scene_t *s = rc->scene;
    uint16_t c, i;
    for (c = 0; c < s->n_clusters; c++) {
        const sr_cluster_t *cl = &s->clusters[c];
        uint16_t head = n, k;
        int group = rc->culling && cl->end - cl->first > 1;
        if (group) {
            if (!cull_keep_band(rc, &cl->center, cl->radius, s0, q0, s1, q1)) {
                continue;
            }
            n = (uint16_t)(n + 2);
        }
        for (i = cl->first; i < cl->end; i++) {
            const sr_triangle_t *t = &s->triangles[i];
            if (!rc->culling || (!back_to_camera(s, t) &&
                                 cull_keep_band(rc, &t->bound_center, t->bound_radius, s0, q0, s1, q1))) {
                rc->active[n++] = (sr_obj_index_t)i;
            }
        }
        if (group) {
            k = (uint16_t)(n - head - 2);
            if (k <= 1) {
                rc->active[head] = rc->active[head + 2]; /* (unused when k = 0) */
                n = (uint16_t)(head + k);
            } else {
                rc->active[head] = (sr_obj_index_t)(SR_CLUSTER_CODE + c);
                rc->active[head + 1] = (sr_obj_index_t)k;
            }
        }
    }
    return n;
}

/* Fills the cull list for row y. Out of line: its frame is not on the
 * stack while trace runs. */
SR_NOINLINE
void sr_accel_begin_line(sr_render_t *rc, uint16_t y)
{
    sr_accel_begin_rows(rc, y, y);
}

SR_NOINLINE
void sr_accel_begin_rows(sr_render_t *rc, uint16_t ya, uint16_t yb)
{
    const sr_scene_t *s = rc->scene;
    uint16_t i, n = 0, start;
    sr_vec3_t c;
    sr_fx_t r;
    /* sigma of the first row's first sub-row and of the last row's last
     * sub-row: one divide each */
    sr_fx_t s0 = row_sigma(rc, (int32_t)ya * rc->n);
    sr_fx_t s1 = rc->n == 1 && ya == yb ? s0 : row_sigma(rc, (int32_t)yb * rc->n + rc->n - 1);
    int64_t q0 = SR_FX_ONE + (((int64_t)s0 * s0) >> 16) + 1;
    int64_t q1 = SR_FX_ONE + (((int64_t)s1 * s1) >> 16) + 1;
    /* Each kind's run; unbounded objects (planes) are always kept, csg
     * nodes that are not roots never. */
#define SR_X_CULL(NAME, name, plural, ...)                                              \
    start = n;                                                                          \
    if (SR_KIND_##NAME == SR_KIND_TRIANGLE) {                                           \
        n = cull_triangles(rc, n, s0, q0, s1, q1);                                      \
    } else                                                                              \
    for (i = 0; i < s->n_##plural##_drawn; i++) {                                       \
        int b_ = sr_geom_bound_##name(&s->plural[i], &c, &r);                           \
        if (b_ == 0 || (b_ > 0 && (!rc->culling ||                                      \
                                   cull_keep_band(rc, &c, r, s0, q0, s1, q1)))) {       \
            rc->active[n++] = (sr_obj_index_t)i;                                        \
        }                                                                               \
    }                                                                                   \
    rc->n_active[SR_KIND_##NAME - 1] = (uint16_t)(n - start);
    SR_OBJECT_KINDS(SR_X_CULL)
#undef SR_X_CULL
}

SR_COLD void sr_accel_begin_frame(sr_render_t *rc)
{
    const sr_scene_t *scene = rc->scene;
    int i;
    for (i = 0; i < SR_KIND_END - 1; i++) {
        rc->n_active[i] = 0;
    }
    i = SR_KIND_NONE;
#define SR_X_LAST(NAME, name, plural, ...) \
    i = scene->n_##plural##_drawn > 0 ? SR_KIND_##NAME : i;
    SR_OBJECT_KINDS(SR_X_LAST)
#undef SR_X_LAST
    rc->last_kind = (uint8_t)i;
    setup_cones(rc);
    setup_sides(rc);
    /* Primary rays start at the camera, so the plane test's k - o.n is
     * the same number for all of them (computed as the test would). */
    for (i = 0; i < 4 && (uint16_t)i < scene->n_planes_drawn; i++) {
        const sr_plane_t *pl = &scene->planes[i];
        rc->cam_num[i] = pl->k - sr_dot_unit(&scene->camera.position, &pl->n);
    }
}
