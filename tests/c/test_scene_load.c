/*
 * test_scene_load.c - sr_scene_load() against good and bad blobs.
 *
 * Blobs come from two places: the built-in demo scene (compiled by the
 * host tool at build time) and a small builder here that writes exactly
 * the format of SCENE_BLOB.md, so each check can be hit on purpose and the
 * test can assert which error code fired. Runs under ASan and UBSan, so a
 * read outside the blob or a write outside the arena fails the test too.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include "sr_scene.h"
#include "sr_render.h"
#include "sr_geom.h"
#include "sr_test.h"
#include "sr_crc.h"

extern const uint8_t sr_demo_blob[];
extern const uint32_t sr_demo_blob_len;

static uint8_t arena[SR_SCENE_ARENA_MAX + 16];

#include "blob_builder.h"

/* Blobs are built from a spec: which objects of each kind (their geometry
 * follows from their index, their flags are given), the csg nodes, and an
 * optional section of an unknown tag. Offsets of each section header are
 * kept for the mutations. */
typedef struct {
    uint8_t op, a_tag, b_tag;
    uint16_t a, b;
} node_t;
typedef struct {
    uint16_t n_spheres, n_planes, n_triangles, n_boxes, n_cylinders, n_csgs;
    uint16_t sphere[24], plane[8], box[8], cylinder[8]; /* flags of each */
    node_t csg[16];
    uint8_t optional_tag; /* 0: none; else a 0x80..0xFF section after MATERIAL */
} spec_t;

enum { T_SPH = SR_TAG_SPHERE, T_PL = SR_TAG_PLANE, T_TRI = SR_TAG_TRIANGLE, T_BOX = SR_TAG_BOX,
       T_CYL = SR_TAG_CYLINDER, T_CSG = SR_TAG_CSG, OP = SR_OBJ_OPERAND };

/* The reference: a drawn sphere, plane, triangle, box and cylinder, and one
 * csg tree (sphere 1 minus box 1) intersected with the half-space of plane 1,
 * plus an optional section the loader does not know. */
static const spec_t REF = {
    2, 2, 1, 2, 1, 2,
    {0, OP}, {0, OP}, {0, OP}, {0},
    {{SR_CSG_DIFFERENCE, T_SPH, T_BOX, 1, 1}, {SR_CSG_INTERSECTION, T_CSG, T_PL, 0, 1}},
    0xA5,
};

enum { OFF_RENDER = 16 + 8 };
static uint32_t sec_off[SR_TAG_COUNT], off_optional;
static uint32_t off_camera, off_light, off_mat, off_sphere, off_plane, off_tri, off_sphere_sec;
static uint32_t off_box, off_cyl, off_csg;

static void build_spec(blob_t *w, const spec_t *sp)
{
    uint16_t i;
    for (i = 0; i < SR_TAG_COUNT; i++) {
        sec_off[i] = 0;
    }
    off_optional = 0;
    w->n = 0;
    header(w);
    sec_off[1] = w->n; section(w, 1, 1); rec_render(w);
    sec_off[2] = w->n; section(w, 2, 1); rec_camera(w);
    sec_off[4] = w->n; section(w, 4, 1); rec_light(w);
    sec_off[5] = w->n; section(w, 5, 1); rec_material(w);
    if (sp->optional_tag) {
        off_optional = w->n;
        put8(w, sp->optional_tag); put8(w, 0); put16(w, 3); put32(w, 10);
        for (i = 0; i < 10; i++) {
            put8(w, 0xC0u + i);
        }
    }
    if (sp->n_spheres) {
        sec_off[T_SPH] = w->n;
        section(w, T_SPH, sp->n_spheres);
        for (i = 0; i < sp->n_spheres; i++) {
            rec_sphere_at(w, (int32_t)(i % 8u) * ONE, 0, (int32_t)(i / 8u) * ONE, i ? ONE / 2 : ONE,
                          0, sp->sphere[i]);
        }
    }
    if (sp->n_planes) {
        sec_off[T_PL] = w->n;
        section(w, T_PL, sp->n_planes);
        for (i = 0; i < sp->n_planes; i++) {
            rec_plane_at(w, 0, U1, 0, -ONE + (int32_t)i * (ONE / 4), 0, sp->plane[i]);
        }
    }
    if (sp->n_triangles) {
        sec_off[T_TRI] = w->n;
        section(w, T_TRI, sp->n_triangles);
        for (i = 0; i < sp->n_triangles; i++) {
            rec_triangle(w);
        }
    }
    if (sp->n_boxes) {
        sec_off[T_BOX] = w->n;
        section(w, T_BOX, sp->n_boxes);
        for (i = 0; i < sp->n_boxes; i++) {
            rec_box_at(w, 2 * ONE, 0, (int32_t)i * ONE, ONE / 2, ONE / 2, ONE / 2, ONE, 0, sp->box[i]);
        }
    }
    if (sp->n_cylinders) {
        sec_off[T_CYL] = w->n;
        section(w, T_CYL, sp->n_cylinders);
        for (i = 0; i < sp->n_cylinders; i++) {
            /* from (-2, -1, i) up the y axis for 2, radius 1/2: the ends are 1
             * from the bound's centre (-2, 0, i), so 1.5 covers them exactly */
            const int32_t a[3] = {-2 * ONE, -ONE, (int32_t)i * ONE}, u[3] = {0, U1, 0};
            const int32_t bc[3] = {-2 * ONE, 0, (int32_t)i * ONE};
            rec_cylinder_at(w, a, u, 2 * ONE, ONE / 2, bc, ONE + ONE / 2, 0, sp->cylinder[i]);
        }
    }
    if (sp->n_csgs) {
        sec_off[T_CSG] = w->n;
        section(w, T_CSG, sp->n_csgs);
        for (i = 0; i < sp->n_csgs; i++) {
            const node_t *c = &sp->csg[i];
            rec_csg(w, c->op, c->a_tag, c->a, c->b_tag, c->b, 0);
        }
    }
    finish(w);
    off_camera = sec_off[2] + 8;
    off_light = sec_off[4] + 8;
    off_mat = sec_off[5] + 8;
    off_sphere_sec = sec_off[T_SPH];
    off_sphere = sec_off[T_SPH] + 8;
    off_plane = sec_off[T_PL] + 8;
    off_tri = sec_off[T_TRI] + 8;
    off_box = sec_off[T_BOX] + 8;
    off_cyl = sec_off[T_CYL] + 8;
    off_csg = sec_off[T_CSG] + 8;
}

static void build(blob_t *w)
{
    build_spec(w, &REF);
}

/* Offsets of the reference blob's drawn box and cylinder records. */
static uint32_t off_box_ref(void)
{
    static blob_t w;
    build(&w);
    return off_box;
}
static uint32_t off_cyl_ref(void)
{
    static blob_t w;
    build(&w);
    return off_cyl;
}

static int load(const blob_t *w)
{
    sr_scene_t s;
    return sr_scene_load(&s, w->b, w->n, arena, sizeof arena);
}

/* Mutate one or two 32-bit fields (off2 = 0: one), fix the CRC, expect err. */
static void expect_fields(uint32_t off, uint32_t value, uint32_t off2, uint32_t value2, int err,
                          const char *what)
{
    static blob_t w;
    int got;
    build(&w);
    set32(w.b + off, value);
    if (off2) {
        set32(w.b + off2, value2);
    }
    finish(&w);
    got = load(&w);
    CHECK(got == err, "%s: got %d (%s), want %d (%s)", what, got, sr_scene_strerror(got), err,
          sr_scene_strerror(err));
}

