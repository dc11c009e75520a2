/* ripwatch-base - the base station: a Modbus client (RTU or TCP, libmodbus)
 * that polls ripwatch, prints each new, changed and cleared rip alert as a
 * line a person can read, appends them to DIR/alerts.csv and
 * DIR/alerts.jsonl, records them in a GeoPackage history (rw_gpkg, by
 * default DIR/history.gpkg), and writes the latest heatmap to
 * DIR/heatmap.png. It exports the history as GeoJSON and writes the daily
 * report from it as one-shot modes. It survives timeouts, link loss and ripwatch restarts: it reconnects and says
 * so. The register map is docs/modbus.md (decoded by rw_regmap). */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <modbus/modbus.h>

#include "rw_cfgfile.h"
#include "rw_config.h"
#include "rw_cv.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_gpkg.h"
#include "rw_modbus.h"
#include "rw_regmap.h"

static volatile sig_atomic_t g_stop;
static void on_signal(int s)
{
    (void)s;
    g_stop = 1;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: ripwatch-base --port DEVICE | tcp:HOST:PORT [--out DIR] [options]\n"
            "       ripwatch-base --export FROM TO --history FILE.gpkg --out-geojson PATH\n"
            "       ripwatch-base --daily-report YYYY-MM-DD --history FILE.gpkg [--out-csv PATH]\n"
            "\n"
            "The base station of ripwatch: polls it over Modbus RTU (a serial device, e.g.\n"
            "/dev/ttyUSB0 on a radio modem) or Modbus TCP, and reports every rip alert that\n"
            "appears, changes or is cleared, as one line on standard output:\n"
            "  2026-06-01T10:15:04Z NEW     rip #1 at 26.7934512, -80.0312345  area 706 m^2 ...\n"
            "With --out DIR it also appends each event to DIR/alerts.csv (a header line,\n"
            "then one line per event) and DIR/alerts.jsonl (one JSON object per event), and\n"
            "writes the latest likelihood grid to DIR/heatmap.png (8-bit grey, one pixel a\n"
            "grid cell, 255 = likelihood 1), atomically.\n"
            "Every event also goes into the history, an OGC GeoPackage (--history, by\n"
            "default DIR/history.gpkg with --out): layer rip_events, one point per event in\n"
            "WGS 84, that GDAL and QGIS open as it is. A history that cannot be written\n"
            "gets one warning line; the station and the CSV/JSONL files go on.\n"
            "Link problems (timeouts, a device that disappears, ripwatch restarting) are\n"
            "reported on standard error; the station keeps retrying and resynchronises.\n"
            "\n"
            "options:\n"
            "  --port SPEC       serial device, or tcp:HOST:PORT (required)\n"
            "  --out DIR         output directory (created if missing)\n"
            "  --config FILE     ripwatch configuration: [modbus] baud, parity, data_bits,\n"
            "                    stop_bits, slave_id, rs485 (the same file as ripwatch's)\n"
            "  --set S.K=V       override one key, e.g. --set modbus.baud=57600\n"
            "  --interval S      poll period, seconds (default 0.5)\n"
            "  --timeout S       response timeout, seconds (default 1)\n"
            "  --duration S      stop after S seconds (default: run until interrupted)\n"
            "  --quiet           no link messages (events are still printed)\n"
            "  --history FILE    the GeoPackage history (default DIR/history.gpkg with --out)\n"
            "  --unit NAME       this unit's name in the history (default ripwatch)\n"
            "\n"
            "one-shot modes (no polling, no --port):\n"
            "  --export FROM TO --out-geojson PATH\n"
            "                    the events with FROM <= time < TO (ISO 8601 UTC, e.g.\n"
            "                    2026-12-24T00:00:00Z) as a GeoJSON FeatureCollection\n"
            "  --daily-report YYYY-MM-DD [--out-csv PATH]\n"
            "                    that day's summary per unit as CSV (standard output without\n"
            "                    --out-csv): date, unit, rips_seen, max_speed_m_s,\n"
            "                    first_raised_utc, last_cleared_utc, total_minutes_active, and\n"
            "                    empty rescues, surf_height, water_attendance, comments,\n"
            "                    reported_by for the lifeguard to fill in\n"
            "\n"
            "exit status: 0 stopped (or the one-shot output written), 1 output directory\n"
            "unusable or the one-shot mode failed, 2 bad usage.\n");
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void nap(double s)
{
    double end = mono_s() + s;
    while (!g_stop && mono_s() < end) {
        struct timespec ts = {0, 20 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
}

static void utc_now(char *buf, size_t len)
{
    time_t t = time(NULL);
    struct tm tm;
    gmtime_r(&t, &tm);
    strftime(buf, len, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

typedef struct {
    const char *port, *out, *config;
    const char *history, *unit;
    const char *export_from, *export_to, *out_geojson, *report_date, *out_csv;
    double interval, timeout, duration;
    int quiet;
} opts;

typedef struct {
    opts o;
    rw_config cfg;
    int tcp;
    char host[256];
    int tcp_port;
    modbus_t *ctx;
    int up; /* talking to ripwatch */
    int ever_up;
    double down_since;
    int fails;
    char last_msg[512];
    rw_regmap_snapshot st; /* last status */
    int have_status;
    uint16_t seq_done, heat_done;
    int have_alerts, have_heat;
    rw_regmap_alert known[RW_REGMAP_MAX_ALERTS];
    int n_known;
    FILE *csv, *jsonl;
    char history[4096]; /* "" without a history */
    rw_gpkg *gpkg;
    char hist_msg[1024]; /* the last warning about it */
    long events;
} station;

static void link_say(station *s, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (strcmp(msg, s->last_msg) == 0)
        return;
    snprintf(s->last_msg, sizeof s->last_msg, "%s", msg);
    if (!s->o.quiet) {
        char ts[32];
        utc_now(ts, sizeof ts);
        fprintf(stderr, "%s ripwatch-base: %s: %s\n", ts, s->o.port, msg);
    }
}

static const char *state_name(int st)
{
    static const char *names[] = {"starting",
                                  "running",
                                  "no camera",
                                  "running without a pose",
                                  "input error (final state held)",
                                  "finished (final state held)"};
    return st >= 0 && st <= 5 ? names[st] : "unknown";
}

static void close_link(station *s)
{
    if (s->ctx) {
        modbus_close(s->ctx);
        modbus_free(s->ctx);
        s->ctx = NULL;
    }
}

static int open_link(station *s)
{
    const rw_config *c = &s->cfg;
    if (s->tcp) {
        char port[16];
        snprintf(port, sizeof port, "%d", s->tcp_port);
        s->ctx = modbus_new_tcp_pi(s->host, port);
    } else {
        char par =
            c->mb_parity == RW_PARITY_EVEN ? 'E' : (c->mb_parity == RW_PARITY_ODD ? 'O' : 'N');
        s->ctx = modbus_new_rtu(s->o.port, c->mb_baud, par, c->mb_data_bits, c->mb_stop_bits);
    }
    if (!s->ctx) {
        link_say(s, "cannot set up the link: %s", modbus_strerror(errno));
        return -1;
    }
    if (!s->tcp)
        modbus_set_slave(s->ctx, c->mb_slave_id);
    uint32_t ts = (uint32_t)s->o.timeout, tu = (uint32_t)((s->o.timeout - ts) * 1e6);
    modbus_set_response_timeout(s->ctx, ts, tu);
    if (modbus_connect(s->ctx) != 0) {
        link_say(s, "cannot open: %s; retrying", modbus_strerror(errno));
        modbus_free(s->ctx);
        s->ctx = NULL;
        return -1;
    }
    if (!s->tcp && c->mb_rs485 && modbus_rtu_set_serial_mode(s->ctx, MODBUS_RTU_RS485) != 0)
        link_say(s, "cannot switch to RS-485 mode: %s", modbus_strerror(errno));
    return 0;
}

/* Read nb input registers from addr in requests of at most 125. */
static int read_input(station *s, int addr, int nb, uint16_t *dst)
{
    for (int done = 0; done < nb;) {
        int k = nb - done > RW_MB_MAX_READ ? RW_MB_MAX_READ : nb - done;
        if (modbus_read_input_registers(s->ctx, addr + done, k, dst + done) != k)
            return -1;
        done += k;
    }
    return 0;
}

/* ---- events -------------------------------------------------------------- */

static void open_outputs(station *s)
{
    char path[4096];
    struct stat sb;
    snprintf(path, sizeof path, "%s/alerts.csv", s->o.out);
    int fresh = stat(path, &sb) != 0 || sb.st_size == 0;
    s->csv = fopen(path, "a");
    if (s->csv && fresh)
        fprintf(s->csv, "time_utc,event,id,lat_deg,lon_deg,area,area_unit,peak_likelihood,"
                        "mean_likelihood,speed_m_s,heading_deg,first_seen_s,last_seen_s,"
                        "confidence_pct,seen,revision,evidence,speed_sigma_m_s\n");
    snprintf(path, sizeof path, "%s/alerts.jsonl", s->o.out);
    s->jsonl = fopen(path, "a");
}

static void history_warn(station *s, const char *msg)
{
    if (strcmp(msg, s->hist_msg) == 0)
        return;
    snprintf(s->hist_msg, sizeof s->hist_msg, "%s", msg);
    char ts[32];
    utc_now(ts, sizeof ts);
    fprintf(stderr, "%s ripwatch-base: warning: history not written: %s\n", ts, msg);
}

/* The event in the history; a history that cannot be opened is tried again
 * at the next event. */
static void history_event(station *s, const char *ts, const char *what, const rw_regmap_alert *a)
{
    if (!s->history[0])
        return;
    char err[1024];
    if (!s->gpkg && rw_gpkg_open(s->history, &s->gpkg, err, sizeof err) != RW_OK) {
        history_warn(s, err);
        return;
    }
    int geo = (a->flags & RW_AL_FLAG_GEO) != 0;
    rw_gpkg_event e = {
        .time_utc = ts,
        .event = !strcmp(what, "NEW")       ? "raised"
                 : !strcmp(what, "CHANGED") ? "changed"
                                            : "cleared",
        .unit = s->o.unit,
        .alert_id = a->id,
        .has_pos = geo,
        .lat = a->lat_e7 * 1e-7,
        .lon = a->lon_e7 * 1e-7,
        .area_m2 = a->area,
        .speed_m_s = a->speed_cms / 100.0,
        .speed_sigma_m_s = a->speed_sd_cms / 100.0,
        .heading_deg = a->heading_dd / 10.0,
        .likelihood_peak = a->peak_pm / 1000.0,
        .likelihood_mean = a->mean_pm / 1000.0,
        .confidence = a->conf_pct / 100.0,
        .evidence = a->evidence_c / 100.0,
        .first_seen_s = a->first_ds / 10.0,
        .last_seen_s = a->last_ds / 10.0,
    };
    if (rw_gpkg_append(s->gpkg, &e, err, sizeof err) != RW_OK)
        history_warn(s, err);
    else
        s->hist_msg[0] = 0;
}

static void event(station *s, const char *what, const rw_regmap_alert *a)
{
    char ts[32];
    utc_now(ts, sizeof ts);
    int geo = (a->flags & RW_AL_FLAG_GEO) != 0;
    double lat = a->lat_e7 * 1e-7, lon = a->lon_e7 * 1e-7;
    const char *unit = geo ? "m^2" : "px";
    printf("%s %-7s rip #%u", ts, what, a->id);
    if (geo)
        printf(" at %.7f, %.7f", lat, lon);
    else
        printf(" (no position: ripwatch has no camera pose)");
    printf("  area %u %s  current %.2f", a->area, unit, a->speed_cms / 100.0);
    if (a->speed_sd_cms)
        printf(" +- %.2f", a->speed_sd_cms / 100.0);
    printf(" m/s heading %.0f deg", a->heading_dd / 10.0);
    if (a->evidence_c)
        printf("  evidence %.1f", a->evidence_c / 100.0);
    printf("  likelihood mean %.2f peak %.2f  confidence %u %%  seen %.1f-%.1f s%s\n",
           a->mean_pm / 1000.0, a->peak_pm / 1000.0, a->conf_pct, a->first_ds / 10.0,
           a->last_ds / 10.0,
           (a->flags & RW_AL_FLAG_SEEN) || !strcmp(what, "CLEARED") ? ""
                                                                    : " (not in the last update)");
    fflush(stdout);
    s->events++;
    char lats[32] = "", lons[32] = "";
    if (geo) {
        snprintf(lats, sizeof lats, "%.7f", lat);
        snprintf(lons, sizeof lons, "%.7f", lon);
    }
    if (s->csv) {
        fprintf(s->csv, "%s,%s,%u,%s,%s,%u,%s,%.3f,%.3f,%.2f,%.1f,%.1f,%.1f,%u,%d,%u,%.2f,%.2f\n",
                ts, what, a->id, lats, lons, a->area, unit, a->peak_pm / 1000.0,
                a->mean_pm / 1000.0, a->speed_cms / 100.0, a->heading_dd / 10.0, a->first_ds / 10.0,
                a->last_ds / 10.0, a->conf_pct, (a->flags & RW_AL_FLAG_SEEN) ? 1 : 0, a->rev,
                a->evidence_c / 100.0, a->speed_sd_cms / 100.0);
        fflush(s->csv);
    }
    if (s->jsonl) {
        fprintf(s->jsonl,
                "{\"time\": \"%s\", \"event\": \"%s\", \"id\": %u, \"lat_deg\": %s, \"lon_deg\": "
                "%s, \"area\": %u, \"area_unit\": \"%s\", \"peak_likelihood\": %.3f, "
                "\"mean_likelihood\": %.3f, \"speed_m_s\": %.2f, \"heading_deg\": %.1f, "
                "\"first_seen_s\": %.1f, \"last_seen_s\": %.1f, \"confidence_pct\": %u, "
                "\"seen\": %s, \"revision\": %u, \"evidence\": %.2f, \"speed_sigma_m_s\": %.2f}\n",
                ts, what, a->id, geo ? lats : "null", geo ? lons : "null", a->area, unit,
                a->peak_pm / 1000.0, a->mean_pm / 1000.0, a->speed_cms / 100.0,
                a->heading_dd / 10.0, a->first_ds / 10.0, a->last_ds / 10.0, a->conf_pct,
                (a->flags & RW_AL_FLAG_SEEN) ? "true" : "false", a->rev, a->evidence_c / 100.0,
                a->speed_sd_cms / 100.0);
        fflush(s->jsonl);
    }
    history_event(s, ts, what, a);
}

/* Compare the alerts just read with the known ones. */
static void diff_alerts(station *s, const rw_regmap_alert *now, int n)
{
    for (int i = 0; i < n; i++) {
        int k = -1;
        for (int j = 0; j < s->n_known; j++)
            if (s->known[j].id == now[i].id)
                k = j;
        if (k < 0)
            event(s, "NEW", &now[i]);
        else if (s->known[k].rev != now[i].rev)
            event(s, "CHANGED", &now[i]);
    }
    for (int j = 0; j < s->n_known; j++) {
        int found = 0;
        for (int i = 0; i < n; i++)
            found |= s->known[j].id == now[i].id;
        if (!found)
            event(s, "CLEARED", &s->known[j]);
    }
    memcpy(s->known, now, sizeof *now * (size_t)n);
    s->n_known = n;
}

static void clear_all(station *s)
{
    for (int j = 0; j < s->n_known; j++)
        event(s, "CLEARED", &s->known[j]);
    s->n_known = 0;
}

/* ---- polling ------------------------------------------------------------- */

static int read_status(station *s, rw_regmap_snapshot *st, rw_regmap_link *lk)
{
    uint16_t r[RW_IR_STATUS_LEN];
    if (read_input(s, RW_IR_STATUS, RW_IR_STATUS_LEN, r) != 0)
        return -1;
    if (r[RW_IR_VERSION] != RW_REGMAP_VERSION) {
        link_say(s, "ripwatch serves register map version %u, this station reads version %d",
                 r[RW_IR_VERSION], RW_REGMAP_VERSION);
        return -2;
    }
    rw_regmap_decode_status(r, st, lk);
    if (st->max_alerts > RW_REGMAP_MAX_ALERTS || st->n_alerts > st->max_alerts ||
        (long)st->heat_w * st->heat_h > RW_REGMAP_MAX_CELLS ||
        r[RW_IR_ALERT_STRIDE_REG] != RW_ALERT_STRIDE) {
        link_say(s, "status block does not make sense (slots %d, listed %d, grid %dx%d)",
                 st->max_alerts, st->n_alerts, st->heat_w, st->heat_h);
        return -2;
    }
    return 0;
}

static int poll_alerts(station *s)
{
    for (int attempt = 0; attempt < 4; attempt++) {
        rw_regmap_snapshot st;
        if (read_status(s, &st, NULL) != 0)
            return -1;
        int n = st.n_alerts;
        static uint16_t regs[RW_REGMAP_MAX_ALERTS * RW_ALERT_STRIDE];
        if (n > 0 && read_input(s, RW_IR_ALERTS, n * RW_ALERT_STRIDE, regs) != 0)
            return -1;
        uint16_t seq2;
        if (modbus_read_input_registers(s->ctx, RW_IR_SEQ, 1, &seq2) != 1)
            return -1;
        if (seq2 != st.seq)
            continue; /* changed while reading: torn, read again */
        rw_regmap_alert now[RW_REGMAP_MAX_ALERTS];
        for (int i = 0; i < n; i++)
            rw_regmap_decode_alert(regs + i * RW_ALERT_STRIDE, &now[i]);
        diff_alerts(s, now, n);
        s->seq_done = st.seq;
        s->have_alerts = 1;
        return 0;
    }
    return 0; /* changing faster than we read: next poll */
}

static int poll_heat(station *s)
{
    static uint16_t regs[RW_HT_HEADER + RW_REGMAP_MAX_CELLS / 2];
    static uint8_t cells[RW_REGMAP_MAX_CELLS];
    for (int attempt = 0; attempt < 4; attempt++) {
        uint16_t hd[RW_HT_HEADER];
        if (read_input(s, RW_IR_HEAT, RW_HT_HEADER, hd) != 0)
            return -1;
        int w = hd[RW_HT_W], h = hd[RW_HT_H];
        if (w < 1 || h < 1 || (long)w * h > RW_REGMAP_MAX_CELLS)
            return 0;
        int nreg = (w * h + 1) / 2;
        if (read_input(s, RW_IR_HEAT_DATA, nreg, regs) != 0)
            return -1;
        uint16_t seq2;
        if (modbus_read_input_registers(s->ctx, RW_IR_HEAT + RW_HT_SEQ, 1, &seq2) != 1)
            return -1;
        if (seq2 != hd[RW_HT_SEQ])
            continue; /* torn read: the heatmap changed between requests */
        rw_regmap_unpack_heat(regs, w * h, cells);
        s->heat_done = hd[RW_HT_SEQ];
        s->have_heat = 1;
        if (s->o.out) {
            char path[4096];
            uint8_t *png;
            size_t len;
            snprintf(path, sizeof path, "%s/heatmap.png", s->o.out);
            if (rw_cv_encode_png(cells, w, h, 1, &png, &len) == RW_OK) {
                int rc = rw_file_write_atomic(path, png, len);
                free(png);
                if (rc != RW_OK)
                    link_say(s, "%s: %s", path, rw_strerror(rc));
            }
        }
        return 0;
    }
    return 0;
}

static void poll_once(station *s)
{
    if (!s->ctx && open_link(s) != 0)
        return;
    rw_regmap_snapshot st;
    rw_regmap_link lk;
    int rc = read_status(s, &st, &lk);
    if (rc != 0) {
        int e = errno;
        s->fails++;
        if (s->ctx) /* a late answer must not be taken for the next one */
            modbus_flush(s->ctx);
        /* a link that fails three polls in a row (or fails hard) is down;
         * re-open it so a replugged device or a restarted server is found */
        int hard = rc == -1 && (e == ECONNRESET || e == EPIPE || e == EBADF || e == EIO ||
                                e == ENOTCONN || e == ECONNREFUSED);
        if (rc == -1 && (s->fails >= 3 || hard)) {
            if (s->up) {
                s->down_since = mono_s();
                s->up = 0;
            }
            if (s->ever_up)
                link_say(s, "link lost (%s); reconnecting", modbus_strerror(e));
            else
                link_say(s, "no answer from ripwatch (%s); retrying", modbus_strerror(e));
            /* read everything again once it is back */
            s->have_alerts = s->have_heat = 0;
            close_link(s);
        }
        return;
    }
    s->fails = 0;
    if (s->have_status && (st.start_unix != s->st.start_unix || st.uptime_s + 2 < s->st.uptime_s)) {
        link_say(s, "ripwatch restarted (uptime %u s); resynchronising", st.uptime_s);
        clear_all(s);
        s->have_alerts = s->have_heat = 0;
    }
    if (!s->up) {
        if (s->ever_up)
            link_say(s,
                     "link restored after %.1f s: ripwatch %s, uptime %u s, %u frames, %u active "
                     "alert%s",
                     mono_s() - s->down_since, state_name(st.state), st.uptime_s, st.frames,
                     st.active, st.active == 1 ? "" : "s");
        else
            link_say(s,
                     "connected: ripwatch %s, register map v%d, uptime %u s, %u frames, %u "
                     "active alert%s, heatmap %dx%d",
                     state_name(st.state), RW_REGMAP_VERSION, st.uptime_s, st.frames, st.active,
                     st.active == 1 ? "" : "s", st.heat_w, st.heat_h);
        s->up = s->ever_up = 1;
    }
    if (s->have_status && st.state != s->st.state)
        link_say(s, "ripwatch is %s", state_name(st.state));
    if (s->have_status && st.pose != s->st.pose && st.pose == RW_POSE_STALE)
        link_say(s, "the drone's pose is stale (%.1f s old): alerts carry no position",
                 st.pose_age_ds / 10.0);
    else if (s->have_status && st.pose != s->st.pose && s->st.pose == RW_POSE_STALE)
        link_say(s, "the drone's pose is fresh again");
    s->st = st;
    s->have_status = 1;
    if ((!s->have_alerts || st.seq != s->seq_done) && poll_alerts(s) != 0)
        return;
    if ((!s->have_heat || st.heat_seq != s->heat_done))
        poll_heat(s);
}

static int parse_double(const char *v, double lo, double *out)
{
    char *end;
    *out = strtod(v, &end);
    return *end || end == v || !(*out >= lo) || !isfinite(*out) ? -1 : 0;
}

int main(int argc, char **argv)
{
    station s;
    memset(&s, 0, sizeof s);
    s.o.interval = 0.5;
    s.o.timeout = 1.0;
    s.o.duration = -1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int hv = i + 1 < argc;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--port") && hv) {
            s.o.port = argv[++i];
        } else if (!strcmp(a, "--out") && hv) {
            s.o.out = argv[++i];
        } else if (!strcmp(a, "--config") && hv) {
            s.o.config = argv[++i];
        } else if (!strcmp(a, "--set") && hv) {
            i++; /* rw_config_load */
        } else if ((!strcmp(a, "--interval") || !strcmp(a, "--timeout") ||
                    !strcmp(a, "--duration")) &&
                   hv) {
            double v;
            if (parse_double(argv[++i], !strcmp(a, "--duration") ? 0 : 0.01, &v) != 0) {
                fprintf(stderr, "ripwatch-base: %s needs seconds, got '%s'\n", a, argv[i]);
                return 2;
            }
            if (!strcmp(a, "--interval"))
                s.o.interval = v;
            else if (!strcmp(a, "--timeout"))
                s.o.timeout = v;
            else
                s.o.duration = v;
        } else if (!strcmp(a, "--quiet")) {
            s.o.quiet = 1;
        } else if (!strcmp(a, "--history") && hv) {
            s.o.history = argv[++i];
        } else if (!strcmp(a, "--unit") && hv) {
            s.o.unit = argv[++i];
        } else if (!strcmp(a, "--export") && i + 2 < argc) {
            s.o.export_from = argv[++i];
            s.o.export_to = argv[++i];
        } else if (!strcmp(a, "--out-geojson") && hv) {
            s.o.out_geojson = argv[++i];
        } else if (!strcmp(a, "--daily-report") && hv) {
            s.o.report_date = argv[++i];
        } else if (!strcmp(a, "--out-csv") && hv) {
            s.o.out_csv = argv[++i];
        } else {
            fprintf(stderr, "ripwatch-base: unknown or incomplete argument '%s' (see --help)\n", a);
            return 2;
        }
    }
    if (!s.o.unit)
        s.o.unit = "ripwatch";
    if (s.o.history)
        snprintf(s.history, sizeof s.history, "%s", s.o.history);
    else if (s.o.out)
        snprintf(s.history, sizeof s.history, "%s/history.gpkg", s.o.out);
    if (s.o.export_from || s.o.report_date) {
        char err[1024];
        if (!s.history[0] || (s.o.export_from && s.o.report_date) ||
            (s.o.export_from && !s.o.out_geojson)) {
            fprintf(stderr,
                    "ripwatch-base: --export FROM TO needs --history FILE and --out-geojson "
                    "PATH, --daily-report DATE needs --history FILE; one at a time (see "
                    "--help)\n");
            return 2;
        }
        int rc = s.o.export_from ? rw_gpkg_export_geojson(s.history, s.o.export_from, s.o.export_to,
                                                          s.o.out_geojson, err, sizeof err)
                                 : rw_gpkg_daily_report(s.history, s.o.report_date, s.o.out_csv,
                                                        err, sizeof err);
        if (rc != RW_OK) {
            fprintf(stderr, "ripwatch-base: %s\n", err);
            return rc == RW_EINVAL ? 2 : 1;
        }
        return 0;
    }
    if (!s.o.port) {
        fprintf(stderr,
                "ripwatch-base: --port DEVICE or --port tcp:HOST:PORT is required (see --help)\n");
        return 2;
    }
    char err[768];
    if (rw_config_load(&s.cfg, s.o.config, argc - 1, argv + 1, err, sizeof err) != RW_OK) {
        fprintf(stderr, "ripwatch-base: %s\n", err);
        return 2;
    }
    int t = rw_modbus_parse_spec(s.o.port, s.host, sizeof s.host, &s.tcp_port, err, sizeof err);
    if (t < 0) {
        fprintf(stderr, "ripwatch-base: %s\n", err);
        return 2;
    }
    s.tcp = t;
    if (s.o.out) {
        int rc = rw_mkdir_p(s.o.out);
        if (rc == RW_OK)
            open_outputs(&s);
        if (rc != RW_OK || !s.csv || !s.jsonl) {
            fprintf(stderr, "ripwatch-base: %s: cannot write the outputs: %s\n", s.o.out,
                    rc != RW_OK ? rw_strerror(rc) : strerror(errno));
            return 1;
        }
    }
    if (s.history[0]) { /* said now; tried again at each event */
        char herr[1024];
        if (rw_gpkg_open(s.history, &s.gpkg, herr, sizeof herr) != RW_OK)
            history_warn(&s, herr);
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    double t0 = mono_s();
    s.down_since = t0;
    link_say(&s, "polling every %g s", s.o.interval);
    while (!g_stop && (s.o.duration < 0 || mono_s() - t0 < s.o.duration)) {
        double t1 = mono_s();
        poll_once(&s);
        double left = s.o.interval - (mono_s() - t1);
        if (!s.ctx) /* not even open: retry no faster than once a second */
            left = left > 1.0 ? left : 1.0;
        if (s.o.duration >= 0 && mono_s() + left - t0 > s.o.duration)
            left = s.o.duration - (mono_s() - t0);
        if (left > 0)
            nap(left);
    }
    close_link(&s);
    rw_gpkg_close(s.gpkg);
    if (s.csv)
        fclose(s.csv);
    if (s.jsonl)
        fclose(s.jsonl);
    if (!s.o.quiet) {
        char ts[32];
        utc_now(ts, sizeof ts);
        fprintf(stderr, "%s ripwatch-base: stopped; %ld event%s, %d alert%s active\n", ts, s.events,
                s.events == 1 ? "" : "s", s.n_known, s.n_known == 1 ? "" : "s");
    }
    return 0;
}
