/* test_hs.c - fixed-point Horn-Schunck against its double reference (on
 * real Middlebury frames and on synthetic motion with a known answer), the
 * vector kernels (AVX2 or NEON) against the plain C bit for bit, the temporal blocking
 * against single sweeps, the reciprocal, and saturation at the extremes. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ref_flow.h"
#include "ref_hs.h"
#include "rw_arena.h"
#include "rw_cv.h"
#include "rw_error.h"
#include "rw_fixed.h"
#include "rw_flow.h"
#include "rw_hs.h"
#include "rw_simd.h"
#include "test_data.h"

typedef struct {
    rw_hs hs;
    void *mem;
} hs_box;

static void hs_make(hs_box *b, int w, int h)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_hs_layout(&b->hs, &a, w, h);
    b->mem = malloc(a.used);
    rw_arena_init(&a, b->mem, a.used);
    rw_hs_layout(&b->hs, &a, w, h);
    assert_false(a.failed);
    rw_hs_reset(&b->hs);
}

/* Mean endpoint difference between the fixed-point flow and a reference. */
static double mean_epd(const rw_hs *hs, const double *u, const double *v, double *maxd)
{
    size_t n = (size_t)hs->w * hs->h;
    double s = 0, mx = 0;
    for (size_t i = 0; i < n; i++) {
        double du = hs->u[i] / 1024.0 - u[i], dv = hs->v[i] / 1024.0 - v[i];
        double d = sqrt(du * du + dv * dv);
        s += d;
        if (d > mx)
            mx = d;
    }
    if (maxd)
        *maxd = mx;
    return s / n;
}

static void load_pair(const char *seq, uint8_t **f0, uint8_t **f1, int *w, int *h)
{
    char p0[512], p1[512];
    snprintf(p0, sizeof p0, "%s/middlebury/%s/frame10.png", rw_test_data(), seq);
    snprintf(p1, sizeof p1, "%s/middlebury/%s/frame11.png", rw_test_data(), seq);
    int w1, h1;
    assert_int_equal(rw_cv_read_image(p0, 1, f0, w, h), 0);
    assert_int_equal(rw_cv_read_image(p1, 1, f1, &w1, &h1), 0);
    assert_int_equal(*w, w1);
    assert_int_equal(*h, h1);
}

/* RubberWhale: the fixed point stays within 0.005 px (mean end-point
 * difference) of the double reference, cold start and then warm start for
 * 100 more iterations: the error does not grow with the iterations. */
static void test_rubberwhale_matches_reference(void **state)
{
    (void)state;
    uint8_t *f0, *f1;
    int w, h;
    load_pair("RubberWhale", &f0, &f1, &w, &h);
    hs_box b;
    hs_make(&b, w, h);
    rw_hs_params p = {6.0, 30, 1, 0};
    double *u = calloc((size_t)w * h, sizeof *u), *v = calloc((size_t)w * h, sizeof *v);
    assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &p), 0);
    ref_hs_flow(f0, f1, w, h, p.alpha, p.iterations, p.presmooth, u, v);
    double mx, e = mean_epd(&b.hs, u, v, &mx);
    printf("RubberWhale cold 30 it: mean |fixed - float| = %.5f px (max %.4f)\n", e, mx);
    assert_true(e <= 0.005);
    p.iterations = 100;
    assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &p), 0);
    ref_hs_flow(f0, f1, w, h, p.alpha, p.iterations, p.presmooth, u, v);
    e = mean_epd(&b.hs, u, v, &mx);
    printf("RubberWhale warm +100 it: mean |fixed - float| = %.5f px (max %.4f)\n", e, mx);
    assert_true(e <= 0.005);
    /* And the flow is real flow: against the ground truth it beats zero. */
    char fp[512];
    snprintf(fp, sizeof fp, "%s/middlebury/RubberWhale/flow10.flo", rw_test_data());
    float *gt;
    int gw, gh;
    assert_int_equal(ref_read_flo(fp, &gt, &gw, &gh), 0);
    assert_int_equal(gw, w);
    double epe = ref_epe_q10(b.hs.u, b.hs.v, gt, w * h);
    int16_t *zero = calloc((size_t)w * h, sizeof *zero);
    double epe0 = ref_epe_q10(zero, zero, gt, w * h);
    printf("RubberWhale EPE vs ground truth: %.3f px (zero flow: %.3f)\n", epe, epe0);
    assert_true(epe < 0.6 * epe0);
    free(zero);
    free(gt);
    free(u);
    free(v);
    free(b.mem);
    free(f0);
    free(f1);
}

/* Without pre-smoothing and with another alpha, on Venus; and alpha above
 * 128 (the scaled path of the coefficient kernel). */
static void test_venus_no_presmooth_and_large_alpha(void **state)
{
    (void)state;
    uint8_t *f0, *f1;
    int w, h;
    load_pair("Venus", &f0, &f1, &w, &h);
    double alphas[] = {15.0, 200.0, 480.0};
    for (int k = 0; k < 3; k++) {
        hs_box b;
        hs_make(&b, w, h);
        rw_hs_params p = {alphas[k], 40, k == 0 ? 0 : 1, 0};
        double *u = calloc((size_t)w * h, sizeof *u), *v = calloc((size_t)w * h, sizeof *v);
        assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &p), 0);
        ref_hs_flow(f0, f1, w, h, p.alpha, p.iterations, p.presmooth, u, v);
        double mx, e = mean_epd(&b.hs, u, v, &mx);
        printf("Venus alpha %.0f presmooth %d: mean |fixed - float| = %.5f px (max %.4f)\n",
               p.alpha, p.presmooth, e, mx);
        assert_true(e <= 0.005);
        free(u);
        free(v);
        free(b.mem);
    }
    free(f0);
    free(f1);
}

/* A smooth pattern translated by a known sub-pixel amount. */
static double pattern(double x, double y)
{
    return 128 + 50 * sin(x * 0.21) * cos(y * 0.17) + 30 * sin(x * 0.05 + y * 0.08);
}

static void test_known_subpixel_translation(void **state)
{
    (void)state;
    int w = 96, h = 64;
    double tu = 0.30, tv = -0.20;
    uint8_t *f0 = malloc((size_t)w * h), *f1 = malloc((size_t)w * h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            f0[y * w + x] = (uint8_t)lround(pattern(x, y));
            f1[y * w + x] = (uint8_t)lround(pattern(x - tu, y - tv));
        }
    hs_box b;
    hs_make(&b, w, h);
    rw_hs_params p = {4.0, 300, 1, 0};
    assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &p), 0);
    double su = 0, sv = 0;
    int cnt = 0;
    for (int y = 10; y < h - 10; y++)
        for (int x = 10; x < w - 10; x++) {
            su += b.hs.u[y * w + x] / 1024.0;
            sv += b.hs.v[y * w + x] / 1024.0;
            cnt++;
        }
    su /= cnt;
    sv /= cnt;
    printf("translation (%.2f, %.2f) estimated (%.3f, %.3f)\n", tu, tv, su, sv);
    assert_true(fabs(su - tu) < 0.04);
    assert_true(fabs(sv - tv) < 0.04);
    free(b.mem);
    free(f0);
    free(f1);
}

