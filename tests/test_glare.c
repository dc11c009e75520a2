/* test_glare.c - sun glitter: the flicker test per pixel, the blocks under
 * glitter against a double reference, and the pipeline's cover on a scene
 * with glints on one side and bright foam on the other. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_glare.h"
#include "rw_pipeline.h"

/* The rule written out plainly: pixel (x, y) has a glint born when it is
 * at the level and (x - sx, y - sy), inside the frame, was below level - 30
 * in prev. */
static int ref_flicker(const uint8_t *val, const uint8_t *prev, int w, int h, int x, int y, int sx,
                       int sy, int level)
{
    int px = x - sx, py = y - sy;
    if (val[y * w + x] < level || px < 0 || py < 0 || px >= w || py >= h)
        return 0;
    return prev[py * w + px] < level - 30;
}

/* The cases one by one, then random frames against ref_flicker over
 * camera shifts and row bands. */
static void test_rows(void **state)
{
    (void)state;
    enum { W = 7, H = 6 };
    uint8_t val[W * H], prev[W * H], flick[W * H];
    memset(prev, 0xFF, sizeof prev);
    memset(val, 255, sizeof val);
    rw_glare_rows(val, prev, flick, W, H, 0, H, 0, 0, 215);
    for (int i = 0; i < W * H; i++)
        assert_int_equal(flick[i], 0); /* the first frame: never */
    memset(prev, 50, sizeof prev);
    memset(val, 50, sizeof val);
    val[2 * W + 2] = 215;  /* from dark: a glint */
    val[2 * W + 0] = 255;  /* at the frame's edge too */
    val[4 * W + 4] = 214;  /* under the level */
    prev[3 * W + 5] = 184; /* just below level - 30: a glint */
    val[3 * W + 5] = 230;
    prev[1 * W + 5] = 185; /* not below it: bright already (foam) */
    val[1 * W + 5] = 255;
    rw_glare_rows(val, prev, flick, W, H, 0, H, 0, 0, 215);
    for (int i = 0; i < W * H; i++)
        assert_int_equal(flick[i], i == 2 * W + 2 || i == 2 * W + 0 || i == 3 * W + 5);
    /* the camera moved 2 px right: what is at x now was at x - 2 */
    memset(prev, 50, sizeof prev);
    prev[2 * W + 1] = 230;
    memset(val, 50, sizeof val);
    val[2 * W + 3] = 240; /* was at 1: bright, foam moving with the view */
    val[2 * W + 1] = 240; /* was outside the frame */
    val[2 * W + 5] = 240; /* was at 3: dark */
    rw_glare_rows(val, prev, flick, W, H, 0, H, 0, 0, 215);
    assert_int_equal(flick[2 * W + 3], 1); /* unshifted: dark under it */
    assert_int_equal(flick[2 * W + 1], 0);
    assert_int_equal(flick[2 * W + 5], 1);
    rw_glare_rows(val, prev, flick, W, H, 0, H, 2, 0, 215);
    assert_int_equal(flick[2 * W + 3], 0);
    assert_int_equal(flick[2 * W + 1], 0);
    assert_int_equal(flick[2 * W + 5], 1);
    /* rows outside y0 .. y1 are untouched */
    memset(flick, 7, sizeof flick);
    rw_glare_rows(val, prev, flick, W, H, 2, 3, 2, 0, 215);
    assert_int_equal(flick[1 * W + 5], 7);
    assert_int_equal(flick[3 * W + 5], 7);
    assert_int_equal(flick[2 * W + 5], 1);
    rw_glare_keep(prev, val, sizeof val);
    assert_memory_equal(prev, val, sizeof val);

    enum { RW = 41, RH = 23 };
    uint8_t *v = malloc(RW * RH), *pv = malloc(RW * RH), *fl = malloc(RW * RH);
    srand(3);
    for (int trial = 0; trial < 200; trial++) {
        for (int i = 0; i < RW * RH; i++) {
            v[i] = (uint8_t)(rand() % 3 == 0 ? 200 + rand() % 56 : rand() % 200);
            pv[i] = (uint8_t)(rand() % 3 == 0 ? 170 + rand() % 86 : rand() % 185);
        }
        int sx = rand() % 9 - 4, sy = rand() % 9 - 4, level = 200 + rand() % 40;
        int cut = rand() % (RH + 1);
        rw_glare_rows(v, pv, fl, RW, RH, 0, cut, sx, sy, level);
        rw_glare_rows(v, pv, fl, RW, RH, cut, RH, sx, sy, level);
        for (int y = 0; y < RH; y++)
            for (int x = 0; x < RW; x++)
                assert_int_equal(fl[y * RW + x], ref_flicker(v, pv, RW, RH, x, y, sx, sy, level));
    }
    free(v);
    free(pv);
    free(fl);
}

