/* rw_alerts.c - alert tracking: persistence, hysteresis, ids (see rw_alerts.h). */
#include "rw_alerts.h"

#include <math.h>
#include <string.h>

#include "rw_error.h"

#define PI 3.14159265358979323846

void rw_alerts_layout(rw_alerts *a, rw_arena *ar, int cap, int max_obs)
{
    a->cap = cap < 1 ? 1 : cap;
    a->max_obs = max_obs < 1 ? 1 : max_obs;
    a->trk = rw_arena_array(ar, (size_t)a->cap, sizeof *a->trk);
    a->match = rw_arena_array(ar, (size_t)a->cap, sizeof *a->match);
    a->obs_used = rw_arena_alloc(ar, (size_t)a->max_obs);
}

void rw_alerts_set_params(rw_alerts *a, const rw_alert_params *par)
{
    a->par = *par;
    if (a->par.persist_s < 0)
        a->par.persist_s = 0;
    if (a->par.clear_s < 0)
        a->par.clear_s = 0;
    if (!(a->par.chance_l >= 0 && a->par.chance_l < 1))
        a->par.chance_l = 0;
}

void rw_alerts_reset(rw_alerts *a, const rw_alert_params *par)
{
    memset(a->trk, 0, sizeof *a->trk * (size_t)a->cap);
    a->n = 0;
    a->next_id = 1;
    a->raised_total = a->cleared_total = 0;
    a->last_t = -INFINITY;
    rw_alerts_set_params(a, par);
}

static double clamp01(double v)
{
    return v < 0 ? 0 : (v > 1 ? 1 : v);
}

static double confidence(const rw_alert *t, double persist_s, double chance)
{
    double L = clamp01((t->obs.mean_l - chance) / (1 - chance));
    double age = t->last_seen_s - t->first_seen_s;
    double P = persist_s > 0 ? clamp01(age / (2 * persist_s)) : 1.0;
    double S = t->updates_total > 0 ? (double)t->updates_seen / t->updates_total : 0;
    return L * P * S;
}

static double angle_diff(double a, double b)
{
    double d = fmod(fabs(a - b), 360.0);
    return d > 180 ? 360 - d : d;
}

static int changed(const rw_alert *t, double match_dist)
{
    const rw_alert_obs *o = &t->obs, *r = &t->rev_obs;
    double base_area = r->area > 0 ? r->area : 1;
    return hypot(o->x - r->x, o->y - r->y) > RW_ALERT_CHANGE_DIST_FRAC * match_dist ||
           fabs(o->area - r->area) > RW_ALERT_CHANGE_AREA_FRAC * base_area ||
           fabs(o->peak_l - r->peak_l) > RW_ALERT_CHANGE_L ||
           fabs(o->mean_l - r->mean_l) > RW_ALERT_CHANGE_L ||
           fabs(o->speed_m_s - r->speed_m_s) > RW_ALERT_CHANGE_SPEED ||
           angle_diff(o->heading_deg, r->heading_deg) > RW_ALERT_CHANGE_HEADING ||
           fabs(t->confidence - t->rev_conf) > RW_ALERT_CHANGE_CONF;
}

static void mark_revision(rw_alert *t)
{
    t->rev++;
    t->rev_obs = t->obs;
    t->rev_conf = t->confidence;
}

