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
#include <time.h>
#include <unistd.h>

#include "rw_alertfeed.h"
#include "rw_cfgfile.h"
#include "rw_config.h"
#include "rw_cv.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_geo.h"
#include "rw_live.h"
#include "rw_log.h"
#include "rw_georip.h"
#include "rw_lutbuild.h"
#include "rw_lutsetup.h"
#include "rw_modbus.h"
#include "rw_output.h"
#include "rw_pipeline.h"
#include "rw_pnm.h"
#include "rw_source.h"
#include "rw_srt.h"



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
    fprintf(f,
            "usage: ripwatch replay INPUT [options]   detect rips in a recorded clip\n"
            "       ripwatch config [--config FILE] [--set S.K=V]... [--markdown]\n"
            "       ripwatch pose FLIGHT.SRT [--config FILE]\n"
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
            "  heatmap.png     the likelihood as a colour map over the first frame\n"
            "  current.png     the mean current as arrows, coloured by its evidence\n"
            "  drifters.png    virtual drifters carried 120 s by the mean current\n"
            "  timex.png       the time-averaged foam and its gaps along the shore\n"
            "  rips.json       the rip regions (evidence, mean current), every alert\n"
            "                  of the run, and the parameters used\n"
            "  rips.geojson    the rip regions as polygons (with a camera pose)\n"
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
            "\n"
            "exit status: 0 ok, 1 bad input file or device, 2 bad usage or configuration\n"
            "(an output directory that cannot be created or written is found before the\n"
            "first frame), 3 input ended with an error (outputs written), 4 outputs could\n"
            "not be written.\n");
}

typedef struct {
    const char *input, *config_path, *out_dir, *lut_path, *srt_path;
    long max_frames;
    long start_number; /* --start-number N, -1 = find it */
    int quiet, markdown, no_srt;
    const char *modbus; /* --modbus DEVICE | tcp:HOST:PORT */
    double hold_s;      /* --hold SECONDS (< 0: until interrupted) */
} options;

static int fail(int code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "ripwatch: ");
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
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
        else if (strcmp(a, "--modbus") == 0 && has_val)
            o->modbus = argv[++i];
        else if (strcmp(a, "--hold") == 0 && has_val) {
            char *end;
            o->hold_s = strtod(argv[++i], &end);
            has_hold = 1;
            if (*end || end == argv[i] || !(o->hold_s >= 0 && o->hold_s <= 1e7))
                return fail(2, "--hold needs seconds (0 or more), got '%s'", argv[i]);
        }
        else if ((strcmp(a, "--set") == 0 || strcmp(a, "--step") == 0 ||
                  strcmp(a, "--window") == 0 || strcmp(a, "--fps") == 0) && has_val)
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
                  !strcmp(a, "--step") || !strcmp(a, "--window") || !strcmp(a, "--max-frames")))
            return fail(2, "%s needs a value (see ripwatch --help)", a);
        else
            return fail(2, "unknown argument '%s' (see ripwatch --help)", a);
    }
    if (need_input && !o->input)
        return fail(2, "replay needs an INPUT (see ripwatch --help)");
    if (has_hold && !o->modbus)
        return fail(2, "--hold needs --modbus (see ripwatch --help)");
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

/* The flight log's notes (gaps in the fix, FrameCnt restarts, style
 * changes), one line each. */
static void print_srt_notes(const rw_srt *s)
{
    for (const char *p = s->notes; *p;) {
        const char *e = strchr(p, '\n');
        int n = e ? (int)(e - p) : (int)strlen(p);
        fprintf(stderr, "ripwatch: %.*s\n", n, p);
        p += n + (e != NULL);
    }
}

static int pose_differs(const rw_pose *a, const rw_pose *b)
{
    double dlat = (a->lat_deg - b->lat_deg) * 111000.0, dlon = (a->lon_deg - b->lon_deg) * 111000.0;
    return hypot(dlat, dlon) > 0.5 || fabs(a->height_m - b->height_m) > 0.3 ||
           fabs(remainder(a->yaw_deg - b->yaw_deg, 360.0)) > 0.2 ||
           fabs(a->pitch_deg - b->pitch_deg) > 0.2 || fabs(a->roll_deg - b->roll_deg) > 0.2;
}

