/* test_fusion.c - the integer hit test against trigonometry, clip and
 * sliding-window likelihoods, regions, masks. */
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
#include "rw_fusion.h"
#include "rw_mask.h"
#include "rw_regions.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static void *carve(rw_arena *a, size_t need)
{
    void *m = malloc(need);
    rw_arena_init(a, m, need);
    return m;
}

/* Every direction and a range of speeds: the integer test agrees with
 * acos(f.o / |f||o|) <= theta except within 0.05 degree of the boundary. */
static void test_hit_matches_angle(void **state)
{
    (void)state;
    double thetas[] = {60, 30, 85};
    for (int t = 0; t < 3; t++) {
        double th = thetas[t], c = cos(th * M_PI / 180);
        uint32_t c2 = (uint32_t)(c * c * 65536 + 0.5);
        int64_t floor2 = (int64_t)(0.05 * 1024) * (int64_t)(0.05 * 1024);
        for (int od = 0; od < 360; od += 45) {
            double oa = od * M_PI / 180;
            int32_t ox = (int32_t)lround(16384 * cos(oa)), oy = (int32_t)lround(16384 * sin(oa));
            for (double fa = 0; fa < 360; fa += 0.7) {
                for (double sp = 0.01; sp < 30; sp *= 1.9) {
                    double a = fa * M_PI / 180;
                    int32_t fx = (int32_t)lround(sp * 1024 * cos(a)),
                            fy = (int32_t)lround(sp * 1024 * sin(a));
                    /* the angle of the vectors as quantised */
                    double qa = atan2(fy, fx) * 180 / M_PI, qo = atan2(oy, ox) * 180 / M_PI;
                    double ang = fabs(fmod(qa - qo + 720 + 180, 360) - 180);
                    int got = rw_fusion_hit(fx, fy, ox, oy, c2, floor2);
                    double speed = sqrt((double)fx * fx + (double)fy * fy) / 1024;
                    if (speed < 0.05 * 1.01) {
                        if (speed < 0.05 * 0.99)
                            assert_int_equal(got, 0);
                        continue;
                    }
                    if (fabs(ang - th) < 0.05)
                        continue;
                    if (got != (ang < th))
                        printf("th %g o %d fa %g sp %g fx %d fy %d ang %g got %d\n", th, od, fa, sp,
                               fx, fy, ang, got);
                    assert_int_equal(got, ang < th);
                }
            }
        }
    }
}

typedef struct {
    rw_fusion f;
    void *mem;
} fbox;

static void fmake(fbox *b, int w, int h, int window)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_fusion_layout(&b->f, &a, w, h, window);
    b->mem = carve(&a, a.used);
    rw_fusion_layout(&b->f, &a, w, h, window);
    assert_false(a.failed);
    rw_fusion_reset(&b->f, 60, 0.01);
}

/* rw_fusion_add bit for bit against the per-pixel rules of rw_fusion.h,
 * written out plainly here (a guard for any rewrite of the loop): the
 * hit test of rw_fusion_hit on valid pixels only, the decayed sums, the
 * counts, the bit planes; window and clip mode, a pixel count that is not a
 * multiple of 8, flows at the Q10 limits and sums driven into saturation. */
typedef struct {
    uint32_t *hits;
    int32_t *sx, *sy, *mx, *my, *nv;
    uint8_t *bits;
    int plane, frames;
} ref_state;

