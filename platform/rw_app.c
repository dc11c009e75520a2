/* rw_app.c - one ripwatch run's set-up, frame step and clean-up, shared by
 * `ripwatch replay` and `ripwatch run` (see rw_app.h). */
#include "rw_app.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "rw_error.h"
#include "rw_log.h"
#include "rw_lutsetup.h"

double rw_app_fps(const rw_config *cfg, const rw_source *src)
{
    return cfg->fps > 0 ? cfg->fps : (src && src->fps > 0 ? src->fps : cfg->fps_default);
}

void rw_app_srt_notes(const rw_srt *s)
{
    rw_app_notes(s->notes);
}

void rw_app_notes(const char *notes)
{
    for (const char *p = notes; *p;) {
        const char *e = strchr(p, '\n');
        int n = e ? (int)(e - p) : (int)strlen(p);
        fprintf(stderr, "ripwatch: %.*s\n", n, p);
        p += n + (e != NULL);
    }
}

/* A pose that follows a log or a link. */
static int have_track(const rw_app *a)
{
    return a->have_srt || a->have_tlog || a->par.mav;
}

/* The pose of frame `frame` from the telemetry log or the link, with its
 * info; RW_OK or an RW_E* code (no pose). */
static int track_pose(rw_app *a, const rw_config *cfg, long frame, double fps, const rw_pose *def,
                      rw_pose *out)
{
    if (a->have_tlog)
        return rw_tlog_pose_at(&a->tlog, frame, fps, cfg->mav_stale_s, cfg->takeoff_height_m,
                               cfg->water_level_m, def, out, &a->last_info);
    return rw_mav_link_pose(a->par.mav, rw_mav_now() - cfg->mav_frame_latency_s, cfg->mav_stale_s,
                            cfg->takeoff_height_m, cfg->water_level_m, def, out, &a->last_info);
}

/* The flight log beside a video: same name with .SRT or .srt. */
static int find_srt(const char *video, char *out, size_t len)
{
    const char *dot = strrchr(video, '.'), *slash = strrchr(video, '/');
    if (!dot || (slash && dot < slash) || !strcmp(video, "-"))
        return 0;
    const char *ext[] = {".SRT", ".srt"};
    for (int k = 0; k < 2; k++) {
        snprintf(out, len, "%.*s%s", (int)(dot - video), video, ext[k]);
        if (access(out, R_OK) == 0)
            return 1;
    }
    return 0;
}

/* The flight log, when par.flight_log asks for one. A log without any
 * position is a note (the run goes on without it); 1 when it cannot be read. */
static int load_flight_log(rw_app *a, const rw_config *cfg, char *err, size_t errlen)
{
    const rw_app_params *ap = &a->par;
    if (ap->tlog_path) {
        char e[1024];
        int lrc = rw_tlog_load(ap->tlog_path, ap->tlog_offset_s, cfg->mav_sysid, cfg->mav_gimbal,
                               &a->tlog, e, sizeof e);
        if (lrc != RW_OK) {
            rw_errf(err, errlen, "%s", e);
            return 1;
        }
        a->have_tlog = 1;
        rw_app_notes(a->tlog.notes);
        return 0;
    }
    if (!ap->flight_log)
        return 0;
    const char *srt = ap->srt_path;
    if (!srt && find_srt(ap->name, a->srt_name, sizeof a->srt_name))
        srt = a->srt_name;
    if (!srt)
        return 0;
    if (srt != a->srt_name)
        snprintf(a->srt_name, sizeof a->srt_name, "%s", srt);
    char e[1024];
    int lrc = rw_srt_load(a->srt_name, &a->srt, e, sizeof e);
    if (lrc == RW_EUNSUP) { /* a log without any position: say so, use what there is */
        fprintf(stderr, "ripwatch: %s; %s\n", e,
                ap->lut_path              ? "the pose comes from the lookup table"
                : rw_config_has_pose(cfg) ? "the pose comes from the configuration"
                                          : "working in the image plane");
    } else if (lrc != RW_OK) {
        rw_errf(err, errlen, "%s", e);
        return 1;
    } else {
        a->have_srt = 1;
        rw_app_srt_notes(&a->srt);
    }
    return 0;
}

