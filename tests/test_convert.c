/* test_convert.c - area downscaling, YCbCr/BGR -> HSV against double
 * references, and the working-size rule. */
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
#include "rw_convert.h"
#include "rw_error.h"
#include "rw_simd.h"

typedef struct {
    rw_convert c;
    void *mem;
} box;

static void make(box *b, int in_w, int in_h, int w, int h)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_convert_layout(&b->c, &a, in_w, in_h, w, h);
    size_t need = a.used;
    b->mem = malloc(need + 64);
    memset((char *)b->mem + need, 0xA5, 64);
    rw_arena_init(&a, b->mem, need);
    rw_convert_layout(&b->c, &a, in_w, in_h, w, h);
    assert_false(a.failed);
    rw_convert_init(&b->c);
}

static void check_guard(box *b, size_t need)
{
    for (int i = 0; i < 64; i++)
        assert_int_equal(((uint8_t *)b->mem)[need + i], 0xA5);
}

/* Double reference of area averaging. */
static double area_ref(const uint8_t *src, int W, int H, int w, int h, int x, int y)
{
    double sx = (double)W / w, sy = (double)H / h;
    double x0 = x * sx, x1 = (x + 1) * sx, y0 = y * sy, y1 = (y + 1) * sy, s = 0;
    for (int j = (int)y0; j < H && j < y1; j++)
        for (int i = (int)x0; i < W && i < x1; i++) {
            double wx = fmin(i + 1, x1) - fmax(i, x0), wy = fmin(j + 1, y1) - fmax(j, y0);
            if (wx > 0 && wy > 0)
                s += wx * wy * src[j * W + i];
        }
    return s / (sx * sy);
}

static void test_work_size(void **state)
{
    (void)state;
    int w, h;
    rw_work_size(1920, 1080, 480, &w, &h);
    assert_int_equal(w, 480);
    assert_int_equal(h, 270);
    rw_work_size(1080, 1920, 480, &w, &h);
    assert_int_equal(w, 270);
    assert_int_equal(h, 480);
    rw_work_size(320, 180, 480, &w, &h); /* never upscaled */
    assert_int_equal(w, 320);
    assert_int_equal(h, 180);
    rw_work_size(4000, 3, 480, &w, &h);
    assert_int_equal(w, 480);
    assert_int_equal(h, 1);
}

static void test_area_gray_matches_reference(void **state)
{
    (void)state;
    int sizes[][4] = {{1920, 1080, 480, 270},
                      {1280, 720, 480, 270},
                      {101, 37, 50, 18},
                      {7, 5, 7, 5},
                      {9, 9, 1, 1}};
    for (int s = 0; s < 5; s++) {
        int W = sizes[s][0], H = sizes[s][1], w = sizes[s][2], h = sizes[s][3];
        uint8_t *img = malloc((size_t)W * H);
        uint32_t seed = 12345;
        for (int i = 0; i < W * H; i++) {
            seed = seed * 1103515245u + 12345u;
            img[i] = (uint8_t)(seed >> 24);
        }
        box b;
        make(&b, W, H, w, h);
        rw_frame f = {RW_PIX_GRAY8, W, H, {img, NULL, NULL}, {W, 0, 0}, 0};
        assert_int_equal(rw_convert_frame(&b.c, &f), RW_OK);
        int maxerr = 0;
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                double r = area_ref(img, W, H, w, h, x, y);
                int e = abs(b.c.gray[y * w + x] - (int)lround(r));
                if (e > maxerr)
                    maxerr = e;
            }
        assert_true(maxerr <= 1);
        rw_frame bad = f;
        bad.width = W + 1;
        assert_int_equal(rw_convert_frame(&b.c, &bad), RW_ESIZE);
        free(b.mem);
        free(img);
    }
}

static void hsv_ref(double r, double g, double b, double *h, double *s, double *v)
{
    double mx = fmax(r, fmax(g, b)), mn = fmin(r, fmin(g, b)), d = mx - mn;
    *v = mx;
    *s = mx > 0 ? d / mx : 0;
    if (d == 0)
        *h = 0;
    else if (mx == r)
        *h = fmod(60 * (g - b) / d + 360, 360);
    else if (mx == g)
        *h = 60 * (b - r) / d + 120;
    else
        *h = 60 * (r - g) / d + 240;
}

