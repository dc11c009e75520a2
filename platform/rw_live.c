/* rw_live.c - `ripwatch run`: capture, sliding window, snapshots, signals,
 * reconnects, systemd notifications (see rw_live.h). */
#include "rw_live.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rw_alertfeed.h"
#include "rw_app.h"
#include "rw_calib.h"
#include "rw_cfgfile.h"
#include "rw_config.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_libcamera.h"
#include "rw_log.h"
#include "rw_mavlink.h"
#include "rw_modbus.h"
#include "rw_output.h"
#include "rw_pipeline.h"
#include "rw_sdnotify.h"
#include "rw_source.h"
#include "rw_v4l2.h"
#include "rw_y4m.h"

#define LIVE_DEFAULT_WINDOW_S 60.0

static volatile sig_atomic_t g_stop, g_reload;

/* Allocation probe: defined only by tests/support/malloc_count.c
 * (LD_PRELOAD, tests/e2e/no_alloc.sh), which counts the allocations made
 * inside the frame loop; a no-op otherwise. */
extern void rw_alloc_probe(int phase) __attribute__((weak));

static void alloc_probe(int phase)
{
    if (rw_alloc_probe)
        rw_alloc_probe(phase);
}

static void on_stop(int sig)
{
    (void)sig;
    g_stop = 1;
}

static void on_hup(int sig)
{
    (void)sig;
    g_reload = 1;
}

static double mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void sleep_s(double s)
{
    if (s <= 0)
        return;
    struct timespec ts = {(time_t)s, (long)((s - floor(s)) * 1e9)};
    nanosleep(&ts, NULL); /* a signal cuts it short: fine */
}

double rw_live_backoff(int attempt, double max_s)
{
    double s = 0.5;
    for (int i = 0; i < attempt && s < max_s; i++)
        s *= 2;
    return s < max_s ? s : max_s;
}

typedef enum { SRC_CAMERA, SRC_STDIN, SRC_FILE } src_kind;

/* Raised alerts whose clearing the link is yet to announce (the tracker holds
 * fewer: [alerts] max plus the observations of an update). */
#define RW_TOLD_MAX 512

typedef struct {
    /* command line */
    const char *config_path, *source_opt, *out_opt, *lut_path;
    const char *modbus;  /* --modbus DEVICE | tcp:HOST:PORT */
    const char *mavlink; /* --mavlink SPEC */
    double duration_s;
    long max_frames;
    int argc;
    char **argv;
    /* state */
    rw_config cfg;
    char source[256], out_dir[256];
    src_kind kind;
    rw_app app; /* the source, the pipeline and its table, the alert feed and the Modbus link */
    int in_w, in_h;
    double fps;
    long frames, dropped_prev, dropped_total, reconnects, snapshots;
    int fail_attempt;
    double next_open;
    char src_error[800]; /* the last source error, "" while it works */
    /* how the run ended, for the last status.json: NULL while it runs, else
     * "ended" (the stream or file came to its end, or failed) or "stopped"
     * (a signal, --duration, --max-frames), and why */
    const char *end_state;
    char end_reason[800];
    /* processing time per frame since the last snapshot (status.json) */
    double proc_wall_s, proc_cpu_s;
    long proc_frames;
    /* the MAVLink link (NULL: none), the pose it gave (rebuilds, frames
     * without a position) and the alerts announced on it */
    rw_mav_link *mav;
    rw_run_info pose_ri;
    int pose_stale;             /* the last frame's pose was stale */
    uint16_t told[RW_TOLD_MAX]; /* ids of the raised alerts announced and not yet cleared */
    int n_told;
    char link_error[512]; /* the link's last fault as logged, "" none */
    /* the start-up calibration: the first frames captured (copies, one
     * block, fed to the run's pipeline too, ahead of the source's next),
     * what was tried and chosen, and that as JSON (NULL: none was made) */
    rw_app_calib calib;
    rw_frame held[RW_APP_CALIB_FRAMES];
    uint8_t *held_mem;
    int n_held, next_held;
    double calib_fps;
    const char *calib_json;
    char calib_text[1536];
} live;

static double thread_cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void usage(FILE *f)
{
    fprintf(
        f, "usage: ripwatch run [--config FILE] [--source NAME] [--out DIR] [options]\n"
           "\n"
           "Live mode: reads frames from NAME ([live] source), keeps the rip likelihood of\n"
           "the last [fusion] window_s seconds (60 when it is 0), and every [live]\n"
           "snapshot_s writes likelihood.pgm, heatmap.png (over the latest frame),\n"
           "rips.json, rips.geojson (with a camera pose) and status.json into DIR\n"
           "([live] out_dir), each atomically. Runs until SIGTERM/SIGINT (a last snapshot is\n"
           "written), the end of a stream or file, or --duration. SIGHUP re-reads the\n"
           "configuration; a bad one is refused and the old one kept.\n"
           "\n"
           "sources:\n"
           "  v4l2:/dev/video0   V4L2 capture ([v4l2] width, height, fps, format, buffers)\n"
           "  libcamera:0        the first libcamera camera (Raspberry Pi camera modules)\n"
           "  file:PATH, PATH    a recording (.y4m, or any video OpenCV decodes)\n"
           "  -                  a Y4M stream on standard input, e.g.\n"
           "                     ffmpeg -i rtsp://... -f yuv4mpegpipe - | ripwatch run --source -\n"
           "A camera that fails is reopened with back-off; the window carries on.\n"
           "\n"
           "options:\n"
           "  --config FILE     INI configuration (keys: docs/config.md)\n"
           "  --source NAME     overrides [live] source\n"
           "  --out DIR         overrides [live] out_dir\n"
           "  --set S.K=V       override one configuration key (kept across SIGHUP)\n"
           "  --window SECONDS  same as --set fusion.window_s=SECONDS\n"
           "  --lut FILE        a lookup table from ripwatch-lut (else the config's pose)\n"
           "  --modbus DEV      serve alerts, the heatmap and settings over Modbus RTU on\n"
           "                    serial device DEV, or Modbus TCP with tcp:HOST:PORT\n"
           "                    (docs/modbus.md)\n"
           "  --mavlink SPEC    the pose from the autopilot and the alerts to the ground\n"
           "                    station over MAVLink: serial:DEVICE:BAUD, udp:HOST:PORT\n"
           "                    (listen) or udpout:HOST:PORT ([mavlink] link;\n"
           "                    docs/mavlink.md)\n"
           "  --fps F           frame rate (same as --set input.fps=F) for sources that\n"
           "                    state none (image sequences; [input] fps_default otherwise)\n"
           "  --duration S      stop after S seconds\n"
           "  --max-frames N    stop after N frames\n"
           "  -v, --verbose     debug lines too, FFmpeg's own among them\n"
           "Working size: unless input.max_side is set (file or --set), the first 10 frames\n"
           "are timed through the pipeline at max_side 480, 360, 240 ([run]\n"
           "calibrate_max_side, 480 by default, and the sizes of 960, 720, 480, 360, 240\n"
           "below it, never above the input's size), largest first,\n"
           "and the largest whose time per frame is at most [run] calibrate_load (0.7) of\n"
           "the frame interval is kept (a frame's time: its own, the last 6 of them, with\n"
           "the flow between neighbouring frames, plus its share of one region update,\n"
           "which runs every alerts.update_frames frames, timed with every cell that has\n"
           "samples computing its statistics: 'T ms (push + region update / frames)');\n"
           "one log line gives the times and the choice,\n"
           "status.json and rips.json's \"working\" record them; those frames are then the\n"
           "run's first. [run] calibrate = 0 turns it off; with --lut the table's size\n"
           "holds. ripwatch replay never calibrates: its outputs do not depend on the\n"
           "machine.\n"
           "Logs go to stderr, one line per event with its level (journald keeps them).\n"
           "status.json's state: capturing, reconnecting; at the end ended (the stream or\n"
           "file came to its end or failed) or stopped (signal, --duration, --max-frames),\n"
           "with the reason.\n"
           "exit status: 0 stopped cleanly (also at the end of a stream), 1 bad input or\n"
           "device, 2 bad usage or configuration (an output directory that cannot be\n"
           "created or written among them), 4 the last snapshot could not be written.\n");
}