/* Extreme inputs: maximal gradients and temporal differences, the largest
 * alpha and the smallest, the state at its bounds: no overflow (UBSan), the
 * state stays within +-RW_HS_STATE_MAX, and it matches the reference. */
static void test_extremes_saturate(void **state)
{
    (void)state;
    int w = 17, h = 9;
    uint8_t *f0 = malloc((size_t)w * h), *f1 = malloc((size_t)w * h);
    for (int i = 0; i < w * h; i++) {
        f0[i] = (uint8_t)(((i % w) + (i / w)) % 2 ? 255 : 0);
        f1[i] = (uint8_t)(255 - f0[i]);
    }
    double alphas[] = {0.1, 500};
    for (int k = 0; k < 2; k++) {
        for (int simd = 0; simd < 2; simd++) {
            hs_box b;
            hs_make(&b, w, h);
            b.hs.sol.simd = simd && rw_simd_have();
            rw_qf_t *iu = malloc(sizeof *iu * w * h), *iv = malloc(sizeof *iv * w * h);
            double *du = malloc(sizeof *du * w * h), *dv = malloc(sizeof *dv * w * h);
            for (int i = 0; i < w * h; i++) {
                iu[i] = i % 3 ? 32767 : -32768;
                iv[i] = i % 2 ? -32768 : 32767;
                du[i] = iu[i] / 1024.0;
                dv[i] = iv[i] / 1024.0;
            }
            rw_hs_state_set(&b.hs.sol, iu, iv);
            rw_hs_params p = {alphas[k], 50, k, 0};
            assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &p), 0);
            for (int i = 0; i < w * h; i++) {
                assert_true(b.hs.u[i] >= -RW_HS_STATE_MAX && b.hs.u[i] <= RW_HS_STATE_MAX);
                assert_true(b.hs.v[i] >= -RW_HS_STATE_MAX && b.hs.v[i] <= RW_HS_STATE_MAX);
            }
            ref_hs_flow(f0, f1, w, h, p.alpha, p.iterations, p.presmooth, du, dv);
            double e = mean_epd(&b.hs, du, dv, NULL);
            printf("extremes alpha %.1f simd %d: mean |fixed - float| = %.5f px\n", p.alpha,
                   b.hs.sol.simd, e);
            assert_true(e <= 0.005);
            free(iu);
            free(iv);
            free(du);
            free(dv);
            free(b.mem);
        }
    }
    hs_box b;
    hs_make(&b, w, h);
    rw_hs_params bad = {0.01, 10, 1, 0};
    assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &bad), -1);
    bad.alpha = 600;
    assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &bad), -1);
    bad.alpha = 5;
    bad.iterations = 0;
    assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &bad), -1);
    free(b.mem);
    free(f0);
    free(f1);
}

/* Tiny sizes hit every border case (and sizes that are not multiples of
 * the 8-pixel block). */
static void test_tiny_sizes(void **state)
{
    (void)state;
    int sizes[][2] = {{1, 1}, {1, 5}, {5, 1}, {2, 2}, {3, 7}, {9, 3}, {17, 2}};
    for (int s = 0; s < 7; s++) {
        int w = sizes[s][0], h = sizes[s][1];
        uint8_t f0[64], f1[64];
        for (int i = 0; i < w * h; i++) {
            f0[i] = (uint8_t)(i * 37);
            f1[i] = (uint8_t)(i * 37 + 11);
        }
        hs_box b;
        hs_make(&b, w, h);
        rw_hs_params p = {5.0, 20, 1, 0};
        assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &p), 0);
        double u[64] = {0}, v[64] = {0};
        ref_hs_flow(f0, f1, w, h, 5.0, 20, 1, u, v);
        double mx, e = mean_epd(&b.hs, u, v, &mx);
        printf("%dx%d: mean |fixed - float| = %.5f px (max %.4f)\n", w, h, e, mx);
        assert_true(e <= 0.005);
        /* Long runs: along the edge direction nothing restores the flow, so
         * any bias of the rounding would accumulate here. */
        p.iterations = 500;
        assert_int_equal(rw_hs_flow(&b.hs, f0, f1, &p), 0);
        ref_hs_flow(f0, f1, w, h, 5.0, 500, 1, u, v);
        e = mean_epd(&b.hs, u, v, &mx);
        printf("%dx%d +500 it: mean |fixed - float| = %.5f px\n", w, h, e);
        assert_true(e <= 0.005);
        free(b.mem);
    }
}

/* The reciprocal: relative error below 1.3e-5 ((1/17)^4, two Newton steps
 * from the linear seed), never above 2^31, at the ends of the range and at
 * many points between. */
static void test_reciprocal(void **state)
{
    (void)state;
    uint32_t ms[] = {0x80000000u, 0x80000001u, 0xAAAAAAABu, 0xB504F334u, 0xFFFFFFFFu, 0xFFFFFFFEu};
    double worst = 0;
    for (int k = 0; k < 6 + 200000; k++) {
        uint32_t m = k < 6 ? ms[k] : 0x80000000u + (uint32_t)((k - 6) * 10737u) * 1u;
        if (k >= 6)
            m = 0x80000000u | (uint32_t)(((uint64_t)(k - 6) * 2654435761u) & 0x7FFFFFFFu);
        uint32_t y = rw_recip_q30(m);
        double exact = ldexp(1.0, 62) / m;
        assert_true(y <= 0x80000000u);
        double rel = fabs(exact - y) / exact;
        if (rel > worst)
            worst = rel;
    }
    printf("reciprocal: worst relative error %.3g\n", worst);
    assert_true(worst < 1.3e-5);
}

/* ---- bit equality of the AVX2 kernels and the plain C ---------------- */

typedef struct {
    rw_hs_solver s;
    void *mem;
} sol_box;

static void sol_make(sol_box *b, int w, int h)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_hs_solver_layout(&b->s, &a, w, h);
    b->mem = malloc(a.used);
    rw_arena_init(&a, b->mem, a.used);
    rw_hs_solver_layout(&b->s, &a, w, h);
    assert_false(a.failed);
    rw_hs_state_zero(&b->s);
}

static uint32_t lcg(uint32_t *x)
{
    *x = *x * 1664525u + 1013904223u;
    return *x >> 8;
}

/* Run one level with plain C and with AVX2 on the same inputs; compare the
 * coefficients and the state after iterations byte for byte. */