static long ref_add(ref_state *r, const rw_fusion *f, size_t n, const rw_qf_t *u, const rw_qf_t *v,
                    const rw_q14_t *ox, const rw_q14_t *oy, const uint8_t *valid)
{
    size_t pb = (n + 7) / 8;
    uint8_t *plane = NULL;
    if (f->window > 0) {
        if (r->frames >= f->window) {
            int old = r->plane - f->window;
            if (old < 0)
                old += f->cap;
            for (size_t i = 0; i < n; i++)
                if (r->bits[(size_t)old * pb + (i >> 3)] & (1u << (i & 7)))
                    r->hits[i]--;
        }
        plane = r->bits + (size_t)r->plane * pb;
        memset(plane, 0, pb);
    }
    int ds = f->decay_shift;
    long nh = 0;
#define SAT(a, b)                                                                                  \
    ((int64_t)(a) + (b) > INT32_MAX   ? INT32_MAX                                                  \
     : (int64_t)(a) + (b) < INT32_MIN ? INT32_MIN                                                  \
                                      : (int32_t)((a) + (b)))
    for (size_t i = 0; i < n; i++) {
        if (ds) {
            r->sx[i] -= r->sx[i] >> ds;
            r->sy[i] -= r->sy[i] >> ds;
            r->mx[i] -= r->mx[i] >> ds;
            r->my[i] -= r->my[i] >> ds;
            r->nv[i] -= r->nv[i] >> ds;
        }
        if (!valid[i])
            continue;
        r->mx[i] = SAT(r->mx[i], u[i] >> 2);
        r->my[i] = SAT(r->my[i], v[i] >> 2);
        r->nv[i] = SAT(r->nv[i], 256);
        if (!rw_fusion_hit(u[i], v[i], ox[i], oy[i], f->c2_q16, f->floor2_q20))
            continue;
        r->hits[i]++;
        nh++;
        if (plane)
            plane[i >> 3] |= (uint8_t)(1u << (i & 7));
        r->sx[i] = SAT(r->sx[i], u[i] >> 2);
        r->sy[i] = SAT(r->sy[i], v[i] >> 2);
    }
#undef SAT
    if (f->window > 0) {
        r->plane = r->plane + 1 == f->cap ? 0 : r->plane + 1;
        if (r->frames < f->window)
            r->frames++;
    }
    return nh;
}

static void test_add_exact(void **state)
{
    (void)state;
    /* 91 pixels (the last plane byte is partial) and 1067 (runs of 256
     * and a partial one); the AVX2 build and the baseline. */
    const int sizes[2][2] = {{13, 7}, {97, 11}};
    const int windows[] = {0, 5};
    uint32_t seed = 99;
#define RND() (seed = seed * 1103515245u + 12345u, (int32_t)(seed >> 8))
    for (int c = 0; c < 8; c++) {
        int wi = c & 1, w = sizes[c >> 1 & 1][0], h = sizes[c >> 1 & 1][1], n = w * h;
        fbox b;
        fmake(&b, w, h, windows[wi]);
        if (c >= 4)
            b.f.simd = 0;
        ref_state r = {calloc(n, 4),
                       calloc(n, 4),
                       calloc(n, 4),
                       calloc(n, 4),
                       calloc(n, 4),
                       calloc(n, 4),
                       calloc((size_t)(windows[wi] + 1) * ((n + 7) / 8), 1),
                       0,
                       0};
        rw_qf_t *u = malloc(n * sizeof *u), *v = malloc(n * sizeof *v);
        rw_q14_t *ox = malloc(n * sizeof *ox), *oy = malloc(n * sizeof *oy);
        uint8_t *valid = malloc(n);
        for (int fr = 0; fr < 40; fr++) {
            for (int i = 0; i < n; i++) {
                /* drive the clip-mode sums to saturation, both ways */
                int big = fr >= 30 && i % 3 == 0, neg = fr >= 30 && i % 3 == 1;
                u[i] = (rw_qf_t)(big ? 32767 : neg || i % 17 == 0 ? -32768 : RND() % 4000 - 2000);
                v[i] = (rw_qf_t)(big           ? 32767
                                 : neg         ? -32768
                                 : i % 19 == 0 ? 32767
                                               : RND() % 4000 - 2000);
                double a = (RND() % 6283) / 1000.0;
                ox[i] = (rw_q14_t)lround(16384 * cos(a));
                oy[i] = (rw_q14_t)lround(16384 * sin(a));
                valid[i] = (uint8_t)(RND() % 5 != 0);
            }
            if (fr >= 30 && windows[wi] == 0) /* saturate: start the sums near the limit */
                for (int i = 0; i < n; i += 3) {
                    b.f.sum_x[i] = b.f.mean_x[i] = r.sx[i] = r.mx[i] = INT32_MAX - 1000;
                    b.f.n_valid[i] = r.nv[i] = INT32_MAX - 100;
                    if (i + 1 < n)
                        b.f.sum_y[i + 1] = b.f.mean_y[i + 1] = r.sy[i + 1] = r.my[i + 1] =
                            INT32_MIN + 1000;
                }
            long nh = ref_add(&r, &b.f, n, u, v, ox, oy, valid);
            rw_fusion_add(&b.f, u, v, ox, oy, valid);
            assert_int_equal(b.f.last_hits, nh);
            assert_memory_equal(b.f.hits, r.hits, n * 4);
            assert_memory_equal(b.f.sum_x, r.sx, n * 4);
            assert_memory_equal(b.f.sum_y, r.sy, n * 4);
            assert_memory_equal(b.f.mean_x, r.mx, n * 4);
            assert_memory_equal(b.f.mean_y, r.my, n * 4);
            assert_memory_equal(b.f.n_valid, r.nv, n * 4);
            if (windows[wi])
                assert_memory_equal(b.f.bits, r.bits, (size_t)windows[wi] * ((n + 7) / 8));
        }
        free(r.hits);
        free(r.sx);
        free(r.sy);
        free(r.mx);
        free(r.my);
        free(r.nv);
        free(r.bits);
        free(b.mem);
        free(u);
        free(v);
        free(ox);
        free(oy);
        free(valid);
    }
#undef RND
}

