/* rw_modbus_feed.c - the Modbus feed (see rw_modbus.h): the server started
 * from a run's configuration, settings written by a client applied to the
 * pipeline and the alert feed, the status, alerts and heatmap published
 * after each frame, the ground block from the lookup table in use. Uses
 * the server (rw_modbus.c) through rw_modbus.h only. */
#include "rw_modbus.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "rw_alertfeed.h"
#include "rw_error.h"
#include "rw_lutbuild.h"

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

struct rw_modbus_feed {
    rw_modbus *srv;
    rw_alertfeed *af; /* the run's alerts (not owned) */
    rw_regmap_snapshot *snap;
    uint8_t *grid;
    const rw_alert **list;
    int max_alerts;
    double t0, fps_t, fps_frames_at;
    double fps_est;
    uint16_t applied_gen;
    int state;
    rw_regmap_ground table_ground; /* the ground block of the table in use */
    int position_known;            /* 0: the table's position is held (no fix) */
};

static uint16_t clamp_u16(double v)
{
    return v <= 0 ? 0 : (v >= 65535 ? 65535 : (uint16_t)(v + 0.5));
}

int rw_modbus_feed_start(rw_modbus_feed **out, const char *spec, const rw_pipeline *p,
                         rw_alertfeed *af, char *err, size_t errlen)
{
    *out = NULL;
    const rw_config *c = &p->cfg;
    rw_modbus_feed *f = calloc(1, sizeof *f);
    if (!f) {
        rw_errf(err, errlen, "modbus %s: out of memory", spec);
        return RW_ENOMEM;
    }
    f->af = af;
    f->max_alerts = c->alert_max;
    f->snap = malloc(sizeof *f->snap);
    f->grid = calloc((size_t)c->mb_heat_w * c->mb_heat_h, 1);
    f->list = calloc((size_t)f->max_alerts, sizeof *f->list);
    if (!f->snap || !f->grid || !f->list) {
        rw_errf(err, errlen, "modbus %s: out of memory", spec);
        rw_modbus_feed_stop(f);
        return RW_ENOMEM;
    }
    if (rw_regmap_init(f->snap, f->max_alerts, c->mb_heat_w, c->mb_heat_h) != RW_OK) {
        rw_errf(err, errlen, "modbus: bad register map geometry");
        rw_modbus_feed_stop(f);
        return RW_EINVAL;
    }
    f->t0 = f->fps_t = mono_s();
    f->snap->start_unix = (uint32_t)time(NULL);
    f->snap->state = RW_STATE_STARTING;
    f->snap->coords = p->lut != NULL;
    f->position_known = 1;
    rw_modbus_feed_set_ground(f, p);

    rw_modbus_params mp;
    memset(&mp, 0, sizeof mp);
    mp.spec = spec;
    mp.baud = c->mb_baud;
    mp.parity = c->mb_parity == RW_PARITY_EVEN ? 'E' : (c->mb_parity == RW_PARITY_ODD ? 'O' : 'N');
    mp.data_bits = c->mb_data_bits;
    mp.stop_bits = c->mb_stop_bits;
    mp.slave = c->mb_slave_id;
    mp.rs485 = c->mb_rs485;
    mp.retry_s = c->mb_retry_s;
    mp.max_alerts = f->max_alerts;
    mp.heat_w = c->mb_heat_w;
    mp.heat_h = c->mb_heat_h;
    /* Ranges: those of the configuration keys. The window can shrink to
     * 0.1 s and grow back up to the length its memory was sized for at
     * start-up (the fusion keeps one bit plane per frame of it); a
     * whole-clip likelihood (window 0) has no planes and stays 0:
     * docs/modbus.md. */
    uint16_t win = clamp_u16(c->window_s * 10);
    rw_regmap_limits *l = &mp.limits;
    l->min[RW_HR_THRESHOLD] = 0, l->max[RW_HR_THRESHOLD] = 1000;
    l->min[RW_HR_WINDOW] = win > 0 ? 1 : 0, l->max[RW_HR_WINDOW] = win;
    l->min[RW_HR_MIN_AREA] = 1, l->max[RW_HR_MIN_AREA] = 65535;
    l->min[RW_HR_PERSIST] = 0, l->max[RW_HR_PERSIST] = 6000;
    l->min[RW_HR_CLEAR] = 0, l->max[RW_HR_CLEAR] = 6000;
    l->min[RW_HR_ALERT_AREA] = 0, l->max[RW_HR_ALERT_AREA] = 65535;
    mp.settings.v[RW_HR_THRESHOLD] = clamp_u16(c->threshold * 1000);
    mp.settings.v[RW_HR_WINDOW] = win;
    mp.settings.v[RW_HR_MIN_AREA] = clamp_u16(c->min_area_px);
    mp.settings.v[RW_HR_PERSIST] = clamp_u16(c->alert_persist_s * 10);
    mp.settings.v[RW_HR_CLEAR] = clamp_u16(c->alert_clear_s * 10);
    mp.settings.v[RW_HR_ALERT_AREA] = clamp_u16(c->alert_min_area_m2);
    int rc = rw_modbus_start(&f->srv, &mp, err, errlen);
    if (rc != RW_OK) {
        rw_modbus_feed_stop(f);
        return rc;
    }
    rw_modbus_publish(f->srv, f->snap);
    *out = f;
    return RW_OK;
}

