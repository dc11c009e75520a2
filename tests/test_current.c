/* test_current.c - the mean-current evidence (src/rw_current.c) against its
 * double reference (tests/ref_current.c), and the properties it exists
 * for: the evidence of a weak steady current grows as the square root of
 * the watching time, zero-mean motion stays at chance (the standard error
 * accounts for the correlation time), samples are clipped, the half-valid
 * rule, the shift that follows the camera keeps each cell's history, and
 * the reference along the shore that fusion.relative subtracts. */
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
#include "rw_current.h"
#include "ref_current.h"

static uint64_t rng_state;
static double urand(void)
{
    rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
    return ((rng_state >> 11) + 0.5) / 9007199254740992.0;
}
static double nrand(void)
{
    double a = urand(), b = urand();
    return sqrt(-2 * log(a)) * cos(6.283185307179586 * b);
}

typedef struct {
    void *mem;
    rw_current c;
} cur_t;

static void make(cur_t *t, int w, int h, int cell, int window, int corr, int32_t clip)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_current_layout(&t->c, &a, w, h, cell, window, corr);
    size_t need = a.used;
    t->mem = malloc(need);
    assert_non_null(t->mem);
    rw_arena_init(&a, t->mem, need);
    rw_current_layout(&t->c, &a, w, h, cell, window, corr);
    assert_false(a.failed);
    rw_current_reset(&t->c, clip);
}

/* A synthetic flow field: per cell an AR(1) process (coefficient rho, sd
 * sigma, in px) around a steady offshore current mean_px, plus white noise
 * per pixel; offshore directions a smooth field; valid pixels a fraction. */
typedef struct {
    int w, h, cell;
    double rho, sigma, white, mean_px, pvalid;
    double swell_px, swell_frames; /* a swell's orbital motion along the offshore direction */
    long t;
    double *ar;    /* per cell (of the 0-offset grid), two components */
    double *phase; /* per cell: the swell's phase */
    int16_t *u, *v, *ox, *oy;
    uint8_t *valid;
} field;

static void field_init(field *f, int w, int h, int cell, double rho, double sigma, double white,
                       double mean_px, double pvalid)
{
    memset(f, 0, sizeof *f);
    f->w = w, f->h = h, f->cell = cell;
    f->rho = rho, f->sigma = sigma, f->white = white, f->mean_px = mean_px, f->pvalid = pvalid;
    int cw = (w + cell - 1) / cell, ch = (h + cell - 1) / cell;
    f->ar = calloc((size_t)cw * ch * 2, sizeof(double));
    size_t n = (size_t)w * h;
    f->u = calloc(n, 2);
    f->v = calloc(n, 2);
    f->ox = calloc(n, 2);
    f->oy = calloc(n, 2);
    f->valid = calloc(n, 1);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double a = 0.3 * sin(0.11 * x) + 0.2 * cos(0.07 * y) - 1.2;
            f->ox[(size_t)y * w + x] = (int16_t)lround(16384 * cos(a));
            f->oy[(size_t)y * w + x] = (int16_t)lround(16384 * sin(a));
        }
    for (size_t i = 0; i < (size_t)cw * ch * 2; i++)
        f->ar[i] = sigma * nrand();
    f->phase = calloc((size_t)cw * ch, sizeof(double));
    for (size_t i = 0; i < (size_t)cw * ch; i++)
        f->phase[i] = 6.283185307179586 * urand();
}

static void field_free(field *f)
{
    free(f->ar);
    free(f->phase);
    free(f->u);
    free(f->v);
    free(f->ox);
    free(f->oy);
    free(f->valid);
}

static void field_step(field *f)
{
    int cw = (f->w + f->cell - 1) / f->cell, ch = (f->h + f->cell - 1) / f->cell;
    double q = f->sigma * sqrt(1 - f->rho * f->rho);
    for (int k = 0; k < cw * ch * 2; k++)
        f->ar[k] = f->rho * f->ar[k] + q * nrand();
    for (int y = 0; y < f->h; y++)
        for (int x = 0; x < f->w; x++) {
            size_t i = (size_t)y * f->w + x;
            int k = (y / f->cell) * cw + x / f->cell;
            double ox = f->ox[i] / 16384.0, oy = f->oy[i] / 16384.0;
            double sw =
                f->swell_frames > 0
                    ? f->swell_px * sin(6.283185307179586 * f->t / f->swell_frames + f->phase[k])
                    : 0;
            double fx = (f->mean_px + sw) * ox + f->ar[2 * k] + f->white * nrand();
            double fy = (f->mean_px + sw) * oy + f->ar[2 * k + 1] + f->white * nrand();
            f->u[i] = (int16_t)lround(fx * 1024);
            f->v[i] = (int16_t)lround(fy * 1024);
            f->valid[i] = urand() < f->pvalid;
        }
    f->t++;
}

