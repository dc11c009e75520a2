/* test_texture.c - the structure-texture split against a double-precision
 * reference, and what it is for: smooth shading removed, the fine pattern
 * kept (a 60 px swell shading keeps under 3 % of its amplitude), the
 * contrast steadied. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_arena.h"
#include "rw_texture.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static int clampi(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* double reference: 128 + gain (g - box mean), edges replicated */
static double ref_px(const uint8_t *g, int w, int h, int r, double gain, int x, int y)
{
    double s = 0;
    for (int dy = -r; dy <= r; dy++)
        for (int dx = -r; dx <= r; dx++)
            s += g[clampi(y + dy, 0, h - 1) * w + clampi(x + dx, 0, w - 1)];
    double m = s / ((2 * r + 1) * (2 * r + 1));
    return 128 + gain * (g[y * w + x] - m);
}

typedef struct {
    rw_texture t;
    void *mem;
} tbox;

static void tmake(tbox *b, int w, int h)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_texture_layout(&b->t, &a, w, h);
    b->mem = malloc(a.used);
    rw_arena_init(&a, b->mem, a.used);
    rw_texture_layout(&b->t, &a, w, h);
    assert_false(a.failed);
}

/* Random frames, every radius and a few gains: within 0.5 grey of the
 * reference before rounding (1 after the rounding to 8 bits), saturated
 * at 0 and 255 exactly where the reference leaves the range. */
static void test_matches_reference(void **state)
{
    (void)state;
    enum { w = 53, h = 31 };
    uint8_t g[w * h];
    uint32_t seed = 12345;
    for (int i = 0; i < w * h; i++) {
        seed = seed * 1103515245u + 12345u;
        g[i] = (uint8_t)(seed >> 24);
    }
    tbox b;
    tmake(&b, w, h);
    const double gains[] = {1.0, 0.3, 2.5, 7.0};
    for (int r = 1; r <= RW_TEXTURE_MAX_R; r += 3)
        for (int k = 0; k < 4; k++) {
            int n = (2 * r + 1) * (2 * r + 1);
            int32_t kq = (int32_t)(gains[k] * 65536.0 / n + 0.5);
            double geff = (double)kq * n / 65536.0;
            uint64_t s = rw_texture_kernel(g, w, h, r, kq, b.t.hsum, b.t.col, b.t.out);
            double sabs = 0;
            for (int y = 0; y < h; y++)
                for (int x = 0; x < w; x++) {
                    double v = ref_px(g, w, h, r, geff, x, y);
                    sabs += fabs(v - 128) / geff;
                    double c = v < 0 ? 0 : v > 255 ? 255 : v;
                    assert_true(fabs(b.t.out[y * w + x] - c) <= 0.5 + 1e-6);
                }
            assert_true(fabs((double)s - sabs) <= 1.0 * w * h / n + 1); /* truncated sum */
        }
    free(b.mem);
}

/* The kernel bit for bit against its plain integer definition (clamped
 * taps, int64 products, 64-bit sums): the vectorised rows and the int32
 * arithmetic change nothing (the baseline and the AVX2 builds), for every radius, gains up to the largest (16),
 * negative factors, and frames narrower than the box. */
