/* rw_flow.h - dense optical flow for ripwatch: the four methods of the
 * paper (Horn-Schunck, Lucas-Kanade and their high-order-regularised
 * variants), coarse to fine over an image pyramid with warping, a per-pixel
 * confidence, all in fixed point and in memory sized once.
 *
 * Flow (u, v) from frame f0 to frame f1: f0(x, y) matches f1(x + u, y + v),
 * Q10 px (rw_qf_t).
 *
 * Methods (docs/flow.md has the equations and the reasons):
 *   hs      Horn-Schunck: quadratic data term, first-order smoothness alpha^2
 *   hor-hs  the same data term with second-order smoothness beta^2 |Lap u|^2
 *           (plus alpha^2 |grad u|^2, usually small)
 *   lk      Lucas-Kanade: windowed least squares per pixel (box window of
 *           radius lk_radius), flow only where the smaller eigenvalue of the
 *           structure tensor passes lk_min_eig, zero elsewhere
 *   hor-lk  the windowed (Lucas-Kanade) data term with the second-order
 *           smoothness of hor-hs: where LK's window has texture it
 *           decides, elsewhere the regulariser fills in
 * Each runs on `levels` pyramid levels (Burt-Adelson REDUCE: 5x5 binomial,
 * every other pixel), coarsest first; on each level `warps` times: frame 1
 * is warped by the current flow (bilinear), the method solves for an
 * increment, the increment is added (and, with `median`, the flow is 3x3
 * median filtered). The flow goes to the next level doubled (bilinear).
 *
 * Streaming: frames are prepared once into slots (their pyramid of
 * smoothed levels) with rw_flow_prepare; rw_flow_compute(slot0, slot1)
 * computes the flow between two prepared frames, and with `warm` it starts
 * from the flow of the previous call (levels == 1 and warps == 1 keeps the
 * iteration state itself, as the classic streaming Horn-Schunck; otherwise
 * the previous flow, scaled to the coarsest level, is its initial flow).
 *
 * Confidence (rw_flow.conf, 0..255): where the flow is meaningless - no
 * texture (flat water), saturated pixels (glare), frame 1 sampled outside
 * the image, or a brightness residual left after the flow - it is low:
 *   conf = 255 * t / (t + tau) * r,
 *   t = det(J) / trace(J) of the structure tensor J of frame 0 (mean over
 *       the 4x4 block the pixel is in; lambda_min/2 <= t <= lambda_min),
 *   tau = conf_texture, r = 1 - min(1, |S1(x + u) - S0(x)| / conf_residual),
 *   and 0 where either frame is >= 250 (glare) or x + u leaves frame 1. The
 *   residual is sampled bilinearly; on the classic single-level path, which
 *   never resamples frame 1, it is linearised (It + Ix u + Iy v) instead.
 */
#ifndef RW_FLOW_H
#define RW_FLOW_H

#include <stdint.h>

#include "rw_arena.h"
#include "rw_config.h"
#include "rw_fixed.h"
#include "rw_hs.h"

#define RW_FLOW_MAX_LEVELS 6

/* Method numbers are the [flow] method enum of rw_config.h. */
enum { RW_FM_HS = 0, RW_FM_LK = 1, RW_FM_HOR_HS = 2, RW_FM_HOR_LK = 3 };

typedef struct {
    int method;           /* RW_FM_* */
    double alpha;         /* first-order smoothness, grey levels (0.1 .. 500) */
    double beta;          /* second-order smoothness (hor-*), grey levels */
    int iterations;       /* Jacobi iterations per warp (1 .. 10000) */
    int levels;           /* pyramid levels, 1 = single scale */
    int warps;            /* warps per level, >= 1 */
    int presmooth;        /* 5x5 binomial before the derivatives */
    int median;           /* 3x3 median of the flow after each warp */
    int lk_radius;        /* LK window: (2r+1)^2 pixels, 1 .. 7 */
    double lk_min_eig;    /* LK: smallest eigenvalue of the window's tensor,
                           (grey/px)^2 per pixel of the window */
    double conf_texture;  /* tau of the confidence, (grey/px)^2 */
    double conf_residual; /* residual at which the confidence is 0, grey */
    int warm;             /* start from the previous flow */
    double omega;         /* hs: 0 = Jacobi iterations, 1 <= omega < 2 = red-black
                           SOR with this over-relaxation (rw_hs.h) */
    double robust;        /* hs with SOR, warped levels: robust smoothness, edge
                           weights eps / sqrt(d^2 + eps^2) from the base flow,
                           eps = robust px per px; 0 = quadratic (plain HS) */
    double gradient;      /* hs: weight of gradient constancy in the data term
                           (rw_hs_level.grad), 0 .. 100; 0 = brightness only */
    double brightness;    /* ... and the brightness term's weight beside it, 0 .. 100 */
    double gradient_zeta; /* its normalisation zeta, grey/px^2, 0.01 .. 1000 */
} rw_flow_params;

