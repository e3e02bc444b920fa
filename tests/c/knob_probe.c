/*
 * knob_probe.c - reports what the core does under the compile-time knobs
 * it was built with, by behaviour, not by reading the macros back: the
 * largest count of each object kind the loader accepts, the largest image
 * width sr_render_begin accepts, whether culling starts on, whether
 * SR_ASSERT fires, the most nodes and leaves of csg trees the loader
 * takes, which product path the core was built with (SR_MUL_SPLIT changes
 * no result, so sr_fx_mul_split() reports it). tests/test_config_knobs.py
 * builds it with each knob set
 * and checks the report, which proves each knob's spelling is the one the
 * code reads. Not a test_*.c program: `make test-c` does not run it.
 */
#include <stdio.h>
#include "blob_builder.h"
#include "sr_render.h"

static uint8_t arena[SR_SCENE_ARENA_MAX];
static blob_t w;
static int assert_fired;

void sr_assert_fail(const char *file, int line)
{
    (void)file;
    (void)line;
    assert_fired = 1;
}

static void rec_box(blob_t *b, uint16_t flags)
{
    rec_box_at(b, 0, 0, 0, ONE / 2, ONE / 2, ONE / 2, ONE, 0, flags);
}
static void rec_cylinder(blob_t *b, uint16_t flags)
{
    static const int32_t a[3] = {0, 0, 0}, u[3] = {0, U1, 0}, bc[3] = {0, ONE / 2, 0};
    rec_cylinder_at(b, a, u, ONE, ONE / 4, bc, ONE, 0, flags);
}

/* A blob with n csg nodes in chains of at most `per_tree` leaves, the
 * leaves taken from spheres, boxes, cylinders and planes in turn (each up
 * to its own limit, so one lowered object limit does not hide the csg
 * ones). 0 when the leaves run out before the nodes do. */
static int csg_loads(unsigned nodes, unsigned per_tree)
{
    static const uint8_t tags[4] = {SR_TAG_SPHERE, SR_TAG_BOX, SR_TAG_CYLINDER, SR_TAG_PLANE};
    static const unsigned cap[4] = {SR_MAX_SPHERES, SR_MAX_BOXES, SR_MAX_CYLINDERS, SR_MAX_PLANES};
    uint8_t leaf_tag[700];
    uint16_t leaf_idx[700];
    unsigned used[4] = {0, 0, 0, 0}, leaves = 0, made = 0, k, i, j;
    sr_scene_t s;
    /* chains: a tree of m nodes takes m + 1 leaves */
    unsigned need = 0;
    for (made = 0; made < nodes;) {
        unsigned m = nodes - made < per_tree - 1 ? nodes - made : per_tree - 1;
        made += m;
        need += m + 1;
    }
    for (i = 0; i < need; i++) {
        for (k = 0; k < 4 && used[k] >= cap[k]; k++) {
        }
        if (k == 4 || i >= 700) {
            return 0;
        }
        leaf_tag[i] = tags[k];
        leaf_idx[i] = (uint16_t)used[k]++;
    }
    w.n = 0;
    header(&w);
    section(&w, SR_TAG_RENDER, 1); rec_render(&w);
    section(&w, SR_TAG_CAMERA, 1); rec_camera(&w);
    section(&w, SR_TAG_MATERIAL, 1); rec_material(&w);
    section(&w, SR_TAG_SPHERE, (uint16_t)used[0]);
    for (j = 0; j < used[0]; j++) {
        rec_sphere_at(&w, 0, 0, 0, ONE, 0, 1);
    }
    section(&w, SR_TAG_PLANE, (uint16_t)used[3]);
    for (j = 0; j < used[3]; j++) {
        rec_plane_at(&w, 0, U1, 0, -ONE, 0, 1);
    }
    section(&w, SR_TAG_BOX, (uint16_t)used[1]);
    for (j = 0; j < used[1]; j++) {
        rec_box(&w, 1);
    }
    section(&w, SR_TAG_CYLINDER, (uint16_t)used[2]);
    for (j = 0; j < used[2]; j++) {
        rec_cylinder(&w, 1);
    }
    section(&w, SR_TAG_CSG, (uint16_t)nodes);
    for (made = 0, i = 0; made < nodes;) {
        unsigned m = nodes - made < per_tree - 1 ? nodes - made : per_tree - 1;
        /* node 0 of the chain: two leaves; then (previous node, leaf) */
        rec_csg(&w, 1, leaf_tag[i], leaf_idx[i], leaf_tag[i + 1], leaf_idx[i + 1], 0);
        i += 2;
        for (j = 1; j < m; j++) {
            rec_csg(&w, 1, SR_TAG_CSG, (uint16_t)(made + j - 1), leaf_tag[i], leaf_idx[i], 0);
            i++;
        }
        made += m;
    }
    finish(&w);
    (void)leaves;
    return sr_scene_load(&s, w.b, w.n, arena, sizeof arena) == 0;
}