static void test_good(void)
{
    static blob_t w;
    sr_scene_t s;
    sr_render_t rc;
    uint8_t line[64 * 3];
    int err;
    build(&w);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0, "built blob loads: %d %s", err, sr_scene_strerror(err));
    CHECK(s.n_spheres == 2 && s.n_planes == 2 && s.n_triangles == 1 && s.n_boxes == 2 &&
          s.n_cylinders == 1 && s.n_csgs == 2 && s.n_lights == 1 && s.n_materials == 1, "counts");
    CHECK(s.n_spheres_drawn == 1 && s.n_planes_drawn == 1 && s.n_triangles_drawn == 1 &&
          s.n_boxes_drawn == 1 && s.n_cylinders_drawn == 1, "drawn objects first, operands after");
    CHECK(s.width == 64 && s.height == 48 && s.max_bounces == 1 && (s.flags & SR_SCENE_SHADOWS), "render");
    CHECK(s.spheres[0].radius == ONE && s.planes[0].k == -ONE && s.triangles[0].flags == SR_TRI_DOUBLE_SIDED, "records");
    CHECK(sr_render_begin(&rc, &s, 64, 48) == 0 && sr_render_line_rgb888(&rc, 24, line) == 0, "renders");
    CHECK(sr_render_line_rgb888(&rc, 48, line) == SR_ERENDER_LINE, "line out of range");
    CHECK(sr_render_begin(&rc, &s, 0, 48) == SR_ERENDER_SIZE, "zero width");
    CHECK(sr_render_begin(&rc, &s, 64, SR_MAX_SIZE + 1) == SR_ERENDER_SIZE, "too tall");
    err = sr_scene_load(&s, sr_demo_blob, sr_demo_blob_len, arena, sizeof arena);
    CHECK(err == 0, "demo blob loads: %d %s", err, sr_scene_strerror(err));
    CHECK(sr_scene_arena_need(w.b, w.n) > 0 && (uint32_t)sr_scene_arena_need(w.b, w.n) <= SR_SCENE_ARENA_MAX,
          "arena need");
}

static void test_args(void)
{
    static blob_t w;
    sr_scene_t s;
    build(&w);
    CHECK(sr_scene_load(NULL, w.b, w.n, arena, sizeof arena) == SR_EBLOB_NULL, "NULL scene");
    CHECK(sr_scene_load(&s, NULL, w.n, arena, sizeof arena) == SR_EBLOB_NULL, "NULL blob");
    CHECK(sr_scene_load(&s, w.b, w.n, NULL, sizeof arena) == SR_EBLOB_NULL, "NULL arena");
    CHECK(sr_scene_load(&s, w.b, w.n, arena, 64) == SR_EBLOB_ARENA, "small arena");
}

static void test_header(void)
{
    static blob_t w;
    sr_scene_t s, before;
    int err;
    build(&w);
    w.b[0] = 'X';
    CHECK(load(&w) == SR_EBLOB_MAGIC, "magic");
    build(&w);
    w.b[4] = 1;
    CHECK(load(&w) == SR_EBLOB_VERSION, "version 1 (older)");
    build(&w);
    w.b[4] = 4;
    CHECK(load(&w) == SR_EBLOB_VERSION, "version 4 (newer)");
    build(&w);
    w.b[4] = 2;
    CHECK(load(&w) == 0, "version 2 (older, no meshes) loads");
    build(&w);
    w.b[4] = 0;
    CHECK(load(&w) == SR_EBLOB_VERSION, "version 0");
    build(&w);
    w.b[6] = 7;
    w.b[7] = 1;
    CHECK(load(&w) == 0, "any minor version of this major loads");
    build(&w);
    set32(w.b + 8, w.n + 1);
    CHECK(load(&w) == SR_EBLOB_LENGTH, "length too big");
    build(&w);
    w.b[w.n - 1] ^= 1;
    CHECK(load(&w) == SR_EBLOB_CRC, "crc");
    /* a failed load leaves the scene as it was */
    build(&w);
    CHECK(sr_scene_load(&s, w.b, w.n, arena, sizeof arena) == 0, "load");
    before = s;
    w.b[w.n - 1] ^= 1;
    finish(&w);
    w.b[OFF_RENDER + 4] = 9; /* max_bounces 9 */
    finish(&w);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == SR_EBLOB_RANGE && memcmp(&s, &before, sizeof s) == 0, "scene unchanged on error (%d)", err);
}

/* Every truncation: with the original header (length mismatch) and with a
 * header rewritten to the short length (sections run out). */
static void test_truncated(void)
{
    static blob_t w;
    sr_scene_t s;
    uint32_t len, full;
    build(&w);
    full = w.n;
    for (len = 0; len < full; len++) {
        int err;
        uint8_t *copy = malloc(len ? len : 1);
        memcpy(copy, w.b, len);
        err = sr_scene_load(&s, copy, len, arena, sizeof arena);
        CHECK(err == (len < 16 ? SR_EBLOB_SHORT : SR_EBLOB_LENGTH), "truncated to %u: %d", len, err);
        if (len >= 16) {
            set32(copy + 8, len);
            set32(copy + 12, sr_crc32(0, copy + 16, len - 16));
            err = sr_scene_load(&s, copy, len, arena, sizeof arena);
            /* cut at a section boundary: a smaller scene, valid until a csg
             * operand is in it without the CSG section that uses it */
            if (len == 16 || len == sec_off[2]) {
                CHECK(err == SR_EBLOB_MISSING, "cut at %u: %d", len, err);
            } else if (len == sec_off[4] || len == sec_off[5] || len == off_optional ||
                       len == sec_off[T_SPH]) {
                CHECK(err == 0, "cut at boundary %u: %d", len, err);
            } else if (len == sec_off[T_PL] || len == sec_off[T_TRI] || len == sec_off[T_BOX] ||
                       len == sec_off[T_CYL] || len == sec_off[T_CSG]) {
                CHECK(err == SR_EBLOB_CSG, "cut at boundary %u (operands without their csg "
                      "nodes): %d", len, err);
            } else {
                CHECK(err == SR_EBLOB_SECTION, "cut at %u: %d %s", len, err, sr_scene_strerror(err));
            }
        }
        free(copy);
    }
}

/* Every single-bit flip: without a CRC fix it is caught by the header
 * checks or the CRC; with the CRC fixed, the loader still returns (ok or an
 * error) without touching memory it must not (ASan). */
static void test_bitflips(void)
{
    static blob_t w;
    uint32_t bit, caught = 0, fixed_ok = 0, fixed_err = 0;
    build(&w);
    for (bit = 0; bit < w.n * 8u; bit++) {
        int err;
        build(&w);
        w.b[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        err = load(&w);
        if (bit == 4 * 8) {
            /* major 3 to 2: this loader reads both */
            CHECK(err == 0, "version 3 flipped to 2: %d", err);
            continue;
        }
        if (bit >= 6 * 8 && bit < 8 * 8) {
            /* the minor version: any value loads (later minors only add
             * optional sections) */
            CHECK(err == 0, "flip of minor-version bit %u: %d", bit, err);
            continue;
        }
        CHECK(err < 0, "flip of bit %u not caught", bit);
        if (err < 0) {
            caught++;
        }
        if (bit >= 16 * 8) {
            CHECK(err == SR_EBLOB_CRC, "flip of body bit %u gave %d, want CRC", bit, err);
            finish(&w);
            err = load(&w);
            if (err == 0) {
                fixed_ok++;
            } else {
                fixed_err++;
            }
        }
    }
    printf("bit flips: %u of %u caught without CRC fix; with CRC fixed: %u still valid, %u rejected\n",
           caught, w.n * 8u, fixed_ok, fixed_err);
    CHECK(fixed_err > 0, "some fixed-CRC flips are rejected by the field checks");
}

static void test_counts(void)
{
    static blob_t w;
    uint32_t i;
    /* count changed, size not: SIZE */
    build(&w);
    w.b[off_sphere_sec + 2] = 3;
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_SIZE, "count != size");
    /* the blob cut after the first of two spheres: SECTION */
    build(&w);
    w.n = off_sphere + 20;
    w.b[off_sphere_sec + 2] = 2;
    set32(w.b + off_sphere_sec + 4, 40);
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_SECTION, "count past the end");
    /* huge count and size */
    build(&w);
    w.n = off_sphere + 20;
    w.b[off_sphere_sec + 2] = 0xFF;
    w.b[off_sphere_sec + 3] = 0xFF;
    set32(w.b + off_sphere_sec + 4, 65535u * 20u);
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_SECTION, "huge count");
    /* size that would wrap a naive offset sum */
    build(&w);
    set32(w.b + off_sphere_sec + 4, 0xFFFFFFF0u);
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_SIZE, "wrapping size");
    /* more spheres than SR_MAX_SPHERES, really present: COUNT */
    build(&w);
    w.n = off_sphere_sec;
    section(&w, 6, SR_MAX_SPHERES + 1);
    for (i = 0; i < SR_MAX_SPHERES + 1u; i++) {
        rec_sphere(&w);
    }
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_COUNT, "too many spheres");
    /* two RENDER records */
    build(&w);
    w.b[16 + 2] = 2;
    set32(w.b + 16 + 4, 32);
    finish(&w);
    CHECK(load(&w) != 0, "two render records");
    /* duplicate and unknown tags, missing camera */
    build(&w);
    w.n = off_tri + 108;
    section(&w, 7, 1);
    rec_plane(&w);
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_DUPLICATE, "duplicate plane section");
    build(&w);
    w.n = off_tri + 108;
    section(&w, SR_TAG_MESHDATA + 1, 0);
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_TAG, "unknown tag");
    build(&w);
    w.b[off_camera - 8] = 3; /* camera section relabelled background: size mismatch first */
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_SIZE, "relabelled camera");
    build(&w);
    w.n = 16;
    section(&w, 1, 1);
    rec_render(&w);
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_MISSING, "no camera");
    build(&w);
    w.b[off_sphere_sec + 1] = 1;
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_RESERVED, "section reserved byte");
}