/* Geometry set-up of a replay: a table from a file or built from the
 * configuration and the flight log. */
typedef struct {
    rw_intrinsics in;
    rw_pose pose;
    rw_srt srt;
    int have_srt;
    char srt_name[4096];
    char pose_source[4200];
    rw_lutbuild *builder;
    int building, slot; /* slot in use */
    long rebuilds;
} geometry;

static int setup_geometry(geometry *g, const options *o, const rw_config *cfg, rw_source *src,
                          int *ground)
{
    memset(g, 0, sizeof *g);
    *ground = 0;
    char err[1024];
    if (!o->no_srt) {
        const char *srt = o->srt_path;
        if (!srt && find_srt(o->input, g->srt_name, sizeof g->srt_name))
            srt = g->srt_name;
        if (srt) {
            if (srt != g->srt_name)
                snprintf(g->srt_name, sizeof g->srt_name, "%s", srt);
            int lrc = rw_srt_load(g->srt_name, &g->srt, err, sizeof err);
            if (lrc == RW_EUNSUP) /* a log without any position: say so, use what there is */
                fprintf(stderr, "ripwatch: %s; %s\n", err,
                        o->lut_path               ? "the pose comes from the lookup table"
                        : rw_config_has_pose(cfg) ? "the pose comes from the configuration"
                                                  : "working in the image plane");
            else if (lrc != RW_OK)
                return fail(1, "%s", err);
            else {
                g->have_srt = 1;
                print_srt_notes(&g->srt);
            }
        }
    }
    if (o->lut_path) {
        *ground = 1;
        snprintf(g->pose_source, sizeof g->pose_source, "lookup table %s", o->lut_path);
        return 0;
    }
    if (!rw_config_has_pose(cfg) && !g->have_srt)
        return 0; /* image plane */
    /* A pose from the config; the flight log's first frame overrides it. */
    rw_config c2 = *cfg;
    if (g->have_srt && !rw_config_has_pose(&c2)) {
        /* the log must supply position and height; angles may come from it */
        c2.lat_deg = c2.lon_deg = 0;
        c2.height_m = 1;
        if (isnan(c2.yaw_deg))
            c2.yaw_deg = 0;
        if (isnan(c2.pitch_deg))
            c2.pitch_deg = -90;
    }
    int rc = rw_config_camera(&c2, src->width, src->height, &g->in, &g->pose, err, sizeof err);
    if (rc == RW_OK && cfg->cam_width && cfg->cam_width != src->width)
        fprintf(stderr, "ripwatch: %s is %dx%d, [camera] says %dx%d: the intrinsics are scaled "
                        "to the video\n",
                o->input, src->width, src->height, cfg->cam_width, cfg->cam_height);
    if (rc == RW_EKEY && g->have_srt && !o->srt_path && !rw_config_has_pose(cfg)) {
        /* A log found beside the video, but no camera to go with it: say so
         * and carry on in the image plane rather than refuse the clip. */
        fprintf(stderr, "ripwatch: %s: flight log found, but %s; working in the image plane\n",
                g->srt_name, err);
        rw_srt_free(&g->srt);
        g->have_srt = 0;
        return 0;
    }
    if (rc != RW_OK)
        return fail(2, "%s: %s", o->config_path ? o->config_path : "configuration", err);
    if (g->have_srt) {
        rw_pose def = g->pose, first;
        double fps = src->fps > 0 ? src->fps : cfg->fps_default;
        if (rw_srt_pose_at(&g->srt, 0, fps, cfg->takeoff_height_m, cfg->water_level_m, &def,
                           &first) != RW_OK)
            return fail(1, "%s: no pose for the first frame", g->srt_name);
        for (size_t k = 0; isnan(first.lat_deg) && k < g->srt.n; k++)
            if (g->srt.v[k].has_pos) { /* no fix at the start: the table starts at the first one */
                first.lat_deg = g->srt.v[k].lat_deg;
                first.lon_deg = g->srt.v[k].lon_deg;
            }
        g->pose = first;
        snprintf(g->pose_source, sizeof g->pose_source, "flight log %s", g->srt_name);
    } else {
        snprintf(g->pose_source, sizeof g->pose_source, "config");
    }
    *ground = 1;
    return 0;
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

    char err[1024];
    rw_source *src;
    if (rw_source_open_at(&src, o.input, o.start_number, err, sizeof err) != RW_OK)
        return fail(1, "%s", err);
    if (o.start_number >= 0 && !src->sequence) {
        rw_source_close(src);
        return fail(2, "%s: --start-number is for image sequences (frames_%%04d.png)", o.input);
    }
    /* before the first frame: an output directory that cannot be written */
    if (rw_dir_check_writable(o.out_dir, err, sizeof err) != RW_OK) {
        rw_source_close(src);
        return fail(2, "%s", err);
    }
    double fps = cfg.fps > 0 ? cfg.fps : (src->fps > 0 ? src->fps : cfg.fps_default);
    /* the summary line says where the rate came from unless the input gave it */
    char fps_note[160] = "";
    if (cfg.fps > 0 && src->fps > 0 && fabs(cfg.fps - src->fps) > 1e-6)
        snprintf(fps_note, sizeof fps_note, "; frame rate %.4g fps from --fps / [input] fps "
                 "(the input states %.4g)", cfg.fps, src->fps);
    else if (cfg.fps > 0 && !(src->fps > 0))
        snprintf(fps_note, sizeof fps_note, "; frame rate %.4g fps from --fps / [input] fps",
                 cfg.fps);
    else if (!(src->fps > 0))
        snprintf(fps_note, sizeof fps_note, "; frame rate %.4g fps assumed (the %s states "
                 "none; --fps sets it)", fps, src->sequence ? "image sequence" : "input");
    geometry geo;
    int ground;
    if ((rc = setup_geometry(&geo, &o, &cfg, src, &ground))) {
        rw_source_close(src);
        if (geo.have_srt)
            rw_srt_free(&geo.srt);
        return rc;
    }
    cfg.ground_mode = ground;
    int auto_step = cfg.step == 0;
    double gsd = 0;
    if (ground && o.lut_path)
        rw_auto_step_for_lut_file(&cfg, o.lut_path, fps, &gsd);
    else if (ground)
        rw_auto_step_for_camera(&cfg, &geo.in, &geo.pose, fps, &gsd);
    else {
        cfg.step = rw_config_auto_step(&cfg, 0, fps);
        cfg.flow_memory_s = rw_config_auto_memory(&cfg, 0, fps);
    }
    size_t need = rw_pipeline_need(&cfg, src->width, src->height, fps);
    rw_log(RW_LOG_DEBUG, "%s: one block of %.1f MB for %dx%d input", o.input, need / 1e6,
           src->width, src->height);
    void *block = need ? malloc(need) : NULL;
    if (!block) {
        rw_source_close(src);
        return fail(1, "%s: cannot allocate %zu bytes for %dx%d frames", o.input, need,
                    src->width, src->height);
    }
    rw_pipeline *p;
    rc = rw_pipeline_init(&p, block, need, &cfg, src->width, src->height, fps);
    if (rc != RW_OK) {
        free(block);
        rw_source_close(src);
        return fail(2, "cannot set up the pipeline: %s", rw_strerror(rc));
    }
    int status = 0;
    if (ground && o.lut_path) {
        if (rw_lut_setup_file(p, o.lut_path, err, sizeof err) != RW_OK)
            status = fail(1, "%s: %s", o.lut_path, err);
    } else if (ground) {
        if (rw_lut_setup_build(p, &geo.in, &geo.pose, &geo.builder, err, sizeof err) != RW_OK)
            status = fail(2, "cannot build the lookup table: %s", err);
    }
    if (status) {
        rw_lutbuild_free(geo.builder);
        if (geo.have_srt)
            rw_srt_free(&geo.srt);
        free(block);
        rw_source_close(src);
        return status;
    }

    rw_alertfeed *af = NULL;
    rw_modbus_feed *mb = NULL;
    if (rw_alertfeed_start(&af, p) != RW_OK ||
        (o.modbus && rw_modbus_feed_start(&mb, o.modbus, p, af, err, sizeof err) != RW_OK)) {
        if (!af)
            snprintf(err, sizeof err, "%s: cannot allocate the alert tracker", o.input);
        rw_alertfeed_stop(af);
        rw_lutbuild_free(geo.builder);
        if (geo.have_srt)
            rw_srt_free(&geo.srt);
        free(block);
        rw_source_close(src);
        return fail(2, "%s", err);
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    rw_run_info ri = {.input = o.input, .complete = 1,
                      .pose_source = ground ? geo.pose_source : NULL, .step_auto = auto_step,
                      .gsd_m = gsd, .sequence = src->sequence, .start_number = src->start_number,
                      .fps_source = cfg.fps > 0 ? "config" : (src->fps > 0 ? "input" : "default")};
    double t0 = now_s(), last = t0;
    static char read_err[1024];
    int per_frame_pose = geo.have_srt && geo.builder && !o.lut_path;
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
        if (per_frame_pose) {
            /* The flight log's pose for this frame: when it has moved, build a
             * new table into the other slot a few rows per frame, then swap. */
            rw_pose want;
            if (rw_srt_pose_at(&geo.srt, ri.frames, fps, cfg.takeoff_height_m, cfg.water_level_m,
                               &geo.pose, &want) == RW_OK) {
                /* no position (a gap in the fix longer than RW_SRT_INTERP_MAX_S):
                 * the table keeps its position and follows the log's angles and
                 * height; such frames are counted and reported */
                ri.last_without_position = isnan(want.lat_deg);
                ri.frames_without_position += ri.last_without_position;
                /* alerts from a held position carry none (never a wrong one) */
                rw_alertfeed_set_position_known(af, !ri.last_without_position);
                if (ri.last_without_position) {
                    want.lat_deg = p->lut->pose.lat_deg;
                    want.lon_deg = p->lut->pose.lon_deg;
                }
                if (!geo.building && pose_differs(&want, &p->lut->pose)) {
                    if (rw_lutbuild_start(geo.builder, rw_pipeline_lut_slot(p, 1 - geo.slot),
                                          &geo.in, &want) == RW_OK)
                        geo.building = 1;
                }
                if (geo.building) {
                    int s2 = rw_lutbuild_step(geo.builder, cfg.lut_rows_per_frame, err, sizeof err);
                    if (s2 != 0) {
                        geo.building = 0;
                        if (s2 == 1 && rw_pipeline_use_lut(p, 1 - geo.slot) == RW_OK) {
                            geo.slot = 1 - geo.slot;
                            ri.lut_rebuilds++;
                        }
                    }
                }
            }
        }
        if (ri.frames == 0)
            rw_pipeline_set_background(p, &f);
        rw_modbus_feed_before_frame(mb, p); /* settings written over the link */
        rc = rw_pipeline_push(p, &f);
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
        rw_modbus_feed_after_frame(mb, p, rw_alertfeed_after_frame(af, p));
        double t = now_s();
        if (!o.quiet && t - last > (isatty(2) ? 0.25 : 5.0)) {
            progress(src, ri.frames, t0, 0);
            last = t;
        }
    }
    alloc_probe(2);
    if (ri.frames_without_position > 0)
        fprintf(stderr, "ripwatch: %s: %ld of %ld frames had no GPS position (no fix for more than %g s): "
                        "the lookup table kept the last position for them (angles and height from the log)%s\n",
                geo.srt_name, ri.frames_without_position, ri.frames, RW_SRT_INTERP_MAX_S,
                ri.last_without_position ? "; the clip ends in such a gap, so the rips' positions "
                                           "are from before it" : "");
    if (g_stop) {
        ri.complete = 0;
        ri.error = "interrupted";
    }
    ri.seconds = now_s() - t0;
    if (!o.quiet && ri.frames > 0)
        progress(src, ri.frames, t0, 1);
    rw_source_close(src);
    if (ri.frames > 0)
        rw_alertfeed_update(af, p); /* the alerts at the end of the clip */
    ri.alerts = af;
    char out_err[2048];
    rw_file_remove_stale_tmp(o.out_dir);
    int wrc = rw_output_write(o.out_dir, p, &ri, out_err, sizeof out_err);
    if (wrc)
        fail(wrc, "%s", out_err);
    char where[4400];
    if (p->lut)
        snprintf(where, sizeof where, "ground plane (pose from %s)", geo.pose_source);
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
    if (mb) {
        rw_modbus_feed_final(mb, p, status == 3 ? RW_STATE_ERROR : RW_STATE_FINISHED);
        long na = rw_alertfeed_alerts(af)->raised_total;
        if (!g_stop) { /* an interrupt during the run means quit now */
            fprintf(stderr, "ripwatch: %ld alert%s raised; serving the final state over Modbus ",
                    na, na == 1 ? "" : "s");
            if (o.hold_s < 0)
                fprintf(stderr, "until interrupted\n");
            else
                fprintf(stderr, "for %g s\n", o.hold_s);
            rw_modbus_feed_hold(mb, p, o.hold_s, &g_stop);
        }
        rw_modbus_feed_stop(mb);
    }
    rw_alertfeed_stop(af);
    rw_lutbuild_free(geo.builder);
    if (geo.have_srt)
        rw_srt_free(&geo.srt);
    free(block);
    if (wrc)
        return wrc;
    if (ri.frames == 0 && status == 0)
        return fail(1, "%s: no frames", o.input);
    return status;
}

