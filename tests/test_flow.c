/* test_flow.c - rw_flow: every method against its double reference on real
 * Middlebury frames, the AVX2 builds against the plain C bit for bit, large
 * motion through the pyramid, Lucas-Kanade's eigenvalue test, the
 * confidence, the streaming path against the single-level rw_hs, and the
 * small kernels against direct definitions, and the Middlebury end-point
 * errors of docs/flow.md's table pinned. */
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
#include "rw_cv_tools.h"
#include "rw_flow.h"
#include "rw_simd.h"
#include "test_data.h"

typedef struct {
    rw_flow f;
    void *mem;
} flow_box;

static void flow_make(flow_box *b, int w, int h, int levels, int slots)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_flow_layout(&b->f, &a, w, h, levels, slots);
    b->mem = malloc(a.used);
    rw_arena_init(&a, b->mem, a.used);
    rw_flow_layout(&b->f, &a, w, h, levels, slots);
    assert_false(a.failed);
    rw_flow_reset(&b->f);
}

/* A crop of a Middlebury pair (grey). */
static void load_crop(const char *seq, int x0, int y0, int w, int h, uint8_t **f0, uint8_t **f1)
{
    char p[512];
    uint8_t *full[2];
    int fw, fh;
    for (int k = 0; k < 2; k++) {
        snprintf(p, sizeof p, "%s/middlebury/%s/frame1%d.png", rw_test_data(), seq, k);
        assert_int_equal(rw_cv_read_image(p, 1, &full[k], &fw, &fh), 0);
    }
    *f0 = malloc((size_t)w * h);
    *f1 = malloc((size_t)w * h);
    for (int y = 0; y < h; y++) {
        memcpy(*f0 + (size_t)y * w, full[0] + (size_t)(y0 + y) * fw + x0, (size_t)w);
        memcpy(*f1 + (size_t)y * w, full[1] + (size_t)(y0 + y) * fw + x0, (size_t)w);
    }
    free(full[0]);
    free(full[1]);
}

static rw_flow_params params_for(int method)
{
    rw_flow_params p;
    rw_flow_params_default(&p);
    p.method = method;
    p.levels = 3;
    p.warps = 2;
    p.iterations = 30;
    p.alpha = method == RW_FM_HOR_HS || method == RW_FM_HOR_LK ? 2 : 10;
    p.beta = 10;
    p.presmooth = 0;
    p.median = 1;
    p.warm = 0;
    return p;
}

/* Each method, coarse to fine with warps and median, within 0.005 px of
 * its double reference (mean end-point difference), on a RubberWhale crop. */
static void test_methods_match_reference(void **state)
{
    (void)state;
    int w = 200, h = 160;
    uint8_t *f0, *f1;
    load_crop("RubberWhale", 200, 120, w, h, &f0, &f1);
    for (int m = 0; m < 8; m++) {
        /* m = 4: hs with red-black SOR iterations; 5: and the robust
         * smoothness; 6: and gradient constancy (the two-frame preset's);
         * 7: gradient constancy with Jacobi iterations */
        rw_flow_params p = params_for(m < 4 ? m : RW_FM_HS);
        if (m >= 4 && m <= 6) {
            p.omega = 1.9;
            p.iterations = 10;
        }
        if (m == 5 || m == 6) {
            p.robust = 0.05;
            p.alpha = 20;
        }
        if (m >= 6) {
            p.gradient = 5;
            p.brightness = 0.2;
            p.gradient_zeta = 4;
        }
        flow_box b;
        flow_make(&b, w, h, p.levels, 2);
        assert_int_equal(rw_flow_pair(&b.f, f0, f1, &p), 0);
        double *ru = malloc(sizeof *ru * w * h), *rv = malloc(sizeof *rv * w * h);
        ref_flow_pair(f0, f1, w, h, &p, ru, rv);
        double mx, e = ref_flow_diff(b.f.u, b.f.v, ru, rv, w * h, &mx);
        double mag = 0;
        for (int i = 0; i < w * h; i++)
            mag += hypot(ru[i], rv[i]);
        printf("%-6s: mean |fixed - float| = %.5f px (max %.3f), mean |flow| %.3f px\n",
               m < 4 ? rw_flow_method_name(m)
                     : (m == 4 ? "hs-sor" : (m == 5 ? "robust" : (m == 6 ? "grad" : "grad-j"))),
               e, mx, mag / (w * h));
        assert_true(e <= 0.005);
        assert_true(mag / (w * h) > 0.3); /* it is real flow, not zero */
        free(ru);
        free(rv);
        free(b.mem);
    }
    free(f0);
    free(f1);
}