static void expect_field(uint32_t off, uint32_t value, int err, const char *what)
{
    expect_fields(off, value, 0, 0, err, what);
}

static void test_fields(void)
{
    expect_field(OFF_RENDER + 8, (uint32_t)-1, SR_EBLOB_RANGE, "negative ambient");
    expect_field(OFF_RENDER + 12, 0, SR_EBLOB_RANGE, "zero bias");
    expect_field(OFF_RENDER + 4, 0x00000109u, SR_EBLOB_RANGE, "max_bounces 9");
    expect_field(OFF_RENDER + 4, 0x00410101u, SR_EBLOB_RANGE, "scale_log2 65");
    expect_field(OFF_RENDER + 0, 0, SR_EBLOB_RANGE, "width 0 height 0");
    expect_field(OFF_RENDER + 4, 0x01000201u, 0, "render flag bit 1 (dither)");
    expect_field(OFF_RENDER + 4, 0x01000401u, SR_EBLOB_RESERVED, "render flag bit 2");
    expect_field(OFF_RENDER + 4, 0x00000101u, SR_EBLOB_RANGE, "samples 0");
    expect_field(OFF_RENDER + 4, 0x09000101u, 0, "samples 9");
    expect_field(OFF_RENDER + 4, 0x05000101u, SR_EBLOB_RANGE, "samples 5");
    expect_field(off_camera + 0, (uint32_t)(65 * ONE), SR_EBLOB_RANGE, "camera x beyond 64");
    expect_field(off_camera + 72, 0, SR_EBLOB_RANGE, "tan 0");
    expect_field(off_camera + 36, (uint32_t)U1, SR_EBLOB_NORMAL, "f not unit");
    expect_field(off_camera + 56, (uint32_t)(U1 / 2), SR_EBLOB_NORMAL, "r not unit");
    expect_field(off_camera + 28, 0, SR_EBLOB_NORMAL, "up zero");
    expect_field(off_light + 12, (uint32_t)(65 * ONE), SR_EBLOB_RANGE, "light too bright");
    expect_field(off_mat + 0, (uint32_t)(ONE + 1), SR_EBLOB_RANGE, "colour > 1");
    expect_field(off_mat + 32, (uint32_t)(2 * ONE), SR_EBLOB_RANGE, "reflect 2");
    expect_field(off_mat + 40, 1025u, SR_EBLOB_RANGE, "shininess 1025");
    expect_field(off_mat + 40, 32u | (1u << 16), 0, "checker on, 1/size 1: valid");
    expect_fields(off_mat + 40, 32u | (1u << 16), off_mat + 36, 0, SR_EBLOB_RANGE, "checker, 1/size 0");
    expect_field(off_mat + 40, 32u | (2u << 16), SR_EBLOB_RESERVED, "material flag bit 1");
    expect_field(off_sphere + 12, 0, SR_EBLOB_RANGE, "radius 0");
    expect_field(off_sphere + 12, (uint32_t)-ONE, SR_EBLOB_RANGE, "radius < 0");
    expect_field(off_sphere + 16, 1, SR_EBLOB_INDEX, "sphere material 1");
    expect_field(off_sphere + 16, 0x00020000u, SR_EBLOB_RESERVED, "sphere flag bit 1");
    expect_field(off_sphere + 16, 0x00010000u, SR_EBLOB_CSG, "sphere flagged operand, used by no csg node");
    expect_field(off_mat + 44, (uint32_t)(ONE / 2), 0, "transparency 0.5");
    expect_field(off_mat + 44, (uint32_t)(ONE + 1), SR_EBLOB_RANGE, "transparency > 1");
    expect_fields(off_mat + 44, (uint32_t)(ONE / 2), off_mat + 32, (uint32_t)(ONE / 2 + 1), SR_EBLOB_RANGE, "reflect + transparency > 1");
    expect_field(off_mat + 48, (uint32_t)(ONE - 1), SR_EBLOB_RANGE, "ior below 1");
    expect_field(off_mat + 48, (uint32_t)(3 * ONE + 1), SR_EBLOB_RANGE, "ior above 3");
    expect_field(off_plane + 4, (uint32_t)(U1 / 2), SR_EBLOB_NORMAL, "plane normal short");
    expect_field(off_plane + 16, 7, SR_EBLOB_INDEX, "plane material 7");
    expect_field(off_tri + 44, (uint32_t)(U1 / 2), SR_EBLOB_NORMAL, "triangle normal short");
    expect_field(off_tri + 100, 16, SR_EBLOB_RANGE, "triangle bound does not cover vertices");
    expect_field(off_tri + 104, 0x00040000u, SR_EBLOB_RESERVED, "triangle flag bit 2");
    expect_field(off_tri + 104, 0x00010002u, SR_EBLOB_INDEX, "triangle material 2");
    expect_field(off_tri + 0, (uint32_t)(-100 * ONE), SR_EBLOB_RANGE, "triangle vertex beyond 64");
}

/* ------------------------------------------------------------ version 2 */

static int load_spec(const spec_t *sp)
{
    static blob_t w;
    build_spec(&w, sp);
    return load(&w);
}

static void expect_spec(const spec_t *sp, int err, const char *what)
{
    int got = load_spec(sp);
    CHECK(got == err, "%s: got %d (%s), want %d (%s)", what, got, sr_scene_strerror(got), err,
          sr_scene_strerror(err));
}

/* The reference blob's box, cylinder and csg tree, as loaded. */
static void test_solids_and_csg_load(void)
{
    static blob_t w;
    sr_scene_t s;
    sr_render_t rc;
    uint8_t line[64 * 3];
    uint16_t y;
    int err, ok = 1;
    build(&w);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0, "box, cylinder and csg tree load: %d %s", err, sr_scene_strerror(err));
    if (err) {
        return;
    }
    CHECK(s.boxes[0].h.x == ONE / 2 && s.boxes[0].bound_radius == ONE && s.boxes[0].e[2].z == U1 &&
          s.boxes[0].flags == 0, "box 0");
    CHECK(s.cylinders[0].h == 2 * ONE && s.cylinders[0].radius == ONE / 2 &&
          s.cylinders[0].w.y == U1 && s.cylinders[0].bound_radius == ONE + ONE / 2, "cylinder 0");
    CHECK(s.csgs[0].op == SR_CSG_DIFFERENCE && s.csgs[0].a_kind == SR_KIND_SPHERE &&
          s.csgs[0].b_kind == SR_KIND_BOX && s.csgs[0].a == 1 && s.csgs[0].b == 1, "node 0");
    CHECK(s.csgs[1].op == SR_CSG_INTERSECTION && s.csgs[1].a_kind == SR_KIND_CSG &&
          s.csgs[1].b_kind == SR_KIND_PLANE, "node 1");
    CHECK(!(s.csgs[0].flags & SR_OBJ_ROOT) && (s.csgs[1].flags & SR_OBJ_ROOT), "node 1 is the root");
    CHECK(s.csgs[0].size == 1 && s.csgs[0].leaves == 2 && s.csgs[1].size == 2 &&
          s.csgs[1].leaves == 3, "subtree sizes and leaf counts");
    /* box 1 is b of a difference: its surface faces the other way */
    CHECK((s.boxes[1].flags & SR_OBJ_FLIP) && !(s.spheres[1].flags & SR_OBJ_FLIP) &&
          !(s.planes[1].flags & SR_OBJ_FLIP), "difference parity");
    CHECK((s.spheres[1].flags & (SR_OBJ_OPERAND | SR_OBJ_USED)) == (SR_OBJ_OPERAND | SR_OBJ_USED) &&
          (s.planes[1].flags & SR_OBJ_USED) && (s.boxes[1].flags & SR_OBJ_USED), "operands used");
    CHECK(sr_render_begin(&rc, &s, 64, 48) == 0, "render begins");
    for (y = 0; y < 48; y++) {
        ok &= sr_render_line_rgb888(&rc, y, line) == 0;
    }
    CHECK(ok, "every line renders");
}