static void compare_paths(int w, int h, const uint16_t *s0, const uint16_t *s1, const int16_t *u0,
                          const int16_t *v0, double alpha, double beta, int iterations,
                          const int16_t *su, const int16_t *sv)
{
    sol_box c, x;
    sol_make(&c, w, h);
    sol_make(&x, w, h);
    c.s.simd = 0;
    x.s.simd = 1;
    rw_hs_level lv = {.s0 = s0, .s1 = s1, .lu = u0, .lv = v0, .alpha = alpha, .beta = beta};
    if (su) {
        rw_hs_state_set(&c.s, su, sv);
        rw_hs_state_set(&x.s, su, sv);
    }
    assert_int_equal(rw_hs_set_level(&c.s, &lv), 0);
    assert_int_equal(rw_hs_set_level(&x.s, &lv), 0);
    size_t nb = sizeof(rw_hs_blk) * (size_t)c.s.bw; /* a multiple of 64 */
    rw_hs_blk *bc = aligned_alloc(64, nb), *bx = aligned_alloc(64, nb);
    for (int y = 0; y < h; y++) {
        rw_hs_coef_row(&c.s, y, bc);
        rw_hs_coef_row(&x.s, y, bx);
        assert_memory_equal(bc, bx, sizeof *bc * c.s.bw);
    }
    free(bc);
    free(bx);
    rw_hs_iterate(&c.s, iterations);
    rw_hs_iterate(&x.s, iterations);
    rw_qf_t *cu = malloc(sizeof *cu * w * h), *cv = malloc(sizeof *cv * w * h);
    rw_qf_t *xu = malloc(sizeof *xu * w * h), *xv = malloc(sizeof *xv * w * h);
    rw_hs_state_get(&c.s, u0, v0, cu, cv);
    rw_hs_state_get(&x.s, u0, v0, xu, xv);
    assert_memory_equal(cu, xu, sizeof *cu * w * h);
    assert_memory_equal(cv, xv, sizeof *cv * w * h);
    free(cu);
    free(cv);
    free(xu);
    free(xv);
    free(c.mem);
    free(x.mem);
}

static void test_simd_equals_plain_c(void **state)
{
    (void)state;
    if (!rw_simd_have()) {
        printf("no vector kernel set on this CPU: plain C only, nothing to compare\n");
        skip();
    }
    /* Real frames, smoothed both ways (the smoothing kernels too). */
    uint8_t *f0, *f1;
    int w, h;
    load_pair("RubberWhale", &f0, &f1, &w, &h);
    size_t n = (size_t)w * h;
    uint16_t *a0 = malloc(n * 2), *a1 = malloc(n * 2), *b0 = malloc(n * 2), *b1 = malloc(n * 2);
    uint16_t *tmp = malloc(n * 2);
    for (int ps = 0; ps < 2; ps++) {
        rw_hs_smooth(f0, a0, tmp, w, h, ps, 0);
        rw_hs_smooth(f0, b0, tmp, w, h, ps, 1);
        assert_memory_equal(a0, b0, n * 2);
    }
    rw_hs_smooth(f1, a1, tmp, w, h, 1, 0);
    rw_hs_smooth(f1, b1, tmp, w, h, 1, 1);
    assert_memory_equal(a1, b1, n * 2);
    compare_paths(w, h, a0, a1, NULL, NULL, 6.0, 0, 70, NULL, NULL);
    compare_paths(w, h, a0, a1, NULL, NULL, 2.0, 8.0, 40, NULL, NULL);
    /* With a base flow (the pyramid's case), large and small alpha. */
    int16_t *u0 = malloc(n * 2), *v0 = malloc(n * 2);
    uint32_t seed = 12345;
    for (size_t i = 0; i < n; i++) {
        int x = (int)(i % w), y = (int)(i / w);
        u0[i] = (int16_t)(1500 * sin(x * 0.05) + (lcg(&seed) % 64) - 32);
        v0[i] = (int16_t)(-900 * cos(y * 0.07) + (x > w / 2 ? 4000 : 0));
    }
    compare_paths(w, h, a0, a1, u0, v0, 3.0, 0, 33, NULL, NULL);
    compare_paths(w, h, a0, a1, u0, v0, 300.0, 0, 5, NULL, NULL);
    compare_paths(w, h, a0, a1, u0, v0, 1.0, 20.0, 9, NULL, NULL);
    /* Random extreme inputs, odd sizes, a saturated start state. */
    int sizes[][2] = {{37, 11}, {8, 8}, {23, 1}, {64, 5}};
    for (int k = 0; k < 4; k++) {
        int ww = sizes[k][0], hh = sizes[k][1];
        size_t nn = (size_t)ww * hh;
        uint16_t *r0 = malloc(nn * 2), *r1 = malloc(nn * 2);
        int16_t *ru = malloc(nn * 2), *rv = malloc(nn * 2), *su = malloc(nn * 2),
                *sv = malloc(nn * 2);
        for (size_t i = 0; i < nn; i++) {
            r0[i] = (uint16_t)(lcg(&seed) % 2 ? 65280 : lcg(&seed) % 65281);
            r1[i] = (uint16_t)(lcg(&seed) % 2 ? 0 : lcg(&seed) % 65281);
            ru[i] = (int16_t)(lcg(&seed) % 65536 - 32768);
            rv[i] = (int16_t)(lcg(&seed) % 65536 - 32768);
            su[i] = (int16_t)(lcg(&seed) % 2 ? 32767 : -32768);
            sv[i] = (int16_t)(lcg(&seed) % 65536 - 32768);
        }
        double al[] = {0.1, 1.0, 129.0, 500.0};
        for (int j = 0; j < 4; j++) {
            compare_paths(ww, hh, r0, r1, NULL, NULL, al[j], 0, 40, su, sv);
            compare_paths(ww, hh, r0, r1, ru, rv, al[j], 0, 3, su, sv);
            compare_paths(ww, hh, r0, r1, ru, rv, al[j] > 400 ? 400 : al[j], 3.0, 35, su, sv);
        }
        free(r0);
        free(r1);
        free(ru);
        free(rv);
        free(su);
        free(sv);
    }
    free(u0);
    free(v0);
    free(a0);
    free(a1);
    free(b0);
    free(b1);
    free(tmp);
    free(f0);
    free(f1);
}

/* The gradient constancy's coefficient rows: the AVX2 kernel (4 pixels in
 * int64 lanes) gives the plain C's bits, on random and extreme frames,
 * with and without a base flow and per-pixel alpha (fw), for extreme
 * weights, zeta and alpha, and widths whose edges the scalar code does. */