/* The fixed-point statistics agree with the double reference: the mean
 * within the cell mean's rounding (0.5/1024 px) and the decay's floor, the
 * weights within 1 %, and, for at least 90 % of the cells, the time scale
 * within 1 % (the reference integrates the same kernel more finely; a cell
 * whose record is short moves the kernel's end with its weight) and there
 * the evidence within 1 % (plus 0.01 absolute). */
static void check_against_ref(int w, int h, int cell, int window, int corr, int frames, double rho,
                              double mean_px, uint64_t seed)
{
    rng_state = seed;
    cur_t t;
    make(&t, w, h, cell, window, corr, 2048);
    ref_current r;
    assert_int_equal(ref_current_init(&r, w, h, cell, window, corr, 2048), 0);
    field f;
    field_init(&f, w, h, cell, rho, 0.2, 0.05, mean_px, 0.8);
    for (int i = 0; i < frames; i++) {
        field_step(&f);
        rw_current_add(&t.c, f.u, f.v, f.ox, f.oy, f.valid);
        ref_current_add(&r, f.u, f.v, f.ox, f.oy, f.valid);
    }
    int checked = 0, other_cut = 0;
    double worst_m = 0, worst_z = 0, worst_tau = 0;
    for (int k = 0; k < t.c.cw * t.c.ch; k++) {
        rw_current_cell st;
        double ref[10];
        rw_current_stats(&t.c, k, 0.01, 0.05, 4, &st);
        ref_current_stats(&r, k, 0.01, 0.05, 4, ref);
        assert_true((st.weight > 0) == (ref[0] > 0));
        if (st.weight <= 0)
            continue;
        checked++;
        double dm = fabs(st.mean_w - ref[2]), dz = fabs(st.z - ref[9]), dt = fabs(st.tau - ref[6]);
        worst_m = dm > worst_m ? dm : worst_m;
        if (dm > 1.0 / 1024 + 1e-9)
            fail_msg("cell %d: mean %.6f vs %.6f", k, st.mean_w, ref[2]);
        if (fabs(st.weight - ref[0]) > 0.01 * ref[0] + 1)
            fail_msg("cell %d: weight %.3f vs %.3f", k, st.weight, ref[0]);
        if (fabs(st.sd - ref[5]) > 0.01 * ref[5] + 1e-4)
            fail_msg("cell %d: sd %.5f vs %.5f", k, st.sd, ref[5]);
        if (dt > 0.01 * ref[6] + 0.01) {
            other_cut++;
            continue;
        }
        if (dz > 0.01 * fabs(ref[9]) + 0.01)
            fail_msg("cell %d: z %.4f vs %.4f", k, st.z, ref[9]);
        worst_z = dz > worst_z ? dz : worst_z;
        worst_tau = dt > worst_tau ? dt : worst_tau;
    }
    printf(
        "  %dx%d cell %d window %d: %d cells (%d with another time scale), worst |dmean| %.2g px, "
        "|dz| %.3g, |dtau| %.3g\n",
        w, h, cell, window, checked, other_cut, worst_m, worst_z, worst_tau);
    assert_true(checked > 0);
    assert_true(other_cut * 10 <= checked);
    field_free(&f);
    ref_current_free(&r);
    free(t.mem);
}

static void test_matches_reference(void **state)
{
    (void)state;
    check_against_ref(37, 23, 4, 0, 16, 400, 0.8, 0.03, 1);
    check_against_ref(40, 24, 3, 64, 32, 500, 0.95, -0.02, 2);
    check_against_ref(17, 9, 1, 128, 8, 300, 0.0, 0.05, 3);
}

/* Over the cells with statistics (min_weight 4, m_min 0): the evidence's
 * mean, standard deviation and share above 3. */