static void test_csg_structure(void)
{
    spec_t sp;
    uint16_t i;
    /* operand index out of range, for a leaf and for a node */
    sp = REF; sp.csg[0].a = 2;
    expect_spec(&sp, SR_EBLOB_CSG, "sphere operand index 2 of 2");
    sp = REF; sp.csg[0].b = 7;
    expect_spec(&sp, SR_EBLOB_CSG, "box operand index 7 of 2");
    sp = REF; sp.csg[1].a = 5;
    expect_spec(&sp, SR_EBLOB_CSG, "node operand index 5 of 2");
    sp = REF; sp.csg[1].a = 1;
    expect_spec(&sp, SR_EBLOB_CSG, "a node its own operand");
    /* an operand used twice: (s1 - b1) n s1 */
    sp = REF; sp.n_planes = 1; sp.csg[1].b_tag = T_SPH; sp.csg[1].b = 1;
    expect_spec(&sp, SR_EBLOB_CSG, "sphere 1 used twice");
    /* two trees and a node whose b operand is not the node before it:
     * n0 = s1 - b1, n1 = s2 u c0, n2 = p1 n n0 */
    sp = REF;
    sp.n_spheres = 3; sp.sphere[2] = OP; sp.cylinder[0] = OP;
    sp.n_csgs = 3;
    sp.csg[0] = (node_t){SR_CSG_DIFFERENCE, T_SPH, T_BOX, 1, 1};
    sp.csg[1] = (node_t){SR_CSG_UNION, T_SPH, T_CYL, 2, 0};
    sp.csg[2] = (node_t){SR_CSG_INTERSECTION, T_PL, T_CSG, 1, 0};
    expect_spec(&sp, SR_EBLOB_CSG, "b operand not the node before it");
    /* the same forest in post-order loads */
    sp.csg[0] = (node_t){SR_CSG_UNION, T_SPH, T_CYL, 2, 0};
    sp.csg[1] = (node_t){SR_CSG_DIFFERENCE, T_SPH, T_BOX, 1, 1};
    sp.csg[2] = (node_t){SR_CSG_INTERSECTION, T_PL, T_CSG, 1, 1};
    expect_spec(&sp, 0, "the forest in post-order");
    /* nested on the a side past b's subtree: n2 = n0 n n1 loads (a ends
     * just before b's subtree); n2 = n1 n n1 does not */
    sp.n_planes = 1;
    sp.csg[2] = (node_t){SR_CSG_INTERSECTION, T_CSG, T_CSG, 0, 1};
    expect_spec(&sp, 0, "a node of two nodes");
    sp.csg[2].a = 1;
    expect_spec(&sp, SR_EBLOB_CSG, "a operand inside b's subtree");
    /* pre-order instead of post-order: the root first */
    sp = REF;
    sp.csg[0] = (node_t){SR_CSG_INTERSECTION, T_CSG, T_PL, 1, 1};
    sp.csg[1] = (node_t){SR_CSG_DIFFERENCE, T_SPH, T_BOX, 1, 1};
    expect_spec(&sp, SR_EBLOB_CSG, "root before its operand node");
    /* a triangle is never an operand */
    sp = REF; sp.n_boxes = 1; sp.n_planes = 1; sp.n_csgs = 1;
    sp.csg[0] = (node_t){SR_CSG_UNION, T_SPH, T_TRI, 1, 0};
    expect_spec(&sp, SR_EBLOB_CSG, "triangle as operand");
    sp.csg[0] = (node_t){SR_CSG_UNION, T_TRI, T_SPH, 0, 1};
    expect_spec(&sp, SR_EBLOB_CSG, "triangle as operand a");
    /* operand flags: a leaf without it, a flagged object no node uses, a
     * drawn object after an operand */
    sp = REF; sp.sphere[1] = 0;
    expect_spec(&sp, SR_EBLOB_CSG, "operand sphere without the operand flag");
    sp = REF; sp.n_spheres = 3; sp.sphere[2] = OP;
    expect_spec(&sp, SR_EBLOB_CSG, "flagged sphere 2 used by no node");
    sp = REF; sp.n_cylinders = 2; sp.cylinder[1] = OP;
    expect_spec(&sp, SR_EBLOB_CSG, "flagged cylinder 1 used by no node");
    sp = REF; sp.n_spheres = 3; sp.sphere[2] = 0;
    expect_spec(&sp, SR_EBLOB_CSG, "drawn sphere after an operand");
    sp = REF; sp.box[0] = OP; sp.box[1] = 0; sp.csg[0].b = 0;
    expect_spec(&sp, SR_EBLOB_CSG, "operand box before the drawn box");
    /* bad node fields */
    sp = REF; sp.csg[0].op = 0;
    expect_spec(&sp, SR_EBLOB_CSG, "op 0");
    sp = REF; sp.csg[0].op = 4;
    expect_spec(&sp, SR_EBLOB_CSG, "op 4");
    sp = REF; sp.csg[0].a_tag = SR_TAG_MATERIAL;
    expect_spec(&sp, SR_EBLOB_CSG, "operand tag 5 (material)");
    sp = REF; sp.csg[1].b_tag = 0;
    expect_spec(&sp, SR_EBLOB_CSG, "operand tag 0");
    /* node 1's first word: op 2, reserved, a tag 11, b tag 7 */
    expect_field(off_csg + 24, 2u | (0u << 8) | ((uint32_t)T_CSG << 16) | ((uint32_t)T_PL << 24), 0,
                 "node 1 rewritten as it is");
    expect_field(off_csg + 24, 2u | (1u << 8) | ((uint32_t)T_CSG << 16) | ((uint32_t)T_PL << 24),
                 SR_EBLOB_RESERVED, "csg reserved byte");
    expect_field(off_csg + 24 + 20, (uint32_t)-1, SR_EBLOB_RANGE, "csg bound radius -1");
    expect_field(off_csg + 24 + 20, (uint32_t)(128 * ONE + 1), SR_EBLOB_RANGE, "csg bound radius > 128");
    expect_field(off_csg + 24 + 20, (uint32_t)(128 * ONE), 0, "csg bound radius 128");
    expect_field(off_csg + 24 + 8, (uint32_t)(65 * ONE), SR_EBLOB_RANGE, "csg bound centre beyond 64");
    /* leaves per tree: a left-deep chain of unions over spheres 1..L+1 */
    for (i = 0; i < 2; i++) {
        uint16_t leaves = (uint16_t)(SR_MAX_CSG_LEAVES + i), k;
        sp = REF;
        sp.n_planes = 1; sp.n_boxes = 1;
        sp.n_spheres = (uint16_t)(1 + leaves);
        for (k = 1; k <= leaves; k++) {
            sp.sphere[k] = OP;
        }
        sp.n_csgs = (uint16_t)(leaves - 1);
        sp.csg[0] = (node_t){SR_CSG_UNION, T_SPH, T_SPH, 1, 2};
        for (k = 1; k < leaves - 1; k++) {
            sp.csg[k] = (node_t){SR_CSG_UNION, T_CSG, T_SPH, (uint16_t)(k - 1), (uint16_t)(k + 2)};
        }
        expect_spec(&sp, i ? SR_EBLOB_CSG : 0,
                    i ? "one more leaf than SR_MAX_CSG_LEAVES" : "SR_MAX_CSG_LEAVES leaves");
    }
    /* the limit is per tree: two trees of SR_MAX_CSG_LEAVES leaves each load */
    {
        uint16_t k, n = 0, t;
        sp = REF;
        sp.n_planes = 1; sp.n_boxes = 1;
        sp.n_spheres = (uint16_t)(1 + 2 * SR_MAX_CSG_LEAVES);
        for (k = 1; k < sp.n_spheres; k++) {
            sp.sphere[k] = OP;
        }
        for (t = 0; t < 2; t++) {
            uint16_t first = (uint16_t)(1 + t * SR_MAX_CSG_LEAVES), root = n;
            sp.csg[n++] = (node_t){SR_CSG_UNION, T_SPH, T_SPH, first, (uint16_t)(first + 1)};
            for (k = 2; k < SR_MAX_CSG_LEAVES; k++, n++) {
                sp.csg[n] = (node_t){SR_CSG_UNION, T_CSG, T_SPH, (uint16_t)(n - 1),
                                     (uint16_t)(first + k)};
            }
            (void)root;
        }
        sp.n_csgs = n;
        expect_spec(&sp, 0, "two trees at the leaf limit each");
    }
}

