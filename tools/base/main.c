/* main.c - ripwatch-base, the base station: a Modbus client (RTU or TCP,
 * libmodbus) of one or several ripwatch units. It prints each new, changed
 * and cleared rip alert as a line a person can read, appends them to
 * DIR/alerts.csv and DIR/alerts.jsonl, records them in a GeoPackage history
 * (rw_gpkg), publishes them to MQTT, writes the latest heatmap to
 * DIR/heatmap.png, and serves the live map page (--http). It exports the
 * history as GeoJSON and writes the daily report from it as one-shot
 * modes. The parts are in base.h. */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base.h"
#include "rw_cfgfile.h"
#include "rw_config.h"
#include "rw_error.h"
#include "rw_gpkg.h"
#include "rw_modbus.h"
#include "rw_mqtt.h"

static volatile sig_atomic_t g_stop;
static void on_signal(int s)
{
    (void)s;
    g_stop = 1;
}

static void usage(FILE *f)
{
    fprintf(
        f,
        "usage: ripwatch-base --port DEVICE | tcp:HOST:PORT [--unit NAME] [--port ... --unit ...]\n"
        "                     [--out DIR] [--http HOST:PORT] [options]\n"
        "       ripwatch-base --export FROM TO --history FILE.gpkg --out-geojson PATH\n"
        "       ripwatch-base --daily-report YYYY-MM-DD --history FILE.gpkg [--out-csv PATH]\n"
        "\n"
        "The base station of ripwatch: polls one or several ripwatch units over Modbus RTU\n"
        "(a serial device, e.g. /dev/ttyUSB0 on a radio modem) or Modbus TCP, and reports\n"
        "every rip alert that appears, changes or is cleared, as one line on standard\n"
        "output:\n"
        "  2026-06-01T10:15:04Z NEW     rip #1 at 26.7934512, -80.0312345  area 706 m^2 ...\n"
        "(with several units: 2026-06-01T10:15:04Z [north] NEW     rip #1 (R1) at ...).\n"
        "With --out DIR it also appends each event to DIR/alerts.csv (a header line,\n"
        "then one line per event) and DIR/alerts.jsonl (one JSON object per event), and\n"
        "writes the latest likelihood grid to DIR/heatmap.png (8-bit grey, one pixel a\n"
        "grid cell, 255 = likelihood 1), atomically; with several units the files get a\n"
        "last column (field) unit, and the grids go to DIR/heatmap-UNIT.png.\n"
        "Every event also goes into the history, an OGC GeoPackage (--history, by\n"
        "default DIR/history.gpkg with --out): layer rip_events, one point per event in\n"
        "WGS 84, that GDAL and QGIS open as it is. A history that cannot be written\n"
        "gets one warning line; the station and the CSV/JSONL files go on.\n"
        "Alerts whose equivalent-area circles come within --merge-m of each other (two\n"
        "units over one rip, or two regions of one) are one rip (R1, R2, ... on the page\n"
        "and in the history's column rip).\n"
        "Link problems (timeouts, a device that disappears, ripwatch restarting) are\n"
        "reported on standard error; the station keeps retrying and resynchronises.\n"
        "\n"
        "options:\n"
        "  --port SPEC       serial device, or tcp:HOST:PORT (required; repeat for several\n"
        "                    units, at most %d)\n"
        "  --unit NAME       the name of the unit of the --port before it (before any --port:\n"
        "                    the first one's); letters, digits, '.', '_', '-'; default\n"
        "                    ripwatch, or unit1, unit2, ... for several\n"
        "  --out DIR         output directory (created if missing)\n"
        "  --config FILE     ripwatch configuration: [modbus] baud, parity, data_bits,\n"
        "                    stop_bits, slave_id, rs485 (the same file as ripwatch's)\n"
        "  --set S.K=V       override one key, e.g. --set modbus.baud=57600\n"
        "  --interval S      poll period, seconds (default 0.5)\n"
        "  --timeout S       response timeout, seconds (default 1)\n"
        "  --duration S      stop after S seconds (default: run until interrupted)\n"
        "  --quiet           no link messages (events are still printed)\n"
        "  --history FILE    the GeoPackage history (default DIR/history.gpkg with --out)\n"
        "  --merge-m M       alerts whose equivalent-area circles come this close (m) are\n"
        "                    one rip (default 5: overlapping, or nearly)\n"
        "  --http HOST:PORT  serve the live map page (e.g. 127.0.0.1:8080, or :8080 for\n"
        "                    loopback; a public address such as 0.0.0.0:8080 shows it to\n"
        "                    the whole network)\n"
        "  --web DIR         the page's files (default: installed beside the program)\n"
        "  --leaflet DIR     Leaflet (default /usr/share/javascript/leaflet, libjs-leaflet)\n"
        "  --tiles FILE      base map tiles from a local MBTiles file (png, jpg or webp)\n"
        "  --stale S         the page calls a unit stale after S s without an update or\n"
        "                    without new frames (default 4 poll periods, at least 3 s)\n"
        "  --settings-token-file FILE\n"
        "                    let the page write the units' settings (threshold, window,\n"
        "                    smallest region, persistence, clear time, smallest alert\n"
        "                    area) to whoever gives the token in FILE's first line (at\n"
        "                    least 12 characters); without it the page is read-only but\n"
        "                    for acknowledging rips\n"
        "  --mqtt HOST:PORT  publish each event to an MQTT broker, topic\n"
        "                    ripwatch/UNIT/alerts, a GeoJSON Feature (QoS 1); a broker\n"
        "                    that is down is retried and never holds up the station\n"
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
        "exit status: 0 stopped (or the one-shot output written), 1 output directory,\n"
        "page server or broker unusable, or the one-shot mode failed, 2 bad usage.\n",
        BS_MAX_UNITS);
}

