/* camera.c - the pinhole camera of camera.h. */
#include "camera.h"

#include <math.h>

#include "common.h"

void sf_cam_init(sf_cam *c, int w, int h, double hfov_deg, double alt, double yaw_rel_deg,
                 double pitch_deg, double roll_deg, double px, double py)
{
    double Y = yaw_rel_deg * SF_DEG, P = pitch_deg * SF_DEG, R = roll_deg * SF_DEG;
    double r0[3] = {cos(Y), -sin(Y), 0.0};
    double u0[3] = {-sin(Y) * sin(P), -cos(Y) * sin(P), cos(P)};
    c->w = w;
    c->h = h;
    c->F = 0.5 * w / tan(0.5 * hfov_deg * SF_DEG);
    c->cx = 0.5 * (w - 1);
    c->cy = 0.5 * (h - 1);
    c->pos[0] = px;
    c->pos[1] = py;
    c->pos[2] = alt;
    c->f[0] = sin(Y) * cos(P);
    c->f[1] = cos(Y) * cos(P);
    c->f[2] = sin(P);
    for (int i = 0; i < 3; i++) {
        c->right[i] = r0[i] * cos(R) - u0[i] * sin(R);
        c->up[i] = u0[i] * cos(R) + r0[i] * sin(R);
    }
}

void sf_cam_ray(const sf_cam *c, double u, double v, double d[3])
{
    double a = (u - c->cx) / c->F, b = (v - c->cy) / c->F;
    for (int i = 0; i < 3; i++)
        d[i] = c->f[i] + c->right[i] * a - c->up[i] * b;
}

int sf_cam_ground(const sf_cam *c, double u, double v, double *x, double *y, double *dist)
{
    double d[3];
    sf_cam_ray(c, u, v, d);
    if (d[2] >= -1e-9)
        return 0;
    double t = -c->pos[2] / d[2];
    *x = c->pos[0] + t * d[0];
    *y = c->pos[1] + t * d[1];
    if (dist)
        *dist = t * sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    return 1;
}

int sf_cam_project(const sf_cam *c, double x, double y, double z, double *u, double *v)
{
    double p[3] = {x - c->pos[0], y - c->pos[1], z - c->pos[2]};
    double zc = p[0] * c->f[0] + p[1] * c->f[1] + p[2] * c->f[2];
    if (zc <= 1e-9)
        return 0;
    double xc = p[0] * c->right[0] + p[1] * c->right[1] + p[2] * c->right[2];
    double yc = -(p[0] * c->up[0] + p[1] * c->up[1] + p[2] * c->up[2]);
    *u = c->cx + c->F * xc / zc;
    *v = c->cy + c->F * yc / zc;
    return 1;
}
