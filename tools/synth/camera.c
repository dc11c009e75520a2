/* camera.c - ripwatch-synth's camera: a pinhole (no lens distortion) over the
 * flat sea-level plane, its rays to and from the ground, and its motion over
 * the clip (jitter, gimbal drift). Its own model, independent of src/: it is
 * what the tests' truth is made with. */
#include <math.h>

#include "synth.h"

void camera_setup(sy_camera *c, const sy_scene *s)
{
    double p = s->pitch_deg * SY_PI / 180.0, yw = s->yaw_deg * SY_PI / 180.0;
    double rl = s->roll_deg * SY_PI / 180.0;
    (void)yw; /* the world frame is aligned with the heading: y = offshore */
    c->c[0] = 0.0;
    c->c[1] = -s->cam_back;
    c->c[2] = s->cam_h;
    double fwd[3] = {0.0, cos(p), sin(p)};
    double up[3] = {0.0, -sin(p), cos(p)};
    double rt[3] = {1.0, 0.0, 0.0};
    /* roll: clockwise seen from behind the camera (the top goes right) */
    for (int i = 0; i < 3; i++) {
        double r2 = cos(rl) * rt[i] - sin(rl) * up[i];
        double u2 = sin(rl) * rt[i] + cos(rl) * up[i];
        c->fwd[i] = fwd[i];
        c->right[i] = r2;
        c->down[i] = -u2;
    }
    c->f = (s->width / 2.0) / tan(s->hfov_deg * SY_PI / 360.0);
    c->cx = (s->width - 1) / 2.0;
    c->cy = (s->height - 1) / 2.0;
}

/* Ray through pixel (u, v) meets z = 0: returns 0 and the ground point and
 * range, or -1 when the ray does not go down (sky). */
int pixel_to_ground(const sy_camera *c, double u, double v, double *x, double *y, double *range)
{
    double d[3];
    for (int i = 0; i < 3; i++)
        d[i] = c->fwd[i] * c->f + c->right[i] * (u - c->cx) + c->down[i] * (v - c->cy);
    if (d[2] > -1e-9)
        return -1;
    double t = -c->c[2] / d[2];
    *x = c->c[0] + t * d[0];
    *y = c->c[1] + t * d[1];
    if (range)
        *range = t * sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    return 0;
}

/* Ground point -> pixel; -1 when behind the camera. */
int ground_to_pixel(const sy_camera *c, double x, double y, double *u, double *v)
{
    double d[3] = {x - c->c[0], y - c->c[1], -c->c[2]};
    double zc = d[0] * c->fwd[0] + d[1] * c->fwd[1] + d[2] * c->fwd[2];
    if (zc <= 1e-9)
        return -1;
    double xc = d[0] * c->right[0] + d[1] * c->right[1] + d[2] * c->right[2];
    double yc = d[0] * c->down[0] + d[1] * c->down[1] + d[2] * c->down[2];
    *u = c->cx + c->f * xc / zc;
    *v = c->cy + c->f * yc / zc;
    return 0;
}

/* Image displacement (px) of a ground point moving at (gu, gv) m/s over dt s. */
double image_speed(const sy_camera *c, double x, double y, double gu, double gv, double dt)
{
    double u0, v0, u1, v1;
    if (ground_to_pixel(c, x, y, &u0, &v0) ||
        ground_to_pixel(c, x + gu * dt, y + gv * dt, &u1, &v1))
        return 0.0;
    return hypot(u1 - u0, v1 - v0);
}

/* Ground area (m^2) seen by pixel (u, v): the quadrilateral of its corners on
 * the ground; 0 if a corner is sky. */
double pixel_area(const sy_camera *c, int u, int v)
{
    static const double du[4] = {-0.5, 0.5, 0.5, -0.5}, dv[4] = {-0.5, -0.5, 0.5, 0.5};
    double x[4], y[4];
    for (int k = 0; k < 4; k++)
        if (pixel_to_ground(c, u + du[k], v + dv[k], &x[k], &y[k], NULL))
            return 0.0;
    double a = 0.0;
    for (int k = 0; k < 4; k++)
        a += x[k] * y[(k + 1) % 4] - x[(k + 1) % 4] * y[k];
    return 0.5 * fabs(a);
}

/* Ground-frame vector (dx alongshore, dy offshore) -> east, north. The ground
 * y axis is the heading yaw (clockwise from north): unit vector (sin yaw,
 * cos yaw) in (east, north); the x axis is to the right of the heading, the
 * heading turned 90 deg clockwise: (cos yaw, -sin yaw). So
 *     east  =  dx cos(yaw) + dy sin(yaw)
 *     north = -dx sin(yaw) + dy cos(yaw). */