/* A pair computed with the plain C kernels and with the AVX2 builds (where
 * the CPU has them) gives the same flow bits, and with `conf` the same
 * confidence. */
static void assert_pair_simd_equal(const uint8_t *f0, const uint8_t *f1, int w, int h,
                                   const rw_flow_params *p, int conf)
{
    flow_box a, b;
    flow_make(&a, w, h, p->levels, 2);
    flow_make(&b, w, h, p->levels, 2);
    a.f.simd = 0;
    b.f.simd = rw_simd_have_avx2();
    assert_int_equal(rw_flow_pair(&a.f, f0, f1, p), 0);
    assert_int_equal(rw_flow_pair(&b.f, f0, f1, p), 0);
    assert_memory_equal(a.f.u, b.f.u, sizeof *a.f.u * w * h);
    assert_memory_equal(a.f.v, b.f.v, sizeof *a.f.v * w * h);
    if (conf)
        assert_memory_equal(a.f.conf, b.f.conf, (size_t)w * h);
    free(a.mem);
    free(b.mem);
}

/* The AVX2 builds give the same bits as the plain C for every method. */
static void test_simd_equals_plain_c(void **state)
{
    (void)state;
    if (!rw_simd_have_avx2()) {
        printf("no AVX2 on this CPU: plain C only\n");
        skip();
    }
    int w = 123, h = 77; /* not a multiple of the 8-pixel block */
    uint8_t *f0, *f1;
    load_crop("Venus", 100, 90, w, h, &f0, &f1);
    for (int m = 0; m < 7; m++) {
        rw_flow_params p = params_for(m < 4 ? m : RW_FM_HS);
        p.iterations = 12;
        if (m >= 4)
            p.omega = 1.9; /* hs with SOR */
        if (m >= 5)
            p.robust = 0.05; /* and the robust smoothness */
        if (m == 6)
            p.gradient = 5; /* and gradient constancy */
        assert_pair_simd_equal(f0, f1, w, h, &p, 1);
    }
    free(f0);
    free(f1);
}

static double texture(double x, double y)
{
    return 128 + 45 * sin(x * 0.23 + 0.5 * sin(y * 0.09)) * cos(y * 0.19) +
           25 * sin(x * 0.071 - y * 0.053);
}

/* A fine texture (wavelengths of 9-14 px) translated by more than half a
 * wavelength: the pyramid finds it, a single level (warping from zero)
 * locks onto a wrong match. */
static double fine_texture(double x, double y)
{
    return 128 + 40 * sin(x * 0.55 + 0.8 * sin(y * 0.21)) * cos(y * 0.47) +
           30 * sin(x * 0.11 - y * 0.13) + 20 * cos(x * 0.05 + y * 0.07);
}

static void test_large_translation(void **state)
{
    (void)state;
    int w = 160, h = 120;
    double tu = 5.3, tv = -3.6;
    uint8_t *f0 = malloc((size_t)w * h), *f1 = malloc((size_t)w * h);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            f0[y * w + x] = (uint8_t)lround(fine_texture(x, y));
            f1[y * w + x] = (uint8_t)lround(fine_texture(x - tu, y - tv));
        }
    for (int levels = 1; levels <= 4; levels += 3) {
        rw_flow_params p = params_for(RW_FM_HS);
        p.levels = levels;
        p.warps = 3;
        p.iterations = 60;
        flow_box b;
        flow_make(&b, w, h, 4, 2);
        assert_int_equal(rw_flow_pair(&b.f, f0, f1, &p), 0);
        double e = 0;
        int n = 0;
        for (int y = 20; y < h - 20; y++)
            for (int x = 20; x < w - 20; x++) {
                e += hypot(b.f.u[y * w + x] / 1024.0 - tu, b.f.v[y * w + x] / 1024.0 - tv);
                n++;
            }
        e /= n;
        printf("translation (%.1f, %.1f), %d level(s): mean end-point error %.3f px\n", tu, tv,
               levels, e);
        if (levels == 1)
            assert_true(e > 1.0);
        else
            assert_true(e < 0.05);
        free(b.mem);
    }
    free(f0);
    free(f1);
}