/* The geometry of one build: ground plane or image plane, and for the
 * ground plane the camera, the pose and where the pose comes from. */
typedef struct {
    int ground;
    rw_intrinsics in;
    rw_pose pose;
    char pose_source[sizeof((rw_app *)0)->pose_source];
} geometry;

static int get_geometry(rw_app *a, const rw_config *cfg, int w, int h, geometry *g, char *err,
                        size_t errlen)
{
    const rw_app_params *ap = &a->par;
    memset(g, 0, sizeof *g);
    if (ap->lut_path) {
        g->ground = 1;
        snprintf(g->pose_source, sizeof g->pose_source, "lookup table %s", ap->lut_path);
        return 0;
    }
    if (!rw_config_has_pose(cfg) && !have_track(a))
        return 0; /* image plane */
    /* A pose from the config; the flight log's first frame overrides it. */
    rw_config c2 = *cfg;
    if (have_track(a) && !rw_config_has_pose(&c2)) {
        /* the log must supply position and height; angles may come from it */
        c2.lat_deg = c2.lon_deg = 0;
        c2.height_m = 1;
        if (isnan(c2.yaw_deg))
            c2.yaw_deg = 0;
        if (isnan(c2.pitch_deg))
            c2.pitch_deg = -90;
    }
    char e[1024];
    int rc = rw_config_camera(&c2, w, h, &g->in, &g->pose, e, sizeof e);
    if (rc == RW_OK && ap->report && cfg->cam_width && cfg->cam_width != w)
        fprintf(stderr,
                "ripwatch: %s is %dx%d, [camera] says %dx%d: the intrinsics are scaled "
                "to the video\n",
                ap->name, w, h, cfg->cam_width, cfg->cam_height);
    if (rc == RW_EKEY && a->have_srt && !ap->srt_path && !rw_config_has_pose(cfg)) {
        /* A log found beside the video, but no camera to go with it: say so
         * and carry on in the image plane rather than refuse the clip. */
        fprintf(stderr, "ripwatch: %s: flight log found, but %s; working in the image plane\n",
                a->srt_name, e);
        rw_srt_free(&a->srt);
        a->have_srt = 0;
        return 0;
    }
    if (rc != RW_OK) {
        if (ap->config_name)
            rw_errf(err, errlen, "%s: %s", ap->config_name, e);
        else
            rw_errf(err, errlen, "%s", e);
        return 2;
    }
    if (a->have_srt) {
        rw_pose def = g->pose, first;
        double fps = a->src && a->src->fps > 0 ? a->src->fps : cfg->fps_default;
        if (rw_srt_pose_at(&a->srt, 0, fps, cfg->takeoff_height_m, cfg->water_level_m, &def,
                           &first) != RW_OK) {
            rw_errf(err, errlen, "%s: no pose for the first frame", a->srt_name);
            return 1;
        }
        for (size_t k = 0; isnan(first.lat_deg) && k < a->srt.n; k++)
            if (a->srt.v[k].has_pos) { /* no fix at the start: the table starts at the first one */
                first.lat_deg = a->srt.v[k].lat_deg;
                first.lon_deg = a->srt.v[k].lon_deg;
            }
        g->pose = first;
        snprintf(g->pose_source, sizeof g->pose_source, "flight log %s", a->srt_name);
    } else if (a->have_tlog || ap->mav) {
        rw_pose def = g->pose, first;
        double fps = a->src && a->src->fps > 0 ? a->src->fps : cfg->fps_default;
        int trc = track_pose(a, cfg, 0, fps, &def, &first);
        if (a->have_tlog && (trc != RW_OK || !a->last_info.has_pos)) {
            /* no position at the start (before the GPS fix): the table starts
             * at the log's first one, the frames before it have none */
            for (size_t k = 0; k < a->tlog.tr.pos.n; k++) {
                const rw_mav_pos *q = rw_mav_series_at(&a->tlog.tr.pos, k);
                if (!isnan(q->lat_deg)) {
                    first.lat_deg = q->lat_deg;
                    first.lon_deg = q->lon_deg;
                    first.height_m = isnan(cfg->water_level_m)
                                         ? q->rel_alt_m + cfg->takeoff_height_m
                                         : q->msl_m - cfg->water_level_m;
                    a->last_info.has_pos = 1;
                    trc = RW_OK;
                    break;
                }
            }
        }
        int have_pos = trc == RW_OK && a->last_info.has_pos;
        if (!have_pos && !a->have_tlog) {
            /* The link's position went stale before the first frame (the
             * autopilot stopped sending it, or this start took longer than
             * [mavlink] stale_s): the table starts at the newest position
             * the link has had, and the frames say stale until a fresh one
             * comes (a->last_info keeps has_pos 0 for them). */
            rw_mav_pose_info held;
            rw_pose last;
            if (rw_mav_link_pose(ap->mav, rw_mav_now() - cfg->mav_frame_latency_s, INFINITY,
                                 cfg->takeoff_height_m, cfg->water_level_m, &def, &last,
                                 &held) == RW_OK &&
                held.has_pos) {
                rw_log(RW_LOG_DEBUG, "mavlink: %s: the position is %.1f s old at the first frame",
                       ap->mav_name, held.pos_age_s);
                first = last;
                have_pos = 1;
            }
        }
        if (!have_pos) {
            if (a->have_tlog || !rw_config_has_pose(cfg)) {
                rw_errf(err, errlen, "%s: no position for the first frame",
                        a->have_tlog ? ap->tlog_path : ap->mav_name);
                return 1;
            }
            first = def; /* the link has no pose yet: the configuration's until it has */
        }
        g->pose = first;
        a->setpoint = a->last_info.setpoint || cfg->mav_gimbal == RW_MAV_GIMBAL_SETPOINT;
        snprintf(g->pose_source, sizeof g->pose_source, "%s %s",
                 a->have_tlog ? "telemetry log" : "MAVLink",
                 a->have_tlog ? ap->tlog_path : ap->mav_name);
    } else {
        snprintf(g->pose_source, sizeof g->pose_source, "config");
    }
    g->ground = 1;
    return 0;
}

