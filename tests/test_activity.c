/* test_activity.c - the colour-free water cue: log2 bins, Otsu's split,
 * and water found by its temporal variance on a moving camera (land still
 * once the camera's offset is taken out). */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_activity.h"
#include "rw_motion.h"
#include "rw_arena.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static void test_log2_bins(void **state)
{
    (void)state;
    assert_int_equal(rw_log2_bin(0), 0);
    assert_int_equal(rw_log2_bin(1), 0);
    assert_int_equal(rw_log2_bin(2), 16);
    assert_int_equal(rw_log2_bin(3), 24);
    assert_int_equal(rw_log2_bin(256), 128);
    assert_int_equal(rw_log2_bin(0xFFFFFFFFu), 255);
    /* the piecewise-linear log2 with its mantissa truncated to 4 bits lies
     * below 16 log2 v by less than 1.4 + 1 bins (0.15 octave) */
    for (uint32_t v = 1; v < (1u << 15); v = v * 5 / 4 + 1) {
        double d = 16 * log2((double)v) - rw_log2_bin(v);
        assert_true(d > -1e-9 && d < 2.4);
    }
}

static void test_otsu_splits_two_modes(void **state)
{
    (void)state;
    uint32_t hist[256] = {0};
    for (int k = 0; k < 256; k++) {
        double a = exp(-0.5 * pow((k - 40) / 6.0, 2)), b = exp(-0.5 * pow((k - 150) / 10.0, 2));
        hist[k] = (uint32_t)(1000 * a + 600 * b);
    }
    double eta;
    int t = rw_otsu(hist, &eta);
    assert_true(t > 60 && t < 125);
    assert_true(eta > 0.9);
    uint32_t one[256] = {0};
    one[77] = 500;
    assert_int_equal(rw_otsu(one, &eta), 0); /* one value: no split */
    assert_true(eta == 0);
}

/* The cue laid out for w x h in a block of its own (returned, to free). */
static void *make(rw_activity *a, int w, int h)
{
    rw_arena ar;
    rw_arena_measure(&ar);
    rw_activity_layout(a, &ar, w, h);
    void *mem = malloc(ar.used);
    rw_arena_init(&ar, mem, ar.used);
    rw_activity_layout(a, &ar, w, h);
    assert_false(ar.failed);
    return mem;
}

/* 160x90: land (rows >= 60) a still texture with +-1 grey noise; water
 * (rows < 60) a texture under a moving swell shading. The camera drifts
 * 0.37 px right and 0.11 px down per frame; the cue is told the offsets.
 * After 3 s at 15 fps the split finds the water (and only it). */
static void test_finds_water_on_a_moving_camera(void **state)
{
    (void)state;
    enum { w = 160, h = 90, frames = 45 };
    rw_activity a;
    void *mem = make(&a, w, h);
    rw_activity_reset(&a, 22.5);
    static uint8_t g[w * h];
    uint32_t seed = 1;
    for (int k = 0; k < frames; k++) {
        double cx = 0.37 * k, cy = 0.11 * k;
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                /* the scene point this pixel shows: anchor coordinates */
                double X = x - cx, Y = y - cy;
                double v = 110 + 20 * sin(0.9 * X + 0.4 * Y) + 15 * sin(0.5 * Y - 0.7 * X);
                if (Y < 60)
                    v = 100 + 10 * sin(1.1 * X - 0.3 * Y) +
                        18 * sin(2 * M_PI * (Y + 4.0 * k) / 40.0);
                seed = seed * 1103515245u + 12345u;
                v += (double)((seed >> 16) % 3) - 1;
                g[y * w + x] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v + 0.5);
            }
        /* anchor pixel q is pixel q + c of this frame */
        rw_activity_update(&a, g, cx, cy);
    }
    rw_activity_classify(&a);
    long tp = 0, fp = 0, fn = 0;
    for (int y = 4; y < h - 4; y++)
        for (int x = 4; x < w - 20; x++) { /* the part every frame saw */
            if (y >= 58 && y <= 61)
                continue; /* the shoreline's resampled edge is both */
            int water = y < 60, got = a.sea[y * w + x];
            tp += water && got;
            fp += !water && got;
            fn += water && !got;
        }
    printf("  water found %ld, missed %ld, land taken for water %ld, separation %.2f\n", tp, fn, fp,
           a.eta);
    assert_true(fp < 0.01 * tp);
    assert_true(fn < 0.02 * tp);
    assert_true(a.eta > 0.6);
    free(mem);
}