/* Lucas-Kanade: a known sub-pixel translation on texture; on vertical
 * stripes (the aperture problem) the eigenvalue test leaves the flow 0,
 * and the confidence is low on the flat and saturated parts. */
static void test_lk_eigenvalue_test_and_confidence(void **state)
{
    (void)state;
    int w = 96, h = 64;
    uint8_t *f0 = malloc((size_t)w * h), *f1 = malloc((size_t)w * h);
    /* left third textured, middle third vertical stripes, right third flat
     * grey with a saturated square (glare) */
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double a, b;
            if (x < 32) {
                a = texture(x, y);
                b = texture(x - 0.4, y - 0.25);
            } else if (x < 64) {
                a = 128 + 60 * sin(x * 0.5);
                b = 128 + 60 * sin((x - 0.4) * 0.5);
            } else {
                a = b = (x > 72 && x < 88 && y > 20 && y < 44) ? 255 : 100;
            }
            f0[y * w + x] = (uint8_t)lround(a);
            f1[y * w + x] = (uint8_t)lround(b);
        }
    rw_flow_params p = params_for(RW_FM_LK);
    p.levels = 1;
    p.warps = 3;
    p.lk_radius = 3;
    p.lk_min_eig = 2.0;
    flow_box b;
    flow_make(&b, w, h, 1, 2);
    assert_int_equal(rw_flow_pair(&b.f, f0, f1, &p), 0);
    double su = 0, sv = 0, stripes_v = 0, cflat = 0, ctex = 0, cglare = 0;
    int n = 0, ns = 0, nf = 0, ng = 0;
    for (int y = 10; y < h - 10; y++)
        for (int x = 0; x < w; x++) {
            int i = y * w + x;
            if (x >= 8 && x < 24) {
                su += b.f.u[i] / 1024.0;
                sv += b.f.v[i] / 1024.0;
                ctex += b.f.conf[i];
                n++;
            } else if (x >= 40 && x < 56) {
                stripes_v += fabs(b.f.v[i] / 1024.0);
                ns++;
            } else if (x >= 66 && x < 70) {
                cflat += b.f.conf[i];
                nf++;
            } else if (x >= 76 && x < 84 && y > 24 && y < 40) {
                cglare += b.f.conf[i];
                ng++;
            }
        }
    printf("LK textured: (%.3f, %.3f) for (0.40, 0.25); stripes |v| %.4f; confidence texture "
           "%.0f, flat %.0f, glare %.0f\n",
           su / n, sv / n, stripes_v / ns, ctex / n, cflat / nf, cglare / ng);
    assert_true(fabs(su / n - 0.4) < 0.03 && fabs(sv / n - 0.25) < 0.03);
    assert_true(stripes_v / ns < 0.01); /* rejected: no flow along the stripes */
    assert_true(ctex / n > 60);
    assert_true(cflat / nf < 5);
    assert_true(cglare / ng == 0);
    free(b.mem);
    free(f0);
    free(f1);
}

/* Streaming: prepared slots and rw_flow_compute with one level and warm
 * start give exactly the classic rw_hs (same bits), frame after frame. */
static void test_streaming_equals_rw_hs(void **state)
{
    (void)state;
    int w = 64, h = 48;
    uint8_t *fr[4];
    for (int k = 0; k < 4; k++) {
        fr[k] = malloc((size_t)w * h);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++)
                fr[k][y * w + x] = (uint8_t)lround(texture(x - 0.3 * k, y + 0.2 * k));
    }
    flow_box b;
    flow_make(&b, w, h, 1, 3);
    rw_arena a;
    rw_arena_measure(&a);
    rw_hs hs;
    rw_hs_layout(&hs, &a, w, h);
    void *mem = malloc(a.used);
    rw_arena_init(&a, mem, a.used);
    rw_hs_layout(&hs, &a, w, h);
    rw_hs_reset(&hs);
    rw_flow_params p;
    rw_flow_params_default(&p);
    /* Jacobi (the tests' baseline), then SOR (the configuration's default) */
    for (int sor = 0; sor < 2; sor++) {
        if (sor) {
            p.omega = 1.9;
            p.iterations = 10;
            rw_flow_reset(&b.f);
            rw_hs_reset(&hs);
        }
        rw_hs_params hp = {p.alpha, p.iterations, p.presmooth, p.omega};
        for (int k = 0; k < 4; k++) {
            assert_int_equal(rw_flow_prepare(&b.f, k % 3, fr[k], 1, p.presmooth), 0);
            if (k == 0)
                continue;
            assert_int_equal(rw_flow_compute(&b.f, (k - 1) % 3, k % 3, &p), 0);
            assert_int_equal(rw_hs_flow(&hs, fr[k - 1], fr[k], &hp), 0);
            assert_memory_equal(b.f.u, hs.u, sizeof *hs.u * w * h);
            assert_memory_equal(b.f.v, hs.v, sizeof *hs.v * w * h);
        }
    }
    free(mem);
    free(b.mem);
    for (int k = 0; k < 4; k++)
        free(fr[k]);
}

