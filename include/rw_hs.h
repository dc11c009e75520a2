/* rw_hs.h - fixed-point Horn-Schunck: the level solver that every
 * variational method in rw_flow.h runs (HS, HOR-HS, HOR-LK), and the
 * single-level streaming Horn-Schunck the pipeline has always used.
 *
 * Flow (u, v) from frame f0 to frame f1: f0(x, y) matches f1(x + u, y + v).
 *
 * One level solves for an increment (du, dv) on top of a base flow (u0, v0)
 * that frame 1 has already been warped by (zero for a single level):
 *   minimise  sum (Ix du + Iy dv + It)^2 + alpha^2 (|grad(u0+du)|^2 + ...)
 * with the Jacobi step of Horn & Schunck (1981) on the 4-neighbour mean:
 *   u' = ubar - Ix (Ix ubar + Iy vbar + It') / D,   D = alpha^2 + Ix^2 + Iy^2
 * Written as a 2x2 linear map of the neighbour sums plus a constant,
 *   du' = (1 - Gxx) du_bar - Gxy dv_bar + Ku
 *   dv' = -Gxy du_bar + (1 - Gyy) dv_bar + Kv
 *   Gxx = Ix^2/D, Gxy = Ix Iy/D, Gyy = Iy^2/D,
 *   Ku  = Lu - Ix P / D,  Kv = Lv - Iy P / D,  P = It + Ix Lu + Iy Lv,
 *   Lu  = u0_bar - u0 (the base flow's own smoothness pull),
 * every product in the iteration is 16 x 16 -> 32 bits (one pmaddwd per
 * 8 pixels and component on x86, a plain int32 expression in C), and the
 * only per-pixel division, 1/D, is done once per level, without a divide.
 *
 * Formats and scaling (Q = fractional bits):
 *   grey input                uint8
 *   S (smoothed frame)        uint16 Q8: the 5x5 binomial sum itself (weights
 *                             sum to 256), exact; or the input << 8
 *   Ix, Iy                    int32 Q8 grey/px, round((S0(x+1) - S0(x-1) +
 *                             S1(x+1) - S1(x-1)) / 4), |Ix| <= 32640
 *   It                        int32 Q8 grey, S1 - S0 exact, |It| <= 65280
 *   Lu, Lv                    int16 Q12 px, given: the base flow's smoothness pull
 *                             u0_bar - u0, = sum4(u0) - 4 u0 for HS (u0 in Q10),
 *                             saturated to +-32767 (< 8 px)
 *   P                         int32 Q8 grey: It + round(Ix Lu + Iy Lv) >> 12,
 *                             saturated to +-65535
 *   D                         uint32 Q16: A2 + Ix^2 + Iy^2, A2 = round(alpha^2 2^16)
 *                             (alpha > 128: Ix, Iy, P and alpha are all scaled by
 *                             2^-s first, s = 1 or 2, so that D < 2^32)
 *   1/D                       normalised: D = m 2^-n, m in [2^31, 2^32), and
 *                             y ~ 2^62 / m in Q30 from a linear seed and two
 *                             Newton steps (relative error < 1.3e-5, a factor
 *                             common to all terms of the pixel), no division
 *   Gxx, Gyy                  int16 Q15, ceil((N << n) y / 2^47) (rounded up),
 *   |Gxy|                     floor((N << n) y / 2^47) (down), N = Ix^2, Iy^2,
 *                             |Ix Iy| (N <= D, so N << n < 2^32); Gxx, Gyy <= 32767;
 *                             the directed rounding keeps G positive
 *                             semidefinite (Gxx Gyy >= Gxy^2), see rw_hs_coef.c
 *   iteration coefficients    int16 pairs (Gxx - 32768, Gxy), (Gxy, Gyy - 32768)
 *   Ku, Kv                    int32 at 2^27 per px (2^17 per Q10 unit): Lu 2^15 -
 *                             round(Ix P / D 2^27), saturated to +-6 px. (Kept at
 *                             this precision on purpose: along the edge direction
 *                             the data term has no restoring force, and there
 *                             a rounded K would add its error at every
 *                             iteration - in Q11 a uniform 2x2 image drifts by
 *                             10/1024 px in 32 iterations.)
 *   du, dv (state)            int16 Q10 (1/1024 px)
 *   one iteration             su = sat16(sat16(l + r) + sat16(u + d)), the 4
 *                             neighbour sum (saturates only when their mean
 *                             passes +-8 px); likewise sv;
 *                             Xu = (Gxx - 2^15) su + Gxy sv, |Xu| < 1.3e9
 *                             (the largest (1 - Gxx) + |Gxy| is (1 + sqrt 2)/2);
 *                             du' = (Ku - Xu + o_k) >> 17, |Ku - Xu + o_k| < 2.11e9,
 *                             so |du'| <= RW_HS_STATE_MAX = 16033 without a clamp.
 *                             o_k in [0, 2^17) is the rounding of iteration k, a
 *                             golden-ratio sequence (unbiased over the
 *                             iterations, see rw_hs_iter.c): one rounding per
 *                             iteration and no other, and no drift.
 *   output flow               int16 Q10 (rw_qf_t), u0 + du saturated to +-32 px
 *
 * Borders replicate (Neumann). Iterations are fused over row bands
 * ("temporal blocking"): one pass over the image runs up to RW_HS_JPASS
 * Jacobi iterations (RW_HS_TMAX for HOR, RW_HS_TMAX - 1 for SOR) as a
 * wavefront, so the state and the coefficients of the band stay in cache.
 * The first pass on a level computes each coefficient row just before its
 * first iteration reaches it; the rows are kept for the level's later
 * passes and calls (until rw_hs_set_level). In a Jacobi step each iteration
 * makes two rows, the lower first, from four rows of the iteration before
 * (kept per intermediate iteration; five for HOR, which makes one row per
 * step): a level's first row is the one the level before made last, so its
 * coefficients are still in L1. The result is exactly that of plain sweeps
 * (Jacobi: every output reads only the previous iterate).
 *
 * SOR (omega > 0 in rw_hs_level): the pixels are split like a checkerboard
 * into red ((x + y) even) and black; an iteration first moves every red
 * pixel to its Jacobi value g computed from the black neighbours, over-
 * relaxed, then every black pixel from the new red ones (Gauss-Seidel
 * order), in place:
 *   g   = (Ku - Xu + o_k) >> 17            (bit for bit the Jacobi value)
 *   du' = clamp(g + ((sat16(g - du) W1 + 2^14) >> 15), +-RW_HS_STATE_MAX)
 *   W1  = round((omega - 1) 2^15), so du' = du + omega (g - du), rounded
 * (one pmulhrsw on x86). The same temporal blocking: iteration k works on
 * red row step - 2 (k - 1) and black row step - 2 (k - 1) - 1, so a pass of
 * T <= RW_HS_TMAX - 1 iterations needs no band.
 * For SOR the state has its own layout: each row holds its even pixels in
 * one plane and its odd pixels in another (rw_hs_set_level moves the state
 * between the layouts when the iteration changes, and rw_hs_state_set/get
 * read and write either), so a colour's pixels of a row are one plane and
 * their neighbours the other colour's planes: a half sweep computes only
 * its colour, 8 pixels to a vector, and an SOR iteration costs about one
 * Jacobi one (half sweeps over whole rows would cost two). It
 * converges in about the square root of Jacobi's iterations: from a cold start on
 * RubberWhale, 20 SOR iterations come nearer the converged solution than 80
 * Jacobi ones (0.13 vs 0.29 px), 40 within 0.016 px (tests/test_hs.c); in
 * the two-frame preset, 10 per warp give a lower Middlebury error than 80
 * Jacobi ones (docs/flow.md).
 *
 * HOR (beta > 0): the second-order smoothness of the paper's HOR variants,
 * a 13-point stencil solved by damped Jacobi; formats in rw_hs_iter.c.
 *
 * SIMD: on x86-64 with GCC or Clang the kernels have AVX2 versions
 * (src/rw_hs*_avx2.c) chosen at run time (rw_simd_have_avx2), on AArch64
 * NEON versions (src/rw_hs*_neon.c; rw_simd_have_neon); they give the same
 * bits as the plain C, which is the definition (tests/test_hs.c and
 * tests/test_hs_simd.c check the equality). Elsewhere plain C.
 *
 * Memory (from the arena, for the largest w x h it will see):
 *   state: 2 copies x 4 bytes per pixel (+ padding: rows of 2 half + 3 RW_HS_PAD
 *   pixels, half = w/2 rounded up to 8, for SOR's two planes)
 *   coefficients: 16 bytes per pixel for the level (computed once, at the
 *   front of its first pass's wavefront; Jacobi runs in passes of
 *   RW_HS_JPASS iterations, whose band and rows in use stay in a 512 KB L2
 *   at 480x270, where a pass of 30 does not)
 *   band: (RW_HS_TMAX - 1) x 5 rows of state
 * The streaming object rw_hs adds two smoothed frames (2 x 2 bytes) and the
 * output flow (2 x 2 bytes) per pixel.
 */