static void test_bgr_hsv_matches_reference(void **state)
{
    (void)state;
    int W = 64, H = 64;
    uint8_t *bgr = malloc((size_t)W * H * 3);
    for (int i = 0; i < W * H; i++) {
        bgr[3 * i] = (uint8_t)(i * 7);
        bgr[3 * i + 1] = (uint8_t)(i * 13 + 5);
        bgr[3 * i + 2] = (uint8_t)(i * 29 + 11);
    }
    box b;
    make(&b, W, H, W, H);
    rw_frame f = {RW_PIX_BGR24, W, H, {bgr, NULL, NULL}, {3 * W, 0, 0}, 0};
    assert_int_equal(rw_convert_frame(&b.c, &f), RW_OK);
    for (int i = 0; i < W * H; i++) {
        double h, s, v;
        hsv_ref(bgr[3 * i + 2], bgr[3 * i + 1], bgr[3 * i], &h, &s, &v);
        assert_int_equal(b.c.val[i], (int)v);
        assert_true(fabs(b.c.sat[i] - s * 255) <= 1.0);
        if (s > 0.05) {
            double dh = fabs(b.c.hue2[i] * 2.0 - h);
            if (dh > 180)
                dh = 360 - dh;
            assert_true(dh <= 2.0);
        }
        int gray =
            (int)lround(0.299 * bgr[3 * i + 2] + 0.587 * bgr[3 * i + 1] + 0.114 * bgr[3 * i]);
        assert_true(abs(b.c.gray[i] - gray) <= 1);
        /* the frame's two-pass rows give the per-pixel function's bits */
        uint8_t h2, s8, v8;
        rw_rgb_to_hsv(b.c.recip, bgr[3 * i + 2], bgr[3 * i + 1], bgr[3 * i], &h2, &s8, &v8);
        assert_int_equal(b.c.hue2[i], h2);
        assert_int_equal(b.c.sat[i], s8);
        assert_int_equal(b.c.val[i], v8);
    }
    free(b.mem);
    free(bgr);
}

/* The baseline and the AVX2 builds of the HSV rows give the same bits on a
 * random YUV 4:2:0 frame and a BGR one (odd widths: a vector tail). */
static void test_builds_agree(void **state)
{
    (void)state;
    int W = 77, H = 31;
    uint8_t *yuv = malloc((size_t)W * H * 2), *bgr = malloc((size_t)W * H * 3);
    uint32_t seed = 4242;
    for (int i = 0; i < W * H * 2; i++) {
        seed = seed * 1103515245u + 12345u;
        yuv[i] = (uint8_t)(seed >> 24);
    }
    for (int i = 0; i < W * H * 3; i++) {
        seed = seed * 1103515245u + 12345u;
        bgr[i] = (uint8_t)(seed >> 24);
    }
    int cw = (W + 1) / 2;
    rw_frame fy = {RW_PIX_YUV420, W, H, {yuv, yuv + W * H, yuv + W * H + cw * ((H + 1) / 2)},
                   {W, cw, cw},   0};
    rw_frame fb = {RW_PIX_BGR24, W, H, {bgr, NULL, NULL}, {3 * W, 0, 0}, 0};
    const rw_frame *fr[2] = {&fy, &fb};
    for (int k = 0; k < 2; k++)
        for (int full = 0; full < 2; full++) {
            rw_frame f = *fr[k];
            f.full_range = full;
            box a, b;
            make(&a, W, H, W, H);
            make(&b, W, H, W, H);
            a.c.simd = 0;
            assert_int_equal(rw_convert_frame(&a.c, &f), RW_OK);
            assert_int_equal(rw_convert_frame(&b.c, &f), RW_OK);
            size_t n = (size_t)W * H;
            assert_memory_equal(a.c.hue2, b.c.hue2, n);
            assert_memory_equal(a.c.sat, b.c.sat, n);
            assert_memory_equal(a.c.val, b.c.val, n);
            assert_memory_equal(a.c.gray, b.c.gray, n);
            if (k == 0) /* 4:2:0 chroma at the luma's size: each sample on 2 x 2 pixels */
                for (int y = 0; y < H; y++)
                    for (int x = 0; x < W; x++) {
                        size_t c = (size_t)(y / 2) * cw + x / 2;
                        assert_int_equal(b.c.p1[(size_t)y * W + x], fy.plane[1][c]);
                        assert_int_equal(b.c.p2[(size_t)y * W + x], fy.plane[2][c]);
                    }
            free(a.mem);
            free(b.mem);
        }
    free(yuv);
    free(bgr);
}

