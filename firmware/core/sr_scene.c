/*
 * sr_scene.c - the scene-blob loader (format: SCENE_BLOB.md).
 *
 * The loader trusts nothing: it checks the header (magic, version, flags,
 * length against the bytes given, CRC-32 of the body), walks the section
 * headers checking each against the bytes left before it touches a record,
 * checks counts against the SR_MAX_* limits and the arena size, and checks
 * every field of every record against the range the renderer's overflow
 * analysis relies on (docs/numerics.md, "Formats and ranges"). Records are decoded byte by byte
 * (little-endian), so neither the blob's alignment nor the host's byte
 * order matters. All sizes are computed in uint32_t from 16-bit counts and
 * record sizes below 128 bytes, so no sum can wrap. The scene is built in a
 * local copy and stored to *scene only when everything has passed.
 */
#include <stddef.h>
#include "sr_scene.h"
#include "sr_render.h"
#include "sr_crc.h"
#include "sr_cluster.h"

/* Record size and largest count of each tag, from the table in sr_kinds.h. */
/* Sections by slot: a tag's own number, and slots past them for the
 * optional sections this loader knows (ORIGIN, CHECKER, DISPLAY) and for
 * MESHDATA. */
enum { SLOT_ORIGIN = SR_TAG_COUNT, SLOT_CHECKER, SLOT_DISPLAY, SLOT_MESHDATA, SLOT_COUNT };
static const uint8_t rec_size[SLOT_COUNT] = {
#define SR_X_SIZE(NAME, tag, size, max) [tag] = size,
    SR_SECTIONS(SR_X_SIZE)
#undef SR_X_SIZE
#define SR_X_SIZE(NAME, name, plural, tag, size, ...) [tag] = size,
    SR_OBJECT_KINDS(SR_X_SIZE)
#undef SR_X_SIZE
    [SLOT_ORIGIN] = SR_ORIGIN_SIZE, [SLOT_CHECKER] = SR_CHECKER_SIZE,
    [SLOT_DISPLAY] = SR_DISPLAY_SIZE,
    [SLOT_MESHDATA] = 4, /* (its size is checked on its own: count 0) */
};
static const uint16_t rec_max[SLOT_COUNT] = {
#define SR_X_MAX(NAME, tag, size, max) [tag] = max,
    SR_SECTIONS(SR_X_MAX)
#undef SR_X_MAX
#define SR_X_MAX(NAME, name, plural, tag, size, max, ...) [tag] = max,
    SR_OBJECT_KINDS(SR_X_MAX)
#undef SR_X_MAX
    [SLOT_ORIGIN] = 1, [SLOT_CHECKER] = SR_MAX_MATERIALS, [SLOT_DISPLAY] = 1,
    [SLOT_MESHDATA] = 0,
};

/* SR_SCENE_ARENA_MAX is summed in uint32_t term by term because size_t is
 * 16 bits on AVR; this fails to compile if its largest terms wrapped
 * (tools/cross_check.sh builds the core for AVR with the simulator's
 * limits too). */
typedef char sr_arena_max_does_not_wrap[SR_SCENE_ARENA_MAX >=
                                        (uint32_t)SR_MAX_TRIANGLES * (uint32_t)sizeof(sr_triangle_t) +
                                        (uint32_t)SR_MAX_SPHERES * (uint32_t)sizeof(sr_sphere_t) ? 1 : -1];

#define FX_MAX(v) ((int32_t)(v) * 65536)

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static uint16_t rd16(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | ((uint16_t)p[1] << 8));
}
static int32_t rdi32(const uint8_t *p)
{
    uint32_t u = rd32(p);
    /* two's complement without implementation-defined conversion */
    return u & 0x80000000u ? -(int32_t)(~u) - 1 : (int32_t)u;
}
static void rdvec(sr_vec3_t *v, const uint8_t *p)
{
    v->x = rdi32(p);
    v->y = rdi32(p + 4);
    v->z = rdi32(p + 8);
}

static int in_range(int32_t v, int32_t lo, int32_t hi)
{
    return v >= lo && v <= hi;
}
static int vec_in(const sr_vec3_t *v, int32_t lo, int32_t hi)
{
    return in_range(v->x, lo, hi) && in_range(v->y, lo, hi) && in_range(v->z, lo, hi);
}
/* |u| = 1 within 2^-20: |u|^2 (Q4.60) within 2^-19 of 1. */
static int is_unit(const sr_vec3_t *u)
{
    int64_t s, d;
    if (!vec_in(u, -SR_UNIT_ONE - 1024, SR_UNIT_ONE + 1024)) {
        return 0;
    }
    s = (int64_t)u->x * u->x + (int64_t)u->y * u->y + (int64_t)u->z * u->z;
    d = s - ((int64_t)1 << 60);
    return d <= ((int64_t)1 << 41) && d >= -((int64_t)1 << 41);
}

typedef struct {
    uint32_t off[SLOT_COUNT];   /* body offset of each slot's section, 0 when absent */
    uint16_t count[SLOT_COUNT]; /* (MESHDATA: 1 when present) */
    uint32_t meshdata_len;      /* MESHDATA's body size */
} sections_t;

