/* rw_pool.h - a fixed pool of worker threads behind the core's runner
 * (include/rw_runner.h). Started once, before the frame loop: the threads
 * and everything they use are made then, and a run allocates nothing. A
 * run hands the bands out one at a time to whichever thread is free (the
 * caller's own thread among them) and returns when the last band is done
 * (a barrier). One caller at a time: the frame loop's thread. */
#ifndef RW_POOL_H
#define RW_POOL_H

#include <stddef.h>

#include "rw_runner.h"

typedef struct rw_pool rw_pool;

/* The threads [run] threads asks for: n itself when n > 0, else the
 * processors online (sysconf), at least 1; at most RW_MAX_BANDS. */
int rw_pool_threads_for(int n);

/* A pool of `threads` threads in all (1 .. RW_MAX_BANDS), the caller's
 * included: threads - 1 workers. RW_EINVAL for a count out of range,
 * RW_ENOMEM / RW_EIO when the pool or a thread cannot be made (err says). */
int rw_pool_start(rw_pool **out, int threads, char *err, size_t errlen);

/* Stop and join the workers, free the pool (NULL: nothing). */
void rw_pool_stop(rw_pool *p);

/* Threads in the pool (the caller's included). */
int rw_pool_size(const rw_pool *p);

/* The runner that runs on the pool (p NULL: the serial runner). */
void rw_pool_runner(rw_pool *p, rw_runner *r);

/* One run: band(arg, b, nb) for every b of 0 .. nb - 1 exactly once, on
 * the pool's threads; returns when all have returned. ctx is the pool. */
void rw_pool_run(void *ctx, int nb, rw_band_fn *band, void *arg);

#endif
