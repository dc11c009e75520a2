/* hub.c - the base station's state, under one lock: each unit's status,
 * the rips merged across units, the cleared rips and the events of the last
 * 24 hours (fixed rings), acknowledgements. Every unit event goes out here:
 * a line on standard output, alerts.csv, alerts.jsonl, the GeoPackage
 * history (rw_gpkg) and MQTT. The state is served as JSON (http.c). */
#define _DEFAULT_SOURCE
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <stddef.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "base.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_gpkg.h"
#include "rw_mqtt.h"

double bs_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

double bs_mono(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

void bs_utc(double t, char *buf, size_t len)
{
    time_t s = (time_t)floor(t);
    struct tm tm;
    gmtime_r(&s, &tm);
    strftime(buf, len, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

/* Great-circle distance on the sphere of the WGS 84 mean radius: enough
 * for rips tens of metres apart. */
double bs_distance_m(double lat1, double lon1, double lat2, double lon2)
{
    const double R = 6371008.8, d = M_PI / 180;
    double p1 = lat1 * d, p2 = lat2 * d, dp = p2 - p1, dl = (lon2 - lon1) * d;
    double a = sin(dp / 2) * sin(dp / 2) + cos(p1) * cos(p2) * sin(dl / 2) * sin(dl / 2);
    return 2 * R * asin(sqrt(a < 1 ? a : 1));
}

/* Two alerts (of two units, or two regions of one) are one rip when their
 * equivalent-area circles come within merge_m of each other. */
int bs_units_merge(const rw_regmap_alert *a, const rw_regmap_alert *b, double merge_m)
{
    if (!(a->flags & RW_AL_FLAG_GEO) || !(b->flags & RW_AL_FLAG_GEO))
        return 0;
    double d =
        bs_distance_m(a->lat_e7 * 1e-7, a->lon_e7 * 1e-7, b->lat_e7 * 1e-7, b->lon_e7 * 1e-7);
    double ra = sqrt(a->area / M_PI), rb = sqrt(b->area / M_PI);
    return d <= ra + rb + merge_m;
}

static struct timespec deadline(double timeout_s);

/* Something the page shows changed (major: more than a unit's counters). */
static void bump(bs_hub *h, int major)
{
    h->rev++;
    if (major)
        h->major_rev++;
    pthread_cond_broadcast(&h->changed);
}

/* ---- outputs of one unit event -------------------------------------------- */

/* DIR/alerts.csv and DIR/alerts.jsonl for appending. An alerts.csv of the
 * other column set (one unit against several) is refused: its rows would
 * not match its header. */
static int open_outputs(bs_hub *h, char *err, size_t errlen)
{
    char path[4096], header[512], first[512] = "";
    struct stat sb;
    snprintf(header, sizeof header,
             "time_utc,event,id,lat_deg,lon_deg,area,area_unit,peak_likelihood,"
             "mean_likelihood,speed_m_s,heading_deg,first_seen_s,last_seen_s,"
             "confidence_pct,seen,revision,evidence,speed_sigma_m_s%s\n",
             h->n_units > 1 ? ",unit" : "");
    snprintf(path, sizeof path, "%s/alerts.csv", h->o.out);
    int fresh = stat(path, &sb) != 0 || sb.st_size == 0;
    if (!fresh) {
        FILE *f = fopen(path, "r");
        if (f) {
            if (!fgets(first, sizeof first, f))
                first[0] = 0;
            fclose(f);
        }
        if (strcmp(first, header)) {
            rw_errf(err, errlen,
                    "%s: its columns are not those of a station of %s; use another --out or "
                    "move the file",
                    path, h->n_units > 1 ? "several units (a last column unit)" : "one unit");
            return RW_EFORMAT;
        }
    }
    h->csv = fopen(path, "a");
    if (h->csv && fresh)
        fputs(header, h->csv);
    snprintf(path, sizeof path, "%s/alerts.jsonl", h->o.out);
    h->jsonl = fopen(path, "a");
    if (!h->csv || !h->jsonl) {
        rw_errf(err, errlen, "%s: cannot write the outputs: %s", h->o.out, strerror(errno));
        return RW_EIO;
    }
    return RW_OK;
}

static void history_warn(bs_hub *h, const char *msg)
{
    if (strcmp(msg, h->hist_msg) == 0)
        return;
    snprintf(h->hist_msg, sizeof h->hist_msg, "%s", msg);
    char ts[32];
    bs_utc(bs_now(), ts, sizeof ts);
    fprintf(stderr, "%s ripwatch-base: warning: history not written: %s\n", ts, msg);
}

/* The event in the history; a history that cannot be opened is tried again
 * at the next event. */
static void history_event(bs_hub *h, const char *ts, const char *kind, const char *unit,
                          const rw_regmap_alert *a, long key, const char *by)
{
    if (!h->o.history)
        return;
    char err[1024];
    if (!h->gpkg && rw_gpkg_open(h->o.history, (rw_gpkg **)&h->gpkg, err, sizeof err) != RW_OK) {
        history_warn(h, err);
        return;
    }
    char rip[32];
    snprintf(rip, sizeof rip, "R%ld", key);
    rw_gpkg_event e = {
        .time_utc = ts,
        .event = kind,
        .unit = unit,
        .alert_id = a->id,
        .has_pos = (a->flags & RW_AL_FLAG_GEO) != 0,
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
        .rip = rip,
        .acknowledged_by = by,
    };
    if (rw_gpkg_append(h->gpkg, &e, err, sizeof err) != RW_OK)
        history_warn(h, err);
    else
        h->hist_msg[0] = 0;
}

static void event_ring(bs_hub *h, double t, const char *kind, long key, const char *unit,
                       const rw_regmap_alert *a, const char *by)
{
    bs_event *e = &h->ev[h->ev_head];
    memset(e, 0, sizeof *e);
    e->at = t;
    snprintf(e->kind, sizeof e->kind, "%s", kind);
    e->key = key;
    snprintf(e->unit, sizeof e->unit, "%s", unit ? unit : "");
    e->id = a->id;
    e->geo = (a->flags & RW_AL_FLAG_GEO) != 0;
    e->lat = a->lat_e7 * 1e-7;
    e->lon = a->lon_e7 * 1e-7;
    e->speed_m_s = a->speed_cms / 100.0;
    snprintf(e->by, sizeof e->by, "%s", by ? by : "");
    h->ev_head = (h->ev_head + 1) % BS_MAX_EVENTS;
    if (h->n_ev < BS_MAX_EVENTS)
        h->n_ev++;
    h->lists_rev++;
}

/* The text an open_memstream FILE wrote, or NULL (and nothing) when it
 * could not be completed. */
static char *memstream_done(FILE *f, char **buf)
{
    if (fclose(f) != 0) {
        free(*buf);
        return NULL;
    }
    return *buf;
}

/* The GeoJSON Feature of one event (MQTT's payload). */
static char *feature_json(const char *ts, const char *kind, const char *unit,
                          const rw_regmap_alert *a, long key, const char *by, size_t *len)
{
    char *buf = NULL;
    FILE *f = open_memstream(&buf, len);
    if (!f)
        return NULL;
    int geo = (a->flags & RW_AL_FLAG_GEO) != 0;
    fprintf(f, "{\"type\": \"Feature\", \"geometry\": ");
    if (geo)
        fprintf(f, "{\"type\": \"Point\", \"coordinates\": [%.7f, %.7f]}", a->lon_e7 * 1e-7,
                a->lat_e7 * 1e-7);
    else
        fprintf(f, "null");
    fprintf(f, ", \"properties\": {\"time_utc\": \"%s\", \"event\": \"%s\", \"unit\": ", ts, kind);
    rw_json_string(f, unit);
    fprintf(f,
            ", \"alert_id\": %u, \"rip\": \"R%ld\", \"area_m2\": %u, \"speed_m_s\": %.2f, "
            "\"speed_sigma_m_s\": %.2f, \"heading_deg\": %.1f, \"likelihood_peak\": %.3f, "
            "\"likelihood_mean\": %.3f, \"confidence\": %.2f, \"evidence\": %.2f, "
            "\"first_seen_s\": %.1f, \"last_seen_s\": %.1f",
            a->id, key, geo ? a->area : 0, a->speed_cms / 100.0, a->speed_sd_cms / 100.0,
            a->heading_dd / 10.0, a->peak_pm / 1000.0, a->mean_pm / 1000.0, a->conf_pct / 100.0,
            a->evidence_c / 100.0, a->first_ds / 10.0, a->last_ds / 10.0);
    if (by) {
        fprintf(f, ", \"acknowledged_by\": ");
        rw_json_string(f, by);
    }
    fprintf(f, "}}");
    return memstream_done(f, &buf);
}

static void mqtt_event(bs_hub *h, const char *ts, const char *kind, const char *unit,
                       const rw_regmap_alert *a, long key, const char *by);

/* The events of one change, written out once the hub's lock is released
 * (emit): standard output, the files, SQLite and MQTT may block, and the
 * page's server must not wait for them. */
typedef struct {
    char what[8]; /* NEW, CHANGED, CLEARED, ACK */
    double t;
    int u;
    rw_regmap_alert a;
    long key;
    char by[BS_NAME_LEN];
} bs_out;

typedef struct {
    int n;
    bs_out o[3 * RW_REGMAP_MAX_ALERTS];
} outbox;

/* Under the lock: the event in the page's list (raised, cleared,
 * acknowledged; not every change) and in the outbox. */
static void queue_event(bs_hub *h, outbox *box, int u, const char *what, const rw_regmap_alert *a,
                        long key, const char *by)
{
    double now = bs_now();
    if (!strcmp(what, "NEW") || !strcmp(what, "CLEARED"))
        event_ring(h, now, !strcmp(what, "NEW") ? "raised" : "cleared", key, h->unit[u].name, a,
                   NULL);
    if (box->n == (int)(sizeof box->o / sizeof box->o[0]))
        return; /* cannot happen: at most 2 x 32 alerts and 8 members a change */
    bs_out *o = &box->o[box->n++];
    snprintf(o->what, sizeof o->what, "%s", what);
    o->t = now;
    o->u = u;
    o->a = *a;
    o->key = key;
    snprintf(o->by, sizeof o->by, "%s", by ? by : "");
}

/* One unit's event: "NEW", "CHANGED", "CLEARED" on the unit's own outputs
 * (as they were with one unit), and in the history and on MQTT as raised,
 * changed, cleared; "ACK" in the history and on MQTT as acknowledged.
 * Called with out_lock held, not the hub's lock. */
static void emit_one(bs_hub *h, const bs_out *o)
{
    char ts[32];
    bs_utc(o->t, ts, sizeof ts);
    const char *unit = h->unit[o->u].name, *what = o->what;
    const rw_regmap_alert *a = &o->a;
    long key = o->key;
    if (!strcmp(what, "ACK")) {
        history_event(h, ts, "acknowledged", unit, a, key, o->by);
        mqtt_event(h, ts, "acknowledged", unit, a, key, o->by);
        return;
    }
    int several = h->n_units > 1;
    int geo = (a->flags & RW_AL_FLAG_GEO) != 0;
    double lat = a->lat_e7 * 1e-7, lon = a->lon_e7 * 1e-7;
    const char *au = geo ? "m^2" : "px";
    if (several)
        printf("%s [%s] %-7s rip #%u (R%ld)", ts, unit, what, a->id, key);
    else
        printf("%s %-7s rip #%u", ts, what, a->id);
    if (geo)
        printf(" at %.7f, %.7f", lat, lon);
    else
        printf(" (no position: ripwatch has no camera pose)");
    printf("  area %u %s  current %.2f", a->area, au, a->speed_cms / 100.0);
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
    h->events++;
    char lats[32] = "", lons[32] = "";
    if (geo) {
        snprintf(lats, sizeof lats, "%.7f", lat);
        snprintf(lons, sizeof lons, "%.7f", lon);
    }
    if (h->csv) {
        fprintf(h->csv, "%s,%s,%u,%s,%s,%u,%s,%.3f,%.3f,%.2f,%.1f,%.1f,%.1f,%u,%d,%u,%.2f,%.2f", ts,
                what, a->id, lats, lons, a->area, au, a->peak_pm / 1000.0, a->mean_pm / 1000.0,
                a->speed_cms / 100.0, a->heading_dd / 10.0, a->first_ds / 10.0, a->last_ds / 10.0,
                a->conf_pct, (a->flags & RW_AL_FLAG_SEEN) ? 1 : 0, a->rev, a->evidence_c / 100.0,
                a->speed_sd_cms / 100.0);
        if (several) {
            fputc(',', h->csv);
            fputs(unit, h->csv); /* a unit name has no comma or quote (main.c) */
        }
        fputc('\n', h->csv);
        fflush(h->csv);
    }
    if (h->jsonl) {
        fprintf(h->jsonl,
                "{\"time\": \"%s\", \"event\": \"%s\", \"id\": %u, \"lat_deg\": %s, \"lon_deg\": "
                "%s, \"area\": %u, \"area_unit\": \"%s\", \"peak_likelihood\": %.3f, "
                "\"mean_likelihood\": %.3f, \"speed_m_s\": %.2f, \"heading_deg\": %.1f, "
                "\"first_seen_s\": %.1f, \"last_seen_s\": %.1f, \"confidence_pct\": %u, "
                "\"seen\": %s, \"revision\": %u, \"evidence\": %.2f, \"speed_sigma_m_s\": %.2f",
                ts, what, a->id, geo ? lats : "null", geo ? lons : "null", a->area, au,
                a->peak_pm / 1000.0, a->mean_pm / 1000.0, a->speed_cms / 100.0,
                a->heading_dd / 10.0, a->first_ds / 10.0, a->last_ds / 10.0, a->conf_pct,
                (a->flags & RW_AL_FLAG_SEEN) ? "true" : "false", a->rev, a->evidence_c / 100.0,
                a->speed_sd_cms / 100.0);
        if (several) {
            fprintf(h->jsonl, ", \"unit\": ");
            rw_json_string(h->jsonl, unit);
        }
        fprintf(h->jsonl, "}\n");
        fflush(h->jsonl);
    }
    const char *kind = !strcmp(what, "NEW")       ? "raised"
                       : !strcmp(what, "CHANGED") ? "changed"
                                                  : "cleared";
    history_event(h, ts, kind, unit, a, key, NULL);
    mqtt_event(h, ts, kind, unit, a, key, NULL);
}

static void emit(bs_hub *h, const outbox *box)
{
    if (!box->n)
        return;
    pthread_mutex_lock(&h->out_lock);
    for (int i = 0; i < box->n; i++)
        emit_one(h, &box->o[i]);
    pthread_mutex_unlock(&h->out_lock);
}

/* ---- merged rips ----------------------------------------------------------- */

/* The merged view: the position is the members' mean, the area the
 * largest, the current and its heading those of the member with the most
 * evidence (then confidence); likelihoods and confidence the largest. */
static void sum_rip(bs_hub *h, bs_rip *r)
{
    rw_regmap_alert s;
    memset(&s, 0, sizeof s);
    double lat = 0, lon = 0;
    int ngeo = 0, best = -1;
    r->units[0] = 0;
    for (int i = 0; i < r->nmem; i++) {
        const rw_regmap_alert *a = &r->mem[i].a;
        if (a->flags & RW_AL_FLAG_GEO) {
            lat += a->lat_e7 * 1e-7;
            lon += a->lon_e7 * 1e-7;
            ngeo++;
        }
        if (best < 0 || a->evidence_c > r->mem[best].a.evidence_c ||
            (a->evidence_c == r->mem[best].a.evidence_c && a->conf_pct > r->mem[best].a.conf_pct))
            best = i;
        s.area = a->area > s.area ? a->area : s.area;
        s.peak_pm = a->peak_pm > s.peak_pm ? a->peak_pm : s.peak_pm;
        s.mean_pm = a->mean_pm > s.mean_pm ? a->mean_pm : s.mean_pm;
        s.conf_pct = a->conf_pct > s.conf_pct ? a->conf_pct : s.conf_pct;
        s.flags |= a->flags & RW_AL_FLAG_SEEN;
        uint32_t seen = a->last_ds - a->first_ds;
        if (seen > s.last_ds)
            s.last_ds = seen;
        int dup = 0;
        for (int j = 0; j < i; j++)
            dup |= r->mem[j].unit == r->mem[i].unit;
        size_t l = strlen(r->units);
        if (!dup)
            snprintf(r->units + l, sizeof r->units - l, "%s%s", l ? "," : "",
                     h->unit[r->mem[i].unit].name);
    }
    if (best >= 0) {
        const rw_regmap_alert *b = &r->mem[best].a;
        s.id = b->id;
        s.speed_cms = b->speed_cms;
        s.speed_sd_cms = b->speed_sd_cms;
        s.heading_dd = b->heading_dd;
        s.evidence_c = b->evidence_c;
    }
    r->sum_geo = ngeo > 0;
    if (ngeo) {
        s.flags |= RW_AL_FLAG_GEO;
        s.lat_e7 = (int32_t)lrint(lat / ngeo * 1e7);
        s.lon_e7 = (int32_t)lrint(lon / ngeo * 1e7);
    }
    r->sum = s;
}

static int find_member(const bs_hub *h, int u, uint16_t id, int *mi)
{
    for (int r = 0; r < h->n_rips; r++)
        for (int i = 0; i < h->rip[r].nmem; i++)
            if (h->rip[r].mem[i].unit == u && h->rip[r].mem[i].a.id == id) {
                *mi = i;
                return r;
            }
    return -1;
}

/* A rip with no member left moves to the cleared ring. */
static void retire_rip(bs_hub *h, int r, double now)
{
    bs_rip *c = &h->cleared[h->cleared_head];
    *c = h->rip[r];
    c->cleared = now;
    h->cleared_head = (h->cleared_head + 1) % BS_MAX_CLEARED;
    if (h->n_cleared < BS_MAX_CLEARED)
        h->n_cleared++;
    h->lists_rev++;
    h->rip[r] = h->rip[--h->n_rips];
}

static void raise_alert(bs_hub *h, outbox *box, int u, const rw_regmap_alert *a)
{
    double now = bs_now();
    int best = -1;
    double bd = 0;
    for (int r = 0; r < h->n_rips; r++) {
        int close = 0;
        double d = INFINITY;
        for (int i = 0; i < h->rip[r].nmem; i++) {
            const bs_member *m = &h->rip[r].mem[i];
            if (bs_units_merge(a, &m->a, h->o.merge_m)) {
                close = 1;
                double di = bs_distance_m(a->lat_e7 * 1e-7, a->lon_e7 * 1e-7, m->a.lat_e7 * 1e-7,
                                          m->a.lon_e7 * 1e-7);
                d = di < d ? di : d;
            }
        }
        if (close && h->rip[r].nmem < BS_MAX_MEMBERS && (best < 0 || d < bd)) {
            best = r;
            bd = d;
        }
    }
    bs_rip *rp;
    if (best >= 0) {
        rp = &h->rip[best];
    } else {
        /* never full: each unit alert is in one rip, and there are at most
         * BS_MAX_UNITS x RW_REGMAP_MAX_ALERTS of them */
        rp = &h->rip[h->n_rips++];
        memset(rp, 0, sizeof *rp);
        rp->key = ++h->next_key;
        rp->raised = now;
    }
    rp->mem[rp->nmem].unit = u;
    rp->mem[rp->nmem].a = *a;
    rp->nmem++;
    rp->updated = now;
    sum_rip(h, rp);
    queue_event(h, box, u, "NEW", a, rp->key, NULL);
}

void bs_hub_alerts(bs_hub *h, int u, const rw_regmap_alert *now, int n)
{
    static _Thread_local outbox box; /* 16 KiB a poller thread, not on its stack */
    box.n = 0;
    pthread_mutex_lock(&h->lock);
    bs_unit *un = &h->unit[u];
    for (int i = 0; i < n; i++) {
        int k = -1;
        for (int j = 0; j < un->n_known; j++)
            if (un->known[j].id == now[i].id)
                k = j;
        int mi, r = k < 0 ? -1 : find_member(h, u, now[i].id, &mi);
        if (r < 0) {
            raise_alert(h, &box, u, &now[i]);
        } else if (un->known[k].rev != now[i].rev) {
            h->rip[r].mem[mi].a = now[i];
            h->rip[r].updated = bs_now();
            sum_rip(h, &h->rip[r]);
            queue_event(h, &box, u, "CHANGED", &now[i], h->rip[r].key, NULL);
        }
    }
    for (int j = 0; j < un->n_known; j++) {
        int found = 0;
        for (int i = 0; i < n; i++)
            found |= un->known[j].id == now[i].id;
        if (found)
            continue;
        int mi, r = find_member(h, u, un->known[j].id, &mi);
        if (r < 0)
            continue; /* not in a rip: never raised here */
        queue_event(h, &box, u, "CLEARED", &un->known[j], h->rip[r].key, NULL);
        {
            bs_rip *rp = &h->rip[r];
            rp->mem[mi] = rp->mem[--rp->nmem];
            rp->updated = bs_now();
            if (rp->nmem == 0)
                retire_rip(h, r, rp->updated);
            else
                sum_rip(h, rp);
        }
    }
    if (n)
        memcpy(un->known, now, sizeof *now * (size_t)n);
    un->n_known = n;
    bump(h, 1);
    pthread_cond_broadcast(&h->changed);
    pthread_mutex_unlock(&h->lock);
    emit(h, &box);
}

void bs_hub_clear_unit(bs_hub *h, int u)
{
    bs_hub_alerts(h, u, NULL, 0);
}

int bs_hub_ack(bs_hub *h, long key, const char *by)
{
    pthread_mutex_lock(&h->lock);
    int r = -1;
    for (int i = 0; i < h->n_rips; i++)
        if (h->rip[i].key == key)
            r = i;
    if (r < 0) {
        pthread_mutex_unlock(&h->lock);
        return RW_EINVAL;
    }
    bs_rip *rp = &h->rip[r];
    if (rp->acked) {
        pthread_mutex_unlock(&h->lock);
        return 1;
    }
    rp->acked = 1;
    rp->ack_at = bs_now();
    snprintf(rp->ack_by, sizeof rp->ack_by, "%s", by);
    outbox *box = malloc(sizeof *box);
    if (box) {
        box->n = 0;
        for (int i = 0; i < rp->nmem; i++)
            queue_event(h, box, rp->mem[i].unit, "ACK", &rp->mem[i].a, key, rp->ack_by);
    }
    event_ring(h, rp->ack_at, "acknowledged", key, rp->units, &rp->sum, rp->ack_by);
    char ts[32], who[BS_NAME_LEN];
    bs_utc(rp->ack_at, ts, sizeof ts);
    snprintf(who, sizeof who, "%s", rp->ack_by);
    bump(h, 1);
    pthread_cond_broadcast(&h->changed);
    pthread_mutex_unlock(&h->lock);
    if (box)
        emit(h, box);
    free(box);
    if (!h->o.quiet)
        fprintf(stderr, "%s ripwatch-base: rip R%ld acknowledged by %s\n", ts, key, who);
    return 0;
}

/* ---- units ---------------------------------------------------------------- */

int bs_hub_add_unit(bs_hub *h, const char *name, const char *port)
{
    if (h->n_units == BS_MAX_UNITS)
        return RW_ERANGE;
    bs_unit *u = &h->unit[h->n_units];
    memset(u, 0, sizeof *u);
    snprintf(u->name, sizeof u->name, "%s", name);
    snprintf(u->port, sizeof u->port, "%s", port);
    u->link = BS_LINK_CONNECTING;
    u->link_since = bs_now();
    return h->n_units++;
}

void bs_hub_link(bs_hub *h, int u, int link, const char *msg)
{
    pthread_mutex_lock(&h->lock);
    bs_unit *un = &h->unit[u];
    if (link >= 0 && un->link != link) {
        un->link = link;
        un->link_since = bs_now();
        bump(h, 1);
    }
    if (msg && strcmp(msg, un->link_msg)) {
        snprintf(un->link_msg, sizeof un->link_msg, "%s", msg);
        bump(h, 1);
    }
    pthread_cond_broadcast(&h->changed);
    pthread_mutex_unlock(&h->lock);
}

void bs_hub_status(bs_hub *h, int u, const rw_regmap_snapshot *st, const rw_regmap_link *lk)
{
    pthread_mutex_lock(&h->lock);
    bs_unit *un = &h->unit[u];
    double now = bs_now();
    if (!un->have_status || st->frames != un->st.frames)
        un->last_progress = now;
    /* noisy: the server counted bad frames from us in the last 10 s */
    if (un->have_status && lk && lk->bad != un->link_bad_prev)
        un->bad_at = now;
    if (lk)
        un->link_bad_prev = lk->bad;
    int link = un->bad_at > 0 && now - un->bad_at < 10 ? BS_LINK_NOISY : BS_LINK_OK;
    int major = !un->have_status || st->state != un->st.state || st->pose != un->st.pose ||
                st->coords != un->st.coords || st->active != un->st.active || link != un->link;
    if (link != un->link) {
        un->link = link;
        un->link_since = now;
    }
    /* the snapshot's status part only: the station keeps alerts and grid itself */
    memcpy(&un->st, st, offsetof(rw_regmap_snapshot, max_alerts));
    un->st.max_alerts = st->max_alerts;
    un->st.n_alerts = st->n_alerts;
    un->st.heat_w = st->heat_w;
    un->st.heat_h = st->heat_h;
    un->have_status = 1;
    un->last_update = now;
    bump(h, major);
    pthread_mutex_unlock(&h->lock);
}

void bs_hub_ground(bs_hub *h, int u, const bs_ground *g)
{
    pthread_mutex_lock(&h->lock);
    h->unit[u].ground = *g;
    bump(h, 1);
    pthread_mutex_unlock(&h->lock);
}

void bs_hub_grid(bs_hub *h, int u, int w, int hh, uint16_t seq, const uint8_t *cells)
{
    pthread_mutex_lock(&h->lock);
    bs_unit *un = &h->unit[u];
    un->grid_w = w;
    un->grid_h = hh;
    un->grid_seq = seq;
    un->grid_time = bs_now();
    memcpy(un->grid, cells, (size_t)w * hh);
    bump(h, 1);
    pthread_cond_broadcast(&h->changed);
    pthread_mutex_unlock(&h->lock);
}

/* ---- settings ---------------------------------------------------------------- */

void bs_hub_settings_read(bs_hub *h, int u, const uint16_t *reg)
{
    pthread_mutex_lock(&h->lock);
    bs_settings *st = &h->unit[u].set;
    if (!st->have || memcmp(st->reg, reg, sizeof st->reg))
        bump(h, 1);
    memcpy(st->reg, reg, sizeof st->reg);
    st->have = 1;
    pthread_mutex_unlock(&h->lock);
}

int bs_hub_settings_get(bs_hub *h, const char *unit, int *u, uint16_t *reg)
{
    pthread_mutex_lock(&h->lock);
    int rc = RW_EINVAL;
    for (int i = 0; i < h->n_units; i++)
        if (!strcmp(h->unit[i].name, unit)) {
            *u = i;
            rc = h->unit[i].set.have ? RW_OK : RW_ENODEV;
            memcpy(reg, h->unit[i].set.reg, sizeof h->unit[i].set.reg);
        }
    pthread_mutex_unlock(&h->lock);
    return rc;
}

int bs_hub_settings_write(bs_hub *h, int u, const uint16_t *reg, double timeout_s, char *msg,
                          size_t len)
{
    struct timespec ts = deadline(timeout_s);
    pthread_mutex_lock(&h->lock);
    bs_settings *st = &h->unit[u].set;
    long id = ++h->next_write;
    memcpy(st->want_reg, reg, sizeof st->want_reg);
    st->want = 1;
    st->want_id = id;
    int rc = RW_ERRNO(ETIMEDOUT);
    snprintf(msg, len, "no answer from the unit within %.0f s", timeout_s);
    while (!h->stopping && st->done_id < id)
        if (pthread_cond_timedwait(&h->changed, &h->lock, &ts) == ETIMEDOUT)
            break;
    if (st->done_id == id) {
        rc = st->done_rc;
        snprintf(msg, len, "%s", st->done_msg);
    } else if (st->want && st->want_id == id) {
        st->want = 0; /* not taken in time: not written */
    } else {
        snprintf(msg, len, "sent to the unit, no answer within %.0f s: it may still apply",
                 timeout_s);
    }
    pthread_mutex_unlock(&h->lock);
    return rc;
}

int bs_hub_settings_take(bs_hub *h, int u, uint16_t *reg, long *id)
{
    pthread_mutex_lock(&h->lock);
    bs_settings *st = &h->unit[u].set;
    int k = st->want;
    if (k) {
        memcpy(reg, st->want_reg, sizeof st->want_reg);
        *id = st->want_id;
        st->want = 0;
    }
    pthread_mutex_unlock(&h->lock);
    return k;
}

void bs_hub_settings_done(bs_hub *h, int u, long id, int rc, const char *msg)
{
    pthread_mutex_lock(&h->lock);
    bs_settings *st = &h->unit[u].set;
    st->done_id = id;
    st->done_rc = rc;
    snprintf(st->done_msg, sizeof st->done_msg, "%s", msg);
    bump(h, 1);
    pthread_cond_broadcast(&h->changed);
    pthread_mutex_unlock(&h->lock);
    if (!h->o.quiet) {
        char ts[32];
        bs_utc(bs_now(), ts, sizeof ts);
        fprintf(stderr, "%s ripwatch-base: %s: settings from the page: %s\n", ts, h->unit[u].name,
                msg);
    }
}

/* ---- the page's state ------------------------------------------------------ */

static const char *link_name(int l)
{
    static const char *n[] = {"connecting", "ok", "noisy", "down"};
    return l >= 0 && l <= 3 ? n[l] : "down";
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

/* Why a unit's data is not live, "" when it is. */
static void stale_reason(const bs_hub *h, const bs_unit *u, double now, char *buf, size_t len)
{
    buf[0] = 0;
    if (!u->have_status)
        snprintf(buf, len, "no answer from the unit yet");
    else if (now - u->last_update > h->o.stale_s)
        snprintf(buf, len, "no update for %.0f s", now - u->last_update);
    else if (u->st.state == RW_STATE_FINISHED || u->st.state == RW_STATE_ERROR ||
             u->st.state == RW_STATE_NO_CAMERA)
        snprintf(buf, len, "ripwatch is %s", state_name(u->st.state));
    else if (now - u->last_progress > h->o.stale_s)
        snprintf(buf, len, "no new frames for %.0f s (landed between sorties?)",
                 now - u->last_progress);
    else if (u->st.pose == RW_POSE_STALE)
        snprintf(buf, len, "the drone's pose is stale (%.1f s old): no positions",
                 u->st.pose_age_ds / 10.0);
}

static void json_alert_fields(FILE *f, const rw_regmap_alert *a, int geo)
{
    if (geo)
        fprintf(f, "\"lat\": %.7f, \"lon\": %.7f, ", a->lat_e7 * 1e-7, a->lon_e7 * 1e-7);
    else
        fprintf(f, "\"lat\": null, \"lon\": null, ");
    fprintf(f,
            "\"area_m2\": %u, \"radius_m\": %.1f, \"speed_m_s\": %.2f, \"speed_sigma_m_s\": %.2f, "
            "\"heading_deg\": %.1f, \"likelihood_peak\": %.3f, \"likelihood_mean\": %.3f, "
            "\"confidence\": %.2f, \"evidence\": %.2f",
            geo ? a->area : 0, geo ? sqrt(a->area / M_PI) : 0.0, a->speed_cms / 100.0,
            a->speed_sd_cms / 100.0, a->heading_dd / 10.0, a->peak_pm / 1000.0, a->mean_pm / 1000.0,
            a->conf_pct / 100.0, a->evidence_c / 100.0);
}

static void json_rip(FILE *f, const bs_hub *h, const bs_rip *r)
{
    fprintf(f, "{\"key\": \"R%ld\", \"units\": [", r->key);
    for (int i = 0; i < r->nmem; i++) {
        fprintf(f, "%s{\"unit\": ", i ? ", " : "");
        rw_json_string(f, h->unit[r->mem[i].unit].name);
        fprintf(f, ", \"id\": %u, \"evidence\": %.2f, \"speed_m_s\": %.2f}", r->mem[i].a.id,
                r->mem[i].a.evidence_c / 100.0, r->mem[i].a.speed_cms / 100.0);
    }
    fprintf(f, "], \"unit_names\": ");
    rw_json_string(f, r->units);
    fprintf(f, ", ");
    json_alert_fields(f, &r->sum, r->sum_geo);
    fprintf(f, ", \"seen_s\": %.1f, \"in_last_update\": %s, \"raised\": %.1f, \"updated\": %.1f",
            r->sum.last_ds / 10.0, (r->sum.flags & RW_AL_FLAG_SEEN) ? "true" : "false", r->raised,
            r->updated);
    /* where it is from the drone that saw it first */
    const bs_unit *u = r->nmem ? &h->unit[r->mem[0].unit] : NULL;
    if (u && u->ground.drone_ok && r->sum_geo) {
        double lat = r->sum.lat_e7 * 1e-7, lon = r->sum.lon_e7 * 1e-7, d = M_PI / 180;
        double dn = bs_distance_m(u->ground.lat, u->ground.lon, lat, u->ground.lon);
        double de = bs_distance_m(lat, u->ground.lon, lat, lon);
        dn = lat >= u->ground.lat ? dn : -dn;
        de = lon >= u->ground.lon ? de : -de;
        double b = atan2(de, dn) / d;
        fprintf(f, ", \"from_drone_m\": %.0f, \"from_drone_bearing_deg\": %.0f", hypot(dn, de),
                b < 0 ? b + 360 : b);
    }
    if (r->cleared > 0)
        fprintf(f, ", \"cleared\": %.1f", r->cleared);
    if (r->acked) {
        fprintf(f, ", \"acknowledged\": {\"by\": ");
        rw_json_string(f, r->ack_by);
        fprintf(f, ", \"at\": %.1f}", r->ack_at);
    } else {
        fprintf(f, ", \"acknowledged\": null");
    }
    fprintf(f, "}");
}

static void json_unit(FILE *f, const bs_hub *h, const bs_unit *u, double now)
{
    char why[160];
    stale_reason(h, u, now, why, sizeof why);
    fprintf(f, "{\"name\": ");
    rw_json_string(f, u->name);
    fprintf(f, ", \"port\": ");
    rw_json_string(f, u->port);
    fprintf(f, ", \"link\": \"%s\", \"link_since\": %.1f, \"link_message\": ", link_name(u->link),
            u->link_since);
    rw_json_string(f, u->link_msg);
    if (u->have_status) {
        const rw_regmap_snapshot *s = &u->st;
        fprintf(f,
                ", \"state\": \"%s\", \"state_code\": %u, \"frames\": %u, \"dropped\": %u, "
                "\"fps\": %.2f, \"uptime_s\": %u, \"active\": %u, \"coords\": %s, "
                "\"pose\": \"%s\", \"pose_age_s\": %.1f, \"glare\": %.3f, \"last_update\": %.1f, "
                "\"last_progress\": %.1f",
                state_name(s->state), s->state, s->frames, s->dropped, s->fps_x100 / 100.0,
                s->uptime_s, s->active, s->coords ? "true" : "false",
                s->pose == RW_POSE_LIVE    ? "live"
                : s->pose == RW_POSE_STALE ? "stale"
                                           : "fixed",
                s->pose_age_ds / 10.0, s->glare_pm / 1000.0, u->last_update, u->last_progress);
    } else {
        fprintf(f, ", \"state\": null");
    }
    fprintf(f, ", \"stale\": %s, \"stale_reason\": ", why[0] ? "true" : "false");
    rw_json_string(f, why);
    const bs_ground *g = &u->ground;
    if (g->drone_ok)
        fprintf(f,
                ", \"drone\": {\"lat\": %.7f, \"lon\": %.7f, \"height_m\": %.1f, "
                "\"heading_deg\": %.1f, \"pitch_deg\": %.1f}",
                g->lat, g->lon, g->height_m, g->heading_deg, g->pitch_deg);
    else
        fprintf(f, ", \"drone\": null");
    if (g->footprint_ok) {
        fprintf(f, ", \"footprint\": [");
        for (int i = 0; i < 4; i++)
            fprintf(f, "%s{\"u\": %.2f, \"v\": %.2f, \"lat\": %.7f, \"lon\": %.7f}", i ? ", " : "",
                    g->u[i], g->v[i], g->plat[i], g->plon[i]);
        fprintf(f, "]");
    } else {
        fprintf(f, ", \"footprint\": null");
    }
    if (u->set.have)
        fprintf(f,
                ", \"settings\": {\"threshold\": %.3f, \"window_s\": %.1f, \"min_area_px\": %u, "
                "\"persist_s\": %.1f, \"clear_s\": %.1f, \"alert_min_area_m2\": %u}",
                u->set.reg[RW_HR_THRESHOLD] / 1000.0, u->set.reg[RW_HR_WINDOW] / 10.0,
                u->set.reg[RW_HR_MIN_AREA], u->set.reg[RW_HR_PERSIST] / 10.0,
                u->set.reg[RW_HR_CLEAR] / 10.0, u->set.reg[RW_HR_ALERT_AREA]);
    else
        fprintf(f, ", \"settings\": null");
    fprintf(f, ", \"grid\": ");
    if (u->grid_w > 0)
        fprintf(f, "{\"w\": %d, \"h\": %d, \"seq\": %u, \"time\": %.1f}", u->grid_w, u->grid_h,
                u->grid_seq, u->grid_time);
    else
        fprintf(f, "null");
    fprintf(f, "}");
}

char *bs_hub_state_json(bs_hub *h, size_t *len)
{
    char *buf = NULL;
    FILE *f = open_memstream(&buf, len);
    if (!f)
        return NULL;
    pthread_mutex_lock(&h->lock);
    double now = bs_now();
    int alarm = 0;
    for (int i = 0; i < h->n_rips; i++)
        alarm |= !h->rip[i].acked;
    fprintf(f,
            "{\"version\": 1, \"now\": %.1f, \"rev\": %llu, \"poll_s\": %.2f, \"stale_s\": %.1f, "
            "\"started\": %.1f, \"alarm\": %s, \"history\": %s, \"settings_write\": %s, "
            "\"mqtt\": ",
            now, (unsigned long long)h->rev, h->o.poll_s, h->o.stale_s, h->started,
            alarm ? "true" : "false", h->o.history ? "true" : "false",
            h->o.settings_write ? "true" : "false");
    rw_json_string(f, h->mqtt_msg);
    fprintf(f, ", \"units\": [");
    for (int i = 0; i < h->n_units; i++) {
        fprintf(f, "%s", i ? ", " : "");
        json_unit(f, h, &h->unit[i], now);
    }
    fprintf(f, "], \"rips\": [");
    for (int i = 0; i < h->n_rips; i++) {
        fprintf(f, "%s", i ? ", " : "");
        json_rip(f, h, &h->rip[i]);
    }
    fprintf(f, "], \"lists_rev\": %llu", (unsigned long long)h->lists_rev);
    fprintf(f, ", \"counts\": {\"cleared\": %d, \"events\": %d", h->n_cleared, h->n_ev);
    fprintf(f, "}}");
    pthread_mutex_unlock(&h->lock);
    return memstream_done(f, &buf);
}

char *bs_hub_lists_json(bs_hub *h, size_t *len)
{
    char *buf = NULL;
    FILE *f = open_memstream(&buf, len);
    if (!f)
        return NULL;
    pthread_mutex_lock(&h->lock);
    double now = bs_now();
    fprintf(f, "{\"lists_rev\": %llu, \"cleared\": [", (unsigned long long)h->lists_rev);
    int first = 1;
    for (int k = 1; k <= h->n_cleared; k++) { /* newest first */
        const bs_rip *r = &h->cleared[(h->cleared_head - k + BS_MAX_CLEARED) % BS_MAX_CLEARED];
        if (now - r->cleared > BS_KEEP_S)
            break;
        fprintf(f, "%s", first ? "" : ", ");
        json_rip(f, h, r);
        first = 0;
    }
    fprintf(f, "], \"events\": [");
    first = 1;
    for (int k = 1; k <= h->n_ev; k++) {
        const bs_event *e = &h->ev[(h->ev_head - k + BS_MAX_EVENTS) % BS_MAX_EVENTS];
        if (now - e->at > BS_KEEP_S)
            break;
        char ts[32];
        bs_utc(e->at, ts, sizeof ts);
        fprintf(
            f,
            "%s{\"at\": %.1f, \"time\": \"%s\", \"event\": \"%s\", \"key\": \"R%ld\", \"unit\": ",
            first ? "" : ", ", e->at, ts, e->kind, e->key);
        rw_json_string(f, e->unit);
        fprintf(f, ", \"id\": %u, ", e->id);
        if (e->geo)
            fprintf(f, "\"lat\": %.7f, \"lon\": %.7f, ", e->lat, e->lon);
        else
            fprintf(f, "\"lat\": null, \"lon\": null, ");
        fprintf(f, "\"speed_m_s\": %.2f, \"by\": ", e->speed_m_s);
        rw_json_string(f, e->by);
        fprintf(f, "}");
        first = 0;
    }
    fprintf(f, "]}");
    pthread_mutex_unlock(&h->lock);
    return memstream_done(f, &buf);
}

char *bs_hub_grid_json(bs_hub *h, const char *unit, size_t *len)
{
    pthread_mutex_lock(&h->lock);
    const bs_unit *u = NULL;
    for (int i = 0; i < h->n_units; i++)
        if (!strcmp(h->unit[i].name, unit))
            u = &h->unit[i];
    if (!u || u->grid_w <= 0) {
        pthread_mutex_unlock(&h->lock);
        return NULL;
    }
    char *buf = NULL;
    FILE *f = open_memstream(&buf, len);
    if (!f) {
        pthread_mutex_unlock(&h->lock);
        return NULL;
    }
    fprintf(f, "{\"unit\": ");
    rw_json_string(f, u->name);
    fprintf(f, ", \"w\": %d, \"h\": %d, \"seq\": %u, \"time\": %.1f, \"cells\": [", u->grid_w,
            u->grid_h, u->grid_seq, u->grid_time);
    for (int i = 0; i < u->grid_w * u->grid_h; i++)
        fprintf(f, i ? ",%u" : "%u", u->grid[i]);
    fprintf(f, "]}");
    pthread_mutex_unlock(&h->lock);
    return memstream_done(f, &buf);
}

static struct timespec deadline(double timeout_s)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts); /* the condition variable's clock (bs_hub_init) */
    double t = ts.tv_sec + ts.tv_nsec * 1e-9 + (timeout_s > 0 ? timeout_s : 0);
    ts.tv_sec = (time_t)t;
    ts.tv_nsec = (long)((t - (double)ts.tv_sec) * 1e9);
    return ts;
}

int bs_hub_wait(bs_hub *h, uint64_t *rev, uint64_t *major, double timeout_s)
{
    struct timespec ts = deadline(timeout_s);
    pthread_mutex_lock(&h->lock);
    int rc = 0;
    while (!h->stopping && h->rev == *rev)
        if (pthread_cond_timedwait(&h->changed, &h->lock, &ts) == ETIMEDOUT)
            break;
    if (h->stopping)
        rc = -1;
    else if (h->major_rev != *major)
        rc = 2;
    else if (h->rev != *rev)
        rc = 1;
    *rev = h->rev;
    *major = h->major_rev;
    pthread_mutex_unlock(&h->lock);
    return rc;
}

int bs_hub_sleep(bs_hub *h, double s)
{
    struct timespec ts = deadline(s);
    pthread_mutex_lock(&h->lock);
    while (!h->stopping)
        if (pthread_cond_timedwait(&h->changed, &h->lock, &ts) == ETIMEDOUT)
            break;
    int rc = h->stopping ? -1 : 0;
    pthread_mutex_unlock(&h->lock);
    return rc;
}

void bs_hub_set_mqtt(bs_hub *h, const char *line)
{
    pthread_mutex_lock(&h->lock);
    snprintf(h->mqtt_msg, sizeof h->mqtt_msg, "%s", line);
    bump(h, 1);
    pthread_mutex_unlock(&h->lock);
}

void bs_hub_stop(bs_hub *h)
{
    pthread_mutex_lock(&h->lock);
    h->stopping = 1;
    pthread_cond_broadcast(&h->changed);
    pthread_mutex_unlock(&h->lock);
}

/* ---- MQTT ----------------------------------------------------------------- */

static void mqtt_event(bs_hub *h, const char *ts, const char *kind, const char *unit,
                       const rw_regmap_alert *a, long key, const char *by)
{
    if (!h->mqtt)
        return;
    size_t len;
    char *js = feature_json(ts, kind, unit, a, key, by, &len);
    if (!js)
        return;
    char topic[128];
    snprintf(topic, sizeof topic, "ripwatch/%s/alerts", unit);
    rw_mqtt_publish((rw_mqtt *)h->mqtt, topic, js, len);
    free(js);
}

/* ---- start, stop ---------------------------------------------------------- */

int bs_hub_init(bs_hub *h, const bs_hub_opts *o, char *err, size_t errlen)
{
    /* the units are added before: the files' columns depend on their number */
    h->o = *o;
    h->started = bs_now();
    pthread_mutex_init(&h->lock, NULL);
    pthread_mutex_init(&h->out_lock, NULL);
    pthread_condattr_t ca;
    pthread_condattr_init(&ca);
    pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
    pthread_cond_init(&h->changed, &ca);
    pthread_condattr_destroy(&ca);
    if (o->out) {
        int rc = rw_mkdir_p(o->out);
        if (rc != RW_OK) {
            rw_errf(err, errlen, "%s: cannot write the outputs: %s", o->out, rw_strerror(rc));
            return RW_EIO;
        }
        if ((rc = open_outputs(h, err, errlen)) != RW_OK)
            return rc;
    }
    if (o->history) { /* said now; tried again at each event */
        char herr[1024];
        if (rw_gpkg_open(o->history, (rw_gpkg **)&h->gpkg, herr, sizeof herr) != RW_OK)
            history_warn(h, herr);
        else /* the rips' numbers go on from the history's */
            h->next_key = rw_gpkg_max_rip((rw_gpkg *)h->gpkg);
    }
    if (o->mqtt) {
        char id[96], host[64] = "";
        gethostname(host, sizeof host - 1);
        snprintf(id, sizeof id, "ripwatch-base-%s-%d", host, (int)getpid());
        int rc = rw_mqtt_open(o->mqtt, id, (rw_mqtt **)&h->mqtt, err, errlen);
        if (rc != RW_OK)
            return rc;
    }
    return RW_OK;
}

void bs_hub_close(bs_hub *h)
{
    if (h->mqtt)
        rw_mqtt_close((rw_mqtt *)h->mqtt, 2.0);
    h->mqtt = NULL;
    rw_gpkg_close((rw_gpkg *)h->gpkg);
    h->gpkg = NULL;
    if (h->csv)
        fclose(h->csv);
    if (h->jsonl)
        fclose(h->jsonl);
    h->csv = h->jsonl = NULL;
}