int rw_alerts_update(rw_alerts *a, const rw_alert_obs *obs, int n, double t_s)
{
    if (n < 0 || (n > 0 && !obs) || !isfinite(t_s) || t_s < a->last_t)
        return RW_EINVAL;
    if (n > a->max_obs)
        n = a->max_obs;
    a->last_t = t_s;
    memset(a->obs_used, 0, (size_t)a->max_obs);
    for (int k = 0; k < a->n; k++)
        a->match[k] = -1;
    /* Greedy matching, nearest pair first: O(tracks x obs) per pair, both
     * at most a few dozen. */
    double lim = a->par.match_dist;
    for (;;) {
        int bk = -1, bj = -1;
        double bd = INFINITY;
        for (int k = 0; k < a->n; k++) {
            if (a->match[k] >= 0)
                continue;
            for (int j = 0; j < n; j++) {
                if (a->obs_used[j])
                    continue;
                double d = hypot(obs[j].x - a->trk[k].obs.x, obs[j].y - a->trk[k].obs.y);
                if (d <= lim && d < bd) {
                    bd = d;
                    bk = k;
                    bj = j;
                }
            }
        }
        if (bk < 0)
            break;
        a->match[bk] = bj;
        a->obs_used[bj] = 1;
    }
    /* Matched tracks take the new values; unmatched candidates go, unmatched
     * alerts wait for their clear time. Compact the slots in place (order
     * kept, so ids stay in raise order). */
    int m = 0;
    for (int k = 0; k < a->n; k++) {
        rw_alert t = a->trk[k];
        int j = a->match[k];
        t.updates_total++;
        if (j >= 0) {
            t.obs = obs[j];
            t.last_seen_s = t_s;
            t.updates_seen++;
            t.seen = 1;
        } else {
            t.seen = 0;
            if (!t.raised)
                continue; /* a candidate must be seen in every update */
            if (t_s - t.last_seen_s >= a->par.clear_s) {
                a->cleared_total++;
                continue;
            }
        }
        a->trk[m++] = t;
    }
    a->n = m;
    /* New observations start candidates (while there is room). */
    for (int j = 0; j < n && a->n < a->cap; j++) {
        if (a->obs_used[j])
            continue;
        rw_alert *t = &a->trk[a->n++];
        memset(t, 0, sizeof *t);
        t->obs = obs[j];
        t->first_seen_s = t->last_seen_s = t_s;
        t->updates_seen = t->updates_total = 1;
        t->seen = 1;
    }
    for (int k = 0; k < a->n; k++) {
        rw_alert *t = &a->trk[k];
        t->confidence = confidence(t, a->par.persist_s, a->par.chance_l);
        if (!t->raised && t->seen && t_s - t->first_seen_s >= a->par.persist_s) {
            t->raised = 1;
            t->id = a->next_id++;
            if (a->next_id == 0)
                a->next_id = 1;
            a->raised_total++;
            mark_revision(t);
        } else if (t->raised && changed(t, a->par.match_dist)) {
            mark_revision(t);
        }
    }
    return RW_OK;
}

int rw_alerts_active(const rw_alerts *a)
{
    int c = 0;
    for (int k = 0; k < a->n; k++)
        c += a->trk[k].raised;
    return c;
}

int rw_alerts_list(const rw_alerts *a, const rw_alert **out, int max)
{
    int c = 0;
    if (max <= 0)
        return 0;
    /* Slots are in raise order; when more are raised than fit, drop the
     * least confident (ties: the newest) until they fit. */
    for (int k = 0; k < a->n; k++) {
        const rw_alert *t = &a->trk[k];
        if (!t->raised)
            continue;
        if (c < max) {
            out[c++] = t;
            continue;
        }
        int worst = -1;
        for (int i = 0; i < c; i++)
            if (worst < 0 || out[i]->confidence <= out[worst]->confidence)
                worst = i;
        if (t->confidence > out[worst]->confidence) {
            for (int i = worst; i + 1 < c; i++)
                out[i] = out[i + 1];
            out[c - 1] = t;
        }
    }
    for (int i = 1; i < c; i++) /* id order (insertion sort, c <= a few dozen) */
        for (int j = i; j > 0 && out[j - 1]->id > out[j]->id; j--) {
            const rw_alert *tmp = out[j];
            out[j] = out[j - 1];
            out[j - 1] = tmp;
        }
    return c;
}

void rw_alerts_local_xy(double lat0, double lon0, double lat, double lon, double *x, double *y)
{
    const double a = 6378137.0, f = 1 / 298.257223563, e2 = f * (2 - f);
    double s = sin(lat0 * PI / 180), w = sqrt(1 - e2 * s * s);
    double N = a / w, M = a * (1 - e2) / (w * w * w);
    double dlon = remainder(lon - lon0, 360.0);
    *x = dlon * PI / 180 * N * cos(lat0 * PI / 180);
    *y = (lat - lat0) * PI / 180 * M;
}