static int parse_args(live *L, int argc, char **argv)
{
    L->duration_s = -1;
    L->max_frames = -1;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        int hv = i + 1 < argc;
        if (!strcmp(a, "--config") && hv)
            L->config_path = argv[++i];
        else if (!strcmp(a, "--source") && hv)
            L->source_opt = argv[++i];
        else if (!strcmp(a, "--out") && hv)
            L->out_opt = argv[++i];
        else if (!strcmp(a, "--lut") && hv)
            L->lut_path = argv[++i];
        else if (!strcmp(a, "--modbus") && hv)
            L->modbus = argv[++i];
        else if (!strcmp(a, "--mavlink") && hv)
            L->mavlink = argv[++i];
        else if (!strcmp(a, "--duration") && hv) {
            char *end;
            L->duration_s = strtod(argv[++i], &end);
            if (*end || !(L->duration_s > 0))
                return rw_log(RW_LOG_ERROR, "--duration needs seconds > 0, got '%s'", argv[i]), 2;
        } else if (!strcmp(a, "--max-frames") && hv) {
            char *end;
            L->max_frames = strtol(argv[++i], &end, 10);
            if (*end || L->max_frames < 1)
                return rw_log(RW_LOG_ERROR, "--max-frames needs a positive integer, got '%s'",
                              argv[i]),
                       2;
        } else if ((!strcmp(a, "--set") || !strcmp(a, "--window") || !strcmp(a, "--step") ||
                    !strcmp(a, "--fps")) &&
                   hv)
            i++; /* rw_config_load reads these */
        else if (!strcmp(a, "--verbose") || !strcmp(a, "-v"))
            rw_log_set_level(RW_LOG_DEBUG);
        else if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            exit(0);
        } else {
            rw_log(RW_LOG_ERROR, "run: %s '%s' (see ripwatch run --help)",
                   a[0] == '-' && !hv ? "missing value for" : "unknown argument", a);
            return 2;
        }
    }
    L->argc = argc;
    L->argv = argv;
    return 0;
}

/* Defaults, the file, the command line; a live window. */
static int load(live *L, rw_config *c, char *err, size_t errlen)
{
    int rc = rw_config_load(c, L->config_path, L->argc, L->argv, err, errlen);
    if (rc != RW_OK)
        return rc;
    if (c->window_s <= 0)
        c->window_s = LIVE_DEFAULT_WINDOW_S;
    return RW_OK;
}

static void v4l2_params_of(const rw_config *c, rw_v4l2_params *vp)
{
    rw_v4l2_default_params(vp);
    vp->width = c->cap_width;
    vp->height = c->cap_height;
    vp->fps = c->cap_fps;
    vp->format = c->cap_format; /* RW_CAPFMT_* and RW_V4L2_* share their order */
    vp->buffers = c->cap_buffers;
    vp->timeout_ms = (int)(c->cap_timeout_s * 1000 + 0.5);
}

static int open_source(live *L, char *err, size_t errlen)
{
    rw_v4l2_params vp;
    v4l2_params_of(&L->cfg, &vp);
    const char *n = L->source;
    if (!strncmp(n, "v4l2:", 5))
        return rw_source_open_v4l2(&L->app.src, n + 5, &vp, err, errlen);
    if (!strncmp(n, "libcamera:", 10))
        return rw_source_open_libcamera(&L->app.src, n + 10, &vp, err, errlen);
    return rw_source_open(&L->app.src, n, err, errlen);
}

static long source_dropped(const rw_source *s)
{
    long d = rw_v4l2_dropped(s);
    if (d < 0)
        d = rw_libcamera_dropped(s);
    return d < 0 ? 0 : d;
}

/* Replace the pipeline (the window restarts). On failure the old one stays. */
static int rebuild(live *L, const rw_config *cfg, int w, int h, double fps, const char *why)
{
    char err[800];
    int rc = rw_app_rebuild(&L->app, cfg, w, h, fps, err, sizeof err);
    if (rc) {
        rw_log(RW_LOG_ERROR, "%s: %s; keeping the previous pipeline", why, err);
        return rc;
    }
    rw_pipeline *p = L->app.p;
    L->in_w = w;
    L->in_h = h;
    L->fps = fps;
    rw_log(RW_LOG_INFO,
           "%s: pipeline rebuilt for %dx%d at %.4g fps, window %.4g s (%d frames); "
           "the likelihood window restarts",
           why, w, h, fps, p->cfg.window_s, p->window_frames);
    return RW_OK;
}

static const char *state_text(const live *L)
{
    if (L->end_state)
        return L->end_state;
    return L->app.src ? "capturing" : (L->src_error[0] ? "reconnecting" : "stopped");
}