/* Pixel 0 always offshore, pixel 1 always onshore, pixel 2 offshore in one
 * frame of three, pixel 3 invalid. */
static void test_clip_likelihood(void **state)
{
    (void)state;
    fbox b;
    fmake(&b, 4, 1, 0);
    rw_q14_t ox[4] = {0, 0, 0, 0}, oy[4] = {-16384, -16384, -16384, -16384};
    uint8_t valid[4] = {1, 1, 1, 0};
    for (int k = 0; k < 9; k++) {
        rw_qf_t u[4] = {0, 0, 0, 0}, v[4] = {-600, 600, (rw_qf_t)(k % 3 == 0 ? -600 : 600), -600};
        rw_fusion_add(&b.f, u, v, ox, oy, valid);
    }
    uint8_t l[4];
    rw_fusion_likelihood(&b.f, l);
    assert_int_equal(l[0], 255);
    assert_int_equal(l[1], 0);
    assert_int_equal(l[2], 85); /* 3/9 */
    assert_int_equal(l[3], 0);
    assert_int_equal(b.f.hits[2], 3);
    free(b.mem);
}

/* A window of 5 frames forgets hits older than 5 frames exactly. */
static void test_window_forgets(void **state)
{
    (void)state;
    int w = 13, h = 3; /* 39 px: bit planes with a partial byte */
    fbox b;
    fmake(&b, w, h, 5);
    size_t n = (size_t)w * h;
    rw_q14_t *ox = calloc(n, 2), *oy = calloc(n, 2);
    rw_qf_t *u = calloc(n, 2), *v = calloc(n, 2);
    uint8_t *valid = malloc(n);
    memset(valid, 1, n);
    for (size_t i = 0; i < n; i++)
        oy[i] = -16384;
    int history[40];
    for (int k = 0; k < 40; k++) {
        int off = (k * 7919) % 3 != 0; /* a fixed pseudo-random pattern */
        history[k] = off;
        for (size_t i = 0; i < n; i++)
            v[i] = (rw_qf_t)(off ? -500 : 500);
        rw_fusion_add(&b.f, u, v, ox, oy, valid);
        int expect = 0, frames = k + 1 < 5 ? k + 1 : 5;
        for (int j = k - frames + 1; j <= k; j++)
            expect += history[j];
        for (size_t i = 0; i < n; i++)
            assert_int_equal(b.f.hits[i], expect);
        uint8_t l[64];
        rw_fusion_likelihood(&b.f, l);
        assert_int_equal(l[n - 1], (int)lround(255.0 * expect / frames));
    }
    free(ox);
    free(oy);
    free(u);
    free(v);
    free(valid);
    free(b.mem);
}