static int cmp16(const void *a, const void *b)
{
    return *(const int16_t *)a - *(const int16_t *)b;
}

/* The small kernels against their direct definitions. */
static void test_kernels(void **state)
{
    (void)state;
    int w = 13, h = 9;
    int16_t src[117], dst[117];
    uint32_t s = 7;
    for (int i = 0; i < w * h; i++) {
        s = s * 1664525u + 1013904223u;
        src[i] = (int16_t)((s >> 16) - 32768);
    }
    for (int simd = 0; simd < 2; simd++) {
        rw_flow_median3(src, dst, w, h, simd);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                int16_t p[9];
                int n = 0;
                for (int dy = -1; dy <= 1; dy++)
                    for (int dx = -1; dx <= 1; dx++) {
                        int yy = y + dy < 0 ? 0 : (y + dy >= h ? h - 1 : y + dy);
                        int xx = x + dx < 0 ? 0 : (x + dx >= w ? w - 1 : x + dx);
                        p[n++] = src[yy * w + xx];
                    }
                qsort(p, 9, sizeof *p, cmp16);
                assert_int_equal(dst[y * w + x], p[4]);
            }
    }
    /* upsample: even/even 2a, even/odd a + b, odd/odd (a+b+c+d)/2 */
    int16_t c[4] = {100, 300, -50, 7}, f[16];
    rw_flow_upsample(c, 2, 2, f, 4, 3);
    assert_int_equal(f[0], 200);
    assert_int_equal(f[1], 400);
    assert_int_equal(f[3], 600); /* past the edge: replicated */
    assert_int_equal(f[4], 50);
    assert_int_equal(f[5], (100 + 300 - 50 + 7 + 1) >> 1);
    assert_int_equal(f[8], -100);
    /* an integer shift warps exactly; outside the frame: frame 0, oob */
    uint16_t s0[12], s1[12], s1w[12];
    uint8_t oob[12];
    int16_t uu[12], vv[12];
    for (int i = 0; i < 12; i++) {
        s0[i] = (uint16_t)(1000 + 7 * i);
        s1[i] = (uint16_t)(500 * i);
        uu[i] = 1024;
        vv[i] = 0;
    }
    rw_flow_warp(s0, s1, uu, vv, 4, 3, s1w, oob, 0);
    for (int y = 0; y < 3; y++)
        for (int x = 0; x < 4; x++) {
            int i = y * 4 + x;
            if (x < 3) {
                assert_int_equal(oob[i], 0);
                assert_int_equal(s1w[i], s1[i + 1]);
            } else {
                assert_int_equal(oob[i], 1);
                assert_int_equal(s1w[i], s0[i]);
            }
        }
}

/* The robust weights against their real-number definition (ref_hs.c), on
 * a flow with a 2 px step: small across the step, 1 elsewhere; and the
 * weighted pull with uniform weights is the plain one. */
