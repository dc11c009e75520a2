/* rw_activity.h - water without colour: water moves and flickers, land is
 * still once the camera's motion is taken out.
 *
 * Per pixel of the anchor frame (rw_pipeline's camera-motion compensation:
 * the frame is resampled by the camera's offset before it is counted), the
 * temporal variance of the grey level over the last tau frames,
 *   m1 = EMA(I), m2 = EMA(I^2), var = m2 - m1^2
 * with each frame's mean level moved to 128 first (an exposure change or a
 * cloud over the whole view is not local change),
 * (exponential averages with gain 1/tau). Land is still: its variance is
 * the sensor noise (about 1 grey^2 on the synthetic clips). Water is not:
 * swell shading sweeps over it, foam and ripples move, glitter flickers
 * (5th percentile 6 grey^2 on the same clips, even overcast). The
 * histogram of log2(var) (16 bins per octave) is split in two by Otsu's
 * method; the variable class is water. eta = between-class / total
 * variance of that split (0..1) says how clear it is.
 *
 * Fixed point: I in Q8 (after the bilinear resampling), m1 Q8 (uint16), m2
 * in grey^2 Q8 (uint32, <= 65025 * 256 < 2^24), the EMA updates in int64
 * with round half up; log2 by count-leading-zeros and 4 mantissa bits;
 * the 256-bin statistics in double.
 */
#ifndef RW_ACTIVITY_H
#define RW_ACTIVITY_H

#include <stdint.h>

#include "rw_arena.h"

typedef struct {
    int w, h;
    uint16_t *m1;      /* mean grey, Q8 */
    uint32_t *m2;      /* mean grey^2, Q8 */
    uint16_t *in;      /* scratch: the frame in Q8 */
    uint16_t *aligned; /* scratch: the frame in the anchor's coordinates */
    uint8_t *seen;     /* 1 = the pixel has been in view */
    uint8_t *sea;      /* 1 = variable (water), after rw_activity_classify */
    int32_t gain_q16;  /* 65536 / tau */
    int simd;          /* 1: the AVX2 build of the running means (set by the layout when
                          the CPU has it; 0 = the baseline build, same bits) */
    long frames;       /* frames averaged */
    int thr_bin;       /* log2 bins above this are water */
    double eta;        /* separation of the last split */
    long n_sea;
} rw_activity;

void rw_activity_layout(rw_activity *a, rw_arena *ar, int w, int h);
void rw_activity_reset(rw_activity *a, double tau_frames);
/* One grey frame (w x h, 8 bit), seen at offset (cx, cy) from the anchor:
 * anchor pixel q is pixel q + c of this frame. */
void rw_activity_update(rw_activity *a, const uint8_t *grey, double cx, double cy);
/* Split the variances: sets thr_bin, eta, sea, n_sea (anchor coordinates;
 * pixels never in view are not water). */
void rw_activity_classify(rw_activity *a);
/* The anchor moved: pixel q now holds what q + (sx, sy) held. */
void rw_activity_shift(rw_activity *a, int sx, int sy);
/* 16 log2(v) for v >= 1 (exposed for tests), 4 mantissa bits, 0 for v 0. */
int rw_log2_bin(uint32_t v);
/* Otsu on a 256-bin histogram (exposed for tests): the bin t such that
 * bins <= t are one class; *eta the separation. */
int rw_otsu(const uint32_t hist[256], double *eta);

#endif