static void test_gc_rows_simd(void **state)
{
    (void)state;
    if (!rw_simd_have()) {
        printf("no vector kernel set on this CPU: plain C only, nothing to compare\n");
        skip();
    }
    const int sizes[][2] = {{1, 3}, {8, 2}, {9, 3}, {17, 4}, {23, 2}, {64, 3}, {123, 5}};
    const double par[][4] = {/* grad, bright, zeta, alpha */
                             {5, 0.2, 4, 20},
                             {100, 100, 0.01, 500},
                             {100, 0, 1000, 0.1},
                             {0.5, 1, 0.3, 3},
                             {20, 0, 0.5, 1},
                             {1, 100, 50, 129},
                             /* small alpha, strong gradient term: J's roundings once made
                              * det <= 0 here (with fw = 1/16: c rounds to 1) */
                             {100, 1, 0.1, 0.1},
                             {100, 0.1, 0.3, 0.34},
                             /* brightness-heavy, alpha 0.1: the shift of a negative Jxy
                              * once rounded its size up, det <= 0 */
                             {0.02, 99.9, 1, 0.1},
                             {0.0002, 86, 10, 0.12}};
    uint32_t seed = 4242;
    for (int k = 0; k < 7; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h, np = n + 16;
        uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2), *fw = malloc(np * 2);
        int16_t *lu = malloc(n * 2), *lv = malloc(n * 2), *wts = malloc(np * 8);
        for (int pat = 0; pat < 3; pat++) {
            for (size_t i = 0; i < n; i++) {
                int xx = (int)(i % (size_t)w), yy = (int)(i / (size_t)w);
                if (pat == 2) { /* a ridge along x = y: Ix = -Iy, so Jxy < 0 */
                    int d = (xx - yy + 1000) % 5;
                    s0[i] = (uint16_t)(2500 * d * d);
                    s1[i] = (uint16_t)(lcg(&seed) % 2 ? 65280 : 0);
                } else if (pat) { /* extremes: the largest derivatives and Hessians */
                    s0[i] = (uint16_t)(((i % (size_t)w) + i / (size_t)w) % 2 ? 65280 : 0);
                    s1[i] = (uint16_t)(lcg(&seed) % 2 ? 65280 : 0);
                } else {
                    s0[i] = (uint16_t)(lcg(&seed) % 65281);
                    s1[i] = (uint16_t)(lcg(&seed) % 65281);
                }
                lu[i] = (int16_t)(lcg(&seed) % 65536 - 32768);
                lv[i] = (int16_t)(lcg(&seed) % 65536 - 32768);
            }
            for (size_t i = 0; i < np; i++) {
                fw[i] = (uint16_t)(lcg(&seed) % 3 ? 2048 : 2048 + lcg(&seed) % 30721);
                for (int j = 0; j < 4; j++)
                    wts[4 * i + j] = 4096;
            }
            for (int q = 0; q < 10; q++)
                for (int mode = 0; mode < 3; mode++) { /* plain, base flow, base flow and fw */
                    rw_hs_level lvl = {.s0 = s0,
                                       .s1 = s1,
                                       .alpha = par[q][3],
                                       .grad = par[q][0],
                                       .bright = par[q][1],
                                       .zeta = par[q][2]};
                    if (mode >= 1) {
                        lvl.lu = lu;
                        lvl.lv = lv;
                    }
                    if (mode == 2) {
                        lvl.omega = 1.9;
                        lvl.wts = wts;
                        lvl.fw = fw;
                    }
                    sol_box c, x;
                    sol_make(&c, w, h);
                    sol_make(&x, w, h);
                    c.s.simd = 0;
                    x.s.simd = 1;
                    assert_int_equal(rw_hs_set_level(&c.s, &lvl), 0);
                    assert_int_equal(rw_hs_set_level(&x.s, &lvl), 0);
                    size_t nb = sizeof(rw_hs_blk) * (size_t)c.s.bw;
                    rw_hs_blk *bc = aligned_alloc(64, nb),
                              *bx = aligned_alloc(64, nb); /* as the ring is */
                    for (int y = 0; y < h; y++) {
                        memset(bc, 0x55, nb);
                        memset(bx, 0xAA, nb);
                        rw_hs_coef_row(&c.s, y, bc);
                        rw_hs_coef_row(&x.s, y, bx);
                        assert_memory_equal(bc, bx, nb);
                        /* and 0 <= M <= I as stored: M11, M22 in [0, 1), |M12| <= 1/2,
                         * M12^2 <= M11 M22 (what the iteration bounds assume) */
                        for (int i = 0; i < w; i++) {
                            const rw_hs_blk *bb = &bc[i >> 3];
                            int j = i & 7;
                            long m11 = bb->cu[2 * j] + 32768L, m12 = bb->cu[2 * j + 1];
                            long m22 = bb->cv[2 * j + 1] + 32768L;
                            assert_true(m11 >= 0 && m11 <= 32767 && m22 >= 0 && m22 <= 32767);
                            assert_true(m12 >= -16384 && m12 <= 16384 && bb->cv[2 * j] == m12);
                            assert_true(m12 * m12 <= m11 * m22 + 65536);
                        }
                    }
                    free(bc);
                    free(bx);
                    free(c.mem);
                    free(x.mem);
                }
        }
        free(s0);
        free(s1);
        free(fw);
        free(lu);
        free(lv);
        free(wts);
    }
}

/* Two flows (u, v planes of n pixels) are the same bits. */
static void assert_same(const rw_qf_t *au, const rw_qf_t *av, const rw_qf_t *bu, const rw_qf_t *bv,
                        size_t n)
{
    assert_memory_equal(au, bu, n * sizeof *au);
    assert_memory_equal(av, bv, n * sizeof *av);
}

/* Fused iterations (temporal blocking over row bands) equal single sweeps,
 * across pass boundaries (RW_HS_JPASS for Jacobi, RW_HS_TMAX for HOR; the
 * later passes read the coefficient rows the first one made), on even and
 * odd heights down to one row (each Jacobi level makes two rows per step:
 * the last step may have one, and the clamped border rows are the band's). */
static void blocking_case(int w, int h);

static void test_blocking_equals_sweeps(void **state)
{
    (void)state;
    const int sizes[][2] = {{45, 38}, {45, 37}, {19, 3}, {9, 2}, {17, 1}, {1, 5}};
    for (int z = 0; z < 6; z++)
        blocking_case(sizes[z][0], sizes[z][1]);
}

static void blocking_case(int w, int h)
{
    size_t n = (size_t)w * h;
    uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2);
    uint32_t seed = 99;
    for (size_t i = 0; i < n; i++) {
        s0[i] = (uint16_t)(lcg(&seed) % 65281);
        s1[i] = (uint16_t)((s0[i] + lcg(&seed) % 4000) % 65281);
    }
    const int counts[] = {
        1,          RW_HS_JPASS - 1, RW_HS_JPASS,       RW_HS_JPASS + 1, 2 * RW_HS_JPASS + 3,
        RW_HS_TMAX, RW_HS_TMAX + 1,  2 * RW_HS_TMAX + 5};
    for (int simd = 0; simd < 2; simd++)
        for (int k = 0; k < 16; k++) {
            sol_box a, b;
            sol_make(&a, w, h);
            sol_make(&b, w, h);
            a.s.simd = b.s.simd = simd && rw_simd_have();
            rw_hs_level lv = {.s0 = s0, .s1 = s1, .alpha = 2.0, .beta = k % 2 ? 3.0 : 0};
            assert_int_equal(rw_hs_set_level(&a.s, &lv), 0);
            assert_int_equal(rw_hs_set_level(&b.s, &lv), 0);
            rw_hs_iterate(&a.s, counts[k / 2]);
            for (int i = 0; i < counts[k / 2]; i++)
                rw_hs_iterate(&b.s, 1);
            rw_qf_t *au = malloc(n * 2), *av = malloc(n * 2), *bu = malloc(n * 2),
                    *bv = malloc(n * 2);
            rw_hs_state_get(&a.s, NULL, NULL, au, av);
            rw_hs_state_get(&b.s, NULL, NULL, bu, bv);
            assert_same(au, av, bu, bv, n);
            free(au);
            free(av);
            free(bu);
            free(bv);
            free(a.mem);
            free(b.mem);
        }
    free(s0);
    free(s1);
}

/* The coefficient rows are made once per level and kept for its later
 * passes and calls: a new level (other frames, the same size) and a switch
 * between the AVX2 and plain C kernels between calls (SOR's AVX2 rows are
 * packed) must not reuse them. Jacobi, HOR and SOR, against a fresh solver. */
