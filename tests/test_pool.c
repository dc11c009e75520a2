/* test_pool.c - the worker pool (platform/rw_pool.h): every band of a run
 * exactly once for any band and thread count, the run returns only when
 * the last band is done (the barrier), the work is shared among threads,
 * and the pipeline on the pool gives the serial pipeline's bits. */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rw_error.h"
#include "rw_pipeline.h"
#include "rw_pool.h"

static void test_thread_counts(void **state)
{
    (void)state;
    assert_true(rw_pool_threads_for(0) >= 1);
    assert_true(rw_pool_threads_for(-3) >= 1);
    assert_int_equal(rw_pool_threads_for(3), 3);
    assert_int_equal(rw_pool_threads_for(1000), RW_MAX_BANDS);
    rw_pool *p;
    char err[128];
    assert_int_equal(rw_pool_start(&p, 0, err, sizeof err), RW_EINVAL);
    assert_null(p);
    assert_non_null(strstr(err, "threads"));
    assert_int_equal(rw_pool_start(&p, RW_MAX_BANDS + 1, err, sizeof err), RW_EINVAL);
    rw_pool_stop(NULL);
    rw_runner r;
    rw_pool_runner(NULL, &r);
    assert_int_equal(r.threads, 1);
}

typedef struct {
    atomic_int count[RW_MAX_BANDS];
    atomic_int nb_seen;
    int nb;
} tally;

static void count_band(void *arg, int b, int nb)
{
    tally *t = arg;
    if (nb != t->nb)
        atomic_fetch_add(&t->nb_seen, 1);
    atomic_fetch_add(&t->count[b], 1);
}

static void test_every_band_once(void **state)
{
    (void)state;
    const int threads[] = {1, 2, 3, 4, 7};
    const int nbs[] = {1, 2, 3, 5, 8, 13, RW_MAX_BANDS};
    for (size_t i = 0; i < sizeof threads / sizeof threads[0]; i++) {
        rw_pool *p;
        char err[128];
        assert_int_equal(rw_pool_start(&p, threads[i], err, sizeof err), RW_OK);
        assert_int_equal(rw_pool_size(p), threads[i]);
        rw_runner r;
        rw_pool_runner(p, &r);
        assert_int_equal(r.threads, threads[i]);
        for (size_t j = 0; j < sizeof nbs / sizeof nbs[0]; j++)
            for (int run = 0; run < 30; run++) {
                static tally t;
                memset(&t, 0, sizeof t);
                t.nb = nbs[j];
                rw_run_bands(&r, nbs[j], count_band, &t);
                for (int b = 0; b < RW_MAX_BANDS; b++)
                    assert_int_equal(atomic_load(&t.count[b]), b < nbs[j] ? 1 : 0);
                assert_int_equal(atomic_load(&t.nb_seen), 0);
            }
        rw_pool_stop(p);
    }
}

/* Slow bands: when the run returns every one has finished, and with two
 * threads both took bands. */
typedef struct {
    atomic_int done[8];
    pthread_t who[8];
} slow;

static void slow_band(void *arg, int b, int nb)
{
    (void)nb;
    slow *s = arg;
    struct timespec ts = {0, 20 * 1000 * 1000};
    nanosleep(&ts, NULL);
    s->who[b] = pthread_self();
    atomic_store(&s->done[b], 1);
}

static void test_barrier_and_sharing(void **state)
{
    (void)state;
    rw_pool *p;
    char err[128];
    assert_int_equal(rw_pool_start(&p, 2, err, sizeof err), RW_OK);
    rw_runner r;
    rw_pool_runner(p, &r);
    int shared = 0;
    for (int run = 0; run < 5; run++) {
        slow s;
        memset(&s, 0, sizeof s);
        rw_run_bands(&r, 8, slow_band, &s);
        for (int b = 0; b < 8; b++)
            assert_int_equal(atomic_load(&s.done[b]), 1);
        for (int b = 1; b < 8; b++)
            shared |= !pthread_equal(s.who[b], s.who[0]);
    }
    assert_true(shared); /* 8 bands of 20 ms: the worker took some */
    rw_pool_stop(p);
}

static double tex(double x, double y)
{
    return 22 * sin(x * 0.41 + 0.7 * sin(y * 0.13)) * cos(y * 0.37) + 14 * sin(x * 0.11 - y * 0.09);
}

/* The pipeline on a pool of 4 threads against the serial one: the flow,
 * masks and counts of every frame, and the likelihood at the end. */
static void test_pipeline_on_pool(void **state)
{
    (void)state;
    int W = 320, H = 180;
    rw_config c;
    rw_config_defaults(&c);
    c.threads = 1;
    size_t need1 = rw_pipeline_need(&c, W, H, 10);
    c.threads = 4;
    size_t need4 = rw_pipeline_need(&c, W, H, 10);
    void *m1 = malloc(need1), *m4 = malloc(need4);
    rw_pipeline *s, *b;
    c.threads = 1;
    assert_int_equal(rw_pipeline_init(&s, m1, need1, &c, W, H, 10), RW_OK);
    c.threads = 4;
    assert_int_equal(rw_pipeline_init(&b, m4, need4, &c, W, H, 10), RW_OK);
    rw_pool *p;
    char err[128];
    assert_int_equal(rw_pool_start(&p, 4, err, sizeof err), RW_OK);
    rw_runner r;
    rw_pool_runner(p, &r);
    rw_pipeline_set_runner(b, &r);
    uint8_t *Y = malloc((size_t)W * H), *U = malloc((size_t)W * H / 4),
            *V = malloc((size_t)W * H / 4);
    rw_frame f = {RW_PIX_YUV420, W, H, {Y, U, V}, {W, W / 2, W / 2}, 0};
    size_t n = (size_t)s->w * s->h;
    for (int k = 0; k < 12; k++) {
        for (int j = 0; j < H; j++)
            for (int i = 0; i < W; i++)
                Y[j * W + i] = (uint8_t)lround(j > H * 3 / 4 ? 180 + 0.3 * tex(i, j)
                                                             : 100 + tex(i, j - 0.4 * k));
        for (int j = 0; j < H / 2; j++)
            for (int i = 0; i < W / 2; i++) {
                U[j * (W / 2) + i] = (uint8_t)(2 * j < H * 3 / 4 ? 160 : 110);
                V[j * (W / 2) + i] = (uint8_t)(2 * j < H * 3 / 4 ? 100 : 140);
            }
        assert_int_equal(rw_pipeline_push(s, &f), RW_OK);
        assert_int_equal(rw_pipeline_push(b, &f), RW_OK);
        assert_memory_equal(s->mask.valid, b->mask.valid, n);
        assert_int_equal(s->mask.n_sea, b->mask.n_sea);
        assert_int_equal(s->mask.n_valid, b->mask.n_valid);
        assert_memory_equal(s->flow.u, b->flow.u, n * sizeof *s->flow.u);
        assert_memory_equal(s->flow.v, b->flow.v, n * sizeof *s->flow.v);
        assert_memory_equal(s->flow.conf, b->flow.conf, n);
    }
    assert_true(s->mask.n_sea > 0);
    assert_int_equal(rw_pipeline_finish(s), RW_OK);
    assert_int_equal(rw_pipeline_finish(b), RW_OK);
    assert_memory_equal(s->lik, b->lik, n);
    rw_pool_stop(p);
    free(Y);
    free(U);
    free(V);
    free(m1);
    free(m4);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_thread_counts),
        cmocka_unit_test(test_every_band_once),
        cmocka_unit_test(test_barrier_and_sharing),
        cmocka_unit_test(test_pipeline_on_pool),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
