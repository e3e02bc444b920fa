/*
 * sr_scene.h - the scene as the renderer sees it, and the blob loader.
 *
 * All geometry is in scene space (SCENE_BLOB.md): Q16.16, |coordinate| <=
 * SR_COORD_MAX, unit vectors Q2.30. Colours are decoded (linear) Q16.16.
 * The loader fills an sr_scene_t whose object arrays live in a caller's
 * arena; nothing is allocated. The blob is referenced afterwards only by
 * meshes, whose arrays are read in place (a blob with a mesh must stay
 * where it is while its scene is drawn).
 */
#ifndef SR_SCENE_H
#define SR_SCENE_H

#include <stdint.h>
#include "sr_config.h"
#include "sr_fx.h"
#include "sr_kinds.h"

#define SR_BLOB_VERSION 3u      /* the major version this loader reads (and 2) */
#define SR_BLOB_TAG_OPTIONAL 0x80u /* a tag with this bit may be skipped */
/* The optional sections of version 2.1 (SCENE_BLOB.md): where the compiler
 * moved the scene from, and each material's checker phase. */
#define SR_TAG_ORIGIN 0x80u
#define SR_TAG_CHECKER 0x81u
/* Version 3.1's optional DISPLAY section: how the scene wants to be drawn
 * (flag bit 0 adaptive, bit 1 progressive; SR_SCENE_ADAPTIVE and
 * SR_SCENE_PROGRESSIVE once loaded). */
#define SR_TAG_DISPLAY 0x82u
#define SR_DISPLAY_SIZE 4u
#define SR_DISPLAY_ADAPTIVE 0x01u
#define SR_DISPLAY_PROGRESSIVE 0x02u
/* MESHDATA (version 3): the arrays MESH records point into; count 0, any
 * body size that is a multiple of 4 (SCENE_BLOB.md). */
#define SR_TAG_MESHDATA 13u
#define SR_ORIGIN_SIZE 24u
#define SR_CHECKER_SIZE 6u
#define SR_BLOB_HEADER_SIZE 16u
#define SR_COORD_MAX 64 /* scene-space bound on every finite coordinate */

enum sr_blob_error {
    SR_EBLOB_NULL = -1,        /* a NULL pointer argument */
    SR_EBLOB_SHORT = -2,       /* fewer bytes than a header */
    SR_EBLOB_MAGIC = -3,       /* magic is not "SRAY" */
    SR_EBLOB_VERSION = -4,     /* major version is not SR_BLOB_VERSION */
    SR_EBLOB_FLAGS = -5,       /* (version 1 only: header flags; unused) */
    SR_EBLOB_LENGTH = -6,      /* header length != bytes given */
    SR_EBLOB_CRC = -7,         /* CRC-32 mismatch */
    SR_EBLOB_SECTION = -8,     /* section header truncated or past the end */
    SR_EBLOB_TAG = -9,         /* unknown section tag */
    SR_EBLOB_DUPLICATE = -10,  /* a tag appears twice */
    SR_EBLOB_SIZE = -11,       /* body size != count x record size */
    SR_EBLOB_COUNT = -12,      /* count over the limit (SR_MAX_*) or 0/1 rule */
    SR_EBLOB_MISSING = -13,    /* RENDER or CAMERA section absent */
    SR_EBLOB_ARENA = -14,      /* caller's arena too small */
    SR_EBLOB_RESERVED = -15,   /* a reserved field or flag bit is not 0 */
    SR_EBLOB_RANGE = -16,      /* a value outside its documented range */
    SR_EBLOB_INDEX = -17,      /* material index out of range */
    SR_EBLOB_NORMAL = -18,     /* a unit vector that is not unit length */
    SR_EBLOB_CAMERA = -19,     /* camera at its target or up parallel to view */
    SR_EBLOB_CSG = -20,        /* a csg tree that is not well formed */
    SR_EBLOB_MESH = -21        /* a mesh's arrays or tree not well formed */
};

/* The camera: the pose as the user gave it (position, look_at, up), and
 * what the renderer uses - the eye and the orthonormal basis of the Render
 * spec (f forward, r right, u up; u = r x f), with tan(fov/2). */
typedef struct {
    sr_vec3_t position;      /* Q16.16 */
    sr_vec3_t look_at;       /* Q16.16; not used by the renderer */
    sr_vec3_t up;            /* Q2.30 unit; not used by the renderer */
    sr_vec3_t f, r, u;       /* Q2.30 unit vectors */
    int32_t tan_half_fov;    /* Q4.28, (0, 8) */
} sr_camera_t;

#define SR_TAN_SHIFT 28

