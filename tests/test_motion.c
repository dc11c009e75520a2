/* test_motion.c - the global camera-motion estimate against known shifts:
 * analytic textures moved by sub-pixel translations, with a "sea" part
 * that moves by itself (as water does) and must not pull the estimate. */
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
#include "rw_error.h"
#include "rw_motion.h"

#define W 480
#define H 270

/* A band-limited texture (wavelengths 6..60 px), grey 30..220, as Q8. */
static double tex(double x, double y, int which)
{
    static const double k[][4] = {{0.11, 0.05, 0.3, 20},  {-0.07, 0.13, 1.1, 18},
                                  {0.31, -0.21, 2.0, 12}, {0.19, 0.37, 0.7, 10},
                                  {-0.45, 0.29, 1.7, 8},  {0.6, 0.52, 2.9, 6},
                                  {0.83, -0.61, 0.4, 5},  {0.02, 0.09, 2.2, 14}};
    double v = 125;
    for (int i = 0; i < 8; i++) {
        double kx = k[i][0], ky = k[i][1];
        if (which) { /* the water's own pattern */
            kx = k[7 - i][1] * 1.1;
            ky = k[7 - i][0] * 0.9;
        }
        v += k[i][3] * sin(kx * x + ky * y + k[i][2]);
    }
    return v;
}

/* Frame pair: land (rows >= land_row) moved by the camera (cx, cy); sea
 * (rows < land_row) by the camera plus its own current (sx, sy). Frame 1
 * (x) = frame 0 (x - d), so frame 0 at x matches frame 1 at x + d. */
static void make_pair(uint16_t *f0, uint16_t *f1, uint8_t *sea, int land_row, double cx, double cy,
                      double sx, double sy)
{
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            int s = y < land_row;
            double dx = cx + (s ? sx : 0), dy = cy + (s ? sy : 0);
            f0[y * W + x] = (uint16_t)lround(256 * tex(x, y, s));
            f1[y * W + x] = (uint16_t)lround(256 * tex(x - dx, y - dy, s));
            sea[y * W + x] = (uint8_t)s;
        }
}

typedef struct {
    rw_motion m;
    void *mem;
    uint16_t *f0, *f1;
    uint8_t *sea;
} fixture;

static void setup_fx(fixture *fx, int radius)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_motion_layout(&fx->m, &a, W, H, radius);
    size_t need = a.used;
    fx->mem = malloc(need);
    rw_arena_init(&a, fx->mem, need);
    rw_motion_layout(&fx->m, &a, W, H, radius);
    assert_false(a.failed);
    fx->f0 = malloc(W * H * 2);
    fx->f1 = malloc(W * H * 2);
    fx->sea = malloc(W * H);
}

static void teardown_fx(fixture *fx)
{
    free(fx->mem);
    free(fx->f0);
    free(fx->f1);
    free(fx->sea);
}

/* Camera shifts from sub-pixel jitter up to 20 px; the sea (top 75 % of
 * the frame, as in an oblique view) streams 1.3 px right and 0.8 px up by
 * itself. The estimate is within 0.05 px of the camera's shift. */
/* A runner that runs the bands last to first, in this thread, counting its
 * runs of more than one band in *ctx. */
static void reverse_run(void *ctx, int nb, rw_band_fn *band, void *arg)
{
    if (nb > 1)
        ++*(int *)ctx;
    for (int b = nb - 1; b >= 0; b--)
        band(arg, b, nb);
}

