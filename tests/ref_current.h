/* ref_current.h - double-precision reference of rw_current (rw_current.h):
 * the same cells, the same half-valid rule, clipping, exponential decay by
 * (1 - 2^-ds) per flow frame (n2 by (1 - 2^-(ds-1))), lags and statistics,
 * in real numbers without rounding (the cell mean of w = f . o / 2^14 in
 * Q10 units, unrounded). Used by tests/test_current.c to bound the
 * fixed-point error. */
#ifndef REF_CURRENT_H
#define REF_CURRENT_H

#include <stdint.h>

#define REF_CUR_MAX_LAGS 24

typedef struct {
    int w, h, cell, cw, ch, ds, nlag, ring_len, pos;
    int lag[REF_CUR_MAX_LAGS];
    double clip;                                          /* Q10 units */
    double *n, *n2, *sw, *sx, *sy, *sww, *sl, *nl, *ring; /* ring: NAN = none */
    long frames;                                          /* samples offered */
} ref_current;

/* Same arguments as rw_current_layout + reset (no offset). */
int ref_current_init(ref_current *r, int w, int h, int cell, int window, int corr_max,
                     double clip_q10);
void ref_current_free(ref_current *r);
void ref_current_add(ref_current *r, const int16_t *u, const int16_t *v, const int16_t *ox,
                     const int16_t *oy, const uint8_t *valid);
/* Cell k: the same fields as rw_current_cell (weight, n_eff, mean_w,
 * mean_x, mean_y, sd, tau, se, sigma, z), in the flow's units. */
void ref_current_stats(const ref_current *r, int k, double m_min, double rel, double min_weight,
                       double out[10]);

#endif
