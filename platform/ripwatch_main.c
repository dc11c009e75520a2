/* ripwatch_main.c - the ripwatch program: wires a frame source, the core
 * pipeline and the output files together. The only place that knows both
 * the platform and the core. */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>
#include <unistd.h>

#include "rw_alertfeed.h"
#include "rw_app.h"
#include "rw_cfgfile.h"
#include "rw_config.h"
#include "rw_cv.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_geo.h"
#include "rw_live.h"
#include "rw_log.h"
#include "rw_georip.h"
#include "rw_modbus.h"
#include "rw_output.h"
#include "rw_pipeline.h"
#include "rw_pnm.h"
#include "rw_source.h"
#include "rw_srt.h"
#include "rw_tlog.h"


static volatile sig_atomic_t g_stop;

/* Allocation probe: defined only by the test library
 * tests/support/malloc_count.c (LD_PRELOAD), which counts the allocations
 * made inside the frame loop; a no-op otherwise. */
extern void rw_alloc_probe(int phase) __attribute__((weak));

static void alloc_probe(int phase)
{
    if (rw_alloc_probe)
        rw_alloc_probe(phase);
}

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void usage(FILE *f)
{
    fprintf(
        f,
        "usage: ripwatch replay INPUT [options]   detect rips in a recorded clip\n"
        "       ripwatch config [--config FILE] [--set S.K=V]... [--markdown]\n"
        "       ripwatch pose FLIGHT.SRT|FLIGHT.tlog [--config FILE] [--tlog-offset S]\n"
        "       ripwatch run [--config FILE] [--source NAME] [--out DIR]   live mode (run --help)\n"
        "       ripwatch --help | --version\n"
        "\n"
        "replay reads INPUT (a .y4m file, '-' for a Y4M stream on standard input, or a\n"
        "video file / image sequence such as frames_%%04d.png that OpenCV decodes), runs\n"
        "the whole detection loop and writes into the output directory:\n"
        "  likelihood.pgm  rip likelihood at the input resolution (255 = 1.0): the\n"
        "                  evidence that each cell's mean current flows offshore\n"
        "                  ([fusion] mode = current; mode = share: the paper's share\n"
        "                  of frames); none before fusion.min_watch_s (10 s)\n"
        "  glare.pgm       255 on the sea under sun glitter, where a rip can go\n"
        "                  unseen (a warning line when it is [glare] warn of the sea)\n"
        "  heatmap.png     the likelihood as a colour map over the first frame\n"
        "  current.png     the mean current as arrows, coloured by its evidence\n"
        "  drifters.png    virtual drifters carried 120 s by the mean current\n"
        "  timex.png       the time-averaged foam and its gaps along the shore\n"
        "  rips.json       the rip regions (evidence, mean current), every alert\n"
        "                  of the run, the sea's share under glitter, and the\n"
        "                  parameters used\n"
        "  rips.geojson    the rip regions as polygons (with a camera pose)\n"
        "The working size is [input] max_side (480) as configured: replay is never\n"
        "calibrated like ripwatch run, so its outputs do not depend on the machine.\n"
        "Outputs are written atomically; after a read error the outputs so far are\n"
        "still written and the exit status is 3. A video ends where its decoder ends\n"
        "(the container's frame count is an estimate, shown in the progress only); it\n"
        "ends with an error when FFmpeg reported decoding errors (a cut or damaged file).\n"
        "An image sequence starts at the smallest number found in its folder (or\n"
        "--start-number) and runs to the first missing number.\n"
        "\n"
        "options:\n"
        "  --config FILE     INI configuration (keys: docs/config.md)\n"
        "  --out DIR         output directory (default: out)\n"
        "  --set S.K=V       override one configuration key, e.g. --set flow.alpha=8\n"
        "  --step N          same as --set flow.step=N\n"
        "  --window SECONDS  same as --set fusion.window_s=SECONDS\n"
        "  --max-frames N    stop after N frames\n"
        "  --fps F           frame rate (same as --set input.fps=F): for image sequences\n"
        "                    and videos that state none ([input] fps_default, 30, is\n"
        "                    assumed otherwise, and the summary line says so); for a\n"
        "                    video that states one it overrides it, with a note\n"
        "  --start-number N  an image sequence's first number (default: the smallest\n"
        "                    whose file is in the folder)\n"
        "  --lut FILE        use a lookup table saved by ripwatch-lut (camera and pose)\n"
        "  --srt FILE        the DJI flight log (default: INPUT's name with .SRT or .srt,\n"
        "                    when it exists): the pose per frame\n"
        "  --no-srt          do not look for a flight log\n"
        "  --tlog FILE       a MAVLink telemetry log (.tlog of QGroundControl, Mission\n"
        "                    Planner, MAVProxy) instead: the pose per frame from its\n"
        "                    GLOBAL_POSITION_INT, ATTITUDE and gimbal attitude\n"
        "                    (docs/mavlink.md)\n"
        "  --tlog-offset S   the video's first frame is S seconds after the log's first\n"
        "                    record (default: the log's first CAMERA_IMAGE_CAPTURED or\n"
        "                    CAMERA_TRIGGER, else its first record)\n"
        "  --quiet           no progress on stderr (the summary line stays)\n"
        "  -v, --verbose     debug lines too, FFmpeg's own among them (hidden otherwise:\n"
        "                    a problem is one line of ripwatch's)\n"
        "  --modbus DEV      serve rip alerts, the heatmap and settings over Modbus RTU\n"
        "                    on serial device DEV ([modbus] keys: baud, parity, slave id,\n"
        "                    RS-485), or Modbus TCP with tcp:HOST:PORT; register map in\n"
        "                    docs/modbus.md. After the clip the final state is served\n"
        "                    until interrupted (or --hold). A missing or failing device\n"
        "                    is retried, never fatal.\n"
        "  --hold SECONDS    with --modbus: serve the final state this long, then exit\n"
        "\n"
        "With a camera pose ([camera] and [pose] in the configuration, a flight log, or\n"
        "--lut) every angle and speed is measured on the ground, and rips.json and\n"
        "rips.geojson give each rip's latitude, longitude, area (m^2), speed (m/s),\n"
        "heading and outline; without one ripwatch works in the image plane.\n"
        "\n"
        "config prints the effective configuration as JSON, or with --markdown the\n"
        "reference of every key. pose prints a flight log's pose per frame as CSV\n"
        "(frame, time_s, lat_deg, lon_deg, height_m, yaw_deg, pitch_deg, roll_deg);\n"
        "heights use [pose] takeoff_height_m / water_level_m, missing angles the config.\n"
        "One line per block, at the frame its time falls on ([input] fps, default 30);\n"
        "lat_deg and lon_deg are empty where the log has no GPS position (a gap in the\n"
        "fix longer than 1 s); a log without any position is refused (exit status 1).\n"
        "For a telemetry log (.tlog) one line per frame from the video's start (as for\n"
        "replay --tlog) to the log's end; lat_deg and lon_deg are empty where the\n"
        "position is older than [mavlink] stale_s.\n"
        "\n"
        "exit status: 0 ok, 1 bad input file or device, 2 bad usage or configuration\n"
        "(an output directory that cannot be created or written is found before the\n"
        "first frame), 3 input ended with an error (outputs written), 4 outputs could\n"
        "not be written.\n");
}