/* Built-in defaults (the tests' baseline); the program's come from the
 * [flow] keys of the configuration (rw_config.c) through _from_config. */
void rw_flow_params_default(rw_flow_params *p);
void rw_flow_params_from_config(const rw_config *c, rw_flow_params *p);
/* The two-frame (cold pair) preset of ripwatch-flow for a method: 5
 * levels, 3x3 median, no presmoothing, beta 8; for hs 2 warps of 10
 * red-black SOR iterations (omega 1.9) with robust smoothness 0.05, alpha
 * 20 and gradient constancy (gradient 5, brightness 0.2, zeta 4), for the
 * other methods 3 warps of 80 Jacobi iterations, quadratic smoothness,
 * alpha 14. */
void rw_flow_params_pair(rw_flow_params *p, int method);
/* RW_OK or RW_EINVAL with err naming the parameter. */
int rw_flow_params_check(const rw_flow_params *p, char *err, size_t errlen);
/* Method name ("hs", "lk", "hor-hs", "hor-lk") and back (-1 unknown). */
const char *rw_flow_method_name(int method);
int rw_flow_method_from_name(const char *name);

typedef struct {
    int w, h; /* finest level */
    int nlev; /* levels laid out */
    int nslots;
    int lw[RW_FLOW_MAX_LEVELS], lh[RW_FLOW_MAX_LEVELS];
    uint16_t **S;             /* [slot * nlev + level]: smoothed frame, Q8 */
    uint8_t *grey;            /* a level's grey image while preparing */
    uint16_t *tmp;            /* smoothing scratch */
    uint16_t *s1w;            /* frame 1 warped (level size) */
    uint8_t *oob;             /* 1 where the warp left frame 1 */
    int16_t *u0, *v0;         /* current flow of the level, Q10 */
    int16_t *u1, *v1;         /* scratch (increment, next level, median) */
    int16_t *lu, *lv;         /* smoothness pull of u0, Q12 */
    int32_t *jt;              /* 5 tensor planes (level size) */
    int64_t *jcol;            /* tensor: column sums, 5 rows of w */
    int32_t *jrow;            /* tensor: product rows, 10 rows of w */
    rw_qf_t *u, *v;           /* result, finest level, Q10 */
    uint8_t *conf;            /* confidence 0..255, finest level */
    rw_qf_t *prev_u, *prev_v; /* warm start */
    int have_prev;
    int prev_levels, prev_warps, prev_method;
    rw_hs_solver sol;
    int simd; /* use the vector kernels (default rw_simd_have(): AVX2 if the CPU has it; on
                 AArch64 the Horn-Schunck solver's NEON set, the rest being plain C) */
    /* Camera-motion pre-shift (set by the caller before rw_flow_compute;
     * 0 = none): on the classic single-level path, frame 1 is read at
     * (x + shift_x, y + shift_y), integer px, and the shift is added to the
     * result, so a jittering camera leaves the solver only the sub-pixel
     * rest and the scene's own motion. The pyramid paths warp and ignore it. */
    int shift_x, shift_y;
    uint16_t *s1shift; /* frame 1 shifted (finest level) */
    uint16_t *rlut;    /* robust smoothness: the weight table */
    /* row bands (rw_flow_bands): the confidence's scratch per band */
    int nbands;
    int32_t *bcol; /* 3 w per band */
    uint8_t *bts;  /* (w + 3) / 4 + w per band */
} rw_flow;

/* Lay out for w x h frames, up to `levels` pyramid levels, `slots` frames. */
void rw_flow_layout(rw_flow *f, rw_arena *a, int w, int h, int levels, int slots);
/* After the layout: memory for nbands row bands, of the solver
 * (rw_hs_solver_bands) and of the residual and confidence after the
 * flow, run with f->sol.runner; the same bits for any nbands. */
void rw_flow_bands(rw_flow *f, rw_arena *a, int nbands);
/* Forget the previous flow (cold start). */
void rw_flow_reset(rw_flow *f);
/* Smooth a grey frame into slot `slot` and build its pyramid (`levels`
 * levels, at most the number laid out). */
int rw_flow_prepare(rw_flow *f, int slot, const uint8_t *grey, int levels, int presmooth);
/* Flow from the frame in slot0 to the one in slot1 (both prepared with at
 * least p->levels levels). Writes f->u, f->v, f->conf. */
int rw_flow_compute(rw_flow *f, int slot0, int slot1, const rw_flow_params *p);
/* Both at once on slots 0 and 1 (a cold or warm pair, for the tool). */
int rw_flow_pair(rw_flow *f, const uint8_t *f0, const uint8_t *f1, const rw_flow_params *p);

/* Kernels exposed for tests (level sizes w x h):
 * REDUCE to the next level: dst(X, Y) = round(S(2X, 2Y) / 256), uint8. */
void rw_flow_decimate(const uint16_t *s, int w, int h, uint8_t *dst);
/* s1w = s1 sampled at (x + u0, y + v0), bilinear, Q8; outside the frame:
 * s1w = s0 and oob = 1. */
