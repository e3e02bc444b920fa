/*
 * sr_config.h - the one place for scanray's compile-time knobs.
 *
 * Define SR_CONFIG to the name of a header (e.g. -DSR_CONFIG='"my_sr.h"') to
 * override any default below before it is read; every default is wrapped in
 * #ifndef so -D on the command line works too. tests/test_config_knobs.py
 * (with tests/c/knob_probe.c) proves that each knob's spelling here is the
 * one the code reads.
 */
#ifndef SR_CONFIG_H
#define SR_CONFIG_H

#ifdef SR_CONFIG
#include SR_CONFIG
#endif

/* Largest number of objects of each kind a scene may hold. These defaults
 * suit a board (the per-line cull list then stores indices in uint8_t and
 * the renderer's RAM stays under 1 KiB); the simulator raises them
 * (sim/sim_config.h). The sum may reach 65535. */
#ifndef SR_MAX_LIGHTS
#define SR_MAX_LIGHTS 8
#endif
#ifndef SR_MAX_MATERIALS
#define SR_MAX_MATERIALS 64
#endif
#ifndef SR_MAX_SPHERES
#define SR_MAX_SPHERES 64
#endif
#ifndef SR_MAX_PLANES
#define SR_MAX_PLANES 16
#endif
#ifndef SR_MAX_TRIANGLES
#define SR_MAX_TRIANGLES 128
#endif
#ifndef SR_MAX_BOXES
#define SR_MAX_BOXES 16
#endif
#ifndef SR_MAX_CYLINDERS
#define SR_MAX_CYLINDERS 16
#endif
/* csg nodes in a scene (all trees together), and leaves (solids and
 * half-spaces) in one tree: a ray's interval ends of one tree are sorted
 * in a stack array of 2 x SR_MAX_CSG_LEAVES entries. */
#ifndef SR_MAX_CSG_NODES
#define SR_MAX_CSG_NODES 16
#endif
#ifndef SR_MAX_CSG_LEAVES
#define SR_MAX_CSG_LEAVES 8
#endif

/* Meshes in a scene ([[mesh]]: each has its faces, vertices and tree in
 * the blob, read in place; this counts only their bookkeeping, 56 bytes on
 * a 32-bit chip), and the traversal stack of one walk of a mesh's tree: 4
 * bytes per entry (and one more) on the C stack; the loader refuses a tree
 * with more inner nodes on a root-to-leaf path (the compiler caps its
 * trees at 32, host/scanray/bvh.py; a 100k-face mesh's has 18). */
#ifndef SR_MAX_MESHES
#define SR_MAX_MESHES 4
#endif
#ifndef SR_MESH_STACK
#define SR_MESH_STACK 32
#endif

/* Largest image width and height sr_render_begin() accepts. */
#ifndef SR_MAX_SIZE
#define SR_MAX_SIZE 4096
#endif

/* Shadow-ray culling table: (light, object) entries, 8 bytes each in the
 * renderer's context. Each light with a row of entries (one per bounded
 * object; triangles have one per cluster, at most 16, see sr_scene.h)
 * lets its shadow rays skip, by one dot product, every object whose bound
 * cannot lie between the point and the light (sr_accel.c; the image is
 * bit-identical either way, and with culling off). 32 entries: 4 lights
 * of a scene with 8 bounded objects, 2 lights of 16. */
#ifndef SR_SHADOW_PAIRS
#define SR_SHADOW_PAIRS 32
#endif

/* 1: primary rays test only the objects whose bounds cover the scanline,
 * every ray skips the triangle clusters whose balls it misses, shadow rays
 * skip what the shadow cones and plane sides rule out (the image is
 * bit-identical either way). 0: test every object in full.
 * sr_render_set_culling() switches it at run time. */
#ifndef SR_CULLING
#define SR_CULLING 1
#endif

/* The CPU. Capabilities say what the target has, detected from the
 * compiler's target macros (overridable); every CPU difference in the
 * core is a policy below derived from them, read by sr_fx.[ch] and the
 * acceleration seam only. AVR (a portability target, not tuned) keeps a
 * 32-bit core's defaults. */
#if defined(__ARM_ARCH_6M__)
#define SR_CPU_FAST_DEFAULT 0 /* ARMv6-M: no 32 x 32 -> 64 multiply, no CLZ */
#else
#define SR_CPU_FAST_DEFAULT 1
#endif

/* 1: the CPU forms a 32 x 32 -> 64-bit product in an instruction or two
 * (Cortex-M3/M4 UMULL/SMULL, x86-64); 0: the compiler calls a 64 x 64
 * library multiply. */