#ifndef RW_HS_H
#define RW_HS_H

#include <stddef.h>
#include <stdint.h>

#include "rw_arena.h"
#include "rw_fixed.h"
#include "rw_runner.h"

#define RW_HS_TMAX 32         /* iterations fused per pass (HOR; SOR RW_HS_TMAX - 1) */
#define RW_HS_JPASS 15        /* Jacobi iterations fused per pass */
#define RW_HS_STATE_MAX 16033 /* |du|, |dv| after an iteration, Q10 (see above) */
#define RW_HS_K_MAX 805306368 /* 6 px at 2^27 per px */
#define RW_HS_PAD 8           /* state pixels left of x = 0 (alignment + halo) */

/* The iteration coefficients of 8 consecutive pixels of a row, in the order
 * the AVX2 kernel loads them (pixel j: cu[2j], cu[2j+1], ku[j], ...). 128 bytes. */
typedef struct {
    int16_t cu[16]; /* (Gxx - 32768, Gxy) per pixel */
    int16_t cv[16]; /* (Gxy, Gyy - 32768) */
    int32_t ku[8];  /* Ku, 2^27 per px */
    int32_t kv[8];
} rw_hs_blk;

/* Per-level inputs of the coefficient kernel. The arrays must stay valid
 * (unchanged) until the iterations on the level are done: the coefficient
 * rows are computed as the first pass over the level reaches them, and
 * kept for its later passes and rw_hs_iterate calls until the next
 * rw_hs_set_level (which is how a caller says the inputs changed). */
