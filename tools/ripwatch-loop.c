/* ripwatch-loop - the frame loop on synthetic frames, one thread, the core
 * only (no decoder, no OS service but the clock): a fixed workload for
 * counting instructions (valgrind's callgrind on x86-64, QEMU's execution
 * log on AArch64: tools/budget.py) and for timing the loop on a board.
 *
 * usage: ripwatch-loop [--size W H] [--warm N] [--frames N] [--fps F]
 *
 * Builds the pipeline for a W x H input at its own working size (default
 * 480x270, the configuration's defaults otherwise, F frames/s: 30), pushes
 * `warm` frames (default 16: the step's history, a shoreline update, the
 * caches), then `frames` more (default 30: two shoreline updates at the
 * default [shore] interval of 15), and prints the latter's mean ms per
 * frame. The frames are a textured sea drifting by (0.2, -0.3) px per
 * frame over a beach (the bottom quarter), YUV 4:2:0, all made before the
 * first push. The measured pushes lie between the calls of
 * rw_loop_mark(1) and rw_loop_mark(2), which the counters look for. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rw_config.h"
#include "rw_error.h"
#include "rw_pipeline.h"

#include "loop_frames.h"

/* The counters' markers: the pushes counted run between mark(1) and mark(2). */
__attribute__((noinline)) void rw_loop_mark(int which);
__attribute__((noinline)) void rw_loop_mark(int which)
{
    __asm__ volatile("" : : "r"(which) : "memory");
}

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

static int arg_int(const char *s, int lo, int hi, int *out)
{
    char *end;
    long v = strtol(s, &end, 10);
    if (*end || v < lo || v > hi)
        return 0;
    *out = (int)v;
    return 1;
}

int main(int argc, char **argv)
{
    int w = 480, h = 270, warm = 16, frames = 30;
    double fps = 30;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int ok = 0;
        if (!strcmp(a, "--size") && i + 2 < argc)
            ok = arg_int(argv[i + 1], 16, 4096, &w) && arg_int(argv[i + 2], 16, 4096, &h), i += 2;
        else if (!strcmp(a, "--warm") && i + 1 < argc)
            ok = arg_int(argv[++i], 3, 100000, &warm);
        else if (!strcmp(a, "--frames") && i + 1 < argc)
            ok = arg_int(argv[++i], 1, 100000, &frames);
        else if (!strcmp(a, "--fps") && i + 1 < argc)
            fps = strtod(argv[++i], NULL), ok = fps >= 0.1 && fps <= 1000;
        if (!ok) {
            fprintf(stderr,
                    "usage: ripwatch-loop [--size W H] [--warm N] [--frames N] [--fps F]\n");
            return 2;
        }
    }
    rw_config cfg;
    rw_config_defaults(&cfg);
    cfg.max_side = w > h ? w : h;
    size_t need = rw_pipeline_need(&cfg, w, h, fps);
    int nf = warm + frames;
    void *block = malloc(need);
    uint8_t *yuv;
    rw_frame *fr;
    rw_pipeline *p;
    if (!block || make_frames(w, h, nf, &yuv, &fr)) {
        fprintf(stderr, "ripwatch-loop: cannot allocate for %dx%d\n", w, h);
        return 1;
    }
    for (size_t o = 0; o < need; o += 4096) /* every page touched before the timing */
        ((volatile char *)block)[o] = 0;
    int rc = rw_pipeline_init(&p, block, need, &cfg, w, h, fps);
    if (rc != RW_OK) {
        fprintf(stderr, "ripwatch-loop: cannot set up %dx%d: %s\n", w, h, rw_strerror(rc));
        return 1;
    }
    for (int k = 0; k < warm; k++)
        rw_pipeline_push(p, &fr[k]);
    rw_loop_mark(1);
    double t0 = now_ms();
    for (int k = warm; k < nf; k++)
        rw_pipeline_push(p, &fr[k]);
    double t = now_ms() - t0;
    rw_loop_mark(2);
    printf("%dx%d: %d frames after %d, %.3f ms per frame (%.1f frames/s), block %.1f MB\n", w, h,
           frames, warm, t / frames, 1e3 * frames / t, need / 1e6);
    free(fr);
    free(yuv);
    free(block);
    return 0;
}