static void test_box_fields(void)
{
    const uint32_t off = off_box_ref();
    expect_field(off + 12, (uint32_t)(U1 / 2), SR_EBLOB_NORMAL, "box e0 not unit");
    expect_fields(off + 24, (uint32_t)U1, off + 28, 0, SR_EBLOB_NORMAL, "box e1 = e0");
    expect_fields(off + 24, 4096u, off + 28, (uint32_t)U1, SR_EBLOB_NORMAL,
                  "box e0.e1 = 2^-18 (unit, not orthogonal)");
    expect_fields(off + 24, 1000u, off + 28, (uint32_t)U1, 0, "box e0.e1 below 2^-20: orthogonal enough");
    expect_fields(off + 36, 4096u, off + 44, (uint32_t)U1, SR_EBLOB_NORMAL, "box e2 not orthogonal to e0");
    expect_field(off + 48, 0, SR_EBLOB_RANGE, "box half size 0");
    expect_field(off + 52, (uint32_t)-ONE, SR_EBLOB_RANGE, "box half size < 0");
    expect_field(off + 56, (uint32_t)(64 * ONE + 1), SR_EBLOB_RANGE, "box half size > 64");
    /* |h| = sqrt(3)/2 = 56755.2 LSB */
    expect_field(off + 60, 56755u, SR_EBLOB_RANGE, "box bound radius < |h|");
    expect_field(off + 60, 56756u, 0, "box bound radius just >= |h|");
    expect_field(off + 60, (uint32_t)(128 * ONE + 1), SR_EBLOB_RANGE, "box bound radius > 128");
    expect_field(off + 0, (uint32_t)(65 * ONE), SR_EBLOB_RANGE, "box centre beyond 64");
    expect_field(off + 64, 1, SR_EBLOB_INDEX, "box material 1");
    expect_field(off + 64, 0x00020000u, SR_EBLOB_RESERVED, "box flag bit 1");
    expect_field(off + 64, 0x00010000u, SR_EBLOB_CSG, "operand box before a drawn one (flag on box 0)");
}

static void test_cylinder_fields(void)
{
    const uint32_t off = off_cyl_ref();
    expect_field(off + 24, 0, SR_EBLOB_RANGE, "cylinder h = 0");
    expect_field(off + 24, (uint32_t)-ONE, SR_EBLOB_RANGE, "cylinder h < 0");
    expect_field(off + 28, 15, SR_EBLOB_RANGE, "cylinder radius below 2^-12");
    expect_field(off + 28, 16, 0, "cylinder radius 2^-12");
    expect_field(off + 28, 0, SR_EBLOB_RANGE, "cylinder radius 0");
    expect_field(off + 44, (uint32_t)(ONE + ONE / 2 - 1), SR_EBLOB_RANGE,
                 "cylinder bound 1 LSB short of the end discs");
    expect_field(off + 36, (uint32_t)(ONE / 2), SR_EBLOB_RANGE, "cylinder bound centre off: an end uncovered");
    expect_field(off + 44, (uint32_t)(ONE / 2), SR_EBLOB_RANGE, "cylinder bound = radius");
    expect_field(off + 16, (uint32_t)(U1 / 2), SR_EBLOB_NORMAL, "cylinder axis not unit");
    /* the far end a + h w beyond 64 (the bound follows the cylinder up) */
    expect_fields(off + 4, (uint32_t)(61 * ONE), off + 36, (uint32_t)(62 * ONE), 0, "cylinder up to y = 63");
    expect_fields(off + 4, (uint32_t)(63 * ONE), off + 36, (uint32_t)(64 * ONE), SR_EBLOB_RANGE,
                  "cylinder's far end at y = 65");
    expect_field(off + 48, 1, SR_EBLOB_INDEX, "cylinder material 1");
    expect_field(off + 48, 0x00020000u, SR_EBLOB_RESERVED, "cylinder flag bit 1");
}

/* An optional section (tag 0x80..0xFF) a loader does not know is skipped;
 * an unknown tag below 0x80 is an error. */
static void test_optional_tags(void)
{
    static blob_t w;
    spec_t sp = REF;
    int err;
    sp.optional_tag = 0x83;
    expect_spec(&sp, 0, "optional tag 0x83 skipped");
    sp.optional_tag = 0xFF;
    expect_spec(&sp, 0, "optional tag 0xFF skipped");
    sp.optional_tag = 0x7F;
    expect_spec(&sp, SR_EBLOB_TAG, "unknown tag 0x7F");
    sp.optional_tag = (uint8_t)(SR_TAG_MESHDATA + 1);
    expect_spec(&sp, SR_EBLOB_TAG, "unknown tag one past the last");
    /* the optional section's size is walked, not its count */
    build(&w);
    set32(w.b + off_optional + 4, 10u + 1000u);
    finish(&w);
    err = load(&w);
    CHECK(err == SR_EBLOB_SECTION, "optional section past the end: %d", err);
    build(&w);
    w.b[off_optional + 1] = 1;
    finish(&w);
    err = load(&w);
    CHECK(err == SR_EBLOB_RESERVED, "optional section's reserved byte: %d", err);
    /* an empty optional section at the very end */
    build(&w);
    put8(&w, 0x90); put8(&w, 0); put16(&w, 0); put32(&w, 0);
    finish(&w);
    err = load(&w);
    CHECK(err == 0, "empty optional section at the end: %d", err);
}

/* Version 2.1's optional ORIGIN and CHECKER sections (appended to the
 * reference blob, whose one material has the checker phases read back). */
static void origin_checker(blob_t *w, int origin, int checker, uint16_t checker_count)
{
    uint16_t i;
    build(w);
    if (origin) {
        put8(w, SR_TAG_ORIGIN); put8(w, 0); put16(w, 1); put32(w, SR_ORIGIN_SIZE);
        put32(w, 0x89ABCDEFu); put32(w, 0x00000012u); /* x = 0x12_89ABCDEF */
        put32(w, 0xFFFFFFFFu); put32(w, 0xFFFFFFFFu); /* y = -1 */
        put32(w, 5u); put32(w, 0u);                   /* z = 5 */
    }
    if (checker) {
        put8(w, SR_TAG_CHECKER); put8(w, 0); put16(w, checker_count);
        put32(w, SR_CHECKER_SIZE * checker_count);
        for (i = 0; i < checker_count; i++) {
            put16(w, 1u); put16(w, 0x8000u); put16(w, 0xFFFFu);
        }
    }
    finish(w);
}

static void test_origin_and_checker(void)
{
    static blob_t w;
    sr_scene_t s;
    int err;
    origin_checker(&w, 1, 1, 1);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0, "ORIGIN and CHECKER load: %d", err);
    CHECK(s.origin_hi[0] == 0x12 && s.origin_lo[0] == 0x89ABCDEFu && s.origin_hi[1] == -1 &&
          s.origin_lo[1] == 0xFFFFFFFFu && s.origin_hi[2] == 0 && s.origin_lo[2] == 5u,
          "ORIGIN read as three i64");
    CHECK(s.materials[0].phase[0] == 2 && s.materials[0].phase[1] == 0x10000 &&
          s.materials[0].phase[2] == 0x1FFFE, "CHECKER phases read, Q1.15 to Q16.16");
    build(&w);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0 && s.origin_hi[0] == 0 && s.origin_lo[0] == 0 && s.origin_lo[2] == 0 &&
          s.materials[0].phase[0] == 0 && s.materials[0].phase[2] == 0,
          "without them: no origin, no phase (%d)", err);
    origin_checker(&w, 0, 1, 2);
    /* a count that matches its size but not the materials */
    CHECK(load(&w) == SR_EBLOB_COUNT, "CHECKER count is not the material count: %d", load(&w));
    origin_checker(&w, 1, 0, 0);
    w.b[w.n - 24 - 8 + 2] = 2; /* count 2 */
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_SIZE, "ORIGIN count 2 with one record's size: %d", load(&w));
    origin_checker(&w, 1, 0, 0);
    w.b[w.n - 24 - 8 + 4] = 23; /* size 23 */
    w.n--;
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_SIZE, "ORIGIN of 23 bytes: %d", load(&w));
    origin_checker(&w, 1, 0, 0);
    w.b[w.n - 1] = 0x7F; /* z = 0x7F00000000000005: beyond 2^62 */
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_RANGE, "ORIGIN beyond 2^62: %d", load(&w));
    /* twice */
    origin_checker(&w, 1, 0, 0);
    put8(&w, SR_TAG_ORIGIN); put8(&w, 0); put16(&w, 1); put32(&w, SR_ORIGIN_SIZE);
    for (err = 0; err < 6; err++) {
        put32(&w, 0);
    }
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_DUPLICATE, "two ORIGIN sections: %d", load(&w));
}

