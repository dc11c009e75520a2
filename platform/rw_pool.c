/* rw_pool.c - the worker pool (rw_pool.h): pthreads, one mutex and two
 * condition variables; a run is a generation number the workers wait for,
 * the bands are taken one by one under the mutex, and the caller waits
 * until the count of finished bands reaches nb. A worker that has just
 * finished spins for a few microseconds before it sleeps on the condition
 * (unless the pool has more threads than processors): the flow solver's
 * runs follow each other that closely, and a wake-up through the kernel
 * costs about as long as a small band. */
#include "rw_pool.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "rw_error.h"

struct rw_pool {
    pthread_mutex_t mu;
    pthread_cond_t go;   /* a new run (gen changed) or stop */
    pthread_cond_t done; /* the last band of the run finished */
    int threads;         /* the caller's included */
    int spin;            /* polls before sleeping (0: more threads than processors) */
    int nworkers;        /* started */
    pthread_t th[RW_MAX_BANDS];
    atomic_ulong gen; /* runs so far (written under mu) */
    atomic_int stop;
    /* the run in progress */
    rw_band_fn *band;
    void *arg;
    int nb, next, finished;
};

int rw_pool_threads_for(int n)
{
    if (n <= 0) {
        long c = sysconf(_SC_NPROCESSORS_ONLN);
        n = c < 1 ? 1 : (c > RW_MAX_BANDS ? RW_MAX_BANDS : (int)c);
    }
    return n > RW_MAX_BANDS ? RW_MAX_BANDS : n;
}

/* Bands of the current run until none is left; p->mu held on entry and
 * on return. */
static void work(rw_pool *p)
{
    while (p->next < p->nb) {
        int b = p->next++, nb = p->nb;
        rw_band_fn *band = p->band;
        void *arg = p->arg;
        pthread_mutex_unlock(&p->mu);
        band(arg, b, nb);
        pthread_mutex_lock(&p->mu);
        if (++p->finished == p->nb)
            pthread_cond_signal(&p->done);
    }
}

#define SPIN 20000 /* polls of the generation before sleeping (about 20-100 us) */

static inline void cpu_relax(void)
{
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    __asm__ __volatile__("yield");
#endif
}

static void *worker(void *ctx)
{
    rw_pool *p = ctx;
    unsigned long seen = 0; /* a run already under way is joined */
    for (;;) {
        for (int i = 0; i < p->spin && atomic_load(&p->gen) == seen && !atomic_load(&p->stop); i++)
            cpu_relax();
        pthread_mutex_lock(&p->mu);
        while (atomic_load(&p->gen) == seen && !atomic_load(&p->stop))
            pthread_cond_wait(&p->go, &p->mu);
        if (atomic_load(&p->stop)) {
            pthread_mutex_unlock(&p->mu);
            return NULL;
        }
        seen = atomic_load(&p->gen);
        work(p);
        pthread_mutex_unlock(&p->mu);
    }
}

int rw_pool_start(rw_pool **out, int threads, char *err, size_t errlen)
{
    *out = NULL;
    if (threads < 1 || threads > RW_MAX_BANDS) {
        rw_errf(err, errlen, "threads: %d is not in 1 .. %d", threads, RW_MAX_BANDS);
        return RW_EINVAL;
    }
    rw_pool *p = calloc(1, sizeof *p);
    if (!p) {
        rw_errf(err, errlen, "threads: cannot allocate the worker pool");
        return RW_ENOMEM;
    }
    p->threads = threads;
    /* a worker that polls takes a processor another thread of the run may need */
    p->spin = threads <= rw_pool_threads_for(0) ? SPIN : 0;
    atomic_init(&p->gen, 0);
    atomic_init(&p->stop, 0);
    if (pthread_mutex_init(&p->mu, NULL) != 0 || pthread_cond_init(&p->go, NULL) != 0 ||
        pthread_cond_init(&p->done, NULL) != 0) {
        free(p);
        rw_errf(err, errlen, "threads: cannot make the pool's mutex and conditions");
        return RW_EIO;
    }
    for (int i = 0; i < threads - 1; i++) {
        if (pthread_create(&p->th[i], NULL, worker, p) != 0) {
            rw_pool_stop(p);
            rw_errf(err, errlen, "threads: cannot start worker %d of %d", i + 1, threads - 1);
            return RW_EIO;
        }
        p->nworkers++;
    }
    *out = p;
    return RW_OK;
}

void rw_pool_stop(rw_pool *p)
{
    if (!p)
        return;
    pthread_mutex_lock(&p->mu);
    atomic_store(&p->stop, 1);
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->mu);
    for (int i = 0; i < p->nworkers; i++)
        pthread_join(p->th[i], NULL);
    pthread_cond_destroy(&p->done);
    pthread_cond_destroy(&p->go);
    pthread_mutex_destroy(&p->mu);
    free(p);
}

int rw_pool_size(const rw_pool *p)
{
    return p ? p->threads : 1;
}

void rw_pool_run(void *ctx, int nb, rw_band_fn *band, void *arg)
{
    rw_pool *p = ctx;
    if (nb <= 0)
        return;
    if (p->nworkers == 0 || nb == 1) {
        for (int b = 0; b < nb; b++)
            band(arg, b, nb);
        return;
    }
    pthread_mutex_lock(&p->mu);
    p->band = band;
    p->arg = arg;
    p->nb = nb;
    p->next = 0;
    p->finished = 0;
    atomic_fetch_add(&p->gen, 1);
    pthread_cond_broadcast(&p->go);
    work(p);
    while (p->finished < p->nb)
        pthread_cond_wait(&p->done, &p->mu);
    pthread_mutex_unlock(&p->mu);
}

void rw_pool_runner(rw_pool *p, rw_runner *r)
{
    if (!p) {
        rw_runner_serial(r);
        return;
    }
    r->run = rw_pool_run;
    r->ctx = p;
    r->threads = p->threads;
}