typedef struct {
    const char *input, *config_path, *out_dir, *lut_path, *srt_path, *tlog_path;
    double tlog_offset_s; /* --tlog-offset S, NAN = from the log's camera messages */
    long max_frames;
    long start_number; /* --start-number N, -1 = find it */
    int quiet, markdown, no_srt;
    const char *modbus; /* --modbus DEVICE | tcp:HOST:PORT */
    double hold_s;      /* --hold SECONDS (< 0: until interrupted) */
} options;

/* One line on standard error (control bytes from names or input as '?',
 * rw_errf's rule); returns code. */
static int fail(int code, const char *fmt, ...)
{
    char msg[8192];
    va_list ap;
    va_start(ap, fmt);
    rw_verrf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    fprintf(stderr, "ripwatch: %s\n", msg);
    return code;
}

/* Configuration: defaults, then the file, then the command line. */
static int load_config(rw_config *cfg, const options *o, int argc, char **argv)
{
    char err[768];
    if (rw_config_load(cfg, o->config_path, argc, argv, err, sizeof err) != RW_OK)
        return fail(2, "%s", err);
    return 0;
}

static int parse_args(options *o, int argc, char **argv, int need_input)
{
    memset(o, 0, sizeof *o);
    o->out_dir = "out";
    o->max_frames = -1;
    o->start_number = -1;
    o->hold_s = -1;
    o->tlog_offset_s = NAN;
    int has_hold = 0;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        int has_val = i + 1 < argc;
        if (strcmp(a, "--config") == 0 && has_val)
            o->config_path = argv[++i];
        else if (strcmp(a, "--out") == 0 && has_val)
            o->out_dir = argv[++i];
        else if (strcmp(a, "--lut") == 0 && has_val)
            o->lut_path = argv[++i];
        else if (strcmp(a, "--srt") == 0 && has_val)
            o->srt_path = argv[++i];
        else if (strcmp(a, "--no-srt") == 0)
            o->no_srt = 1;
        else if (strcmp(a, "--tlog") == 0 && has_val)
            o->tlog_path = argv[++i];
        else if (strcmp(a, "--tlog-offset") == 0 && has_val) {
            char *end;
            o->tlog_offset_s = strtod(argv[++i], &end);
            if (*end || end == argv[i] || !isfinite(o->tlog_offset_s))
                return fail(2, "--tlog-offset needs seconds, got '%s'", argv[i]);
        } else if (strcmp(a, "--modbus") == 0 && has_val)
            o->modbus = argv[++i];
        else if (strcmp(a, "--hold") == 0 && has_val) {
            char *end;
            o->hold_s = strtod(argv[++i], &end);
            has_hold = 1;
            if (*end || end == argv[i] || !(o->hold_s >= 0 && o->hold_s <= 1e7))
                return fail(2, "--hold needs seconds (0 or more), got '%s'", argv[i]);
        } else if ((strcmp(a, "--set") == 0 || strcmp(a, "--step") == 0 ||
                    strcmp(a, "--window") == 0 || strcmp(a, "--fps") == 0) &&
                   has_val)
            i++; /* handled by load_config */
        else if (strcmp(a, "--start-number") == 0 && has_val) {
            char *end;
            o->start_number = strtol(argv[++i], &end, 10);
            if (*end || end == argv[i] || o->start_number < 0)
                return fail(2, "--start-number needs a number (0 or more), got '%s'", argv[i]);
        } else if (strcmp(a, "--verbose") == 0 || strcmp(a, "-v") == 0)
            rw_log_set_level(RW_LOG_DEBUG);
        else if (strcmp(a, "--max-frames") == 0 && has_val) {
            char *end;
            o->max_frames = strtol(argv[++i], &end, 10);
            if (*end || o->max_frames < 1)
                return fail(2, "--max-frames needs a positive integer, got '%s'", argv[i]);
        } else if (strcmp(a, "--quiet") == 0)
            o->quiet = 1;
        else if (strcmp(a, "--markdown") == 0)
            o->markdown = 1;
        else if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            exit(0);
        } else if ((a[0] != '-' || strcmp(a, "-") == 0) && need_input && !o->input)
            o->input = a;
        else if (a[0] == '-' && a[1] == '-' && !has_val &&
                 (!strcmp(a, "--config") || !strcmp(a, "--out") || !strcmp(a, "--set") ||
                  !strcmp(a, "--lut") || !strcmp(a, "--srt") || !strcmp(a, "--modbus") ||
                  !strcmp(a, "--hold") || !strcmp(a, "--fps") || !strcmp(a, "--start-number") ||
                  !strcmp(a, "--step") || !strcmp(a, "--window") || !strcmp(a, "--max-frames") ||
                  !strcmp(a, "--tlog") || !strcmp(a, "--tlog-offset")))
            return fail(2, "%s needs a value (see ripwatch --help)", a);
        else
            return fail(2, "unknown argument '%s' (see ripwatch --help)", a);
    }
    if (need_input && !o->input)
        return fail(2, "replay needs an INPUT (see ripwatch --help)");
    if (has_hold && !o->modbus)
        return fail(2, "--hold needs --modbus (see ripwatch --help)");
    if (o->tlog_path && o->srt_path)
        return fail(2, "--tlog and --srt are two flight logs: give one (see ripwatch --help)");
    if (!isnan(o->tlog_offset_s) && !o->tlog_path)
        return fail(2, "--tlog-offset needs --tlog (see ripwatch --help)");
    return 0;
}