typedef struct {
    const uint16_t *s0, *s1; /* smoothed frames (s1 warped by the base flow), Q8 */
    const int16_t *lu, *lv;  /* the smoothness pull of the base flow u0, Q12 px,
                                w*h: HS sat(S4(u0) - 4 u0), HOR the same from its
                                own target (rw_flow); NULL = no base flow */
    double alpha;            /* first-order smoothness, 0.1 .. 500 */
    double beta;             /* second-order (HOR) smoothness, 0 = plain HS;
                                sqrt(alpha^2 + 1.25 beta^2) <= 500 */
    /* HOR-LK: the data term is the windowed structure tensor instead of the
     * pixel's own derivatives (s0, s1 unused): means over the window of
     * Ix^2, Ix Iy, Iy^2, Ix It, Iy It, Q14 ((grey/px)^2 2^14), w*h each;
     * NULL = the rank-1 Horn-Schunck data term from s0, s1. */
    const int32_t *jxx, *jxy, *jyy, *jxt, *jyt;
    /* How to iterate: 0 = Jacobi (the default, and the only one for HOR);
     * 1 <= omega < 2 = red-black successive over-relaxation (first-order
     * smoothness with the Horn-Schunck data term only, see below). */
    double omega;
    /* Robust (edge-stopping) smoothness, SOR only: per pixel the weights of
     * its left, right, up and down neighbours, int16 Q12 summing to exactly
     * 2^14 (4.0), interleaved (4 per pixel), and fw = W/4 in Q15 (W the sum of
     * the raw edge weights, 1/16 .. 4), which scales alpha^2 at the pixel:
     * the point solve of  (data)^2 + alpha^2/4 sum_e w_e (u - u_e)^2  is the
     * Horn-Schunck one with alpha^2 W/4 and the weighted neighbour mean.
     * NULL = uniform weights (plain Horn-Schunck). rw_flow_robust_weights
     * makes them from a base flow; lu, lv must then be its weighted pull.
     * The AVX2 and NEON kernels read each row's weights in blocks of 16 pixels: wts
     * must be readable for 15 pixels (120 bytes) past the last row's end. */
    const int16_t *wts;
    const uint16_t *fw;
    /* Gradient constancy (first-order smoothness, any iteration): grad > 0
     * (<= 100) makes the data term
     *   bright (Ix du + Iy dv + It)^2 + grad n |H (du, dv) + (Ixt, Iyt)|^2
     * with H the Hessian of the frames, (Ixt, Iyt) the gradient's change and
     * n = zeta^2 / (Ixx^2 + 2 Ixy^2 + Iyy^2 + zeta^2) (grey/px^2): constancy of
     * the gradient holds where the brightness changes (shading, glare), and n
     * keeps strong second derivatives from outweighing everything else.
     * bright 0 .. 100; grad = 0: the plain data term (bright unused). */
    double bright, grad, zeta;
} rw_hs_level;

