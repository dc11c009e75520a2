/* test_bands.c - the core's row bands (rw_runner.h) give the same bits as
 * the serial stages: the band split, the Horn-Schunck solver (coefficient
 * rows, SOR passes on band copies, the streaming and the two-frame
 * presets) and the whole pipeline, for several band counts, with a runner
 * that runs the bands in reverse order (no threads: the platform's pool is
 * tested in test_pool.c). */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rw_arena.h"
#include "rw_error.h"
#include "rw_flow.h"
#include "rw_hs.h"
#include "rw_pipeline.h"
#include "rw_runner.h"
#include "rw_simd.h"

/* A runner that runs band nb - 1 first and band 0 last, counting runs. */
static int reverse_runs;
static void run_reverse(void *ctx, int nb, rw_band_fn *band, void *arg)
{
    (void)ctx;
    reverse_runs++;
    for (int b = nb - 1; b >= 0; b--)
        band(arg, b, nb);
}
static const rw_runner reverse = {run_reverse, NULL, 2};

static void test_band_split_covers_every_row_once(void **state)
{
    (void)state;
    for (int h = 1; h <= 60; h++)
        for (int nb = 1; nb <= 12; nb++) {
            assert_int_equal(rw_band_lo(h, 0, nb), 0);
            assert_int_equal(rw_band_lo(h, nb, nb), h);
            for (int b = 0; b < nb; b++)
                assert_true(rw_band_lo(h, b, nb) <= rw_band_lo(h, b + 1, nb));
        }
    /* the serial runner: every band once, in order */
    rw_runner r;
    rw_runner_serial(&r);
    assert_int_equal(r.threads, 1);
}

static int order[16], norder;
static void record(void *arg, int b, int nb)
{
    (void)arg;
    (void)nb;
    order[norder++] = b;
}

static void test_serial_runner_order(void **state)
{
    (void)state;
    rw_runner r;
    rw_runner_serial(&r);
    norder = 0;
    rw_run_bands(&r, 5, record, NULL);
    assert_int_equal(norder, 5);
    for (int b = 0; b < 5; b++)
        assert_int_equal(order[b], b);
    norder = 0;
    rw_run_bands(NULL, 3, record, NULL); /* no runner: serial */
    assert_int_equal(norder, 3);
    for (int b = 0; b < 3; b++)
        assert_int_equal(order[b], b);
}

/* ---- the flow ---------------------------------------------------------- */

static double tex(double x, double y)
{
    return 22 * sin(x * 0.41 + 0.7 * sin(y * 0.13)) * cos(y * 0.37) + 14 * sin(x * 0.11 - y * 0.09);
}

static void frame_at(uint8_t *g, int w, int h, double dx, double dy)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double s = x < w / 2 ? 1 : -0.5;
            double v = 120 + tex(x + s * dx, y + dy) + 10 * sin(0.05 * x * y);
            g[(size_t)y * w + x] = (uint8_t)(v < 0 ? 0 : (v > 255 ? 255 : lround(v)));
        }
}

typedef struct {
    rw_flow f;
    void *mem;
} flow_box;

static void flow_make(flow_box *b, int w, int h, int levels, int nbands)
{
    rw_arena a;
    rw_arena_measure(&a);
    rw_flow_layout(&b->f, &a, w, h, levels, 2);
    rw_flow_bands(&b->f, &a, nbands);
    b->mem = malloc(a.used);
    rw_arena_init(&a, b->mem, a.used);
    rw_flow_layout(&b->f, &a, w, h, levels, 2);
    rw_flow_bands(&b->f, &a, nbands);
    assert_false(a.failed);
    b->f.sol.runner = &reverse;
    rw_flow_reset(&b->f);
}

/* Three frame pairs of streaming flow (warm start) and the two-frame
 * preset, banded and serial, simd as given: the same u, v and confidence. */
static void flow_compare(int w, int h, int nbands, int simd, int pair)
{
    flow_box s, b;
    rw_flow_params p;
    if (pair) {
        rw_flow_params_pair(&p, RW_FM_HS); /* levels, warps, SOR, robust, gradient constancy */
    } else {
        rw_flow_params_default(&p);
        p.omega = 1.9;     /* the streaming default: SOR */
        p.iterations = 40; /* a pass of RW_HS_TMAX - 1 and one of 9 */
    }
    flow_make(&s, w, h, p.levels, 1);
    flow_make(&b, w, h, p.levels, nbands);
    s.f.simd = b.f.simd = simd;
    uint8_t *g0 = malloc((size_t)w * h), *g1 = malloc((size_t)w * h);
    size_t n = (size_t)w * h;
    for (int k = 0; k < (pair ? 1 : 3); k++) {
        frame_at(g0, w, h, 0.7 * k, 0.3 * k);
        frame_at(g1, w, h, 0.7 * (k + 1), 0.3 * (k + 1));
        int before = reverse_runs;
        assert_int_equal(rw_flow_pair(&s.f, g0, g1, &p), RW_OK);
        assert_int_equal(rw_flow_pair(&b.f, g0, g1, &p), RW_OK);
        if (h >= nbands && nbands > 1)
            assert_true(reverse_runs > before); /* the bands ran */
        assert_memory_equal(s.f.u, b.f.u, n * sizeof *s.f.u);
        assert_memory_equal(s.f.v, b.f.v, n * sizeof *s.f.v);
        assert_memory_equal(s.f.conf, b.f.conf, n);
    }
    free(g0);
    free(g1);
    free(s.mem);
    free(b.mem);
}

