/* test_eval.c - unit tests for rw_eval (pixel precision-recall, AUC, AP, F1). */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <string.h>

#include "rw_error.h"
#include "rw_eval.h"

#define TOL 1e-12

static void run(const uint8_t *lik, const uint8_t *tru, const uint8_t *mask, size_t n,
                rw_pr_point *pts, int *np, rw_eval_summary *s)
{
    rw_eval_hist h;
    rw_eval_hist_clear(&h);
    assert_int_equal(rw_eval_hist_add(&h, lik, tru, mask, n), RW_OK);
    *np = rw_eval_curve(&h, pts);
    assert_true(*np >= 0);
    assert_int_equal(rw_eval_summarize(&h, pts, *np, s), RW_OK);
}

/* A small deterministic image: 64 x 32, truth a block, likelihood from a
 * hash so the tests do not depend on rand(). */
#define GW 64
#define GH 32
static uint32_t hash32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7feb352dU;
    x ^= x >> 15;
    x *= 0x846ca68bU;
    x ^= x >> 16;
    return x;
}

static void make_truth(uint8_t *t)
{
    for (int y = 0; y < GH; y++)
        for (int x = 0; x < GW; x++)
            t[y * GW + x] = (x >= 20 && x < 36 && y >= 4 && y < 28) ? 255 : 0;
}

static void test_perfect_detector(void **state)
{
    (void)state;
    static uint8_t t[GW * GH], l[GW * GH];
    make_truth(t);
    for (int i = 0; i < GW * GH; i++)
        l[i] = t[i] ? 255 : 0;
    rw_pr_point pts[RW_EVAL_MAX_POINTS];
    rw_eval_summary s;
    int n;
    run(l, t, NULL, GW * GH, pts, &n, &s);
    assert_int_equal(n, 255); /* every R^a = the truth region */
    assert_int_equal(s.positives, 16 * 24);
    assert_int_equal(s.pixels, GW * GH);
    assert_float_equal(s.auc_pr, 1.0, TOL);
    assert_float_equal(s.ap, 1.0, TOL);
    assert_float_equal(s.best_f1, 1.0, TOL);
    assert_float_equal(s.iou_at_best_f1, 1.0, TOL);
    assert_float_equal(s.max_recall, 1.0, TOL);
    assert_int_equal(s.best_threshold, 255); /* ties: the highest threshold */

    /* graded but perfectly separated: still 1 everywhere */
    int min_pos = 255;
    for (int i = 0; i < GW * GH; i++) {
        l[i] = t[i] ? (uint8_t)(128 + hash32((uint32_t)i) % 128)
                    : (uint8_t)(hash32((uint32_t)i) % 100);
        if (t[i] && l[i] < min_pos)
            min_pos = l[i];
    }
    run(l, t, NULL, GW * GH, pts, &n, &s);
    assert_float_equal(s.auc_pr, 1.0, TOL);
    assert_float_equal(s.ap, 1.0, TOL);
    assert_float_equal(s.best_f1, 1.0, TOL);
    assert_float_equal(s.iou_at_best_f1, 1.0, TOL);
    assert_int_equal(s.best_threshold, min_pos); /* F1 = 1 from 100 up to min_pos: highest wins */
}

static void test_constant_likelihood(void **state)
{
    (void)state;
    static uint8_t t[GW * GH], l[GW * GH];
    make_truth(t);
    memset(l, 128, sizeof l);
    rw_pr_point pts[RW_EVAL_MAX_POINTS];
    rw_eval_summary s;
    int n;
    run(l, t, NULL, GW * GH, pts, &n, &s);
    double base = (16.0 * 24.0) / (GW * GH);
    assert_int_equal(n, 128); /* a = 128 .. 1 */
    for (int i = 0; i < n; i++) {
        assert_int_equal(pts[i].threshold, 128 - i);
        assert_float_equal(pts[i].precision, base, TOL);
        assert_float_equal(pts[i].recall, 1.0, TOL);
    }
    assert_float_equal(s.auc_pr, base, TOL); /* (0, base) prepended: a flat line */
    assert_float_equal(s.ap, base, TOL);
    assert_float_equal(s.best_f1, 2.0 * base / (1.0 + base), TOL);
    assert_float_equal(s.iou_at_best_f1, base, TOL);
    assert_float_equal(s.flagged_fraction, 1.0, TOL);

    /* constant 0: no curve point at all, nothing detected */
    memset(l, 0, sizeof l);
    run(l, t, NULL, GW * GH, pts, &n, &s);
    assert_int_equal(n, 0);
    assert_float_equal(s.auc_pr, 0.0, TOL);
    assert_float_equal(s.ap, 0.0, TOL);
    assert_int_equal(s.best_threshold, -1);
    assert_float_equal(s.flagged_fraction, 0.0, TOL);
}

