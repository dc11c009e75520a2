/* rw_flow_neon.h - private: the hand-written AArch64 NEON row kernels of
 * rw_flow_lk.c (rw_flow_lk_neon.c) and rw_flow_pyr.c (rw_flow_pyr_neon.c),
 * which choose them when simd is set on an AArch64 build. Each but the
 * bilinear and bicubic ones does the pixels of a row in blocks of 8 and
 * returns the first pixel it left (the rest, and the ends a kernel does not
 * do, are the caller's plain C); those two do one block or tell the caller
 * to.
 * Each gives the plain C's bits. Declared only under RW_SIMD_NEON. */
#ifndef RW_FLOW_NEON_H
#define RW_FLOW_NEON_H

#include <stdint.h>

#include "rw_simd.h"

#if RW_SIMD_NEON
/* rw_flow_lk.c's edge_row_c from x = 0 (5 <= e <= 255; lim = 256 e^2,
 * inv = 2^36 / e^2 < 2^32): the right and lower edge weights of the pixels
 * whose right neighbour is in the row. */
int rw_flow_edge_run_neon(const int16_t *u0, const int16_t *v0, int w, int last, int32_t e,
                          uint32_t lim, uint32_t inv, const uint16_t *lut, uint16_t *raw);
/* mant_row_body and wts_row_body from x = 1 (up: NULL at the top row). */
int rw_flow_mant_run_neon(const uint16_t *raw, const uint16_t *up, int w, uint32_t *m);
int rw_flow_wts_run_neon(const uint16_t *raw, const uint16_t *up, int w, const uint32_t *r,
                         int16_t *wts, uint16_t *fw);
/* The weighted pull (pull_w_px) and the plain pull (pull_hs_body) of a
 * row's interior from x = 1: rc the row, ru and rd the rows above and below
 * (clamped), k the row's weights. */
int rw_flow_pull_w_run_neon(const int16_t *rc, const int16_t *ru, const int16_t *rd,
                            const int16_t *k, int w, int16_t *o);
int rw_flow_pull_hs_run_neon(const int16_t *rc, const int16_t *ru, const int16_t *rd, int w,
                             int16_t *o);
/* rw_flow_pyr.c's residual_body, row y: the oob flags from x = 0, and the
 * linearised residual of the interior from x = 1 (a, b the frames' rows;
 * au, ad, bu, bd the rows above and below, clamped). */
int rw_flow_oob_run_neon(const int16_t *ur, const int16_t *vr, int w, int y, int32_t xmax,
                         int32_t ymax, uint8_t *ob);
int rw_flow_lin_run_neon(const uint16_t *a, const uint16_t *b, const uint16_t *au,
                         const uint16_t *ad, const uint16_t *bu, const uint16_t *bd,
                         const int16_t *ur, const int16_t *vr, int w, uint16_t *o);
/* The bilinear residual (bilin_px) of pixels x .. x + 7 of row y (a: frame
 * 0's row, s1 frame 1) into o when all their taps are inside (0 <= xi <=
 * w - 2, 0 <= yi <= h - 2): returns 1, or 0 (nothing written) when not. */
int rw_flow_bilin8_neon(const uint16_t *s1, const uint16_t *a, const int16_t *ur, const int16_t *vr,
                        int w, int h, int y, int x, uint16_t *o);
/* The bicubic warp (warp_px) of pixels x .. x + 7 of row y (ur, vr: the
 * row's flow) into o when all their taps are inside (1 <= xi <= w - 3,
 * 1 <= yi <= h - 3) and the 8 share the integer parts of the flow (their
 * taps consecutive): returns 1 (their oob is 0), or 0 (nothing written). */
int rw_flow_warp8_neon(const uint16_t *s1, const int16_t *ur, const int16_t *vr, int w, int h,
                       int y, int x, uint16_t *o);
#endif

#endif
