/* model.c - ripwatch-synth's scene model: the rip jets, the shore-following
 * coordinates of a curved shore, the structures and the steady surface
 * current they make (see synth.h for the model). */
#include <math.h>

#include "synth.h"

static double jet_sigma(const sy_scene *s, const sy_rip *r, double y)
{
    (void)s;
    return r->sigma * (1.0 + 1.3 * smoothd(r->y_widen - 6.0, r->y_widen + 18.0, y));
}

/* Axis offset of the jet at distance y offshore, and its derivative. */
double jet_axis(const sy_scene *s, const sy_rip *r, double y, double *dxdy)
{
    double L = s->y_break + 22.0;
    double t = y / L;
    if (t < 0.0)
        t = 0.0;
    if (t > 1.0)
        t = 1.0;
    if (dxdy)
        *dxdy = (y > 0.0 && y < L) ? r->bend * 2.0 * t / L : 0.0;
    return r->x0 + r->bend * t * t;
}

/* Along-jet profile: 0 on land, rising through the swash, 1 in the surf zone,
 * fading beyond the breakers; times sigma0/sigma (flux kept as it widens). */
double jet_axis_speed_frac(const sy_scene *s, const sy_rip *r, double y)
{
    double g = smoothd(-3.0, 3.0, y) * (1.0 - smoothd(r->y_fade + 4.0, r->y_fade + 24.0, y));
    return g * r->sigma / jet_sigma(s, r, y);
}

/* Offshore speed of jet r at (x, y) as a fraction of its peak; its axis
 * direction slope in *dxdy. */
double jet_frac(const sy_scene *s, const sy_rip *r, double x, double y, double *dxdy)
{
    double xc = jet_axis(s, r, y, dxdy);
    double sg = jet_sigma(s, r, y);
    double xi = (x - xc) / sg;
    return jet_axis_speed_frac(s, r, y) * exp(-0.5 * xi * xi);
}

/* Shore-following coordinates of ground point (x, y). Straight shore: the
 * ground frame itself (*th = 0, *n = y). Curved shore (a headland: the
 * shoreline is the circle of radius R about (0, -R), through the origin):
 * *th = atan2(x, y + R), the angle of the local shore normal from the ground
 * y axis (clockwise, toward +x), and *n = hypot(x, y + R) - R, the distance
 * from the shoreline (offshore positive). The local offshore unit vector is
 * (sin th, cos th), the alongshore one (cos th, -sin th); along the
 * shoreline the arc length is R th. */
void shore_coords(const sy_scene *s, double x, double y, double *th, double *n)
{
    if (s->shore_r <= 0.0) {
        *th = 0.0;
        *n = y;
        return;
    }
    double R = s->shore_r;
    *th = atan2(x, y + R);
    *n = hypot(x, y + R) - R;
}

/* Alongshore coordinate of a point at angle th, n offshore, relative to rip
 * r and expressed like the straight shore's x: x0 + the distance along the
 * circle of radius R + n from the rip's normal line (so a jet keeps its width
 * in metres as it runs out along the local normal). */
double rip_x(const sy_scene *s, const sy_rip *r, double x, double th, double n)
{
    if (s->shore_r <= 0.0)
        return x;
    return (s->shore_r + n) * (th - r->x0 / s->shore_r) + r->x0;
}

/* Ground point of rip r's coordinates (xr as from rip_x, n offshore). */
void rip_to_ground(const sy_scene *s, const sy_rip *r, double xr, double n, double *x, double *y)
{
    if (s->shore_r <= 0.0) {
        *x = xr;
        *y = n;
        return;
    }
    double R = s->shore_r, th = r->x0 / R + (xr - r->x0) / (R + n);
    *x = (R + n) * sin(th);
    *y = (R + n) * cos(th) - R;
}

/* Distance from (x, y) to structure k (0 inside), m. */
double struct_dist(const sy_struct *t, double x, double y)
{
    double dx = fmax(fmax(t->x0 - x, x - t->x1), 0.0), dy = fmax(fmax(t->y0 - y, y - t->y1), 0.0);
    return hypot(dx, dy);
}