/* Point the camera: position and look_at in Q16.16 scene space, up any
 * non-zero Q2.30 (or other common format) vector, tan_half_fov Q4.28 in
 * (0, 8). Computes the basis in fixed point (less precise than a basis the
 * host computed in double, which is what blobs carry). Returns 0, or
 * SR_EBLOB_CAMERA when the camera is at its target or up is parallel to the
 * view (within 2^-10 radians), SR_EBLOB_RANGE for coordinates beyond
 * +-SR_COORD_MAX or tan_half_fov out of range; *cam is unchanged then. */
int sr_camera_look_at(sr_camera_t *cam, const sr_vec3_t *position, const sr_vec3_t *look_at,
                      const sr_vec3_t *up, int32_t tan_half_fov);

/* 0 when cam's ranges and basis are as sr_camera_t documents (unit,
 * orthogonal, right-handed within the tolerances of SCENE_BLOB.md), else
 * SR_EBLOB_RANGE, SR_EBLOB_NORMAL or SR_EBLOB_CAMERA. */
int sr_camera_check(const sr_camera_t *cam);

typedef struct {
    sr_vec3_t position;      /* Q16.16 */
    sr_vec3_t color;         /* decoded colour x intensity, Q16.16, 0..64 */
} sr_light_t;

#define SR_MAT_CHECKER 0x01u
typedef struct {
    sr_vec3_t color[2];      /* decoded, Q16.16 0..1; [1] only with checker */
    sr_fx_t kd, ks, kr;      /* Q16.16 */
    sr_fx_t kt;              /* transparency, Q16.16, kr + kt <= 1 */
    sr_fx_t ior, inv_ior;    /* eta and 1/eta, Q16.16, eta in [1, 3] */
    sr_fx_t checker_inv;     /* 1/checker_size in scene space, Q16.16 */
    uint16_t shininess;
    uint8_t flags;
    /* sr_pow_unit(x, shininess) is 0 for 0 <= x < spec_zero 2^22 (Q2.30):
     * the highlight of a mirror direction that far from the light is 0 */
    uint8_t spec_zero;
    int32_t phase[3];        /* the checker's phase on x, y, z: squares, Q16.16 in [0, 2)
                                (the CHECKER section's Q1.15, doubled; 0 without it).
                                Last, so the fields above keep Thumb-1's short offsets */
} sr_material_t;

/* Object flags (the low byte of each record's flags field, and bits the
 * loader adds). */
#define SR_OBJ_OPERAND 0x01u /* a csg operand: not drawn by itself */
#define SR_OBJ_FLIP    0x02u /* loader: on the b side of an odd number of differences */
#define SR_OBJ_USED    0x04u /* loader: referenced by a csg node */
#define SR_OBJ_ROOT    0x08u /* loader: a csg node no other node uses (drawn) */

typedef struct {
    sr_vec3_t center;        /* Q16.16 */
    sr_fx_t radius;          /* Q16.16, [2^-12, 64] */
    int32_t inv_radius;      /* 2^(30 + inv_shift) / radius_raw, in (2^29, 2^30]: */
    uint8_t inv_shift;       /* (p - c) * inv_radius >> inv_shift is Q2.30 */
    uint8_t flags;           /* SR_OBJ_* */
    uint16_t material;
} sr_sphere_t;

typedef struct {
    sr_vec3_t n;             /* Q2.30 unit; as a csg operand, the half-space n.p <= k */
    sr_fx_t k;               /* Q16.16: the plane is n.p = k */
    uint16_t material;
    uint8_t flags;           /* SR_OBJ_* */
    uint8_t axis;            /* n as an axis code (sr_fx.h, SR_AXIS_NEG) */
} sr_plane_t;


#define SR_TRI_DOUBLE_SIDED 0x10u /* (the blob's flag bit 0, moved off SR_OBJ_OPERAND) */
typedef struct {
    sr_vec3_t v[3];          /* Q16.16 */
    sr_vec3_t n;             /* Q2.30 unit geometric normal */
    sr_fx_t k;               /* Q16.16, n.v0 */
    sr_vec3_t e[3];          /* Q16.16, n x (v[i+1] - v[i]) */
    sr_vec3_t bound_center;  /* Q16.16 */
    sr_fx_t bound_radius;    /* Q16.16 */
    uint16_t material;
    uint8_t flags;
    uint16_t sides;          /* loader: for light l < 8, bit 2l: the light lies
                                off the plane by more than SR_SIDE_MARGIN, bit
                                2l + 1: on its front (n.L > k); see sr_accel_ray.h */
} sr_triangle_t;

/* How far off a plane a light must be for the renderer to decide a shadow
 * ray's crossing by the side the ray starts on (the argument is at
 * setup_sides in sr_accel.c): 4 bias + 2^-8, Q16.16. */
