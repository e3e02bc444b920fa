/*
 * sim/main.c - scanray-sim's command line: the portable core built for this
 * machine, rendering a scene blob line by line into a PNG (sim_png.c),
 * through a virtual panel (vpanel.c) or serving as a device (serve.c).
 *
 * The built-in scene (--demo) is scenes/demo.toml, compiled into the
 * program (firmware/app/sr_demo_blob.c, the boot scene). With --format rgb565 each
 * pixel goes through the RGB565 a 16-bit panel receives and is expanded
 * back to 8 bits for the PNG (sim_rgb565_to_rgb888).
 */
#include <errno.h>
#include <sys/stat.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sr_render.h"
#include "sr_scene.h"
#include "sim_png.h"
#include "vpanel.h"
#include "serve.h"
#include "sr_link.h"

#define SIM_MAX_BLOB (64u * 1024u * 1024u) /* a mesh of a million faces is about 20 MiB */
/* The release (the host tool's and the firmware's are the same). */
#define SIM_VERSION "0.1.0"

typedef struct {
    const char *scene;   /* blob path, NULL with --demo */
    const char *output;  /* PNG path */
    uint16_t width, height; /* 0: the scene's */
    int demo, rgb565, no_cull, stats;
} sim_options_t;

/* The built-in scene, generated from scenes/demo.toml at build time. */
extern const uint8_t sr_demo_blob[];
extern const uint32_t sr_demo_blob_len;

static uint8_t arena[SR_SCENE_ARENA_MAX];

static void usage(FILE *to)
{
    fprintf(to,
            "usage: scanray-sim SCENE.srb -o OUT.png [options]\n"
            "       scanray-sim --demo -o OUT.png [options]\n"
            "\n"
            "Render a compiled scene blob (scanray compile SCENE.toml -o SCENE.srb)\n"
            "with the fixed-point core, line by line, into a PNG.\n"
            "\n"
            "options:\n"
            "  -o, --output FILE      PNG to write (required)\n"
            "  --demo                 render the built-in scene (scenes/demo.toml)\n"
            "  --width W, --height H  image size (default: the scene's)\n"
            "  --format rgb888|rgb565 rgb565: what a 16-bit panel shows (default rgb888)\n"
            "  --samples N            rays per pixel, 1, 4, 9 or 16 (default: the scene's)\n"
            "  --dither, --no-dither  ordered dither of RGB565 output (default: the scene's)\n"
            "  --adaptive, --no-adaptive\n"
            "                         adaptive sampling: trace every 4th pixel of every 4th\n"
            "                         row and blend the blocks whose corners agree (default:\n"
            "                         the scene's render.adaptive; docs/adaptive.md)\n"
            "  --no-cull              no culling: every ray tests every object in full\n"
            "                         (the same image, slower)\n"
            "  --stats                print rays cast and ray-object tests to stderr (with\n"
            "                         --panel also the frame's bus bytes)\n"
            "  --panel NAME           draw through the panel driver into a virtual panel\n"
            "                         (st7789-240x240, st7789-135x240, st7789-240x320,\n"
            "                         ili9341-240x320, ssd0323-128x64) and write what its\n"
            "                         glass shows, upright as the viewer sees it\n"
            "  --rotation R           panel rotation 0..3, quarter turns clockwise\n"
            "  --progressive          with --panel: draw in interlaced passes (rows 0 mod 8\n"
            "                         each over the 8 rows below it, then 4 mod 8, 2 mod 4,\n"
            "                         the odd rows): the same final glass, a whole coarse\n"
            "                         picture after one eighth of the rows\n"
            "  --first-pass FILE      with --progressive: also write the glass as it stands\n"
            "                         after the first pass\n"
            "  --serve pty|tcp:PORT   be a device: run the firmware's command loop on a\n"
            "                         pseudo-terminal or on 127.0.0.1:PORT (no scene, no -o)\n"
            "  --panel WxH            with --serve: the panel size the device reports\n"
            "                         (default 240x240); a panel NAME serves its glass\n"
            "  --boot-frame           with --serve: draw the boot scene on the panel first,\n"
            "                         as a board does at power-up (over TCP: when the\n"
            "                         first host connects)\n"
            "  --version              print the version\n"
            "  -h, --help             this text\n"
            "\n"
            "example:\n"
            "  scanray-sim --demo -o demo.png --width 320 --height 240\n");
}