static void test_robust_weights(void **state)
{
    (void)state;
    int w = 23, h = 9;
    size_t n = (size_t)w * h;
    int16_t *u = malloc(n * 2), *v = malloc(n * 2), *k = malloc(n * 8), *lu = malloc(n * 2);
    uint16_t *fw = malloc(n * 2), *raw = malloc(n * 4), *lut = malloc((RW_FLOW_RLUT + 1) * 2);
    double *du = malloc(n * 8), *dv = malloc(n * 8), *dk = malloc(n * 32), *dfw = malloc(n * 8);
    for (size_t i = 0; i < n; i++) {
        int x = (int)(i % (size_t)w), y = (int)(i / (size_t)w);
        u[i] = (int16_t)(x < 11 ? 0 : 2048);
        v[i] = (int16_t)(3 * y + x); /* a gentle ramp: weights just under 1 */
        du[i] = u[i] / 1024.0;
        dv[i] = v[i] / 1024.0;
    }
    rw_flow_robust_table(lut, RW_FLOW_ROBUST_WMIN);
    assert_int_equal(lut[0], 32768);
    assert_int_equal(lut[RW_FLOW_RLUT], RW_FLOW_ROBUST_WMIN);
    uint32_t *scr = malloc(sizeof *scr * 2 * (size_t)w);
    rw_flow_robust_weights(u, v, w, h, 51, lut, raw, k, fw, scr, 0);
    free(scr);
    ref_robust_weights(du, dv, w, h, 51 / 1024.0, dk, dfw);
    double worst = 0;
    for (size_t i = 0; i < n; i++) {
        assert_int_equal(k[4 * i] + k[4 * i + 1] + k[4 * i + 2] + k[4 * i + 3], 16384);
        for (int e = 0; e < 4; e++)
            worst = fmax(worst, fabs(k[4 * i + e] / 4096.0 - dk[4 * i + e]));
        worst = fmax(worst, fabs(fw[i] / 32768.0 - dfw[i]));
    }
    printf("robust weights: worst |fixed - real| %.5f\n", worst);
    assert_true(worst < 0.002);
    /* pixel 10 of row 4: its right edge crosses the step (weight 1/16) */
    size_t i = 4 * (size_t)w + 10;
    assert_true(k[4 * i + 1] < 600 && k[4 * i] > 5000);
    /* uniform weights: the plain pull */
    for (size_t j = 0; j < 4 * n; j++)
        k[j] = 4096;
    rw_flow_pull_weighted(u, w, h, k, lu, 0);
    int16_t *lx = malloc(n * 2);
    rw_flow_pull_weighted(u, w, h, k, lx, rw_simd_have_avx2());
    assert_memory_equal(lu, lx, n * 2);
    free(lx);
    rw_hs_solver sol = {0};
    int16_t *lp = malloc(n * 2);
    rw_flow_pull(u, w, h, &sol, lp);
    assert_memory_equal(lu, lp, n * 2);
    free(u), free(v), free(k), free(lu), free(lp), free(fw), free(raw), free(lut);
    free(du), free(dv), free(dk), free(dfw);
}

/* The robust weights' AVX2 build (edge weights 8 at a time with clamped
 * differences and a gathered table, the reciprocals 8 at a time) and the
 * weighted pull's give the plain C's bits: random flows from smooth to wild (differences up to
 * +-65535, far past the floor), eps from the scalar fallback (1 .. 4,
 * 256 and more) through the vector range, widths that are not multiples
 * of 8, a single row and a single column. */
static void test_robust_weights_simd(void **state)
{
    (void)state;
    if (!rw_simd_have_avx2()) {
        printf("no AVX2 on this CPU: plain C only\n");
        skip();
    }
    const int sizes[5][2] = {{1, 1}, {37, 1}, {1, 9}, {61, 13}, {160, 33}};
    const int32_t epss[6] = {1, 4, 5, 51, 255, 2000};
    uint16_t *lut = malloc((RW_FLOW_RLUT + 1) * 2);
    rw_flow_robust_table(lut, RW_FLOW_ROBUST_WMIN);
    uint32_t seed = 12345;
    for (int s = 0; s < 5; s++)
        for (int ei = 0; ei < 6; ei++)
            for (int kind = 0; kind < 3; kind++) {
                int w = sizes[s][0], h = sizes[s][1];
                size_t n = (size_t)w * h;
                int16_t *u = malloc(n * 2), *v = malloc(n * 2);
                for (size_t i = 0; i < n; i++) {
                    seed = seed * 1664525u + 1013904223u;
                    int r = (int)(seed >> 16) - 32768;
                    int x = (int)(i % (size_t)w), y = (int)(i / (size_t)w);
                    /* 0: smooth ramps, 1: small noise around them, 2: anything */
                    int base = 40 * x - 25 * y;
                    u[i] = (int16_t)(kind == 0 ? base : (kind == 1 ? base + r / 256 : r));
                    v[i] =
                        (int16_t)(kind == 0 ? -base / 2 : (kind == 1 ? r / 128 : (r * 7) % 32768));
                }
                int16_t *ka = malloc(n * 8), *kb = malloc(n * 8);
                uint16_t *fa = malloc(n * 2), *fb = malloc(n * 2), *raw = malloc(n * 4);
                uint32_t *scr = malloc(sizeof *scr * 2 * (size_t)w);
                rw_flow_robust_weights(u, v, w, h, epss[ei], lut, raw, ka, fa, scr, 0);
                rw_flow_robust_weights(u, v, w, h, epss[ei], lut, raw, kb, fb, scr, 1);
                assert_memory_equal(ka, kb, n * 8);
                assert_memory_equal(fa, fb, n * 2);
                /* and the weighted pull with these weights (AVX2: the
                 * neighbours interleaved for pmaddwd) */
                int16_t *la = malloc(n * 2), *lb = malloc(n * 2);
                rw_flow_pull_weighted(u, w, h, ka, la, 0);
                rw_flow_pull_weighted(u, w, h, ka, lb, 1);
                assert_memory_equal(la, lb, n * 2);
                free(la), free(lb);
                free(u), free(v), free(ka), free(kb), free(fa), free(fb), free(raw), free(scr);
            }
    free(lut);
}