static void test_coef_rows_kept(void **state)
{
    (void)state;
    int w = 37, h = 23;
    size_t n = (size_t)w * h;
    uint16_t *a0 = malloc(n * 2), *a1 = malloc(n * 2), *b0 = malloc(n * 2), *b1 = malloc(n * 2);
    uint32_t seed = 5;
    for (size_t i = 0; i < n; i++) {
        a0[i] = (uint16_t)(lcg(&seed) % 65281);
        a1[i] = (uint16_t)((a0[i] + lcg(&seed) % 3000) % 65281);
        b0[i] = (uint16_t)(lcg(&seed) % 65281);
        b1[i] = (uint16_t)((b0[i] + lcg(&seed) % 5000) % 65281);
    }
    rw_qf_t *xu = malloc(n * 2), *xv = malloc(n * 2), *yu = malloc(n * 2), *yv = malloc(n * 2);
    const double betas[] = {0, 3.0, 0}, omegas[] = {0, 0, 1.9};
    for (int m = 0; m < 3; m++) {
        rw_hs_level la = {.s0 = a0, .s1 = a1, .alpha = 2.0, .beta = betas[m], .omega = omegas[m]};
        rw_hs_level lb = la;
        lb.s0 = b0;
        lb.s1 = b1;
        sol_box x, y;
        sol_make(&x, w, h);
        sol_make(&y, w, h);
        /* x: 2 passes on level a, then level b from zero in two calls, the
         * second with the other kernels where the CPU has AVX2 */
        assert_int_equal(rw_hs_set_level(&x.s, &la), 0);
        rw_hs_iterate(&x.s, 2 * RW_HS_JPASS + 1);
        assert_int_equal(rw_hs_set_level(&x.s, &lb), 0);
        rw_hs_state_zero(&x.s);
        rw_hs_iterate(&x.s, 7);
        x.s.simd = !x.s.simd && rw_simd_have();
        rw_hs_iterate(&x.s, RW_HS_JPASS + 4);
        /* y: level b only, in one call */
        assert_int_equal(rw_hs_set_level(&y.s, &lb), 0);
        rw_hs_iterate(&y.s, 7 + RW_HS_JPASS + 4);
        rw_hs_state_get(&x.s, NULL, NULL, xu, xv);
        rw_hs_state_get(&y.s, NULL, NULL, yu, yv);
        assert_same(xu, xv, yu, yv, n);
        free(x.mem);
        free(y.mem);
    }
    free(xu);
    free(xv);
    free(yu);
    free(yv);
    free(a0);
    free(a1);
    free(b0);
    free(b1);
}

/* ---- red-black SOR ------------------------------------------------------ */

/* One level with SOR on a solver: random or given frames, optional base
 * flow pull and start state; the state after `iterations`, as Q10 planes. */
static const int16_t *g_wts; /* robust weights for sor_run (NULL = none) */
static const uint16_t *g_fw;

static void sor_run(int w, int h, const uint16_t *s0, const uint16_t *s1, const int16_t *lu,
                    const int16_t *lv, const int16_t *su, const int16_t *sv, double alpha,
                    double omega, int iterations, int simd, int one_by_one, rw_qf_t *u, rw_qf_t *v)
{
    sol_box b;
    sol_make(&b, w, h);
    b.s.simd = simd;
    rw_hs_level lv0 = {.s0 = s0,
                       .s1 = s1,
                       .lu = lu,
                       .lv = lv,
                       .alpha = alpha,
                       .omega = omega,
                       .wts = g_wts,
                       .fw = g_fw};
    if (su)
        rw_hs_state_set(&b.s, su, sv);
    assert_int_equal(rw_hs_set_level(&b.s, &lv0), 0);
    if (one_by_one)
        for (int i = 0; i < iterations; i++)
            rw_hs_iterate(&b.s, 1);
    else
        rw_hs_iterate(&b.s, iterations);
    rw_hs_state_get(&b.s, NULL, NULL, u, v);
    free(b.mem);
}

/* The AVX2 SOR kernel gives the plain C's bits, and fused iterations (the
 * wavefront, across pass boundaries at RW_HS_TMAX - 1) give the bits of
 * one sweep at a time: random frames, a base-flow pull, a start state with
 * extreme values (the saturations), omega 1 (Gauss-Seidel) and 1.9. */
static void sor_simd_case(int w, int h)
{
    size_t n = (size_t)w * h;
    uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2);
    int16_t *lu = malloc(n * 2), *lv = malloc(n * 2), *su = malloc(n * 2), *sv = malloc(n * 2);
    uint32_t seed = 5;
    for (size_t i = 0; i < n; i++) {
        s0[i] = (uint16_t)(lcg(&seed) % 65281);
        s1[i] = (uint16_t)((s0[i] + lcg(&seed) % 6000) % 65281);
        lu[i] = (int16_t)((int)(lcg(&seed) % 8001) - 4000);
        lv[i] = (int16_t)((int)(lcg(&seed) % 8001) - 4000);
        int e = (int)(lcg(&seed) % 16);
        su[i] = (int16_t)(e == 0 ? 32767 : (e == 1 ? -32768 : (int)(lcg(&seed) % 4001) - 2000));
        sv[i] = (int16_t)(e == 2 ? 32767 : (e == 3 ? -32768 : (int)(lcg(&seed) % 4001) - 2000));
    }
    rw_qf_t *au = malloc(n * 2), *av = malloc(n * 2), *bu = malloc(n * 2), *bv = malloc(n * 2);
    const int counts[] = {1, RW_HS_TMAX - 2, RW_HS_TMAX - 1, RW_HS_TMAX, 2 * RW_HS_TMAX + 5};
    const double omegas[] = {1.0, 1.9};
    int have = rw_simd_have();
    for (int k = 0; k < 5; k++)
        for (int o = 0; o < 2; o++) {
            const int16_t *pl = k % 2 ? lu : NULL, *pv = k % 2 ? lv : NULL;
            sor_run(w, h, s0, s1, pl, pv, su, sv, 3.0, omegas[o], counts[k], 0, 0, au, av);
            sor_run(w, h, s0, s1, pl, pv, su, sv, 3.0, omegas[o], counts[k], 0, 1, bu, bv);
            assert_same(au, av, bu, bv, n);
            if (have) {
                sor_run(w, h, s0, s1, pl, pv, su, sv, 3.0, omegas[o], counts[k], 1, 0, bu, bv);
                assert_same(au, av, bu, bv, n);
                sor_run(w, h, s0, s1, pl, pv, su, sv, 3.0, omegas[o], counts[k], 1, 1, bu, bv);
                assert_same(au, av, bu, bv, n);
            }
        }
    if (!have)
        printf("no vector kernel set on this CPU: plain C only (fused = single sweeps checked)\n");
    free(au), free(av), free(bu), free(bv);
    free(s0), free(s1), free(lu), free(lv), free(su), free(sv);
}

static void test_sor_simd_and_blocking(void **state)
{
    (void)state;
    /* widths not a multiple of the block: 6 blocks of 8 (the AVX2 kernel's
     * pairs) and 5 (a last block alone) */
    sor_simd_case(45, 38);
    sor_simd_case(37, 21);
    /* one vector per plane (w <= 16), w a multiple of 16, single rows */
    const int ws[] = {1, 2, 3, 8, 9, 15, 16, 17, 32, 33};
    for (int i = 0; i < 10; i++)
        for (int hh = 1; hh <= 3; hh++)
            sor_simd_case(ws[i], hh);
}

/* The robust (weighted) SOR: AVX2 = plain C and fused = single sweeps, bit
 * for bit, with random weights; uniform weights (4 x 1.0, fw 1) give the
 * unweighted SOR's bits; and against the double reference with the same
 * weights (those of a flow with motion edges, rw_flow_robust_weights;
 * RubberWhale, 40 iterations) within 0.005 px. */
