/* test_hs_simd.c - the Horn-Schunck solver's vector kernel set (AVX2 on
 * x86-64, NEON on AArch64: rw_simd_name()) against its plain C set bit for
 * bit, on synthetic textured frames and random extremes, without data
 * files or OpenCV, so it also runs in the arm64 cross build under qemu
 * (make cross-test): smoothing, the coefficient rows (the data term with
 * and without a base flow and per-pixel alpha, the windowed tensor,
 * gradient constancy), Jacobi, HOR and SOR iterations (weighted too, fused
 * passes and single sweeps), the state read back from both layouts, and a
 * switch between the sets on a level. test_hs.c compares them on real
 * frames where OpenCV is built. */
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
#include "rw_fixed.h"
#include "rw_hs.h"
#include "rw_simd.h"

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

/* The vector set, or a skip where the CPU has none. */
static void need_simd(void)
{
    if (!rw_simd_have()) {
        printf("no vector kernel set on this CPU: plain C only, nothing to compare\n");
        skip();
    }
    printf("comparing the %s kernels with the plain C\n", rw_simd_name());
}

/* A textured frame (blobs and ramps, grey 0..255) moved by (dx, dy) px,
 * with a little noise. */
static void texture(uint8_t *f, int w, int h, double dx, double dy, uint32_t *seed)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double X = x - dx, Y = y - dy;
            double g = 128 + 60 * sin(X * 0.21 + 0.7 * sin(Y * 0.05)) * cos(Y * 0.17) +
                       40 * sin((X + Y) * 0.07) + (int)(lcg(seed) % 9) - 4;
            f[(size_t)y * w + x] = (uint8_t)(g < 0 ? 0 : (g > 255 ? 255 : g));
        }
}

/* Smoothing: both sets, both modes, odd sizes (the vector loops' tails). */
static void test_smooth(void **state)
{
    (void)state;
    need_simd();
    const int sizes[][2] = {{1, 1}, {2, 3}, {3, 5}, {4, 1}, {17, 4}, {19, 2}, {37, 11}, {161, 9}};
    uint32_t seed = 3;
    for (int k = 0; k < 8; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h;
        uint8_t *f = malloc(n);
        uint16_t *a = malloc(n * 2), *b = malloc(n * 2), *t = malloc(n * 2);
        for (int pat = 0; pat < 2; pat++) {
            if (pat)
                texture(f, w, h, 0, 0, &seed);
            else
                for (size_t i = 0; i < n; i++)
                    f[i] = (uint8_t)(lcg(&seed) % 2 ? 255 : lcg(&seed) % 256);
            for (int ps = 0; ps < 2; ps++) {
                rw_hs_smooth(f, a, t, w, h, ps, 0);
                rw_hs_smooth(f, b, t, w, h, ps, 1);
                assert_memory_equal(a, b, n * 2);
            }
        }
        free(f), free(a), free(b), free(t);
    }
}

/* One level with each set on the same inputs: the coefficient rows and
 * the state after the iterations, byte for byte. */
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
    size_t nb = sizeof(rw_hs_blk) * (size_t)c.s.bw;
    rw_hs_blk *bc = aligned_alloc(64, nb), *bx = aligned_alloc(64, nb);
    for (int y = 0; y < h; y++) {
        rw_hs_coef_row(&c.s, y, bc);
        rw_hs_coef_row(&x.s, y, bx);
        assert_memory_equal(bc, bx, nb);
    }
    free(bc);
    free(bx);
    rw_hs_iterate(&c.s, iterations);
    rw_hs_iterate(&x.s, iterations);
    size_t n = (size_t)w * h;
    rw_qf_t *cu = malloc(n * 2), *cv = malloc(n * 2), *xu = malloc(n * 2), *xv = malloc(n * 2);
    rw_hs_state_get(&c.s, u0, v0, cu, cv);
    rw_hs_state_get(&x.s, u0, v0, xu, xv);
    assert_memory_equal(cu, xu, n * 2);
    assert_memory_equal(cv, xv, n * 2);
    /* and the iterations moved the state (the comparison is not of zeros) */
    if (!su) {
        int moved = 0;
        for (size_t i = 0; i < n && !moved; i++)
            moved = cu[i] != (u0 ? u0[i] : 0) || cv[i] != (v0 ? v0[i] : 0);
        assert_true(moved);
    }
    free(cu), free(cv), free(xu), free(xv);
    free(c.mem);
    free(x.mem);
}