/* Geometry, step, size, one block, pipeline, lookup table: a pipeline for
 * cfg and a w x h input at fps into *blockp, *pp. a->step_auto and a->gsd_m
 * are set once the geometry is known, a->pose_source once the table was
 * tried, a->in and a->pose on success. Returns 0 or an exit status (1, 2)
 * with the reason in err. */
static int build(rw_app *a, const rw_config *cfg0, int w, int h, double fps, void **blockp,
                 rw_pipeline **pp, char *err, size_t errlen)
{
    const rw_app_params *ap = &a->par;
    geometry g;
    int status = get_geometry(a, cfg0, w, h, &g, err, errlen);
    if (status)
        return status;
    rw_config cfg = *cfg0;
    cfg.ground_mode = g.ground;
    if (a->setpoint) { /* a gimbal that reports what it was asked for */
        cfg.pitch_sigma_deg = fmax(cfg.pitch_sigma_deg, cfg.mav_setpoint_sigma_deg);
        cfg.yaw_sigma_deg = fmax(cfg.yaw_sigma_deg, cfg.mav_setpoint_sigma_deg);
    }
    a->step_auto = cfg.step == 0;
    a->gsd_m = 0;
    if (g.ground && ap->lut_path)
        rw_auto_step_for_lut_file(&cfg, ap->lut_path, fps, &a->gsd_m);
    else if (g.ground)
        rw_auto_step_for_camera(&cfg, &g.in, &g.pose, fps, &a->gsd_m);
    else {
        cfg.step = rw_config_auto_step(&cfg, 0, fps);
        cfg.flow_memory_s = rw_config_auto_memory(&cfg, 0, fps);
    }
    cfg.threads = rw_pool_size(a->pool); /* a band per thread */
    size_t need = rw_pipeline_need(&cfg, w, h, fps);
    if (ap->report)
        rw_log(RW_LOG_DEBUG, "%s: one block of %.1f MB for %dx%d input", ap->name, need / 1e6, w,
               h);
    void *block = need ? malloc(need) : NULL;
    if (!block) {
        rw_errf(err, errlen, "%s%scannot allocate %zu bytes for %dx%d frames",
                ap->report ? ap->name : "", ap->report ? ": " : "", need, w, h);
        return 1;
    }
    /* every page touched now, once: the frame loop (and the calibration's
     * timing) never waits for the kernel to supply one, and a block the
     * machine cannot hold fails here rather than minutes into the window */
    for (size_t o = 0; o < need; o += 4096) /* a write per page (not a memset: the */
        ((volatile char *)block)[o] = 0;    /* compiler would make it a calloc) */
    rw_pipeline *p;
    int rc = rw_pipeline_init(&p, block, need, &cfg, w, h, fps);
    if (rc != RW_OK) {
        rw_errf(err, errlen, "cannot set up the pipeline: %s", rw_strerror(rc));
        free(block);
        return 2;
    }
    rw_runner runner;
    rw_pool_runner(a->pool, &runner);
    rw_pipeline_set_runner(p, &runner);
    char e[1024] = "";
    if (g.ground && ap->lut_path) {
        if (rw_lut_setup_file(p, ap->lut_path, e, sizeof e) != RW_OK) {
            rw_errf(err, errlen, "%s: %s", ap->lut_path, e);
            status = 1;
        }
    } else if (g.ground) {
        /* with a flight log the builder is kept for the rebuilds as the pose moves */
        if (rw_lut_setup_build(p, &g.in, &g.pose, have_track(a) ? &a->builder : NULL, e,
                               sizeof e) != RW_OK) {
            rw_errf(err, errlen, "cannot build the lookup table: %s", e);
            status = 2;
        }
    }
    if (g.ground)
        memcpy(a->pose_source, g.pose_source, sizeof a->pose_source);
    if (status) {
        free(block);
        return status;
    }
    a->in = g.in;
    a->pose = g.pose;
    *blockp = block;
    *pp = p;
    return 0;
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* The calibration of rw_app_calib: each candidate's pipeline built (in its
 * own block, freed after), fed the frames and timed. 0 or build's status. */
