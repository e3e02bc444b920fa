/*
 * blob_builder.h - a tiny writer of scene blobs in exactly the format of
 * firmware/core/SCENE_BLOB.md (version 3), for the C tests
 * (test_scene_load.c, knob_probe.c). Header-only: every function is static.
 */
#ifndef BLOB_BUILDER_H
#define BLOB_BUILDER_H

#include <stdint.h>
#include "sr_scene.h"
#include "sr_crc.h"

typedef struct {
    uint8_t b[65536 + 16];
    uint32_t n;
} blob_t;

static void put8(blob_t *w, uint32_t v) { w->b[w->n++] = (uint8_t)v; }
static void put16(blob_t *w, uint32_t v) { put8(w, v & 255u); put8(w, v >> 8); }
static void put32(blob_t *w, uint32_t v) { put16(w, v & 0xFFFFu); put16(w, v >> 16); }
static void puti(blob_t *w, int32_t v) { put32(w, (uint32_t)v); }
static void putv(blob_t *w, int32_t x, int32_t y, int32_t z) { puti(w, x); puti(w, y); puti(w, z); }
static void set32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}
/* Record size of each tag, from the core's table (sr_kinds.h). */
static uint32_t rec_size_of(uint8_t tag)
{
    switch (tag) {
#define X_SEC(NAME, tag_, size, max) case tag_: return size;
    SR_SECTIONS(X_SEC)
#undef X_SEC
#define X_OBJ(NAME, name, plural, tag_, size, ...) case tag_: return size;
    SR_OBJECT_KINDS(X_OBJ)
#undef X_OBJ
    default: return 0;
    }
}
/* A section header for count records of tag. */
static void section(blob_t *w, uint8_t tag, uint16_t count)
{
    put8(w, tag); put8(w, 0); put16(w, count); put32(w, count * rec_size_of(tag));
}
#define ONE 65536
#define U1 (1 << 30)

static void rec_render(blob_t *w) { put16(w, 64); put16(w, 48); put8(w, 1); put8(w, 1); put8(w, 0); put8(w, 1); puti(w, ONE / 10); puti(w, ONE / 100); }
static void rec_camera(blob_t *w)
{
    putv(w, 0, 0, 5 * ONE); putv(w, 0, 0, 0); putv(w, 0, U1, 0);
    putv(w, 0, 0, -U1); putv(w, U1, 0, 0); putv(w, 0, U1, 0); puti(w, 1 << 28);
}
static void rec_material(blob_t *w)
{
    putv(w, ONE / 2, ONE / 2, ONE / 2); putv(w, 0, 0, 0);
    puti(w, ONE); puti(w, 0); puti(w, 0); puti(w, ONE); put16(w, 32); put8(w, 0); put8(w, 0);
    puti(w, 0); puti(w, ONE + ONE / 2); /* kt 0, ior 1.5 */
}
static void rec_sphere(blob_t *w) { putv(w, 0, 0, 0); puti(w, ONE); put16(w, 0); put16(w, 0); }
static void rec_plane(blob_t *w) { putv(w, 0, U1, 0); puti(w, -ONE); put16(w, 0); put16(w, 0); }
static void rec_light(blob_t *w) { putv(w, 2 * ONE, 3 * ONE, 4 * ONE); putv(w, ONE, ONE, ONE); }
static void rec_triangle(blob_t *w)
{
    /* v0 (0,0,0) v1 (1,0,0) v2 (0,1,0): n = +z, k = 0 */
    putv(w, 0, 0, 0); putv(w, ONE, 0, 0); putv(w, 0, ONE, 0);
    putv(w, 0, 0, U1); puti(w, 0);
    putv(w, 0, ONE, 0);             /* n x (v1 - v0) = z x x = y */
    putv(w, -ONE, -ONE, 0);         /* n x (v2 - v1) = z x (-1,1,0) = (-1,-1,0) */
    putv(w, ONE, 0, 0);             /* n x (v0 - v2) = z x (0,-1,0) = (1,0,0) */
    putv(w, ONE / 3, ONE / 3, 0); puti(w, ONE);
    put16(w, 0); put8(w, 1); put8(w, 0);
}

/* Records with every field given (static inline: a program that includes
 * this header need not use them). Vectors are Q16.16 unless named u (Q2.30
 * unit). flags: SR_OBJ_OPERAND for a csg operand. */
