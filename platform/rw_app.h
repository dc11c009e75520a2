/* rw_app.h - one ripwatch run, as `ripwatch replay` and `ripwatch run` both
 * set it up: the frame source, the geometry (a lookup table file, the
 * configuration's camera and pose, a flight log), the [flow] step, the one
 * block the pipeline is carved from, the pipeline with its lookup table,
 * the alert feed and the Modbus feed; one set-up (rw_app_setup) and one
 * clean-up (rw_app_close).
 *
 * Memory: everything is allocated in rw_app_setup (and rw_app_rebuild,
 * between frames); rw_app_push and rw_app_follow_pose allocate nothing.
 * Messages: the set-up's errors come back in err for the caller to print;
 * its notes (a flight log's, a [camera] size that is not the input's) are
 * printed to stderr as "ripwatch: ..." lines. */
#ifndef RW_APP_H
#define RW_APP_H

#include <stddef.h>

#include "rw_alertfeed.h"
#include "rw_calib.h"
#include "rw_config.h"
#include "rw_lutbuild.h"
#include "rw_mavlink.h"
#include "rw_modbus.h"
#include "rw_output.h"
#include "rw_pipeline.h"
#include "rw_pool.h"
#include "rw_source.h"
#include "rw_srt.h"
#include "rw_tlog.h"

typedef struct rw_app rw_app;

/* ripwatch run's start-up calibration (rw_calib.h has the rule): frames
 * in, the times and the choice out. rw_app_setup builds a pipeline at each
 * candidate working size in turn (largest first, on the pool's threads, with
 * the run's geometry), pushes the frames through it, times the last
 * RW_APP_CALIB_TIMED of them (the flow between neighbouring frames, so
 * that they all have flow) and one region update (every cell that has
 * samples computing its statistics), frees it, and stops at
 * the first that fits the budget; the run's own pipeline is then built
 * once, at the choice. */
#define RW_APP_CALIB_FRAMES 10 /* frames captured for the calibration */
#define RW_APP_CALIB_TIMED 6   /* of which the last this many are timed */
typedef struct {
    /* in */
    const rw_frame *frames; /* n_frames of the input's size (the first captured) */
    int n_frames;
    double budget_ms; /* rw_calib_budget_ms */
    int largest;      /* [run] calibrate_max_side */
    /* out */
    rw_calib_try tried[RW_CALIB_MAX]; /* in the order tried */
    int n_tried, chosen, fits, timed;
} rw_app_calib;

/* What differs between the callers of rw_app_setup. */
typedef struct {
    const char *name;     /* the input as messages name it (replay's INPUT, run's source) */
    const char *lut_path; /* a lookup table saved by ripwatch-lut (camera and pose), or NULL */
    const char *modbus;   /* serve over Modbus: a serial device or tcp:HOST:PORT, or NULL */
    /* The flight log (replay): srt_path, else the file beside name with .SRT
     * or .srt; the pose of the first frame, and later frames' poses for
     * rw_app_follow_pose. 0: none (run). */
    int flight_log;
    const char *srt_path;
    /* A telemetry log (replay --tlog) instead of the .SRT, and where the video
     * starts in it (NAN: found from its camera messages). NULL: none. */
    const char *tlog_path;
    double tlog_offset_s;
    /* A live MAVLink link (run --mavlink), started by the caller, which keeps
     * it; the pose follows it at each frame's arrival. NULL: none. */
    rw_mav_link *mav;
    const char *mav_name;
    /* Camera errors start with "config_name: " (replay: the file, or
     * "configuration"); NULL: the reason alone (run). */
    const char *config_name;
    /* 1 (replay): the block's size is logged at debug level, an allocation
     * failure names the input, and a [camera] width other than the
     * input's is a note; 0 (run): none of these. */
    int report;
    /* Called once the pipeline and its lookup table are in place, before
     * the alert feed and the Modbus link start (run logs its start line
     * there, ahead of the link's own lines); NULL: none. */
    void (*on_pipeline)(void *ctx, const rw_app *a);
    void *ctx;
    /* run: choose input.max_side by timing these frames first; NULL: the
     * configuration's (replay, or max_side set) */
    rw_app_calib *calib;
} rw_app_params;