/* rw_glare_cover against the same rule in double, on random counts with a
 * random sea, for several block sizes (including ones that do not divide
 * the frame) and rates; then rw_glare_add's counts against their decay in
 * double, and the whole-clip mode's saturation. */
static void test_cover_matches_double(void **state)
{
    (void)state;
    int w = 53, h = 37;
    size_t n = (size_t)w * h;
    rw_glare g;
    memset(&g, 0, sizeof g);
    g.w = w;
    g.h = h;
    g.nf = malloc(n * sizeof *g.nf);
    uint8_t *sea = malloc(n), *mask = malloc(n);
    srand(7);
    const int blocks[] = {1, 4, 8, 16, 200};
    const double rates[] = {0.0, 0.004, 0.01, 0.05, 1.0};
    for (int trial = 0; trial < 20; trial++) {
        g.ns = (uint32_t)(rand() % 4000 + 1) * 256u;
        for (size_t i = 0; i < n; i++) {
            /* mostly rare births, some blocks dense */
            double r = (rand() % 8 == 0) ? (rand() % 1000) / 10000.0 : (rand() % 100) / 20000.0;
            g.nf[i] = (uint32_t)(r * g.ns);
            sea[i] = rand() % 5 != 0;
        }
        for (int bi = 0; bi < 5; bi++)
            for (int ri = 0; ri < 5; ri++) {
                int b = blocks[bi];
                uint32_t rq = (uint32_t)(rates[ri] * 65536.0 + 0.5);
                long n_sea = -1;
                long got = rw_glare_cover(&g, sea, b, rq, mask, &n_sea);
                int bb = b > 128 ? 128 : b;
                long want = 0, want_sea = 0;
                for (int by = 0; by < h; by += bb)
                    for (int bx = 0; bx < w; bx += bb) {
                        double sf = 0, ss = 0;
                        long ns = 0;
                        for (int y = by; y < by + bb && y < h; y++)
                            for (int x = bx; x < bx + bb && x < w; x++)
                                if (sea[y * w + x]) {
                                    sf += g.nf[y * w + x];
                                    ss += g.ns;
                                    ns++;
                                }
                        int on = ss > 0 && sf / ss >= rq / 65536.0;
                        want_sea += ns;
                        want += on ? ns : 0;
                        for (int y = by; y < by + bb && y < h; y++)
                            for (int x = bx; x < bx + bb && x < w; x++)
                                assert_int_equal(mask[y * w + x], on && sea[y * w + x] ? 255 : 0);
                    }
                assert_int_equal(got, want);
                assert_int_equal(n_sea, want_sea);
                assert_int_equal(rw_glare_cover(&g, sea, b, rq, NULL, NULL), want);
            }
    }
    /* nothing seen yet: no block is under glitter, even at rate 0 */
    memset(g.nf, 0, n * sizeof *g.nf);
    g.ns = 0;
    memset(sea, 1, n);
    long n_sea;
    assert_int_equal(rw_glare_cover(&g, sea, 8, 0, mask, &n_sea), 0);
    assert_int_equal(n_sea, (long)n);
    free(g.nf);

    /* the counts: decayed over a window of 64 frames (shift 6) as
     * x <- x (1 - 2^-6) + 256 b, within a count of double's, and the rate
     * nf / ns within 1 % of the exponentially weighted share of births */
    rw_arena a;
    rw_arena_measure(&a);
    rw_glare_layout(&g, &a, w, h, 64);
    void *mem = malloc(a.used);
    rw_arena_init(&a, mem, a.used);
    rw_glare_layout(&g, &a, w, h, 64);
    rw_glare_reset(&g);
    assert_int_equal(g.decay_shift, 6);
    double *ref = calloc(n, sizeof *ref), refs = 0;
    uint8_t *fl = malloc(n);
    for (int k = 0; k < 500; k++) {
        for (size_t i = 0; i < n; i++)
            fl[i] = (uint8_t)(rand() % 100 < (int)(i % 7) * 3);
        rw_glare_add(&g, fl);
        for (size_t i = 0; i < n; i++)
            ref[i] = ref[i] * (1 - 1.0 / 64) + 256.0 * fl[i];
        refs = refs * (1 - 1.0 / 64) + 256.0;
    }
    assert_true(fabs(g.ns - refs) <= 64);
    for (size_t i = 0; i < n; i++) {
        assert_true(fabs(g.nf[i] - ref[i]) <= 64);
        assert_true(fabs((double)g.nf[i] / g.ns - ref[i] / refs) <= 0.01);
    }
    /* the whole clip: counts that would pass 2^32 stay at it */
    g.decay_shift = 0; /* as rw_glare_layout sets it for a window of 0 */
    assert_int_equal(rw_window_shift(0), 0);
    g.nf[0] = UINT32_MAX - 100;
    g.ns = UINT32_MAX - 100;
    memset(fl, 1, n);
    rw_glare_add(&g, fl);
    assert_true(g.nf[0] == UINT32_MAX && g.ns == UINT32_MAX);
    free(ref);
    free(fl);
    free(mem);
    free(sea);
    free(mask);
}

