/* ref_hs.h - double-precision reference of the Horn-Schunck in rw_hs.h:
 * the same smoothing, derivatives, neighbour mean, Jacobi update and the
 * same saturations (neighbour sums +-32767/1024 px, K +-6 px, base-flow
 * Laplacian +-32767/4096 px, linearised residual +-65535/256 grey), in real
 * numbers without any rounding. Used by the tests to bound the fixed-point error.
 * Also: Middlebury .flo reading and end-point error helpers. */
#ifndef REF_HS_H
#define REF_HS_H

#include <stdint.h>

/* 5x5 binomial (presmooth) or identity, in grey levels. */
void ref_smooth(const uint8_t *src, double *dst, int w, int h, int presmooth);

/* One level: frames s0 and s1 (s1 already warped by the base flow; grey),
 * the base flow's smoothness pull lu/lv (px, NULL = none), increment du/dv
 * (in: start, out: result). beta > 0: the HOR smoothness and damped Jacobi. */
void ref_hs_level(const double *s0, const double *s1, const double *lu, const double *lv, int w,
                  int h, double alpha, double beta, int iterations, double *du, double *dv);

/* The iterations of a level from its coefficients (G or M, K in px). */
void ref_iterate(const double *gxx, const double *gxy, const double *gyy, const double *ku,
                 const double *kv, int w, int h, double alpha, double beta, int iterations,
                 double *du, double *dv);

/* The robust smoothness (rw_flow_robust_weights in real numbers, with the
 * same quantised argument: w = 1 / sqrt(1 + floor(16 t) / 16), t = d^2 /
 * eps^2, at least 1/16): per pixel 4 weights (l, r, u, d) summing to 4 and
 * fw = (sum of the raw weights) / 4. */
void ref_robust_weights(const double *u0, const double *v0, int w, int h, double eps, double *k,
                        double *fw);
/* The weighted pull: sum_e k_e (u0_e - u0) / 4, saturated like the fixed point. */
void ref_pull_weighted(const double *u0, int w, int h, const double *k, double *lu);
/* ref_hs_level for first-order HS with red-black SOR (omega in [1, 2)):
 * each iteration moves the red pixels ((x + y) even), then the black ones,
 * to du + omega (g - du), g the Jacobi value from the current neighbours,
 * clamped to +-16033/1024 px like the fixed point; with the robust weights
 * k, fw (NULL = uniform). */
void ref_hs_level_sor_w(const double *s0, const double *s1, const double *lu, const double *lv,
                        int w, int h, double alpha, double omega, const double *k, const double *fw,
                        int iterations, double *du, double *dv);

/* First-order HS with gradient constancy (rw_hs_level.grad): the data
 * tensor bright g g^T + grad n H^T H (rw_hs_coef.c, gc_px_range) solved per pixel,
 * then SOR (omega > 0, weights k, fw as above) or Jacobi (omega = 0). */
void ref_hs_level_gc(const double *s0, const double *s1, const double *lu, const double *lv, int w,
                     int h, double alpha, double omega, const double *k, const double *fw,
                     double bright, double grad, double zeta, int iterations, double *du,
                     double *dv);

/* The smoothness pull of a base flow u0 (px): HS mean4(u0) - u0, HOR
 * target(u0) - u0, saturated as the fixed point's Q12 (+-32767/4096). */
void ref_pull(const double *u0, int w, int h, double alpha, double beta, double *lu);

/* Single level from grey frames (u, v: in warm start, out flow). */
void ref_hs_flow(const uint8_t *f0, const uint8_t *f1, int w, int h, double alpha, int iterations,
                 int presmooth, double *u, double *v);

/* Middlebury .flo reader (malloc'd w*h*2 floats). Returns 0 on success. */
int ref_read_flo(const char *path, float **uv, int *w, int *h);

/* Mean end-point error of (u, v) (any scale: value * scale = px) against
 * ground truth, entries with |gt| > 1e9 left out. */
double ref_epe_q10(const int16_t *u, const int16_t *v, const float *gt, int n);
double ref_epe_d(const double *u, const double *v, const float *gt, int n);

#endif