void rw_modbus_feed_before_frame(rw_modbus_feed *f, rw_pipeline *p)
{
    rw_regmap_settings s;
    if (!f || !rw_modbus_take_settings(f->srv, &s))
        return;
    p->cfg.threshold = s.v[RW_HR_THRESHOLD] / 1000.0;
    p->cfg.min_area_px = s.v[RW_HR_MIN_AREA];
    p->cfg.alert_persist_s = s.v[RW_HR_PERSIST] / 10.0;
    p->cfg.alert_clear_s = s.v[RW_HR_CLEAR] / 10.0;
    p->cfg.alert_min_area_m2 = s.v[RW_HR_ALERT_AREA];
    if (p->window_frames > 0 && s.v[RW_HR_WINDOW] > 0) {
        int frames = (int)(s.v[RW_HR_WINDOW] / 10.0 * p->fps + 0.5);
        frames = frames < 1 ? 1 : (frames > p->window_frames ? p->window_frames : frames);
        if (rw_pipeline_set_window(p, frames) == RW_OK)
            p->cfg.window_s = s.v[RW_HR_WINDOW] / 10.0;
    }
    rw_alertfeed_set_params(f->af, p);
    f->snap->settings_gen++;
}

static double stream_s(const rw_pipeline *p)
{
    return p->st.frames / p->fps;
}

/* The alert feed's list and the heatmap grid. */
static void publish_alerts(rw_modbus_feed *f, const rw_pipeline *p)
{
    const rw_alerts *a = rw_alertfeed_alerts(f->af);
    int nl = rw_alerts_list(a, f->list, f->max_alerts);
    rw_regmap_set_alerts(f->snap, f->list, nl, rw_alerts_active(a));
    rw_regmap_downsample(p->lik, p->w, p->h, f->grid, f->snap->heat_w, f->snap->heat_h);
    rw_regmap_set_heatmap(f->snap, f->grid, (uint32_t)(stream_s(p) * 10 + 0.5),
                          rw_pipeline_likelihood_frames(p));
}

static void publish_status(rw_modbus_feed *f, const rw_pipeline *p, int state)
{
    double t = mono_s();
    rw_regmap_snapshot *s = f->snap;
    s->state = (uint16_t)state;
    s->uptime_s = (uint32_t)(t - f->t0);
    s->frames = (uint32_t)p->st.frames;
    s->stream_ds = (uint32_t)(stream_s(p) * 10 + 0.5);
    s->coords = p->lut != NULL;
    s->glare_pm = clamp_u16(p->st.glare_cover * 1000 + 0.5);
    if (t - f->fps_t >= 1.0) { /* processing rate over the last second or so */
        f->fps_est = (p->st.frames - f->fps_frames_at) / (t - f->fps_t);
        f->fps_t = t;
        f->fps_frames_at = p->st.frames;
    }
    s->fps_x100 =
        state == RW_STATE_RUNNING || state == RW_STATE_NO_POSE ? clamp_u16(f->fps_est * 100) : 0;
    rw_modbus_publish(f->srv, s);
}