void ground_vec_to_en(const sy_scene *s, double dx, double dy, double *east, double *north)
{
    double yw = s->yaw_deg * SY_PI / 180.0;
    *east = dx * cos(yw) + dy * sin(yw);
    *north = -dx * sin(yw) + dy * cos(yw);
}

/* drift: the image offset (px) the gimbal drift has accumulated t s into the
 * clip: rate * integral of (1 + var sin(2 pi t'/T + phase)) dt' from 0. */
void drift_offset(const sy_scene *s, double t, double *dx, double *dy)
{
    double w = 2.0 * SY_PI / s->drift_period;
    double g = t + s->drift_var / w * (cos(s->drift_phase) - cos(w * t + s->drift_phase));
    *dx = s->drift_rate[0] * g;
    *dy = s->drift_rate[1] * g;
}

/* drift: the gimbal yaw and pitch (deg) of a camera turned, without roll, to
 * look along the frame-0 camera's ray through pixel (cx + dx, cy + dy), so that
 * the centre of the new frame shows what frame 0 showed there. For a pure
 * translation of the image this is exact at the image centre only: a real
 * yaw of a tilted camera also turns the image a little about its centre. */
void gimbal_for_offset(const sy_scene *s, const sy_camera *c, double dx, double dy, double *yaw,
                       double *pitch)
{
    double d[3];
    for (int i = 0; i < 3; i++)
        d[i] = c->fwd[i] * c->f + c->right[i] * dx + c->down[i] * dy;
    *yaw = s->yaw_deg + atan2(d[0], d[1]) * 180.0 / SY_PI;
    *pitch = atan2(d[2], hypot(d[0], d[1])) * 180.0 / SY_PI;
}

/* The camera jitter of every frame, jit[2 f], jit[2 f + 1] (px): an AR(1)
 * random walk with stationary std = amplitude/2, clamped to +-amplitude; all
 * 0 without jitter. */
void jitter_offsets(const sy_scene *s, double *jit)
{
    if (s->jitter_px <= 0.0) {
        for (int f = 0; f < 2 * s->frames; f++)
            jit[f] = 0.0;
        return;
    }
    uint64_t js = s->seed ^ 0x4A49545445520000ull;
    double jx = 0, jy = 0, rho = 0.7, sd = 0.5 * s->jitter_px * sqrt(1.0 - rho * rho);
    for (int f = 0; f < s->frames; f++) {
        /* approx. normal: sum of 4 uniforms, std sqrt(4/12) */
        double ex = 0, ey = 0;
        for (int q = 0; q < 4; q++) {
            ex += rnd01(&js) - 0.5;
            ey += rnd01(&js) - 0.5;
        }
        ex /= sqrt(4.0 / 12.0);
        ey /= sqrt(4.0 / 12.0);
        jx = rho * jx + sd * ex;
        jy = rho * jy + sd * ey;
        jx = fmax(-s->jitter_px, fmin(s->jitter_px, jx));
        jy = fmax(-s->jitter_px, fmin(s->jitter_px, jy));
        jit[2 * f] = jx;
        jit[2 * f + 1] = jy;
    }
}

/* drift: with jit the jitter from jitter_offsets and off a copy of it, makes
 * the offsets relative to frame 0 (which shows the reference view, offset
 * [0, 0]), off = the drift plus the jitter, and the gimbal yaw and pitch
 * logged for each frame (2 per frame each). Returns the margin (px) to render
 * around the frame so that every crop at off stays inside. */
int drift_offsets(const sy_scene *s, const sy_camera *c, double *jit, double *off, double *gimbal)
{
    double mx = 0.0;
    for (int f = 0; f < s->frames; f++) {
        double ddx, ddy;
        drift_offset(s, (double)f * s->fps_den / s->fps_num, &ddx, &ddy);
        jit[2 * f] -= off[0];
        jit[2 * f + 1] -= off[1];
        off[2 * f] = ddx + jit[2 * f];
        off[2 * f + 1] = ddy + jit[2 * f + 1];
        mx = fmax(mx, fmax(fabs(off[2 * f]), fabs(off[2 * f + 1])));
        gimbal_for_offset(s, c, off[2 * f], off[2 * f + 1], &gimbal[2 * f], &gimbal[2 * f + 1]);
    }
    jit[0] = jit[1] = 0.0;
    off[0] = off[1] = 0.0;
    return (int)ceil(mx) + 2;
}
