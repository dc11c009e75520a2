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

/* 160x90: land (rows >= 60) a still texture with +-1 grey noise; water
 * (rows < 60) a texture under a moving swell shading. The camera drifts
 * 0.37 px right and 0.11 px down per frame; the cue is told the offsets.
 * After 3 s at 15 fps the split finds the water (and only it). */
static void test_finds_water_on_a_moving_camera(void **state)
{
    (void)state;
    enum { w = 160, h = 90, frames = 45 };
    rw_activity a;
    rw_arena ar;
    rw_arena_measure(&ar);
    rw_activity_layout(&a, &ar, w, h);
    void *mem = malloc(ar.used);
    rw_arena_init(&ar, mem, ar.used);
    rw_activity_layout(&a, &ar, w, h);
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
                    v = 100 + 10 * sin(1.1 * X - 0.3 * Y) + 18 * sin(2 * M_PI * (Y + 4.0 * k) / 40.0);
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
    printf("  water found %ld, missed %ld, land taken for water %ld, separation %.2f\n", tp, fn,
           fp, a.eta);
    assert_true(fp < 0.01 * tp);
    assert_true(fn < 0.02 * tp);
    assert_true(a.eta > 0.6);
    free(mem);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_log2_bins),
        cmocka_unit_test(test_otsu_splits_two_modes),
        cmocka_unit_test(test_finds_water_on_a_moving_camera),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