static void test_flow_bands_same_bits(void **state)
{
    (void)state;
    const int sizes[][2] = {{64, 40}, {37, 23}, {15, 9}, {96, 130}};
    const int nbs[] = {2, 3, 7};
    for (int simd = 0; simd <= rw_simd_have_avx2(); simd++)
        for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++)
            for (size_t j = 0; j < sizeof nbs / sizeof nbs[0]; j++) {
                flow_compare(sizes[i][0], sizes[i][1], nbs[j], simd, 0);
                flow_compare(sizes[i][0], sizes[i][1], nbs[j], simd, 1);
            }
}

/* Jacobi (omega 0) and HOR-HS (damped Jacobi, radius 2) in bands. */
static void test_jacobi_bands_same_bits(void **state)
{
    (void)state;
    const int sizes[][2] = {{50, 33}, {41, 90}, {20, 7}};
    for (int simd = 0; simd <= rw_simd_have_avx2(); simd++)
        for (int hor = 0; hor < 2; hor++)
            for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
                int w = sizes[i][0], h = sizes[i][1];
                flow_box s, b;
                rw_flow_params p;
                rw_flow_params_default(&p);
                p.omega = 0;
                p.iterations = 40; /* Jacobi passes of 15, 15, 10; HOR of 32, 8 */
                if (hor) {
                    p.method = RW_FM_HOR_HS;
                    p.beta = 8;
                }
                flow_make(&s, w, h, 1, 1);
                flow_make(&b, w, h, 1, 4);
                s.f.simd = b.f.simd = simd;
                uint8_t *g0 = malloc((size_t)w * h), *g1 = malloc((size_t)w * h);
                for (int k = 0; k < 2; k++) { /* a warm start too */
                    frame_at(g0, w, h, 0.5 * k, 0);
                    frame_at(g1, w, h, 0.8 + 0.5 * k, -0.4);
                    assert_int_equal(rw_flow_pair(&s.f, g0, g1, &p), RW_OK);
                    assert_int_equal(rw_flow_pair(&b.f, g0, g1, &p), RW_OK);
                    assert_memory_equal(s.f.u, b.f.u, (size_t)w * h * sizeof *s.f.u);
                    assert_memory_equal(s.f.v, b.f.v, (size_t)w * h * sizeof *s.f.v);
                }
                free(g0);
                free(g1);
                free(s.mem);
                free(b.mem);
            }
}

/* ---- the pipeline ------------------------------------------------------ */

typedef struct {
    rw_pipeline *p;
    void *mem;
} pipe_box;

static void pipe_make(pipe_box *b, const rw_config *c, int W, int H)
{
    size_t need = rw_pipeline_need(c, W, H, 10);
    b->mem = malloc(need);
    assert_int_equal(rw_pipeline_init(&b->p, b->mem, need, c, W, H, 10), RW_OK);
}

static void scene(uint8_t *Y, uint8_t *U, uint8_t *V, int w, int h, int k)
{
    int shore = h * 3 / 4;
    for (int j = 0; j < h; j++)
        for (int i = 0; i < w; i++) {
            double v = j >= shore
                           ? 180 + 0.3 * tex(i, j)
                           : 100 + tex(i, j + ((i > w / 3 && i < 2 * w / 3) ? 0.4 : -0.4) * k);
            Y[j * w + i] = (uint8_t)lround(v);
        }
    for (int j = 0; j < h / 2; j++)
        for (int i = 0; i < w / 2; i++) {
            int sea = 2 * j < shore;
            U[j * (w / 2) + i] = (uint8_t)(sea ? 160 : 110);
            V[j * (w / 2) + i] = (uint8_t)(sea ? 100 : 140);
        }
}

/* The pipeline with threads = 1 and with nb bands (reverse runner): every
 * frame's planes and counts, and the likelihood and regions at the end. */
