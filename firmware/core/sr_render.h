/*
 * sr_render.h - the scanline renderer.
 *
 * sr_render_begin() prepares a frame (camera basis, per-frame constants);
 * sr_render_line_rgb888() or sr_render_line_rgb565() then renders any row
 * y, in any order, into a caller's buffer. There is no frame buffer; the
 * context below is all the RAM the renderer uses besides the scene and the
 * line buffer (and its stack). The image follows docs/render-spec.md; its
 * section "Readings this implementation chose" lists where the text left
 * a choice.
 */
#ifndef SR_RENDER_H
#define SR_RENDER_H

#include <stdint.h>
#include "sr_config.h"
#include "sr_fx.h"
#include "sr_scene.h"

enum sr_render_error {
    SR_ERENDER_NULL = -40,   /* NULL scene, context or buffer */
    SR_ERENDER_SIZE = -41,   /* width/height 0 or > SR_MAX_SIZE */
    SR_ERENDER_LINE = -42,   /* y >= height */
    SR_ERENDER_CAMERA = -43, /* camera at its target, up parallel to view */
    SR_ERENDER_FOV = -44,    /* field of view x aspect out of range */
    SR_ERENDER_SAMPLES = -45, /* samples not 1, 4, 9 or 16 */
    SR_ERENDER_ADAPTIVE = -46 /* adaptive sampling's corner buffer too small */
};

/* Adaptive sampling (docs/adaptive.md): samples every 4th pixel of every
 * 4th row, refined to every 2nd where a block's corners disagree, kept in
 * a caller's buffer of at least SR_ADAPTIVE_BYTES(width): three sample
 * rows (every even pixel of an even row), the least that renders rows top
 * to bottom tracing each sample once. A larger buffer holds more sample
 * rows (each costs SR_ADAPTIVE_ROW_BYTES(width)), so that other row orders
 * (progressive passes) trace fewer samples again. SR_ADAPTIVE_CONTRAST is
 * the largest spread of a channel (8-bit steps) between samples that are
 * blended. */
/* One sample: its 8-bit colour and the signature of what its rays met
 * (objects, surface parts, checker squares, lights seen). */
typedef struct {
    uint32_t sig;
    uint16_t depth;           /* with SR_SAMPLE_DEPTH: the primary hit's t >> 8 */
    uint8_t rgb[3];
    uint8_t flags;            /* bit 0: traced; on a band's middle row, about
                                 the block whose left column this is: bit 1
                                 known, bit 2 its corners agree, bit 3 its
                                 left edge's do (sr_render.c); bit 4
                                 (SR_SAMPLE_DEPTH): the primary ray met a
                                 smooth mesh, depth holds where */
} sr_corner_t;
/* Samples of a row w wide: every even pixel and the last. */
#define SR_ADAPTIVE_COLUMNS(w) ((uint32_t)(w) / 2u + 1u)
#define SR_ADAPTIVE_ROW_BYTES(w) (SR_ADAPTIVE_COLUMNS(w) * (uint32_t)sizeof(sr_corner_t) + 2u)
#define SR_ADAPTIVE_BYTES(w) (3u * SR_ADAPTIVE_ROW_BYTES(w))
#define SR_SAMPLE_DEPTH 0x10u
/* Samples on one smooth mesh agree only when their depths differ by at
 * most 1/SR_ADAPTIVE_DEPTH of the nearer (a strand of the mesh in front
 * of another is an edge; its faces are not). */
#ifndef SR_ADAPTIVE_DEPTH
#define SR_ADAPTIVE_DEPTH 32
#endif
#ifndef SR_ADAPTIVE_CONTRAST
#define SR_ADAPTIVE_CONTRAST 48
#endif

/* Index into the per-line cull list (an index within one kind, or in the
 * triangles' run a cluster's code SR_CLUSTER_CODE + j followed by how many
 * of its triangles follow): a byte while every kind's limit allows it. */
#define SR_CLUSTER_CODE SR_MAX_TRIANGLES
#define SR_X_BIG(NAME, name, plural, tag, size, max, ...) || ((max) > 256)
#if !(0 SR_OBJECT_KINDS(SR_X_BIG)) && SR_MAX_TRIANGLES + SR_MAX_CLUSTERS <= 256
typedef uint8_t sr_obj_index_t;
#else
typedef uint16_t sr_obj_index_t;
#endif
#undef SR_X_BIG

