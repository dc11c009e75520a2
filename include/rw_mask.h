/* rw_mask.h - sea/land and breaking-wave (foam) masks from HSV planes.
 *
 * Paper, "Sea Water and Wave Segmentation": land (non-water) and foam are
 * both excluded from the fusion; the union of the two is the paper's
 * combined mask. Per frame and pixel (hue in degrees/2, S and V 0..255):
 *   water = hue in [hue_min, hue_max] (wrapping when min > max)
 *           and S >= sat_min and V >= val_min
 *   foam  = S <= foam_sat_max and V >= foam_val_min
 * The shoreline needs a steady sea/land split, not one that flickers with
 * passing foam, so a persistent score per pixel (uint16 Q8, 0..65280) is an
 * exponential average of (water or foam) with gain k = 256 / (tau * fps)
 * in Q8 (at least 1), rounded half up:
 *   score += ((target - score) * k + 128) >> 8
 * sea = score >= 50 %. A pixel is valid for the fusion in a frame when it
 * is persistent sea, water now, and not foam now.
 */
#ifndef RW_MASK_H
#define RW_MASK_H

#include <stdint.h>

#include "rw_arena.h"

typedef struct {
    uint8_t hue2_min, hue2_max; /* degrees / 2 */
    uint8_t sat_min, val_min;
    uint8_t foam_sat_max, foam_val_min;
    int32_t gain_q8; /* 256 = no memory */
} rw_mask_params;

typedef struct {
    int w, h;
    int started;
    uint16_t *score;             /* persistent sea score, Q8 */
    uint8_t *sea;                /* 1 = persistent sea */
    uint8_t *valid;              /* 1 = counts in the fusion this frame */
    uint8_t *foam;               /* 1 = foam this frame */
    uint8_t *water;              /* 1 = water this frame */
    long n_sea, n_foam, n_valid; /* counts of the last frame */
    int simd;                    /* 1: the AVX2 build of the kernel (set by the layout when the CPU
                         has it; 0 = the baseline build, same bits) */
} rw_mask;

void rw_mask_layout(rw_mask *m, rw_arena *a, int w, int h);
void rw_mask_reset(rw_mask *m);
/* From config units (degrees, 0..1, seconds, frames/s). */
void rw_mask_params_from(rw_mask_params *p, double hue_min_deg, double hue_max_deg, double sat_min,
                         double val_min, double foam_sat_max, double foam_val_min, double memory_s,
                         double fps);
void rw_mask_update(rw_mask *m, const uint8_t *hue2, const uint8_t *sat, const uint8_t *val,
                    const rw_mask_params *p);
/* rw_mask_update in two parts, for row bands: rows y0 .. y1 - 1 (every
 * pixel reads and writes only itself, so bands may run at the same time),
 * their sea, foam and valid counts into cnt; then, once, the frame's
 * counts (the bands' sums). */
void rw_mask_rows(rw_mask *m, const uint8_t *hue2, const uint8_t *sat, const uint8_t *val,
                  const rw_mask_params *p, int y0, int y1, long cnt[3]);
void rw_mask_done(rw_mask *m, long n_sea, long n_foam, long n_valid);

#endif