static void progress(const rw_source *src, long frames, double t0, int final)
{
    double dt = now_s() - t0;
    double fps = dt > 0 ? frames / dt : 0;
    if (final && src->frames_expected > 0 && frames != src->frames_expected) {
        /* the container's count was an estimate */
        fprintf(stderr, "\rreplay: frame %ld (the input stated %ld), %.1f fps   ", frames,
                src->frames_expected, fps);
    } else if (src->frames_expected > 0) {
        double left = fps > 0 ? (src->frames_expected - frames) / fps : 0;
        if (left < 0)
            left = 0;
        fprintf(stderr, "\rreplay: frame %ld/%ld (%.0f%%), %.1f fps, %.1f s left   ", frames,
                src->frames_expected, 100.0 * frames / src->frames_expected, fps, left);
    } else {
        fprintf(stderr, "\rreplay: frame %ld, %.1f fps   ", frames, fps);
    }
    if (final || !isatty(2))
        fputc('\n', stderr);
}

static int cmd_replay(int argc, char **argv)
{
    options o;
    int rc = parse_args(&o, argc, argv, 1);
    if (rc)
        return rc;
    rw_config cfg;
    if ((rc = load_config(&cfg, &o, argc, argv)))
        return rc;

    char err[8400];
    static rw_app app; /* large (the flight log's and the pose source's names) */
    if (rw_source_open_at(&app.src, o.input, o.start_number, err, sizeof err) != RW_OK)
        return fail(1, "%s", err);
    rw_source *src = app.src;
    int status = 0;
    if (o.start_number >= 0 && !src->sequence) {
        rw_errf(err, sizeof err, "%s: --start-number is for image sequences (frames_%%04d.png)",
                o.input);
        status = 2;
    } else if (rw_dir_check_writable(o.out_dir, err, sizeof err) != RW_OK) {
        /* before the first frame: an output directory that cannot be written */
        status = 2;
    }
    double fps = rw_app_fps(&cfg, src);
    /* the summary line says where the rate came from unless the input gave it */
    char fps_note[160] = "";
    if (cfg.fps > 0 && src->fps > 0 && fabs(cfg.fps - src->fps) > 1e-6)
        snprintf(fps_note, sizeof fps_note,
                 "; frame rate %.4g fps from --fps / [input] fps "
                 "(the input states %.4g)",
                 cfg.fps, src->fps);
    else if (cfg.fps > 0 && !(src->fps > 0))
        snprintf(fps_note, sizeof fps_note, "; frame rate %.4g fps from --fps / [input] fps",
                 cfg.fps);
    else if (!(src->fps > 0))
        snprintf(fps_note, sizeof fps_note,
                 "; frame rate %.4g fps assumed (the %s states "
                 "none; --fps sets it)",
                 fps, src->sequence ? "image sequence" : "input");
    rw_app_params par = {.name = o.input,
                         .lut_path = o.lut_path,
                         .modbus = o.modbus,
                         .flight_log = !o.no_srt && !o.tlog_path,
                         .srt_path = o.srt_path,
                         .tlog_path = o.tlog_path,
                         .tlog_offset_s = o.tlog_offset_s,
                         .config_name = o.config_path ? o.config_path : "configuration",
                         .report = 1};
    if (!status)
        status = rw_app_setup(&app, &par, &cfg, fps, err, sizeof err);
    if (status) {
        rw_app_close(&app);
        return fail(status, "%s", err);
    }
    rw_pipeline *p = app.p;

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    rw_run_info ri = {.complete = 1};
    rw_app_run_info(&app, &cfg, &ri);
    double t0 = now_s(), last = t0;
    static char read_err[1024];
    alloc_probe(1);
    while (!g_stop && (o.max_frames < 0 || ri.frames < o.max_frames)) {
        rw_frame f;
        rc = rw_source_read(src, &f);
        if (rc == RW_EEOF)
            break;
        if (rc != RW_OK) {
            snprintf(read_err, sizeof read_err, "%s", src->err[0] ? src->err : rw_strerror(rc));
            fprintf(stderr, "%sripwatch: %s\n", o.quiet ? "" : "\n", read_err);
            ri.complete = 0;
            ri.error = read_err;
            status = 3;
            break;
        }
        rw_app_follow_pose(&app, &cfg, ri.frames, fps, &ri);
        if (ri.frames == 0)
            rw_pipeline_set_background(p, &f);
        rc = rw_app_push(&app, &f);
        if (rc != RW_OK) {
            snprintf(read_err, sizeof read_err, "%s: frame %ld: %s", o.input, ri.frames + 1,
                     rw_strerror(rc));
            fprintf(stderr, "ripwatch: %s\n", read_err);
            ri.complete = 0;
            ri.error = read_err;
            status = 3;
            break;
        }
        ri.frames++;
        double t = now_s();
        if (!o.quiet && t - last > (isatty(2) ? 0.25 : 5.0)) {
            progress(src, ri.frames, t0, 0);
            last = t;
        }
    }
    alloc_probe(2);
    if (ri.frames_without_position > 0)
        fprintf(
            stderr,
            "ripwatch: %s: %ld of %ld frames had no GPS position (no fix for more than %g s): "
            "the lookup table kept the last position for them (angles and height from the log)%s\n",
            app.srt_name, ri.frames_without_position, ri.frames, RW_SRT_INTERP_MAX_S,
            ri.last_without_position ? "; the clip ends in such a gap, so the rips' positions "
                                       "are from before it"
                                     : "");
    if (g_stop) {
        ri.complete = 0;
        ri.error = "interrupted";
    }
    ri.seconds = now_s() - t0;
    if (!o.quiet && ri.frames > 0)
        progress(src, ri.frames, t0, 1);
    rw_source_close(src); /* before the outputs are written */
    app.src = src = NULL;
    rw_alertfeed *af = app.af;
    if (ri.frames > 0)
        rw_alertfeed_update(af, p); /* the alerts at the end of the clip */
    char out_err[2048];
    rw_file_remove_stale_tmp(o.out_dir);
    int wrc = rw_output_write(o.out_dir, p, &ri, out_err, sizeof out_err);
    if (wrc)
        fail(wrc, "%s", out_err);
    char where[4400];
    if (p->lut)
        snprintf(where, sizeof where, "ground plane (pose from %s)", app.pose_source);
    else
        snprintf(where, sizeof where, "image-plane directions (no camera pose)");
    fprintf(stderr,
            "ripwatch: %s: %ld frames (%ld with flow, %dx%d working) in %.2f s (%.1f fps)%s; "
            "%d rip region%s, %ld alert%s raised; shoreline %s; %s; outputs in %s%s\n",
            o.input, ri.frames, p->st.flow_frames, p->w, p->h, ri.seconds,
            ri.seconds > 0 ? ri.frames / ri.seconds : 0.0, fps_note, p->regions.n,
            p->regions.n == 1 ? "" : "s", rw_alertfeed_alerts(af)->raised_total,
            rw_alertfeed_alerts(af)->raised_total == 1 ? "" : "s",
            p->st.used_fallback ? "not found, land-side image edge used" : "found", where,
            o.out_dir, wrc ? " (NOT all written)" : "");
    char glare[300];
    if (rw_output_glare_note(p, glare, sizeof glare))
        fprintf(stderr, "ripwatch: %s: %s\n", o.input, glare);
    if (app.mb) {
        rw_modbus_feed_final(app.mb, p, status == 3 ? RW_STATE_ERROR : RW_STATE_FINISHED);
        long na = rw_alertfeed_alerts(af)->raised_total;
        if (!g_stop) { /* an interrupt during the run means quit now */
            fprintf(stderr, "ripwatch: %ld alert%s raised; serving the final state over Modbus ",
                    na, na == 1 ? "" : "s");
            if (o.hold_s < 0)
                fprintf(stderr, "until interrupted\n");
            else
                fprintf(stderr, "for %g s\n", o.hold_s);
            rw_modbus_feed_hold(app.mb, p, o.hold_s, &g_stop);
        }
    }
    rw_app_close(&app);
    if (wrc)
        return wrc;
    if (ri.frames == 0 && status == 0)
        return fail(1, "%s: no frames", o.input);
    return status;
}