/* s as a JSON string, quotes included, or null when s is empty. */
static void json_text(char *out, size_t len, const char *s)
{
    if (!*s) {
        snprintf(out, len, "null");
        return;
    }
    size_t o = 0;
    out[o++] = '"';
    for (; *s && o + 8 < len; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            o += (size_t)snprintf(out + o, len - o, "\\%c", c);
        else if (c < 0x20)
            o += (size_t)snprintf(out + o, len - o, "\\u%04x", c);
        else
            out[o++] = (char)c;
    }
    out[o++] = '"';
    out[o] = '\0';
}

static int write_status(const live *L, double uptime)
{
    char path[600], buf[6656];
    snprintf(path, sizeof path, "%s/status.json", L->out_dir);
    char esc[900], why[900];
    json_text(esc, sizeof esc, L->src_error);
    json_text(why, sizeof why, L->end_state ? L->end_reason : "");
    char mav[1400] = "";
    if (L->mav) {
        rw_mav_link_status st;
        rw_mav_link_status_get(L->mav, &st);
        char me[700], age[32], rtt[32];
        json_text(me, sizeof me, st.error);
        snprintf(age, sizeof age, isnan(st.pos_age_s) ? "null" : "%.2f", st.pos_age_s);
        snprintf(rtt, sizeof rtt, isnan(st.rtt_s) ? "null" : "%.4f", st.rtt_s);
        snprintf(mav, sizeof mav,
                 ", \"mavlink\": {\"link\": \"%s\", \"open\": %s, \"connected\": %s, "
                 "\"sysid\": %d, \"pose\": \"%s\", \"pose_age_s\": %s, \"clock\": \"%s\", "
                 "\"rtt_s\": %s, \"gimbal\": \"%s\", \"gimbal_setpoint\": %s, \"messages\": %ld, "
                 "\"bad_crc\": %ld, \"bad_bytes\": %ld, \"lost\": %ld, \"reboots\": %ld, "
                 "\"reopens\": %ld, \"texts_sent\": %ld, \"texts_dropped\": %ld, "
                 "\"lut_rebuilds\": %ld, \"frames_without_position\": %ld, \"error\": %s}",
                 L->mavlink, st.open ? "true" : "false", st.connected ? "true" : "false", st.sysid,
                 L->pose_stale ? "stale" : "ok", age, st.clock, rtt, st.gimbal,
                 st.gimbal_setpoint ? "true" : "false", st.msgs, st.bad_crc, st.bad_bytes, st.lost,
                 st.reboots, st.reopens, st.texts_sent, st.texts_dropped, L->pose_ri.lut_rebuilds,
                 L->pose_ri.frames_without_position, me);
    }
    int n = snprintf(buf, sizeof buf,
                     "{\"version\": \"%s\", \"source\": \"%s\", \"state\": \"%s\", \"reason\": %s, "
                     "\"error\": %s, "
                     "\"uptime_s\": %.1f, \"frames\": %ld, \"dropped\": %ld, \"reconnects\": %ld, "
                     "\"snapshots\": %ld, \"window_s\": %.4g, \"window_frames\": %d, "
                     "\"regions\": %d, \"glare_sea_fraction\": %.3f, \"frame_ms\": %.4f, "
                     "\"frame_cpu_ms\": %.4f, "
                     "\"working\": {\"width\": %d, \"height\": %d, \"max_side\": %d, "
                     "\"chosen\": \"%s\"%s%s}%s}\n",
                     RW_VERSION, L->source, state_text(L), why, esc, uptime, L->frames,
                     L->dropped_total, L->reconnects, L->snapshots + 1, L->app.p->cfg.window_s,
                     L->app.p->window_frames, L->app.p->regions.n, L->app.p->st.glare_cover,
                     L->proc_frames ? 1e3 * L->proc_wall_s / L->proc_frames : 0.0,
                     L->proc_frames ? 1e3 * L->proc_cpu_s / L->proc_frames : 0.0, L->app.p->w,
                     L->app.p->h, L->app.p->cfg.max_side, L->calib_json ? "calibration" : "config",
                     L->calib_json ? ", \"calibration\": " : "", L->calib_json ? L->calib_json : "",
                     mav);
    return rw_file_write_atomic(path, buf, (size_t)n);
}

static int snapshot(live *L, double t0)
{
    /* complete: a camera that is there, a stream or file that has not failed */
    int complete = L->kind == SRC_CAMERA ? L->app.src != NULL : !L->src_error[0];
    rw_run_info ri = {.frames = L->frames,
                      .complete = complete,
                      .error = L->src_error[0] ? L->src_error : NULL,
                      .seconds = mono() - t0};
    rw_app_run_info(&L->app, &L->cfg, &ri);
    ri.lut_rebuilds = L->pose_ri.lut_rebuilds;
    ri.frames_without_position = L->pose_ri.frames_without_position;
    ri.last_without_position = L->pose_ri.last_without_position;
    ri.calibration = L->calib_json;
    /* One line per failure, and none more while the same fault repeats (a
     * full disk fails every snapshot). */
    char err[2048];
    int rc = rw_output_write(L->out_dir, L->app.p, &ri, err, sizeof err);
    if (rc == 0 && (rc = write_status(L, mono() - t0)) != RW_OK) {
        rw_errf(err, sizeof err, "%s/status.json: %s", L->out_dir, rw_strerror(rc));
        rc = 4;
    }
    if (rc) {
        rw_log_limited(RW_LOG_ERROR, "snapshot",
                       "%s; snapshot not written (the previous one stays)", err);
        return rc;
    }
    rw_log_resolved("snapshot", "%s: snapshots written again", L->out_dir);
    char glare[300];
    if (rw_output_glare_note(L->app.p, glare, sizeof glare))
        rw_log_limited(RW_LOG_WARN, "glare", "%s: %s", L->source, glare);
    else if (L->app.p->st.glare_cover < 0.5 * L->app.p->cfg.glare_warn)
        rw_log_resolved("glare", "%s: sun glitter now over %.0f %% of the sea in view", L->source,
                        100 * L->app.p->st.glare_cover);
    L->snapshots++;
    L->proc_wall_s = L->proc_cpu_s = 0;
    L->proc_frames = 0;
    rw_log(RW_LOG_DEBUG, "snapshot %ld: %ld frames, %d regions", L->snapshots, L->frames,
           L->app.p->regions.n);
    rw_sd_notifyf("STATUS=%s %s: %ld frames, %ld dropped, %d rip region%s", state_text(L),
                  L->source, L->frames, L->dropped_total, L->app.p->regions.n,
                  L->app.p->regions.n == 1 ? "" : "s");
    return 0;
}