/* The hand-computed example. Ten pixels (likelihood, truth):
 *   p1 200 +   p2 200 -   p3 150 +   p4 150 +   p5 100 -
 *   p6  50 +   p7   0 -   p8   0 +   p9   0 -   p10 100 -
 * positives 5 (p1 p3 p4 p6 p8), negatives 5; p8 is never detected (L = 0).
 *
 *   a in      R^a              TP FP FN  precision  recall  F1          IoU
 *   201..255  empty: left out
 *   151..200  p1 p2             1  1  4  1/2        1/5     2/7         1/6
 *   101..150  + p3 p4           3  1  2  3/4        3/5     6/9 = 2/3   3/6
 *    51..100  + p5 p10          3  3  2  1/2        3/5     6/11        3/8
 *     1..50   + p6              4  3  1  4/7        4/5     8/12 = 2/3  4/8
 * 200 points (a = 200 .. 1).
 * AUC: (0, 1/2) prepended; trapezoids
 *   0.2 * (1/2 + 1/2)/2 + 0.4 * (1/2 + 3/4)/2 + 0 + 0.2 * (1/2 + 4/7)/2
 *   = 0.1 + 0.25 + 3/28 = 16/35 = 0.457142857142857...
 * AP: 0.2 * 1/2 + 0.4 * 3/4 + 0 * 1/2 + 0.2 * 4/7 = 0.4 + 0.8/7 = 18/35
 * best F1 2/3, reached at a = 150 and a = 50: the higher wins -> 150, IoU 1/2.
 * max recall 4/5; flagged (L >= 77): p1 p2 p3 p4 p5 p10 -> 6/10.
 *
 * With a mask that leaves out p2 and p8 (both extremes of the first
 * example): positives 4 (p1 p3 p4 p6), negatives 4 (p5 p7 p9 p10).
 *   151..200  p1                1  0  3  1     1/4   2/5   1/4
 *   101..150  + p3 p4           3  0  1  1     3/4   6/7   3/4
 *    51..100  + p5 p10          3  2  1  3/5   3/4   6/9   3/6
 *     1..50   + p6              4  2  0  2/3   1     8/10  4/6
 * AUC: (0, 1) prepended: 0.25 * 1 + 0.5 * 1 + 0 + 0.25 * (3/5 + 2/3)/2
 *   = 0.75 + 19/120 = 109/120
 * AP: 0.25 + 0.5 + 0 + 0.25 * 2/3 = 11/12
 * best F1 6/7 at a = 150, IoU 3/4; max recall 1; flagged p1 p3 p4 p5 p10
 * -> 5/8. */
static const uint8_t hand_l[10] = {200, 200, 150, 150, 100, 50, 0, 0, 0, 100};
static const uint8_t hand_t[10] = {255, 0, 255, 255, 0, 255, 0, 255, 0, 0};

static void test_hand_example(void **state)
{
    (void)state;
    rw_pr_point pts[RW_EVAL_MAX_POINTS];
    rw_eval_summary s;
    int n;
    run(hand_l, hand_t, NULL, 10, pts, &n, &s);
    assert_int_equal(n, 200);
    assert_int_equal(pts[0].threshold, 200);
    assert_int_equal(pts[n - 1].threshold, 1);
    assert_int_equal(s.positives, 5);
    assert_int_equal(s.pixels, 10);
    /* one point from each band */
    const struct {
        int idx, tp, fp, fn;
        double p, r, f1, iou;
    } want[4] = {
        {200 - 200, 1, 1, 4, 0.5, 0.2, 2.0 / 7.0, 1.0 / 6.0},
        {200 - 150, 3, 1, 2, 0.75, 0.6, 2.0 / 3.0, 0.5},
        {200 - 100, 3, 3, 2, 0.5, 0.6, 6.0 / 11.0, 3.0 / 8.0},
        {200 - 1, 4, 3, 1, 4.0 / 7.0, 0.8, 2.0 / 3.0, 0.5},
    };
    for (int k = 0; k < 4; k++) {
        const rw_pr_point *p = &pts[want[k].idx];
        assert_int_equal(p->tp, want[k].tp);
        assert_int_equal(p->fp, want[k].fp);
        assert_int_equal(p->fn, want[k].fn);
        assert_float_equal(p->precision, want[k].p, TOL);
        assert_float_equal(p->recall, want[k].r, TOL);
        assert_float_equal(p->f1, want[k].f1, TOL);
        assert_float_equal(p->iou, want[k].iou, TOL);
    }
    assert_float_equal(s.auc_pr, 16.0 / 35.0, TOL);
    assert_float_equal(s.ap, 18.0 / 35.0, TOL);
    assert_float_equal(s.best_f1, 2.0 / 3.0, TOL);
    assert_int_equal(s.best_threshold, 150);
    assert_float_equal(s.iou_at_best_f1, 0.5, TOL);
    assert_float_equal(s.max_recall, 0.8, TOL);
    assert_int_equal(s.flagged, 6);
    assert_float_equal(s.flagged_fraction, 0.6, TOL);
}