static void test_regions(void **state)
{
    (void)state;
    int w = 40, h = 30;
    uint8_t *lik = calloc((size_t)w * h, 1);
    /* blob A: 10x6 at (2,2) likelihood 200; blob B: 3x3 at (30,20) 150;
     * blob C: 6x6 at (20,5) 100 (under threshold 0.5) */
    for (int y = 2; y < 8; y++)
        for (int x = 2; x < 12; x++)
            lik[y * w + x] = 200;
    for (int y = 20; y < 23; y++)
        for (int x = 30; x < 33; x++)
            lik[y * w + x] = 150;
    for (int y = 5; y < 11; y++)
        for (int x = 20; x < 26; x++)
            lik[y * w + x] = 100;
    lik[8 * w + 12] = 255; /* diagonal neighbour of A joins it (8-connected) */
    rw_regions r;
    rw_arena a;
    rw_arena_measure(&a);
    rw_regions_layout(&r, &a, w, h, 4);
    void *m = carve(&a, a.used);
    rw_regions_layout(&r, &a, w, h, 4);
    int32_t *sx = calloc((size_t)w * h, 4), *sy = calloc((size_t)w * h, 4);
    for (int i = 0; i < w * h; i++)
        sy[i] = -256; /* flow towards the image top */
    assert_int_equal(rw_regions_find(&r, lik, 128, 5, sx, sy, NULL), 0);
    assert_int_equal(r.n, 2);
    assert_int_equal(r.reg[0].area_px, 61);
    assert_int_equal(r.reg[1].area_px, 9);
    assert_true(fabs(r.reg[1].cx - 31) < 1e-9 && fabs(r.reg[1].cy - 21) < 1e-9);
    assert_true(fabs(r.reg[1].mean_l - 150 / 255.0) < 1e-9);
    assert_true(fabs(r.reg[0].peak_l - 1.0) < 1e-9);
    assert_true(fabs(r.reg[0].dir_deg) < 1e-9);
    assert_int_equal(r.reg[0].x1, 12);
    /* min area drops B */
    assert_int_equal(rw_regions_find(&r, lik, 128, 10, sx, sy, NULL), 0);
    assert_int_equal(r.n, 1);
    /* lower threshold adds C; max 4 kept, largest first */
    assert_int_equal(rw_regions_find(&r, lik, 90, 1, sx, sy, NULL), 0);
    assert_int_equal(r.n, 3);
    assert_int_equal(r.reg[1].area_px, 36);
    free(m);
    free(lik);
    free(sx);
    free(sy);
}

/* Two blobs of strong evidence joined by a thin band of weaker: one region
 * without cores, two with cores of the strong level (each pixel of the band
 * to the nearer blob); a core smaller than the minimum area splits nothing;
 * a component without any core stays a region of its own. */
static void test_regions_split(void **state)
{
    (void)state;
    int w = 60, h = 20;
    rw_arena a;
    void *mem;
    rw_regions r;
    rw_arena_measure(&a);
    rw_regions_layout(&r, &a, w, h, 8);
    mem = carve(&a, a.used);
    rw_regions_layout(&r, &a, w, h, 8);
    uint8_t *lik = calloc((size_t)w * h, 1);
    for (int y = 2; y < 12; y++)
        for (int x = 2; x < 14; x++) {
            lik[y * w + x] = 250;      /* blob A: 120 px */
            lik[y * w + x + 40] = 250; /* blob B */
        }
    for (int x = 14; x < 42; x++) /* the band joining them, 2 rows */
        lik[2 * w + x] = lik[3 * w + x] = 150;
    for (int y = 15; y < 19; y++) /* a weak component with no core, 4 x 10 */
        for (int x = 20; x < 30; x++)
            lik[y * w + x] = 150;
    assert_int_equal(rw_regions_find(&r, lik, 128, 30, NULL, NULL, NULL), RW_OK);
    assert_int_equal(r.n, 2); /* the joined blobs, the weak one */
    assert_int_equal(rw_regions_find_split(&r, lik, 128, 200, 30, NULL, NULL, NULL), RW_OK);
    assert_int_equal(r.n, 3);
    int left = 0, right = 0, weak = 0;
    for (int k = 0; k < r.n; k++) {
        if (r.reg[k].cx < 20 && r.reg[k].cy < 10)
            left++, assert_int_equal(r.reg[k].area_px, 120 + 28); /* half the band */
        else if (r.reg[k].cx > 40)
            right++, assert_int_equal(r.reg[k].area_px, 120 + 28);
        else
            weak++, assert_int_equal(r.reg[k].area_px, 40);
    }
    assert_int_equal(left + right + weak, 3);
    /* the labels of the kept regions mark their pixels */
    for (int k = 0; k < r.n; k++) {
        int cnt = 0;
        for (int i = 0; i < w * h; i++)
            cnt += r.label[i] == r.reg[k].label;
        assert_int_equal(cnt, r.reg[k].area_px);
    }
    /* cores must have min_area pixels: with min_area 130 neither blob is one */
    assert_int_equal(rw_regions_find_split(&r, lik, 128, 200, 130, NULL, NULL, NULL), RW_OK);
    assert_int_equal(r.n, 1);
    free(lik);
    free(mem);
}