/* Index of the structure covering (x, y), or -1. */
int struct_at(const sy_scene *s, double x, double y)
{
    for (int k = 0; k < s->n_struct; k++)
        if (x >= s->st[k].x0 && x <= s->st[k].x1 && y >= s->st[k].y0 && y <= s->st[k].y1)
            return k;
    return -1;
}

/* The steady surface current at ground point (x, y), m/s; *rip_frac gets the
 * largest jet fraction (for the truth), *gap the breaking gap weight. The
 * terms are computed in shore-following coordinates (alongshore, offshore)
 * and turned into the ground frame (the identity for a straight shore).
 * Structures: no flow through them. Within 2 m of one every term is scaled
 * down smoothly to 0 at its edge (a wall), and on the far side of a jetty
 * from the rip the jet and its feeders are blocked until past its tip. */
void current_at(const sy_scene *s, double x, double y, double *u, double *v, double *rip_frac,
                double *gap)
{
    double uu = s->drift_u, vv = s->drift_v, rf = 0.0, gp = 0.0;
    double th, yy; /* shore normal angle and distance offshore (straight: 0, y) */
    shore_coords(s, x, y, &th, &yy);
    double block = 1.0, wall = 1.0;
    for (int k = 0; k < s->n_struct; k++) {
        const sy_struct *t = &s->st[k];
        wall = fmin(wall, smoothd(0.0, 2.0, struct_dist(t, x, y)));
        if (t->type == ST_JETTY) {
            /* a = distance across the jetty's centre line, positive on the rip's side */
            double a = s->jetty_side * (x - 0.5 * (t->x0 + t->x1));
            double hw = 0.5 * (t->x1 - t->x0);
            block = 1.0 - smoothd(0.0, hw, -a) * (1.0 - smoothd(t->y1, t->y1 + 10.0, y));
        }
    }
    for (int k = 0; k < s->n_rips; k++) {
        const sy_rip *r = &s->rip[k];
        double xr = rip_x(s, r, x, th, yy);
        double dxdy;
        double fr = jet_frac(s, r, xr, yy, &dxdy) * block;
        double vj = r->peak * fr;
        vv += vj;
        uu += vj * dxdy;
        if (fr > rf)
            rf = fr;
        /* feeders: alongshore toward the jet in the inner surf zone */
        double xi = (xr - r->x0) / (2.6 * r->sigma);
        double fx = xi * exp(0.5 * (1.0 - xi * xi)) * block;
        double hy = yy < -1.0 ? 0.0
                              : exp(-((yy - 0.2 * s->y_break) / (0.18 * s->y_break)) *
                                    ((yy - 0.2 * s->y_break) / (0.18 * s->y_break)));
        uu -= s->feeder_frac * r->peak * fx * hy;
        /* breaking gap over the channel, in the surf zone */
        double xg = (xr - jet_axis(s, r, yy, NULL)) / (1.3 * r->sigma);
        double g = exp(-xg * xg);
        if (g > gp)
            gp = g;
    }
    if (s->longshore != 0.0) {
        double yb = s->y_break;
        double prof = smoothd(-1.0, 5.0, yy) *
                      exp(-((yy - 0.55 * yb) / (0.35 * yb)) * ((yy - 0.55 * yb) / (0.35 * yb)));
        uu += s->longshore * prof;
    }
    if (s->shore_r > 0.0) {
        /* (alongshore, offshore) -> ground: alongshore (cos th, -sin th), offshore (sin th, cos th) */
        double gu = uu * cos(th) + vv * sin(th), gv = -uu * sin(th) + vv * cos(th);
        uu = gu;
        vv = gv;
    }
    if (wall < 1.0) {
        uu *= wall;
        vv *= wall;
        rf *= wall;
    }
    *u = uu;
    *v = vv;
    if (rip_frac)
        *rip_frac = rf;
    if (gap)
        *gap = gp;
}