static void cells_z(const rw_current *c, double *mean, double *sd, double *above3)
{
    double s = 0, s2 = 0, n = 0, n3 = 0;
    for (int k = 0; k < c->cw * c->ch; k++) {
        rw_current_cell st;
        rw_current_stats(c, k, 0, 0, 4, &st);
        if (st.weight <= 0)
            continue;
        s += st.z;
        s2 += st.z * st.z;
        n++;
        n3 += st.z > 3;
    }
    *mean = s / n;
    *sd = sqrt(s2 / n - *mean * *mean);
    *above3 = n3 / n;
}

/* A weak steady current (0.03 px per frame, a seventh of the noise) under
 * correlated noise: the evidence grows as sqrt(time) (four times the
 * frames, twice the evidence within 25 %); zero-mean motion of the same
 * kind stays at chance: z has mean ~0 and standard deviation ~1 over the
 * cells (the standard error accounts for the correlation), so z > 3 is
 * rare, and it does not grow. */
/* The statistics of long records (thousands of frames through the
 * estimator) take minutes under an emulator; with RW_TEST_QUICK set
 * (make cross-test, under qemu) they are skipped there and run natively in
 * make unit and unit-san. The fixed-point kernel itself is checked against
 * its reference on every target (test_matches_reference). */
static int long_records_skipped(void)
{
    if (!getenv("RW_TEST_QUICK"))
        return 0;
    print_message("  skipped with RW_TEST_QUICK (long records; run natively by make unit)\n");
    return 1;
}

static void test_evidence_grows_only_with_a_current(void **state)
{
    (void)state;
    if (long_records_skipped())
        skip();
    int w = 96, h = 64, cell = 4;
    for (int withc = 0; withc < 2; withc++) {
        rng_state = 77 + withc;
        cur_t t;
        make(&t, w, h, cell, 0, 64, 32767);
        field f;
        field_init(&f, w, h, cell, 0.9, 0.2, 0.05, withc ? 0.03 : 0.0, 0.9);
        double zm[2] = {0}, zsd[2] = {0}, frac3[2] = {0};
        int frames[2] = {1000, 4000}, done = 0;
        for (int p = 0; p < 2; p++) {
            for (; done < frames[p]; done++) {
                field_step(&f);
                rw_current_add(&t.c, f.u, f.v, f.ox, f.oy, f.valid);
            }
            cells_z(&t.c, &zm[p], &zsd[p], &frac3[p]);
        }
        printf("  %s: mean z %.3f -> %.3f, sd %.3f -> %.3f, z > 3 in %.2f%% -> %.2f%% of cells\n",
               withc ? "steady 0.03 px/frame" : "zero mean", zm[0], zm[1], zsd[0], zsd[1],
               100 * frac3[0], 100 * frac3[1]);
        if (withc) {
            double ratio = zm[1] / zm[0];
            assert_true(zm[0] > 1.0);
            assert_true(ratio > 1.5 && ratio < 2.5);
        } else {
            for (int p = 0; p < 2; p++) {
                assert_true(fabs(zm[p]) < 0.3);
                assert_true(zsd[p] > 0.7 && zsd[p] < 1.4);
                assert_true(frac3[p] < 0.01);
            }
        }
        field_free(&f);
        free(t.mem);
    }
}

/* Under a swell: the cross-shore orbital motion of a 9.5 s swell (285
 * frames at 30 frames/s, 0.5 px, a random phase per cell) dominates each
 * cell's samples, as it does over a real surf zone, with a weak steady
 * current (0.04 px/frame) and a little correlated noise; 60 s of frames.
 * The correlation swings negative after half a period, and the mean of
 * whole periods has none of the swell in it. A kernel out to 20 s (600
 * frames, a quarter of the record: 450) sees the swing and, with the
 * Parzen weights, gives the current evidence four times what a kernel of
 * 2 s gives (which takes the first half-period for a lasting correlation);
 * with no current the long kernel's evidence stays at chance (z > 3 in
 * under 1 % of cells). */
