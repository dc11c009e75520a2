/* base.h - ripwatch-base, the base station: its parts and what they share.
 *
 *   main.c   options, start-up, the threads, shut-down
 *   unit.c   one ripwatch unit's Modbus link (libmodbus, RTU or TCP): polls
 *            status, alerts, ground block and heatmap in its own thread
 *   hub.c    the station's state under one lock: each unit's status, the
 *            active rips merged across units, the cleared ones and the
 *            events of the last 24 hours (bounded), acknowledgements; the
 *            outputs of every event (standard output, alerts.csv,
 *            alerts.jsonl, the GeoPackage history, MQTT); the state as JSON
 *   http.c   the map page's server (libmicrohttpd): static files, the state,
 *            Server-Sent Events, acknowledge, MBTiles tiles
 *
 * Times are wall-clock seconds since 1970 (UTC) unless named _mono. */
#ifndef BASE_H
#define BASE_H

#include <pthread.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "rw_regmap.h"

#define BS_MAX_UNITS 8
#define BS_MAX_RIPS (BS_MAX_UNITS * RW_REGMAP_MAX_ALERTS) /* active rips: never full */
#define BS_MAX_MEMBERS 8                                  /* alerts merged into one rip */
#define BS_MAX_CLEARED 100 /* cleared rips kept for the page (24 h) */
#define BS_MAX_EVENTS 1000 /* raised, cleared, acknowledged kept for the page (24 h) */
#define BS_KEEP_S 86400.0  /* how long the page's lists reach back */
#define BS_NAME_LEN 64

enum { BS_LINK_CONNECTING = 0, BS_LINK_OK, BS_LINK_NOISY, BS_LINK_DOWN };

/* The ground block as the station keeps it (docs/modbus.md). */
typedef struct {
    int drone_ok, footprint_ok;
    double lat, lon, height_m, heading_deg, pitch_deg;
    double u[4], v[4], plat[4], plon[4]; /* grid points and their ground positions */
} bs_ground;

/* A unit's settings (holding registers RW_HR_*, docs/modbus.md): as last
 * read, and a write the page asked for (--settings-token-file), done by the
 * unit's poller. */
typedef struct {
    int have;
    uint16_t reg[RW_HR_COUNT];
    int want;
    uint16_t want_reg[RW_HR_COUNT];
    long want_id, done_id;
    int done_rc;
    char done_msg[256];
} bs_settings;

/* One ripwatch unit as the station sees it. Written by its unit thread,
 * read by the server, all under the hub's lock. */
typedef struct {
    char name[BS_NAME_LEN];
    char port[256];
    int link;           /* BS_LINK_* */
    double link_since;  /* when link took its value */
    char link_msg[256]; /* the last thing said about it */
    int have_status;
    rw_regmap_snapshot st;  /* last status (alerts and grid not used) */
    uint16_t link_bad_prev; /* the server's bad-frame count at the last poll */
    double bad_at;          /* when bad frames were last counted */
    double last_update;     /* last good poll */
    double last_progress;   /* last time frames grew */
    bs_ground ground;
    int grid_w, grid_h;
    uint16_t grid_seq;
    double grid_time;
    uint8_t grid[RW_REGMAP_MAX_CELLS];
    bs_settings set;
    rw_regmap_alert known[RW_REGMAP_MAX_ALERTS]; /* the unit's alerts at the last poll */
    int n_known;
} bs_unit;

/* One unit's alert inside a merged rip. */
typedef struct {
    int unit;
    rw_regmap_alert a;
} bs_member;

typedef struct {
    long key; /* station-wide number, R<key> */
    int nmem;
    bs_member mem[BS_MAX_MEMBERS];
    double raised, updated, cleared; /* cleared 0 while active */
    int acked;
    double ack_at;
    char ack_by[BS_NAME_LEN];
    rw_regmap_alert sum; /* the merged view (sum_rip) */
    int sum_geo;
    char units[BS_MAX_UNITS * (BS_NAME_LEN + 1)]; /* "north,south" */
} bs_rip;

typedef struct {
    double at;
    char kind[16]; /* raised, changed, cleared, acknowledged */
    long key;
    char unit[BS_NAME_LEN];
    unsigned id;
    int geo;
    double lat, lon, speed_m_s;
    char by[BS_NAME_LEN];
} bs_event;

typedef struct {
    const char *out;     /* DIR for alerts.csv/jsonl/heatmap.png, or NULL */
    const char *history; /* GeoPackage, or NULL */
    const char *mqtt;    /* host:port, or NULL */
    double merge_m;      /* outlines this close (m) are one rip */
    double poll_s;       /* the units' poll period */
    double stale_s;      /* no update this long: stale */
    int quiet;
    int settings_write; /* the page may write the settings (with the token) */
} bs_hub_opts;