void rw_modbus_feed_after_frame(rw_modbus_feed *f, rw_pipeline *p, int updated)
{
    if (!f)
        return;
    if (updated)
        publish_alerts(f, p);
    publish_status(f, p, p->lut ? RW_STATE_RUNNING : RW_STATE_NO_POSE);
}

void rw_modbus_feed_set_pose(rw_modbus_feed *f, int pose, double age_s)
{
    if (!f)
        return;
    f->snap->pose = (uint16_t)pose;
    f->snap->pose_age_ds = isnan(age_s) || age_s <= 0 ? 0 : clamp_u16(age_s * 10 + 0.5);
}

/* The table's ground block while its position is known; all 0 while it is
 * held. */
static void apply_ground(rw_modbus_feed *f)
{
    rw_regmap_ground none;
    memset(&none, 0, sizeof none);
    rw_regmap_set_ground(f->snap, f->position_known ? &f->table_ground : &none);
}

typedef struct {
    const rw_lut *l;
    rw_camera cam;
} ground_ctx;

static int ground_at(void *ctx, double x, double y, double *lat, double *lon)
{
    ground_ctx *c = ctx;
    return rw_lut_work_to_geo(c->l, &c->cam, x, y, lat, lon) == RW_OK;
}

void rw_modbus_feed_set_ground(rw_modbus_feed *f, const rw_pipeline *p)
{
    if (!f)
        return;
    rw_regmap_ground *g = &f->table_ground;
    memset(g, 0, sizeof *g);
    ground_ctx c;
    c.l = p->lut;
    if (c.l && rw_camera_init(&c.cam, &c.l->in, &c.l->pose) == RW_OK) {
        const rw_pose *ps = &c.l->pose;
        g->flags = RW_GR_FLAG_DRONE;
        g->lat_deg = ps->lat_deg;
        g->lon_deg = ps->lon_deg;
        g->height_m = ps->height_m;
        g->heading_deg = ps->yaw_deg;
        g->pitch_deg = ps->pitch_deg;
        if (rw_regmap_footprint(c.l->w, c.l->h, f->snap->heat_w, f->snap->heat_h, ground_at, &c,
                                g->pt))
            g->flags |= RW_GR_FLAG_FOOTPRINT;
    }
    apply_ground(f);
}

void rw_modbus_feed_set_position_known(rw_modbus_feed *f, int known)
{
    if (!f || f->position_known == (known != 0))
        return;
    f->position_known = known != 0;
    apply_ground(f);
}

void rw_modbus_feed_final(rw_modbus_feed *f, const rw_pipeline *p, int state)
{
    if (!f)
        return;
    publish_alerts(f, p);
    publish_status(f, p, state);
    f->state = state;
}

void rw_modbus_feed_hold(rw_modbus_feed *f, rw_pipeline *p, double hold_s,
                         volatile sig_atomic_t *stop)
{
    if (!f)
        return;
    double end = mono_s() + hold_s;
    while (!*stop && (hold_s < 0 || mono_s() < end)) {
        struct timespec ts = {0, 100 * 1000 * 1000};
        nanosleep(&ts, NULL);
        rw_modbus_feed_before_frame(f, p); /* settings still apply (to the outputs' config) */
        f->snap->uptime_s = (uint32_t)(mono_s() - f->t0);
        rw_modbus_publish(f->srv, f->snap);
    }
}

void rw_modbus_feed_stop(rw_modbus_feed *f)
{
    if (!f)
        return;
    rw_modbus_stop(f->srv);
    free(f->snap);
    free(f->grid);
    free(f->list);
    free(f);
}