/* Keys that change nothing the pipeline was sized or set up with. */
static void copy_hot(rw_config *dst, const rw_config *src)
{
    dst->threshold = src->threshold;
    dst->min_area_px = src->min_area_px;
    dst->heatmap_alpha = src->heatmap_alpha;
    dst->alert_persist_s = src->alert_persist_s;
    dst->alert_clear_s = src->alert_clear_s;
    dst->alert_min_area_m2 = src->alert_min_area_m2;
    dst->live_snapshot_s = src->live_snapshot_s;
    dst->live_reconnect_max_s = src->live_reconnect_max_s;
    dst->live_log_repeat_s = src->live_log_repeat_s;
    memcpy(dst->live_out_dir, src->live_out_dir, sizeof dst->live_out_dir);
}

static int same_config(const rw_config *a, const rw_config *b)
{
    static char ja[16384], jb[16384];
    rw_config_json(a, ja, sizeof ja);
    rw_config_json(b, jb, sizeof jb);
    return strcmp(ja, jb) == 0;
}

static int capture_changed(const rw_config *a, const rw_config *b)
{
    return strcmp(a->live_source, b->live_source) != 0 || a->cap_width != b->cap_width ||
           a->cap_height != b->cap_height || a->cap_fps != b->cap_fps ||
           a->cap_format != b->cap_format || a->cap_buffers != b->cap_buffers ||
           a->cap_timeout_s != b->cap_timeout_s;
}

static void apply_names(live *L)
{
    snprintf(L->source, sizeof L->source, "%s", L->source_opt ? L->source_opt : L->cfg.live_source);
    snprintf(L->out_dir, sizeof L->out_dir, "%s", L->out_opt ? L->out_opt : L->cfg.live_out_dir);
    L->kind = !strncmp(L->source, "v4l2:", 5) || !strncmp(L->source, "libcamera:", 10)
                  ? SRC_CAMERA
                  : (!strcmp(L->source, "-") ? SRC_STDIN : SRC_FILE);
    rw_log_set_repeat_interval(L->cfg.live_log_repeat_s);
}

static void reload(live *L)
{
    const char *name = L->config_path ? L->config_path : "the command line";
    rw_sd_notify("RELOADING=1");
    rw_config nc;
    char err[800];
    if (load(L, &nc, err, sizeof err) != RW_OK) {
        rw_log(RW_LOG_ERROR, "configuration reload refused, the previous one stays in force: %s",
               err);
        rw_sd_notify("READY=1");
        return;
    }
    if (L->calib_json && !rw_config_explicit(&nc, "input", "max_side"))
        nc.max_side = L->cfg.max_side; /* the calibrated size stays */
    rw_config hot = L->cfg;
    copy_hot(&hot, &nc);
    int only_hot = same_config(&hot, &nc);
    int cap = capture_changed(&L->cfg, &nc);
    if (same_config(&L->cfg, &nc)) {
        rw_log(RW_LOG_INFO, "configuration %s reloaded: unchanged", name);
    } else if (only_hot) {
        L->cfg = nc;
        copy_hot(&L->app.p->cfg, &nc);
        rw_log(RW_LOG_INFO, "configuration %s reloaded: applied in place (the window is kept)",
               name);
    } else {
        char why[400];
        snprintf(why, sizeof why, "configuration %s reloaded", name);
        double fps = rw_app_fps(&nc, L->app.src);
        if (rebuild(L, &nc, L->in_w, L->in_h, fps, why) == RW_OK)
            L->cfg = nc;
        else
            cap = 0; /* refused whole */
    }
    if (L->calib_json && rw_config_explicit(&L->cfg, "input", "max_side"))
        L->calib_json = NULL; /* the file gives the size now */
    apply_names(L);
    if (cap && L->kind == SRC_CAMERA) {
        rw_log(RW_LOG_INFO, "capture settings changed: reopening %s", L->source);
        rw_source_close(L->app.src);
        L->app.src = NULL;
        L->fail_attempt = 0;
        L->next_open = 0;
    }
    rw_sd_notify("READY=1");
}

/* Try to (re)open a camera; on success the window carries on (or the
 * pipeline is rebuilt if the size changed). */
static void try_reopen(live *L)
{
    char err[800];
    double t = mono();
    if (t < L->next_open)
        return;
    if (open_source(L, err, sizeof err) != RW_OK) {
        double wait = rw_live_backoff(L->fail_attempt++, L->cfg.live_reconnect_max_s);
        L->next_open = t + wait;
        snprintf(L->src_error, sizeof L->src_error, "%s", err);
        rw_log_limited(RW_LOG_WARN, "capture", "%s; retrying in %.1f s", err, wait);
        return;
    }
    L->reconnects++;
    L->fail_attempt = 0;
    L->dropped_prev = 0;
    L->src_error[0] = '\0';
    const char *d = rw_v4l2_describe(L->app.src);
    rw_log_resolved("capture", "%s: capturing again%s%s", L->source, d[0] ? ": " : "", d);
    if (L->app.src->width != L->in_w || L->app.src->height != L->in_h) {
        char why[400];
        snprintf(why, sizeof why, "%s now gives %dx%d (was %dx%d)", L->source, L->app.src->width,
                 L->app.src->height, L->in_w, L->in_h);
        if (rebuild(L, &L->cfg, L->app.src->width, L->app.src->height,
                    rw_app_fps(&L->cfg, L->app.src), why) != RW_OK) {
            rw_source_close(L->app.src);
            L->app.src = NULL;
            L->next_open = t + rw_live_backoff(L->fail_attempt++, L->cfg.live_reconnect_max_s);
        }
    }
}

/* Standard input: wait for data at most ms, so signals and snapshots are
 * served while the writer is quiet. 1 = readable (or end), 0 = not yet. */
static int stdin_ready(int ms)
{
    struct pollfd pf = {0, POLLIN, 0};
    int r = poll(&pf, 1, ms);
    return r != 0; /* errors (EINTR) go back round the loop via read */
}

/* The start line, once the pipeline is set up (before the Modbus link's lines). */
/* The alerts raised and cleared since the last call, as STATUSTEXT on the
 * link: a new rip CRITICAL (QGroundControl pops it up and speaks it), a
 * cleared one INFO; the link de-duplicates and paces them. From the
 * tracker itself, so a run of any length announces every alert. */