/* The running means bit for bit against their int64 definition, in the
 * baseline and the AVX2 builds: random frames (grey 0 and 255 among them),
 * a camera offset that leaves part of the anchor unseen, a short and a long
 * memory. */
static void test_means_exact(void **state)
{
    (void)state;
    enum { w = 45, h = 17, n = w * h };
    const double taus[] = {1.0, 37.0};
    for (int build = 0; build < 2; build++)
        for (int ti = 0; ti < 2; ti++) {
            rw_activity a;
            void *mem = make(&a, w, h);
            a.simd = build ? a.simd : 0;
            rw_activity_reset(&a, taus[ti]);
            static uint16_t m1[n];
            static uint32_t m2[n];
            static uint8_t seen[n], g[n];
            memset(m1, 0, sizeof m1);
            memset(m2, 0, sizeof m2);
            memset(seen, 0, sizeof seen);
            uint32_t seed = 5;
            for (int k = 0; k < 12; k++) {
                for (int i = 0; i < n; i++) {
                    seed = seed * 1103515245u + 12345u;
                    g[i] = (uint8_t)(i % 13 == 0 ? 255 : i % 17 == 0 ? 0 : seed >> 24);
                }
                double cx = k < 6 ? 2.5 : -1.25, cy = k < 6 ? 0.0 : 3.0;
                rw_activity_update(&a, g, cx, cy);
                /* the reference: the same shift, the frame's mean, the int64 rules */
                static uint16_t in[n], al[n];
                for (int i = 0; i < n; i++)
                    in[i] = (uint16_t)(g[i] << 8);
                rw_motion_shift(in, w, h, cx, cy, al);
                int x0 = (int)(cx < 0 ? -cx + 1 : 0), x1 = (int)(cx > 0 ? w - cx - 1 : w);
                int y0 = (int)(cy < 0 ? -cy + 1 : 0), y1 = (int)(cy > 0 ? h - cy - 1 : h);
                int64_t sum = 0, cnt = 0;
                for (int y = y0; y < y1; y++)
                    for (int x = x0; x < x1; x++, cnt++)
                        sum += al[y * w + x];
                int64_t off = (128 << 8) - sum / cnt;
                for (int y = y0; y < y1; y++)
                    for (int x = x0; x < x1; x++) {
                        int i = y * w + x;
                        int64_t v = al[i] + off;
                        v = v < 0 ? 0 : v > 65535 ? 65535 : v;
                        int64_t v2 = (v * v + (1 << 7)) >> 8;
                        if (!seen[i]) {
                            m1[i] = (uint16_t)v;
                            m2[i] = (uint32_t)v2;
                            seen[i] = 1;
                            continue;
                        }
                        int64_t q1 = m1[i] + (((v - m1[i]) * a.gain_q16 + (1 << 15)) >> 16);
                        int64_t q2 = m2[i] + (((v2 - m2[i]) * a.gain_q16 + (1 << 15)) >> 16);
                        m1[i] = (uint16_t)(q1 < 0 ? 0 : q1 > 65535 ? 65535 : q1);
                        m2[i] = (uint32_t)(q2 < 0 ? 0 : q2);
                    }
                assert_memory_equal(a.m1, m1, sizeof m1);
                assert_memory_equal(a.m2, m2, sizeof m2);
                assert_memory_equal(a.seen, seen, sizeof seen);
            }
            free(mem);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_log2_bins),
        cmocka_unit_test(test_means_exact),
        cmocka_unit_test(test_otsu_splits_two_modes),
        cmocka_unit_test(test_finds_water_on_a_moving_camera),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