static void test_swell(void **state)
{
    (void)state;
    if (long_records_skipped())
        skip();
    int w = 96, h = 64, cell = 4, corrs[2] = {64, 600};
    double zm[2][2] = {{0}}, frac3[2][2] = {{0}};
    for (int withc = 0; withc < 2; withc++)
        for (int c = 0; c < 2; c++) {
            rng_state = 91 + withc;
            cur_t t;
            make(&t, w, h, cell, 0, corrs[c], 32767);
            field f;
            field_init(&f, w, h, cell, 0.5, 0.05, 0.05, withc ? 0.04 : 0.0, 0.9);
            f.swell_px = 0.5;
            f.swell_frames = 285;
            for (int i = 0; i < 1800; i++) {
                field_step(&f);
                rw_current_add(&t.c, f.u, f.v, f.ox, f.oy, f.valid);
            }
            double sd;
            cells_z(&t.c, &zm[withc][c], &sd, &frac3[withc][c]);
            printf("  swell, %s, kernel %d frames: mean z %.2f, z > 3 in %.2f%% of cells\n",
                   withc ? "current 0.04 px/frame" : "no current", corrs[c], zm[withc][c],
                   100 * frac3[withc][c]);
            field_free(&f);
            free(t.mem);
        }
    assert_true(fabs(zm[0][1]) < 0.5);
    assert_true(frac3[0][1] < 0.01);
    assert_true(zm[1][1] > 3.5 * zm[1][0]); /* measured: 2.92 against 0.72 */
    assert_true(zm[1][1] > 2.6);
}

/* White noise has a time scale of half a frame and as many effective
 * samples as frames; AR(1) noise with coefficient rho has 2 tau = (1 + rho)
 * / (1 - rho) frames (19 for 0.9), measured within 20 %. */
static void test_time_scale(void **state)
{
    (void)state;
    if (long_records_skipped())
        skip();
    double rhos[] = {0.0, 0.9};
    for (int r = 0; r < 2; r++) {
        rng_state = 5 + r;
        cur_t t;
        make(&t, 64, 64, 8, 0, 128, 32767);
        field f;
        field_init(&f, 64, 64, 8, rhos[r], 0.3, 0.0, 0.0, 1.0);
        for (int i = 0; i < 3000; i++) {
            field_step(&f);
            rw_current_add(&t.c, f.u, f.v, f.ox, f.oy, f.valid);
        }
        double want = (1 + rhos[r]) / (1 - rhos[r]) / 2, s = 0;
        int n = 0;
        for (int k = 0; k < t.c.cw * t.c.ch; k++) {
            rw_current_cell st;
            rw_current_stats(&t.c, k, 0, 0, 1, &st);
            if (st.weight <= 0)
                continue;
            s += st.tau;
            n++;
        }
        printf("  rho %.1f: mean tau %.2f frames (want %.2f)\n", rhos[r], s / n, want);
        assert_true(fabs(s / n - want) < 0.2 * want + 0.1);
        field_free(&f);
        free(t.mem);
    }
}

/* One sample far out of range moves the mean by at most clip / frames. */
static void test_clip(void **state)
{
    (void)state;
    int w = 8, h = 8;
    cur_t t;
    make(&t, w, h, 8, 0, 1, 100);
    int16_t u[64], v[64], ox[64], oy[64];
    uint8_t valid[64];
    for (int i = 0; i < 64; i++) {
        u[i] = 0, v[i] = 0, ox[i] = 16384, oy[i] = 0, valid[i] = 1;
    }
    for (int f = 0; f < 99; f++)
        rw_current_add(&t.c, u, v, ox, oy, valid);
    for (int i = 0; i < 64; i++)
        u[i] = 30000;
    rw_current_add(&t.c, u, v, ox, oy, valid);
    rw_current_cell st;
    rw_current_stats(&t.c, 0, 0, 0, 1, &st);
    assert_true(fabs(st.mean_w - 1.0 / 1024) < 1e-9); /* 100 / 100 frames */
    assert_true(fabs(st.weight - 100) < 1e-9);
    free(t.mem);
}

/* A cell gives a sample only when at least half of its pixels inside the
 * frame are valid. */