static void announce(live *L)
{
    if (!L->mav || !L->app.af)
        return;
    const rw_alerts *al = rw_alertfeed_alerts(L->app.af);
    /* cleared: announced, and no longer a raised track */
    for (int k = 0; k < L->n_told;) {
        int still = 0;
        for (int i = 0; i < al->n && !still; i++)
            still = al->trk[i].raised && al->trk[i].id == L->told[k];
        if (still) {
            k++;
            continue;
        }
        char t[64];
        snprintf(t, sizeof t, "RIP%u cleared", L->told[k]);
        rw_mav_link_text(L->mav, RW_MAV_INFO, t);
        rw_log(RW_LOG_INFO, "mavlink: STATUSTEXT INFO \"%s\"", t);
        L->told[k] = L->told[--L->n_told];
    }
    /* raised: a raised track not announced yet */
    for (int i = 0; i < al->n; i++) {
        const rw_alert *r = &al->trk[i];
        if (!r->raised)
            continue;
        int known = 0;
        for (int k = 0; k < L->n_told && !known; k++)
            known = L->told[k] == r->id;
        if (known || L->n_told == RW_TOLD_MAX)
            continue;
        const rw_alert_obs *o = &r->obs;
        char t[64];
        if (o->has_geo && !o->stale)
            snprintf(t, sizeof t, "RIP%u %.5f %.5f %.1fm/s", r->id, o->lat_deg, o->lon_deg,
                     o->speed_m_s);
        else if (o->has_geo)
            snprintf(t, sizeof t, "RIP%u no position (pose stale) %.1fm/s", r->id, o->speed_m_s);
        else
            snprintf(t, sizeof t, "RIP%u at image x%.0f y%.0f", r->id, o->px, o->py);
        rw_mav_link_text(L->mav, RW_MAV_CRITICAL, t);
        rw_log(RW_LOG_INFO, "mavlink: STATUSTEXT CRITICAL \"%s\"", t);
        L->told[L->n_told++] = r->id;
    }
}

/* The link's pose for this frame (the table follows it); a pose that goes
 * stale or comes back is logged once, and published over Modbus. */
static void follow_link(live *L)
{
    if (!L->mav)
        return;
    if (L->app.follow_pose)
        rw_app_follow_pose(&L->app, &L->cfg, L->frames, L->fps, &L->pose_ri);
    rw_mav_link_status st;
    rw_mav_link_status_get(L->mav, &st);
    if (st.error[0] && strcmp(st.error, L->link_error)) /* a fault of the link, once */
        rw_log_limited(RW_LOG_WARN, "mavlink", "mavlink: %s", st.error);
    else if (!st.error[0] && L->link_error[0] && st.open)
        rw_log_resolved("mavlink", "mavlink: %s: open again", L->mavlink);
    snprintf(L->link_error, sizeof L->link_error, "%s", st.error);
    int stale = L->app.follow_pose ? L->pose_ri.last_without_position
                                   : !(st.pos_age_s <= L->cfg.mav_stale_s);
    if (stale && !L->pose_stale) {
        rw_log_limited(RW_LOG_WARN, "mavpose",
                       "mavlink: %s: no position from the autopilot for more than %.4g s "
                       "([mavlink] stale_s): the table keeps its position and alerts carry none",
                       L->mavlink, L->cfg.mav_stale_s);
        rw_mav_link_text(L->mav, RW_MAV_WARNING, "ripwatch: pose stale, rips without position");
    } else if (!stale && L->pose_stale) {
        rw_log_resolved("mavpose", "mavlink: %s: the autopilot's position is fresh again",
                        L->mavlink);
        rw_mav_link_text(L->mav, RW_MAV_INFO, "ripwatch: pose fresh again");
    }
    L->pose_stale = stale;
    rw_modbus_feed_set_pose(L->app.mb, stale ? RW_POSE_STALE : RW_POSE_LIVE, st.pos_age_s);
}

/* Start the link; with `wait` and without a [pose] in the configuration,
 * wait for the autopilot's first pose ([mavlink] wait_s, 0 = as long as it
 * takes).
 * Returns 0, 2 (a bad link), or 1 (stopped while waiting). *have_pose says
 * whether the link gave a pose to start from. */
static int start_link(live *L, int *have_pose, int wait, double t0)
{
    *have_pose = 0;
    char err[800];
    rw_mav_spec spec;
    if (rw_mav_spec_parse(L->mavlink, &spec, err, sizeof err) != RW_OK) {
        rw_log(RW_LOG_ERROR, "--mavlink %s", err);
        return 2;
    }
    rw_mav_link_params mp;
    rw_mav_link_params_from_config(&L->cfg, &mp);
    if (rw_mav_link_start(&L->mav, &spec, &mp, L->cfg.mav_sysid, L->cfg.mav_gimbal, err,
                          sizeof err) != RW_OK) {
        rw_log(RW_LOG_ERROR, "mavlink: %s", err);
        return 2;
    }
    rw_log(RW_LOG_INFO, "mavlink: %s: component %d of the vehicle, HEARTBEAT at 1 Hz", L->mavlink,
           L->cfg.mav_compid);
    double start = mono(), next_note = start + 1;
    while (wait) {
        rw_pose def = {0, 0, 1, 0, -90, 0}, ps;
        rw_mav_pose_info info;
        if (rw_mav_link_pose(L->mav, rw_mav_now(), L->cfg.mav_stale_s, L->cfg.takeoff_height_m,
                             L->cfg.water_level_m, &def, &ps, &info) == RW_OK &&
            info.has_pos && (info.has_gimbal || info.has_att)) {
            *have_pose = 1;
            rw_log(RW_LOG_INFO,
                   "mavlink: %s: pose from the autopilot: %.6f %.6f, %.1f m above the water, "
                   "yaw %.1f pitch %.1f%s",
                   L->mavlink, ps.lat_deg, ps.lon_deg, ps.height_m, ps.yaw_deg, ps.pitch_deg,
                   info.has_gimbal ? (info.setpoint ? " (gimbal set-point)" : " (gimbal)")
                                   : " (camera fixed to the vehicle)");
            return 0;
        }
        if (rw_config_has_pose(&L->cfg))
            return 0; /* the configuration's pose until the link has one */
        if (g_stop || (L->duration_s > 0 && mono() - t0 >= L->duration_s))
            return 1;
        if (L->cfg.mav_wait_s > 0 && mono() - start >= L->cfg.mav_wait_s) {
            rw_log(RW_LOG_WARN,
                   "mavlink: %s: no pose from the autopilot in %.4g s ([mavlink] wait_s): "
                   "starting in the image plane",
                   L->mavlink, L->cfg.mav_wait_s);
            return 0;
        }
        if (mono() >= next_note) {
            rw_mav_link_status st;
            rw_mav_link_status_get(L->mav, &st);
            rw_log(RW_LOG_INFO,
                   "mavlink: %s: waiting for the autopilot's pose (%s; %ld messages)%s%s",
                   L->mavlink, st.connected ? "autopilot heard" : "no autopilot yet", st.msgs,
                   st.error[0] ? "; " : "", st.error);
            next_note = mono() + 5;
        }
        sleep_s(0.05);
    }
    return 0;
}