/* Version 3.1's optional DISPLAY section (appended to the reference blob):
 * count 1, four bytes, flag bits 0-1 only, at most once. */
static void display_blob(blob_t *w, uint16_t count, uint32_t size, const uint8_t *body,
                         uint32_t n)
{
    uint32_t i;
    build(w);
    put8(w, SR_TAG_DISPLAY); put8(w, 0); put16(w, count); put32(w, size);
    for (i = 0; i < n; i++) {
        put8(w, body[i]);
    }
    finish(w);
}

static void test_display(void)
{
    static blob_t w;
    static const uint8_t flags[4][4] = {{0, 0, 0, 0}, {1, 0, 0, 0}, {2, 0, 0, 0}, {3, 0, 0, 0}};
    static const uint8_t bad[5][4] = {{4, 0, 0, 0}, {0x80, 0, 0, 0}, {1, 1, 0, 0}, {0, 0, 1, 0},
                                      {0, 0, 0, 0x40}};
    static const uint8_t two[8] = {1, 0, 0, 0, 1, 0, 0, 0};
    sr_scene_t s;
    uint32_t i;
    int err;
    build(&w);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0 && (s.flags & (SR_SCENE_ADAPTIVE | SR_SCENE_PROGRESSIVE)) == 0,
          "without DISPLAY: neither flag (%d, flags 0x%x)", err, s.flags);
    for (i = 0; i < 4u; i++) {
        display_blob(&w, 1, SR_DISPLAY_SIZE, flags[i], 4);
        err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
        CHECK(err == 0, "DISPLAY flags %u load: %d", (unsigned)i, err);
        CHECK(!(s.flags & SR_SCENE_ADAPTIVE) == !(i & 1u) &&
              !(s.flags & SR_SCENE_PROGRESSIVE) == !(i & 2u) && (s.flags & SR_SCENE_SHADOWS),
              "DISPLAY flags %u give scene flags 0x%x", (unsigned)i, s.flags);
    }
    for (i = 0; i < 5u; i++) {
        display_blob(&w, 1, SR_DISPLAY_SIZE, bad[i], 4);
        err = load(&w);
        CHECK(err == SR_EBLOB_RESERVED, "DISPLAY %02x %02x %02x %02x: %d", bad[i][0], bad[i][1],
              bad[i][2], bad[i][3], err);
    }
    display_blob(&w, 0, 0, NULL, 0);
    CHECK(load(&w) == SR_EBLOB_COUNT, "DISPLAY of count 0: %d", load(&w));
    display_blob(&w, 2, 8, two, 8);
    CHECK(load(&w) == SR_EBLOB_COUNT, "DISPLAY of count 2: %d", load(&w));
    display_blob(&w, 1, 8, two, 8);
    CHECK(load(&w) == SR_EBLOB_SIZE, "DISPLAY of 8 bytes: %d", load(&w));
    display_blob(&w, 1, 3, two, 3);
    CHECK(load(&w) == SR_EBLOB_SIZE, "DISPLAY of 3 bytes: %d", load(&w));
    display_blob(&w, 1, SR_DISPLAY_SIZE, flags[1], 4);
    put8(&w, SR_TAG_DISPLAY); put8(&w, 0); put16(&w, 1); put32(&w, SR_DISPLAY_SIZE);
    put32(&w, 0);
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_DUPLICATE, "two DISPLAY sections: %d", load(&w));
}

/* ------------------------------------------------------------ version 3 */

/* A mesh appended to the reference blob: a quad of two faces in z = 0
 * (grid base (-1, -1, 0), shift 6: 1000 grid steps = 0.977), a root
 * and two leaves; with smooth, every vertex normal +z. Offsets in
 * MESHDATA: vertices 0, faces 24, normals 36, nodes 60 (108 bytes). The
 * MESH record starts at mesh_rec, MESHDATA's body at mesh_data. */
static uint32_t mesh_rec, mesh_data;
static void mesh_blob(blob_t *w, int smooth)
{
    static const uint16_t q[4][3] = {{0, 0, 0}, {1000, 0, 0}, {1000, 1000, 0}, {0, 1000, 0}};
    static const uint16_t f[2][3] = {{0, 1, 2}, {0, 2, 3}};
    uint32_t i, k;
    build(w);
    put8(w, SR_TAG_MESH); put8(w, 0); put16(w, 1); put32(w, 48);
    mesh_rec = w->n;
    putv(w, -ONE, -ONE, 0);
    put16(w, 0); put16(w, smooth ? 4u : 2u); /* material 0; double-sided or smooth */
    put8(w, 6); put8(w, 0); put8(w, 0); put8(w, 0);
    put32(w, 4); put32(w, 2); put32(w, 3);
    put32(w, 0); put32(w, 24); put32(w, smooth ? 36u : 0u); put32(w, 60);
    put8(w, SR_TAG_MESHDATA); put8(w, 0); put16(w, 0); put32(w, 108);
    mesh_data = w->n;
    for (i = 0; i < 4; i++) {
        for (k = 0; k < 3; k++) {
            put16(w, q[i][k]);
        }
    }
    for (i = 0; i < 2; i++) {
        for (k = 0; k < 3; k++) {
            put16(w, f[i][k]);
        }
    }
    for (i = 0; i < 4; i++) {
        put16(w, 0); put16(w, 0); put16(w, 32767);
    }
    /* root: both leaves' box, second child node 2, split on x */
    put16(w, 0); put16(w, 0); put16(w, 0); put16(w, 1000); put16(w, 1000); put16(w, 0); put32(w, 2u);
    put16(w, 0); put16(w, 0); put16(w, 0); put16(w, 1000); put16(w, 1000); put16(w, 0);
    put32(w, 0u | (1u << 24));
    put16(w, 0); put16(w, 0); put16(w, 0); put16(w, 1000); put16(w, 1000); put16(w, 0);
    put32(w, 1u | (1u << 24));
    finish(w);
}

/* Mutate mesh field at off (a byte offset from the blob's start) to the
 * 32-bit value v (or 16-bit with bytes 2), fix the CRC, expect err. */
static void expect_mesh(int smooth, uint32_t off, uint32_t v, int bytes, int err, const char *what)
{
    static blob_t w;
    int got;
    mesh_blob(&w, smooth);
    if (bytes == 4) {
        set32(w.b + off, v);
    } else if (bytes == 2) {
        w.b[off] = (uint8_t)v;
        w.b[off + 1] = (uint8_t)(v >> 8);
    } else {
        w.b[off] = (uint8_t)v;
    }
    finish(&w);
    got = load(&w);
    CHECK(got == err, "%s: %d, want %d", what, got, err);
}

/* The reference blob and a chain tree of `inner` inner nodes
 * (blob_builder.h, mesh_chain). */
static void chain_blob2(blob_t *w, uint32_t inner, int second)
{
    build(w);
    mesh_chain(w, inner, second, 1);
    finish(w);
}
static void chain_blob(blob_t *w, uint32_t inner)
{
    chain_blob2(w, inner, 0);
}