typedef struct bs_hub {
    pthread_mutex_t lock;     /* the state */
    pthread_mutex_t out_lock; /* the outputs (emit), never taken with lock held */
    pthread_cond_t changed;
    bs_hub_opts o;
    int n_units;
    bs_unit unit[BS_MAX_UNITS];
    int n_rips;
    bs_rip rip[BS_MAX_RIPS];
    bs_rip cleared[BS_MAX_CLEARED]; /* ring, newest at cleared_head - 1 */
    int cleared_head, n_cleared;
    bs_event ev[BS_MAX_EVENTS]; /* ring */
    int ev_head, n_ev;
    long next_key, next_write;
    uint64_t rev;       /* changes with anything the page shows */
    uint64_t major_rev; /* ... but a unit's counters (frames, uptime, fps) */
    uint64_t lists_rev; /* changes with the cleared rips and the events */
    int stopping;
    long events;       /* unit events since start (out_lock) */
    FILE *csv, *jsonl; /* out_lock */
    void *gpkg;        /* rw_gpkg, out_lock */
    char hist_msg[1024];
    void *mqtt; /* rw_mqtt */
    char mqtt_msg[512];
    double started;
} bs_hub;

double bs_now(void);
double bs_mono(void);
void bs_utc(double t, char *buf, size_t len); /* ISO 8601, seconds */

/* hub.c. Every bs_hub_* but init/close/lock takes the lock itself. */
int bs_hub_init(bs_hub *h, const bs_hub_opts *o, char *err, size_t errlen);
void bs_hub_close(bs_hub *h);
int bs_hub_add_unit(bs_hub *h, const char *name, const char *port);
void bs_hub_link(bs_hub *h, int u, int link, const char *msg);
void bs_hub_status(bs_hub *h, int u, const rw_regmap_snapshot *st, const rw_regmap_link *lk);
void bs_hub_ground(bs_hub *h, int u, const bs_ground *g);
void bs_hub_alerts(bs_hub *h, int u, const rw_regmap_alert *now, int n);
void bs_hub_clear_unit(bs_hub *h, int u); /* ripwatch restarted: its alerts are cleared */
void bs_hub_grid(bs_hub *h, int u, int w, int hh, uint16_t seq, const uint8_t *cells);
/* 0, RW_EINVAL (no such rip), or 1 when it was acknowledged already. */
int bs_hub_ack(bs_hub *h, long key, const char *by);
/* Settings: the poller reports what it read; the server asks for a write and
 * waits at most timeout_s for the poller's answer (0 applied, else a
 * negative code with msg); the poller takes a pending write (1) and reports
 * it done. */
void bs_hub_settings_read(bs_hub *h, int u, const uint16_t *reg);
int bs_hub_settings_get(bs_hub *h, const char *unit, int *u, uint16_t *reg);
int bs_hub_settings_write(bs_hub *h, int u, const uint16_t *reg, double timeout_s, char *msg,
                          size_t len);
int bs_hub_settings_take(bs_hub *h, int u, uint16_t *reg, long *id);
void bs_hub_settings_done(bs_hub *h, int u, long id, int rc, const char *msg);
/* The page's state (docs/base-station.md) as JSON, malloc'd; NULL out of memory. */
char *bs_hub_state_json(bs_hub *h, size_t *len);
/* One unit's latest grid as JSON, malloc'd; NULL if none. */
char *bs_hub_grid_json(bs_hub *h, const char *unit, size_t *len);
/* The cleared rips and the events of the last 24 hours, newest first, as
 * JSON, malloc'd (the state says their lists_rev). */
char *bs_hub_lists_json(bs_hub *h, size_t *len);
/* Wait until rev differs from *rev or timeout_s passes; *rev and *major get
 * the current ones. Returns 2 on a major change, 1 when only a unit's
 * counters changed, 0 on time-out, -1 when stopping. */
int bs_hub_wait(bs_hub *h, uint64_t *rev, uint64_t *major, double timeout_s);
/* Sleep s seconds, or less when stopping (then -1). */
int bs_hub_sleep(bs_hub *h, double s);
void bs_hub_set_mqtt(bs_hub *h, const char *line);
void bs_hub_stop(bs_hub *h);
int bs_units_merge(const rw_regmap_alert *a, const rw_regmap_alert *b, double merge_m);
double bs_distance_m(double lat1, double lon1, double lat2, double lon2);

/* unit.c */
typedef struct {
    bs_hub *hub;
    int u;
    const char *port;
    void *cfg; /* rw_config */
    double interval, timeout;
    volatile sig_atomic_t *stop;
    pthread_t th;
} bs_poller;
int bs_poller_start(bs_poller *p);
void bs_poller_join(bs_poller *p);

/* http.c */
typedef struct bs_http bs_http;
typedef struct {
    const char *listen; /* HOST:PORT */
    const char *web;    /* the page's files */
    const char *leaflet;
    const char *tiles; /* MBTiles, or NULL */
    const char *token; /* the settings' token, or NULL: read-only */
} bs_http_opts;
int bs_http_start(bs_hub *h, const bs_http_opts *o, bs_http **out, char *err, size_t errlen);
void bs_http_stop(bs_http *s);

#endif