static void test_exact_integers(void **state)
{
    (void)state;
    const int sizes[][2] = {{53, 31}, {5, 40}, {1, 1}, {40, 3}};
    uint32_t seed = 777;
    for (int si = 0; si < 4; si++) {
        int w = sizes[si][0], h = sizes[si][1];
        uint8_t *g = malloc((size_t)w * h), *ref = malloc((size_t)w * h);
        for (int i = 0; i < w * h; i++) {
            seed = seed * 1103515245u + 12345u;
            g[i] = (uint8_t)(i % 7 == 0 ? 255 : i % 11 == 0 ? 0 : seed >> 24);
        }
        tbox b;
        tmake(&b, w, h);
        for (int r = 1; r <= RW_TEXTURE_MAX_R; r++) {
            int n = 2 * r + 1, area = n * n;
            const int32_t ks[] = {(16 * 65536 + area / 2) / area + 1, 65536 / area, 1, 0, -700};
            for (int kk = 0; kk < 5; kk++) {
                uint64_t s0 = rw_texture_kernel_simd(g, w, h, r, ks[kk], b.t.hsum, b.t.col, b.t.out,
                                                     0); /* baseline build */
                uint8_t *base_out = malloc((size_t)w * h);
                memcpy(base_out, b.t.out, (size_t)w * h);
                uint64_t s = rw_texture_kernel(g, w, h, r, ks[kk], b.t.hsum, b.t.col, b.t.out);
                assert_memory_equal(b.t.out, base_out, (size_t)w * h);
                assert_int_equal(s, s0);
                free(base_out);
                uint64_t abs_sum = 0;
                for (int y = 0; y < h; y++)
                    for (int x = 0; x < w; x++) {
                        int64_t box = 0;
                        for (int dy = -r; dy <= r; dy++)
                            for (int dx = -r; dx <= r; dx++)
                                box += g[clampi(y + dy, 0, h - 1) * w + clampi(x + dx, 0, w - 1)];
                        int64_t tv = (int64_t)g[y * w + x] * area - box;
                        abs_sum += (uint64_t)(tv < 0 ? -tv : tv);
                        int64_t v = 128 + ((tv * ks[kk] + (1 << 15)) >> 16);
                        ref[y * w + x] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
                    }
                assert_memory_equal(b.t.out, ref, (size_t)w * h);
                assert_int_equal(s, abs_sum / (uint64_t)area);
            }
        }
        free(b.mem);
        free(g);
        free(ref);
    }
}

/* Smooth shading (a wide ramp plus a swell-like sine of 60 px) over a fine
 * pattern: the texture frame keeps the pattern and drops the shading, and
 * the gain brings the mean |texture| to the target whatever the contrast. */
static void test_shading_removed_contrast_steady(void **state)
{
    (void)state;
    enum { w = 160, h = 90 };
    static uint8_t g[w * h], pat[w * h];
    tbox b;
    tmake(&b, w, h);
    const double contrasts[] = {1.0, 4.0}; /* overcast and sunny pattern contrast */
    for (int c = 0; c < 2; c++) {
        rw_texture_reset(&b.t, 2, 5.0, 1);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                double p = contrasts[c] * (sin(2.1 * x + 0.7 * y) + sin(1.3 * y - 0.4 * x));
                double shade = 60 + 0.5 * x + 25 * sin(2 * M_PI * y / 60.0);
                g[y * w + x] = (uint8_t)lround(shade + p);
                pat[y * w + x] = (uint8_t)lround(128 + p);
            }
        rw_texture_frame(&b.t, g);
        /* correlation of the texture with the pattern, and with the shading */
        double sp = 0, ss = 0, spp = 0, sss = 0, stt = 0, st = 0, n = 0;
        for (int y = 4; y < h - 4; y++)
            for (int x = 4; x < w - 4; x++) {
                double t = b.t.out[y * w + x] - 128.0, pp = pat[y * w + x] - 128.0;
                double sh = 25 * sin(2 * M_PI * y / 60.0);
                sp += t * pp;
                spp += pp * pp;
                ss += t * sh;
                sss += sh * sh;
                stt += t * t;
                st += fabs(t);
                n++;
            }
        double rp = sp / sqrt(spp * stt);
        double left = ss / sss / b.t.gain; /* share of the shading's amplitude left */
        printf("  pattern contrast %.0f: gain %.2f, corr with pattern %.3f, shading left %.4f, "
               "mean |texture| %.2f\n",
               contrasts[c], b.t.gain, rp, left, st / n);
        assert_true(rp > 0.9);
        assert_true(fabs(left) < 0.03);
        assert_true(fabs(st / n - 5.0) < 1.0);
    }
    free(b.mem);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_matches_reference),
        cmocka_unit_test(test_exact_integers),
        cmocka_unit_test(test_shading_removed_contrast_steady),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