static void test_water_mask(void **state)
{
    (void)state;
    static const uint8_t mask[10] = {255, 0, 255, 255, 255, 255, 255, 127, 128, 200};
    rw_pr_point pts[RW_EVAL_MAX_POINTS];
    rw_eval_summary s;
    int n;
    run(hand_l, hand_t, mask, 10, pts, &n, &s);
    assert_int_equal(s.pixels, 8);
    assert_int_equal(s.positives, 4);
    assert_int_equal(n, 200);
    assert_float_equal(s.auc_pr, 109.0 / 120.0, TOL);
    assert_float_equal(s.ap, 11.0 / 12.0, TOL);
    assert_float_equal(s.best_f1, 6.0 / 7.0, TOL);
    assert_int_equal(s.best_threshold, 150);
    assert_float_equal(s.iou_at_best_f1, 0.75, TOL);
    assert_float_equal(s.max_recall, 1.0, TOL);
    assert_float_equal(s.flagged_fraction, 5.0 / 8.0, TOL);

    /* an all-pass mask equals no mask */
    static const uint8_t all[10] = {128, 128, 128, 128, 128, 128, 128, 128, 128, 128};
    rw_eval_summary s2;
    run(hand_l, hand_t, all, 10, pts, &n, &s2);
    assert_float_equal(s2.auc_pr, 16.0 / 35.0, TOL);
    assert_int_equal(s2.pixels, 10);
}

static void test_inverted_detector(void **state)
{
    (void)state;
    static uint8_t t[GW * GH], good[GW * GH], inv[GW * GH];
    make_truth(t);
    /* a good but noisy detector: rips ~ 140..255, elsewhere ~ 0..150 */
    for (int i = 0; i < GW * GH; i++) {
        uint32_t r = hash32((uint32_t)i * 2654435761u + 7u);
        good[i] = t[i] ? (uint8_t)(140 + r % 116) : (uint8_t)(r % 151);
        inv[i] = (uint8_t)(255 - good[i]);
    }
    rw_pr_point pts[RW_EVAL_MAX_POINTS];
    rw_eval_summary sg, si;
    int n;
    run(good, t, NULL, GW * GH, pts, &n, &sg);
    run(inv, t, NULL, GW * GH, pts, &n, &si);
    double base = (16.0 * 24.0) / (GW * GH);
    assert_true(sg.auc_pr > 0.9);
    assert_true(sg.best_f1 > 0.8);
    assert_true(si.auc_pr < base); /* worse than guessing */
    assert_true(si.ap < base);
    assert_true(si.auc_pr < 0.5 * sg.auc_pr);
}

static void test_no_positives_and_accumulation(void **state)
{
    (void)state;
    static const uint8_t none[10] = {0};
    rw_pr_point pts[RW_EVAL_MAX_POINTS];
    rw_eval_summary s;
    int n;
    run(hand_l, none, NULL, 10, pts, &n, &s);
    assert_int_equal(s.positives, 0);
    assert_int_equal(n, 200);
    assert_float_equal(pts[0].precision, 0.0, TOL);
    assert_float_equal(s.auc_pr, 0.0, TOL);
    assert_int_equal(s.best_threshold, -1);
    assert_float_equal(s.flagged_fraction, 0.6, TOL);

    /* two halves added one after the other == the whole */
    rw_eval_hist h;
    rw_eval_hist_clear(&h);
    assert_int_equal(rw_eval_hist_add(&h, hand_l, hand_t, NULL, 4), RW_OK);
    assert_int_equal(rw_eval_hist_add(&h, hand_l + 4, hand_t + 4, NULL, 6), RW_OK);
    n = rw_eval_curve(&h, pts);
    assert_int_equal(rw_eval_summarize(&h, pts, n, &s), RW_OK);
    assert_float_equal(s.auc_pr, 16.0 / 35.0, TOL);
    assert_float_equal(s.ap, 18.0 / 35.0, TOL);

    /* bad arguments */
    assert_int_equal(rw_eval_hist_add(NULL, hand_l, hand_t, NULL, 10), RW_EINVAL);
    assert_int_equal(rw_eval_hist_add(&h, NULL, hand_t, NULL, 10), RW_EINVAL);
    assert_int_equal(rw_eval_curve(&h, NULL), RW_EINVAL);
    assert_int_equal(rw_eval_summarize(&h, pts, 256, &s), RW_EINVAL);
    assert_int_equal(rw_eval_summarize(&h, pts, n, NULL), RW_EINVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_perfect_detector),
        cmocka_unit_test(test_constant_likelihood),
        cmocka_unit_test(test_hand_example),
        cmocka_unit_test(test_water_mask),
        cmocka_unit_test(test_inverted_detector),
        cmocka_unit_test(test_no_positives_and_accumulation),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
