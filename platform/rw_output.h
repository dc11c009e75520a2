/* rw_output.h - writing a run's outputs (see rw_output.c). */
#ifndef RW_OUTPUT_H
#define RW_OUTPUT_H

#include "rw_pipeline.h"

#define RW_VERSION "0.2.0"

typedef struct {
    const char *input;
    long frames;
    int complete;
    const char *error;
    double seconds;
    const char *pose_source; /* "config", "lookup table FILE", "flight log FILE" or NULL */
    long lut_rebuilds;
    int step_auto;                /* [flow] step was 0: chosen from gsd_m */
    double gsd_m;                 /* metres per working pixel at the image centre, 0 = unknown */
    long frames_without_position; /* flight log: frames in a gap in the fix (no position) */
    int last_without_position;    /* ... the last frame was one of them */
    const struct rw_alertfeed *alerts; /* the run's alerts (history in rips.json), or NULL */
    int sequence;                      /* the input is an image sequence ... */
    long start_number;                 /* ... whose first image has this number */
    const char *fps_source;            /* where the frame rate came from: "input" (the input
                               states it), "config" ([input] fps, --fps), "default"
                               ([input] fps_default: the input states none); NULL = "input" */
    const char *calibration;           /* run's start-up calibration that chose input.max_side, as
                                a JSON object ("working" in rips.json); NULL = none */
} rw_run_info;

/* Finish the pipeline's outputs and write them into dir (created if
 * missing), each file atomically and each on its own (one that cannot be
 * written keeps its previous version and does not stop the others).
 * Returns 0, or 4 with one line in err naming the first file that failed and
 * why, then the others that failed too. Prints nothing: the caller logs. */
int rw_output_write(const char *dir, rw_pipeline *p, const rw_run_info *ri, char *err,
                    size_t errlen);

/* The warning when sun glitter covers at least [glare] warn of the sea in
 * view (p->st.glare_cover, from the last rw_pipeline_update_regions): 1 and
 * the text in buf, else 0 (warn 0: never). */
int rw_output_glare_note(const rw_pipeline *p, char *buf, size_t n);

#endif
