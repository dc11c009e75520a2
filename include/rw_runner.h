/* rw_runner.h - how the core runs a stage over row bands: the platform's
 * hook (a worker pool, platform/rw_pool.h) or the serial runner here. The
 * core has no threads of its own; a stage is a function of one band b of
 * nb, and a run returns when every band is done.
 *
 * Bands: band b of nb covers rows rw_band_lo(h, b, nb) .. rw_band_lo(h, b +
 * 1, nb) - 1 (every row once, in order). A banded stage writes only its
 * band's rows and reads only what no band of the same run writes, so its
 * output does not depend on nb nor on which thread ran which band; counts
 * are summed per band into the band's own slot and added in band order
 * afterwards (integers: exact for any nb). */
#ifndef RW_RUNNER_H
#define RW_RUNNER_H

#define RW_MAX_BANDS 64 /* at most this many bands (and threads) */

typedef void rw_band_fn(void *arg, int b, int nb);

typedef struct rw_runner {
    /* band(arg, b, nb) once for every b in 0 .. nb - 1, in any order or
     * at the same time; returns when all are done */
    void (*run)(void *ctx, int nb, rw_band_fn *band, void *arg);
    void *ctx;
    int threads; /* threads run uses (1: serial) */
} rw_runner;

/* The serial runner: band(arg, b, nb) for b = 0 .. nb - 1 in this thread. */
void rw_runner_serial(rw_runner *r);

/* Run band over nb bands with r (NULL, or no run function: serially). */
void rw_run_bands(const rw_runner *r, int nb, rw_band_fn *band, void *arg);

/* First row of band b of nb over h rows (b = nb gives h). */
static inline int rw_band_lo(int h, int b, int nb)
{
    return (int)((long long)h * b / nb);
}

#endif