static int parse_double(const char *v, double lo, double *out)
{
    char *end;
    *out = strtod(v, &end);
    return *end || end == v || !(*out >= lo) || !isfinite(*out) ? -1 : 0;
}

static int valid_unit(const char *s)
{
    size_t n = strlen(s);
    if (n < 1 || n >= BS_NAME_LEN)
        return 0;
    for (const char *p = s; *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
              *p == '.' || *p == '_' || *p == '-'))
            return 0;
    return 1;
}

/* The page's files: --web, else installed beside the program
 * (PREFIX/bin/ripwatch-base -> PREFIX/share/ripwatch/web), else the source
 * tree's (build/ripwatch-base -> tools/base/web). */
static void find_web(char *out, size_t len)
{
    char exe[PATH_MAX - 64];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    out[0] = 0;
    if (n <= 0)
        return;
    exe[n] = 0;
    char *slash = strrchr(exe, '/');
    if (!slash)
        return;
    *slash = 0;
    const char *rel[] = {"/../share/ripwatch/web", "/../tools/base/web"};
    for (int i = 0; i < 2; i++) {
        char p[PATH_MAX + 64];
        snprintf(p, sizeof p, "%s%s/index.html", exe, rel[i]);
        if (access(p, R_OK) == 0) {
            snprintf(out, len, "%s%s", exe, rel[i]);
            return;
        }
    }
}

static bs_hub g_hub;

