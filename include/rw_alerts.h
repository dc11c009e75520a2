/* rw_alerts.h - rip alerts: regions tracked over time.
 *
 * Every few frames the pipeline finds the rip regions of the likelihood so
 * far (rw_pipeline_update_regions); this module turns that stream of
 * observations into alerts a lifeguard can act on:
 *   - matching: an observation belongs to the track whose last position is
 *     nearest, if within match_dist (greedy, nearest pair first, one
 *     observation per track);
 *   - persistence: a new track is a candidate; it is raised as an alert (and
 *     gets its id) only when it has been seen in every update for persist_s;
 *     a candidate missed once is dropped, so one noisy update never raises;
 *   - hysteresis: a raised alert missed by an update stays (flag "seen" off)
 *     and is cleared only when unseen for clear_s, so one missed update
 *     never clears it;
 *   - stable ids: 1, 2, 3, ... in the order alerts are raised, never reused
 *     while the tracker runs (wrapping past 65535 skips 0);
 *   - a revision counter per alert that changes when its values change by
 *     more than the RW_ALERT_CHANGE_* steps (so a base station can report
 *     "changed" without reporting every rounding step);
 *   - confidence 0..1 = L * P * S with
 *       L = (mean likelihood - c) / (1 - c), clamped to 0..1, c the
 *           likelihood of chance (chance_l: 1/3 for the share of frames,
 *           where flow in random directions scores 1/3, see rw_fusion.h;
 *           0 for the mean-current evidence, where 0 is no evidence),
 *       P = min(1, age / (2 persist_s)) (1 when persist_s = 0), age = last
 *           seen - first seen: 1/2 when just raised, 1 after twice that,
 *       S = updates that saw the track / updates since it was first seen.
 *
 * Positions are in a plane chosen by the caller (metres east/north of a
 * fixed point: rw_alerts_local_xy; or input pixels without a camera pose),
 * match_dist in the same unit. Times are seconds of stream time.
 * Memory: rw_alerts_layout() assigns from an arena; nothing else allocates.
 */
#ifndef RW_ALERTS_H
#define RW_ALERTS_H

#include <stdint.h>

#include "rw_arena.h"

/* Change steps that bump an alert's revision. */
#define RW_ALERT_CHANGE_DIST_FRAC 0.1 /* of match_dist */
#define RW_ALERT_CHANGE_AREA_FRAC 0.1 /* relative */
#define RW_ALERT_CHANGE_L 0.05        /* peak or mean likelihood */
#define RW_ALERT_CHANGE_SPEED 0.05    /* m/s */
#define RW_ALERT_CHANGE_HEADING 10.0  /* degrees */
#define RW_ALERT_CHANGE_CONF 0.05

typedef struct {
    double x, y;   /* matching plane (metres or input pixels) */
    double px, py; /* centroid in input pixels (both planes) */
    int has_geo;   /* lat/lon valid */
    int stale;     /* ... but from a held pose: not to be published */
    double lat_deg, lon_deg;
    double area;            /* m^2 (has_geo) or input pixels */
    double peak_l, mean_l;  /* 0..1 */
    double speed_m_s;       /* mean offshore current, m/s (0 without geo) */
    double speed_sigma_m_s; /* its uncertainty, 1 sigma (0: not known) */
    double heading_deg;     /* its direction, clockwise from north */
    double evidence;        /* the region's peak evidence ([fusion] mode current; 0 otherwise) */
} rw_alert_obs;

typedef struct {
    uint16_t id; /* 0 while a candidate */
    int raised;
    int seen;         /* matched by the last update */
    rw_alert_obs obs; /* the last observation */
    double first_seen_s, last_seen_s;
    long updates_seen, updates_total;
    double confidence;    /* 0..1 */
    uint16_t rev;         /* bumped on a significant change (and when raised) */
    rw_alert_obs rev_obs; /* values at the last revision */
    double rev_conf;
} rw_alert;

typedef struct {
    double persist_s;  /* seen continuously this long -> raised */
    double clear_s;    /* unseen this long -> cleared */
    double match_dist; /* plane units */
    double chance_l;   /* the likelihood of chance (confidence above) */
} rw_alert_params;

typedef struct {
    int cap;       /* track slots */
    int max_obs;   /* observations per update */
    rw_alert *trk; /* cap slots, the first n in use */
    int n;
    uint8_t *obs_used; /* max_obs */
    int *match;        /* cap: observation index or -1 */
    uint16_t next_id;
    rw_alert_params par;
    long raised_total, cleared_total;
    double last_t;
} rw_alerts;

/* max_obs observations per update, cap tracks (candidates and alerts). */
void rw_alerts_layout(rw_alerts *a, rw_arena *ar, int cap, int max_obs);
void rw_alerts_reset(rw_alerts *a, const rw_alert_params *par);
/* New parameters from the next update on (tracks are kept). */
void rw_alerts_set_params(rw_alerts *a, const rw_alert_params *par);

/* One update at stream time t_s (non-decreasing) with n observations (at
 * most max_obs are used). Returns RW_OK or RW_EINVAL. */
int rw_alerts_update(rw_alerts *a, const rw_alert_obs *obs, int n, double t_s);

/* The raised alerts, at most max, the most confident kept, in id order
 * (oldest first). Returns how many were written to out. */
int rw_alerts_list(const rw_alerts *a, const rw_alert **out, int max);
/* Raised alerts (seen or within their clear time). */
int rw_alerts_active(const rw_alerts *a);

/* Local metres east/north of (lat0, lon0) on WGS84, with the radii of
 * curvature at lat0 (flat-earth approximation: within 0.1 % up to a few km,
 * enough for matching; positions themselves stay in lat/lon). */
void rw_alerts_local_xy(double lat0, double lon0, double lat, double lon, double *x, double *y);

#endif
