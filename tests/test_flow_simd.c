/* test_flow_simd.c - the flow's vector row kernels outside the
 * Horn-Schunck solver (AVX2 on x86-64, NEON on AArch64: rw_simd_name())
 * against the plain C bit for bit, on random and extreme inputs, without
 * data files or OpenCV, so it also runs in the arm64 cross build under qemu
 * (make cross-test): the reciprocal row and the batched ratios, the robust
 * smoothness weights (edge weights, normalised weights), the weighted and
 * plain pulls, the residual (out-of-frame flags, linearised and bilinear),
 * the confidence and the bicubic warp. On AArch64 it asserts that the NEON set is the one
 * compared. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_fixed.h"
#include "rw_flow.h"
#include "rw_hs.h"
#include "rw_simd.h"

static uint32_t lcg(uint32_t *x)
{
    *x = *x * 1664525u + 1013904223u;
    return *x >> 8;
}

static uint16_t r16(uint32_t *x)
{
    *x = *x * 1664525u + 1013904223u;
    return (uint16_t)(*x >> 16);
}

/* The vector set, or a skip where the CPU has none; on AArch64 it must be
 * NEON. */
static void need_simd(void)
{
#if defined(__aarch64__) && !defined(RW_NO_SIMD)
    assert_int_equal(rw_simd_have_neon(), 1);
    assert_string_equal(rw_simd_name(), "NEON");
#endif
    if (!rw_simd_have()) {
        printf("no vector kernel set on this CPU: plain C only, nothing to compare\n");
        skip();
    }
    printf("comparing the %s kernels with the plain C\n", rw_simd_name());
}

/* rw_recip_q30_row over normalised mantissas (both ends of [2^31, 2^32)
 * and random ones), lengths that leave a tail; rw_ratio64_batch, whose
 * reciprocals it takes, in its three rounding modes. */
static void test_recip_ratio(void **state)
{
    (void)state;
    need_simd();
    enum { N = 1000 };
    uint32_t *m = malloc(N * 4), *a = malloc(N * 4), *b = malloc(N * 4), seed = 1;
    for (int i = 0; i < N; i++)
        m[i] = 0x80000000u | (uint32_t)(lcg(&seed) << 8 ^ lcg(&seed));
    m[0] = 0x80000000u, m[1] = 0xFFFFFFFFu, m[2] = 0x80000001u, m[3] = 0xFFFFFFFEu;
    for (int n = 0; n <= 17; n++) {
        rw_recip_q30_row(m, a, n, 0);
        rw_recip_q30_row(m, b, n, 1);
        assert_memory_equal(a, b, (size_t)n * 4);
    }
    rw_recip_q30_row(m, a, N, 0);
    rw_recip_q30_row(m, b, N, 1);
    assert_memory_equal(a, b, N * 4);
    for (int i = 0; i < N; i++)
        assert_int_equal(a[i], rw_recip_q30(m[i]));
    uint64_t *nn = malloc(N * 8), *dd = malloc(N * 8), *qa = malloc(N * 8), *qb = malloc(N * 8);
    for (int i = 0; i < N; i++) {
        int sn = (int)(lcg(&seed) % 60), sd = (int)(lcg(&seed) % 60);
        nn[i] = ((uint64_t)lcg(&seed) << 24 ^ lcg(&seed)) >> (60 - sn);
        dd[i] = (((uint64_t)lcg(&seed) << 24 ^ lcg(&seed)) >> (60 - sd)) | 1;
    }
    for (int mode = 0; mode < 3; mode++) {
        rw_ratio64_batch(nn, dd, N - 3, 8, 255, mode, qa, 0);
        rw_ratio64_batch(nn, dd, N - 3, 8, 255, mode, qb, 1);
        assert_memory_equal(qa, qb, (N - 3) * 8);
        rw_ratio64_batch(nn, dd, N, 20, (uint64_t)1 << 40, mode, qa, 0);
        rw_ratio64_batch(nn, dd, N, 20, (uint64_t)1 << 40, mode, qb, 1);
        assert_memory_equal(qa, qb, N * 8);
    }
    free(m), free(a), free(b), free(nn), free(dd), free(qa), free(qb);
}

/* A flow: 0 smooth ramps, 1 small noise around them, 2 anything (the
 * differences up to +-65535, past the int16 range and the table's floor). */
static void flow(int16_t *u, int16_t *v, int w, int h, int kind, uint32_t *seed)
{
    for (int i = 0; i < w * h; i++) {
        int r = (int)r16(seed) - 32768;
        int x = i % w, y = i / w;
        int base = 40 * x - 25 * y;
        u[i] = (int16_t)(kind == 0 ? base : (kind == 1 ? base + r / 256 : r));
        v[i] = (int16_t)(kind == 0 ? -base / 2 : (kind == 1 ? r / 128 : (r * 7) % 32768));
    }
}