static void test_recovers_camera_shift(void **state)
{
    (void)state;
    fixture fx;
    setup_fx(&fx, 24);
    rw_motion_params p;
    rw_motion_params_default(&p);
    const double shifts[][2] = {{0, 0},       {0.3, -0.2},  {-1.4, 0.9}, {2.7, 1.6},
                                {-6.2, -3.3}, {11.5, 4.25}, {-19.6, 7.1}};
    for (size_t k = 0; k < sizeof shifts / sizeof shifts[0]; k++) {
        make_pair(fx.f0, fx.f1, fx.sea, (int)(0.75 * H), shifts[k][0], shifts[k][1], 1.3, -0.8);
        assert_int_equal(rw_motion_estimate(&fx.m, fx.f0, fx.f1, fx.sea, &p), RW_OK);
        double ex = fx.m.dx - shifts[k][0], ey = fx.m.dy - shifts[k][1];
        printf(
            "  camera (%6.2f, %6.2f): estimate (%7.3f, %7.3f), error %.3f px, %d blocks, land %d\n",
            shifts[k][0], shifts[k][1], fx.m.dx, fx.m.dy, hypot(ex, ey), fx.m.blocks_used,
            fx.m.used_land);
        assert_true(hypot(ex, ey) < 0.05);
        assert_int_equal(fx.m.used_land, 1);
        assert_true(fx.m.blocks_used >= 8);
        /* the baseline build of the pixel kernels gives the same estimate,
         * bit for bit (it is the same integer arithmetic) */
        double dx = fx.m.dx, dy = fx.m.dy, sp = fx.m.spread_px;
        int used = fx.m.blocks_used, simd = fx.m.simd;
        fx.m.simd = 0;
        assert_int_equal(rw_motion_estimate(&fx.m, fx.f0, fx.f1, fx.sea, &p), RW_OK);
        assert_true(fx.m.dx == dx && fx.m.dy == dy && fx.m.spread_px == sp);
        assert_int_equal(fx.m.blocks_used, used);
        fx.m.simd = simd;
        /* and so do row bands, 2, 3, 7 and more than the block rows, run
         * in reverse order (each block's vote in its own slot, taken in
         * block order), with every run banded however small, and with the
         * default's small runs in one band */
        const int nbs[] = {2, 3, 7, 64, 3};
        for (size_t b = 0; b < sizeof nbs / sizeof nbs[0]; b++) {
            int runs = 0;
            rw_runner rev = {reverse_run, &runs, 2}; /* threads > 1: rw_run_bands uses it */
            rw_motion_set_bands(&fx.m, &rev, nbs[b]);
            fx.m.band_min_px = b + 1 < sizeof nbs / sizeof nbs[0] ? 0 : RW_MOTION_BAND_MIN_PX;
            assert_int_equal(rw_motion_estimate(&fx.m, fx.f0, fx.f1, fx.sea, &p), RW_OK);
            assert_true(fx.m.dx == dx && fx.m.dy == dy && fx.m.spread_px == sp);
            assert_int_equal(fx.m.blocks_used, used);
            /* banded for real: every stage at every level with no floor,
             * the full frame's at least with the default's */
            assert_true(runs >= (fx.m.band_min_px == 0 ? 8 : 2));
            rw_motion_set_bands(&fx.m, NULL, 1);
        }
    }
    teardown_fx(&fx);
}

/* Without a sea mask, the still part must be the majority of the textured
 * blocks for the median to find it: land 60 % of the frame. */
static void test_no_mask_majority(void **state)
{
    (void)state;
    fixture fx;
    setup_fx(&fx, 24);
    rw_motion_params p;
    rw_motion_params_default(&p);
    make_pair(fx.f0, fx.f1, fx.sea, (int)(0.4 * H), -2.35, 0.6, 1.5, 1.0);
    assert_int_equal(rw_motion_estimate(&fx.m, fx.f0, fx.f1, NULL, &p), RW_OK);
    assert_true(hypot(fx.m.dx + 2.35, fx.m.dy - 0.6) < 0.05);
    assert_int_equal(fx.m.used_land, 0);
    teardown_fx(&fx);
}

/* With the mask, even a frame that is 90 % sea gives the camera's motion,
 * not the water's. */
static void test_mostly_sea_uses_land(void **state)
{
    (void)state;
    fixture fx;
    setup_fx(&fx, 24);
    rw_motion_params p;
    rw_motion_params_default(&p);
    make_pair(fx.f0, fx.f1, fx.sea, (int)(0.9 * H), 0.75, -0.45, -1.2, 0.9);
    assert_int_equal(rw_motion_estimate(&fx.m, fx.f0, fx.f1, fx.sea, &p), RW_OK);
    assert_true(hypot(fx.m.dx - 0.75, fx.m.dy + 0.45) < 0.05);
    assert_int_equal(fx.m.used_land, 1);
    teardown_fx(&fx);
}