/* Studio-range BT.601 colours of known RGB come back within 2 levels. */
static void test_yuv420_colours(void **state)
{
    (void)state;
    const double rgb[4][3] = {{200, 180, 140}, {30, 110, 140}, {250, 250, 250}, {60, 60, 60}};
    int W = 8, H = 8, cw = 4;
    for (int k = 0; k < 4; k++) {
        double r = rgb[k][0], g = rgb[k][1], bb = rgb[k][2];
        double y = 16 + (65.481 * r + 128.553 * g + 24.966 * bb) / 255;
        double cb = 128 + (-37.797 * r - 74.203 * g + 112.0 * bb) / 255;
        double cr = 128 + (112.0 * r - 93.786 * g - 18.214 * bb) / 255;
        uint8_t Y[64], U[16], V[16];
        memset(Y, (int)lround(y), sizeof Y);
        memset(U, (int)lround(cb), sizeof U);
        memset(V, (int)lround(cr), sizeof V);
        box b;
        make(&b, W, H, 4, 4);
        rw_frame f = {RW_PIX_YUV420, W, H, {Y, U, V}, {W, cw, cw}, 0};
        assert_int_equal(rw_convert_frame(&b.c, &f), RW_OK);
        double h, s, v;
        hsv_ref(r, g, bb, &h, &s, &v);
        assert_true(fabs(b.c.val[5] - v) <= 2.5);
        assert_true(fabs(b.c.sat[5] - s * 255) <= 4);
        if (s > 0.1) {
            double dh = fabs(b.c.hue2[5] * 2.0 - h);
            assert_true(dh <= 4);
        }
        uint8_t out[64 * 3];
        assert_int_equal(rw_frame_to_rgb(&f, out), RW_OK);
        assert_true(fabs(out[0] - r) <= 2.5 && fabs(out[1] - g) <= 2.5 && fabs(out[2] - bb) <= 2.5);
        free(b.mem);
    }
}

static void test_exact_block_size(void **state)
{
    (void)state;
    rw_arena a;
    rw_arena_measure(&a);
    rw_convert tmp;
    rw_convert_layout(&tmp, &a, 1920, 1080, 480, 270);
    size_t need = a.used;
    box b;
    make(&b, 1920, 1080, 480, 270);
    uint8_t *img = calloc(1920 * 1080, 1);
    rw_frame f = {RW_PIX_GRAY8, 1920, 1080, {img, NULL, NULL}, {1920, 0, 0}, 0};
    assert_int_equal(rw_convert_frame(&b.c, &f), RW_OK);
    check_guard(&b, need);
    /* One byte less than measured does not fit. */
    void *m = malloc(need);
    rw_arena_init(&a, m, need - RW_ALIGN - 1);
    rw_convert_layout(&tmp, &a, 1920, 1080, 480, 270);
    assert_true(a.failed);
    free(m);
    free(img);
    free(b.mem);
}

/* The branch-free HSV against the branching form it replaced (copied here
 * as the reference) on every one of the 2^24 RGB triples: the same bits. */