static void test_meshes(void)
{
    static blob_t w;
    sr_scene_t s;
    int err;
    sr_ray_t r;
    sr_fx_t t;
    sr_surf_t sf;
    sr_vec3_t p, gn, sn;
    mesh_blob(&w, 0);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0, "a mesh loads: %d", err);
    CHECK(s.n_meshes == 1 && s.n_meshes_drawn == 1 && s.meshes[0].n_faces == 2 &&
          s.meshes[0].n_nodes == 3 && s.meshes[0].shift == 6 &&
          s.meshes[0].flags == SR_MESH_DOUBLE_SIDED && s.meshes[0].normals == NULL,
          "its record read");
    CHECK(s.meshes[0].verts == w.b + mesh_data && s.meshes[0].nodes == w.b + mesh_data + 60,
          "its arrays are read in place");
    /* the ball holds the quad's corners (-1, -1) .. (-0.0234, -0.0234) */
    {
        const sr_mesh_t *o = &s.meshes[0];
        double cx = o->bound_center.x / 65536.0, cy = o->bound_center.y / 65536.0;
        double rr = o->bound_radius / 65536.0, c[2] = {-1.0, -1.0 + 64000 / 65536.0};
        int i, j;
        for (i = 0; i < 2; i++) {
            for (j = 0; j < 2; j++) {
                double dx = c[i] - cx, dy = c[j] - cy;
                CHECK(dx * dx + dy * dy <= rr * rr, "ball holds corner %d %d", i, j);
            }
        }
        CHECK(rr < 0.75, "ball not much larger than the quad: %g", rr);
    }
    /* a ray down -z through (-0.5, -0.5) meets face 0 or 1 at t = 5 */
    r.o.x = -ONE / 2; r.o.y = -ONE / 4; r.o.z = 5 * ONE;
    r.d.x = 0; r.d.y = 0; r.d.z = -U1;
    sf.part = 0;
    t = sr_geom_hit_mesh(&s, &s.meshes[0], &r, SR_T_INF, &sf);
    CHECK(t >= 5 * ONE - 2 && t <= 5 * ONE + 2, "the quad is hit at t = 5: %d", t);
    CHECK(sf.index == 1 && sf.part == 0, "face 1 (above the diagonal x = y): %u", sf.index);
    CHECK(sr_geom_occludes_mesh(&s, &s.meshes[0], &r, 6 * ONE) &&
          !sr_geom_occludes_mesh(&s, &s.meshes[0], &r, 4 * ONE), "the quad occludes before t 6");
    sr_geom_at(&p, &r, t);
    sr_mesh_normal_of(&s.meshes[0], 1, &gn);
    sr_mesh_shading(&s.meshes[0], 1, &p, &gn, &sn);
    CHECK(gn.x == 0 && gn.y == 0 && gn.z == U1 && sn.z == U1, "flat: the face's +z normal");
    r.o.x = ONE / 8; /* beyond x = -0.0234 */
    CHECK(sr_geom_hit_mesh(&s, &s.meshes[0], &r, SR_T_INF, &sf) < 0, "a ray past the quad misses");

    mesh_blob(&w, 1);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0 && s.meshes[0].flags == SR_MESH_SMOOTH &&
          s.meshes[0].normals == w.b + mesh_data + 36, "a smooth one-sided mesh loads: %d", err);
    r.o.x = -ONE / 2;
    CHECK(sr_geom_hit_mesh(&s, &s.meshes[0], &r, SR_T_INF, &sf) >= 0, "hit from the front (+z)");
    sr_mesh_normal_of(&s.meshes[0], 1, &gn);
    sr_mesh_shading(&s.meshes[0], 1, &p, &gn, &sn);
    CHECK(sn.z > U1 - 64 && sn.x == 0 && sn.y == 0, "smooth: the vertices' +z: %d", sn.z);
    r.o.z = -5 * ONE;
    r.d.z = U1;
    CHECK(sr_geom_hit_mesh(&s, &s.meshes[0], &r, SR_T_INF, &sf) < 0, "one-sided: not from behind");

    /* every malformed form */
    expect_mesh(0, mesh_rec + 12, 1, 2, SR_EBLOB_INDEX, "material 1 of 1");
    expect_mesh(0, mesh_rec + 14, 3, 2, SR_EBLOB_RESERVED, "the csg operand flag");
    expect_mesh(0, mesh_rec + 14, 10, 2, SR_EBLOB_RESERVED, "flag bit 3");
    expect_mesh(0, mesh_rec + 17, 1, 1, SR_EBLOB_RESERVED, "reserved byte 17");
    expect_mesh(0, mesh_rec + 16, 16, 1, SR_EBLOB_RANGE, "shift 16");
    expect_mesh(0, mesh_rec + 16, 15, 1, SR_EBLOB_RANGE, "shift 15");
    expect_mesh(0, mesh_rec + 0, (uint32_t)(63 * ONE + ONE / 2), 4, SR_EBLOB_RANGE, "base 63.5: a vertex past 64");
    expect_mesh(0, mesh_rec + 16, 9, 1, SR_EBLOB_RANGE, "shift 9: the grid past 256");
    expect_mesh(0, mesh_rec + 4, (uint32_t)(-65 * ONE), 4, SR_EBLOB_RANGE, "base -65");
    expect_mesh(0, mesh_rec + 20, 2, 4, SR_EBLOB_RANGE, "2 vertices");
    expect_mesh(0, mesh_rec + 20, 65536, 4, SR_EBLOB_RANGE, "65536 vertices");
    expect_mesh(0, mesh_rec + 24, 0, 4, SR_EBLOB_RANGE, "no faces");
    expect_mesh(0, mesh_rec + 28, 0, 4, SR_EBLOB_RANGE, "no nodes");
    expect_mesh(0, mesh_rec + 28, 1u << 24, 4, SR_EBLOB_RANGE, "2^24 nodes");
    expect_mesh(0, mesh_rec + 20, 19, 4, SR_EBLOB_MESH, "19 vertices: past the end");
    expect_mesh(0, mesh_rec + 32, 2, 4, SR_EBLOB_MESH, "vertices at an odd offset");
    expect_mesh(0, mesh_rec + 36, 100, 4, SR_EBLOB_MESH, "faces past the end");
    expect_mesh(0, mesh_rec + 36, 0xFFFFFFFCu, 4, SR_EBLOB_MESH, "faces at 2^32 - 4");
    expect_mesh(0, mesh_rec + 44, 64, 4, SR_EBLOB_MESH, "nodes past the end");
    expect_mesh(0, mesh_rec + 40, 36, 4, SR_EBLOB_MESH, "normals without smooth");
    expect_mesh(1, mesh_rec + 40, 88, 4, SR_EBLOB_MESH, "normals past the end");
    expect_mesh(0, mesh_rec + 24, 3, 4, SR_EBLOB_MESH, "3 faces: leaves cover 2");
    expect_mesh(0, mesh_rec + 28, 4, 4, SR_EBLOB_MESH, "4 nodes: the walk visits 3");
    expect_mesh(0, mesh_data + 24 + 4, 4, 2, SR_EBLOB_MESH, "a vertex index of 4 of 4");
    expect_mesh(0, mesh_data + 60 + 12, 1u, 4, SR_EBLOB_MESH, "second child = first (shared)");
    expect_mesh(0, mesh_data + 60 + 12, 3u, 4, SR_EBLOB_MESH, "second child past the end");
    expect_mesh(0, mesh_data + 60 + 12, 2u | (3u << 28), 4, SR_EBLOB_MESH, "axis 3");
    expect_mesh(0, mesh_data + 60 + 12, 2u | (1u << 30), 4, SR_EBLOB_MESH, "reserved node bit");
    expect_mesh(0, mesh_data + 76 + 12, 1u | (1u << 24), 4, SR_EBLOB_MESH, "leaves out of order");
    expect_mesh(0, mesh_data + 76 + 12, 0u | (2u << 24), 4, SR_EBLOB_MESH, "leaf past the faces");
    expect_mesh(0, mesh_data + 92 + 12, 0u, 4, SR_EBLOB_MESH, "an inner node without children");
    expect_mesh(0, mesh_data - 4, 107, 4, SR_EBLOB_SIZE, "MESHDATA of 107 bytes");
    expect_mesh(0, mesh_data - 6, 1, 2, SR_EBLOB_SIZE, "MESHDATA count 1");
    /* without MESHDATA */
    mesh_blob(&w, 0);
    w.n = mesh_data - 8;
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_MISSING, "MESH without MESHDATA: %d", load(&w));
    /* a version-2 loader's answer is SR_EBLOB_VERSION for any version 3 blob;
     * this one reads both */
    mesh_blob(&w, 0);
    w.b[4] = 2;
    finish(&w);
    CHECK(load(&w) == 0, "version 2 still loads (a mesh in it too: harmless)");
    /* the traversal stack: SR_MESH_STACK inner nodes on a path load, one more does not */
    chain_blob(&w, SR_MESH_STACK);
    err = load(&w);
    CHECK(err == 0, "a tree %d inner nodes deep loads: %d", SR_MESH_STACK, err);
    chain_blob(&w, SR_MESH_STACK + 1);
    err = load(&w);
    CHECK(err == SR_EBLOB_MESH, "a tree %d deep is refused: %d", SR_MESH_STACK + 1, err);
    /* the same depth down the second children: a ray walking them first
     * pushes as many entries */
    chain_blob2(&w, SR_MESH_STACK, 1);
    err = load(&w);
    CHECK(err == 0, "%d inner nodes down second children load: %d", SR_MESH_STACK, err);
    chain_blob2(&w, SR_MESH_STACK + 1, 1);
    err = load(&w);
    CHECK(err == SR_EBLOB_MESH, "%d down second children are refused: %d", SR_MESH_STACK + 1,
          err);
}