#define SR_SIDE_MARGIN(bias) (4 * (bias) + SR_FX_ONE / 256)

/* The floor under every bias, in Q16.16 steps (2^-11 scene units): the
 * loader raises a smaller one to it, so no secondary ray meets the surface
 * it leaves (docs/numerics.md, "Offsets and self-hits"; the host's
 * BIAS_MIN_RAW is the same number). */
#define SR_BIAS_MIN 32

/* Triangle clusters: the loader splits the drawn triangles into at most
 * SR_MAX_CLUSTERS runs of consecutive ones (sr_scene.c says how), each
 * with a ball that holds the bounds of its triangles with a margin, so
 * that a ray that misses the ball skips the run (sr_accel_ray.h). */
#define SR_MAX_CLUSTERS 16
#define SR_CLUSTER_MARGIN (SR_FX_ONE / 4) /* beyond every member's bound */
typedef struct {
    sr_vec3_t center;        /* Q16.16 */
    sr_fx_t radius;          /* Q16.16; a run of one: the triangle's bound */
    uint16_t first, end;     /* triangles first..end-1 */
} sr_cluster_t;

typedef struct {
    sr_vec3_t center;        /* Q16.16 */
    sr_vec3_t e[3];          /* Q2.30 unit axes (columns of the rotation) */
    sr_vec3_t h;             /* Q16.16 half edge lengths, (0, 64] */
    sr_fx_t bound_radius;    /* Q16.16, >= |h| */
    uint16_t material;
    uint8_t flags;           /* SR_OBJ_* */
} sr_box_t;

typedef struct {
    sr_vec3_t a;             /* Q16.16, the `from` end */
    sr_vec3_t w;             /* Q2.30 unit axis, towards `to` */
    sr_fx_t h;               /* Q16.16 length, (0, 128] */
    sr_fx_t radius;          /* Q16.16, [2^-12, 64] */
    int32_t inv_radius;      /* as sr_sphere_t */
    uint8_t inv_shift;
    uint8_t flags;           /* SR_OBJ_* */
    sr_vec3_t bound_center;  /* Q16.16 */
    sr_fx_t bound_radius;    /* Q16.16 */
    uint16_t material;
} sr_cylinder_t;

#define SR_CSG_UNION 1u
#define SR_CSG_INTERSECTION 2u
#define SR_CSG_DIFFERENCE 3u
/* A csg node: a op b. Nodes are stored in post-order, each tree's nodes
 * contiguous and ending with its root: the node at index i with subtree
 * size n owns nodes i - n + 1 .. i (the loader checks this). */
typedef struct {
    uint8_t op;              /* SR_CSG_* */
    uint8_t a_kind, b_kind;  /* SR_KIND_* of each operand */
    uint8_t flags;           /* SR_OBJ_ROOT, SR_OBJ_FLIP, SR_OBJ_USED */
    uint16_t a, b;           /* index of each operand in its kind's array */
    uint16_t size;           /* nodes in this subtree, itself included */
    uint8_t leaves;          /* leaves in this subtree */
    sr_vec3_t bound_center;  /* Q16.16 */
    sr_fx_t bound_radius;    /* Q16.16; 0: unbounded (a half-space in a union) */
} sr_csg_t;

/* A mesh ([[mesh]]): faces of three vertices each and their bounding-
 * volume tree, read in place from the blob's MESHDATA (little-endian, any
 * alignment; the blob must outlive the scene). A vertex is base + (q <<
 * shift) for its three u16 grid values q, within +-64 (the loader checks
 * the grid's far corner). Node layout: SCENE_BLOB.md, "MESH (48 bytes)". */
#define SR_MESH_DOUBLE_SIDED 0x10u /* (the blob's flag bit 1) */
#define SR_MESH_SMOOTH 0x20u       /* (bit 2): shade with the vertex normals */
typedef struct {
    const uint8_t *verts;    /* n_verts x 3 u16 */
    const uint8_t *faces;    /* n_faces x 3 u16 vertex indices, in leaf order */
    const uint8_t *normals;  /* n_verts x 3 i16 Q1.15 (smooth), else NULL */
    const uint8_t *nodes;    /* n_nodes x 16 bytes, node 0 the root */
    sr_vec3_t base;          /* Q16.16 */
    sr_vec3_t bound_center;  /* Q16.16: a ball around the root box */
    sr_fx_t bound_radius;
    uint32_t n_faces, n_nodes;
    uint16_t material;
    uint8_t flags;           /* SR_OBJ_* (never an operand), SR_MESH_* */
    uint8_t shift;           /* 0..15 */
} sr_mesh_t;

