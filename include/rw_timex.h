/* rw_timex.h - the coastal-imaging cue: the time-averaged image of breaking
 * (Argus "timex" of the foam mask) and the gaps a rip channel cuts in its
 * bright band (docs/evidence.md).
 *
 * Waves break over the bar and at the shore, so averaged over minutes the
 * foam draws a bright band along the coast; over a rip channel the water is
 * deeper, fewer waves break, and the band has a gap. Per pixel (anchor
 * coordinates) the module keeps the share of frames in which the pixel was
 * foam, over the clip or the same exponential window as the mean current:
 *   nf  foam frames    Q8 (256 per frame), decaying
 *   ns  frames seen    Q8
 * F = nf / ns. The gap score at pixel p looks along the local shore (the
 * offshore unit vector turned by 90 degrees) over `reach` pixels each
 * side: G = min(mean F on the left, mean F on the right) - F(p), at least
 * 0 (a side with fewer than half its pixels seen gives G = 0). A pixel in
 * a gap of the band has brighter band on both sides alongshore; the trough
 * between two bands, which runs alongshore, does not.
 * Fixed point: counts uint32 (at most 2^(ds + 8), or 2^31 frames x 256 in
 * clip mode: saturated); F in Q8 (0..256) with one Q16 reciprocal per
 * pixel from a table of ns >> k (no division); walking the line in Q16
 * coordinates from the Q14 vector, nearest pixel, in the frame only.
 * Memory: rw_timex_layout() from an arena; nothing else allocates.
 */
#ifndef RW_TIMEX_H
#define RW_TIMEX_H

#include <stdint.h>

#include "rw_arena.h"
#include "rw_fixed.h"

typedef struct {
    int w, h;
    int decay_shift; /* 0 = whole clip */
    uint32_t *nf, *ns;
    uint16_t *frac; /* F in Q8 (0..256), from rw_timex_fraction; 0xFFFF = not seen */
    long frames;
} rw_timex;

void rw_timex_layout(rw_timex *t, rw_arena *a, int w, int h, int window);
void rw_timex_reset(rw_timex *t);
/* One frame: foam and seen (0/1 per pixel), anchor pixels. */
void rw_timex_add(rw_timex *t, const uint8_t *foam, const uint8_t *seen);
/* The camera moved: pixel (x, y) takes what (x + sx, y + sy) had. */
void rw_timex_shift(rw_timex *t, int sx, int sy);
/* F per pixel into t->frac (pixels seen in fewer than min_frames frames:
 * not seen). */
void rw_timex_fraction(rw_timex *t, int min_frames);
/* The same for rows y0 .. y1 - 1 only (row bands: a pixel's fraction is its own). */
void rw_timex_fraction_rows(rw_timex *t, int min_frames, int y0, int y1);
/* Gap score G (Q8, 0..256) per pixel from t->frac (rw_timex_fraction
 * first) and the shore's direction in the image at each pixel (tx, ty: Q14
 * unit vectors; (0, 0): no direction, G 0), reaching `reach` pixels each
 * side. */
void rw_timex_gap(const rw_timex *t, const rw_q14_t *tx, const rw_q14_t *ty, int reach,
                  uint16_t *gap);
/* The same for rows y0 .. y1 - 1 of gap only (row bands: each reads only
 * t->frac, which no band writes). */
void rw_timex_gap_rows(const rw_timex *t, const rw_q14_t *shx, const rw_q14_t *shy, int reach,
                       uint16_t *gap, int y0, int y1);

#endif