/* The level solver. Sized once for cap_w x cap_h; runs on any smaller
 * level (rw_hs_solver_resize). */
typedef struct {
    int cap_w, cap_h, cap_stride;
    int w, h;
    int bw;            /* 8-pixel blocks per row */
    int stride;        /* int16 per state row (both layouts fit) */
    int cpitch;        /* coefficient blocks per ring row: bw rounded up to even */
    int obase;         /* SOR layout: the odd plane's offset from the even one, int16 */
    int split;         /* 1: st is in the SOR layout (rw_hs_set_level moves it) */
    int16_t *st, *st2; /* state (du, dv) interleaved, h rows; pixel x of row
                          y at st[y*stride + 2*(RW_HS_PAD + x)], or in the SOR
                          layout (split) at 2*(RW_HS_PAD + x/2), plus obase
                          for odd x */
    rw_hs_blk *coef;   /* the level's coefficient rows, cpitch blocks each */
    int crows;         /* rows of it computed for the current level */
    int csimd;         /* ... for these kernels (SOR's AVX2 and NEON rows are packed) */
    int16_t *band;     /* (RW_HS_TMAX - 1) * 5 rows of stride */
    int32_t *rows;     /* scratch: padded copies of 4 input rows */
    int32_t *t32;      /* scratch: 7 rows of int32 */
    uint32_t phase;    /* iterations since the last rw_hs_state_zero (rounding) */
    rw_hs_level lv;    /* the current level (rw_hs_set_level) */
    uint32_t a2;       /* its alpha_eff^2, Q16 after the scaling shift sh */
    int sh;
    int radius;                     /* 1: HS (first order), 2: HOR (second order) */
    int32_t hor_a1, hor_a2, hor_a0; /* HOR target weights, Q20 */
    uint32_t *a2row;                /* scratch: a row of per-pixel alpha^2 (robust weights) */
    int sor;                        /* 1: red-black SOR instead of Jacobi */
    int32_t sor_w1;                 /* its omega - 1, Q15 (0 .. 32767) */
    int simd;                       /* 1: the vector kernels (default rw_simd_have()) */
    int gc;                         /* 1: gradient constancy (lv.grad > 0) */
    int32_t gc_wb, gc_wg;           /* its bright and grad, Q12 */
    int64_t gc_z2;                  /* its zeta^2, Q22 */
    /* Row bands (rw_hs_solver_bands; rw_runner.h): with nbands > 1,
     * rw_hs_iterate makes the level's coefficient rows band by band and
     * runs each SOR pass of T iterations per band on a copy of the band's
     * rows and 2T + 1 rows either side (the rows a fused pass of T
     * iterations reaches: the rows kept are exactly the serial pass's),
     * its own rows into st2 (then swapped with st); each Jacobi (HOR) pass per band from
     * the band's rows and T + 1 (2T + 1) rows either side, with the band's
     * own intermediate rows, writing only its rows. */
    const rw_runner *runner; /* NULL: serial */
    int nbands;              /* 1: no banding */
    int band_rows;           /* rows of each band's state copy */
    int16_t *bstate;         /* nbands copies of band_rows state rows */
    int32_t *brows, *bt32;   /* per band: the coefficient kernel's scratch (rows, t32) */
    uint32_t *ba2row;        /* per band: a2row */
    int16_t *bband;          /* per band: a band of intermediate rows (as band) */
} rw_hs_solver;