/* A blob with n records of tag (and what it needs: one material). */
static int loads_with(uint8_t tag, uint16_t n)
{
    sr_scene_t s;
    uint16_t i;
    w.n = 0;
    header(&w);
    section(&w, SR_TAG_RENDER, 1); rec_render(&w);
    section(&w, SR_TAG_CAMERA, 1); rec_camera(&w);
    if (tag != 5) {
        section(&w, SR_TAG_MATERIAL, 1); rec_material(&w);
    }
    section(&w, tag, n);
    for (i = 0; i < n; i++) {
        switch (tag) {
        case 4: rec_light(&w); break;
        case 5: rec_material(&w); break;
        case 6: rec_sphere(&w); break;
        case 7: rec_plane(&w); break;
        case 9: rec_box(&w, 0); break;
        case 10: rec_cylinder(&w, 0); break;
        default: rec_triangle(&w); break;
        }
    }
    finish(&w);
    return sr_scene_load(&s, w.b, w.n, arena, sizeof arena) == 0;
}

/* A blob with n meshes (sharing one chain tree of `inner` inner nodes). */
static int meshes_load(uint16_t n, uint32_t inner)
{
    sr_scene_t s;
    w.n = 0;
    header(&w);
    section(&w, SR_TAG_RENDER, 1); rec_render(&w);
    section(&w, SR_TAG_CAMERA, 1); rec_camera(&w);
    section(&w, SR_TAG_MATERIAL, 1); rec_material(&w);
    mesh_chain(&w, inner, 0, n);
    finish(&w);
    return sr_scene_load(&s, w.b, w.n, arena, sizeof arena) == 0;
}

static unsigned largest(uint8_t tag)
{
    unsigned n = 0;
    while (n < 600 && loads_with(tag, (uint16_t)(n + 1))) {
        n++;
    }
    return n;
}

int main(void)
{
    sr_scene_t s;
    sr_render_t rc;
    unsigned lo = 1, hi = 65535;
    loads_with(6, 1);
    if (sr_scene_load(&s, w.b, w.n, arena, sizeof arena) != 0) {
        printf("probe blob does not load\n");
        return 1;
    }
    printf("SR_MAX_LIGHTS %u\n", largest(4));
    printf("SR_MAX_MATERIALS %u\n", largest(5));
    printf("SR_MAX_SPHERES %u\n", largest(6));
    printf("SR_MAX_PLANES %u\n", largest(7));
    printf("SR_MAX_TRIANGLES %u\n", largest(8));
    printf("SR_MAX_BOXES %u\n", largest(9));
    printf("SR_MAX_CYLINDERS %u\n", largest(10));
    {
        unsigned n = 0, k = 2;
        while (n < 600 && csg_loads(n + 1, 2)) {
            n++;
        }
        printf("SR_MAX_CSG_NODES %u\n", n);
        while (k < 40 && k - 1 <= n && csg_loads(k, k + 1)) { /* k nodes, k + 1 leaves */
            k++;
        }
        printf("SR_MAX_CSG_LEAVES %u\n", k);
    }
    {
        unsigned n = 0, d = 0;
        while (n < 300 && meshes_load((uint16_t)(n + 1), 1)) {
            n++;
        }
        printf("SR_MAX_MESHES %u\n", n);
        while (d < 70 && meshes_load(1, d + 1)) { /* inner nodes on the path */
            d++;
        }
        printf("SR_MESH_STACK %u\n", d);
    }
    printf("SR_MUL_SPLIT %d\n", sr_fx_mul_split());
    printf("SR_HAS_CLZ %d\n", sr_fx_has_clz());
    loads_with(6, 1);
    sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    while (lo < hi) { /* largest accepted width */
        unsigned mid = (lo + hi + 1) / 2;
        if (sr_render_begin(&rc, &s, (uint16_t)mid, 1) == 0) {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    printf("SR_MAX_SIZE %u\n", lo);
    sr_render_begin(&rc, &s, 8, 8);
    printf("SR_CULLING %u\n", (unsigned)rc.culling);
    /* one sphere, no light: the cone table has a row to spare */
    printf("SR_CAMERA_CONES %u\n", (unsigned)rc.cone_camera);
    printf("SR_SHADOW_PAIRS %u\n", (unsigned)(sizeof rc.cone / sizeof rc.cone[0]));
    SR_ASSERT(0);
    printf("SR_ASSERTS %d\n", assert_fired);
    return 0;
}
