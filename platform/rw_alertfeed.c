/* rw_alertfeed.c - regions -> observations -> alerts -> history (see
 * rw_alertfeed.h). */
#include "rw_alertfeed.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_georip.h"

struct rw_alertfeed {
    rw_alerts alerts;
    void *alerts_mem;
    rw_alert_obs *obs;
    rw_georegion *geo;
    int max_obs, update_frames;
    int have_ref;
    int stale;         /* the position is held, not measured */
    double lat0, lon0; /* reference of the matching plane */
    long updates;
    double last_t;
    rw_alert_record hist[RW_ALERT_HISTORY];
    int n_hist;
    long dropped;
};

static rw_alert_params params(const rw_pipeline *p)
{
    const rw_config *c = &p->cfg;
    rw_alert_params ap = {c->alert_persist_s, c->alert_clear_s,
                          p->lut ? c->alert_match_m : c->alert_match_px,
                          c->fusion_mode == RW_FUSION_CURRENT ? 0.0 : 1.0 / 3};
    return ap;
}

int rw_alertfeed_start(rw_alertfeed **out, const rw_pipeline *p)
{
    *out = NULL;
    rw_alertfeed *f = calloc(1, sizeof *f);
    if (!f)
        return RW_ENOMEM;
    f->max_obs = p->cfg.max_regions;
    f->update_frames = p->cfg.alert_update_frames;
    rw_arena a;
    rw_arena_measure(&a);
    rw_alerts_layout(&f->alerts, &a, f->max_obs + p->cfg.alert_max, f->max_obs);
    size_t need = a.used;
    f->alerts_mem = malloc(need);
    f->obs = calloc((size_t)f->max_obs, sizeof *f->obs);
    f->geo = calloc((size_t)f->max_obs, sizeof *f->geo);
    if (!f->alerts_mem || !f->obs || !f->geo) {
        rw_alertfeed_stop(f);
        return RW_ENOMEM;
    }
    rw_arena_init(&a, f->alerts_mem, need);
    rw_alerts_layout(&f->alerts, &a, f->max_obs + p->cfg.alert_max, f->max_obs);
    rw_alert_params ap = params(p);
    rw_alerts_reset(&f->alerts, &ap);
    *out = f;
    return RW_OK;
}

void rw_alertfeed_set_position_known(rw_alertfeed *f, int known)
{
    if (f)
        f->stale = !known;
}

void rw_alertfeed_set_params(rw_alertfeed *f, const rw_pipeline *p)
{
    if (!f)
        return;
    rw_alert_params ap = params(p);
    rw_alerts_set_params(&f->alerts, &ap);
}

static double stream_s(const rw_pipeline *p)
{
    return p->st.frames / p->fps;
}

static double strength(const rw_alert_obs *o)
{
    return o->evidence > 0 ? o->evidence : o->peak_l;
}

/* The history after an update: new alerts get a record, records whose id
 * is no longer tracked are cleared, active ones follow their alert. */
static void record(rw_alertfeed *f, double t)
{
    const rw_alerts *a = &f->alerts;
    for (int i = 0; i < f->n_hist; i++) {
        rw_alert_record *r = &f->hist[i];
        if (!isnan(r->cleared_s))
            continue;
        const rw_alert *al = NULL;
        for (int k = 0; k < a->n && !al; k++)
            if (a->trk[k].raised && a->trk[k].id == r->id)
                al = &a->trk[k];
        if (!al) {
            r->cleared_s = t;
            continue;
        }
        r->last_seen_s = al->last_seen_s;
        if (al->seen && strength(&al->obs) > strength(&r->best))
            r->best = al->obs;
    }
    for (int k = 0; k < a->n; k++) {
        const rw_alert *al = &a->trk[k];
        if (!al->raised)
            continue;
        int known = 0;
        for (int i = 0; i < f->n_hist && !known; i++)
            known = f->hist[i].id == al->id && isnan(f->hist[i].cleared_s);
        if (known)
            continue;
        if (f->n_hist == RW_ALERT_HISTORY) {
            f->dropped++;
            continue;
        }
        rw_alert_record *r = &f->hist[f->n_hist++];
        r->id = al->id;
        r->first_seen_s = al->first_seen_s;
        r->raised_s = t;
        r->cleared_s = NAN;
        r->last_seen_s = al->last_seen_s;
        r->at_raise = r->best = al->obs;
    }
}

void rw_alertfeed_update(rw_alertfeed *f, rw_pipeline *p)
{
    /* once per stream time (the end of a run may follow a periodic update) */
    if (!f || (f->updates > 0 && stream_s(p) == f->last_t) ||
        rw_pipeline_update_regions(p) != RW_OK)
        return;
    int nr = p->regions.n < f->max_obs ? p->regions.n : f->max_obs;
    int geo = p->lut != NULL && nr > 0 && rw_georegions_stats(p, f->geo) == RW_OK;
    double sx = rw_pipeline_sx(p), sy = rw_pipeline_sy(p);
    int n = 0;
    for (int i = 0; i < nr; i++) {
        const rw_region *r = &p->regions.reg[i];
        if (geo && f->geo[i].area_m2 < p->cfg.alert_min_area_m2)
            continue;
        rw_alert_obs *o = &f->obs[n++];
        memset(o, 0, sizeof *o);
        o->peak_l = r->peak_l;
        o->mean_l = r->mean_l;
        o->evidence = p->cfg.fusion_mode == RW_FUSION_CURRENT ? r->z_peak : 0;
        o->px = (r->cx + 0.5) * sx - 0.5;
        o->py = (r->cy + 0.5) * sy - 0.5;
        if (geo) {
            const rw_georegion *g = &f->geo[i];
            if (!f->have_ref) {
                f->lat0 = g->lat;
                f->lon0 = g->lon;
                f->have_ref = 1;
            }
            rw_alerts_local_xy(f->lat0, f->lon0, g->lat, g->lon, &o->x, &o->y);
            o->has_geo = 1;
            o->stale = f->stale;
            o->lat_deg = g->lat;
            o->lon_deg = g->lon;
            o->area = g->area_m2;
            o->speed_m_s = g->offshore_m_s; /* the mean current's offshore component */
            o->speed_sigma_m_s = g->offshore_sigma_m_s;
            o->heading_deg = g->heading_deg;
        } else {
            o->x = o->px;
            o->y = o->py;
            o->area = r->area_px * sx * sy;
        }
    }
    if (p->lut && nr > 0) /* also after a failure part-way */
        rw_georegions_free(f->geo, nr);
    double t = stream_s(p);
    rw_alerts_update(&f->alerts, f->obs, n, t);
    record(f, t);
    f->updates++;
    f->last_t = t;
}

int rw_alertfeed_after_frame(rw_alertfeed *f, rw_pipeline *p)
{
    if (!f || p->st.frames % f->update_frames != 0)
        return 0;
    rw_alertfeed_update(f, p);
    return 1;
}

const rw_alerts *rw_alertfeed_alerts(const rw_alertfeed *f)
{
    return &f->alerts;
}

long rw_alertfeed_updates(const rw_alertfeed *f)
{
    return f ? f->updates : 0;
}

int rw_alertfeed_history(const rw_alertfeed *f, const rw_alert_record **out, long *dropped)
{
    *out = f ? f->hist : NULL;
    if (dropped)
        *dropped = f ? f->dropped : 0;
    return f ? f->n_hist : 0;
}

void rw_alertfeed_stop(rw_alertfeed *f)
{
    if (!f)
        return;
    free(f->alerts_mem);
    free(f->obs);
    free(f->geo);
    free(f);
}
