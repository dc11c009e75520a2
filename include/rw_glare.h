/* rw_glare.h - where sun glitter blinds the camera.
 *
 * Facing the sun, the chop's facets reflect it in a glitter path: points at
 * the top of the range that each last a frame or two. Their texture moves
 * with the chop's waves, not with the water (an onshore chop reads as an
 * onshore current), and a rip under them goes unseen whatever the flow
 * does. Foam is as bright, but a patch stays bright for seconds and its
 * edge crosses a pixel in a fraction of one; a glint appears from dark
 * water between one frame and the next. So a glint is born at pixel x in
 * frame t when
 *   V_t(x) >= level  and  V_{t-1}(x - s) < level - 30
 * (V = max(R, G, B), 0..255; s: the camera's motion from frame t-1 to t in
 * whole pixels, so that foam's lace, which a moving camera shifts by
 * pixels a frame, is compared with itself). rw_glare counts, per pixel
 * in the frame's own pixels (the glitter path is fixed to the camera's view
 * of the sun, not to the ground), the frames with a birth, decayed over the
 * window. A block of block x block pixels (1 .. 128) is under glitter when
 * glints are born on its sea pixels at least rate times per pixel per
 * frame (the caller's [glare] rate_min per second over the frame rate); the
 * cover is the share of the sea in such blocks
 * (docs/evidence.md).
 * Fixed point: the counts are rw_timex's (Q8 per frame, uint32, decayed by
 * rw_decayed_u32 or, over the whole clip, saturated), the frames one
 * count for all pixels (every pixel is seen in every frame); the test is
 * sum_nf * 2^16 >= rate_q16 * frames * pixels in uint64 (no division).
 * Memory: rw_glare_layout() from an arena.
 */
#ifndef RW_GLARE_H
#define RW_GLARE_H

#include <stddef.h>
#include <stdint.h>

#include "rw_arena.h"
#include "rw_timex.h"

typedef struct {
    int w, h;
    int decay_shift; /* 0 = whole clip */
    uint32_t *nf;    /* births per pixel, Q8 per frame, decayed */
    uint32_t ns;     /* frames, Q8, decayed the same way */
} rw_glare;

void rw_glare_layout(rw_glare *g, rw_arena *a, int w, int h, int window);
void rw_glare_reset(rw_glare *g);
/* One frame's births (0/1 per pixel). */
void rw_glare_add(rw_glare *g, const uint8_t *flick);

/* Rows y0 .. y1 - 1 of a w x h frame: flick = 1 where a glint is born
 * (val against prev, the last frame's V, read at x - sx, y - sy; a pixel
 * that was outside the frame: none; a prev of 0xFF everywhere, the first
 * frame: none), else 0. prev is only read: copy val into it
 * (rw_glare_keep) once the frame's rows are done. */
void rw_glare_rows(const uint8_t *val, const uint8_t *prev, uint8_t *flick, int w, int h, int y0,
                   int y1, int sx, int sy, int level);
void rw_glare_keep(uint8_t *prev, const uint8_t *val, size_t n);

/* The sea pixels in blocks under glitter (sea per pixel 0/1); *n_sea gets
 * the sea pixels counted. mask (may be NULL) gets 255 on the sea pixels of
 * those blocks, 0 elsewhere. No frames yet: 0. */
long rw_glare_cover(const rw_glare *g, const uint8_t *sea, int block, uint32_t rate_q16,
                    uint8_t *mask, long *n_sea);

#endif