static void sor_weighted_case(int w, int h)
{
    size_t n = (size_t)w * h, np = n + 16; /* rows are read in blocks of 16 pixels */
    uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2), *fw = malloc(np * 2), *fw1 = malloc(np * 2);
    int16_t *lu = malloc(n * 2), *lv = malloc(n * 2), *su = malloc(n * 2), *sv = malloc(n * 2);
    int16_t *k = malloc(np * 8), *k1 = malloc(np * 8);
    uint32_t seed = 11;
    for (size_t i = 0; i < n; i++) {
        s0[i] = (uint16_t)(lcg(&seed) % 65281);
        s1[i] = (uint16_t)((s0[i] + lcg(&seed) % 6000) % 65281);
        lu[i] = (int16_t)((int)(lcg(&seed) % 4001) - 2000);
        lv[i] = (int16_t)((int)(lcg(&seed) % 4001) - 2000);
        su[i] = (int16_t)((int)(lcg(&seed) % 4001) - 2000);
        sv[i] = (int16_t)((int)(lcg(&seed) % 4001) - 2000);
    }
    for (size_t i = 0; i < np; i++) {
        int a = (int)(lcg(&seed) % 8000), b = (int)(lcg(&seed) % 4000),
            c = (int)(lcg(&seed) % 4000);
        k[4 * i] = (int16_t)a;
        k[4 * i + 1] = (int16_t)b;
        k[4 * i + 2] = (int16_t)c;
        k[4 * i + 3] = (int16_t)(16384 - a - b - c);
        fw[i] = (uint16_t)(2048 + lcg(&seed) % 30721);
        k1[4 * i] = k1[4 * i + 1] = k1[4 * i + 2] = k1[4 * i + 3] = 4096;
        fw1[i] = 32768;
    }
    rw_qf_t *au = malloc(n * 2), *av = malloc(n * 2), *bu = malloc(n * 2), *bv = malloc(n * 2);
    const int counts[] = {1, RW_HS_TMAX - 1, 2 * RW_HS_TMAX + 5};
    for (int c = 0; c < 3; c++) {
        g_wts = k;
        g_fw = fw;
        sor_run(w, h, s0, s1, lu, lv, su, sv, 3.0, 1.9, counts[c], 0, 0, au, av);
        sor_run(w, h, s0, s1, lu, lv, su, sv, 3.0, 1.9, counts[c], 0, 1, bu, bv);
        assert_same(au, av, bu, bv, n);
        if (rw_simd_have()) {
            sor_run(w, h, s0, s1, lu, lv, su, sv, 3.0, 1.9, counts[c], 1, 0, bu, bv);
            assert_same(au, av, bu, bv, n);
        }
        /* uniform weights = no weights */
        g_wts = k1;
        g_fw = fw1;
        sor_run(w, h, s0, s1, lu, lv, su, sv, 3.0, 1.9, counts[c], rw_simd_have(), 0, au, av);
        g_wts = NULL;
        g_fw = NULL;
        sor_run(w, h, s0, s1, lu, lv, su, sv, 3.0, 1.9, counts[c], rw_simd_have(), 0, bu, bv);
        assert_same(au, av, bu, bv, n);
    }
    /* refused: weights without SOR, or one of the two arrays only */
    sol_box jb;
    sol_make(&jb, w, h);
    rw_hs_level bad = {.s0 = s0, .s1 = s1, .alpha = 3.0, .wts = k, .fw = fw};
    assert_int_equal(rw_hs_set_level(&jb.s, &bad), RW_EINVAL);
    bad.omega = 1.9;
    bad.fw = NULL;
    assert_int_equal(rw_hs_set_level(&jb.s, &bad), RW_EINVAL);
    free(jb.mem);
    free(au), free(av), free(bu), free(bv);
    free(s0), free(s1), free(fw), free(fw1), free(lu), free(lv), free(su), free(sv), free(k),
        free(k1);
}

static void test_sor_weighted(void **state)
{
    (void)state;
    sor_weighted_case(45, 38); /* 6 blocks of 8 */
    sor_weighted_case(37, 21); /* 5: a last block alone */
    const int ws[] = {1, 2, 3, 16, 17, 32};
    for (int i = 0; i < 6; i++)
        for (int hh = 1; hh <= 2; hh++)
            sor_weighted_case(ws[i], hh);
    int w, h;
    size_t n, np;
    /* against the double reference, same weights, on real frames */
    uint8_t *f0, *f1;
    load_pair("RubberWhale", &f0, &f1, &w, &h);
    n = (size_t)w * h;
    np = n + 16;
    uint16_t *a0 = malloc(n * 2), *a1 = malloc(n * 2), *tmp = malloc(n * 2), *fwr = malloc(np * 2);
    int16_t *kr = malloc(np * 8);
    rw_hs_smooth(f0, a0, tmp, w, h, 1, 0);
    rw_hs_smooth(f1, a1, tmp, w, h, 1, 0);
    double *da = malloc(n * sizeof *da), *db = malloc(n * sizeof *db);
    ref_smooth(f0, da, w, h, 1);
    ref_smooth(f1, db, w, h, 1);
    double *dk = malloc(4 * n * sizeof *dk), *dfw = malloc(n * sizeof *dfw);
    /* the weights of a base flow with motion edges (a disc moving by 3 px on
     * a background moving by a ramp), as rw_flow makes them */
    int16_t *bu0 = malloc(n * 2), *bv0 = malloc(n * 2);
    uint16_t *raw = malloc(n * 4), *lut = malloc((RW_FLOW_RLUT + 1) * 2);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            int in = (x - w / 2) * (x - w / 2) + (y - h / 2) * (y - h / 2) < (h / 3) * (h / 3);
            bu0[y * w + x] = (int16_t)(in ? 3072 : 512 * x / w);
            bv0[y * w + x] = (int16_t)(in ? -1024 : 0);
        }
    rw_flow_robust_table(lut, RW_FLOW_ROBUST_WMIN);
    memset(kr, 0, np * 8);
    memset(fwr, 0, np * 2);
    uint32_t *scr = malloc(sizeof *scr * 2 * (size_t)w);
    rw_flow_robust_weights(bu0, bv0, w, h, 51, lut, raw, kr, fwr, scr, 1);
    free(scr);
    for (size_t i = 0; i < n; i++) {
        for (int e = 0; e < 4; e++)
            dk[4 * i + e] = kr[4 * i + e] / 4096.0;
        dfw[i] = fwr[i] / 32768.0;
    }
    free(bu0), free(bv0), free(raw), free(lut);
    rw_qf_t *u = malloc(n * 2), *v = malloc(n * 2);
    double *ru = calloc(n, sizeof *ru), *rv = calloc(n, sizeof *rv);
    g_wts = kr;
    g_fw = fwr;
    sor_run(w, h, a0, a1, NULL, NULL, NULL, NULL, 6.0, 1.9, 40, rw_simd_have(), 0, u, v);
    g_wts = NULL;
    g_fw = NULL;
    ref_hs_level_sor_w(da, db, NULL, NULL, w, h, 6.0, 1.9, dk, dfw, 40, ru, rv);
    double mx, e = ref_flow_diff(u, v, ru, rv, (int)n, &mx);
    printf("RubberWhale weighted SOR 40 it: mean |fixed - float| = %.5f px (max %.4f)\n", e, mx);
    assert_true(e <= 0.005);
    free(u), free(v), free(ru), free(rv), free(dk), free(dfw), free(da), free(db);
    free(a0), free(a1), free(tmp), free(fwr), free(kr), free(f0), free(f1);
}