static void test_masks(void **state)
{
    (void)state;
    rw_mask m;
    rw_arena a;
    rw_arena_measure(&a);
    rw_mask_layout(&m, &a, 4, 1);
    void *mem = carve(&a, a.used);
    rw_mask_layout(&m, &a, 4, 1);
    rw_mask_reset(&m);
    rw_mask_params p;
    rw_mask_params_from(&p, 140, 250, 0.12, 0.08, 0.2, 0.72, 1.0, 10); /* 10 frames memory */
    /* water (hue 190), sand (hue 40), foam (white), dark */
    uint8_t hue[4] = {95, 20, 0, 100}, sat[4] = {150, 100, 10, 150}, val[4] = {120, 210, 240, 10};
    rw_mask_update(&m, hue, sat, val, &p);
    assert_int_equal(m.water[0], 1);
    assert_int_equal(m.valid[0], 1);
    assert_int_equal(m.sea[1], 0);
    assert_int_equal(m.foam[2], 1);
    assert_int_equal(m.sea[2], 1);
    assert_int_equal(m.valid[2], 0);
    assert_int_equal(m.sea[3], 0);
    /* Pixel 0 turns to sand: it stays sea for a while (memory), but is not
     * valid (not water now); after enough frames it becomes land. */
    hue[0] = 20;
    sat[0] = 100;
    val[0] = 210;
    rw_mask_update(&m, hue, sat, val, &p);
    assert_int_equal(m.sea[0], 1);
    assert_int_equal(m.valid[0], 0);
    int k = 1;
    while (m.sea[0] && k < 100) {
        rw_mask_update(&m, hue, sat, val, &p);
        k++;
    }
    /* exponential average with gain 1/10: below half after ~7 frames */
    assert_true(k >= 5 && k <= 9);
    /* hue range wrapping through 0 */
    rw_mask_params_from(&p, 350, 20, 0.1, 0.1, 0.0, 1.0, 0, 10);
    uint8_t h2[4] = {178, 5, 12, 90}, s2[4] = {200, 200, 200, 200}, v2[4] = {200, 200, 200, 200};
    rw_mask_update(&m, h2, s2, v2, &p);
    assert_int_equal(m.water[0], 1);
    assert_int_equal(m.water[1], 1);
    assert_int_equal(m.water[2], 0);
    assert_int_equal(m.water[3], 0);
    free(mem);
}

/* The window shrinks and grows at run time within the planes it was laid
 * out for; the counts always equal a brute-force count of the last
 * `window` frames (growing brings back frames the ring still holds). */