static int calibrate(rw_app *a, const rw_config *cfg, int w, int h, double fps, rw_app_calib *c,
                     char *err, size_t errlen)
{
    int cand[RW_CALIB_MAX];
    int n = rw_calib_candidates(w, h, c->largest, cand, RW_CALIB_MAX);
    c->n_tried = 0;
    c->timed = c->n_frames < RW_APP_CALIB_TIMED ? c->n_frames : RW_APP_CALIB_TIMED;
    for (int i = 0; i < n; i++) {
        rw_config ci = *cfg;
        ci.max_side = cand[i];
        /* the flow between neighbouring frames, so that every frame after
         * the first has flow (a frame costs the same at any step; with the
         * run's step of fusion.step_s, at 50 frames/s and more no frame of
         * the 10 would), and the region update timed with every cell that
         * has samples computing its statistics: in a run's first seconds,
         * before fusion.min_watch_s, most of that work is skipped */
        ci.current_step_s = fps > 0 ? 1.0 / fps : ci.current_step_s;
        ci.step = 1;
        ci.min_watch_s = 0;
        void *block;
        rw_pipeline *p;
        int status = build(a, &ci, w, h, fps, &block, &p, err, errlen);
        rw_lutbuild_free(a->builder); /* the run's own build makes its own */
        a->builder = NULL;
        if (status)
            return status;
        double t = 0;
        for (int k = 0; k < c->n_frames; k++) {
            double t0 = mono_s();
            rw_pipeline_push(p, &c->frames[k]);
            if (k >= c->n_frames - c->timed)
                t += mono_s() - t0;
        }
        double t0 = mono_s();
        rw_pipeline_update_regions(p);
        double tr_s = mono_s() - t0;
        rw_calib_try *tr = &c->tried[c->n_tried++];
        tr->max_side = cand[i];
        tr->w = p->w;
        tr->h = p->h;
        tr->push_ms = c->timed ? 1e3 * t / c->timed : 0;
        tr->region_ms = 1e3 * tr_s;
        tr->update_frames = ci.alert_update_frames > 0 ? ci.alert_update_frames : 1;
        tr->ms = tr->push_ms + tr->region_ms / tr->update_frames;
        free(block);
        if (tr->ms <= c->budget_ms)
            break; /* the largest that fits: the smaller ones are not needed */
    }
    c->chosen = rw_calib_choose(c->tried, c->n_tried, c->budget_ms, &c->fits);
    return 0;
}