void rw_flow_warp(const uint16_t *s0, const uint16_t *s1, const int16_t *u0, const int16_t *v0,
                  int w, int h, uint16_t *s1w, uint8_t *oob, int simd);
/* Flow of a w x h level to the next finer level (fw x fh), doubled:
 * even/even 2a, even/odd a + b, odd/odd (a + b + c + d) / 2 (rounded). */
void rw_flow_upsample(const int16_t *u, int w, int h, int16_t *fu, int fw, int fh);
/* 3x3 median, replicated borders. */
void rw_flow_median3(const int16_t *src, int16_t *dst, int w, int h, int simd);
/* Window means (Q14) of the structure tensor of (s0, s1) over (2r+1)^2
 * pixels, replicated borders: out[0..np-1] = Jxx, Jxy, Jyy[, Jxt, Jyt]
 * (np 3 or 5; w*h int32 each). Scratch: col 5 w int64, rows 10 w int32. */
void rw_flow_tensor(const uint16_t *s0, const uint16_t *s1, int w, int h, int r, int np,
                    int32_t *const *out, int64_t *col, int32_t *rows, int simd);
/* Lucas-Kanade increment from the tensor (5 planes): du = -J^-1 b (Q10,
 * saturated to +-RW_HS_STATE_MAX) where the smaller eigenvalue of J is at
 * least min_eig (grey/px)^2, else 0 with ok = 0. */
void rw_flow_lk_solve(int32_t *const *j, int n, double min_eig, int16_t *du, int16_t *dv,
                      uint8_t *ok, int simd);
/* The smoothness pull of a base flow u0 for the solver's current level
 * (HS: sat(S4(u0) - 4 u0); HOR: its target minus u0), Q12. */
void rw_flow_pull(const int16_t *u0, int w, int h, const rw_hs_solver *s, int16_t *lu);
/* The robust smoothness (rw_hs_level.wts, .fw) from a base flow (u0, v0),
 * Q10: edge weights eps / sqrt(d^2 + eps^2) (eps in Q10 px, d the flow
 * difference across the edge) from the table, at least its floor; per pixel its four
 * neighbours' weights normalised to 4.0 in Q12 and fw = (sum) / 4 in Q15.
 * raw: scratch of 2 w h uint16, scratch: 2 w uint32. simd: the AVX2 kernels
 * where the CPU has them, the NEON ones on AArch64 (the same bits). */
#define RW_FLOW_ROBUST_WMIN 2048 /* 1/16 in Q15 */
#define RW_FLOW_RLUT 4096        /* the weight table: t = i / 16, i = 0 .. 4096 */
/* The table: 1 / sqrt(1 + i / 16) in Q15, rounded, at least wmin (4097 entries). */
void rw_flow_robust_table(uint16_t *lut, int32_t wmin);
void rw_flow_robust_weights(const int16_t *u0, const int16_t *v0, int w, int h, int32_t eps,
                            const uint16_t *lut, uint16_t *raw, int16_t *wts, uint16_t *fw,
                            uint32_t *scratch, int simd);
/* The weighted pull of a base flow (the HS pull with those weights), Q12. */
void rw_flow_pull_weighted(const int16_t *u0, int w, int h, const int16_t *wts, int16_t *lu,
                           int simd);
/* |S1(x + u) - S0(x)| (Q8): bilinear, or with linear = 1 linearised at the
 * unwarped S1 (It + Ix u + Iy v); oob where x + u leaves the frame. */
void rw_flow_residual(const uint16_t *s0, const uint16_t *s1, const int16_t *u, const int16_t *v,
                      int w, int h, int linear, uint16_t *res, uint8_t *oob, int simd);
/* The confidence (see above) from the frames, that residual and oob.
 * Scratch: col 3 w int32, ts (w + 3) / 4 + w bytes. */
void rw_flow_confidence(const uint16_t *s0, const uint16_t *s1, const uint16_t *res,
                        const uint8_t *oob, int w, int h, double texture, double residual,
                        uint8_t *conf, int32_t *col, uint8_t *ts, int simd);
/* The two for rows y0 .. y1 - 1 only (row bands; for the confidence y0 a
 * multiple of 4, and y1 too or h): the same bits as the whole frame's. */
void rw_flow_residual_rows(const uint16_t *s0, const uint16_t *s1, const int16_t *u,
                           const int16_t *v, int w, int h, int linear, uint16_t *res, uint8_t *oob,
                           int simd, int y0, int y1);
void rw_flow_confidence_rows(const uint16_t *s0, const uint16_t *s1, const uint16_t *res,
                             const uint8_t *oob, int w, int h, double texture, double residual,
                             uint8_t *conf, int32_t *col, uint8_t *ts, int simd, int y0, int y1);
/* simd: 1 = the AVX2 build of the same C when the CPU has it (same bits). */

#endif