#ifndef SR_HAS_LONG_MUL
#define SR_HAS_LONG_MUL SR_CPU_FAST_DEFAULT
#endif

/* 1: the CPU counts leading zeros in an instruction; 0: sr_fx.c normalises
 * by steps of 16, 8, 4, 2 instead of a library call. */
#ifndef SR_HAS_CLZ
#define SR_HAS_CLZ SR_CPU_FAST_DEFAULT
#endif

/* Policy: 1 forms 64-bit products from 16 x 16 ones inline, with the
 * cheaper 16-bit forms where a factor is short (sr_fx.h); 0: plain 64-bit
 * products. Same results either way. */
#ifndef SR_MUL_SPLIT
#define SR_MUL_SPLIT (!SR_HAS_LONG_MUL)
#endif

/* Policy: 1 gives primary rays a cone row for the camera when the cone
 * table has one to spare (sr_accel.h); it pays where products are formed
 * in software. Same image either way. */
#ifndef SR_CAMERA_CONES
#define SR_CAMERA_CONES SR_MUL_SPLIT
#endif

/* 1: SR_ASSERT checks its condition and calls sr_assert_fail() (which the
 * port provides); 0: asserts compile to nothing. */
#ifndef SR_ASSERTS
#define SR_ASSERTS 0
#endif

#if SR_MAX_CSG_NODES < 0 || SR_MAX_CSG_NODES > 4096
#error "SR_MAX_CSG_NODES must be 0..4096"
#endif
#if SR_MAX_CSG_LEAVES < 2 || SR_MAX_CSG_LEAVES > 32
#error "SR_MAX_CSG_LEAVES must be 2..32 (a tree's inside-state is a 32-bit mask)"
#endif

#if SR_MAX_MESHES < 0 || SR_MAX_MESHES > 255
#error "SR_MAX_MESHES must be 0..255"
#endif
#if SR_MESH_STACK < 1 || SR_MESH_STACK > 64
#error "SR_MESH_STACK must be 1..64"
#endif
#if SR_MAX_LIGHTS < 0 || SR_MAX_LIGHTS > 65535
#error "SR_MAX_LIGHTS must be 0..65535"
#endif
#if SR_MAX_MATERIALS < 1 || SR_MAX_MATERIALS > 65535
#error "SR_MAX_MATERIALS must be 1..65535"
#endif
#if SR_MAX_SIZE < 1 || SR_MAX_SIZE > 4096
#error "SR_MAX_SIZE must be 1..4096 (primary-ray coefficients are sized for it)"
#endif
#if SR_SHADOW_PAIRS < 1 || SR_SHADOW_PAIRS > 65535
#error "SR_SHADOW_PAIRS must be 1..65535"
#endif
#if SR_CULLING != 0 && SR_CULLING != 1
#error "SR_CULLING must be 0 or 1"
#endif
#if SR_MUL_SPLIT != 0 && SR_MUL_SPLIT != 1
#error "SR_MUL_SPLIT must be 0 or 1"
#endif
#if SR_HAS_LONG_MUL != 0 && SR_HAS_LONG_MUL != 1
#error "SR_HAS_LONG_MUL must be 0 or 1"
#endif
#if SR_HAS_CLZ != 0 && SR_HAS_CLZ != 1
#error "SR_HAS_CLZ must be 0 or 1"
#endif
#if SR_CAMERA_CONES != 0 && SR_CAMERA_CONES != 1
#error "SR_CAMERA_CONES must be 0 or 1"
#endif
#if SR_ASSERTS != 0 && SR_ASSERTS != 1
#error "SR_ASSERTS must be 0 or 1"
#endif

#if SR_ASSERTS
void sr_assert_fail(const char *file, int line);
#define SR_ASSERT(c) do { if (!(c)) { sr_assert_fail(__FILE__, __LINE__); } } while (0)
#else
#define SR_ASSERT(c) do { } while (0)
#endif

/* Compiler hints. SR_COLD: once-a-frame set-up, built for size (not the
 * once-a-line cull list: a hot caller of a cold function is slowed).
 * SR_NOINLINE: a function kept out of line so that its caller keeps its
 * registers or its frame stays off the render path's stack. SR_INLINE: one
 * inlined at each of its calls (a hot one with two callers). */
#if defined(__GNUC__)
#define SR_COLD __attribute__((cold))
#define SR_NOINLINE __attribute__((noinline))
#define SR_INLINE __attribute__((always_inline)) inline
#else
#define SR_COLD
#define SR_NOINLINE
#define SR_INLINE inline
#endif

#endif /* SR_CONFIG_H */