/* The robust preset on tiny frames (1x1 to 9x5, so the 8-pixel blocks
 * overhang the rows): runs, plain C = AVX2, finite (under ASan in unit-san). */
static void test_robust_tiny(void **state)
{
    (void)state;
    const int sizes[4][2] = {{1, 1}, {3, 2}, {9, 5}, {17, 3}};
    for (int k = 0; k < 4; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        uint8_t *f0 = malloc((size_t)w * h), *f1 = malloc((size_t)w * h);
        for (int i = 0; i < w * h; i++) {
            f0[i] = (uint8_t)(40 + 37 * (i % 5) + 11 * (i / 3));
            f1[i] = (uint8_t)(f0[i] + 3 * (i % 2));
        }
        rw_flow_params p;
        rw_flow_params_pair(&p, RW_FM_HS);
        assert_pair_simd_equal(f0, f1, w, h, &p, 0);
        free(f0);
        free(f1);
    }
}

/* The bicubic warp's AVX2 path (8 pixels by loads where they share the
 * integer displacement, by gathers where they do not, all taps inside;
 * pixel by pixel elsewhere) gives the plain C's bits: random frames up to
 * 65535 (the output saturates), random flows from sub-pixel to beyond the
 * frame and smooth ones, widths that leave a tail. */
static void test_warp_simd_equals_plain_c(void **state) /* and the residual */
{
    (void)state;
    if (!rw_simd_have_avx2()) {
        printf("no AVX2 on this CPU: plain C only\n");
        skip();
    }
    uint32_t seed = 7;
    const int sizes[3][2] = {{61, 23}, {64, 40}, {9, 5}};
    for (int k = 0; k < 3; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h;
        uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2), *wa = malloc(n * 2), *wb = malloc(n * 2);
        int16_t *u = malloc(n * 2), *v = malloc(n * 2);
        uint8_t *oa = malloc(n), *ob = malloc(n);
        for (int rep = 0; rep < 5; rep++) {
            for (size_t i = 0; i < n; i++) {
                seed = seed * 1664525u + 1013904223u;
                s0[i] = (uint16_t)(seed >> 16);
                seed = seed * 1664525u + 1013904223u;
                s1[i] = (uint16_t)(rep == 2 ? ((seed >> 31) ? 65535 : 0) : seed >> 16);
                seed = seed * 1664525u + 1013904223u;
                int range = rep == 0 ? 2048 : 12 * 1024; /* +-1 px, +-6 px */
                u[i] = (int16_t)((int)((seed >> 8) % (2 * range + 1)) - range);
                seed = seed * 1664525u + 1013904223u;
                v[i] = (int16_t)((int)((seed >> 8) % (2 * range + 1)) - range);
                if (rep >= 3) { /* smooth: most blocks of 8 share the integer parts
                                   (the load path), fractions differ per pixel */
                    int x = (int)(i % (size_t)w), y = (int)(i / (size_t)w);
                    int base = rep == 3 ? 1024 + 300 : -2048 - 100;
                    u[i] = (int16_t)(base + (x * 37 + y * 11) % 600);
                    v[i] = (int16_t)(-base / 2 + (x * 13 + y * 29) % 500);
                }
            }
            rw_flow_warp(s0, s1, u, v, w, h, wa, oa, 0);
            rw_flow_warp(s0, s1, u, v, w, h, wb, ob, 1);
            assert_memory_equal(wa, wb, n * 2);
            assert_memory_equal(oa, ob, n);
            /* the residual of the confidence, bilinear (its AVX2 gathers)
             * and linearised, on the same frames and flows */
            for (int linear = 0; linear < 2; linear++) {
                rw_flow_residual(s0, s1, u, v, w, h, linear, wa, oa, 0);
                rw_flow_residual(s0, s1, u, v, w, h, linear, wb, ob, 1);
                assert_memory_equal(wa, wb, n * 2);
                assert_memory_equal(oa, ob, n);
            }
        }
        free(s0), free(s1), free(wa), free(wb), free(u), free(v), free(oa), free(ob);
    }
}

