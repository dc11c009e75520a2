/* rw_fusion.h - temporal fusion: the rip likelihood per pixel.
 *
 * Paper, "Rip Current Detection": a pixel scores a hit in a frame when it is
 * valid (sea, water, not foam), its flow f is faster than a noise floor and
 * within +-theta of the offshore unit vector o. The test is integer only:
 *   d  = f . o                  Q24 (f Q10, o Q14 unit vector)
 *   ff = |f|^2                  Q20
 *   hit = d > 0  and  ff >= floor^2  and  d^2 >= (c2 * ff) << 12
 * with c2 = round(cos^2(theta) * 2^16) computed once; both sides are Q48
 * and below 2^62, so int64 holds them with no rounding at all.
 * Likelihood = hits / frames, over the whole clip (uint32 counts) or over a
 * sliding window of the last N frames kept exactly as N bit planes (one bit
 * per pixel per frame) and a running count. The 8-bit likelihood is
 * round(255 hits / frames), with the division replaced by one reciprocal
 * per call (Q24).
 * Each hit also adds its flow (Q8, saturating int32) to a per-pixel sum, and
 * every valid frame adds its flow to a second sum with a count, so regions
 * can report the direction of their hits and their mean current (speed and
 * heading of the time-mean flow, free of the bias of counting only the
 * frames that flowed offshore); in window mode the sums and the count decay
 * by 2^-k per frame with 2^k ~ N.
 */
#ifndef RW_FUSION_H
#define RW_FUSION_H

#include <stdint.h>

#include "rw_arena.h"
#include "rw_fixed.h"

typedef struct {
    int w, h;
    int window; /* frames counted, 0 = whole clip */
    int cap;    /* frames the bit planes hold (window <= cap) */
    int decay_shift;
    uint32_t *hits; /* w*h */
    uint8_t *bits;  /* window: N planes of ceil(w*h/8) bytes */
    size_t plane_bytes;
    int plane;                /* next plane to overwrite */
    long frames;              /* frames fused (in the window: at most N) */
    long total;               /* frames fused since reset */
    int32_t *sum_x, *sum_y;   /* Q8 flow sums of hits */
    int32_t *mean_x, *mean_y; /* Q8 flow sums of every valid frame (the mean current) */
    int32_t *n_valid;         /* valid frames summed there, Q8 (256 per frame) */
    uint32_t c2_q16;
    int64_t floor2_q20;
    long last_hits;
    int simd; /* the AVX2 build of the per-pixel run (same bits); reset sets it */
} rw_fusion;

void rw_fusion_layout(rw_fusion *f, rw_arena *a, int w, int h, int window_frames);
/* half_angle in degrees; floor in px per flow step. */
void rw_fusion_reset(rw_fusion *f, double half_angle_deg, double floor_px);
/* One frame: u, v flow (Q10), ox, oy offshore (Q14), valid mask. */
void rw_fusion_add(rw_fusion *f, const rw_qf_t *u, const rw_qf_t *v, const rw_q14_t *ox,
                   const rw_q14_t *oy, const uint8_t *valid);
/* The single-pixel test (exposed for tests). */
int rw_fusion_hit(int32_t fx, int32_t fy, int32_t ox, int32_t oy, uint32_t c2_q16,
                  int64_t floor2_q20);
/* Change the sliding window to `frames` (1 .. cap, the length the memory
 * was laid out for): the hits are recounted from the bit planes, so the
 * likelihood is exact at once. RW_ERANGE outside that range or in clip
 * mode. */
int rw_fusion_set_window(rw_fusion *f, int frames);
/* Move everything accumulated so that pixel (x, y) holds what (x + sx,
 * y + sy) held (0 where that is outside): the camera moved, the ground did
 * not (rw_pipeline's re-anchoring). Rare: O(w h (window + 6)). */
void rw_fusion_shift(rw_fusion *f, int sx, int sy);
/* 8-bit likelihood at working resolution. */
void rw_fusion_likelihood(const rw_fusion *f, uint8_t *out);

#endif
