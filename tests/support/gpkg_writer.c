/* gpkg_writer.c - appends alert events to a GeoPackage history as fast as
 * it can, for tests/e2e/base_history.sh to kill with SIGKILL mid-write:
 *
 *   gpkg_writer FILE.gpkg
 *       opens (or creates) FILE with rw_gpkg_open and appends events until
 *       killed, every other one without a position; after each committed
 *       event prints the file's event count so far as one line.
 *
 * What the script checks afterwards: the file opens, its integrity is ok,
 * and it holds every event reported committed (at most one more). */
#include <stdio.h>

#include "rw_error.h"
#include "rw_gpkg.h"

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: gpkg_writer FILE.gpkg\n");
        return 2;
    }
    rw_gpkg *g;
    char err[1024];
    if (rw_gpkg_open(argv[1], &g, err, sizeof err) != RW_OK) {
        fprintf(stderr, "gpkg_writer: %s\n", err);
        return 1;
    }
    for (long i = 0;; i++) {
        rw_gpkg_event e = {"2026-12-24T10:00:00Z",
                           i % 3 == 0 ? "raised" : "changed",
                           "stress",
                           i / 3,
                           (int)(i % 2 == 0),
                           26.79 + (double)(i % 1000) * 1e-6,
                           -80.03 - (double)(i % 1000) * 1e-6,
                           700,
                           0.5,
                           0.05,
                           90,
                           0.9,
                           0.6,
                           0.8,
                           3,
                           1,
                           (double)i,
                           "R1",
                           NULL};
        if (rw_gpkg_append(g, &e, err, sizeof err) != RW_OK) {
            fprintf(stderr, "gpkg_writer: %s\n", err);
            rw_gpkg_close(g);
            return 1;
        }
        printf("%ld\n", i + 1);
        fflush(stdout);
    }
}