/* ripwatch pose FILE.SRT: the pose per logged frame as CSV. */
static int cmd_pose(int argc, char **argv)
{
    if (argc < 1 || argv[0][0] == '-')
        return fail(2, "pose needs a flight log (.SRT) (see ripwatch --help)");
    const char *path = argv[0];
    options o;
    int rc = parse_args(&o, argc - 1, argv + 1, 0);
    if (rc)
        return rc;
    rw_config cfg;
    if ((rc = load_config(&cfg, &o, argc - 1, argv + 1)))
        return rc;
    char err[1024];
    rw_srt srt;
    if (rw_srt_load(path, &srt, err, sizeof err) != RW_OK)
        return fail(1, "%s", err);
    print_srt_notes(&srt);
    double fps = cfg.fps > 0 ? cfg.fps : 30;
    rw_pose def = {cfg.lat_deg, cfg.lon_deg, cfg.height_m, cfg.yaw_deg, cfg.pitch_deg, cfg.roll_deg};
    printf("frame,time_s,lat_deg,lon_deg,height_m,yaw_deg,pitch_deg,roll_deg\n");
    for (size_t k = 0; k < srt.n; k++) {
        const rw_srt_sample *sm = &srt.v[k];
        long frame = srt.timed ? lround(sm->t_start_s * fps) /* by time, as replay: not FrameCnt */
                               : (sm->frame > 0 ? sm->frame - 1 : (long)k);
        rw_pose ps;
        if (rw_srt_pose_at(&srt, frame, fps, cfg.takeoff_height_m, cfg.water_level_m, &def, &ps) !=
            RW_OK)
            continue;
        double vals[6] = {ps.lat_deg, ps.lon_deg, ps.height_m, ps.yaw_deg, ps.pitch_deg, ps.roll_deg};
        printf("%ld,%.3f", frame, sm->has_time ? sm->t_start_s : frame / fps);
        for (int i = 0; i < 6; i++) {
            if (isnan(vals[i]))
                printf(",");
            else
                printf(i < 2 ? ",%.7f" : ",%.2f", vals[i]);
        }
        printf("\n");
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