static int walk_sections(sections_t *s, const uint8_t *blob, uint32_t len)
{
    uint32_t off = SR_BLOB_HEADER_SIZE;
    uint32_t i;
    for (i = 0; i < (uint32_t)SLOT_COUNT; i++) {
        s->off[i] = 0;
        s->count[i] = 0;
    }
    s->meshdata_len = 0;
    while (off < len) {
        uint8_t tag;
        uint16_t count;
        uint32_t size, slot;
        if (len - off < 8u) {
            return SR_EBLOB_SECTION;
        }
        tag = blob[off];
        count = rd16(blob + off + 2);
        size = rd32(blob + off + 4);
        if (blob[off + 1] != 0) {
            return SR_EBLOB_RESERVED;
        }
        slot = tag == SR_TAG_ORIGIN ? (uint32_t)SLOT_ORIGIN
               : tag == SR_TAG_CHECKER ? (uint32_t)SLOT_CHECKER
               : tag == SR_TAG_DISPLAY ? (uint32_t)SLOT_DISPLAY
               : tag == SR_TAG_MESHDATA ? (uint32_t)SLOT_MESHDATA
               : tag < SR_TAG_COUNT ? tag : (uint32_t)SLOT_COUNT;
        if (slot >= (uint32_t)SLOT_COUNT || rec_size[slot] == 0) {
            if (!(tag & SR_BLOB_TAG_OPTIONAL)) {
                return SR_EBLOB_TAG;
            }
            /* a later minor version's optional section: skip it */
            if (size > len - off - 8u) {
                return SR_EBLOB_SECTION;
            }
            off += 8u + size;
            continue;
        }
        if (s->off[slot] != 0) {
            return SR_EBLOB_DUPLICATE;
        }
        if (slot == (uint32_t)SLOT_MESHDATA ? count != 0 || (size & 3u) != 0
                                            : size != (uint32_t)count * rec_size[slot]) {
            return SR_EBLOB_SIZE;
        }
        if (size > len - off - 8u) {
            return SR_EBLOB_SECTION;
        }
        if (count > rec_max[slot] ||
            ((slot <= SR_TAG_BACKGROUND || slot == (uint32_t)SLOT_DISPLAY) && count != 1)) {
            return SR_EBLOB_COUNT;
        }
        s->off[slot] = off + 8u;
        s->count[slot] = slot == (uint32_t)SLOT_MESHDATA ? 1u : count; /* (present) */
        if (slot == (uint32_t)SLOT_MESHDATA) {
            s->meshdata_len = size;
        }
        off += 8u + size;
    }
    if (s->off[SR_TAG_RENDER] == 0 || s->off[SR_TAG_CAMERA] == 0) {
        return SR_EBLOB_MISSING;
    }
    return 0;
}