/* RubberWhale: SOR in fixed point stays within 0.005 px of its double
 * reference, and it is what it is for: from a cold start on the full
 * frame, 20 SOR iterations (40 half sweeps) are nearer the converged
 * solution than 80 Jacobi iterations. Refused: omega outside
 * [1, 2), SOR with the HOR smoothness. */
static void test_sor_reference_and_convergence(void **state)
{
    (void)state;
    uint8_t *f0, *f1;
    int w, h;
    load_pair("RubberWhale", &f0, &f1, &w, &h);
    size_t n = (size_t)w * h;
    uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2), *tmp = malloc(n * 2);
    rw_hs_smooth(f0, s0, tmp, w, h, 1, 0);
    rw_hs_smooth(f1, s1, tmp, w, h, 1, 0);
    double *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
    ref_smooth(f0, a, w, h, 1);
    ref_smooth(f1, b, w, h, 1);
    double alpha = 6.0;
    rw_qf_t *u = malloc(n * 2), *v = malloc(n * 2);
    double *ru = calloc(n, sizeof *ru), *rv = calloc(n, sizeof *rv);
    /* fixed vs float, 40 iterations */
    sor_run(w, h, s0, s1, NULL, NULL, NULL, NULL, alpha, 1.9, 40, rw_simd_have(), 0, u, v);
    ref_hs_level_sor_w(a, b, NULL, NULL, w, h, alpha, 1.9, NULL, NULL, 40, ru, rv);
    double mx, e = ref_flow_diff(u, v, ru, rv, (int)n, &mx);
    printf("RubberWhale SOR 40 it: mean |fixed - float| = %.5f px (max %.4f)\n", e, mx);
    assert_true(e <= 0.005);
    /* the converged solution (float, 1000 SOR iterations) */
    memset(ru, 0, n * sizeof *ru);
    memset(rv, 0, n * sizeof *rv);
    ref_hs_level_sor_w(a, b, NULL, NULL, w, h, alpha, 1.9, NULL, NULL, 1000, ru, rv);
    sol_box jb;
    sol_make(&jb, w, h);
    rw_hs_level lj = {.s0 = s0, .s1 = s1, .alpha = alpha};
    assert_int_equal(rw_hs_set_level(&jb.s, &lj), 0);
    rw_hs_iterate(&jb.s, 80);
    rw_hs_state_get(&jb.s, NULL, NULL, u, v);
    double ej = ref_flow_diff(u, v, ru, rv, (int)n, &mx);
    double es[3];
    const int sit[3] = {10, 20, 40};
    for (int k = 0; k < 3; k++) {
        sor_run(w, h, s0, s1, NULL, NULL, NULL, NULL, alpha, 1.9, sit[k], rw_simd_have(), 0, u, v);
        es[k] = ref_flow_diff(u, v, ru, rv, (int)n, &mx);
    }
    printf("distance to the converged solution: Jacobi 80 it %.4f px, SOR 10 / 20 / 40 it "
           "%.4f / %.4f / %.4f px\n",
           ej, es[0], es[1], es[2]);
    assert_true(es[1] < ej);
    /* refused */
    rw_hs_level bad = {.s0 = s0, .s1 = s1, .alpha = alpha, .omega = 0.5};
    assert_int_equal(rw_hs_set_level(&jb.s, &bad), RW_EINVAL);
    bad.omega = 2.0;
    assert_int_equal(rw_hs_set_level(&jb.s, &bad), RW_EINVAL);
    bad.omega = 1.5;
    bad.beta = 4;
    assert_int_equal(rw_hs_set_level(&jb.s, &bad), RW_EINVAL);
    free(jb.mem);
    free(u), free(v), free(ru), free(rv), free(a), free(b);
    free(s0), free(s1), free(tmp), free(f0), free(f1);
}

/* The state keeps its values when rw_hs_set_level moves it between the
 * Jacobi layout and SOR's (even and odd pixels in planes) and back, and
 * rw_hs_state_set/get read and write either layout, plain C and AVX2. */
static void test_state_layouts(void **state)
{
    (void)state;
    const int sizes[5][2] = {{1, 1}, {2, 3}, {15, 3}, {16, 2}, {77, 9}};
    uint32_t seed = 7;
    for (int k = 0; k < 5; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h;
        sol_box b;
        sol_make(&b, w, h);
        uint16_t *fr = calloc(n, 2);
        rw_qf_t *u[2], *v[2], *gu = malloc(n * 2), *gv = malloc(n * 2);
        for (int j = 0; j < 2; j++) {
            u[j] = malloc(n * 2);
            v[j] = malloc(n * 2);
            for (size_t i = 0; i < n; i++) {
                u[j][i] = (rw_qf_t)((int)(lcg(&seed) % 32001) - 16000);
                v[j][i] = (rw_qf_t)((int)(lcg(&seed) % 32001) - 16000);
            }
        }
        rw_hs_level jac = {.s0 = fr, .s1 = fr, .alpha = 2.0}, sor = jac;
        sor.omega = 1.5;
        /* set in one layout, moved to the other, read in both builds */
        rw_hs_state_set(&b.s, u[0], v[0]); /* in the Jacobi layout */
        for (int step = 0; step < 4; step++) {
            int j = step < 2 ? 0 : 1;
            if (step == 2)
                rw_hs_state_set(&b.s, u[1], v[1]); /* written in the SOR layout */
            assert_int_equal(rw_hs_set_level(&b.s, step % 2 ? &jac : &sor), 0);
            assert_int_equal(b.s.split, step % 2 ? 0 : 1);
            for (int simd = 0; simd < 2; simd++) {
                b.s.simd = simd && rw_simd_have();
                rw_hs_state_get(&b.s, NULL, NULL, gu, gv);
                assert_memory_equal(gu, u[j], n * 2);
                assert_memory_equal(gv, v[j], n * 2);
            }
        }
        free(fr);
        for (int j = 0; j < 2; j++) {
            free(u[j]);
            free(v[j]);
        }
        free(gu);
        free(gv);
        free(b.mem);
    }
}

/* The state's layout through the sequences a caller can make: a state set
 * after an SOR level is chosen and iterated (the SOR layout's halo from
 * rw_hs_state_set), Jacobi iterations after SOR ones (the state moved
 * back), and a refused level, which leaves the solver as it was; each
 * against the same steps in another order, plain C and AVX2. */
