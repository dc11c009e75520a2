/* rw_calib.h - the rule of ripwatch run's start-up calibration: which
 * working size keeps up with the frame rate, from the per-frame times
 * measured at a few candidate sizes (the timing itself is the platform's,
 * platform/rw_app.c).
 *
 * The candidates are working sizes (input.max_side) from RW_CALIB_SIZES,
 * largest first. The chosen one is the largest whose measured time per
 * frame is at most `load` (e.g. 0.7) of the frame interval 1000 / fps ms,
 * so that bursts (a shoreline update, a lookup-table step, the snapshot
 * writer) fit in the rest; when none fits, the smallest tried. Pure
 * functions: numbers in, a choice out. */
#ifndef RW_CALIB_H
#define RW_CALIB_H

/* the standard candidates, largest first */
#define RW_CALIB_SIZES                                                                             \
    {                                                                                              \
        960, 720, 480, 360, 240                                                                    \
    }
#define RW_CALIB_MAX 8 /* at most this many candidates */

/* One candidate as tried: its input.max_side, the working size it gave and
 * the mean wall-clock time of a frame, ms: a frame through the pipeline
 * (push_ms) and its share of the region update that runs every
 * update_frames frames (region_ms / update_frames). */
typedef struct {
    int max_side;
    int w, h;
    double ms;
    double push_ms, region_ms;
    int update_frames;
} rw_calib_try;

/* The candidates for a in_w x in_h input, largest first, into out (room for
 * nmax, at most RW_CALIB_MAX): `largest` itself, then each of RW_CALIB_SIZES
 * below it; each at most the input's longer side (frames are never
 * upscaled), no two the same. Returns how many (at least 1 when nmax >= 1
 * and largest >= 1), 0 for bad arguments. */
int rw_calib_candidates(int in_w, int in_h, int largest, int *out, int nmax);

/* The time a frame may take: load x 1000 / fps ms; 0 for fps <= 0 or load <= 0. */
double rw_calib_budget_ms(double fps, double load);

/* The index in t[0 .. n-1] (any order) of the chosen try: the largest
 * max_side whose ms is at most budget_ms (*fits = 1), else the smallest
 * max_side (*fits = 0). -1 when n < 1. fits may be NULL. */
int rw_calib_choose(const rw_calib_try *t, int n, double budget_ms, int *fits);

#endif