/* One row of docs/flow.md's accuracy table: ripwatch-flow's two-frame preset
 * for the method (rw_flow_params_pair) with the row's options as
 * tools/middlebury.sh passes them, and the mean end-point errors measured
 * on RubberWhale, Venus and Dimetrodon (0: not run on that sequence; the HOR
 * methods, damped Jacobi in plain C at about 2 s a pair, run on Venus only). */
typedef struct {
    int method;
    const char *options;
    double epe[3];
} mb_row;

static const mb_row mb_rows[] = {
    {RW_FM_HS, "", {0.1374, 0.3799, 0.1344}}, /* the two-frame preset */
    {RW_FM_HS, "--warps 3", {0.1298, 0.3513, 0.1465}},
    {RW_FM_HS, "--gradient 0 --warps 3", {0.1632, 0.3830, 0.1867}},
    {RW_FM_HS, "--gradient 0 --warps 3 --robust 0 --alpha 14", {0.1808, 0.4110, 0.2022}},
    {RW_FM_HS,
     "--gradient 0 --warps 3 --robust 0 --alpha 14 --omega 0 --iterations 80",
     {0.1940, 0.4611, 0.2182}},
    {RW_FM_HS,
     "--levels 4 --warps 2 --iterations 5 --omega 1.9 --robust 0.01 --alpha 30 --gradient 0",
     {0.2320, 0.6531, 0.4661}}, /* the bench's cold pair */
    {RW_FM_HS,
     "--levels 4 --warps 2 --iterations 5 --omega 1.9 --robust 0 --alpha 14 --gradient 0",
     {0.3278, 0.5457, 0.2714}},
    {RW_FM_HS,
     "--levels 1 --warps 1 --iterations 30 --alpha 6 --median 0 --presmooth 1 --omega 0 --robust 0 "
     "--gradient 0",
     {0.6292, 3.0835, 1.5660}},
    {RW_FM_HOR_HS, "--alpha 5 --beta 12", {0, 0.7239, 0}},
    {RW_FM_LK, "--lk-radius 3 --lk-min-eig 0.5", {0.5596, 0.8093, 0.4928}},
    {RW_FM_HOR_LK, "--alpha 3 --beta 8", {0, 0.6778, 0}},
};

/* The parameters of a row: the preset, then each "--name value" of its options. */
static rw_flow_params mb_params(const mb_row *m)
{
    rw_flow_params p;
    rw_flow_params_pair(&p, m->method);
    char buf[256], *save = NULL;
    snprintf(buf, sizeof buf, "%s", m->options);
    for (char *name = strtok_r(buf, " ", &save); name; name = strtok_r(NULL, " ", &save)) {
        char *arg = strtok_r(NULL, " ", &save);
        assert_non_null(arg);
        double v = atof(arg);
        if (!strcmp(name, "--levels"))
            p.levels = (int)v;
        else if (!strcmp(name, "--warps"))
            p.warps = (int)v;
        else if (!strcmp(name, "--iterations"))
            p.iterations = (int)v;
        else if (!strcmp(name, "--median"))
            p.median = (int)v;
        else if (!strcmp(name, "--presmooth"))
            p.presmooth = (int)v;
        else if (!strcmp(name, "--lk-radius"))
            p.lk_radius = (int)v;
        else if (!strcmp(name, "--alpha"))
            p.alpha = v;
        else if (!strcmp(name, "--beta"))
            p.beta = v;
        else if (!strcmp(name, "--omega"))
            p.omega = v;
        else if (!strcmp(name, "--robust"))
            p.robust = v;
        else if (!strcmp(name, "--gradient"))
            p.gradient = v;
        else if (!strcmp(name, "--lk-min-eig"))
            p.lk_min_eig = v;
        else
            fail_msg("unknown option %s", name);
    }
    return p;
}