static int parse_size(const char *opt, const char *s, uint16_t *out)
{
    char *end;
    long v;
    errno = 0;
    v = strtol(s, &end, 10);
    if (errno || *s == '\0' || *end != '\0' || v < 1 || v > SR_MAX_SIZE) {
        fprintf(stderr, "scanray-sim: %s: '%s' is not a size from 1 to %d\n", opt, s, SR_MAX_SIZE);
        return -1;
    }
    *out = (uint16_t)v;
    return 0;
}

/* Read a whole file (at most SIM_MAX_BLOB bytes) into a malloc'd buffer. */
static uint8_t *read_file(const char *path, uint32_t *len)
{
    size_t cap;
    FILE *f;
    uint8_t *buf;
    size_t n;
    struct stat st;
    int have_st = stat(path, &st) == 0;
    if (have_st && S_ISDIR(st.st_mode)) {
        fprintf(stderr, "scanray-sim: %s: is a directory, not a scene blob (make one with: "
                        "scanray compile SCENE.toml -o SCENE.srb)\n", path);
        return NULL;
    }
    f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "scanray-sim: %s: %s\n", path, strerror(errno));
        return NULL;
    }
    /* a regular file's own size (plus the byte that tells a file too
     * large), else the most a blob may be */
    cap = have_st && S_ISREG(st.st_mode) && st.st_size >= 0 && (uint64_t)st.st_size < SIM_MAX_BLOB
              ? (size_t)st.st_size + 1u : SIM_MAX_BLOB + 1u;
    buf = malloc(cap);
    if (buf == NULL) {
        fclose(f);
        fprintf(stderr, "scanray-sim: out of memory\n");
        return NULL;
    }
    n = fread(buf, 1, cap, f);
    if (ferror(f)) {
        fprintf(stderr, "scanray-sim: %s: cannot read it: %s\n", path, strerror(errno));
        fclose(f);
        free(buf);
        return NULL;
    }
    fclose(f);
    if (n > SIM_MAX_BLOB) {
        fprintf(stderr, "scanray-sim: %s: larger than %u bytes, not a scene blob\n", path, SIM_MAX_BLOB);
        free(buf);
        return NULL;
    }
    if (n == cap) {
        fprintf(stderr, "scanray-sim: %s: it grew while it was read; try again\n", path);
        free(buf);
        return NULL;
    }
    *len = (uint32_t)n;
    return buf;
}

/* Load a blob file (or the built-in scene when demo != 0) into *scene,
 * with its arrays in the static arena and its meshes in the blob's buffer. Prints the reason and returns -1 on
 * failure. */
static uint8_t *loaded_blob;

static void free_loaded_blob(void)
{
    free(loaded_blob);
}

static int load_scene(sr_scene_t *scene, const char *path, int demo)
{
    uint8_t *blob;
    uint32_t len;
    int err;
    if (demo) {
        err = sr_scene_load(scene, sr_demo_blob, sr_demo_blob_len, arena, sizeof arena);
        if (err) {
            fprintf(stderr, "scanray-sim: built-in scene: %s (error %d)\n", sr_scene_strerror(err), err);
            return -1;
        }
        return 0;
    }
    blob = read_file(path, &len);
    if (blob == NULL) {
        return -1;
    }
    err = sr_scene_load(scene, blob, len, arena, sizeof arena);
    if (err) {
        free(blob);
        fprintf(stderr, "scanray-sim: %s: not a valid scene blob: %s (error %d)\n", path,
                sr_scene_strerror(err), err);
        return -1;
    }
    /* kept (reachable) until the program ends: a mesh's arrays are read
     * in place from it while the scene is drawn */
    loaded_blob = blob;
    atexit(free_loaded_blob);
    return 0;
}

typedef struct {
    sr_render_t rc;
    int rgb565;
    uint16_t *line565;
} direct_ctx_t;

static int direct_row(void *vctx, uint16_t y, uint8_t *rgb)
{
    direct_ctx_t *c = vctx;
    int err;
    uint16_t x;
    if (!c->rgb565) {
        err = sr_render_line_rgb888(&c->rc, y, rgb);
    } else {
        err = sr_render_line_rgb565(&c->rc, y, c->line565);
        for (x = 0; !err && x < c->rc.width; x++) {
            sim_rgb565_to_rgb888(c->line565[x], rgb + 3 * x);
        }
    }
    if (err) {
        fprintf(stderr, "scanray-sim: render failed at line %u (error %d)\n", y, err);
    }
    return err;
}