#define SR_SCENE_SHADOWS 0x01u
#define SR_SCENE_DITHER  0x02u /* ordered dither of RGB565 output */
/* From the optional DISPLAY section (SCENE_BLOB.md; a loader without it
 * draws every pixel, top to bottom): */
#define SR_SCENE_ADAPTIVE    0x04u /* render.adaptive: interpolate smooth blocks */
#define SR_SCENE_PROGRESSIVE 0x08u /* render.progressive: interlaced passes */
#define SR_SCENE_GLASS   0x80u /* loader: some material has kt > 0 */
typedef struct {
    uint16_t width, height;  /* default image size */
    uint8_t max_bounces;     /* 0..8 */
    uint8_t flags;           /* SR_SCENE_* */
    uint8_t samples;         /* rays per pixel: 1, 4, 9 or 16 */
    int8_t scale_log2;       /* scene space = user units x 2^scale_log2 */
    sr_fx_t ambient;         /* Q16.16 */
    sr_fx_t bias;            /* Q16.16 scene space, >= SR_BIAS_MIN */
    sr_camera_t camera;
    sr_vec3_t horizon, zenith; /* decoded Q16.16 */
    uint16_t n_lights, n_materials;
    const sr_light_t *lights;
    const sr_material_t *materials;
    /* One array and count per object kind (sr_kinds.h): spheres and
     * n_spheres, planes and n_planes, ... The objects a ray can hit on
     * their own come first: n_<plural>_drawn of them (csg operands follow;
     * for csg nodes, every node is counted and only roots are drawn). */
#define SR_X_FIELDS(NAME, name, plural, ...) \
    const sr_##name##_t *plural;           \
    uint16_t n_##plural, n_##plural##_drawn;
    SR_OBJECT_KINDS(SR_X_FIELDS)
#undef SR_X_FIELDS
    const uint8_t *meshdata;      /* the blob's MESHDATA body (NULL without) */
    uint32_t meshdata_len;
    const sr_cluster_t *clusters; /* n_clusters runs covering the drawn */
    uint16_t n_clusters;          /* triangles in order (0 without any) */
    /* the ORIGIN section: the translation the compiler took off every
     * position, Q16.16 scene space, as the high and low words of an i64
     * (0 without it); scene space is user units x 2^scale_log2 - origin.
     * Words, not int64_t: an 8-byte-aligned scene costs Cortex-M0 3.5 %
     * more instructions a pixel (measured); the renderer never reads it. */
    int32_t origin_hi[3];
    uint32_t origin_lo[3];
} sr_scene_t;

/* Bytes of arena the loader needs for the counts in a blob; computed from
 * the section headers without validating anything else. Returns a negative
 * SR_EBLOB_* code when the headers cannot be read. */
int32_t sr_scene_arena_need(const uint8_t *blob, uint32_t len);

/* Largest arena any valid blob can need (the SR_MAX_* limits). Each term
 * is cast before it is multiplied: size_t is 16 bits on AVR. */
#define SR_X_ARENA(NAME, name, plural, tag, size, max, ...) \
    +(uint32_t)(max) * (uint32_t)sizeof(sr_##name##_t) + 7u /* (each array 8-aligned) */
#define SR_SCENE_ARENA_MAX                                                                   \
    ((uint32_t)SR_MAX_LIGHTS * (uint32_t)sizeof(sr_light_t) +                                \
     (uint32_t)SR_MAX_MATERIALS * (uint32_t)sizeof(sr_material_t) SR_OBJECT_KINDS(SR_X_ARENA) + \
     (uint32_t)SR_MAX_CLUSTERS * (uint32_t)sizeof(sr_cluster_t) + 8u + 7u)

/* Validate blob[0..len) and build *scene with its arrays in arena (any
 * alignment; arena_size bytes). Returns 0, or a negative SR_EBLOB_* code;
 * on error *scene is left unchanged (so a running scene survives a bad
 * upload as long as the arena is not the one in use). Reads no byte
 * outside blob[0..len) and writes none outside arena[0..arena_size). */
int sr_scene_load(sr_scene_t *scene, const uint8_t *blob, uint32_t len,
                  void *arena, uint32_t arena_size);

/* The first section of blob[0..len) whose count is over this build's limit
 * (the reason for SR_EBLOB_COUNT): returns 1 and its tag, count and the
 * limit, or 0 when there is none (or the headers cannot be read). */
int sr_scene_over_limit(const uint8_t *blob, uint32_t len, uint8_t *tag, uint16_t *count,
                        uint16_t *limit);

/* What a section's records are, in the plural ("spheres", "lights"). */
const char *sr_scene_section_name(uint8_t tag);

/* Short English text for an SR_EBLOB_* code ("bad CRC"). */
const char *sr_scene_strerror(int err);

#endif /* SR_SCENE_H */
