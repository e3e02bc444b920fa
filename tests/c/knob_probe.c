/*
 * knob_probe.c - reports what the core does under the compile-time knobs
 * it was built with, by behaviour, not by reading the macros back: the
 * largest count of each object kind the loader accepts, the largest image
 * width sr_render_begin accepts, whether culling starts on, whether
 * SR_ASSERT fires. tests/test_config_knobs.py builds it with each knob set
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
        default: rec_triangle(&w); break;
        }
    }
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
    SR_ASSERT(0);
    printf("SR_ASSERTS %d\n", assert_fired);
    return 0;
}