typedef struct sr_render_s {
    const sr_scene_t *scene;
    uint16_t width, height;
    uint8_t culling;          /* 1: culling on (scanlines, clusters, shadow cones,
                                 plane sides) */
    uint8_t dither;           /* 1: ordered dither of RGB565 output */
    uint8_t n;                /* samples per pixel along each axis: 1..4 */
    uint8_t last_kind;        /* the last kind (sr_kinds.h order) with a drawn
                                 object; a ray's loops stop after it */
    int64_t tr[3];            /* t * r, Q18.46: primary-ray step (sr_render.c) */
    int64_t tu[3];            /* t * u, Q18.46 */
    int64_t hf[3];            /* H * f, Q18.46 */
    int32_t dir_shift;        /* right shift that brings a primary ray into int32 */
    /* objects the current line tests, a run of n_active[k] per kind (the
     * triangles' run with a code and a count before each cluster's) */
    sr_obj_index_t active[SR_MAX_OBJECTS + 2 * SR_MAX_CLUSTERS];
    uint16_t n_active[SR_KIND_END - 1];
    /* Shadow cones (sr_accel.c): for light l < cone_lights, entry
     * l * cone_stride + j is the j-th drawn bounded object in kind order
     * (for triangles: the j-th cluster): the unit vector from its ball to
     * the light and a cosine below which a shadow ray cannot meet it,
     * Q2.14 (INT16_MIN: test). With SR_CAMERA_CONES, a row to spare after the
     * lights' holds the camera's (cone_camera). */
    int16_t cone[SR_SHADOW_PAIRS][4];
    uint16_t cone_stride;
    uint8_t cone_lights;
    uint8_t cone_camera;      /* 1: row cone_lights is the camera's (its cones
                                 hold the primary rays that can meet an object) */
    /* Plane sides (sr_accel.c): bit i of plane_known[l] is set when
     * light l (of the first 8) lies clearly off plane i (of the first 16),
     * on the side n.p < k when bit i of plane_below[l] is set too. */
    uint16_t plane_known[8], plane_below[8];
    sr_fx_t cam_num[4];       /* k - c.n of the first 4 planes (c: the camera) */
    uint32_t rays;            /* rays cast since sr_render_begin */
    uint32_t tests;           /* ray-object tests since sr_render_begin */
    /* (last: the fields above keep their offsets) Shadow hints (sr_mesh.c): for light l of the first 8, the mesh leaf
     * whose face last blocked one of its shadow rays (the mesh's index
     * << 24 | the node), tried before the walk; ~0 for none. Speed only:
     * a ray is blocked or not whichever leaf is tried first. */
    uint32_t mesh_hint[8];
    /* Adaptive sampling (sr_render_set_adaptive): corner_slots rows of
     * SR_ADAPTIVE_COLUMNS(width) samples in the caller's buffer (then the
     * row each slot holds), and the signature sr_trace() builds for the
     * pixel being traced. */
    sr_corner_t *corner;      /* NULL: off */
    uint16_t corner_slots;
    uint16_t band_done;       /* the band (its top row) whose samples are all
                                 traced; 0xFFFF: none */
    uint8_t adaptive;         /* 1: on */
    uint8_t sig_on;           /* 1: sr_trace() builds sig (a corner's rays) */
    uint32_t sig;
    sr_fx_t sig_depth;        /* t of the first primary hit on a smooth mesh
                                 (-1: none), for SR_SAMPLE_DEPTH */
} sr_render_t;

/* Start a frame of width x height (1..SR_MAX_SIZE) for scene. Culling is on
 * (if SR_CULLING) after this call. Returns 0 or SR_ERENDER_*. */
int sr_render_begin(sr_render_t *rc, const sr_scene_t *scene, uint16_t width, uint16_t height);

/* Switch culling (on != 0) for the lines rendered next: per-scanline
 * object lists, shadow cones and plane sides (the image is the same). */
void sr_render_set_culling(sr_render_t *rc, int on);

/* Rays per pixel for the lines rendered next, in place of the scene's
 * `samples`: 1, 4, 9 or 16 (n x n sub-pixel points, the mean of their
 * clamped colours). Returns 0, SR_ERENDER_SAMPLES or SR_ERENDER_NULL (call
 * after sr_render_begin). */
int sr_render_set_samples(sr_render_t *rc, uint8_t samples);

/* Adaptive sampling (on != 0) for the lines rendered next, with buf
 * (bytes long, 4-byte aligned, at least SR_ADAPTIVE_BYTES(width)) holding
 * its corner rows for the rest of the frame; off by sr_render_begin. Rows
 * may still come in any order; each gives the same pixels in any order.
 * Returns 0, SR_ERENDER_NULL, or SR_ERENDER_ADAPTIVE when buf is too
 * small (adaptive then stays off). */
int sr_render_set_adaptive(sr_render_t *rc, int on, void *buf, uint32_t bytes);

/* Ordered (4x4 Bayer) dither of the RGB565 lines rendered next (on != 0),
 * in place of the scene's `dither`. RGB888 lines are never dithered. */
void sr_render_set_dither(sr_render_t *rc, int on);

/* Render row y (0 = top) into out: width pixels of 3 bytes R, G, B
 * (sr_render_line_rgb888) or width native uint16_t RGB565 values, red in
 * bits 15..11 (sr_render_line_rgb565). Returns 0 or SR_ERENDER_*. */
int sr_render_line_rgb888(sr_render_t *rc, uint16_t y, uint8_t *out);
int sr_render_line_rgb565(sr_render_t *rc, uint16_t y, uint16_t *out);

/* Linear Q16.16 channel to 8 bits per the Render spec, exactly:
 * floor(sqrt(clamp(c, 0, 1)) * 255 + 1/2). */
uint8_t sr_encode8(sr_fx_t c);

/* RGB565 from 8-bit channels per the Render spec: r5 = (r8*31+127)/255. */
uint16_t sr_rgb565(uint8_t r, uint8_t g, uint8_t b);

/* RGB565 with the spec's ordered dither at image pixel (x, y). */
uint16_t sr_rgb565_dither(uint8_t r, uint8_t g, uint8_t b, uint16_t x, uint16_t y);

#endif /* SR_RENDER_H */
