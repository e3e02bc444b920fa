/*
 * sr_kinds.h - the one table of the blob's sections and of object kinds.
 *
 * Every list of sections or object kinds in the core is derived from the
 * two X-macro tables below (the loader's record sizes and limits, the
 * scene's arrays, the renderer's intersection loops and cull list, the
 * arena size); nothing else spells them out again. The host compiler keeps
 * the same table in Python (host/scanray/kinds.py, KINDS, and blob.py,
 * SECTIONS), and tests/test_kinds_table.py parses this file and holds the
 * two equal.
 *
 * SR_SECTIONS(X): the sections that are not drawable objects,
 *   X(NAME, tag, record bytes, largest count)
 * SR_OBJECT_KINDS(X): the drawable object kinds, in the order their hits
 * are tested (which decides exact ties between kinds) and loaded (a csg
 * node refers to objects of the kinds before it),
 *   X(NAME, name, plural, tag, record bytes, largest count, solid, leaf, stop)
 * where solid is 1 for a closed solid (an interval along a ray; refraction
 * enters and leaves it) and 0 for a surface without thickness, and leaf is
 * 1 for a kind that can be a csg operand's leaf (a solid, or a plane as a
 * half-space) and 0 otherwise (a triangle; a csg node is an inner node),
 * and stop is 1 where a ray's loops test, before this kind, whether any
 * object of it or a later kind is drawn, and stop if none is (a compare
 * and a branch on every ray: set where common scenes end).
 * For each object kind `name`, the core has a struct sr_<name>_t
 * (sr_scene.h), a record loader load_<name>() (sr_scene.c) and the geometry
 * functions of sr_geom.h: hit_<name>(), occludes_<name>(), normal_<name>()
 * and bound_<name>().
 */
#ifndef SR_KINDS_H
#define SR_KINDS_H

#include "sr_config.h"

#define SR_SECTIONS(X)                     \
    X(RENDER, 1, 16, 1)                    \
    X(CAMERA, 2, 76, 1)                    \
    X(BACKGROUND, 3, 24, 1)                \
    X(LIGHT, 4, 24, SR_MAX_LIGHTS)         \
    X(MATERIAL, 5, 52, SR_MAX_MATERIALS)

#define SR_OBJECT_KINDS(X)                                              \
    X(SPHERE, sphere, spheres, 6, 20, SR_MAX_SPHERES, 1, 1, 0)          \
    X(PLANE, plane, planes, 7, 20, SR_MAX_PLANES, 0, 1, 0)              \
    X(TRIANGLE, triangle, triangles, 8, 108, SR_MAX_TRIANGLES, 0, 0, 1) \
    X(BOX, box, boxes, 9, 68, SR_MAX_BOXES, 1, 1, 1)                    \
    X(CYLINDER, cylinder, cylinders, 10, 52, SR_MAX_CYLINDERS, 1, 1, 0) \
    X(CSG, csg, csgs, 11, 24, SR_MAX_CSG_NODES, 1, 0, 0)               \
    X(MESH, mesh, meshes, 12, 48, SR_MAX_MESHES, 0, 0, 1)

/* SR_TAG_<NAME> for every section, SR_TAG_COUNT one past the largest. */
enum sr_tag {
    SR_TAG_NONE = 0,
#define SR_X_TAG(NAME, tag, ...) SR_TAG_##NAME = tag,
    SR_SECTIONS(SR_X_TAG)
#undef SR_X_TAG
#define SR_X_TAG(NAME, name, plural, tag, ...) SR_TAG_##NAME = tag,
    SR_OBJECT_KINDS(SR_X_TAG)
#undef SR_X_TAG
    SR_TAG_END
};
#define SR_TAG_COUNT ((int)SR_TAG_END)

/* SR_KIND_<NAME>: 1.. for each object kind (0 is "no object"). */
enum sr_kind {
    SR_KIND_NONE = 0,
#define SR_X_KIND(NAME, ...) SR_KIND_##NAME,
    SR_OBJECT_KINDS(SR_X_KIND)
#undef SR_X_KIND
    SR_KIND_END
};

/* Sum of the object limits (the per-line cull list's size). */
#define SR_X_SUM(NAME, name, plural, tag, size, max, ...) +(max)
#define SR_MAX_OBJECTS (0 SR_OBJECT_KINDS(SR_X_SUM))
#define SR_X_OVER(NAME, name, plural, tag, size, max, ...) || (max) > 65535
#if SR_MAX_OBJECTS > 65535
#error "the object limits (SR_MAX_SPHERES, _PLANES, ... of sr_kinds.h's table) must be <= 65535 in sum (cull list indices are 16-bit at most); lower one of them"
#endif
#if 0 SR_OBJECT_KINDS(SR_X_OVER)
#error "each object limit of sr_kinds.h's table must be <= 65535 (u16 counts in the blob)"
#endif
#undef SR_X_OVER

/* SR_IF_LEAF_<leaf>(x): x for the kinds that can be csg leaves, nothing
 * for the others (the leaf column is a literal 0 or 1). */
#define SR_IF_LEAF_1(x) x
#define SR_IF_LEAF_0(x)

#endif /* SR_KINDS_H */