/* The robust weights with eps from the plain-C-only ranges (1 .. 4, 256 and
 * more) through the vector range, the weighted pull with them and the
 * plain pull; widths around the 8-pixel blocks, a single row and column. */
static void test_robust_pulls(void **state)
{
    (void)state;
    need_simd();
    const int sizes[7][2] = {{1, 1}, {8, 2}, {9, 3}, {17, 1}, {1, 9}, {37, 5}, {61, 13}};
    const int32_t epss[6] = {1, 4, 5, 51, 255, 2000};
    uint16_t *lut = malloc((RW_FLOW_RLUT + 1) * 2);
    rw_flow_robust_table(lut, RW_FLOW_ROBUST_WMIN);
    uint32_t seed = 12345;
    for (int s = 0; s < 7; s++)
        for (int kind = 0; kind < 3; kind++) {
            int w = sizes[s][0], h = sizes[s][1];
            size_t n = (size_t)w * h;
            int16_t *u = malloc(n * 2), *v = malloc(n * 2), *ka = malloc(n * 8),
                    *kb = malloc(n * 8);
            int16_t *la = malloc(n * 2), *lb = malloc(n * 2);
            uint16_t *fa = malloc(n * 2), *fb = malloc(n * 2), *raw = malloc(n * 4);
            uint32_t *scr = malloc(sizeof *scr * 2 * (size_t)w);
            flow(u, v, w, h, kind, &seed);
            for (int ei = 0; ei < 6; ei++) {
                rw_flow_robust_weights(u, v, w, h, epss[ei], lut, raw, ka, fa, scr, 0);
                rw_flow_robust_weights(u, v, w, h, epss[ei], lut, raw, kb, fb, scr, 1);
                assert_memory_equal(ka, kb, n * 8);
                assert_memory_equal(fa, fb, n * 2);
                rw_flow_pull_weighted(u, w, h, ka, la, 0);
                rw_flow_pull_weighted(u, w, h, ka, lb, 1);
                assert_memory_equal(la, lb, n * 2);
            }
            rw_hs_solver sol;
            memset(&sol, 0, sizeof sol);
            sol.radius = 1;
            rw_flow_pull(u, w, h, &sol, la);
            sol.simd = 1;
            rw_flow_pull(u, w, h, &sol, lb);
            assert_memory_equal(la, lb, n * 2);
            free(u), free(v), free(ka), free(kb), free(la), free(lb), free(fa), free(fb);
            free(raw), free(scr);
        }
    free(lut);
}

/* The residual (both kinds) and the confidence from it: random frames up
 * to 65535 and glare, flows from sub-pixel to beyond the frame and smooth
 * ones, widths that leave a tail; the confidence in one band and in row
 * bands of whole block rows. */
static void test_residual_confidence(void **state)
{
    (void)state;
    need_simd();
    const int sizes[4][2] = {{61, 23}, {64, 40}, {9, 5}, {3, 2}};
    uint32_t seed = 7;
    for (int k = 0; k < 4; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h;
        uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2), *ra = malloc(n * 2), *rb = malloc(n * 2);
        int16_t *u = malloc(n * 2), *v = malloc(n * 2);
        uint8_t *oa = malloc(n), *ob = malloc(n), *ca = malloc(n), *cb = malloc(n);
        int32_t *col = malloc(sizeof *col * 3 * (size_t)w);
        uint8_t *ts = malloc((size_t)(w + 3) / 4 + (size_t)w);
        for (int rep = 0; rep < 4; rep++) {
            for (size_t i = 0; i < n; i++) {
                int x = (int)(i % (size_t)w), y = (int)(i / (size_t)w);
                s0[i] =
                    rep == 3 ? (uint16_t)(128 * 256 + 9000 * ((x / 3 + y / 2) % 3)) : r16(&seed);
                s1[i] = (uint16_t)(rep == 2 ? ((r16(&seed) >> 15) ? 65535 : 0) : r16(&seed));
                int range = rep == 0 ? 2048 : 12 * 1024;
                u[i] = (int16_t)((int)(lcg(&seed) % (uint32_t)(2 * range + 1)) - range);
                v[i] = (int16_t)((int)(lcg(&seed) % (uint32_t)(2 * range + 1)) - range);
                if (rep == 1 && i % 7 == 0)
                    u[i] = (int16_t)(i % 2 ? 32767 : -32768);
                /* samples on and just past the frame's edges */
                int d = (int)(i % 3) - 1;
                if (rep == 1 && i % 5 == 1 && w - 1 - x < 31)
                    u[i] = (int16_t)(((w - 1 - x) << 10) + d);
                if (rep == 1 && i % 5 == 2 && h - 1 - y < 31)
                    v[i] = (int16_t)(((h - 1 - y) << 10) + d);
                if (rep == 1 && i % 5 == 3 && x < 31)
                    u[i] = (int16_t)(d - (x << 10));
                if (rep == 1 && i % 5 == 4 && y < 31)
                    v[i] = (int16_t)(d - (y << 10));
                if (rep == 3) {
                    u[i] = (int16_t)(1024 + 300 + (x * 37 + y * 11) % 600);
                    v[i] = (int16_t)(-600 + (x * 13 + y * 29) % 500);
                    s1[i] = (uint16_t)(s0[i] + 200 * (x % 5));
                }
            }
            for (int linear = 0; linear < 2; linear++) {
                rw_flow_residual(s0, s1, u, v, w, h, linear, ra, oa, 0);
                rw_flow_residual(s0, s1, u, v, w, h, linear, rb, ob, 1);
                assert_memory_equal(ra, rb, n * 2);
                assert_memory_equal(oa, ob, n);
                rw_flow_confidence(s0, s1, ra, oa, w, h, 0.5, 24, ca, col, ts, 0);
                rw_flow_confidence(s0, s1, ra, oa, w, h, 0.5, 24, cb, col, ts, 1);
                assert_memory_equal(ca, cb, n);
                memset(cb, 0xA5, n);
                for (int y0 = 0; y0 < h; y0 += 8)
                    rw_flow_confidence_rows(s0, s1, ra, oa, w, h, 0.5, 24, cb, col, ts, 1, y0,
                                            y0 + 8 < h ? y0 + 8 : h);
                assert_memory_equal(ca, cb, n);
            }
        }
        free(s0), free(s1), free(ra), free(rb), free(u), free(v), free(oa), free(ob);
        free(ca), free(cb), free(col), free(ts);
    }
}