/* A bias below SR_BIAS_MIN (a hand-made blob's) is raised to it. */
static void test_bias_floor(void)
{
    static blob_t w;
    sr_scene_t s;
    int err;
    build(&w);
    set32(w.b + OFF_RENDER + 12, 1u);
    finish(&w);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0 && s.bias == SR_BIAS_MIN, "bias 1 raised to SR_BIAS_MIN: %d, %d", err,
          (int)s.bias);
    build(&w);
    set32(w.b + OFF_RENDER + 12, SR_BIAS_MIN + 1u);
    finish(&w);
    err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
    CHECK(err == 0 && s.bias == SR_BIAS_MIN + 1, "a bias above the floor is kept");
}

static void test_camera_degenerate(void)
{
    sr_camera_t cam;
    sr_vec3_t pos = {0, 0, 5 * ONE}, at = {0, 0, 0}, up = {0, U1, 0}, upz = {0, 0, U1};
    CHECK(sr_camera_look_at(&cam, &pos, &at, &up, 1 << 28) == 0, "look_at ok");
    CHECK(cam.f.z < -(U1 - 8) && cam.r.x > U1 - 8 && cam.u.y > U1 - 8, "basis");
    CHECK(sr_camera_check(&cam) == 0, "check ok");
    CHECK(sr_camera_look_at(&cam, &pos, &pos, &up, 1 << 28) == SR_EBLOB_CAMERA, "at target");
    CHECK(sr_camera_look_at(&cam, &pos, &at, &upz, 1 << 28) == SR_EBLOB_CAMERA, "up parallel");
    cam.u.y = -cam.u.y;
    CHECK(sr_camera_check(&cam) == SR_EBLOB_CAMERA, "left-handed basis");
}

/* The triangle (x, y, z), (x + e, y, z), (x, y + e, z): n = +z, bound
 * centred at its centroid with radius e (the far vertex is 0.75 e away). */
static void rec_triangle_at(blob_t *w, int32_t x, int32_t y, int32_t z, int32_t e)
{
    putv(w, x, y, z); putv(w, x + e, y, z); putv(w, x, y + e, z);
    putv(w, 0, 0, U1); puti(w, z);
    putv(w, 0, e, 0); putv(w, -e, -e, 0); putv(w, e, 0, 0);
    putv(w, x + e / 3, y + e / 3, z); puti(w, e);
    put16(w, 0); put8(w, 0); put8(w, 0);
}

/* The loader's triangle clusters (sr_scene.c): runs of consecutive drawn
 * triangles that cover them all in order, at most SR_MAX_CLUSTERS, each
 * ball holding every member's bound with the 1/4 margin sr_render.c's
 * argument needs; and clumps of small triangles far apart get clusters of
 * their own. Random scenes of 1..SR_MAX_TRIANGLES triangles in clumps. */
static void test_clusters(void)
{
    static blob_t w;
    uint32_t seed = 12345u, k;
    int grouped = 0;
    for (k = 0; k < 200; k++) {
        sr_scene_t s;
        uint16_t n = (uint16_t)(1u + (k * 37u) % SR_MAX_TRIANGLES), i, c, next = 0;
        int32_t cx = 0, cy = 0, cz = 0;
        int err, ok = 1;
        w.n = 0;
        header(&w);
        section(&w, 1, 1); rec_render(&w);
        section(&w, 2, 1); rec_camera(&w);
        section(&w, 4, 1); rec_light(&w);
        section(&w, 5, 1); rec_material(&w);
        section(&w, T_TRI, n);
        for (i = 0; i < n; i++) {
            if (i % (1u + k % 9u) == 0) { /* a new clump somewhere in +-48 */
                seed = seed * 1103515245u + 12345u; cx = (int32_t)((seed >> 8) % 96u) * ONE - 48 * ONE;
                seed = seed * 1103515245u + 12345u; cy = (int32_t)((seed >> 8) % 96u) * ONE - 48 * ONE;
                seed = seed * 1103515245u + 12345u; cz = (int32_t)((seed >> 8) % 96u) * ONE - 48 * ONE;
            }
            seed = seed * 1103515245u + 12345u;
            rec_triangle_at(&w, cx + (int32_t)(seed >> 16) % ONE, cy + (int32_t)(i % 3u) * (ONE / 4), cz,
                            ONE / 8 + (int32_t)((seed >> 4) % (uint32_t)ONE));
        }
        finish(&w);
        err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
        CHECK(err == 0, "clusters %u: load %d (%s)", (unsigned)k, err, sr_scene_strerror(err));
        if (err != 0) {
            continue;
        }
        CHECK(s.n_clusters >= 1 && s.n_clusters <= SR_MAX_CLUSTERS && s.n_clusters <= n,
              "clusters %u: %u clusters for %u triangles", (unsigned)k, s.n_clusters, n);
        for (c = 0; c < s.n_clusters; c++) {
            const sr_cluster_t *cl = &s.clusters[c];
            ok &= cl->first == next && cl->end > cl->first && cl->end <= n;
            next = cl->end;
            grouped += cl->end - cl->first > 1;
            for (i = cl->first; ok && i < cl->end && cl->end - cl->first > 1; i++) {
                const sr_triangle_t *t = &s.triangles[i];
                int64_t dx = (int64_t)t->bound_center.x - cl->center.x;
                int64_t dy = (int64_t)t->bound_center.y - cl->center.y;
                int64_t dz = (int64_t)t->bound_center.z - cl->center.z;
                int64_t room = (int64_t)cl->radius - t->bound_radius - ONE / 4;
                ok &= room >= 0 && dx * dx + dy * dy + dz * dz <= room * room;
            }
        }
        CHECK(ok && next == n, "clusters %u: runs do not cover 0..%u in order with room", (unsigned)k, n);
    }
    CHECK(grouped > 200, "only %d clusters of two or more", grouped);
}

/* spec_zero: the loader's bound below which a material's highlight power
 * is 0 (shade() then skips the power). Every x under it gives 0, and one
 * step of 2^-8 above it does not (it is the tightest such bound). */
static void test_spec_zero(void)
{
    static const uint16_t es[] = {1, 2, 3, 4, 5, 7, 8, 9, 16, 20, 32, 33, 64, 96, 100,
                                  200, 255, 256, 500, 1000, 1023, 1024};
    static blob_t w;
    sr_scene_t s;
    size_t i;
    for (i = 0; i < sizeof es / sizeof es[0]; i++) {
        uint32_t sz;
        int err;
        build(&w);
        set32(w.b + off_mat + 28, (uint32_t)(ONE / 2)); /* ks */
        set32(w.b + off_mat + 40, es[i]);                /* shininess, flags 0 */
        finish(&w);
        err = sr_scene_load(&s, w.b, w.n, arena, sizeof arena);
        CHECK(err == 0, "shininess %u loads: %d", (unsigned)es[i], err);
        if (err != 0) {
            continue;
        }
        sz = s.materials[0].spec_zero;
        CHECK(sz == 0 || sr_pow_unit((sr_unit_t)(sz << 22) - 1, es[i]) == 0,
              "shininess %u: below spec_zero %u the power is 0", (unsigned)es[i], (unsigned)sz);
        CHECK(sr_pow_unit((sr_unit_t)((sz + 1u) << 22), es[i]) != 0,
              "shininess %u: spec_zero %u is the tightest", (unsigned)es[i], (unsigned)sz);
        CHECK(es[i] < 8 || sz > 0, "shininess %u: a bound at all", (unsigned)es[i]);
    }
    build(&w); /* ks 0: no highlight, no bound */
    set32(w.b + off_mat + 40, 64u);
    finish(&w);
    CHECK(sr_scene_load(&s, w.b, w.n, arena, sizeof arena) == 0 && s.materials[0].spec_zero == 0,
          "ks 0: spec_zero 0");
}

int main(void)
{
    test_good();
    test_args();
    test_header();
    test_truncated();
    test_bitflips();
    test_counts();
    test_fields();
    test_camera_degenerate();
    test_solids_and_csg_load();
    test_csg_structure();
    test_box_fields();
    test_cylinder_fields();
    test_optional_tags();
    test_origin_and_checker();
    test_display();
    test_bias_floor();
    test_meshes();
    test_clusters();
    test_spec_zero();
    return sr_test_done("test_scene_load");
}
