/* rw_regions.h - rip regions: threshold the likelihood, 8-connected
 * components (breadth-first with a preallocated queue), minimum area,
 * statistics per region. Runs at output time, not per frame. */
#ifndef RW_REGIONS_H
#define RW_REGIONS_H

#include <stdint.h>

#include "rw_arena.h"

typedef struct {
    int area_px;           /* working-resolution pixels */
    double cx, cy;         /* centroid, working-resolution pixels */
    int x0, y0, x1, y1;    /* bounding box, inclusive */
    double mean_l, peak_l; /* likelihood 0..1 */
    double dir_deg;        /* mean flow direction in the image: 0 = towards the
                              image top, 90 = right (mode share: of the hits;
                              mode current: of the mean current, without a
                              lookup table only) */
    double speed_px;       /* its mean speed, px per flow step */
    int label;             /* 1-based label in the label image */
    /* [fusion] mode current, from the cells under the region (the flow's
     * units, px or m, per flow step; 0 in mode share) */
    double z_peak, z_mean;   /* evidence: the cells' largest and pixel-weighted mean */
    double cur_w, cur_sigma; /* mean offshore current and its uncertainty (1 sigma) */
    double cur_x, cur_y;     /* mean current vector */
    double cur_neff;         /* effective independent samples of the best cell */
    double aspect;           /* its extent across the shore over that along it (standard
                                deviations of its pixels' positions, ground metres with a
                                pose); INFINITY when unknown */
} rw_region;

typedef struct {
    int w, h;
    int32_t *label; /* w*h, 0 = none */
    int32_t *queue; /* w*h: pixels as x | y << 16 (w, h below 32768) */
    int max_regions;
    rw_region *reg; /* max_regions */
    int n;
} rw_regions;

void rw_regions_layout(rw_regions *r, rw_arena *a, int w, int h, int max_regions);
/* lik: 8-bit likelihood; sum_x/sum_y: per-pixel flow sums of hits (may be
 * NULL); hits: per-pixel hit counts (may be NULL). Keeps the largest
 * max_regions components of at least min_area pixels, largest first. */
int rw_regions_find(rw_regions *r, const uint8_t *lik, int threshold8, int min_area,
                    const int32_t *sum_x, const int32_t *sum_y, const uint32_t *hits);

/* The same, split at cores: with core8 > threshold8 the components at or
 * above core8 of at least min_area pixels are cores, and a component at
 * or above threshold8 that holds several is divided among them (each pixel
 * to the core that reaches it first through the component, breadth first):
 * two rips whose heads touch offshore stay two. core8 <= threshold8: no
 * split (rw_regions_find). Labels run in the order components are met. */
int rw_regions_find_split(rw_regions *r, const uint8_t *lik, int threshold8, int core8,
                          int min_area, const int32_t *sum_x, const int32_t *sum_y,
                          const uint32_t *hits);

#endif
