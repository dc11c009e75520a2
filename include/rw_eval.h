/* rw_eval.h - pixel precision-recall evaluation of a rip-current likelihood
 * map against a truth mask (paper, "Rip Current Detection Performance
 * Evaluation").
 *
 * For each level of acceptance a = 1..255 the detected region is
 * R^a = {pixels with likelihood >= a}; against the truth region R_gt
 *   precision^a = |R^a n R_gt| / |R^a|,   recall^a = |R^a n R_gt| / |R_gt|.
 * (a = 0 would take every pixel and is left out.)
 *
 * Works in two steps on caller memory, no allocation, no files:
 *   1. rw_eval_hist_add(): 256-bin likelihood histograms of the truth-positive
 *      and truth-negative pixels (may be called for several images/frames);
 *   2. rw_eval_curve() turns them into curve points, rw_eval_summarize() into
 *      the area under the curve, average precision, best F1 and its IoU.
 *
 * Conventions (also printed by ripwatch-eval --help):
 *   - truth pixel positive when truth >= RW_EVAL_TRUTH_MIN (128); a pixel is
 *     evaluated when there is no mask or mask >= RW_EVAL_MASK_MIN (128).
 *   - Curve points with |R^a| = 0 are left out (precision undefined).
 *   - auc_pr: points in order of recall (= thresholds high to low), with the
 *     point (recall 0, precision of the highest-threshold point) prepended;
 *     trapezoids between successive points. Nothing is added beyond the
 *     largest recall reached, so the area runs up to that recall; it reaches
 *     recall 1 (at a = 1) only when every truth pixel has likelihood >= 1.
 *   - ap: sum over thresholds from high to low of (R_n - R_{n-1}) * P_n with
 *     R_0 = 0 (the step-wise area, no interpolation).
 *   - best F1 = max over points of 2 TP / (2 TP + FP + FN); on ties the
 *     highest threshold wins. IoU = TP / (TP + FP + FN) at that threshold.
 *   - With no positive truth pixel, recall, F1, AUC and AP mean nothing: they
 *     are set to 0 and summary.positives == 0 says so (a no-rip clip is
 *     judged by flagged_fraction instead).
 */
#ifndef RW_EVAL_H
#define RW_EVAL_H

#include <stddef.h>
#include <stdint.h>

#define RW_EVAL_LEVELS 256
#define RW_EVAL_MAX_POINTS 255 /* thresholds 255 .. 1 */
#define RW_EVAL_TRUTH_MIN 128
#define RW_EVAL_MASK_MIN 128
#define RW_EVAL_FLAG_LEVEL 77 /* 0.3 * 255 = 76.5, rounded: "flagged" pixels */

typedef struct {
    uint64_t pos[RW_EVAL_LEVELS]; /* likelihood histogram of truth-positive pixels */
    uint64_t neg[RW_EVAL_LEVELS]; /* ... of truth-negative pixels */
} rw_eval_hist;

typedef struct {
    int threshold;       /* a */
    uint64_t tp, fp, fn; /* |R^a n R_gt|, |R^a \ R_gt|, |R_gt \ R^a| */
    double precision;    /* tp / (tp + fp) */
    double recall;       /* tp / (tp + fn); 0 when there is no positive */
    double f1;           /* 2 tp / (2 tp + fp + fn) */
    double iou;          /* tp / (tp + fp + fn) */
} rw_pr_point;

typedef struct {
    uint64_t pixels;    /* evaluated pixels */
    uint64_t positives; /* evaluated truth-positive pixels */
    int n_points;       /* curve points (thresholds with |R^a| > 0) */
    double auc_pr;      /* see the conventions above */
    double ap;
    double max_recall; /* largest recall reached (at the lowest threshold) */
    double best_f1;
    int best_threshold; /* -1 when there is no curve point */
    double iou_at_best_f1;
    uint64_t flagged;        /* evaluated pixels with likelihood >= RW_EVAL_FLAG_LEVEL */
    double flagged_fraction; /* flagged / pixels; 0 when pixels == 0 */
} rw_eval_summary;

/* Zero both histograms. */
void rw_eval_hist_clear(rw_eval_hist *h);

/* Add n pixels: likelihood[i] goes to pos or neg by truth[i]; pixels with
 * mask[i] < RW_EVAL_MASK_MIN are skipped (mask may be NULL: all pixels).
 * Returns 0, or RW_EINVAL for a NULL h, likelihood or truth. */
int rw_eval_hist_add(rw_eval_hist *h, const uint8_t *likelihood, const uint8_t *truth,
                     const uint8_t *mask, size_t n);

/* Curve points for a = 255 down to 1, skipping empty R^a, into pts (room for
 * RW_EVAL_MAX_POINTS). Returns the number of points (0..255), or RW_EINVAL. */
int rw_eval_curve(const rw_eval_hist *h, rw_pr_point *pts);

/* Summary from the histograms and the curve rw_eval_curve() gave for them
 * (pts, n). Returns 0 or RW_EINVAL. */
int rw_eval_summarize(const rw_eval_hist *h, const rw_pr_point *pts, int n, rw_eval_summary *s);

#endif