int main(int argc, char **argv)
{
    sim_options_t opt;
    sr_scene_t scene;
    direct_ctx_t ctx;
    uint16_t w, h;
    int i, err;
    const char *panel = NULL;
    long rotation = 0;
    const char *serve = NULL;
    long samples = 0;   /* 0: the scene's */
    int dither = -1;    /* -1: the scene's */
    int adaptive = -1;  /* -1: the scene's */
    void *corners = NULL;
    int boot_frame = 0;
    int progressive = 0;
    const char *first_pass = NULL;
    sim_vpanel_opts_t vopt;

    memset(&opt, 0, sizeof opt);
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--version")) {
            printf("scanray-sim %s (link protocol %u)\n", SIM_VERSION, (unsigned)SR_LINK_VERSION);
            return 0;
        } else if (!strcmp(a, "--demo")) {
            opt.demo = 1;
        } else if (!strcmp(a, "--no-cull")) {
            opt.no_cull = 1;
        } else if (!strcmp(a, "--dither") || !strcmp(a, "--no-dither")) {
            dither = !strcmp(a, "--dither");
        } else if (!strcmp(a, "--adaptive") || !strcmp(a, "--no-adaptive")) {
            adaptive = !strcmp(a, "--adaptive");
        } else if (!strcmp(a, "--samples")) {
            char *end;
            if (val == NULL) {
                fprintf(stderr, "scanray-sim: %s needs a value (see --help)\n", a);
                return 2;
            }
            i++;
            samples = strtol(val, &end, 10);
            if (*end || !*val || (samples != 1 && samples != 4 && samples != 9 && samples != 16)) {
                fprintf(stderr, "scanray-sim: --samples: '%s' is not 1, 4, 9 or 16\n", val);
                return 2;
            }
        } else if (!strcmp(a, "--progressive")) {
            progressive = 1;
        } else if (!strcmp(a, "--first-pass")) {
            if (val == NULL) {
                fprintf(stderr, "scanray-sim: %s needs a value (see --help)\n", a);
                return 2;
            }
            i++;
            first_pass = val;
        } else if (!strcmp(a, "--boot-frame")) {
            boot_frame = 1;
        } else if (!strcmp(a, "--stats")) {
            opt.stats = 1;
        } else if (!strcmp(a, "--panel") || !strcmp(a, "--rotation") || !strcmp(a, "--serve")) {
            char *end;
            if (val == NULL) {
                fprintf(stderr, "scanray-sim: %s needs a value (see --help)\n", a);
                return 2;
            }
            i++;
            if (!strcmp(a, "--serve")) {
                serve = val;
            } else if (!strcmp(a, "--panel")) {
                panel = val;
            } else if ((rotation = strtol(val, &end, 10)) < 0 || rotation > 3 || *end || !*val) {
                fprintf(stderr, "scanray-sim: --rotation: '%s' is not 0, 1, 2 or 3\n", val);
                return 2;
            }
        } else if (!strcmp(a, "-o") || !strcmp(a, "--output") || !strcmp(a, "--width") ||
                   !strcmp(a, "--height") || !strcmp(a, "--format")) {
            if (val == NULL) {
                fprintf(stderr, "scanray-sim: %s needs a value (see --help)\n", a);
                return 2;
            }
            i++;
            if (a[1] == 'o' || !strcmp(a, "--output")) {
                opt.output = val;
            } else if (!strcmp(a, "--width")) {
                if (parse_size(a, val, &opt.width)) {
                    return 2;
                }
            } else if (!strcmp(a, "--height")) {
                if (parse_size(a, val, &opt.height)) {
                    return 2;
                }
            } else if (!strcmp(val, "rgb888") || !strcmp(val, "rgb565")) {
                opt.rgb565 = !strcmp(val, "rgb565");
            } else {
                fprintf(stderr, "scanray-sim: --format: '%s' is not rgb888 or rgb565\n", val);
                return 2;
            }
        } else if (a[0] == '-' && a[1] != '\0') {
            fprintf(stderr, "scanray-sim: unknown option '%s' (see --help)\n", a);
            return 2;
        } else if (opt.scene == NULL) {
            opt.scene = a;
        } else {
            fprintf(stderr, "scanray-sim: more than one scene given ('%s', '%s')\n", opt.scene, a);
            return 2;
        }
    }
    if (serve != NULL) {
        /* a device renders what its host asks for: nothing to write here */
        const char *moot = opt.output != NULL ? "-o" : opt.scene != NULL ? "scene file"
                         : opt.demo ? "--demo" : opt.width ? "--width" : opt.height ? "--height"
                         : opt.rgb565 ? "--format" : opt.stats ? "--stats"
                         : opt.no_cull ? "--no-cull" : NULL;
        if (moot != NULL) {
            fprintf(stderr, "scanray-sim: --serve takes no %s: the device renders what the host "
                            "asks for (scanray capture --port ... -o OUT.png)\n", moot);
            return 2;
        }
        return sim_serve_main(serve, panel, (uint8_t)rotation, boot_frame);
    }
    if (first_pass != NULL && !progressive) {
        fprintf(stderr, "scanray-sim: --first-pass needs --progressive (a plain frame has no "
                        "passes)\n");
        return 2;
    }
    if (boot_frame) {
        fprintf(stderr, "scanray-sim: --boot-frame is for a device: give --serve pty|tcp:PORT\n");
        return 2;
    }
    if (opt.scene == NULL && !opt.demo) {
        fprintf(stderr, "scanray-sim: no scene: give SCENE.srb or --demo (see --help)\n");
        return 2;
    }
    if (opt.scene != NULL && opt.demo) {
        fprintf(stderr, "scanray-sim: give either SCENE.srb or --demo, not both\n");
        return 2;
    }
    if (opt.output == NULL) {
        fprintf(stderr, "scanray-sim: no output: give -o OUT.png (see --help)\n");
        return 2;
    }
    if (load_scene(&scene, opt.scene, opt.demo)) {
        return 2;
    }
    /* the options override the scene's render settings for every path */
    if (samples) {
        scene.samples = (uint8_t)samples;
    }
    if (dither >= 0) {
        scene.flags = (uint8_t)(dither ? (scene.flags | SR_SCENE_DITHER) : (scene.flags & ~SR_SCENE_DITHER));
    }
    if (adaptive >= 0) {
        scene.flags = (uint8_t)(adaptive ? (scene.flags | SR_SCENE_ADAPTIVE)
                                         : (scene.flags & ~SR_SCENE_ADAPTIVE));
    }
    if (panel != NULL) {
        if (!sim_vpanel_known(panel)) {
            fprintf(stderr, "scanray-sim: --panel: '%s' is not a known panel; known panels:\n", panel);
            sim_vpanel_list();
            return 2;
        }
        vopt.no_cull = opt.no_cull;
        vopt.progressive = progressive;
        vopt.stats = opt.stats;
        vopt.first_pass = first_pass;
        return sim_vpanel_render(&scene, panel, (uint8_t)rotation, opt.width, opt.height,
                                 &vopt, opt.output) ? 1 : 0;
    }
    if (progressive || first_pass != NULL) {
        fprintf(stderr, "scanray-sim: %s is for a panel: give --panel NAME\n",
                progressive ? "--progressive" : "--first-pass");
        return 2;
    }
    w = opt.width ? opt.width : scene.width;
    h = opt.height ? opt.height : scene.height;
    err = sr_render_begin(&ctx.rc, &scene, w, h);
    if (err) {
        fprintf(stderr, "scanray-sim: cannot render this scene at %ux%u (error %d)\n", w, h, err);
        return 2;
    }
    sr_render_set_culling(&ctx.rc, !opt.no_cull);
    if (scene.flags & SR_SCENE_ADAPTIVE) {
        /* room for every corner row of the frame (two would do, top to
         * bottom; the pixels are the same) */
        uint32_t bytes = SR_ADAPTIVE_ROW_BYTES(w) * SR_ADAPTIVE_COLUMNS(h);
        corners = malloc(bytes);
        if (corners == NULL || sr_render_set_adaptive(&ctx.rc, 1, corners, bytes) != 0) {
            fprintf(stderr, "scanray-sim: out of memory\n");
            return 1;
        }
    }
    ctx.rgb565 = opt.rgb565;
    ctx.line565 = malloc((size_t)w * sizeof(uint16_t));
    if (ctx.line565 == NULL) {
        fprintf(stderr, "scanray-sim: out of memory\n");
        return 1;
    }
    err = sim_png_write(opt.output, w, h, direct_row, &ctx);
    free(ctx.line565);
    free(corners);
    if (!err && opt.stats) {
        fprintf(stderr, "pixels: %lu\nrays: %lu\ntests: %lu\n", (unsigned long)w * h,
                (unsigned long)ctx.rc.rays, (unsigned long)ctx.rc.tests);
    }
    return err ? 1 : 0;
}