struct rw_app {
    rw_app_params par;
    rw_source *src; /* opened by the caller; rw_app_close closes it (NULL: none) */
    /* geometry */
    rw_intrinsics in;
    rw_pose pose;
    rw_srt srt;
    int have_srt;
    char srt_name[4096];
    rw_tlog tlog;
    int have_tlog;
    int setpoint;               /* the gimbal reports set-points: angle uncertainty widened */
    rw_mav_pose_info last_info; /* of the last pose taken from the link or the log */
    char pose_source[4200];     /* "lookup table FILE", "flight log FILE" or "config" */
    /* the step (set by each build, a rebuild that fails included) */
    int step_auto; /* [flow] step was 0: chosen from gsd_m */
    double gsd_m;  /* metres per working pixel at the image centre, 0 = unknown */
    /* the pipeline and its block */
    void *block;
    rw_pipeline *p;
    /* the frame loop's threads ([run] threads), started once in rw_app_setup
     * (a rebuild keeps them: the new pipeline's bands are the pool's size) */
    rw_pool *pool;
    /* flight log poses: the table is rebuilt into the other slot a few rows per frame */
    rw_lutbuild *builder;
    int follow_pose, building, slot;
    /* outputs and links */
    rw_alertfeed *af;
    rw_modbus_feed *mb;
};

/* The frame rate of a run: [input] fps (--fps), else the source's, else
 * [input] fps_default. src may be NULL. */
double rw_app_fps(const rw_config *cfg, const rw_source *src);

/* Set up the run of a->src (opened by the caller; the rest of *a is
 * overwritten) for cfg at fps: flight log, geometry, step, block, pipeline,
 * lookup table, alert feed, Modbus feed. cfg itself is not changed. Returns 0, or an exit status with the reason in err: 1 a bad
 * input file (flight log, lookup table file) or a block that cannot be
 * allocated, 2 a bad configuration (camera, pipeline, lookup table build,
 * alert feed, Modbus link). Either way rw_app_close releases it. */
int rw_app_setup(rw_app *a, const rw_app_params *par, const rw_config *cfg, double fps, char *err,
                 size_t errlen);

/* A new pipeline for cfg and a w x h input at fps (run: a reloaded
 * configuration, a camera that comes back at another size), with the same
 * steps as rw_app_setup; the alert feed and the Modbus link are kept. On
 * failure the old pipeline stays and err says why. RW_OK or an RW_E* code. */
int rw_app_rebuild(rw_app *a, const rw_config *cfg, int w, int h, double fps, char *err,
                   size_t errlen);

/* Frame `frame` (0-based): follow the pose of the flight log, the telemetry
 * log or the MAVLink link (a new table built into the other slot when it
 * moved, then used), counting frames without a position and rebuilds in
 * *ri. The link's pose is taken at the frame's arrival, now, less [mavlink]
 * frame_latency_s. Nothing without one of them. */
void rw_app_follow_pose(rw_app *a, const rw_config *cfg, long frame, double fps, rw_run_info *ri);

/* One frame through the pipeline, with the Modbus link's settings before it
 * and the alert feed and the link after it. The pipeline's code. */
int rw_app_push(rw_app *a, const rw_frame *f);

/* The fields of *ri the run knows: input, pose source, step, GSD, image
 * sequence, frame-rate source (cfg: the configuration in force), alerts. */
void rw_app_run_info(const rw_app *a, const rw_config *cfg, rw_run_info *ri);

/* A flight log's notes (gaps in the fix, FrameCnt restarts, style changes),
 * one "ripwatch: " line each on stderr. */
void rw_app_srt_notes(const rw_srt *s);
/* Lines "NAME: ...\n", each printed as a "ripwatch: " line on stderr. */
void rw_app_notes(const char *notes);

/* Stop the links, close the source, free everything; *a can be set up
 * again. Safe on a failed or partial set-up. */
void rw_app_close(rw_app *a);

#endif
