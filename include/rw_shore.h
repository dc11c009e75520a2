/* rw_shore.h - shoreline and offshore direction from a sea/land mask.
 *
 * Pipeline (paper, "The Estimation of Local Offshore Direction"):
 *   1. Gaussian blur of the binary sea mask (5x5 binomial, integer, exact).
 *   2. Canny on the blurred mask: Sobel gradient, non-maximum suppression
 *      (direction quantised with integer tan(22.5deg) comparisons), double
 *      threshold and hysteresis -> shoreline points.
 *   3. Fallback: land pixels on the image border are also shoreline seeds
 *      (the land lies behind them); when no Canny point is found at all, the
 *      whole image edge on the land side is used (the paper's "bottom edge").
 *      The land side is detected (the border with the most land) or given.
 *   4. Exact Euclidean distance transform to the seeds in linear time
 *      (Felzenszwalb-Huttenlocher lower envelope of parabolas; envelope
 *      intersections kept as exact fractions and compared by
 *      cross-multiplication, so no division).
 *   5. Offshore direction = normalised central-difference gradient of the
 *      distance, kept only on sea pixels, as Q14 unit vectors.
 *
 * Memory: everything comes from the arena at layout time; rw_shore_update()
 * allocates nothing. It is meant to run every few frames, not per pixel per
 * frame, but it has no division either, and its results are integers
 * (rw_isqrt64 seeds its exact integer root with a double's).
 */
#ifndef RW_SHORE_H
#define RW_SHORE_H

#include <stdint.h>

#include "rw_arena.h"
#include "rw_fixed.h"

enum { RW_SIDE_AUTO = 0, RW_SIDE_BOTTOM, RW_SIDE_TOP, RW_SIDE_LEFT, RW_SIDE_RIGHT };

typedef struct {
    int canny_low;  /* hysteresis thresholds on the Sobel magnitude |gx|+|gy| */
    int canny_high; /* of the blurred 0/255 mask (3x3 Sobel: range 0..1530) */
    int land_side;  /* RW_SIDE_*: AUTO detects it from the mask */
} rw_shore_params;

typedef struct {
    int w, h;
    /* outputs, w*h each */
    rw_q14_t *off_x, *off_y; /* offshore unit vector (Q14); 0,0 where undefined */
    uint8_t *edge;           /* 1 = shoreline seed (Canny point or fallback) */
    uint32_t *dist2;         /* squared distance to the nearest seed, px^2 */
    /* summary of the last update */
    int n_canny;       /* Canny shoreline points found */
    int n_seeds;       /* all seeds, fallback included */
    int side_used;     /* RW_SIDE_* the fallback used */
    int used_fallback; /* 1 when the land-side edge was added */
    /* scratch (private) */
    uint8_t *blur;
    int16_t *gx, *gy;
    uint16_t *mag;
    int32_t *stack;
    int32_t *env_v;  /* envelope parabola positions, max(w,h) */
    int64_t *env_zn; /* envelope boundaries as fractions zn/zd */
    int64_t *env_zd;
    uint32_t *line_f, *line_d; /* 1-D transform input/output, max(w,h) */
    uint32_t *dq_rows;         /* distance in Q8 px, 3 rows of w (gradient window) */
    long cap_n;                /* capacity: cells */
    int cap_m;                 /* capacity: cells per side */
} rw_shore;

/* Assign buffers for a w x h mask (measuring arena: only counts).
 * 1 <= w, h <= RW_SHORE_MAX_DIM; other sizes lay out nothing (w = h = 0) and
 * rw_shore_update() then returns RW_EINVAL, as it does after a layout from an
 * arena that was too small. */
#define RW_SHORE_MAX_DIM 23170 /* keeps (w-1)^2 + (h-1)^2 below RW_EDT_INF */
void rw_shore_layout(rw_shore *s, rw_arena *a, int w, int h);

/* Buffers for rasters of varying size (the ground raster of the lookup
 * table): at most cap_cells cells and cap_side per side; set the size of
 * each use with rw_shore_resize (RW_ERANGE if it does not fit). */
void rw_shore_layout_cap(rw_shore *s, rw_arena *a, long cap_cells, int cap_side);
int rw_shore_resize(rw_shore *s, int w, int h);

/* Structures (jetties, groynes, piers, detached breakwaters, moored boats)
 * are not coast for the offshore direction: from a mask with 0 = land,
 * 1 = sea, 2 = not seen, write coast (w*h, 1 = sea for rw_shore_update, 0 =
 * coast) where the coast is the land left by a morphological opening with
 * a (2r+1)^2 square (land narrower than 2r+1 cells goes: a jetty, but not
 * a beach; cells not seen count as land in the opening, so the edge of the
 * view does not erode the beach), in the connected pieces that touch the
 * view's edge (a headland stays; a detached breakwater, a boat or a patch
 * of smooth water that the masks missed, wholly inside the view, goes). Land not kept counts as sea for the
 * direction (it is still not water: the fusion's validity comes from the
 * masks). Box counts exact in integers; the pieces by a breadth-first
 * search; scratch from s (mag, stack, blur), so call it before
 * rw_shore_update. *n_struct gets the land cells removed. r = 0 copies.
 * sea3 may also hold 3: land on the land side's edge of the view (an
 * anchor). When any cell is 3, a piece is coast only if it also holds an
 * anchor: land that meets the view's edge only beside the sea (smooth
 * water inside the surf zone that the masks missed, running out of the
 * frame at its side) goes too. Without anchors, the edge alone decides.
 * coast must not be sea3. */
int rw_shore_coast(rw_shore *s, const uint8_t *sea3, int r, uint8_t *coast, long *n_struct);

/* The side of the view with the most land on its edge (RW_SIDE_*), the
 * rule rw_shore_update uses when land_side is RW_SIDE_AUTO. */
int rw_shore_land_side(const uint8_t *sea, int w, int h);

/* sea: w*h bytes, nonzero = sea (water or foam), 0 = land.
 * Returns 0, or RW_EINVAL for bad parameters. */
int rw_shore_update(rw_shore *s, const uint8_t *sea, const rw_shore_params *p);

/* rw_shore_update in RW_SHORE_STEPS steps of similar work, for a caller
 * that spreads one update over frames: steps 0 .. RW_SHORE_STEPS - 1 in
 * order with the same sea and parameters (the caller keeps sea unchanged
 * in between) give exactly rw_shore_update's result. Step 0: blur and
 * Sobel; 1: Canny's suppression and hysteresis, the seeds (n_canny,
 * n_seeds, side_used, used_fallback, edge are final after it); 2 and 3: the
 * distance's columns and rows (dist2); 4: the offshore vectors (off_x,
 * off_y change only in this step). */
#define RW_SHORE_STEPS 5
int rw_shore_update_step(rw_shore *s, const uint8_t *sea, const rw_shore_params *p, int step);

/* Building blocks, exposed for tests. */
/* 5x5 binomial blur, clamp-to-edge, rounded half up; tmp holds w*h values;
 * dst may be src. */
void rw_blur5_u8(const uint8_t *src, uint8_t *dst, uint16_t *tmp, int w, int h);
/* Squared EDT in place: d[i] = 0 at seeds, RW_EDT_INF elsewhere on input.
 * Exact; with no seed at all every value stays RW_EDT_INF. scratch is an
 * rw_shore laid out for at least max(w, h) (its env_* and line_* buffers). */
#define RW_EDT_INF 0x3fffffffu
void rw_edt2(uint32_t *d, int w, int h, rw_shore *scratch);

#endif