int rw_app_setup(rw_app *a, const rw_app_params *par, const rw_config *cfg, double fps, char *err,
                 size_t errlen)
{
    rw_source *src = a->src;
    memset(a, 0, sizeof *a);
    a->src = src;
    a->par = *par;
    int status = load_flight_log(a, cfg, err, errlen);
    if (status)
        return status;
    int threads = rw_pool_threads_for(cfg->threads);
    char e[256] = "";
    if (rw_pool_start(&a->pool, threads, e, sizeof e) != RW_OK) {
        rw_errf(err, errlen, "%s: %s", par->name, e);
        return 2;
    }
    if (par->report)
        rw_log(RW_LOG_DEBUG, "%s: %d thread%s in the frame loop", par->name, threads,
               threads == 1 ? "" : "s");
    rw_config cfg_run = *cfg;
    if (par->calib && par->calib->n_frames > 0) {
        status = calibrate(a, cfg, src->width, src->height, fps, par->calib, err, errlen);
        if (status)
            return status;
        cfg_run.max_side = par->calib->tried[par->calib->chosen].max_side;
    }
    status = build(a, &cfg_run, src->width, src->height, fps, &a->block, &a->p, err, errlen);
    if (status)
        return status;
    a->follow_pose = have_track(a) && a->builder && !par->lut_path;
    if (par->on_pipeline)
        par->on_pipeline(par->ctx, a);
    if (rw_alertfeed_start(&a->af, a->p) != RW_OK) {
        rw_errf(err, errlen, "%s: cannot allocate the alert tracker", par->name);
        return 2;
    }
    if (par->modbus && rw_modbus_feed_start(&a->mb, par->modbus, a->p, a->af, err, errlen) != RW_OK)
        return 2;
    return 0;
}

int rw_app_rebuild(rw_app *a, const rw_config *cfg, int w, int h, double fps, char *err,
                   size_t errlen)
{
    void *block;
    rw_pipeline *p;
    /* a new pipeline gets a new table builder; the old one stays until the
     * new pipeline is there (a failed rebuild keeps the old run going) */
    rw_lutbuild *old_builder = a->builder;
    a->builder = NULL;
    int status = build(a, cfg, w, h, fps, &block, &p, err, errlen);
    if (status) {
        rw_lutbuild_free(a->builder);
        a->builder = old_builder;
        return status;
    }
    rw_lutbuild_free(old_builder);
    a->building = a->slot = 0; /* the new table is in slot 0, nothing is being built */
    free(a->block);
    a->block = block;
    a->p = p;
    rw_modbus_feed_set_ground(a->mb, p);
    return 0;
}

static int pose_differs(const rw_pose *a, const rw_pose *b)
{
    double dlat = (a->lat_deg - b->lat_deg) * 111000.0, dlon = (a->lon_deg - b->lon_deg) * 111000.0;
    return hypot(dlat, dlon) > 0.5 || fabs(a->height_m - b->height_m) > 0.3 ||
           fabs(remainder(a->yaw_deg - b->yaw_deg, 360.0)) > 0.2 ||
           fabs(a->pitch_deg - b->pitch_deg) > 0.2 || fabs(a->roll_deg - b->roll_deg) > 0.2;
}