static void test_window_resize(void **state)
{
    (void)state;
    int w = 9, h = 2;
    fbox b;
    fmake(&b, w, h, 12);
    size_t n = (size_t)w * h;
    rw_q14_t ox[18] = {0}, oy[18];
    rw_qf_t u[18] = {0}, v[18];
    uint8_t valid[18];
    int hist[80][18];
    for (size_t i = 0; i < n; i++) {
        oy[i] = -16384;
        valid[i] = 1;
    }
    int win = 12;
    uint32_t seed = 7;
    assert_int_equal(rw_fusion_set_window(&b.f, 0), RW_ERANGE);
    assert_int_equal(rw_fusion_set_window(&b.f, 13), RW_ERANGE);
    for (int k = 0; k < 80; k++) {
        if (k == 20)
            win = 5;
        if (k == 27)
            win = 12;
        if (k == 50)
            win = 1;
        if (k == 53)
            win = 9;
        if (k == 20 || k == 27 || k == 50 || k == 53)
            assert_int_equal(rw_fusion_set_window(&b.f, win), RW_OK);
        for (size_t i = 0; i < n; i++) {
            seed = seed * 1103515245u + 12345u;
            int off = (seed >> 16) % 3 != 0;
            hist[k][i] = off;
            v[i] = (rw_qf_t)(off ? -500 : 500);
        }
        rw_fusion_add(&b.f, u, v, ox, oy, valid);
        for (size_t i = 0; i < n; i++) {
            int expect = 0;
            for (int j = k; j > k - win && j >= 0; j--)
                expect += hist[j][i];
            assert_int_equal(b.f.hits[i], expect);
        }
        assert_int_equal(b.f.frames, k + 1 < win ? k + 1 : win);
    }
    free(b.mem);
}

/* Re-anchoring: after rw_fusion_shift(sx, sy) each pixel holds what
 * (x + sx, y + sy) held (0 from outside), in the counts and in every bit
 * plane, so a later window change recounts the shifted history exactly. */
static void test_shift(void **state)
{
    (void)state;
    enum { w = 11, h = 7, N = w * h, WIN = 6 };
    const int shifts[][2] = {{3, -2}, {-4, 1}, {0, 5}, {-1, 0}, {12, 0}};
    for (size_t sidx = 0; sidx < sizeof shifts / sizeof shifts[0]; sidx++) {
        int sx = shifts[sidx][0], sy = shifts[sidx][1];
        fbox b;
        fmake(&b, w, h, WIN);
        rw_q14_t ox[N] = {0}, oy[N];
        rw_qf_t u[N] = {0}, v[N];
        uint8_t valid[N];
        int hist[WIN][N];
        uint32_t seed = 99 + (uint32_t)sidx;
        for (int i = 0; i < N; i++) {
            oy[i] = -16384;
            valid[i] = 1;
        }
        for (int k = 0; k < WIN; k++) {
            for (int i = 0; i < N; i++) {
                seed = seed * 1103515245u + 12345u;
                hist[k][i] = (seed >> 16) % 3 != 0;
                v[i] = (rw_qf_t)(hist[k][i] ? -500 : 500);
            }
            rw_fusion_add(&b.f, u, v, ox, oy, valid);
        }
        rw_fusion_shift(&b.f, sx, sy);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                int xs = x + sx, ys = y + sy, in = xs >= 0 && xs < w && ys >= 0 && ys < h;
                int expect = 0;
                for (int k = 0; k < WIN; k++)
                    expect += in ? hist[k][ys * w + xs] : 0;
                assert_int_equal(b.f.hits[y * w + x], expect);
            }
        /* the last 2 frames only, recounted from the shifted planes */
        assert_int_equal(rw_fusion_set_window(&b.f, 2), RW_OK);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                int xs = x + sx, ys = y + sy, in = xs >= 0 && xs < w && ys >= 0 && ys < h;
                int expect = in ? hist[WIN - 1][ys * w + xs] + hist[WIN - 2][ys * w + xs] : 0;
                assert_int_equal(b.f.hits[y * w + x], expect);
            }
        free(b.mem);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_hit_matches_angle),
        cmocka_unit_test(test_add_exact),
        cmocka_unit_test(test_clip_likelihood),
        cmocka_unit_test(test_window_forgets),
        cmocka_unit_test(test_window_resize),
        cmocka_unit_test(test_shift),
        cmocka_unit_test(test_regions),
        cmocka_unit_test(test_regions_split),
        cmocka_unit_test(test_masks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