static void test_half_valid(void **state)
{
    (void)state;
    cur_t t;
    make(&t, 6, 4, 4, 0, 1, 0); /* cells: 4x4 and, at the edge, 2x4 */
    int16_t u[24], v[24], ox[24], oy[24];
    uint8_t valid[24];
    for (int i = 0; i < 24; i++)
        u[i] = 512, v[i] = 0, ox[i] = 16384, oy[i] = 0;
    memset(valid, 0, sizeof valid);
    for (int y = 0; y < 4; y++) /* 7 of the first cell's 16; 4 of the edge cell's 8 */
        for (int x = 0; x < 6; x++)
            valid[y * 6 + x] = (x < 4 && y * 4 + x < 7) || (x >= 4 && y < 2);
    rw_current_add(&t.c, u, v, ox, oy, valid);
    rw_current_cell a, b;
    rw_current_stats(&t.c, 0, 0, 0, 0, &a);
    rw_current_stats(&t.c, 1, 0, 0, 0, &b);
    assert_true(a.weight == 0);
    assert_true(b.weight == 1);
    assert_true(fabs(b.mean_w - 0.5) < 1e-9);
    free(t.mem);
}

/* After a shift by (sx, sy) pixel (x, y) has the statistics pixel (x + sx,
 * y + sy) had, for shifts that are and are not multiples of the cell. */
static void test_shift_keeps_history(void **state)
{
    (void)state;
    int w = 48, h = 32, cell = 4;
    int shifts[][2] = {{5, -3}, {-8, 4}, {13, 9}, {-1, -1}};
    for (int s = 0; s < 4; s++) {
        rng_state = 99 + s;
        cur_t t;
        make(&t, w, h, cell, 64, 16, 0);
        field f;
        field_init(&f, w, h, cell, 0.5, 0.2, 0.05, 0.03, 1.0);
        for (int i = 0; i < 60; i++) {
            field_step(&f);
            rw_current_add(&t.c, f.u, f.v, f.ox, f.oy, f.valid);
        }
        int sx = shifts[s][0], sy = shifts[s][1];
        double *before = malloc(sizeof(double) * w * h);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                rw_current_cell st;
                rw_current_stats(&t.c, rw_current_cell_index(&t.c, x, y), 0, 0, 1, &st);
                before[y * w + x] = st.weight > 0 ? st.z : NAN;
            }
        rw_current_shift(&t.c, sx, sy);
        int same = 0;
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                int xs = x + sx, ys = y + sy;
                if (xs < 0 || ys < 0 || xs >= w || ys >= h)
                    continue;
                rw_current_cell st;
                rw_current_stats(&t.c, rw_current_cell_index(&t.c, x, y), 0, 0, 1, &st);
                double b = before[ys * w + xs];
                if (isnan(b))
                    assert_true(st.weight == 0);
                else
                    assert_true(st.weight > 0 && st.z == b);
                same++;
            }
        assert_true(same > w * h / 3);
        /* and the accumulation carries on in the shifted cells */
        field_step(&f);
        rw_current_add(&t.c, f.u, f.v, f.ox, f.oy, f.valid);
        free(before);
        field_free(&f);
        free(t.mem);
    }
}

/* The reference along the shore (fusion.relative): a shore along x, so a
 * cell's sides are the cells left and right of it in its row, from ex + 1
 * to reach cells away. The larger side's mean and mean standard error;
 * glare cells left out, a side mostly under glare no reference; a side a
 * quarter present still one, one cut shorter by the frame's edge not; no
 * geometry, no reference; and the excess: a uniform onshore bias (what
 * wind chop gives) cancels, a narrow offshore jet keeps its own current. */