/* The data term's coefficients, Jacobi and HOR: textured frames (smoothed
 * by either set, which gave the same bits above) with and without a base
 * flow, then random extreme frames, odd sizes and saturated start states. */
static void test_jacobi_hor(void **state)
{
    (void)state;
    need_simd();
    int w = 157, h = 61;
    size_t n = (size_t)w * h;
    uint32_t seed = 12345;
    uint8_t *f0 = malloc(n), *f1 = malloc(n);
    texture(f0, w, h, 0, 0, &seed);
    texture(f1, w, h, 1.3, -0.6, &seed);
    uint16_t *a0 = malloc(n * 2), *a1 = malloc(n * 2), *tmp = malloc(n * 2);
    rw_hs_smooth(f0, a0, tmp, w, h, 1, 1);
    rw_hs_smooth(f1, a1, tmp, w, h, 1, 1);
    compare_paths(w, h, a0, a1, NULL, NULL, 6.0, 0, 70, NULL, NULL);
    compare_paths(w, h, a0, a1, NULL, NULL, 2.0, 8.0, 40, NULL, NULL);
    int16_t *u0 = malloc(n * 2), *v0 = malloc(n * 2);
    for (size_t i = 0; i < n; i++) {
        int x = (int)(i % w), y = (int)(i / w);
        u0[i] = (int16_t)(1500 * sin(x * 0.05) + (lcg(&seed) % 64) - 32);
        v0[i] = (int16_t)(-900 * cos(y * 0.07) + (x > w / 2 ? 4000 : 0));
    }
    compare_paths(w, h, a0, a1, u0, v0, 3.0, 0, 33, NULL, NULL);
    compare_paths(w, h, a0, a1, u0, v0, 300.0, 0, 5, NULL, NULL);
    compare_paths(w, h, a0, a1, u0, v0, 1.0, 20.0, 9, NULL, NULL);
    const int sizes[][2] = {{37, 11}, {8, 8}, {23, 1}, {64, 5}, {16, 3}, {9, 2}};
    for (int k = 0; k < 6; k++) {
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
        const double al[] = {0.1, 1.0, 129.0, 257.0, 500.0};
        for (int j = 0; j < 5; j++) {
            compare_paths(ww, hh, r0, r1, NULL, NULL, al[j], 0, 40, su, sv);
            compare_paths(ww, hh, r0, r1, ru, rv, al[j], 0, 3, su, sv);
            compare_paths(ww, hh, r0, r1, ru, rv, al[j] > 400 ? 400 : al[j], 3.0, 35, su, sv);
        }
        free(r0), free(r1), free(ru), free(rv), free(su), free(sv);
    }
    free(u0), free(v0), free(a0), free(a1), free(tmp), free(f0), free(f1);
}

/* The windowed tensor (HOR-LK) and gradient constancy rows: the same bits,
 * random tensors and frames, with and without a base flow and fw. */