/* Bytes per row and rows of plane k of f (0 x 0: no such plane). */
static void plane_dims(const rw_frame *f, int k, int *bytes, int *rows)
{
    int w = f->width, h = f->height;
    *bytes = *rows = 0;
    if (k == 0) {
        *bytes = f->fmt == RW_PIX_BGR24 ? 3 * w : w;
        *rows = h;
    } else if (f->fmt == RW_PIX_YUV420 && k < 3) {
        *bytes = (w + 1) / 2;
        *rows = (h + 1) / 2;
    } else if (f->fmt == RW_PIX_YUV444 && k < 3) {
        *bytes = w;
        *rows = h;
    }
}

static size_t frame_bytes(const rw_frame *f)
{
    size_t n = 0;
    for (int k = 0; k < 3; k++) {
        int b, r;
        plane_dims(f, k, &b, &r);
        n += (size_t)b * (size_t)r;
    }
    return n;
}

/* f copied into mem (frame_bytes(f) bytes, planes packed) as *out. */
static void frame_copy(const rw_frame *f, uint8_t *mem, rw_frame *out)
{
    *out = *f;
    for (int k = 0; k < 3; k++) {
        int b, r;
        plane_dims(f, k, &b, &r);
        if (!b) {
            out->plane[k] = NULL;
            out->stride[k] = 0;
            continue;
        }
        for (int y = 0; y < r; y++)
            memcpy(mem + (size_t)y * b, f->plane[k] + (size_t)y * f->stride[k], (size_t)b);
        out->plane[k] = mem;
        out->stride[k] = b;
        mem += (size_t)b * r;
    }
}

/* The first RW_APP_CALIB_FRAMES frames of the source (fewer at a stream's
 * end or fault, or a stop), copied into one block: L->held, L->n_held
 * (-1: the block could not be had). */
static void collect_frames(live *L)
{
    size_t each = 0;
    int quiet = 0;
    while (L->n_held < RW_APP_CALIB_FRAMES && !g_stop) {
        if (L->kind == SRC_STDIN && rw_y4m_buffered(L->app.src) == 0 && !stdin_ready(200)) {
            if (++quiet == 25) /* 5 s without data: calibrate on what there is */
                break;
            continue;
        }
        rw_frame f;
        if (rw_source_read(L->app.src, &f) != RW_OK)
            break; /* the loop meets the end or the fault again */
        if (f.width != L->in_w || f.height != L->in_h)
            continue;
        if (!L->held_mem) {
            each = frame_bytes(&f);
            L->held_mem = malloc(each * RW_APP_CALIB_FRAMES);
            if (!L->held_mem) {
                L->n_held =
                    -1; /* the frame read is lost: a camera's or stream's next one follows */
                return;
            }
        }
        frame_copy(&f, L->held_mem + each * (size_t)L->n_held, &L->held[L->n_held]);
        L->n_held++;
    }
}

/* The calibration's line and its JSON (status.json, rips.json). */
static void log_calibration(live *L, const rw_app *a)
{
    const rw_app_calib *c = &L->calib;
    const rw_calib_try *ch = &c->tried[c->chosen];
    int threads = rw_pool_size(a->pool);
    char times[600] = "", tried[900] = "";
    size_t o = 0, j = 0;
    for (int i = 0; i < c->n_tried; i++) {
        const rw_calib_try *t = &c->tried[i];
        o += (size_t)snprintf(times + o, sizeof times - o,
                              "%smax_side %d (%dx%d) %.2f ms (%.2f + %.2f / %d)", i ? ", " : "",
                              t->max_side, t->w, t->h, t->ms, t->push_ms, t->region_ms,
                              t->update_frames);
        j += (size_t)snprintf(tried + j, sizeof tried - j,
                              "%s{\"max_side\": %d, \"width\": %d, \"height\": %d, \"ms\": %.3f, "
                              "\"push_ms\": %.3f, \"region_update_ms\": %.3f}",
                              i ? ", " : "", t->max_side, t->w, t->h, t->ms, t->push_ms,
                              t->region_ms);
        if (o >= sizeof times || j >= sizeof tried)
            break;
    }
    rw_log(c->fits ? RW_LOG_INFO : RW_LOG_WARN,
           "run: calibration (%d frames, the last %d timed, %d thread%s; budget %.2f ms = %.0f %% "
           "of 1/%.4g s): %s; %s max_side %d (%dx%d)%s",
           c->n_frames, c->timed, threads, threads == 1 ? "" : "s", c->budget_ms,
           100 * L->cfg.calibrate_load, L->calib_fps, times,
           c->fits ? "chose" : "none within the budget: chose the smallest,", ch->max_side, ch->w,
           ch->h, c->fits ? "" : "; frames may be dropped");
    snprintf(L->calib_text, sizeof L->calib_text,
             "{\"fps\": %.4g, \"load\": %.4g, \"budget_ms\": %.3f, \"frames\": %d, "
             "\"timed\": %d, \"threads\": %d, \"fits\": %s, \"tried\": [%s]}",
             L->calib_fps, L->cfg.calibrate_load, c->budget_ms, c->n_frames, c->timed, threads,
             c->fits ? "true" : "false", tried);
    L->calib_json = L->calib_text;
}