/* ripwatch pose FILE.SRT: the pose per logged frame as CSV. */
static void print_pose(long frame, double t, const rw_pose *ps)
{
    double vals[6] = {ps->lat_deg, ps->lon_deg,   ps->height_m,
                      ps->yaw_deg, ps->pitch_deg, ps->roll_deg};
    printf("%ld,%.3f", frame, t);
    for (int i = 0; i < 6; i++) {
        if (isnan(vals[i]))
            printf(",");
        else
            printf(i < 2 ? ",%.7f" : ",%.2f", vals[i] == 0 ? 0.0 : vals[i]); /* no "-0.00" */
    }
    printf("\n");
}

/* ripwatch pose FLIGHT.tlog: one line per frame from the video's start to the log's end. */
static int pose_tlog(const char *path, const options *o, const rw_config *cfg)
{
    char err[1024];
    rw_tlog tl;
    if (rw_tlog_load(path, o->tlog_offset_s, cfg->mav_sysid, cfg->mav_gimbal, &tl, err,
                     sizeof err) != RW_OK)
        return fail(1, "%s", err);
    rw_app_notes(tl.notes);
    double fps = cfg->fps > 0 ? cfg->fps : cfg->fps_default;
    rw_pose def = {cfg->lat_deg, cfg->lon_deg,   cfg->height_m,
                   cfg->yaw_deg, cfg->pitch_deg, cfg->roll_deg};
    printf("frame,time_s,lat_deg,lon_deg,height_m,yaw_deg,pitch_deg,roll_deg\n");
    for (long k = 0;; k++) {
        rw_pose ps;
        rw_mav_pose_info info;
        int rc = rw_tlog_pose_at(&tl, k, fps, cfg->mav_stale_s, cfg->takeoff_height_m,
                                 cfg->water_level_m, &def, &ps, &info);
        if (rc == RW_ERANGE || rw_tlog_frame_time(&tl, k, fps) > tl.last_t - tl.first_t)
            break; /* the log's end */
        if (rc != RW_OK)
            continue;
        if (!info.has_pos)
            ps.lat_deg = ps.lon_deg = NAN;
        print_pose(k, k / fps, &ps);
    }
    rw_tlog_free(&tl);
    return 0;
}