static void test_tensor_gc_rows(void **state)
{
    (void)state;
    need_simd();
    const int sizes[][2] = {{1, 3}, {9, 3}, {17, 4}, {64, 3}, {123, 5}};
    uint32_t seed = 4242;
    for (int k = 0; k < 5; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h, np = n + 16;
        uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2), *fw = malloc(np * 2);
        int16_t *lu = malloc(n * 2), *lv = malloc(n * 2), *wts = malloc(np * 8);
        int32_t *j[5];
        for (int e = 0; e < 5; e++)
            j[e] = malloc(n * 4);
        for (size_t i = 0; i < n; i++) {
            s0[i] = (uint16_t)(lcg(&seed) % 2 ? 65280 * (i % 2) : lcg(&seed) % 65281);
            s1[i] = (uint16_t)(lcg(&seed) % 65281);
            lu[i] = (int16_t)(lcg(&seed) % 65536 - 32768);
            lv[i] = (int16_t)(lcg(&seed) % 65536 - 32768);
            int32_t a = (int32_t)(lcg(&seed) % 1000000), c = (int32_t)(lcg(&seed) % 1000000);
            /* |Jxy| <= min(Jxx, Jyy): J >= 0 */
            int32_t b = (int32_t)(((int64_t)(lcg(&seed) % 2001) - 1000) * (a < c ? a : c) / 1000);
            j[0][i] = a;
            j[1][i] = b;
            j[2][i] = c;
            j[3][i] = (int32_t)(lcg(&seed) % 2000001) - 1000000;
            j[4][i] = (int32_t)(lcg(&seed) % 2000001) - 1000000;
        }
        for (size_t i = 0; i < np; i++) {
            fw[i] = (uint16_t)(lcg(&seed) % 3 ? 2048 : 2048 + lcg(&seed) % 30721);
            for (int e = 0; e < 4; e++)
                wts[4 * i + e] = 4096;
        }
        for (int mode = 0; mode < 6; mode++) {
            rw_hs_level lvl = {.s0 = s0, .s1 = s1, .alpha = mode % 3 == 2 ? 0.3 : 4.0};
            if (mode < 3) { /* gradient constancy, SOR with weights in mode 2 */
                lvl.grad = 5;
                lvl.bright = 0.5;
                lvl.zeta = 0.3;
                if (mode >= 1) {
                    lvl.lu = lu;
                    lvl.lv = lv;
                }
                if (mode == 2) {
                    lvl.omega = 1.9;
                    lvl.wts = wts;
                    lvl.fw = fw;
                }
            } else { /* the windowed tensor (with HOR's beta) */
                lvl.beta = 2.0;
                lvl.jxx = j[0];
                lvl.jxy = j[1];
                lvl.jyy = j[2];
                lvl.jxt = j[3];
                lvl.jyt = j[4];
                if (mode >= 4) {
                    lvl.lu = lu;
                    lvl.lv = lv;
                }
            }
            sol_box c, x;
            sol_make(&c, w, h);
            sol_make(&x, w, h);
            c.s.simd = 0;
            x.s.simd = 1;
            assert_int_equal(rw_hs_set_level(&c.s, &lvl), 0);
            assert_int_equal(rw_hs_set_level(&x.s, &lvl), 0);
            size_t nb = sizeof(rw_hs_blk) * (size_t)c.s.bw;
            rw_hs_blk *bc = aligned_alloc(64, nb), *bx = aligned_alloc(64, nb);
            for (int y = 0; y < h; y++) {
                memset(bc, 0x55, nb);
                memset(bx, 0xAA, nb);
                rw_hs_coef_row(&c.s, y, bc);
                rw_hs_coef_row(&x.s, y, bx);
                assert_memory_equal(bc, bx, nb);
            }
            free(bc), free(bx), free(c.mem), free(x.mem);
        }
        for (int e = 0; e < 5; e++)
            free(j[e]);
        free(s0), free(s1), free(fw), free(lu), free(lv), free(wts);
    }
}

/* One SOR level on a solver with the given set; the state after
 * `iterations` (one call, or one iteration per call). */