static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

/* YUV 4:2:0 frame k: sand in the bottom quarter, blue-green sea above; in
 * the sea's right half 3 % of the pixels glint in each frame (full white
 * for one frame, at new places each frame); in its left half a patch of
 * white foam that stays, and a foam front that advances a pixel a frame
 * from row 45, starting again every 150 frames (5 s at 30 frames/s: each
 * pixel it crosses turns white from one frame to the next once in 150). */
static void scene(uint8_t *Y, uint8_t *U, uint8_t *V, int w, int h, int k, uint32_t *seed)
{
    int shore = h * 3 / 4;
    for (int j = 0; j < h; j++)
        for (int i = 0; i < w; i++) {
            int v;
            if (j >= shore)
                v = 180;
            else if (i < w / 2 &&
                     ((i > 10 && i < 40 && j > 10 && j < 40) || (j >= 45 && j < 45 + k % 150)))
                v = 235; /* foam */
            else
                v = 90 + (int)(10 * sin(i * 0.7 + j * 0.3));
            if (j < shore && i >= w / 2 && lcg(seed) % 1000 < 30)
                v = 235; /* a glint */
            Y[j * w + i] = (uint8_t)v;
        }
    int cw = w / 2;
    for (int j = 0; j < h / 2; j++)
        for (int i = 0; i < cw; i++) {
            int sand = 2 * j >= shore;
            U[j * cw + i] = sand ? 100 : 150;
            V[j * cw + i] = sand ? 145 : 100;
        }
}

/* The pipeline: the glints' half of the sea is under glitter, the foam's
 * half is not; rips.json's figure is the share of the sea. */
static void test_pipeline_cover(void **state)
{
    (void)state;
    int W = 192, H = 128;
    rw_config c;
    rw_config_defaults(&c);
    size_t need = rw_pipeline_need(&c, W, H, 30);
    void *mem = malloc(need);
    rw_pipeline *p;
    assert_int_equal(rw_pipeline_init(&p, mem, need, &c, W, H, 30), RW_OK);
    uint8_t *Y = malloc((size_t)W * H), *U = malloc((size_t)W * H / 4),
            *V = malloc((size_t)W * H / 4);
    rw_frame f = {RW_PIX_YUV420, W, H, {Y, U, V}, {W, W / 2, W / 2}, 0};
    uint32_t seed = 1;
    for (int k = 0; k < 300; k++) {
        scene(Y, U, V, W, H, k, &seed);
        assert_int_equal(rw_pipeline_push(p, &f), RW_OK);
    }
    rw_pipeline_glare(p);
    long left = 0, right = 0, left_sea = 0, right_sea = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            if (!p->mask.sea[i]) {
                assert_int_equal(p->glare_mask[i], 0);
                continue;
            }
            if (x < W / 2) {
                left_sea++;
                left += p->glare_mask[i] != 0;
            } else {
                right_sea++;
                right += p->glare_mask[i] != 0;
            }
        }
    printf("under glitter: %ld of %ld sea px on the glints' side, %ld of %ld on the foam's; "
           "cover %.3f\n",
           right, right_sea, left, left_sea, p->st.glare_cover);
    assert_true(right_sea > 0 && left_sea > 0);
    assert_int_equal(left, 0);
    assert_true(right >= 0.95 * right_sea);
    double want = (double)right / (left_sea + right_sea);
    assert_true(fabs(p->st.glare_cover - want) < 1e-9);
    assert_int_equal(p->st.glare_sea_px, left_sea + right_sea);
    /* a rate above the glints' 3 % per frame (0.9 per second): nothing */
    p->cfg.glare_rate_min = 1.5;
    rw_pipeline_glare(p);
    assert_true(p->st.glare_cover == 0);
    free(Y);
    free(U);
    free(V);
    free(mem);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rows),
        cmocka_unit_test(test_cover_matches_double),
        cmocka_unit_test(test_pipeline_cover),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