int main(int argc, char **argv)
{
    const char *ports[BS_MAX_UNITS], *names[BS_MAX_UNITS] = {0};
    int nports = 0;
    const char *out = NULL, *config = NULL, *history = NULL, *http = NULL, *web = NULL;
    const char *leaflet = "/usr/share/javascript/leaflet", *tiles = NULL, *mqtt = NULL;
    const char *export_from = NULL, *export_to = NULL, *out_geojson = NULL, *report_date = NULL;
    const char *out_csv = NULL, *pending_name = NULL, *token_file = NULL;
    double interval = 0.5, timeout = 1.0, duration = -1, merge_m = 5, stale = -1;
    int quiet = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int hv = i + 1 < argc;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--port") && hv) {
            if (nports == BS_MAX_UNITS) {
                fprintf(stderr, "ripwatch-base: at most %d units (--port)\n", BS_MAX_UNITS);
                return 2;
            }
            ports[nports++] = argv[++i];
            if (pending_name && nports == 1) {
                names[0] = pending_name;
                pending_name = NULL;
            }
        } else if (!strcmp(a, "--unit") && hv) {
            const char *n = argv[++i];
            if (!valid_unit(n)) {
                fprintf(stderr,
                        "ripwatch-base: --unit '%s': 1-63 letters, digits, '.', '_' or '-'\n", n);
                return 2;
            }
            if ((nports ? names[nports - 1] : pending_name) != NULL) {
                fprintf(stderr, "ripwatch-base: --unit '%s': that unit is named already\n", n);
                return 2;
            }
            if (nports)
                names[nports - 1] = n;
            else
                pending_name = n;
        } else if (!strcmp(a, "--out") && hv) {
            out = argv[++i];
        } else if (!strcmp(a, "--config") && hv) {
            config = argv[++i];
        } else if (!strcmp(a, "--set") && hv) {
            i++; /* rw_config_load */
        } else if ((!strcmp(a, "--interval") || !strcmp(a, "--timeout") ||
                    !strcmp(a, "--duration") || !strcmp(a, "--merge-m") || !strcmp(a, "--stale")) &&
                   hv) {
            double v;
            int zero_ok = !strcmp(a, "--duration") || !strcmp(a, "--merge-m");
            if (parse_double(argv[++i], zero_ok ? 0 : 0.01, &v) != 0) {
                fprintf(stderr, "ripwatch-base: %s needs %s, got '%s'\n", a,
                        !strcmp(a, "--merge-m") ? "metres" : "seconds", argv[i]);
                return 2;
            }
            if (!strcmp(a, "--interval"))
                interval = v;
            else if (!strcmp(a, "--timeout"))
                timeout = v;
            else if (!strcmp(a, "--duration"))
                duration = v;
            else if (!strcmp(a, "--merge-m"))
                merge_m = v;
            else
                stale = v;
        } else if (!strcmp(a, "--quiet")) {
            quiet = 1;
        } else if (!strcmp(a, "--history") && hv) {
            history = argv[++i];
        } else if (!strcmp(a, "--http") && hv) {
            http = argv[++i];
        } else if (!strcmp(a, "--web") && hv) {
            web = argv[++i];
        } else if (!strcmp(a, "--leaflet") && hv) {
            leaflet = argv[++i];
        } else if (!strcmp(a, "--tiles") && hv) {
            tiles = argv[++i];
        } else if (!strcmp(a, "--settings-token-file") && hv) {
            token_file = argv[++i];
        } else if (!strcmp(a, "--mqtt") && hv) {
            mqtt = argv[++i];
        } else if (!strcmp(a, "--export") && i + 2 < argc) {
            export_from = argv[++i];
            export_to = argv[++i];
        } else if (!strcmp(a, "--out-geojson") && hv) {
            out_geojson = argv[++i];
        } else if (!strcmp(a, "--daily-report") && hv) {
            report_date = argv[++i];
        } else if (!strcmp(a, "--out-csv") && hv) {
            out_csv = argv[++i];
        } else {
            fprintf(stderr, "ripwatch-base: unknown or incomplete argument '%s' (see --help)\n", a);
            return 2;
        }
    }
    char hist[4096] = "";
    if (history)
        snprintf(hist, sizeof hist, "%s", history);
    else if (out)
        snprintf(hist, sizeof hist, "%s/history.gpkg", out);
    if (export_from || report_date) {
        char err[1024];
        if (!hist[0] || (export_from && report_date) || (export_from && !out_geojson)) {
            fprintf(stderr,
                    "ripwatch-base: --export FROM TO needs --history FILE and --out-geojson "
                    "PATH, --daily-report DATE needs --history FILE; one at a time (see "
                    "--help)\n");
            return 2;
        }
        int rc = export_from ? rw_gpkg_export_geojson(hist, export_from, export_to, out_geojson,
                                                      err, sizeof err)
                             : rw_gpkg_daily_report(hist, report_date, out_csv, err, sizeof err);
        if (rc != RW_OK) {
            fprintf(stderr, "ripwatch-base: %s\n", err);
            return rc == RW_EINVAL ? 2 : 1;
        }
        return 0;
    }
    if (!nports) {
        fprintf(stderr,
                "ripwatch-base: --port DEVICE or --port tcp:HOST:PORT is required (see --help)\n");
        return 2;
    }
    static rw_config cfg;
    char err[1024];
    if (rw_config_load(&cfg, config, argc - 1, argv + 1, err, sizeof err) != RW_OK) {
        fprintf(stderr, "ripwatch-base: %s\n", err);
        return 2;
    }
    bs_hub *h = &g_hub;
    char defnames[BS_MAX_UNITS][16];
    for (int i = 0; i < nports; i++) {
        char host[256];
        int tport;
        if (rw_modbus_parse_spec(ports[i], host, sizeof host, &tport, err, sizeof err) < 0) {
            fprintf(stderr, "ripwatch-base: %s\n", err);
            return 2;
        }
        if (!names[i]) {
            snprintf(defnames[i], sizeof defnames[i], nports == 1 ? "ripwatch" : "unit%d", i + 1);
            names[i] = defnames[i];
        }
        for (int j = 0; j < i; j++)
            if (!strcmp(names[i], names[j])) {
                fprintf(stderr, "ripwatch-base: two units are named '%s' (--unit)\n", names[i]);
                return 2;
            }
        bs_hub_add_unit(h, names[i], ports[i]);
    }
    char webdir[PATH_MAX] = "";
    if (web)
        snprintf(webdir, sizeof webdir, "%s", web);
    else
        find_web(webdir, sizeof webdir);
    if (http && !webdir[0]) {
        fprintf(stderr, "ripwatch-base: --http: the page's files were not found beside the "
                        "program; give --web DIR\n");
        return 1;
    }
    char token[128] = "";
    if (token_file) {
        FILE *tf = fopen(token_file, "r");
        if (!tf || !fgets(token, sizeof token, tf)) {
            fprintf(stderr, "ripwatch-base: %s: cannot read the token: %s\n", token_file,
                    tf ? "empty file" : strerror(errno));
            if (tf)
                fclose(tf);
            return 2;
        }
        fclose(tf);
        token[strcspn(token, "\r\n")] = 0;
        if (strlen(token) < 12) {
            fprintf(stderr, "ripwatch-base: %s: the token must be at least 12 characters\n",
                    token_file);
            return 2;
        }
        if (!http) {
            fprintf(stderr, "ripwatch-base: --settings-token-file needs --http\n");
            return 2;
        }
    }
    bs_hub_opts ho = {
        .out = out,
        .history = hist[0] ? hist : NULL,
        .mqtt = mqtt,
        .merge_m = merge_m,
        .poll_s = interval,
        .stale_s = stale > 0 ? stale : (4 * interval > 3 ? 4 * interval : 3),
        .quiet = quiet,
        .settings_write = token[0] != 0,
    };
    int rc = bs_hub_init(h, &ho, err, sizeof err);
    if (rc != RW_OK) {
        fprintf(stderr, "ripwatch-base: %s\n", err);
        bs_hub_close(h);
        return rc == RW_EINVAL ? 2 : 1;
    }
    bs_http *srv = NULL;
    if (http) {
        bs_http_opts hto = {.listen = http,
                            .web = webdir,
                            .leaflet = leaflet,
                            .tiles = tiles,
                            .token = token[0] ? token : NULL};
        rc = bs_http_start(h, &hto, &srv, err, sizeof err);
        if (rc != RW_OK) {
            fprintf(stderr, "ripwatch-base: %s\n", err);
            bs_hub_close(h);
            return rc == RW_EINVAL ? 2 : 1;
        }
        if (!quiet) {
            char ts[32];
            bs_utc(bs_now(), ts, sizeof ts);
            fprintf(stderr, "%s ripwatch-base: the map page is at http://%s%s/\n", ts,
                    http[0] == ':' ? "127.0.0.1" : "", http);
        }
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);

    static bs_poller pl[BS_MAX_UNITS];
    for (int i = 0; i < nports; i++) {
        pl[i] = (bs_poller){.hub = h,
                            .u = i,
                            .port = ports[i],
                            .cfg = &cfg,
                            .interval = interval,
                            .timeout = timeout,
                            .stop = &g_stop};
        if (bs_poller_start(&pl[i]) != RW_OK) {
            fprintf(stderr, "ripwatch-base: %s: cannot start its thread\n", ports[i]);
            g_stop = 1;
            for (int j = 0; j < i; j++)
                bs_poller_join(&pl[j]);
            bs_hub_stop(h);
            bs_http_stop(srv);
            bs_hub_close(h);
            return 1;
        }
    }
    double t0 = bs_mono();
    int mqtt_seen = -1;
    while (!g_stop && (duration < 0 || bs_mono() - t0 < duration)) {
        struct timespec ts = {0, 50 * 1000 * 1000};
        nanosleep(&ts, NULL);
        if (h->mqtt) { /* the broker's state changes, each said once */
            char line[512];
            int k = rw_mqtt_status((rw_mqtt *)h->mqtt, line, sizeof line);
            if (k != mqtt_seen) {
                mqtt_seen = k;
                bs_hub_set_mqtt(h, line);
                if (!quiet && line[0]) {
                    char t[32];
                    bs_utc(bs_now(), t, sizeof t);
                    fprintf(stderr, "%s ripwatch-base: mqtt: %s\n", t, line);
                }
            }
        }
    }
    g_stop = 1;
    for (int i = 0; i < nports; i++)
        bs_poller_join(&pl[i]);
    bs_hub_stop(h);
    bs_http_stop(srv);
    int active = 0;
    for (int i = 0; i < h->n_units; i++)
        active += h->unit[i].n_known;
    long events = h->events;
    bs_hub_close(h);
    if (!quiet) {
        char ts[32];
        bs_utc(bs_now(), ts, sizeof ts);
        fprintf(stderr, "%s ripwatch-base: stopped; %ld event%s, %d alert%s active\n", ts, events,
                events == 1 ? "" : "s", active, active == 1 ? "" : "s");
    }
    return 0;
}
