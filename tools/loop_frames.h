/* loop_frames.h - the synthetic frames ripwatch-bench and ripwatch-loop push
 * through the frame loop: a textured sea drifting by (DRIFT_U, DRIFT_V) px
 * per frame over a static beach (the bottom quarter), YUV 4:2:0 at the
 * working size, so the true flow over `step` frames is known. Included by
 * each of the two programs (every .c file in tools/ is a program of its own). */
#ifndef LOOP_FRAMES_H
#define LOOP_FRAMES_H

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "rw_frame.h"

#define DRIFT_U 0.2
#define DRIFT_V -0.3

static double tex(double x, double y)
{
    return 20 * sin(x * 0.37 + sin(y * 0.11)) * cos(y * 0.29) + 12 * sin(x * 0.093 - y * 0.071);
}

/* Frame k: sand in the bottom quarter, water above drifting by (0.2, -0.3) px/frame. */
static void make_frame(uint8_t *y, uint8_t *cb, uint8_t *cr, int w, int h, int k)
{
    int shore = h * 3 / 4;
    for (int j = 0; j < h; j++)
        for (int i = 0; i < w; i++) {
            double v;
            if (j >= shore)
                v = 170 + 0.5 * tex(i, j);
            else
                v = 90 + tex(i - DRIFT_U * k, j - DRIFT_V * k);
            y[j * w + i] = (uint8_t)(v < 16 ? 16 : v > 235 ? 235 : v);
        }
    int cw = (w + 1) / 2, ch = (h + 1) / 2;
    for (int j = 0; j < ch; j++)
        for (int i = 0; i < cw; i++) {
            int sand = 2 * j >= shore;
            cb[j * cw + i] = sand ? 100 : 150;
            cr[j * cw + i] = sand ? 140 : 100;
        }
}

/* nf frames 0 .. nf - 1 of w x h, their planes in one block: *yuv (free it)
 * and *fr (free it). Returns 0, or -1 when the memory cannot be had. */
static int make_frames(int w, int h, int nf, uint8_t **yuv, rw_frame **fr)
{
    size_t n = (size_t)w * h, nc = (size_t)((w + 1) / 2) * ((h + 1) / 2);
    *yuv = malloc((n + 2 * nc) * (size_t)nf);
    *fr = calloc((size_t)nf, sizeof **fr);
    if (!*yuv || !*fr)
        return -1;
    for (int k = 0; k < nf; k++) {
        uint8_t *base = *yuv + (n + 2 * nc) * (size_t)k;
        make_frame(base, base + n, base + n + nc, w, h, k);
        (*fr)[k] = (rw_frame){.fmt = RW_PIX_YUV420,
                              .width = w,
                              .height = h,
                              .plane = {base, base + n, base + n + nc},
                              .stride = {w, (w + 1) / 2, (w + 1) / 2}};
    }
    return 0;
}

#endif