static inline void rec_sphere_at(blob_t *w, int32_t x, int32_t y, int32_t z, int32_t r,
                                 uint16_t mat, uint16_t flags)
{
    putv(w, x, y, z); puti(w, r); put16(w, mat); put16(w, flags);
}
/* the plane n.p = k (as a csg operand the half-space n.p <= k) */
static inline void rec_plane_at(blob_t *w, int32_t ux, int32_t uy, int32_t uz, int32_t k,
                                uint16_t mat, uint16_t flags)
{
    putv(w, ux, uy, uz); puti(w, k); put16(w, mat); put16(w, flags);
}
/* a box with the world axes, centre c, half sizes h and bounding radius br */
static inline void rec_box_at(blob_t *w, int32_t cx, int32_t cy, int32_t cz, int32_t hx,
                              int32_t hy, int32_t hz, int32_t br, uint16_t mat, uint16_t flags)
{
    putv(w, cx, cy, cz);
    putv(w, U1, 0, 0); putv(w, 0, U1, 0); putv(w, 0, 0, U1);
    putv(w, hx, hy, hz); puti(w, br); put16(w, mat); put16(w, flags);
}
/* a cylinder from a along the unit axis u for length h, radius r, with its
 * bounding sphere (bc, br) */
static inline void rec_cylinder_at(blob_t *w, const int32_t a[3], const int32_t u[3], int32_t h,
                                   int32_t r, const int32_t bc[3], int32_t br, uint16_t mat,
                                   uint16_t flags)
{
    putv(w, a[0], a[1], a[2]); putv(w, u[0], u[1], u[2]); puti(w, h); puti(w, r);
    putv(w, bc[0], bc[1], bc[2]); puti(w, br); put16(w, mat); put16(w, flags);
}
/* a csg node a op b; operands by section tag and index; bound radius 0: unbounded */
static inline void rec_csg(blob_t *w, uint8_t op, uint8_t a_tag, uint16_t a, uint8_t b_tag,
                           uint16_t b, int32_t br)
{
    put8(w, op); put8(w, 0); put8(w, a_tag); put8(w, b_tag); put16(w, a); put16(w, b);
    putv(w, 0, 0, 0); puti(w, br);
}

/* MESH and MESHDATA sections: n_meshes records sharing one mesh whose
 * tree is a chain of `inner` inner nodes (each one's first child the next,
 * or with second != 0 each one's second child the next, its first a
 * leaf), the other children leaves: inner + 1 leaves of one face each, all
 * the same triangle (0,0,0) (1,0,0) (0,1,0) on the unit grid. */
static inline void mesh_chain(blob_t *w, uint32_t inner, int second, uint16_t n_meshes)
{
    uint32_t nodes = 2u * inner + 1u, faces = inner + 1u, i, data;
    /* vertices at 0 (18 bytes, to 20), faces at 20, nodes after them */
    data = 20u + ((6u * faces + 3u) & ~3u);
    put8(w, SR_TAG_MESH); put8(w, 0); put16(w, n_meshes); put32(w, 48u * n_meshes);
    for (i = 0; i < n_meshes; i++) {
        putv(w, 0, 0, 0);
        put16(w, 0); put16(w, 2u); /* material 0, double-sided */
        put8(w, 0); put8(w, 0); put8(w, 0); put8(w, 0);
        put32(w, 3); put32(w, faces); put32(w, nodes);
        put32(w, 0); put32(w, 20); put32(w, 0); put32(w, data);
    }
    put8(w, SR_TAG_MESHDATA); put8(w, 0); put16(w, 0); put32(w, data + 16u * nodes);
    put16(w, 0); put16(w, 0); put16(w, 0); put16(w, 1); put16(w, 0); put16(w, 0);
    put16(w, 0); put16(w, 1); put16(w, 0); put16(w, 0); /* + 2 bytes of padding */
    for (i = 0; i < faces; i++) {
        put16(w, 0); put16(w, 1); put16(w, 2);
    }
    for (i = 20u + 6u * faces; i < data; i++) {
        put8(w, 0);
    }
    /* preorder. A chain of first children: inner nodes 0..inner-1, the
     * deepest leaf, then the second children from the deepest inner node
     * up (node inner + 1 + j is the second child of inner node inner - 1 -
     * j). Of second children: inner node j at 2j, its first child (a leaf,
     * face j) at 2j + 1, its second child at 2j + 2; the last leaf (face
     * inner) at 2 inner. */
    for (i = 0; i < nodes; i++) {
        uint32_t word;
        if (second) {
            word = i % 2u == 0 && i < 2u * inner ? i + 2u : (i / 2u) | (1u << 24);
        } else if (i < inner) {
            word = 2u * inner - i;
        } else {
            word = (i - inner) | (1u << 24);
        }
        put16(w, 0); put16(w, 0); put16(w, 0); put16(w, 1); put16(w, 1); put16(w, 0);
        put32(w, word);
    }
}

/* The 16-byte header of the blob version this core reads (CRC and length
 * are filled in by finish). */
static void header(blob_t *w)
{
    put8(w, 'S'); put8(w, 'R'); put8(w, 'A'); put8(w, 'Y'); put16(w, SR_BLOB_VERSION); put16(w, 0);
    put32(w, 0); put32(w, 0);
}

static void finish(blob_t *w)
{
    set32(w->b + 8, w->n);
    set32(w->b + 12, sr_crc32(0, w->b + 16, w->n - 16));
}

#endif