static void log_start(void *ctx, const rw_app *a)
{
    live *L = ctx;
    if (a->par.calib)
        log_calibration(L, a);
    const rw_pipeline *p = a->p;
    const char *desc = rw_v4l2_describe(a->src);
    const char *fps_how = L->cfg.fps > 0 || a->src->fps > 0
                              ? ""
                              : " (assumed: the source states no frame rate; --fps sets it)";
    rw_log(RW_LOG_INFO,
           "run: %s%s%s%s: %dx%d at %.4g fps%s, working %dx%d, window %.4g s (%d frames), %s, "
           "snapshots every %.4g s to %s",
           L->source, desc[0] ? " (" : "", desc, desc[0] ? ")" : "", L->in_w, L->in_h, L->fps,
           fps_how, p->w, p->h, p->cfg.window_s, p->window_frames,
           p->lut ? "ground plane" : "image plane (no camera pose)", L->cfg.live_snapshot_s,
           L->out_dir);
}

int rw_cmd_run(int argc, char **argv)
{
    static live L; /* large; one per process */
    memset(&L, 0, sizeof L);
    int rc = parse_args(&L, argc, argv);
    if (rc)
        return rc;
    char err[800];
    if (load(&L, &L.cfg, err, sizeof err) != RW_OK) {
        rw_log(RW_LOG_ERROR, "%s", err);
        return 2;
    }
    apply_names(&L);
    /* before the first frame: an output directory that cannot be written */
    if (rw_dir_check_writable(L.out_dir, err, sizeof err) != RW_OK) {
        rw_log(RW_LOG_ERROR, "%s", err);
        return 2;
    }
    /* temporaries left by a ripwatch that was killed while writing */
    rw_file_remove_stale_tmp(L.out_dir);

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sa.sa_handler = on_hup;
    sigaction(SIGHUP, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    unsigned long long wd_us = rw_sd_watchdog_usec();
    double wd_period = wd_us ? wd_us / 2e6 : 0, wd_next = 0;
    double t0 = mono();

    /* The first open: a camera is waited for (a service may start before
     * the camera is plugged in), a stream or file must open now. */
    while (!L.app.src && !g_stop) {
        if (open_source(&L, err, sizeof err) == RW_OK)
            break;
        if (L.kind != SRC_CAMERA) {
            rw_log(RW_LOG_ERROR, "%s", err);
            return 1;
        }
        double wait = rw_live_backoff(L.fail_attempt++, L.cfg.live_reconnect_max_s);
        rw_log_limited(RW_LOG_WARN, "capture", "%s; waiting for the camera, retrying in %.1f s",
                       err, wait);
        rw_sd_notifyf("STATUS=waiting for %s: %s", L.source, err);
        double until = mono() + wait;
        while (!g_stop && mono() < until) {
            if (wd_period && mono() >= wd_next) {
                rw_sd_notify("WATCHDOG=1");
                wd_next = mono() + wd_period;
            }
            sleep_s(0.1);
        }
        if (L.duration_s > 0 && mono() - t0 >= L.duration_s)
            return 1;
    }
    if (!L.app.src)
        return 0;
    L.fail_attempt = 0;
    if (L.kind == SRC_CAMERA)
        rw_log_resolved("capture", "%s: camera found", L.source);
    L.in_w = L.app.src->width;
    L.in_h = L.app.src->height;
    L.fps = rw_app_fps(&L.cfg, L.app.src);
    if (!L.modbus && L.cfg.mb_device[0])
        L.modbus = L.cfg.mb_device;
    if (!L.mavlink && L.cfg.mav_link[0])
        L.mavlink = L.cfg.mav_link;
    int link_pose = 0;
    if (L.mavlink) { /* a saved table has its own pose: the link then only carries the alerts */
        int lrc = start_link(&L, &link_pose, !L.lut_path, t0);
        if (lrc) {
            rw_mav_link_stop(L.mav);
            rw_app_close(&L.app);
            return lrc == 1 ? 0 : lrc;
        }
    }
    /* the working size: configured, or from the first frames' timing */
    rw_app_calib *calib = NULL;
    /* a saved table was made for input.max_side as configured */
    if (L.cfg.calibrate && !L.lut_path && !rw_config_explicit(&L.cfg, "input", "max_side")) {
        collect_frames(&L);
        L.calib_fps = L.cfg.calibrate_fps > 0 ? L.cfg.calibrate_fps : L.fps;
        if (L.n_held < 0) {
            rw_log(RW_LOG_WARN,
                   "run: calibration skipped: cannot allocate its %d frames of %dx%d; working "
                   "size from input.max_side %d",
                   RW_APP_CALIB_FRAMES, L.in_w, L.in_h, L.cfg.max_side);
            L.n_held = 0;
        } else if (L.n_held >= 4) {
            L.calib =
                (rw_app_calib){.frames = L.held,
                               .n_frames = L.n_held,
                               .budget_ms = rw_calib_budget_ms(L.calib_fps, L.cfg.calibrate_load),
                               .largest = L.cfg.calibrate_max_side};
            calib = &L.calib;
        } else {
            rw_log(RW_LOG_WARN,
                   "run: calibration skipped: %d frame%s before the source stopped (at least 4 "
                   "are timed); working size from input.max_side %d",
                   L.n_held, L.n_held == 1 ? "" : "s", L.cfg.max_side);
        }
    }
    rw_app_params par = {
        .name = L.source,
        .lut_path = L.lut_path,
        .modbus = L.modbus,
        .mav = L.mav && !L.lut_path && (link_pose || rw_config_has_pose(&L.cfg)) ? L.mav : NULL,
        .mav_name = L.mavlink,
        .tlog_offset_s = NAN,
        .on_pipeline = log_start,
        .ctx = &L,
        .calib = calib};
    if (rw_app_setup(&L.app, &par, &L.cfg, L.fps, err, sizeof err)) {
        rw_log(RW_LOG_ERROR, "%s", err);
        rw_app_close(&L.app);
        rw_mav_link_stop(L.mav);
        return 2;
    }
    rw_modbus_feed *mb = L.app.mb;
    if (calib) /* reloads and reopens keep the size chosen */
        L.cfg.max_side = L.app.p->cfg.max_side;
    /* frames the camera dropped while the calibration ran are not the loop's */
    L.dropped_prev = L.app.src ? source_dropped(L.app.src) : 0;
    rw_sd_notify("READY=1");
    alloc_probe(1);

    double next_snap = mono() + L.cfg.live_snapshot_s;
    int status = 0, need_bg = 1, stdin_quiet = 0;
    for (;;) {
        double t = mono();
        if (wd_period && t >= wd_next) {
            rw_sd_notify("WATCHDOG=1");
            wd_next = t + wd_period;
        }
        if (g_stop) {
            L.end_state = "stopped";
            snprintf(L.end_reason, sizeof L.end_reason, "stopped by a signal");
            break;
        }
        if (L.duration_s > 0 && t - t0 >= L.duration_s) {
            L.end_state = "stopped";
            snprintf(L.end_reason, sizeof L.end_reason, "--duration %g s reached", L.duration_s);
            break;
        }
        if (L.max_frames > 0 && L.frames >= L.max_frames) {
            L.end_state = "stopped";
            snprintf(L.end_reason, sizeof L.end_reason, "--max-frames %ld reached", L.max_frames);
            break;
        }
        if (g_reload) {
            g_reload = 0;
            reload(&L);
            next_snap = mono() + L.cfg.live_snapshot_s;
        }
        if (t >= next_snap && L.frames > 0) {
            if (snapshot(&L, t0))
                status = 4;
            else if (status == 4)
                status = 0;
            next_snap = mono() + L.cfg.live_snapshot_s;
            need_bg = 1;
        }
        if (!L.app.src) {
            try_reopen(&L);
            if (!L.app.src)
                sleep_s(0.1);
            continue;
        }
        rw_frame f;
        int held = L.next_held < L.n_held; /* the calibration's frames come first */
        /* frames already in the reader's buffer are not waited for */
        if (!held && L.kind == SRC_STDIN && rw_y4m_buffered(L.app.src) == 0 && !stdin_ready(200)) {
            if (++stdin_quiet == 25) /* 5 s */
                rw_log_limited(RW_LOG_WARN, "stdin", "<stdin>: no data for 5 s (writer stalled?)");
            continue;
        }
        if (held) {
            f = L.held[L.next_held++];
            rc = RW_OK;
        } else {
            rc = rw_source_read(L.app.src, &f);
        }
        if (rc == RW_EEOF) {
            L.end_state = "ended";
            snprintf(L.end_reason, sizeof L.end_reason, "end of stream after %ld frames", L.frames);
            rw_log(RW_LOG_INFO, "%s: %s", L.source, L.end_reason);
            break;
        }
        if (rc != RW_OK) {
            const char *msg = L.app.src->err[0] ? L.app.src->err : rw_strerror(rc);
            snprintf(L.src_error, sizeof L.src_error, "%s", msg);
            if (L.kind != SRC_CAMERA) {
                rw_log(RW_LOG_ERROR, "%s", msg);
                L.end_state = "ended";
                snprintf(L.end_reason, sizeof L.end_reason, "read error after %ld frames",
                         L.frames);
                status = 1;
                break;
            }
            L.dropped_total += source_dropped(L.app.src) - L.dropped_prev;
            rw_source_close(L.app.src);
            L.app.src = NULL;
            double wait = rw_live_backoff(L.fail_attempt++, L.cfg.live_reconnect_max_s);
            L.next_open = mono() + wait;
            /* msg pointed into the closed source: use the copy */
            rw_log_limited(RW_LOG_ERROR, "capture", "%s; reopening in %.1f s (the window is kept)",
                           L.src_error, wait);
            rw_sd_notifyf("STATUS=reconnecting %s: %s", L.source, L.src_error);
            continue;
        }
        if (stdin_quiet >= 25)
            rw_log_resolved("stdin", "<stdin>: data again");
        stdin_quiet = 0;
        if (f.width != L.in_w || f.height != L.in_h) {
            rw_log_limited(RW_LOG_WARN, "size", "%s: frame of %dx%d, expected %dx%d: skipped",
                           L.source, f.width, f.height, L.in_w, L.in_h);
            continue;
        }
        follow_link(&L);
        double tw0 = mono(), tc0 = thread_cpu();
        rc = rw_app_push(&L.app, &f);
        if (rc != RW_OK) {
            rw_log_limited(RW_LOG_ERROR, "push", "%s: frame %ld: %s", L.source, L.frames + 1,
                           rw_strerror(rc));
            continue;
        }
        L.frames++;
        announce(&L);
        L.proc_wall_s += mono() - tw0;
        L.proc_cpu_s += thread_cpu() - tc0;
        L.proc_frames++;
        if (need_bg) { /* the heatmap's background: the frame nearest the snapshot */
            rw_pipeline_set_background(L.app.p, &f);
            need_bg = 0;
        }
        long d = source_dropped(L.app.src);
        if (d > L.dropped_prev) {
            L.dropped_total += d - L.dropped_prev;
            L.dropped_prev = d;
            rw_log_limited(RW_LOG_WARN, "behind",
                           "%s: processing is behind the camera: %ld frames dropped so far "
                           "(the newest is used)",
                           L.source, L.dropped_total);
        }
    }
    alloc_probe(2);
    rw_sd_notify("STOPPING=1");
    if (L.app.src) {
        L.dropped_total += source_dropped(L.app.src) - L.dropped_prev;
        L.dropped_prev = source_dropped(L.app.src);
    }
    if (L.frames > 0)
        rw_alertfeed_update(L.app.af, L.app.p);
    announce(&L);
    int last_ok = L.frames == 0 || snapshot(&L, t0) == 0;
    if (!last_ok)
        status = 4;
    rw_log(last_ok ? RW_LOG_INFO : RW_LOG_ERROR,
           "run: stopped%s after %ld frames (%ld dropped, %ld reconnects) in %.1f s; "
           "%d rip region%s; %s %s",
           g_stop ? " by a signal" : "", L.frames, L.dropped_total, L.reconnects, mono() - t0,
           L.app.p->regions.n, L.app.p->regions.n == 1 ? "" : "s",
           last_ok ? "last snapshot in" : "the last snapshot could NOT be written to", L.out_dir);
    if (mb)
        rw_modbus_feed_final(mb, L.app.p, status ? RW_STATE_ERROR : RW_STATE_FINISHED);
    rw_app_close(&L.app);
    free(L.held_mem);
    if (L.mav) { /* the texts still queued leave before the link closes (at most 20 s) */
        rw_mav_link_status q;
        rw_mav_link_status_get(L.mav, &q);
        double until = mono() + fmin(20, 0.5 + q.texts_queued * L.cfg.mav_text_gap_s);
        rw_mav_link_status st;
        do {
            rw_mav_link_status_get(L.mav, &st);
            if (!st.texts_queued)
                break;
            sleep_s(0.05);
        } while (mono() < until);
        rw_mav_link_stop(L.mav);
    }
    return status;
}
