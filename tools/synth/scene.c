/* scene.c - ripwatch-synth's scenes: the table of what each scene is (its
 * camera defaults, rip layout and field condition) and the set-up that fills
 * a scene from its table entry and the seed. */
#include <math.h>
#include <string.h>

#include "synth.h"

/* The first six scenes are the same beach seen the common way with different
 * currents (and camera); the later ones are one rip under a field condition. */
const sy_scene_def sy_scenes[] = {
    /* name      height  pitch fps shore_row rips          overcast jitter cond */
    {"one-rip", 45.0, -50.0, 0, 0.30, SY_RIPS_ONE, 0, 0.0, SY_COND_NONE},
    {"two-rips", 45.0, -50.0, 0, 0.30, SY_RIPS_TWO, 0, 0.0, SY_COND_NONE},
    {"no-rip", 45.0, -50.0, 0, 0.30, SY_RIPS_NONE, 0, 0.0, SY_COND_NONE},
    {"jitter", 45.0, -50.0, 0, 0.30, SY_RIPS_ONE, 0, 1.5, SY_COND_NONE},
    {"oblique", 45.0, -50.0, 0, 0.30, SY_RIPS_OBLIQUE, 0, 0.0, SY_COND_NONE},
    {"nadir", 90.0, -90.0, 0, 0.30, SY_RIPS_ONE, 0, 0.0, SY_COND_NONE},
    {"drift", 45.0, -50.0, 0, 0.30, SY_RIPS_ONE, 0, 0.5, SY_COND_DRIFT},
    {"high", 100.0, -50.0, 30, 0.30, SY_RIPS_ONE, 0, 0.0, SY_COND_NONE},
    {"overcast", 45.0, -50.0, 0, 0.30, SY_RIPS_ONE, 1, 0.0, SY_COND_NONE},
    {"jetty", 50.0, -42.0, 0, 0.30, SY_RIPS_ONE, 0, 0.0, SY_COND_JETTY},
    {"curved", 45.0, -50.0, 0, 0.20, SY_RIPS_ONE, 0, 0.0, SY_COND_CURVED},
};
const int sy_n_scenes = (int)(sizeof sy_scenes / sizeof sy_scenes[0]);

const sy_scene_def *scene_find(const char *name)
{
    for (int i = 0; i < sy_n_scenes; i++)
        if (strcmp(name, sy_scenes[i].name) == 0)
            return &sy_scenes[i];
    return NULL;
}

/* Curved shore: the angle (deg) of the shore normal where the shoreline
 * circle of radius R leaves the frame (first point outside, going from the
 * apex toward +x; the camera is symmetric about x = 0), 90 if it does not. */
static double shore_exit_deg(const sy_camera *c, int w, int h, double R)
{
    double lo = 0.0, hi = -1.0;
    for (double d = 0.05; d < 90.0; d += 0.05) {
        double th = d * SY_PI / 180.0, u, v;
        int out = ground_to_pixel(c, R * sin(th), R * cos(th) - R, &u, &v) || u > w - 1 ||
                  v > h - 1 || u < 0 || v < 0;
        if (out) {
            hi = d;
            break;
        }
        lo = d;
    }
    if (hi < 0.0)
        return 90.0;
    for (int it = 0; it < 40; it++) {
        double d = 0.5 * (lo + hi), th = d * SY_PI / 180.0, u, v;
        int out = ground_to_pixel(c, R * sin(th), R * cos(th) - R, &u, &v) || u > w - 1 ||
                  v > h - 1 || u < 0 || v < 0;
        if (out)
            hi = d;
        else
            lo = d;
    }
    return 0.5 * (lo + hi);
}

/* The camera: the scene's defaults where the user set nothing, and the
 * distance back from the shoreline that puts it at the scene's row. */
static void place_camera(sy_scene *s, const sy_scene_def *d)
{
    if (isnan(s->cam_h))
        s->cam_h = d->cam_h;
    if (isnan(s->pitch_deg))
        s->pitch_deg = d->pitch_deg;
    if (isnan(s->hfov_deg))
        s->hfov_deg = 70.0;
    if (d->fps && !s->fps_set) {
        s->fps_num = d->fps;
        s->fps_den = 1;
    }
    if (isnan(s->cam_back)) {
        /* put the shoreline 30 % of the height below the centre of the frame
         * (row ~0.8 h), leaving a band of sand at the bottom; a = depression
         * angle of that row (> 90 deg: it looks back, the camera is offshore).
         * curved: the apex of the headland 20 % below the centre (row ~0.7 h),
         * the shore falling away toward the bottom corners. */
        double p = s->pitch_deg * SY_PI / 180.0;
        double f = (s->width / 2.0) / tan(s->hfov_deg * SY_PI / 360.0);
        double a = -p + atan((d->shore_row * s->height) / f);
        s->cam_back = s->cam_h * cos(a) / sin(a);
    }
    s->yaw_deg = 90.0; /* sea to the east */
    s->roll_deg = 0.0;
    s->lat_deg = 26.793436; /* Palm Beach, FL (the paper's first site) */
    s->lon_deg = -80.031638;
}