/* The constant-shift resampler against double bilinear interpolation. */
static void test_shift_matches_bilinear(void **state)
{
    (void)state;
    enum { w = 37, h = 23 };
    uint16_t src[w * h], out[w * h];
    for (int i = 0; i < w * h; i++)
        src[i] = (uint16_t)((i * 7919u) % 65281u);
    const double d[][2] = {{0.25, 0.5}, {-1.75, 2.125}, {3.0, -0.0625}, {-0.999, 0.001}};
    for (int k = 0; k < 4; k++) {
        rw_motion_shift(src, w, h, d[k][0], d[k][1], out);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                double sx = x + d[k][0], sy = y + d[k][1];
                int x0 = (int)floor(sx), y0 = (int)floor(sy);
                double fx = round((sx - x0) * 256) / 256, fy = round((sy - y0) * 256) / 256;
#define PX(xx, yy)                                                                                 \
    (double)src[(yy < 0 ? 0 : yy >= h ? h - 1 : yy) * w + (xx < 0 ? 0 : xx >= w ? w - 1 : xx)]
                double v = (1 - fx) * (1 - fy) * PX(x0, y0) + fx * (1 - fy) * PX(x0 + 1, y0) +
                           (1 - fx) * fy * PX(x0, y0 + 1) + fx * fy * PX(x0 + 1, y0 + 1);
#undef PX
                assert_true(fabs(out[y * w + x] - v) <= 0.5 + 1e-9);
            }
    }
}

/* The resampler bit for bit against the plain formula (the four Q16
 * weights, uint64, every tap clamped), including shifts that leave the
 * frame and the largest uint16 values: its fast interior path and the
 * uint32 arithmetic change nothing. */
static void test_shift_exact(void **state)
{
    (void)state;
    enum { w = 41, h = 19 };
    uint16_t src[w * h], out[w * h];
    for (int i = 0; i < w * h; i++)
        src[i] = (uint16_t)(i % 5 == 0 ? 65535 : (i * 40503u) % 65536u);
    const double d[][2] = {{0.5, 0.5},
                           {-0.25, 0.75},
                           {7.3, -2.6},
                           {-12.9, 5.01},
                           {39.5, 0.2},
                           {-40.5, -0.3},
                           {45.25, 3.5},
                           {-60.75, -25.5},
                           {0.999, 0.0},
                           {0.0, 0.37},
                           {1.0 / 512, -1.0 / 512}};
    for (size_t k = 0; k < sizeof d / sizeof d[0]; k++) {
        rw_motion_shift(src, w, h, d[k][0], d[k][1], out);
        double fxd = floor(d[k][0]), fyd = floor(d[k][1]);
        int ix = (int)fxd, iy = (int)fyd;
        int fx = (int)((d[k][0] - fxd) * 256.0 + 0.5), fy = (int)((d[k][1] - fyd) * 256.0 + 0.5);
        if (fx == 256) {
            ix++;
            fx = 0;
        }
        if (fy == 256) {
            iy++;
            fy = 0;
        }
        uint64_t w00 = (uint64_t)(256 - fx) * (256 - fy), w10 = (uint64_t)fx * (256 - fy);
        uint64_t w01 = (uint64_t)(256 - fx) * fy, w11 = (uint64_t)fx * fy;
#define CL(v, n) ((v) < 0 ? 0 : (v) >= (n) ? (n)-1 : (v))
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                int x0 = CL(x + ix, w), x1 = CL(x + ix + 1, w);
                int y0 = CL(y + iy, h), y1 = CL(y + iy + 1, h);
                uint64_t v = w00 * src[y0 * w + x0] + w10 * src[y0 * w + x1] +
                             w01 * src[y1 * w + x0] + w11 * src[y1 * w + x1];
                assert_int_equal(out[y * w + x], (uint16_t)((v + 32768) >> 16));
            }
#undef CL
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recovers_camera_shift), cmocka_unit_test(test_no_mask_majority),
        cmocka_unit_test(test_mostly_sea_uses_land),  cmocka_unit_test(test_shift_matches_bilinear),
        cmocka_unit_test(test_shift_exact),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
