/* ref_flow.h - double-precision reference of rw_flow.h: the same pyramid
 * (its uint8 levels are integers and identical), bicubic warping, level
 * solves (ref_hs.h), Lucas-Kanade, the HOR-LK tensor level, median and
 * upsampling, in real numbers without rounding. */
#ifndef REF_FLOW_H
#define REF_FLOW_H

#include <stdint.h>

#include "rw_flow.h"

/* Flow from f0 to f1 (w x h grey), cold start; u, v in px. */
void ref_flow_pair(const uint8_t *f0, const uint8_t *f1, int w, int h, const rw_flow_params *p,
                   double *u, double *v);

/* Mean end-point difference (px) between a Q10 flow and a reference. */
double ref_flow_diff(const int16_t *u, const int16_t *v, const double *ru, const double *rv, int n,
                     double *maxd);

#endif