/* The beach every scene shares for a seed: breaker line, waves, drift. */
static void draw_beach(sy_scene *s, const sy_scene_def *d, uint64_t *r)
{
    s->y_break = rnd_range(r, 36.0, 42.0);
    s->break_wiggle = rnd_range(r, 2.0, 4.0);
    s->wave_c = rnd_range(r, 3.6, 4.4);
    s->wave_len = rnd_range(r, 26.0, 34.0);
    s->wave_phase = rnd01(r);
    s->wave_dir_deg = 0.0;
    s->swell_amp = 0.10;
    s->feeder_frac = 0.40;
    double dang = rnd_range(r, -20.0, 20.0) * SY_PI / 180.0; /* drift: near alongshore */
    double dsp = rnd_range(r, 0.03, 0.07) * (rnd01(r) < 0.5 ? -1.0 : 1.0);
    s->drift_u = dsp * cos(dang);
    s->drift_v = fabs(dsp) * sin(dang);
    s->longshore = 0.0;
    s->n_rips = 0;
    s->n_struct = 0;
    s->shore_r = 0.0;
    s->overcast = d->overcast;
    if (s->overcast)
        s->swell_amp = 0.06; /* flat light: the swell shows less */
}

/* Where the rips are (their strength comes later), or the oblique waves. */
static void lay_out_currents(sy_scene *s, const sy_scene_def *d, uint64_t *r)
{
    double rx0 = rnd_range(r, -8.0, 8.0);
    switch (d->rips) {
    case SY_RIPS_ONE:
        s->n_rips = 1;
        s->rip[0].x0 = rx0;
        break;
    case SY_RIPS_TWO:
        s->n_rips = 2;
        s->rip[0].x0 = -24.0 + 0.5 * rx0;
        s->rip[1].x0 = 22.0 + 0.5 * rnd_range(r, -8.0, 8.0);
        break;
    case SY_RIPS_OBLIQUE: {
        double sign = rnd01(r) < 0.5 ? -1.0 : 1.0;
        s->wave_dir_deg = sign * rnd_range(r, 20.0, 30.0);
        s->longshore = sign * rnd_range(r, 0.55, 0.75); /* down-drift of the waves */
        break;
    }
    default:
        break;
    }
}

/* jetty: its centre line, width and length, m (the rip runs along it). */
typedef struct {
    double x, w, len;
} sy_jetty;

/* A jetty from the beach straight out to sea near the image centre; a
 * detached breakwater on its other side, beyond the surf zone. */
static void place_jetty(sy_scene *s, uint64_t *r2, sy_jetty *j)
{
    double jx = rnd_range(r2, -5.0, 5.0);
    double jw = rnd_range(r2, 4.0, 6.0);
    double jl = rnd_range(r2, 50.0, 70.0);
    s->jetty_side = rnd01(r2) < 0.5 ? -1 : 1;
    sy_struct *t = &s->st[0];
    t->type = ST_JETTY;
    t->x0 = jx - 0.5 * jw;
    t->x1 = jx + 0.5 * jw;
    t->y0 = -6.0; /* its root on the beach */
    t->y1 = jl;
    double bl = rnd_range(r2, 20.0, 30.0), bw = rnd_range(r2, 4.0, 6.0);
    double bx = jx - s->jetty_side * rnd_range(r2, 30.0, 40.0), by = rnd_range(r2, 63.0, 72.0);
    t = &s->st[1];
    t->type = ST_BREAKWATER;
    t->x0 = bx - 0.5 * bl;
    t->x1 = bx + 0.5 * bl;
    t->y0 = by - 0.5 * bw;
    t->y1 = by + 0.5 * bw;
    s->n_struct = 2;
    j->x = jx;
    j->w = jw;
    j->len = jl;
}

/* Rip p's strength, width and bend; along a jetty (j not NULL) its place;
 * then where along its axis it peaks and where its head is. */