void rw_hs_solver_layout(rw_hs_solver *s, rw_arena *a, int w, int h);
/* After the layout: memory for nbands row bands (1 = none, the default),
 * run with s->runner (set it; NULL runs the bands serially). The flow is
 * the same bits for any nbands. */
void rw_hs_solver_bands(rw_hs_solver *s, rw_arena *a, int nbands);
/* Work on a w x h level (w <= cap_w, h <= cap_h); keeps no state. */
void rw_hs_solver_resize(rw_hs_solver *s, int w, int h);
/* State := 0 (with the halo); with SOR set (rw_hs_set_level first) only the
 * state it iterates in place, else also the Jacobi copy and band. */
void rw_hs_state_zero(rw_hs_solver *s);
/* State := (u, v) (Q10 planes, w*h). */
void rw_hs_state_set(rw_hs_solver *s, const rw_qf_t *u, const rw_qf_t *v);
/* Set the level to iterate on. RW_EINVAL for alpha or beta out of range. */
int rw_hs_set_level(rw_hs_solver *s, const rw_hs_level *lv);
/* The coefficients of row y of the current level (for tests; bw blocks,
 * 32-byte aligned). */
void rw_hs_coef_row(rw_hs_solver *s, int y, rw_hs_blk *blk);
/* Iterations on the state: red-black SOR if the level has omega, else Jacobi
 * (HS, or damped Jacobi for HOR). */
void rw_hs_iterate(rw_hs_solver *s, int iterations);
/* u = sat16(u0 + du), v likewise (u0/v0 NULL = 0). */
void rw_hs_state_get(const rw_hs_solver *s, const rw_qf_t *u0, const rw_qf_t *v0, rw_qf_t *u,
                     rw_qf_t *v);

/* 5x5 binomial [1 4 6 4 1]^2 (exact: Q8 of the grey level) or the input
 * << 8; replicated borders. tmp: w*h uint16. */
void rw_hs_smooth(const uint8_t *src, uint16_t *dst, uint16_t *tmp, int w, int h, int presmooth,
                  int simd);


/* ---- single-level streaming Horn-Schunck (the pipeline's rw_hs) ---- */

typedef struct {
    double alpha;   /* smoothness weight in grey levels, 0.1 .. 500 */
    int iterations; /* >= 1 */
    int presmooth;  /* 0/1 */
    double omega;   /* 0 = Jacobi, 1 <= omega < 2 = red-black SOR */
} rw_hs_params;

typedef struct {
    int w, h;
    rw_qf_t *u, *v;    /* flow of the last call (Q10), w*h */
    uint16_t *s0, *s1; /* Q8 frames */
    uint16_t *tmp;
    rw_hs_solver sol; /* state = the flow itself (base flow 0) */
} rw_hs;

void rw_hs_layout(rw_hs *hs, rw_arena *a, int w, int h);
/* Zero the flow (cold start). */
void rw_hs_reset(rw_hs *hs);
/* Flow from f0 to f1 (w*h grey each), starting from the flow of the last
 * call (warm start; rw_hs_reset for a cold start). Writes hs->u, hs->v. */
int rw_hs_flow(rw_hs *hs, const uint8_t *f0, const uint8_t *f1, const rw_hs_params *p);

#endif
