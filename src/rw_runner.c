/* rw_runner.c - the serial runner and the call every banded stage makes
 * (rw_runner.h). */
#include "rw_runner.h"

#include <stddef.h>

static void run_serial(void *ctx, int nb, rw_band_fn *band, void *arg)
{
    (void)ctx;
    for (int b = 0; b < nb; b++)
        band(arg, b, nb);
}

void rw_runner_serial(rw_runner *r)
{
    r->run = run_serial;
    r->ctx = NULL;
    r->threads = 1;
}

void rw_run_bands(const rw_runner *r, int nb, rw_band_fn *band, void *arg)
{
    if (nb <= 1 || !r || !r->run || r->threads <= 1)
        run_serial(NULL, nb, band, arg);
    else
        r->run(r->ctx, nb, band, arg);
}
