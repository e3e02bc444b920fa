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
#include "sr_test.h"

extern const uint8_t sr_demo_blob[];
extern const uint32_t sr_demo_blob_len;

static uint8_t arena[SR_SCENE_ARENA_MAX + 16];

#include "blob_builder.h"

/* The reference blob: header, RENDER, CAMERA, LIGHT, MATERIAL, SPHERE,
 * PLANE, TRIANGLE. Offsets of each record are kept for the mutations. */
enum { OFF_RENDER = 16 + 8 };
static uint32_t off_camera, off_light, off_mat, off_sphere, off_plane, off_tri, off_sphere_sec;

static void build(blob_t *w)
{
    w->n = 0;
    header(w);
    section(w, 1, 1); rec_render(w);
    section(w, 2, 1); off_camera = w->n; rec_camera(w);
    section(w, 4, 1); off_light = w->n; rec_light(w);
    section(w, 5, 1); off_mat = w->n; rec_material(w);
    off_sphere_sec = w->n;
    section(w, 6, 1); off_sphere = w->n; rec_sphere(w);
    section(w, 7, 1); off_plane = w->n; rec_plane(w);
    section(w, 8, 1); off_tri = w->n; rec_triangle(w);
    finish(w);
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
    CHECK(s.n_spheres == 1 && s.n_planes == 1 && s.n_triangles == 1 && s.n_lights == 1 &&
          s.n_materials == 1, "counts");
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
    w.b[4] = 3;
    CHECK(load(&w) == SR_EBLOB_VERSION, "version 3 (newer)");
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
            /* cut at a section boundary after CAMERA: a valid, smaller scene */
            if (len == 16 || len == off_camera - 8) {
                CHECK(err == SR_EBLOB_MISSING, "cut at %u: %d", len, err);
            } else if (len == off_light - 8 || len == off_mat - 8 || len == off_sphere_sec) {
                CHECK(err == 0, "cut at boundary %u: %d", len, err);
            } else if (len == off_plane - 8 || len == off_tri - 8) {
                CHECK(err == 0, "cut at boundary %u: %d", len, err);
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
    w.b[off_sphere_sec + 2] = 2;
    finish(&w);
    CHECK(load(&w) == SR_EBLOB_SIZE, "count != size");
    /* count and size changed, data missing: SECTION (spheres last) */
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
    section(&w, SR_TAG_COUNT, 0);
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
    return sr_test_done("test_scene_load");
}
