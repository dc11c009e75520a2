/* rw_convert.h - input frame -> working resolution: grey plus HSV planes.
 *
 * Area downscaling (each output pixel is the mean of the input area it
 * covers, as OpenCV's INTER_AREA) with weights precomputed once per input
 * size in Q16 (each output's weights sum to exactly 65536). Per plane:
 *   horizontal pass: row value in Q8  = round(sum w_i * p_i / 2^8)
 *   vertical pass:   out (8 bit)      = round(sum w_j * r_j / 2^24)
 * Accumulators are uint64, so nothing overflows for any scale.
 * Colour: YCbCr (BT.601, studio or full range) or BGR -> RGB at working
 * resolution (integer Q8 coefficients, saturated to 0..255), then HSV:
 *   V = max(R,G,B), S = 255 (max-min)/max, H = degrees 0..359,
 * with the divisions replaced by a 256-entry Q16 reciprocal table built at
 * init. Grey is the luma (Y for YUV input, (77R+150G+29B+128)>>8 for BGR).
 */
#ifndef RW_CONVERT_H
#define RW_CONVERT_H

#include <stdint.h>

#include "rw_arena.h"
#include "rw_frame.h"

typedef struct {
    int start; /* first input index */
    int n;     /* taps */
    int woff;  /* offset into the weight array */
} rw_taps;

typedef struct {
    int in_w, in_h, w, h;
    int max_taps_x, max_taps_y;
    /* luma-resolution tables and chroma-resolution (4:2:0) tables */
    rw_taps *tx, *ty, *tcx, *tcy;
    uint32_t *wx, *wy, *wcx, *wcy;
    int nbands;            /* sets of row scratch (rw_convert_rows' bands) */
    uint32_t *row;         /* one input row after the horizontal pass, Q8, w per band */
    uint64_t *acc;         /* vertical accumulator, Q24, w per band */
    uint8_t *p0, *p1, *p2; /* resampled planes at working resolution */
    uint32_t recip[256];   /* Q16 reciprocal of 1..255 (recip[0] = 0) */
    uint8_t *rr, *gg, *bb; /* one row of RGB, w per band (the HSV pass's scratch) */
    int16_t *num;          /* one row of hue numerators, w per band */
    int simd;              /* 1: the AVX2 build of the HSV rows, or on AArch64 their NEON
                              pass 2 (rw_convert_init sets it from rw_simd_have(); 0 = the
                              baseline build, same bits) */
    /* outputs, w*h each */
    uint8_t *gray, *hue2, *sat, *val; /* hue2 = hue/2, 0..179 as OpenCV */
} rw_convert;

/* Working size for an input size: longer side at most max_side, aspect
 * kept, never upscaled. */
void rw_work_size(int in_w, int in_h, int max_side, int *w, int *h);

void rw_convert_layout(rw_convert *c, rw_arena *a, int in_w, int in_h, int w, int h);
/* The same with row scratch for nbands bands (rw_convert_rows). */
void rw_convert_layout_bands(rw_convert *c, rw_arena *a, int in_w, int in_h, int w, int h,
                             int nbands);
/* Build the weight tables (once, after layout on real memory). */
void rw_convert_init(rw_convert *c);
/* Returns RW_ESIZE when f is not in_w x in_h, RW_EINVAL for a bad format. */
int rw_convert_frame(rw_convert *c, const rw_frame *f);
/* rw_convert_frame in two parts, for row bands: the check (its codes),
 * then output rows y0 .. y1 - 1 with band `band`'s scratch (< nbands). The
 * rows read only the frame and the tables, so bands may run at the same
 * time; every band's rows together are rw_convert_frame's, bit for bit. */
int rw_convert_check(const rw_convert *c, const rw_frame *f);
void rw_convert_rows(rw_convert *c, const rw_frame *f, int y0, int y1, int band);
/* One pixel's RGB -> HSV as rw_convert_frame computes it (hue in degrees/2,
 * 0..179; s, v 0..255), with c->recip. Exposed for tests. */
void rw_rgb_to_hsv(const uint32_t recip[256], int r, int g, int b, uint8_t *h2, uint8_t *s,
                   uint8_t *v);

/* Full-resolution RGB copy of a frame (for the heatmap background). */
int rw_frame_to_rgb(const rw_frame *f, uint8_t *rgb);

#endif