static void ref_hsv(const uint32_t *recip, int r, int g, int b, uint8_t *h2, uint8_t *s, uint8_t *v)
{
    int mx = r > g ? (r > b ? r : b) : (g > b ? g : b);
    int mn = r < g ? (r < b ? r : b) : (g < b ? g : b);
    int d = mx - mn;
    *v = (uint8_t)mx;
    *s = (uint8_t)((255u * (uint32_t)d * recip[mx] + 32768u) >> 16);
    if (d == 0) {
        *h2 = 0;
        return;
    }
    int32_t sector, num;
    if (mx == r) {
        sector = 0;
        num = g - b;
    } else if (mx == g) {
        sector = 60;
        num = b - r;
    } else {
        sector = 120;
        num = r - g;
    }
    int32_t h = sector + ((30 * num * (int32_t)recip[d] + 32768) >> 16);
    if (h < 0)
        h += 180;
    if (h >= 180)
        h -= 180;
    *h2 = (uint8_t)h;
}

static void test_hsv_every_rgb(void **state)
{
    (void)state;
    uint32_t recip[256];
    recip[0] = 0;
    for (int i = 1; i < 256; i++)
        recip[i] = (65536u + (uint32_t)i / 2) / (uint32_t)i;
    long bad = 0;
    for (int r = 0; r < 256; r++)
        for (int g = 0; g < 256; g++)
            for (int b = 0; b < 256; b++) {
                uint8_t h1, s1, v1, h2, s2, v2;
                rw_rgb_to_hsv(recip, r, g, b, &h1, &s1, &v1);
                ref_hsv(recip, r, g, b, &h2, &s2, &v2);
                bad += h1 != h2 || s1 != s2 || v1 != v2;
            }
    assert_int_equal(bad, 0);
}

/* The HSV rows of the vector set (AVX2 on x86-64, pass 2's NEON kernel on
 * AArch64) against the baseline on BGR frames of every (R, G) pair, for
 * several B planes (greys, every sector, d = 0 .. 255 at every max) and a
 * mixed one: the same bits. */
static void test_hsv_rows_simd(void **state)
{
    (void)state;
#if defined(__aarch64__) && !defined(RW_NO_SIMD)
    assert_string_equal(rw_simd_name(), "NEON");
#endif
    if (!rw_simd_have()) {
        printf("no vector set on this CPU: the baseline only\n");
        skip();
    }
    printf("comparing the %s HSV rows with the baseline\n", rw_simd_name());
    enum { W = 256, H = 256 };
    uint8_t *bgr = malloc((size_t)W * H * 3);
    const int planes[8] = {0, 1, 37, 128, 200, 254, 255, -1};
    box a, b;
    make(&a, W, H, W, H);
    make(&b, W, H, W, H);
    a.c.simd = 0;
    assert_int_equal(b.c.simd, 1);
    for (int k = 0; k < 8; k++) {
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                uint8_t *p = bgr + 3 * ((size_t)y * W + x);
                p[0] = (uint8_t)(planes[k] >= 0 ? planes[k] : (x * y + 7 * x) & 255);
                p[1] = (uint8_t)y;
                p[2] = (uint8_t)x;
            }
        rw_frame f = {RW_PIX_BGR24, W, H, {bgr, NULL, NULL}, {3 * W, 0, 0}, 0};
        assert_int_equal(rw_convert_frame(&a.c, &f), RW_OK);
        assert_int_equal(rw_convert_frame(&b.c, &f), RW_OK);
        assert_memory_equal(a.c.hue2, b.c.hue2, (size_t)W * H);
        assert_memory_equal(a.c.sat, b.c.sat, (size_t)W * H);
        assert_memory_equal(a.c.val, b.c.val, (size_t)W * H);
    }
    free(a.mem);
    free(b.mem);
    free(bgr);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_builds_agree),
        cmocka_unit_test(test_hsv_rows_simd),
        cmocka_unit_test(test_hsv_every_rgb),
        cmocka_unit_test(test_work_size),
        cmocka_unit_test(test_area_gray_matches_reference),
        cmocka_unit_test(test_bgr_hsv_matches_reference),
        cmocka_unit_test(test_yuv420_colours),
        cmocka_unit_test(test_exact_block_size),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