static int cmd_pose(int argc, char **argv)
{
    if (argc < 1 || argv[0][0] == '-')
        return fail(2, "pose needs a flight log (.SRT or .tlog) (see ripwatch --help)");
    const char *path = argv[0];
    options o;
    int rc = parse_args(&o, argc - 1, argv + 1, 0);
    if (rc)
        return rc;
    rw_config cfg;
    if ((rc = load_config(&cfg, &o, argc - 1, argv + 1)))
        return rc;
    char err[1024];
    size_t pl = strlen(path);
    if (pl > 5 && !strcasecmp(path + pl - 5, ".tlog"))
        return pose_tlog(path, &o, &cfg);
    rw_srt srt;
    if (rw_srt_load(path, &srt, err, sizeof err) != RW_OK)
        return fail(1, "%s", err);
    rw_app_srt_notes(&srt);
    double fps = cfg.fps > 0 ? cfg.fps : 30;
    rw_pose def = {cfg.lat_deg, cfg.lon_deg,   cfg.height_m,
                   cfg.yaw_deg, cfg.pitch_deg, cfg.roll_deg};
    printf("frame,time_s,lat_deg,lon_deg,height_m,yaw_deg,pitch_deg,roll_deg\n");
    for (size_t k = 0; k < srt.n; k++) {
        const rw_srt_sample *sm = &srt.v[k];
        long frame = srt.timed ? lround(sm->t_start_s * fps) /* by time, as replay: not FrameCnt */
                               : (sm->frame > 0 ? sm->frame - 1 : (long)k);
        rw_pose ps;
        if (rw_srt_pose_at(&srt, frame, fps, cfg.takeoff_height_m, cfg.water_level_m, &def, &ps) !=
            RW_OK)
            continue;
        print_pose(frame, sm->has_time ? sm->t_start_s : frame / fps, &ps);
    }
    rw_srt_free(&srt);
    return 0;
}