void rw_app_follow_pose(rw_app *a, const rw_config *cfg, long frame, double fps, rw_run_info *ri)
{
    if (!a->follow_pose)
        return;
    rw_pipeline *p = a->p;
    /* The flight log's pose for this frame: when it has moved, build a new
     * table into the other slot a few rows per frame, then swap. */
    rw_pose want;
    /* for the link and the telemetry log: the position and height held from
     * the table in use, the angles of the camera's mount from the
     * configuration (added to the vehicle's when there is no gimbal) */
    rw_pose held = p->lut->pose;
    held.yaw_deg = isnan(cfg->yaw_deg) ? 0 : cfg->yaw_deg;
    held.pitch_deg = isnan(cfg->pitch_deg) ? -90 : cfg->pitch_deg;
    held.roll_deg = cfg->roll_deg;
    if (a->have_srt) {
        if (rw_srt_pose_at(&a->srt, frame, fps, cfg->takeoff_height_m, cfg->water_level_m, &a->pose,
                           &want) != RW_OK)
            return;
    } else if (track_pose(a, cfg, frame, fps, &held, &want) != RW_OK) {
        want = p->lut->pose; /* nothing from the link yet, or after the log's end: held */
        want.lat_deg = NAN;
    } else if (!a->last_info.has_pos) {
        want.lat_deg = NAN; /* a stale position: held below */
    }
    /* no position (a gap in the fix longer than RW_SRT_INTERP_MAX_S): the
     * table keeps its position and follows the log's angles and height;
     * such frames are counted and reported */
    ri->last_without_position = isnan(want.lat_deg);
    ri->frames_without_position += ri->last_without_position;
    /* alerts from a held position carry none (never a wrong one) */
    rw_alertfeed_set_position_known(a->af, !ri->last_without_position);
    rw_modbus_feed_set_position_known(a->mb, !ri->last_without_position);
    if (ri->last_without_position) {
        want.lat_deg = p->lut->pose.lat_deg;
        want.lon_deg = p->lut->pose.lon_deg;
    }
    if (!a->building && pose_differs(&want, &p->lut->pose)) {
        if (rw_lutbuild_start(a->builder, rw_pipeline_lut_slot(p, 1 - a->slot), &a->in, &want) ==
            RW_OK)
            a->building = 1;
    }
    if (a->building) {
        char err[1024];
        int s2 = rw_lutbuild_step(a->builder, cfg->lut_rows_per_frame, err, sizeof err);
        if (s2 != 0) {
            a->building = 0;
            if (s2 == 1 && rw_pipeline_use_lut(p, 1 - a->slot) == RW_OK) {
                a->slot = 1 - a->slot;
                ri->lut_rebuilds++;
                rw_modbus_feed_set_ground(a->mb, p);
            }
        }
    }
}

int rw_app_push(rw_app *a, const rw_frame *f)
{
    rw_modbus_feed_before_frame(a->mb, a->p); /* settings written over the link */
    int rc = rw_pipeline_push(a->p, f);
    if (rc != RW_OK)
        return rc;
    rw_modbus_feed_after_frame(a->mb, a->p, rw_alertfeed_after_frame(a->af, a->p));
    return RW_OK;
}

void rw_app_run_info(const rw_app *a, const rw_config *cfg, rw_run_info *ri)
{
    ri->input = a->par.name;
    ri->pose_source = a->p->lut ? a->pose_source : NULL;
    ri->step_auto = a->step_auto;
    ri->gsd_m = a->gsd_m;
    ri->sequence = a->src ? a->src->sequence : 0;
    ri->start_number = a->src ? a->src->start_number : 0;
    ri->fps_source = cfg->fps > 0 ? "config" : (a->src && a->src->fps > 0 ? "input" : "default");
    ri->alerts = a->af;
}

void rw_app_close(rw_app *a)
{
    rw_modbus_feed_stop(a->mb);
    rw_alertfeed_stop(a->af);
    rw_source_close(a->src);
    rw_lutbuild_free(a->builder);
    rw_srt_free(&a->srt);
    if (a->have_tlog)
        rw_tlog_free(&a->tlog);
    free(a->block);
    rw_pool_stop(a->pool);
    a->pool = NULL;
    a->mb = NULL;
    a->af = NULL;
    a->src = NULL;
    a->builder = NULL;
    a->have_srt = a->have_tlog = a->follow_pose = a->building = 0;
    a->block = NULL;
    a->p = NULL;
}