/* Accuracy on the three Middlebury sequences: each ripwatch method of
 * docs/flow.md's table (tools/middlebury.sh prints it) with the row's
 * options, its mean end-point error within 3 % above the value measured
 * (the flow is integer arithmetic with the same bits in the plain C and
 * AVX2 builds, so the value is the same on every machine: a rise past the
 * margin is a regression of the method, and the table is to be measured
 * again). The two-frame preset also no worse than OpenCV's DIS MEDIUM on
 * the same frames (issue 4's target). */
static void test_middlebury_accuracy(void **state)
{
    (void)state;
    const char *seq[3] = {"RubberWhale", "Venus", "Dimetrodon"};
    for (int k = 0; k < 3; k++) {
        char p0[512], p1[512], pf[512];
        snprintf(p0, sizeof p0, "%s/middlebury/%s/frame10.png", rw_test_data(), seq[k]);
        snprintf(p1, sizeof p1, "%s/middlebury/%s/frame11.png", rw_test_data(), seq[k]);
        snprintf(pf, sizeof pf, "%s/middlebury/%s/flow10.flo", rw_test_data(), seq[k]);
        uint8_t *f0, *f1;
        int w, h;
        assert_int_equal(rw_cv_read_image(p0, 1, &f0, &w, &h), 0);
        assert_int_equal(rw_cv_read_image(p1, 1, &f1, &w, &h), 0);
        float *gt;
        int gw, gh;
        assert_int_equal(ref_read_flo(pf, &gt, &gw, &gh), 0);
        double preset = 0;
        for (size_t r = 0; r < sizeof mb_rows / sizeof mb_rows[0]; r++) {
            const mb_row *m = &mb_rows[r];
            if (m->epe[k] == 0)
                continue;
            rw_flow_params p = mb_params(m);
            flow_box b;
            flow_make(&b, w, h, p.levels, 2);
            assert_int_equal(rw_flow_pair(&b.f, f0, f1, &p), 0);
            double e = ref_epe_q10(b.f.u, b.f.v, gt, w * h);
            printf("%s, %s %s: EPE %.4f px (measured %.4f, bound %.4f)\n", seq[k],
                   rw_flow_method_name(m->method), *m->options ? m->options : "(the preset)", e,
                   m->epe[k], 1.03 * m->epe[k]);
            assert_true(e <= 1.03 * m->epe[k]);
            if (r == 0)
                preset = e;
            free(b.mem);
        }
        float *dis = malloc(sizeof *dis * 2 * (size_t)w * h);
        rw_cv_set_threads(0); /* one thread, as ripwatch-flow runs it */
        assert_int_equal(rw_cv_dis(f0, f1, w, h, 2, dis), 0);
        double *du = malloc(sizeof *du * (size_t)w * h), *dv = malloc(sizeof *dv * (size_t)w * h);
        for (int i = 0; i < w * h; i++) {
            du[i] = dis[2 * i];
            dv[i] = dis[2 * i + 1];
        }
        double ed = ref_epe_d(du, dv, gt, w * h);
        printf("%s: the two-frame preset %.4f px, DIS MEDIUM %.4f px\n", seq[k], preset, ed);
        assert_true(preset <= ed);
        assert_true(ed > 0.1 && ed < 0.5); /* DIS is working: its known range */
        free(dis);
        free(du);
        free(dv);
        free(gt);
        free(f0);
        free(f1);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_methods_match_reference),
        cmocka_unit_test(test_simd_equals_plain_c),
        cmocka_unit_test(test_large_translation),
        cmocka_unit_test(test_lk_eigenvalue_test_and_confidence),
        cmocka_unit_test(test_streaming_equals_rw_hs),
        cmocka_unit_test(test_kernels),
        cmocka_unit_test(test_warp_simd_equals_plain_c),
        cmocka_unit_test(test_robust_weights),
        cmocka_unit_test(test_robust_tiny),
        cmocka_unit_test(test_robust_weights_simd),
        cmocka_unit_test(test_middlebury_accuracy),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