static int cmd_config(int argc, char **argv)
{
    options o;
    int rc = parse_args(&o, argc, argv, 0);
    if (rc)
        return rc;
    if (o.markdown) {
        size_t n = rw_config_markdown(NULL, 0);
        char *buf = malloc(n + 1);
        if (!buf)
            return fail(1, "out of memory");
        rw_config_markdown(buf, n + 1);
        fputs(buf, stdout);
        free(buf);
        return 0;
    }
    rw_config cfg;
    if ((rc = load_config(&cfg, &o, argc, argv)))
        return rc;
    char buf[4096];
    rw_config_json(&cfg, buf, sizeof buf);
    printf("%s\n", buf);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    const char *cmd = argv[1];
    if (!strcmp(cmd, "--help") || !strcmp(cmd, "-h") || !strcmp(cmd, "help")) {
        usage(stdout);
        return 0;
    }
    if (!strcmp(cmd, "--version")) {
        printf("ripwatch %s\n", RW_VERSION);
        return 0;
    }
    if (!strcmp(cmd, "replay"))
        return cmd_replay(argc - 2, argv + 2);
    if (!strcmp(cmd, "config"))
        return cmd_config(argc - 2, argv + 2);
    if (!strcmp(cmd, "run"))
        return rw_cmd_run(argc - 2, argv + 2);
    if (!strcmp(cmd, "pose"))
        return cmd_pose(argc - 2, argv + 2);
    return fail(2, "unknown command '%s' (see ripwatch --help)", cmd);
}