static void pipe_compare(int W, int H, int nb, int fmode)
{
    rw_config c;
    rw_config_defaults(&c);
    c.fusion_mode = fmode;
    c.threads = 1;
    pipe_box s, b;
    pipe_make(&s, &c, W, H);
    c.threads = nb;
    pipe_make(&b, &c, W, H);
    rw_pipeline_set_runner(b.p, &reverse);
    assert_int_equal(b.p->nbands, nb < b.p->h ? nb : b.p->h);
    uint8_t *Y = malloc((size_t)W * H), *U = malloc((size_t)W * H / 4),
            *V = malloc((size_t)W * H / 4);
    rw_frame f = {RW_PIX_YUV420, W, H, {Y, U, V}, {W, W / 2, W / 2}, 0};
    size_t n = (size_t)s.p->w * s.p->h;
    for (int k = 0; k < 16; k++) {
        scene(Y, U, V, W, H, k);
        assert_int_equal(rw_pipeline_push(s.p, &f), RW_OK);
        assert_int_equal(rw_pipeline_push(b.p, &f), RW_OK);
        assert_memory_equal(s.p->conv.hue2, b.p->conv.hue2, n);
        assert_memory_equal(s.p->conv.sat, b.p->conv.sat, n);
        assert_memory_equal(s.p->conv.val, b.p->conv.val, n);
        assert_memory_equal(s.p->conv.gray, b.p->conv.gray, n);
        assert_true(s.p->cfg.texture_px > 0); /* the default: the texture frame is banded too */
        assert_memory_equal(s.p->tex.out, b.p->tex.out, n);
        assert_true(s.p->tex.gain == b.p->tex.gain);
        assert_memory_equal(s.p->mask.score, b.p->mask.score, n * sizeof *s.p->mask.score);
        assert_memory_equal(s.p->mask.valid, b.p->mask.valid, n);
        assert_int_equal(s.p->mask.n_sea, b.p->mask.n_sea);
        assert_int_equal(s.p->mask.n_foam, b.p->mask.n_foam);
        assert_int_equal(s.p->mask.n_valid, b.p->mask.n_valid);
        assert_memory_equal(s.p->flow.u, b.p->flow.u, n * sizeof *s.p->flow.u);
        assert_memory_equal(s.p->flow.v, b.p->flow.v, n * sizeof *s.p->flow.v);
        assert_memory_equal(s.p->flow.conf, b.p->flow.conf, n);
        if (fmode == RW_FUSION_CURRENT && s.p->cur.frames > 0) { /* the cells' sums, statistics */
            size_t nc = (size_t)s.p->cur.cw * s.p->cur.ch;
            assert_memory_equal(s.p->cur.n, b.p->cur.n, nc * sizeof *s.p->cur.n);
            assert_memory_equal(s.p->cur.sw, b.p->cur.sw, nc * sizeof *s.p->cur.sw);
            assert_memory_equal(s.p->cur.sww, b.p->cur.sww, nc * sizeof *s.p->cur.sww);
            assert_memory_equal(s.p->cur.raw, b.p->cur.raw, nc * sizeof *s.p->cur.raw);
            assert_int_equal(s.p->cur.frames, b.p->cur.frames);
            assert_int_equal(s.p->cur.ring_pos, b.p->cur.ring_pos);
        }
    }
    assert_true(s.p->mask.n_sea > 0);
    assert_int_equal(rw_pipeline_finish(s.p), RW_OK);
    assert_int_equal(rw_pipeline_finish(b.p), RW_OK);
    assert_memory_equal(s.p->lik, b.p->lik, n);
    rw_pipeline_timex_gap(s.p); /* as timex.png is drawn: the shore's direction, the gap */
    rw_pipeline_timex_gap(b.p);
    assert_memory_equal(s.p->gap, b.p->gap, n * sizeof *s.p->gap);
    assert_memory_equal(s.p->shore_tx, b.p->shore_tx, n * sizeof *s.p->shore_tx);
    assert_memory_equal(s.p->timex.frac, b.p->timex.frac, n * sizeof *s.p->timex.frac);
    assert_int_equal(s.p->regions.n, b.p->regions.n);
    free(Y);
    free(U);
    free(V);
    free(s.mem);
    free(b.mem);
}

static void test_pipeline_bands_same_bits(void **state)
{
    (void)state;
    pipe_compare(160, 96, 2, RW_FUSION_CURRENT);
    pipe_compare(160, 96, 3, RW_FUSION_SHARE);
    pipe_compare(120, 70, 7, RW_FUSION_CURRENT);
    pipe_compare(64, 16, 64, RW_FUSION_CURRENT); /* more bands than rows */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_band_split_covers_every_row_once),
        cmocka_unit_test(test_serial_runner_order),
        cmocka_unit_test(test_flow_bands_same_bits),
        cmocka_unit_test(test_jacobi_bands_same_bits),
        cmocka_unit_test(test_pipeline_bands_same_bits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