static void test_reference(void **state)
{
    (void)state;
    cur_t t;
    make(&t, 160, 16, 4, 0, 16, 32767);
    rw_current *c = &t.c;
    size_t nc = (size_t)c->cw * c->ch;
    rw_q14_t *tx = calloc(nc, sizeof *tx), *ty = calloc(nc, sizeof *ty);
    uint8_t *ex = calloc(nc, 1), *reach = calloc(nc, 1), *glare = calloc(nc, 1);
    rw_current_cell *st = calloc(nc, sizeof *st);
    assert_true(tx && ty && ex && reach && glare && st);
    for (size_t k = 0; k < nc; k++) {
        tx[k] = 16384;
        ex[k] = 2;
        reach[k] = 6;
    }
    double ref, se;
    /* before rw_current_set_shore: no geometry */
    assert_int_equal(rw_current_reference(c, st, NULL, 2 * c->cw + 20, &ref, &se), 0);
    rw_current_set_shore(c, tx, ty, ex, reach);
    int row = 2 * c->cw, k0 = row + 20;
    for (int x = 0; x < c->cw; x++) {
        rw_current_cell *q = &st[row + x];
        q->weight = 100;
        q->mean_w = x < 20 ? 0.10 : -0.20; /* left of cell 20: 0.1, right: -0.2 */
        q->se = x < 20 ? 0.02 + 0.001 * x : 0.05;
    }
    assert_int_equal(rw_current_reference(c, st, NULL, k0, &ref, &se), 1);
    assert_true(fabs(ref - 0.10) < 1e-12);
    /* the left side: cells 14 .. 17, se 0.034 .. 0.037, their mean */
    assert_true(fabs(se - 0.0355) < 1e-12);
    /* a cell without statistics on the left is skipped */
    st[row + 17].weight = 0;
    assert_int_equal(rw_current_reference(c, st, NULL, k0, &ref, &se), 1);
    assert_true(fabs(se - 0.035) < 1e-12);
    st[row + 17].weight = 100;
    /* glare: one of four left out; three of four: no reference */
    st[row + 14].mean_w = 5;
    glare[row + 14] = 1;
    assert_int_equal(rw_current_reference(c, st, glare, k0, &ref, &se), 1);
    assert_true(fabs(ref - 0.10) < 1e-12);
    glare[row + 15] = glare[row + 16] = 1;
    assert_int_equal(rw_current_reference(c, st, glare, k0, &ref, &se), 0);
    memset(glare, 0, nc);
    st[row + 14].mean_w = 0.10;
    /* the frame's edge: cell 3 has cells 0 .. 0 on its left (1 of 4: a
     * reference), cell 2 none */
    assert_int_equal(rw_current_reference(c, st, NULL, row + 3, &ref, &se), 1);
    assert_int_equal(rw_current_reference(c, st, NULL, row + 2, &ref, &se), 0);
    /* the cell's own geometry missing */
    tx[k0] = 0;
    rw_current_set_shore(c, tx, ty, ex, reach);
    assert_int_equal(rw_current_reference(c, st, NULL, k0, &ref, &se), 0);
    tx[k0] = 16384;
    rw_current_set_shore(c, tx, ty, ex, reach);
    /* the excess: the whole row runs onshore at -0.4 (chop), a jet of two
     * cells at -0.4 + 0.3; absolute evidence below zero, relative well
     * above the minimum of 0.1 */
    for (int x = 0; x < c->cw; x++) {
        st[row + x].mean_w = x == 20 || x == 21 ? -0.1 : -0.4;
        st[row + x].se = 0.03;
        st[row + x].z = (st[row + x].mean_w - 0.1) / 0.03;
    }
    rw_current_cell jet = st[k0];
    assert_true(jet.z < 0);
    assert_int_equal(rw_current_reference(c, st, NULL, k0, &ref, &se), 1);
    rw_current_excess(&jet, ref, se, 0.1, 0.07);
    assert_true(fabs(jet.mean_w - 0.3) < 1e-12);
    assert_true(fabs(jet.se - 0.03 * sqrt(2)) < 1e-12);
    /* the test's null: a current of m_min, so the scale error of 0.1 */
    double z = (0.3 - 0.1) / sqrt(2 * 0.03 * 0.03 + 0.007 * 0.007);
    assert_true(fabs(jet.z - z) < 1e-9);
    assert_true(fabs(jet.sigma - sqrt(2 * 0.03 * 0.03 + 0.021 * 0.021)) < 1e-12);
    /* a cell of the uniform water: no excess, evidence below zero */
    rw_current_cell flat = st[row + 30];
    assert_int_equal(rw_current_reference(c, st, NULL, row + 30, &ref, &se), 1);
    rw_current_excess(&flat, ref, se, 0.1, 0.07);
    assert_true(fabs(flat.mean_w) < 1e-12 && flat.z < -2);
    free(tx);
    free(ty);
    free(ex);
    free(reach);
    free(glare);
    free(st);
    free(t.mem);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_matches_reference),
        cmocka_unit_test(test_evidence_grows_only_with_a_current),
        cmocka_unit_test(test_swell),
        cmocka_unit_test(test_time_scale),
        cmocka_unit_test(test_clip),
        cmocka_unit_test(test_half_valid),
        cmocka_unit_test(test_shift_keeps_history),
        cmocka_unit_test(test_reference),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