static void sor_run(int w, int h, const uint16_t *s0, const uint16_t *s1, const int16_t *lu,
                    const int16_t *lv, const int16_t *su, const int16_t *sv, const int16_t *wts,
                    const uint16_t *fw, double omega, int iterations, int simd, int one_by_one,
                    rw_qf_t *u, rw_qf_t *v)
{
    sol_box b;
    sol_make(&b, w, h);
    b.s.simd = simd;
    rw_hs_level lv0 = {
        .s0 = s0, .s1 = s1, .lu = lu, .lv = lv, .alpha = 3.0, .omega = omega, .wts = wts, .fw = fw};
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

/* SOR: the vector set = the plain C, fused = single sweeps, random frames,
 * a base-flow pull, extreme start states (the saturations), omega 1 and
 * 1.9, with and without random robust weights; widths around the vector
 * kernel's pairs of blocks. */
static void sor_case(int w, int h)
{
    size_t n = (size_t)w * h, np = n + 16; /* rows are read in blocks of 16 pixels */
    uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2), *fw = malloc(np * 2);
    int16_t *lu = malloc(n * 2), *lv = malloc(n * 2), *su = malloc(n * 2), *sv = malloc(n * 2);
    int16_t *k = malloc(np * 8);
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
    for (size_t i = 0; i < np; i++) {
        int a = (int)(lcg(&seed) % 8000), b = (int)(lcg(&seed) % 4000),
            c = (int)(lcg(&seed) % 4000);
        k[4 * i] = (int16_t)a;
        k[4 * i + 1] = (int16_t)b;
        k[4 * i + 2] = (int16_t)c;
        k[4 * i + 3] = (int16_t)(16384 - a - b - c);
        fw[i] = (uint16_t)(2048 + lcg(&seed) % 30721);
    }
    rw_qf_t *au = malloc(n * 2), *av = malloc(n * 2), *bu = malloc(n * 2), *bv = malloc(n * 2);
    const int counts[] = {1, RW_HS_TMAX - 1, 2 * RW_HS_TMAX + 5};
    const double omegas[] = {1.0, 1.9};
    for (int c = 0; c < 3; c++)
        for (int o = 0; o < 2; o++)
            for (int wt = 0; wt < 1 + o; wt++) { /* the weights with omega 1.9 */
                const int16_t *pl = c % 2 ? lu : NULL, *pv = c % 2 ? lv : NULL;
                const int16_t *kk = wt ? k : NULL;
                const uint16_t *ff = wt ? fw : NULL;
                double om = omegas[o];
                sor_run(w, h, s0, s1, pl, pv, su, sv, kk, ff, om, counts[c], 0, 0, au, av);
                sor_run(w, h, s0, s1, pl, pv, su, sv, kk, ff, om, counts[c], 1, 0, bu, bv);
                assert_memory_equal(au, bu, n * 2);
                assert_memory_equal(av, bv, n * 2);
                sor_run(w, h, s0, s1, pl, pv, su, sv, kk, ff, om, counts[c], 1, 1, bu, bv);
                assert_memory_equal(au, bu, n * 2);
                assert_memory_equal(av, bv, n * 2);
            }
    free(au), free(av), free(bu), free(bv), free(k), free(fw);
    free(s0), free(s1), free(lu), free(lv), free(su), free(sv);
}

static void test_sor(void **state)
{
    (void)state;
    need_simd();
    sor_case(45, 38); /* 6 blocks of 8 (the kernel's pairs) */
    sor_case(37, 21); /* 5: a last block alone */
    const int ws[] = {1, 2, 3, 8, 9, 15, 16, 17, 32, 33};
    for (int i = 0; i < 10; i++)
        for (int hh = 1; hh <= 2; hh++)
            sor_case(ws[i], hh);
}

/* The state read back by each set from both layouts: random states and base
 * flows over the whole int16 range (the sum saturates), widths that are not
 * multiples of 16; and the plain C's values are the definition's. */