/* The bicubic warp: random frames up to 65535 (the output saturates),
 * random flows from sub-pixel to beyond the frame, smooth ones whose
 * blocks of 8 share the integer displacement (the vector blocks), ones
 * whose blocks' halves differ in it, and ones that put a block's taps on
 * the frame's last rows and columns; widths that leave a tail. */
static void test_warp(void **state)
{
    (void)state;
    need_simd();
    uint32_t seed = 99;
    const int sizes[3][2] = {{61, 23}, {64, 40}, {9, 5}};
    for (int k = 0; k < 3; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h;
        uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2), *wa = malloc(n * 2), *wb = malloc(n * 2);
        int16_t *u = malloc(n * 2), *v = malloc(n * 2);
        uint8_t *oa = malloc(n), *ob = malloc(n);
        for (int rep = 0; rep < 9; rep++) {
            for (size_t i = 0; i < n; i++) {
                int x = (int)(i % (size_t)w), y = (int)(i / (size_t)w);
                s0[i] = r16(&seed);
                s1[i] = (uint16_t)(rep == 2 ? ((r16(&seed) >> 15) ? 65535 : 0) : r16(&seed));
                int range = rep == 0 ? 2048 : 12 * 1024; /* +-1 px, +-6 px */
                u[i] = (int16_t)((int)(lcg(&seed) % (uint32_t)(2 * range + 1)) - range);
                v[i] = (int16_t)((int)(lcg(&seed) % (uint32_t)(2 * range + 1)) - range);
                if (rep >= 3) {
                    int base = rep == 3 ? 1024 + 300 : (rep == 4 ? -2048 - 100 : 0);
                    u[i] = (int16_t)(base + (x * 37 + y * 11) % 600);
                    v[i] = (int16_t)(-base / 2 + (x * 13 + y * 29) % 500);
                }
                if (rep == 6) { /* lanes 4-7 one pixel further down or right */
                    u[i] = (int16_t)(300 + ((x / 4) % 2) * 1024 * (y % 2));
                    v[i] = (int16_t)(200 + ((x / 4) % 2) * 1024 * (1 - y % 2));
                }
                if (rep >= 7) { /* -1 + 0.1 px and +1 + 0.1 px: the edge blocks */
                    u[i] = (int16_t)(rep == 7 ? -1024 + 100 : 1024 + 100);
                    v[i] = (int16_t)(rep == 7 ? 1024 + 100 : -1024 + 100);
                }
            }
            rw_flow_warp(s0, s1, u, v, w, h, wa, oa, 0);
            rw_flow_warp(s0, s1, u, v, w, h, wb, ob, 1);
            assert_memory_equal(wa, wb, n * 2);
            assert_memory_equal(oa, ob, n);
        }
        free(s0), free(s1), free(wa), free(wb), free(u), free(v), free(oa), free(ob);
    }
}

int main(void)
{
    printf("test_flow_simd: the %s kernels against the plain C\n", rw_simd_name());
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recip_ratio),
        cmocka_unit_test(test_robust_pulls),
        cmocka_unit_test(test_residual_confidence),
        cmocka_unit_test(test_warp),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