static void layout_run(int w, int h, const uint16_t *s0, const uint16_t *s1, const rw_qf_t *su,
                       const rw_qf_t *sv, int order, int simd, rw_qf_t *u, rw_qf_t *v)
{
    sol_box b;
    sol_make(&b, w, h);
    b.s.simd = simd;
    rw_hs_level jac = {.s0 = s0, .s1 = s1, .alpha = 3.0}, sor = jac, bad = jac;
    sor.omega = 1.7;
    bad.omega = 2.5;  /* refused */
    if (order == 0) { /* state first, then the SOR level */
        rw_hs_state_set(&b.s, su, sv);
        assert_int_equal(rw_hs_set_level(&b.s, &sor), 0);
    } else { /* the SOR level first (and a refused one), then the state */
        assert_int_equal(rw_hs_set_level(&b.s, &sor), 0);
        assert_int_equal(rw_hs_set_level(&b.s, &bad), RW_EINVAL);
        rw_hs_state_set(&b.s, su, sv);
    }
    rw_hs_iterate(&b.s, 7);
    assert_int_equal(rw_hs_set_level(&b.s, &jac), 0);
    if (order == 1)
        assert_int_equal(rw_hs_set_level(&b.s, &bad), RW_EINVAL);
    rw_hs_iterate(&b.s, 5); /* Jacobi on the state SOR left */
    rw_hs_state_get(&b.s, NULL, NULL, u, v);
    free(b.mem);
}

static void test_layout_sequences(void **state)
{
    (void)state;
    const int sizes[4][2] = {{1, 2}, {2, 3}, {16, 3}, {37, 5}};
    uint32_t seed = 31;
    for (int k = 0; k < 4; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h;
        uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2);
        rw_qf_t *su = malloc(n * 2), *sv = malloc(n * 2), *u[4], *v[4];
        for (size_t i = 0; i < n; i++) {
            s0[i] = (uint16_t)(lcg(&seed) % 65281);
            s1[i] = (uint16_t)((s0[i] + lcg(&seed) % 6000) % 65281);
            su[i] = (rw_qf_t)((int)(lcg(&seed) % 4001) - 2000);
            sv[i] = (rw_qf_t)((int)(lcg(&seed) % 4001) - 2000);
        }
        for (int j = 0; j < 4; j++) {
            u[j] = malloc(n * 2);
            v[j] = malloc(n * 2);
            layout_run(w, h, s0, s1, su, sv, j % 2, j >= 2 && rw_simd_have(), u[j], v[j]);
        }
        for (int j = 1; j < 4; j++)
            assert_same(u[0], v[0], u[j], v[j], n);
        /* and not the state it started from: the iterations ran */
        assert_true(memcmp(u[0], su, n * 2) != 0 || memcmp(v[0], sv, n * 2) != 0);
        for (int j = 0; j < 4; j++) {
            free(u[j]);
            free(v[j]);
        }
        free(s0);
        free(s1);
        free(su);
        free(sv);
    }
}

/* The state read back (AVX2: 16 pixels by shifts and packs, then a
 * saturating add) gives the plain C's values: random states and base flows
 * over the whole int16 range (the sum saturates), with and without a base
 * flow, widths that are not multiples of 16. */
static void test_state_get_simd(void **state)
{
    (void)state;
    if (!rw_simd_have()) {
        printf("no vector kernel set on this CPU: plain C only\n");
        skip();
    }
    const int sizes[4][2] = {{1, 1}, {15, 3}, {16, 2}, {77, 9}};
    uint32_t seed = 99;
    for (int k = 0; k < 4; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h;
        sol_box b;
        sol_make(&b, w, h);
        rw_qf_t *su = malloc(n * 2), *sv = malloc(n * 2), *u0 = malloc(n * 2), *v0 = malloc(n * 2);
        for (size_t i = 0; i < n; i++) { /* the generator's top 16 bits: any int16 */
            su[i] = (rw_qf_t)(lcg(&seed) >> 8);
            sv[i] = (rw_qf_t)(lcg(&seed) >> 8);
            u0[i] = (rw_qf_t)(lcg(&seed) >> 8);
            v0[i] = (rw_qf_t)(lcg(&seed) >> 8);
        }
        rw_hs_state_set(&b.s, su, sv);
        rw_qf_t *a[4], *c[4];
        for (int j = 0; j < 4; j++) {
            a[j] = malloc(n * 2);
            c[j] = malloc(n * 2);
        }
        for (int base = 0; base < 2; base++) {
            b.s.simd = 0;
            rw_hs_state_get(&b.s, base ? u0 : NULL, base ? v0 : NULL, a[2 * base], a[2 * base + 1]);
            b.s.simd = 1;
            rw_hs_state_get(&b.s, base ? u0 : NULL, base ? v0 : NULL, c[2 * base], c[2 * base + 1]);
        }
        for (int j = 0; j < 4; j++)
            assert_memory_equal(a[j], c[j], n * 2);
        for (size_t i = 0; i < n; i++) { /* and the definition */
            assert_int_equal(a[0][i], su[i]);
            assert_int_equal(a[2][i], rw_sat16(u0[i] + su[i]));
            assert_int_equal(a[3][i], rw_sat16(v0[i] + sv[i]));
        }
        for (int j = 0; j < 4; j++) {
            free(a[j]);
            free(c[j]);
        }
        free(su), free(sv), free(u0), free(v0), free(b.mem);
    }
}

/* The batched ratio (reciprocals 8 at a time) gives rw_ratio64's values:
 * random numerators and denominators over the whole 64-bit range, every
 * rounding mode, counts around the batch's chunk of 64, both builds. */
static void test_ratio_batch(void **state)
{
    (void)state;
    enum { N = 131 };
    uint64_t n[N], d[N], out[N];
    uint64_t seed = 88172645463325252ull;
    for (int rep = 0; rep < 20; rep++) {
        for (int i = 0; i < N; i++) {
            seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
            int sh = (int)(seed % 64);
            n[i] = rep % 4 == 0 && i % 5 == 0 ? 0 : (seed >> 3) >> sh;
            seed ^= seed << 13, seed ^= seed >> 7, seed ^= seed << 17;
            d[i] = ((seed >> 5) >> (seed % 60)) | 1;
        }
        int q = rep % 3 == 0 ? 8 : (rep % 3 == 1 ? 15 : 30);
        uint64_t lim = rep % 2 ? 255 : (uint64_t)1 << 40;
        for (int mode = 0; mode < 3; mode++)
            for (int simd = 0; simd < 2; simd++) {
                int cnt = 60 + rep * 3 > N ? N : 60 + rep * 3;
                rw_ratio64_batch(n, d, cnt, q, lim, mode, out, simd);
                for (int i = 0; i < cnt; i++)
                    assert_true(out[i] == rw_ratio64(n[i], d[i], q, lim, mode));
            }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rubberwhale_matches_reference),
        cmocka_unit_test(test_venus_no_presmooth_and_large_alpha),
        cmocka_unit_test(test_known_subpixel_translation),
        cmocka_unit_test(test_extremes_saturate),
        cmocka_unit_test(test_tiny_sizes),
        cmocka_unit_test(test_reciprocal),
        cmocka_unit_test(test_simd_equals_plain_c),
        cmocka_unit_test(test_blocking_equals_sweeps),
        cmocka_unit_test(test_coef_rows_kept),
        cmocka_unit_test(test_sor_simd_and_blocking),
        cmocka_unit_test(test_sor_reference_and_convergence),
        cmocka_unit_test(test_sor_weighted),
        cmocka_unit_test(test_state_get_simd),
        cmocka_unit_test(test_state_layouts),
        cmocka_unit_test(test_layout_sequences),
        cmocka_unit_test(test_gc_rows_simd),
        cmocka_unit_test(test_ratio_batch),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