static void draw_rip(sy_scene *s, sy_rip *p, uint64_t *r, const sy_jetty *j)
{
    p->peak = rnd_range(r, 0.80, 1.00);
    p->sigma = rnd_range(r, 6.5, 8.0);
    p->bend = rnd_range(r, -6.0, 6.0);
    p->y_widen = s->y_break;
    p->y_fade = s->y_break;
    if (j) {
        /* structurally controlled: straight along the jetty, its axis one
         * sigma off the jetty's edge, widening and slowing past the tip */
        p->bend = 0.0;
        p->x0 = j->x + s->jetty_side * (0.5 * j->w + p->sigma);
        p->y_widen = j->len + 6.0;
        p->y_fade = j->len;
    }
    /* locate peak and head along the axis */
    double best = -1.0;
    double ymax = fmax(s->y_break, p->y_fade) + 60.0;
    p->y_peak = 0.0;
    p->y_head = 0.0;
    for (double y = 0.0; y < ymax; y += 0.05) {
        double fr = jet_axis_speed_frac(s, p, y);
        if (fr > best + 1e-12) {
            best = fr;
            p->y_peak = y;
        }
        if (fr >= RIP_TRUTH_FRACTION)
            p->y_head = y;
    }
    /* the plateau spans the surf zone: report its middle as the peak */
    double lo = -1.0, hi = -1.0;
    for (double y = 0.0; y < ymax; y += 0.05) {
        if (jet_axis_speed_frac(s, p, y) >= best - 1e-6) {
            if (lo < 0.0)
                lo = y;
            hi = y;
        }
    }
    if (lo >= 0.0)
        p->y_peak = 0.5 * (lo + hi);
}

/* curved: the radius that turns the shore normal by the drawn angle where the
 * shoreline leaves the frame (bisection: the exit angle falls as R grows), and
 * the rip where the shore normal is 6-14 deg off the image vertical (x0: its
 * arc length along the shoreline from the apex). */
static void place_headland(sy_scene *s, uint64_t *r2)
{
    s->shore_edge_deg = rnd_range(r2, 22.0, 28.0);
    sy_camera c;
    camera_setup(&c, s);
    double lo = 5.0, hi = 1e5;
    for (int it = 0; it < 80; it++) {
        double R = sqrt(lo * hi);
        if (shore_exit_deg(&c, s->width, s->height, R) > s->shore_edge_deg)
            lo = R;
        else
            hi = R;
    }
    s->shore_r = sqrt(lo * hi);
    double th0 = rnd_range(r2, 6.0, 14.0) * (rnd01(r2) < 0.5 ? -1.0 : 1.0);
    s->rip[0].x0 = s->shore_r * th0 * SY_PI / 180.0;
}

/* drift: the gimbal drifts 1.1-1.7 px/s sideways, 0.15-0.35 px/s up or down,
 * the rate varying by 20-30 % over 6-9 s. */
static void draw_drift(sy_scene *s, uint64_t *r2)
{
    s->drift_rate[0] = rnd_range(r2, 1.1, 1.7) * (rnd01(r2) < 0.5 ? -1.0 : 1.0);
    s->drift_rate[1] = rnd_range(r2, 0.15, 0.35) * (rnd01(r2) < 0.5 ? -1.0 : 1.0);
    s->drift_var = rnd_range(r2, 0.2, 0.3);
    s->drift_period = rnd_range(r2, 6.0, 9.0);
    s->drift_phase = rnd_range(r2, 0.0, 2.0 * SY_PI);
}

/* Fill the scene from its table entry (s->def) and seed. Camera and size
 * fields that the user set (>= 0 / non-NaN) are kept. The first six scenes
 * draw from one stream in a fixed order; the later ones draw the same beach
 * from it (so drift, high, overcast, jetty and curved share one-rip's waves,
 * breaker line, drift and rip strength for a seed) and their own parameters
 * from a second stream. */
void scene_setup(sy_scene *s)
{
    const sy_scene_def *d = s->def;
    uint64_t r = s->seed * 0x2545F4914F6CDD1Dull + 0x5EED;
    uint64_t r2 = s->seed * 0x9E3779B97F4A7C15ull + 0xC0DE;

    place_camera(s, d);
    draw_beach(s, d, &r);
    lay_out_currents(s, d, &r);
    sy_jetty jetty;
    if (d->cond == SY_COND_JETTY)
        place_jetty(s, &r2, &jetty);
    for (int k = 0; k < s->n_rips; k++)
        draw_rip(s, &s->rip[k], &r, d->cond == SY_COND_JETTY ? &jetty : NULL);
    if (d->cond == SY_COND_CURVED)
        place_headland(s, &r2);
    if (d->cond == SY_COND_DRIFT)
        draw_drift(s, &r2);
    if (isnan(s->jitter_px))
        s->jitter_px = d->jitter_px;
}
