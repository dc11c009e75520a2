/* rw_motion.h - the camera's own motion between two frames: one global
 * image translation (gimbal jitter, the slow yaw or drift of a hovering
 * drone), estimated from the image so that land and the whole water surface
 * stop looking as if they move.
 *
 * Convention as the flow's: frame 0 at (x, y) matches frame 1 at
 * (x + dx, y + dy) for points that do not move on the ground.
 *
 * Method (docs/motion.md has the reasons and the measured accuracy):
 *   1. a pyramid of both frames by 2x2 box averaging (levels 1 .. top);
 *   2. on the top (coarsest) level, an exhaustive integer search of
 *      +-radius pixels for the smallest mean absolute difference over the
 *      "still" pixels (land, when enough of it is in view: 90 % of a block
 *      not sea), refined to sub-pixel by a parabola through the neighbours;
 *   3. on every level from the top down to the full frame, frame 1 shifted
 *      by the estimate (bilinear, one set of weights for the whole image),
 *      and per block of 16 x 16 pixels the Lucas-Kanade translation
 *      increment from the integer sums of Ix^2, Ix Iy, Iy^2, Ix It, Iy It;
 *      the estimate moves by the median of the increments over the
 *      textured still blocks. Water moves by itself, so with a sea mask
 *      only still blocks vote, and fewer than min_land_blocks of them (in
 *      view, or textured enough to vote on the full frame) give no
 *      estimate at all: (0, 0), blocks_used 0. Without a mask every block
 *      votes and the still part must be the majority.
 * The pixel loops are integer (Q8 frames, int64 sums); each block's 2x2
 * solve and the median are in double, once per block (no division per
 * pixel). Memory: two pyramids (1/3 frame each) and a shifted frame,
 * laid out once.
 */
#ifndef RW_MOTION_H
#define RW_MOTION_H

#include <stdint.h>

#include "rw_arena.h"
#include "rw_runner.h"

#define RW_MOTION_MAX_LEVELS 4
#define RW_MOTION_BLOCK 16
/* A run over fewer pixels than this stays in one band: below it, handing
 * the bands out (waking a worker, its caches filling) costs more than the
 * band saves (the measurement is in the commit that set it). */
#define RW_MOTION_BAND_MIN_PX 65536

typedef struct {
    int radius_px;       /* search range at full resolution, px (1 .. 64) */
    int min_land_blocks; /* fewer still blocks than this: no estimate */
} rw_motion_params;

typedef struct {
    int w, h;
    int top; /* coarsest level index (0 = full frame) */
    int lw[RW_MOTION_MAX_LEVELS], lh[RW_MOTION_MAX_LEVELS];
    uint16_t *p0[RW_MOTION_MAX_LEVELS], *p1[RW_MOTION_MAX_LEVELS]; /* [0]: the caller's */
    uint16_t *shifted;           /* frame 1 shifted by the estimate (level size); scratch */
    uint8_t *still;              /* per block of the full frame: 1 = still (land) */
    int bw, bh;                  /* blocks across and down (full frame) */
    double *bdx, *bdy, *scratch; /* per-block increments */
    /* result of the last call */
    double dx, dy;    /* px, full resolution */
    int blocks_used;  /* blocks that voted on the full frame */
    int used_land;    /* 1: only still blocks voted */
    double spread_px; /* median absolute deviation of the votes */
    int simd;         /* AVX2 build of the block sums (same bits); layout sets it */
    /* row bands: the pyramid, the still blocks, the shifted frame and the
     * blocks' sums run as nbands bands through runner (NULL: serially);
     * each block's result goes to its own slot and the votes are taken in
     * block order, so the estimate has the same bits for any nbands */
    const rw_runner *runner;
    int nbands;
    long band_min_px; /* RW_MOTION_BAND_MIN_PX; tests lower it */
    uint8_t *blk_ok;  /* per block of the level: its vote is in bdx, bdy[block] */
    int band_still[RW_MAX_BANDS];
} rw_motion;

void rw_motion_params_default(rw_motion_params *p);
/* Lay out for w x h frames and a search range of radius_px. */
void rw_motion_layout(rw_motion *m, rw_arena *a, int w, int h, int radius_px);
/* Run the estimate's pixel loops as nb row bands through r (after layout;
 * NULL or nb <= 1: serially, the layout's default). */
void rw_motion_set_bands(rw_motion *m, const rw_runner *r, int nb);
/* Translation from f0 to f1 (w x h, Q8 grey as rw_flow's prepared frames).
 * sea (w x h, nonzero = water; NULL = none known) marks the pixels that may
 * move by themselves. Writes m->dx, m->dy and the quality fields. */
int rw_motion_estimate(rw_motion *m, const uint16_t *f0, const uint16_t *f1, const uint8_t *sea,
                       const rw_motion_params *p);
/* f1 shifted by a constant sub-pixel (dx, dy): out(x, y) = f1(x + dx, y + dy)
 * bilinear (weights Q8 from the fraction, rounded), edge pixels replicated.
 * Exposed for tests. */
void rw_motion_shift(const uint16_t *f1, int w, int h, double dx, double dy, uint16_t *out);

#endif