static uint32_t arena_need(const sections_t *s)
{
    return (uint32_t)s->count[SR_TAG_LIGHT] * (uint32_t)sizeof(sr_light_t) +
           (uint32_t)s->count[SR_TAG_MATERIAL] * (uint32_t)sizeof(sr_material_t)
#define SR_X_NEED(NAME, name, plural, ...) \
           + (uint32_t)s->count[SR_TAG_##NAME] * (uint32_t)sizeof(sr_##name##_t)
           SR_OBJECT_KINDS(SR_X_NEED)
#undef SR_X_NEED
           + (uint32_t)(s->count[SR_TAG_TRIANGLE] < SR_MAX_CLUSTERS ? s->count[SR_TAG_TRIANGLE]
                                                                    : SR_MAX_CLUSTERS) *
                 (uint32_t)sizeof(sr_cluster_t)
           + 8u /* worst-case alignment of the arena start */
#define SR_X_PAD(NAME, ...) + 7u
           SR_OBJECT_KINDS(SR_X_PAD) /* and of each kind's array and the clusters' */
#undef SR_X_PAD
           + 7u;
}

static int check_header(const uint8_t *blob, uint32_t len)
{
    if (blob == NULL) {
        return SR_EBLOB_NULL;
    }
    if (len < SR_BLOB_HEADER_SIZE) {
        return SR_EBLOB_SHORT;
    }
    if (blob[0] != 'S' || blob[1] != 'R' || blob[2] != 'A' || blob[3] != 'Y') {
        return SR_EBLOB_MAGIC;
    }
    if (rd16(blob + 4) != SR_BLOB_VERSION && rd16(blob + 4) != 2u) {
        return SR_EBLOB_VERSION;
    }
    /* blob + 6: the minor version. Any minor of this major loads: later
     * minors only add optional sections (SR_BLOB_TAG_OPTIONAL). */
    if (rd32(blob + 8) != len) {
        return SR_EBLOB_LENGTH;
    }
    return 0;
}

static int close64(int32_t a, int32_t b, int32_t tol)
{
    int64_t d = (int64_t)a - b;
    return d >= -tol && d <= tol;
}

int sr_camera_check(const sr_camera_t *cam)
{
    sr_vec3_t c;
    const int32_t tol = SR_UNIT_ONE >> 20, tol_u = SR_UNIT_ONE >> 18;
    if (!vec_in(&cam->position, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        !vec_in(&cam->look_at, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        cam->tan_half_fov <= 0 || cam->tan_half_fov > 0x7FFFFFFF - 1) {
        return SR_EBLOB_RANGE;
    }
    if (!is_unit(&cam->f) || !is_unit(&cam->r) || !is_unit(&cam->u) || !is_unit(&cam->up)) {
        return SR_EBLOB_NORMAL;
    }
    if (!in_range(sr_dot_unit(&cam->f, &cam->r), -tol, tol) ||
        !in_range(sr_dot_unit(&cam->f, &cam->u), -tol, tol) ||
        !in_range(sr_dot_unit(&cam->r, &cam->u), -tol, tol)) {
        return SR_EBLOB_CAMERA;
    }
    sr_unit_cross(&c, &cam->r, &cam->f);
    if (!close64(c.x, cam->u.x, tol_u) || !close64(c.y, cam->u.y, tol_u) ||
        !close64(c.z, cam->u.z, tol_u)) {
        return SR_EBLOB_CAMERA;
    }
    return 0;
}

int sr_camera_look_at(sr_camera_t *cam, const sr_vec3_t *position, const sr_vec3_t *look_at,
                      const sr_vec3_t *up, int32_t tan_half_fov)
{
    sr_camera_t c;
    sr_vec3_t v, up_unit;
    if (cam == NULL || position == NULL || look_at == NULL || up == NULL) {
        return SR_EBLOB_NULL;
    }
    if (!vec_in(position, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        !vec_in(look_at, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) || tan_half_fov <= 0) {
        return SR_EBLOB_RANGE;
    }
    v.x = look_at->x - position->x;
    v.y = look_at->y - position->y;
    v.z = look_at->z - position->z;
    if (sr_unit_normalize(&c.f, &v) == 0 || sr_unit_normalize(&up_unit, up) == 0) {
        return SR_EBLOB_CAMERA;
    }
    sr_unit_cross(&v, &c.f, &up_unit);
    /* |f x up| = sin(angle); refuse below 2^-10 */
    if (sr_unit_normalize(&c.r, &v) < (SR_UNIT_ONE >> 10)) {
        return SR_EBLOB_CAMERA;
    }
    sr_unit_cross(&v, &c.r, &c.f);
    sr_unit_normalize(&c.u, &v);
    c.position = *position;
    c.look_at = *look_at;
    c.up = up_unit;
    c.tan_half_fov = tan_half_fov;
    *cam = c;
    return 0;
}

int32_t sr_scene_arena_need(const uint8_t *blob, uint32_t len)
{
    sections_t s;
    int err = check_header(blob, len);
    if (err) {
        return err;
    }
    err = walk_sections(&s, blob, len);
    if (err) {
        return err;
    }
    return (int32_t)arena_need(&s);
}

/* The largest x (Q2.30) whose power e is 0, >> 22; the power never rises
 * as x falls (sr_pow_unit), so a bisection between a zero (0) and a
 * nonzero (1) finds it. */
static uint8_t spec_zero(uint16_t e)
{
    sr_unit_t lo = 0, hi = SR_UNIT_ONE;
    if (e == 0) {
        return 0;
    }
    while (hi - lo > 1) {
        sr_unit_t mid = lo + (hi - lo) / 2;
        if (sr_pow_unit(mid, e) == 0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return (uint8_t)(lo >> 22);
}

static int load_material(sr_material_t *m, const uint8_t *p)
{
    rdvec(&m->color[0], p);
    rdvec(&m->color[1], p + 12);
    m->kd = rdi32(p + 24);
    m->ks = rdi32(p + 28);
    m->kr = rdi32(p + 32);
    m->checker_inv = rdi32(p + 36);
    m->shininess = rd16(p + 40);
    m->flags = p[42];
    m->kt = rdi32(p + 44);
    m->ior = rdi32(p + 48);
    if ((m->flags & ~SR_MAT_CHECKER) != 0 || p[43] != 0) {
        return SR_EBLOB_RESERVED;
    }
    if (!vec_in(&m->color[0], 0, SR_FX_ONE) || !vec_in(&m->color[1], 0, SR_FX_ONE) ||
        !in_range(m->kd, 0, FX_MAX(16)) || !in_range(m->ks, 0, FX_MAX(16)) ||
        !in_range(m->kr, 0, SR_FX_ONE) || m->shininess > 1024 || !in_range(m->kt, 0, SR_FX_ONE) ||
        m->kr + m->kt > SR_FX_ONE || !in_range(m->ior, SR_FX_ONE, FX_MAX(3))) {
        return SR_EBLOB_RANGE;
    }
    m->inv_ior = sr_div_q(1, m->ior, 32);
    m->spec_zero = m->ks != 0 ? spec_zero(m->shininess) : 0u;
    if ((m->flags & SR_MAT_CHECKER) && !in_range(m->checker_inv, 1, FX_MAX(32767))) {
        return SR_EBLOB_RANGE;
    }
    return 0;
}

/* |a - c|^2 <= r^2, Q32.32 (coordinates within +-64, r <= 128). */
static int within(const sr_vec3_t *a, const sr_vec3_t *c, sr_fx_t r)
{
    sr_vec3_t d;
    d.x = a->x - c->x;
    d.y = a->y - c->y;
    d.z = a->z - c->z;
    return sr_dot_fx64(&d, &d) <= (int64_t)r * r;
}

static int load_triangle(sr_triangle_t *t, const uint8_t *p, const sr_scene_t *sc)
{
    int i;
    sr_fx_t margin;
    for (i = 0; i < 3; i++) {
        rdvec(&t->v[i], p + 12 * i);
        rdvec(&t->e[i], p + 52 + 12 * i);
    }
    rdvec(&t->n, p + 36);
    t->k = rdi32(p + 48);
    rdvec(&t->bound_center, p + 88);
    t->bound_radius = rdi32(p + 100);
    t->material = rd16(p + 104);
    if ((p[106] & ~1u) != 0 || p[107] != 0) {
        return SR_EBLOB_RESERVED;
    }
    t->flags = (p[106] & 1u) ? SR_TRI_DOUBLE_SIDED : 0u;
    for (i = 0; i < 3; i++) {
        if (!vec_in(&t->v[i], -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
            !vec_in(&t->e[i], -FX_MAX(128), FX_MAX(128))) {
            return SR_EBLOB_RANGE;
        }
    }
    if (!in_range(t->k, -FX_MAX(128), FX_MAX(128)) ||
        !vec_in(&t->bound_center, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        !in_range(t->bound_radius, 1, FX_MAX(128))) {
        return SR_EBLOB_RANGE;
    }
    /* Culling relies on the bound covering the triangle. */
    for (i = 0; i < 3; i++) {
        if (!within(&t->v[i], &t->bound_center, t->bound_radius)) {
            return SR_EBLOB_RANGE;
        }
    }
    if (!is_unit(&t->n)) {
        return SR_EBLOB_NORMAL;
    }
    if (t->material >= sc->n_materials) {
        return SR_EBLOB_INDEX;
    }
    /* Which side of the plane each of the first 8 lights is on, when it is
     * clearly off it (lights and bias are fixed at load). */
    t->sides = 0;
    margin = SR_SIDE_MARGIN(sc->bias);
    for (i = 0; i < 8 && i < (int)sc->n_lights; i++) {
        sr_fx_t side = t->k - sr_dot_unit(&sc->lights[i].position, &t->n);
        if (side > margin || side < -margin) {
            t->sides = (uint16_t)(t->sides | (1u << (2 * i)));
        }
        if (side < -margin) {
            t->sides = (uint16_t)(t->sides | (2u << (2 * i)));
        }
    }
    return 0;
}

/* An object record's trailing u16 material index and u16 flags (only the
 * csg-operand bit may be set). */
static int read_material_flags(const uint8_t *p, uint16_t *material, uint8_t *flags)
{
    *material = rd16(p);
    if (rd16(p + 2) & ~SR_OBJ_OPERAND) {
        return SR_EBLOB_RESERVED;
    }
    *flags = (uint8_t)rd16(p + 2);
    return 0;
}

/* 1/r with 30 significant bits: a normal (p - c)/r needs them (a reflection
 * off a curved mirror doubles the normal's error). */
static void set_inv_radius(sr_fx_t radius, int32_t *inv, uint8_t *shift)
{
    *shift = (uint8_t)(31 - sr_clz32((uint32_t)radius));
    *inv = sr_div_q(1, radius, 30 + *shift);
}

static int load_sphere(sr_sphere_t *o, const uint8_t *p, const sr_scene_t *sc)
{
    rdvec(&o->center, p);
    o->radius = rdi32(p + 12);
    if (read_material_flags(p + 16, &o->material, &o->flags)) {
        return SR_EBLOB_RESERVED;
    }
    if (!vec_in(&o->center, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        !in_range(o->radius, 16, FX_MAX(64))) {
        return SR_EBLOB_RANGE;
    }
    if (o->material >= sc->n_materials) {
        return SR_EBLOB_INDEX;
    }
    set_inv_radius(o->radius, &o->inv_radius, &o->inv_shift);
    return 0;
}

static int load_plane(sr_plane_t *o, const uint8_t *p, const sr_scene_t *sc)
{
    int32_t c;
    rdvec(&o->n, p);
    o->k = rdi32(p + 12);
    if (read_material_flags(p + 16, &o->material, &o->flags)) {
        return SR_EBLOB_RESERVED;
    }
    if (!in_range(o->k, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX))) {
        return SR_EBLOB_RANGE;
    }
    if (!is_unit(&o->n)) {
        return SR_EBLOB_NORMAL;
    }
    if (o->material >= sc->n_materials) {
        return SR_EBLOB_INDEX;
    }
    o->axis = 0;
    /* an axis (sr_dot_unit_axis): one component nonzero (then it is the
     * components' or), +-1 */
    c = o->n.x | o->n.y | o->n.z;
    if ((o->n.x != 0) + (o->n.y != 0) + (o->n.z != 0) == 1 &&
        (c == SR_UNIT_ONE || c == -SR_UNIT_ONE)) {
        o->axis = (uint8_t)((o->n.x ? 1u : o->n.y ? 2u : 3u) + (c < 0 ? SR_AXIS_NEG : 0u));
    }
    return 0;
}

/* Orthonormal within the loader's tolerances: |e_i . e_j| <= 2^-20. */
static int orthogonal(const sr_vec3_t *a, const sr_vec3_t *b)
{
    const int32_t tol = SR_UNIT_ONE >> 20;
    return in_range(sr_dot_unit(a, b), -tol, tol);
}

static int load_box(sr_box_t *o, const uint8_t *p, const sr_scene_t *sc)
{
    int i;
    int64_t h2;
    rdvec(&o->center, p);
    for (i = 0; i < 3; i++) {
        rdvec(&o->e[i], p + 12 + 12 * i);
    }
    rdvec(&o->h, p + 48);
    o->bound_radius = rdi32(p + 60);
    if (read_material_flags(p + 64, &o->material, &o->flags)) {
        return SR_EBLOB_RESERVED;
    }
    if (!vec_in(&o->center, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        !vec_in(&o->h, 1, FX_MAX(64)) || !in_range(o->bound_radius, 1, FX_MAX(128))) {
        return SR_EBLOB_RANGE;
    }
    /* culling relies on the bound covering every corner: |h| <= r */
    h2 = sr_dot_fx64(&o->h, &o->h);
    if (h2 > (int64_t)o->bound_radius * o->bound_radius) {
        return SR_EBLOB_RANGE;
    }
    if (!is_unit(&o->e[0]) || !is_unit(&o->e[1]) || !is_unit(&o->e[2]) ||
        !orthogonal(&o->e[0], &o->e[1]) || !orthogonal(&o->e[0], &o->e[2]) ||
        !orthogonal(&o->e[1], &o->e[2])) {
        return SR_EBLOB_NORMAL;
    }
    if (o->material >= sc->n_materials) {
        return SR_EBLOB_INDEX;
    }
    return 0;
}

static int load_cylinder(sr_cylinder_t *o, const uint8_t *p, const sr_scene_t *sc)
{
    sr_vec3_t b, wh;
    rdvec(&o->a, p);
    rdvec(&o->w, p + 12);
    o->h = rdi32(p + 24);
    o->radius = rdi32(p + 28);
    rdvec(&o->bound_center, p + 32);
    o->bound_radius = rdi32(p + 44);
    if (read_material_flags(p + 48, &o->material, &o->flags)) {
        return SR_EBLOB_RESERVED;
    }
    if (!vec_in(&o->a, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        !in_range(o->h, 1, FX_MAX(128)) || !in_range(o->radius, 16, FX_MAX(64)) ||
        !vec_in(&o->bound_center, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        !in_range(o->bound_radius, 1, FX_MAX(128))) {
        return SR_EBLOB_RANGE;
    }
    if (!is_unit(&o->w)) {
        return SR_EBLOB_NORMAL;
    }
    /* the other end within +-64 too, and the bound covering both end discs
     * (|end - c| + radius <= r, which covers every point of the solid) */
    wh.x = sr_mul_unit(o->h, o->w.x);
    wh.y = sr_mul_unit(o->h, o->w.y);
    wh.z = sr_mul_unit(o->h, o->w.z);
    b.x = o->a.x + wh.x;
    b.y = o->a.y + wh.y;
    b.z = o->a.z + wh.z;
    if (!vec_in(&b, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        o->bound_radius - o->radius <= 0 ||
        !within(&o->a, &o->bound_center, o->bound_radius - o->radius) ||
        !within(&b, &o->bound_center, o->bound_radius - o->radius)) {
        return SR_EBLOB_RANGE;
    }
    if (o->material >= sc->n_materials) {
        return SR_EBLOB_INDEX;
    }
    set_inv_radius(o->radius, &o->inv_radius, &o->inv_shift);
    return 0;
}

/* ---- meshes ------------------------------------------------------------ */

/* Whether count records of size bytes at byte offset off fit MESHDATA's
 * len bytes (off a multiple of 4). count < 2^24 and size <= 16, so the
 * product fits 32 bits; off is compared first, so nothing wraps. */
static int mesh_array_fits(uint32_t off, uint32_t count, uint32_t size, uint32_t len)
{
    return (off & 3u) == 0 && off <= len && count * size <= len - off;
}

/* Walk mesh m's tree once, in preorder: the nodes must come in index
 * order 0..n_nodes-1 (so each is visited exactly once and the walk ends:
 * no cycle, no shared child), leaves must cover the faces in order, axes
 * be 0..2 and reserved bits 0, and no root-to-leaf path may hold more
 * than SR_MESH_STACK inner nodes (the renderer's walk pushes one entry at
 * each inner node on its path, whichever child it takes first). Stack
 * entries are a node index (below 2^24) and, in the top byte, the number
 * of inner nodes above it. Every face's vertex indices are checked
 * against the vertex count too. */
static int check_mesh_tree(const sr_mesh_t *m, uint32_t n_verts)
{
    uint32_t stack[SR_MESH_STACK];
    uint32_t node = 0, depth = 0, next = 0, face = 0, i;
    int sp = 0;
    for (;;) {
        const uint8_t *q = m->nodes + 16u * node;
        uint32_t w = rd32(q + 12), idx = w & 0xFFFFFFu, count = (w >> 24) & 15u;
        if (node != next || (w >> 28) > 2u) {
            return SR_EBLOB_MESH;
        }
        next++;
        if (count == 0) {
            /* the second child comes after the first's subtree; this
             * inner node is the (depth + 1)-th on its path */
            if (idx <= node + 1u || idx >= m->n_nodes || node + 1u >= m->n_nodes ||
                depth >= (uint32_t)SR_MESH_STACK) {
                return SR_EBLOB_MESH;
            }
            depth++;
            stack[sp++] = idx | (depth << 24);
            node++;
            continue;
        }
        if (idx != face || count > m->n_faces - face) {
            return SR_EBLOB_MESH;
        }
        face += count;
        if (sp == 0) {
            break;
        }
        sp--;
        node = stack[sp] & 0xFFFFFFu;
        depth = stack[sp] >> 24;
    }
    if (next != m->n_nodes || face != m->n_faces) {
        return SR_EBLOB_MESH;
    }
    for (i = 0; i < 3u * m->n_faces; i++) {
        if (rd16(m->faces + 2u * i) >= n_verts) {
            return SR_EBLOB_MESH;
        }
    }
    return 0;
}

/* A mesh's bounding ball from its root box: the centre on the raw grid
 * (Q16.16), the radius half the box's diagonal, rounded up, plus a step. */
static void mesh_bound(sr_mesh_t *m)
{
    const uint8_t *q = m->nodes;
    const int32_t b[3] = {m->base.x, m->base.y, m->base.z};
    int32_t c[3];
    uint64_t d2 = 0;
    uint32_t r;
    int k;
    for (k = 0; k < 3; k++) {
        int64_t lo = (int64_t)b[k] + ((int64_t)rd16(q + 2 * k) << m->shift);
        int64_t hi = (int64_t)b[k] + ((int64_t)rd16(q + 6 + 2 * k) << m->shift);
        int64_t h = (hi - lo + 1) / 2 + 1; /* |half side|, up; lo > hi only if hand-made */
        h = h < 0 ? -h : h;
        c[k] = (int32_t)((lo + hi) / 2);
        d2 += (uint64_t)(h * h); /* h < 2^23: d2 < 2^48 */
    }
    r = sr_sqrt_u64(d2) + 2u;
    m->bound_center.x = c[0];
    m->bound_center.y = c[1];
    m->bound_center.z = c[2];
    m->bound_radius = (sr_fx_t)r;
}

static int load_mesh(sr_mesh_t *o, const uint8_t *p, const sr_scene_t *sc)
{
    uint32_t flags = rd16(p + 14), n_verts = rd32(p + 20), len = sc->meshdata_len;
    uint32_t off_v = rd32(p + 32), off_f = rd32(p + 36), off_n = rd32(p + 40), off_t = rd32(p + 44);
    const uint8_t *data = sc->meshdata;
    int k;
    rdvec(&o->base, p);
    o->material = rd16(p + 12);
    o->shift = p[16];
    o->n_faces = rd32(p + 24);
    o->n_nodes = rd32(p + 28);
    if ((flags & ~6u) != 0 || p[17] != 0 || p[18] != 0 || p[19] != 0) {
        return SR_EBLOB_RESERVED; /* (bit 0, a csg operand, is never set for a mesh) */
    }
    o->flags = (uint8_t)(((flags & 2u) ? SR_MESH_DOUBLE_SIDED : 0u) | ((flags & 4u) ? SR_MESH_SMOOTH : 0u));
    if (o->material >= sc->n_materials) {
        return SR_EBLOB_INDEX;
    }
    /* the grid: base within +-64, its far corner base + 65535 << shift
     * within 256 (so every box corner is below 2^24 raw); each vertex is
     * checked to be within +-64 below */
    if (o->shift > 15u || !vec_in(&o->base, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX))) {
        return SR_EBLOB_RANGE;
    }
    for (k = 0; k < 3; k++) {
        int32_t b = k == 0 ? o->base.x : k == 1 ? o->base.y : o->base.z;
        if ((int64_t)b + ((int64_t)65535 << o->shift) > (int64_t)FX_MAX(256)) {
            return SR_EBLOB_RANGE;
        }
    }
    if (data == NULL || !in_range((int32_t)(n_verts > 65535u ? 0 : n_verts), 3, 65535) ||
        o->n_faces < 1u || o->n_faces > 0xFFFFFFu || o->n_nodes < 1u || o->n_nodes > 0xFFFFFFu) {
        return data == NULL ? SR_EBLOB_MISSING : SR_EBLOB_RANGE;
    }
    if (!mesh_array_fits(off_v, n_verts, 6u, len) || !mesh_array_fits(off_f, o->n_faces, 6u, len) ||
        !mesh_array_fits(off_t, o->n_nodes, 16u, len) ||
        ((flags & 4u) ? !mesh_array_fits(off_n, n_verts, 6u, len) : off_n != 0u)) {
        return SR_EBLOB_MESH;
    }
    {
        uint32_t i;
        for (i = 0; i < 3u * n_verts; i++) {
            int32_t b = i % 3u == 0 ? o->base.x : i % 3u == 1 ? o->base.y : o->base.z;
            if (b + (int32_t)((uint32_t)rd16(data + off_v + 2u * i) << o->shift) > FX_MAX(SR_COORD_MAX)) {
                return SR_EBLOB_RANGE;
            }
        }
    }
    o->verts = data + off_v;
    o->faces = data + off_f;
    o->normals = (flags & 4u) ? data + off_n : NULL;
    o->nodes = data + off_t;
    if (check_mesh_tree(o, n_verts)) {
        return SR_EBLOB_MESH;
    }
    mesh_bound(o);
    return 0;
}

/* Object kind of a section tag, or SR_KIND_NONE. */
static uint8_t kind_of_tag(uint8_t tag)
{
    switch (tag) {
#define SR_X_KOT(NAME, name, plural, tag_, ...) case tag_: return SR_KIND_##NAME;
    SR_OBJECT_KINDS(SR_X_KOT)
#undef SR_X_KOT
    default: return SR_KIND_NONE;
    }
}

static int load_csg(sr_csg_t *o, const uint8_t *p, const sr_scene_t *sc)
{
    (void)sc;
    o->op = p[0];
    o->a_kind = kind_of_tag(p[2]);
    o->b_kind = kind_of_tag(p[3]);
    o->a = rd16(p + 4);
    o->b = rd16(p + 6);
    rdvec(&o->bound_center, p + 8);
    o->bound_radius = rdi32(p + 20);
    o->flags = 0;
    o->size = 1;
    o->leaves = 0;
    if (p[1] != 0) {
        return SR_EBLOB_RESERVED;
    }
    if (o->op < SR_CSG_UNION || o->op > SR_CSG_DIFFERENCE || o->a_kind == SR_KIND_NONE ||
        o->b_kind == SR_KIND_NONE) {
        return SR_EBLOB_CSG;
    }
    if (!vec_in(&o->bound_center, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
        !in_range(o->bound_radius, 0, FX_MAX(128))) {
        return SR_EBLOB_RANGE;
    }
    return 0;
}

/* Writable views of the object arrays while the scene is being built. */
typedef struct {
#define SR_X_W(NAME, name, plural, ...) sr_##name##_t *plural;
    SR_OBJECT_KINDS(SR_X_W)
#undef SR_X_W
} objects_t;

/* The flags byte of object (kind, index) that may be a csg leaf, or NULL
 * when there is no such object or its kind cannot be an operand. */
static uint8_t *operand_flags(objects_t *w, const sr_scene_t *sc, uint8_t kind, uint16_t index)
{
    switch (kind) {
#define SR_X_LEAF(NAME, name, plural, tag, size, max, solid, leaf, ...) \
    SR_IF_LEAF_##leaf(case SR_KIND_##NAME: return index < sc->n_##plural ? &w->plural[index].flags : NULL;)
    SR_OBJECT_KINDS(SR_X_LEAF)
#undef SR_X_LEAF
    default: return NULL; /* (the leaf column of sr_kinds.h) */
    }
}

/* One operand of node i: a csg node at the index post-order puts it (its
 * subtree ends at `expect`), or a leaf flagged as an operand; each used once. */
static int link_operand(objects_t *w, const sr_scene_t *sc, sr_csg_t *node, uint8_t kind,
                        uint16_t index, int32_t expect)
{
    uint8_t *f;
    if (kind == SR_KIND_CSG) {
        sr_csg_t *c;
        if ((int32_t)index != expect || expect < 0) {
            return SR_EBLOB_CSG;
        }
        c = &w->csgs[index];
        if (c->flags & SR_OBJ_USED) {
            return SR_EBLOB_CSG;
        }
        c->flags |= SR_OBJ_USED;
        node->size = (uint16_t)(node->size + c->size);
        node->leaves = (uint8_t)(node->leaves + c->leaves);
        return 0;
    }
    f = operand_flags(w, sc, kind, index);
    if (f == NULL || !(*f & SR_OBJ_OPERAND) || (*f & SR_OBJ_USED)) {
        return SR_EBLOB_CSG;
    }
    *f |= SR_OBJ_USED;
    node->leaves++;
    return 0;
}

/* Set FLIP on a csg operand (leaf or node) to parity. */
static void set_flip(objects_t *w, const sr_scene_t *sc, uint8_t kind, uint16_t index, int parity)
{
    uint8_t *f = kind == SR_KIND_CSG ? &w->csgs[index].flags : operand_flags(w, sc, kind, index);
    if (f != NULL) {
        *f = (uint8_t)(parity ? (*f | SR_OBJ_FLIP) : (*f & ~SR_OBJ_FLIP));
    }
}

/* Check the csg forest and derive what the renderer needs: each node's
 * subtree size and leaf count (post-order, contiguous trees: a node's b
 * operand, if a node, is the node just before it, and its a operand the
 * node before b's subtree), roots, and each operand's difference parity. */
static int link_csg(objects_t *w, const sr_scene_t *sc)
{
    uint16_t i;
    int err;
    for (i = 0; i < sc->n_csgs; i++) {
        sr_csg_t *n = &w->csgs[i];
        int32_t b_size;
        err = link_operand(w, sc, n, n->b_kind, n->b, (int32_t)i - 1);
        if (err) {
            return err;
        }
        b_size = n->b_kind == SR_KIND_CSG ? w->csgs[n->b].size : 0;
        err = link_operand(w, sc, n, n->a_kind, n->a, (int32_t)i - 1 - b_size);
        if (err) {
            return err;
        }
        if (n->leaves > SR_MAX_CSG_LEAVES) {
            return SR_EBLOB_CSG;
        }
    }
    for (i = sc->n_csgs; i-- > 0;) {
        sr_csg_t *n = &w->csgs[i];
        int parity;
        if (!(n->flags & SR_OBJ_USED)) {
            n->flags = (uint8_t)((n->flags | SR_OBJ_ROOT) & ~SR_OBJ_FLIP);
        }
        parity = (n->flags & SR_OBJ_FLIP) != 0;
        set_flip(w, sc, n->a_kind, n->a, parity);
        set_flip(w, sc, n->b_kind, n->b, parity ^ (n->op == SR_CSG_DIFFERENCE));
    }
    /* every object flagged as an operand belongs to a tree */
#define SR_X_USED(NAME, name, plural, ...)                                          \
    for (i = 0; i < sc->n_##plural; i++) {                                          \
        if ((w->plural[i].flags & (SR_OBJ_OPERAND | SR_OBJ_USED)) == SR_OBJ_OPERAND) { \
            return SR_EBLOB_CSG;                                                    \
        }                                                                           \
    }
    SR_OBJECT_KINDS(SR_X_USED)
#undef SR_X_USED
    return 0;
}

int sr_scene_load(sr_scene_t *scene, const uint8_t *blob, uint32_t len, void *arena,
                  uint32_t arena_size)
{
    sections_t s;
    sr_scene_t sc;
    const uint8_t *p;
    uint8_t *mem;
    uint32_t i, k, pad;
    int err;
    sr_light_t *lights;
    sr_material_t *mats;
    objects_t w;

    if (scene == NULL || arena == NULL) {
        return SR_EBLOB_NULL;
    }
    err = check_header(blob, len);
    if (err) {
        return err;
    }
    if (rd32(blob + 12) != sr_crc32(0, blob + SR_BLOB_HEADER_SIZE, len - SR_BLOB_HEADER_SIZE)) {
        return SR_EBLOB_CRC;
    }
    err = walk_sections(&s, blob, len);
    if (err) {
        return err;
    }
    if (arena_need(&s) > arena_size) {
        return SR_EBLOB_ARENA;
    }
    pad = (uint32_t)((8u - ((uintptr_t)arena & 7u)) & 7u);
    mem = (uint8_t *)arena + pad;
    lights = (sr_light_t *)(void *)mem;
    mem += s.count[SR_TAG_LIGHT] * sizeof(sr_light_t);
    mats = (sr_material_t *)(void *)mem;
    mem += s.count[SR_TAG_MATERIAL] * sizeof(sr_material_t);

    /* RENDER */
    p = blob + s.off[SR_TAG_RENDER];
    sc.width = rd16(p);
    sc.height = rd16(p + 2);
    sc.max_bounces = p[4];
    sc.flags = p[5];
    sc.scale_log2 = (int8_t)(p[6] < 128 ? (int)p[6] : (int)p[6] - 256);
    sc.ambient = rdi32(p + 8);
    sc.bias = rdi32(p + 12);
    sc.samples = p[7];
    /* ORIGIN: a translation within 2^46 scene units either way (far beyond
     * any camera a link can set), so subtracting it cannot overflow */
    for (i = 0; i < 3u; i++) {
        const uint8_t *o = blob + s.off[SLOT_ORIGIN] + 8u * i;
        int32_t hi = s.count[SLOT_ORIGIN] ? rdi32(o + 4) : 0; /* |origin| < 2^62 */
        if (!in_range(hi, -(INT32_C(1) << 30), (INT32_C(1) << 30) - 1)) {
            return SR_EBLOB_RANGE;
        }
        sc.origin_hi[i] = hi;
        sc.origin_lo[i] = s.count[SLOT_ORIGIN] ? rd32(o) : 0u;
    }
    if ((sc.flags & ~(SR_SCENE_SHADOWS | SR_SCENE_DITHER)) != 0) {
        return SR_EBLOB_RESERVED;
    }
    /* DISPLAY: the scene's adaptive and progressive keys */
    if (s.off[SLOT_DISPLAY]) {
        p = blob + s.off[SLOT_DISPLAY];
        if ((p[0] & ~(SR_DISPLAY_ADAPTIVE | SR_DISPLAY_PROGRESSIVE)) != 0 || p[1] != 0 ||
            p[2] != 0 || p[3] != 0) {
            return SR_EBLOB_RESERVED;
        }
        sc.flags = (uint8_t)(sc.flags | ((p[0] & SR_DISPLAY_ADAPTIVE) ? SR_SCENE_ADAPTIVE : 0u) |
                             ((p[0] & SR_DISPLAY_PROGRESSIVE) ? SR_SCENE_PROGRESSIVE : 0u));
    }
    if (sc.samples != 1 && sc.samples != 4 && sc.samples != 9 && sc.samples != 16) {
        return SR_EBLOB_RANGE;
    }
    if (!in_range(sc.width, 1, 4096) || !in_range(sc.height, 1, 4096) || sc.max_bounces > 8 ||
        !in_range(sc.scale_log2, -64, 64) || !in_range(sc.ambient, 0, FX_MAX(16)) ||
        !in_range(sc.bias, 1, FX_MAX(4))) {
        return SR_EBLOB_RANGE;
    }
    if (sc.bias < SR_BIAS_MIN) {
        sc.bias = SR_BIAS_MIN; /* a hand-made blob's: the floor, as the compiler does */
    }

    /* CAMERA */
    p = blob + s.off[SR_TAG_CAMERA];
    rdvec(&sc.camera.position, p);
    rdvec(&sc.camera.look_at, p + 12);
    rdvec(&sc.camera.up, p + 24);
    rdvec(&sc.camera.f, p + 36);
    rdvec(&sc.camera.r, p + 48);
    rdvec(&sc.camera.u, p + 60);
    sc.camera.tan_half_fov = rdi32(p + 72);
    err = sr_camera_check(&sc.camera);
    if (err) {
        return err;
    }

    /* BACKGROUND */
    sc.horizon.x = sc.horizon.y = sc.horizon.z = 0;
    sc.zenith = sc.horizon;
    if (s.off[SR_TAG_BACKGROUND]) {
        p = blob + s.off[SR_TAG_BACKGROUND];
        rdvec(&sc.horizon, p);
        rdvec(&sc.zenith, p + 12);
        if (!vec_in(&sc.horizon, 0, SR_FX_ONE) || !vec_in(&sc.zenith, 0, SR_FX_ONE)) {
            return SR_EBLOB_RANGE;
        }
    }

    /* LIGHT */
    sc.n_lights = s.count[SR_TAG_LIGHT];
    for (i = 0; i < sc.n_lights; i++) {
        p = blob + s.off[SR_TAG_LIGHT] + 24u * i;
        rdvec(&lights[i].position, p);
        rdvec(&lights[i].color, p + 12);
        if (!vec_in(&lights[i].position, -FX_MAX(SR_COORD_MAX), FX_MAX(SR_COORD_MAX)) ||
            !vec_in(&lights[i].color, 0, FX_MAX(64))) {
            return SR_EBLOB_RANGE;
        }
    }

    /* MATERIAL */
    sc.n_materials = s.count[SR_TAG_MATERIAL];
    for (i = 0; i < sc.n_materials; i++) {
        err = load_material(&mats[i], blob + s.off[SR_TAG_MATERIAL] + (uint32_t)rec_size[SR_TAG_MATERIAL] * i);
        if (err) {
            return err;
        }
        if (mats[i].kt > 0) {
            sc.flags |= SR_SCENE_GLASS;
        }
        for (k = 0; k < 3u; k++) {
            mats[i].phase[k] = s.off[SLOT_CHECKER]
                ? (int32_t)rd16(blob + s.off[SLOT_CHECKER] + SR_CHECKER_SIZE * i + 2u * k) << 1
                : 0;
        }
    }
    if (s.off[SLOT_CHECKER] && s.count[SLOT_CHECKER] != sc.n_materials) {
        return SR_EBLOB_COUNT; /* one phase per material */
    }

    sc.meshdata = s.off[SLOT_MESHDATA] ? blob + s.off[SLOT_MESHDATA] : NULL;
    sc.meshdata_len = s.meshdata_len;
    sc.lights = lights; /* the triangles' light sides read them */
    /* Object kinds, in table order: each array follows the last in the
     * arena, from an 8-byte boundary (a mesh holds pointers, 8 bytes on a
     * 64-bit host; arena_need counts the padding). Objects drawn on their
     * own come first, csg operands last. */
#define SR_X_LOAD(NAME, name, plural, tag, size, ...)                                    \
    mem += (8u - ((uintptr_t)mem & 7u)) & 7u;                                           \
    w.plural = (sr_##name##_t *)(void *)mem;                                            \
    mem += s.count[tag] * sizeof(sr_##name##_t);                                        \
    sc.plural = w.plural;                                                               \
    sc.n_##plural = s.count[tag];                                                       \
    sc.n_##plural##_drawn = s.count[tag];                                               \
    for (i = 0; i < sc.n_##plural; i++) {                                               \
        err = load_##name(&w.plural[i], blob + s.off[tag] + (uint32_t)(size) * i, &sc); \
        if (err) {                                                                      \
            return err;                                                                 \
        }                                                                               \
        if (w.plural[i].flags & SR_OBJ_OPERAND) {                                       \
            if (sc.n_##plural##_drawn == sc.n_##plural) {                               \
                sc.n_##plural##_drawn = (uint16_t)i;                                    \
            }                                                                           \
        } else if (sc.n_##plural##_drawn != sc.n_##plural) {                            \
            return SR_EBLOB_CSG;                                                        \
        }                                                                               \
    }
    SR_OBJECT_KINDS(SR_X_LOAD)
#undef SR_X_LOAD
    err = link_csg(&w, &sc);
    if (err) {
        return err;
    }
    mem += (8u - ((uintptr_t)mem & 7u)) & 7u;
    sc.clusters = (sr_cluster_t *)(void *)mem;
    sc.n_clusters = sr_accel_build_clusters((sr_cluster_t *)(void *)mem, sc.triangles, sc.n_triangles_drawn);

    sc.lights = lights;
    sc.materials = mats;
    *scene = sc;
    return 0;
}

int sr_scene_over_limit(const uint8_t *blob, uint32_t len, uint8_t *tag, uint16_t *count,
                        uint16_t *limit)
{
    uint32_t off = SR_BLOB_HEADER_SIZE;
    if (blob == NULL || tag == NULL || count == NULL || limit == NULL || check_header(blob, len)) {
        return 0;
    }
    while (off < len && len - off >= 8u) {
        uint8_t t = blob[off];
        uint16_t n = rd16(blob + off + 2);
        uint32_t size = rd32(blob + off + 4);
        if (t < SR_TAG_COUNT && rec_size[t] != 0 && n > rec_max[t]) {
            *tag = t;
            *count = n;
            *limit = rec_max[t];
            return 1;
        }
        if (size > len - off - 8u) {
            return 0;
        }
        off += 8u + size;
    }
    return 0;
}

const char *sr_scene_section_name(uint8_t tag)
{
    switch (tag) {
    case SR_TAG_LIGHT: return "lights";
    case SR_TAG_MATERIAL: return "materials";
#define SR_X_NAME(NAME, name, plural, tag_, ...) case tag_: return #plural;
    SR_OBJECT_KINDS(SR_X_NAME)
#undef SR_X_NAME
    default: break;
    }
    return "records";
}

const char *sr_scene_strerror(int err)
{
    switch (err) {
    case 0: return "ok";
    case SR_EBLOB_NULL: return "NULL argument";
    case SR_EBLOB_SHORT: return "blob shorter than its header";
    case SR_EBLOB_MAGIC: return "not a scene blob (bad magic)";
    case SR_EBLOB_VERSION: return "blob version not supported (this firmware reads version 3)";
    case SR_EBLOB_FLAGS: return "reserved header flags set";
    case SR_EBLOB_LENGTH: return "length in header does not match the data";
    case SR_EBLOB_CRC: return "CRC-32 mismatch (corrupted blob)";
    case SR_EBLOB_SECTION: return "section runs past the end of the blob";
    case SR_EBLOB_TAG: return "unknown section tag";
    case SR_EBLOB_DUPLICATE: return "duplicate section";
    case SR_EBLOB_SIZE: return "section size does not match its count";
    case SR_EBLOB_COUNT: return "section count over the limit";
    case SR_EBLOB_MISSING: return "RENDER or CAMERA section missing";
    case SR_EBLOB_ARENA: return "scene too large for the arena";
    case SR_EBLOB_RESERVED: return "reserved field not zero";
    case SR_EBLOB_RANGE: return "value out of range";
    case SR_EBLOB_INDEX: return "material index out of range";
    case SR_EBLOB_NORMAL: return "normal or up vector not unit length";
    case SR_EBLOB_CAMERA: return "camera at its target or up parallel to the view";
    case SR_EBLOB_CSG: return "csg tree not well formed";
    case SR_EBLOB_MESH: return "mesh arrays or tree not well formed";
    default: return "unknown error";
    }
}