static void test_state_get(void **state)
{
    (void)state;
    need_simd();
    const int sizes[][2] = {{1, 1}, {15, 3}, {16, 2}, {33, 2}, {77, 9}};
    uint32_t seed = 99;
    for (int k = 0; k < 5; k++) {
        int w = sizes[k][0], h = sizes[k][1];
        size_t n = (size_t)w * h;
        sol_box b;
        sol_make(&b, w, h);
        uint16_t *fr = calloc(n, 2);
        rw_qf_t *su = malloc(n * 2), *sv = malloc(n * 2), *u0 = malloc(n * 2), *v0 = malloc(n * 2);
        for (size_t i = 0; i < n; i++) {
            su[i] = (rw_qf_t)(lcg(&seed) >> 8);
            sv[i] = (rw_qf_t)(lcg(&seed) >> 8);
            u0[i] = (rw_qf_t)(lcg(&seed) >> 8);
            v0[i] = (rw_qf_t)(lcg(&seed) >> 8);
        }
        rw_qf_t *a[4], *c[4];
        for (int j = 0; j < 4; j++) {
            a[j] = malloc(n * 2);
            c[j] = malloc(n * 2);
        }
        for (int split = 0; split < 2; split++) {
            rw_hs_level lvl = {.s0 = fr, .s1 = fr, .alpha = 2.0, .omega = split ? 1.5 : 0};
            assert_int_equal(rw_hs_set_level(&b.s, &lvl), 0);
            assert_int_equal(b.s.split, split);
            rw_hs_state_set(&b.s, su, sv);
            for (int base = 0; base < 2; base++) {
                const rw_qf_t *bu = base ? u0 : NULL, *bv = base ? v0 : NULL;
                b.s.simd = 0;
                rw_hs_state_get(&b.s, bu, bv, a[2 * base], a[2 * base + 1]);
                b.s.simd = 1;
                rw_hs_state_get(&b.s, bu, bv, c[2 * base], c[2 * base + 1]);
            }
            for (int j = 0; j < 4; j++)
                assert_memory_equal(a[j], c[j], n * 2);
            for (size_t i = 0; i < n; i++) {
                assert_int_equal(a[0][i], su[i]);
                assert_int_equal(a[1][i], sv[i]);
                assert_int_equal(a[2][i], rw_sat16(u0[i] + su[i]));
                assert_int_equal(a[3][i], rw_sat16(v0[i] + sv[i]));
            }
        }
        for (int j = 0; j < 4; j++) {
            free(a[j]);
            free(c[j]);
        }
        free(fr), free(su), free(sv), free(u0), free(v0), free(b.mem);
    }
}

/* A switch between the sets between calls on one level (SOR's vector rows
 * are packed: the kept coefficient rows must not be reused across it):
 * Jacobi, HOR and SOR, against one call with the plain C. */
static void test_switch_sets(void **state)
{
    (void)state;
    need_simd();
    int w = 37, h = 23;
    size_t n = (size_t)w * h;
    uint16_t *s0 = malloc(n * 2), *s1 = malloc(n * 2);
    uint32_t seed = 5;
    for (size_t i = 0; i < n; i++) {
        s0[i] = (uint16_t)(lcg(&seed) % 65281);
        s1[i] = (uint16_t)((s0[i] + lcg(&seed) % 3000) % 65281);
    }
    rw_qf_t *xu = malloc(n * 2), *xv = malloc(n * 2), *yu = malloc(n * 2), *yv = malloc(n * 2);
    const double betas[] = {0, 3.0, 0}, omegas[] = {0, 0, 1.9};
    for (int m = 0; m < 3; m++)
        for (int first = 0; first < 2; first++) {
            rw_hs_level lv = {
                .s0 = s0, .s1 = s1, .alpha = 2.0, .beta = betas[m], .omega = omegas[m]};
            sol_box x, y;
            sol_make(&x, w, h);
            sol_make(&y, w, h);
            x.s.simd = first;
            assert_int_equal(rw_hs_set_level(&x.s, &lv), 0);
            rw_hs_iterate(&x.s, 7);
            x.s.simd = !first;
            rw_hs_iterate(&x.s, RW_HS_JPASS + 4);
            y.s.simd = 0;
            assert_int_equal(rw_hs_set_level(&y.s, &lv), 0);
            rw_hs_iterate(&y.s, 7 + RW_HS_JPASS + 4);
            rw_hs_state_get(&x.s, NULL, NULL, xu, xv);
            rw_hs_state_get(&y.s, NULL, NULL, yu, yv);
            assert_memory_equal(xu, yu, n * 2);
            assert_memory_equal(xv, yv, n * 2);
            free(x.mem);
            free(y.mem);
        }
    free(xu), free(xv), free(yu), free(yv), free(s0), free(s1);
}

int main(void)
{
    printf("test_hs_simd: the %s kernel set against the plain C\n", rw_simd_name());
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_smooth),         cmocka_unit_test(test_jacobi_hor),
        cmocka_unit_test(test_tensor_gc_rows), cmocka_unit_test(test_sor),
        cmocka_unit_test(test_state_get),      cmocka_unit_test(test_switch_sets),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
