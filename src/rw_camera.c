/* rw_camera.c - pinhole + Brown camera, pose rotation and the ray/sphere
 * intersection (derivation in docs/embedding.md). Set-up time only. */
#include "rw_camera.h"

#include <math.h>

#include "rw_error.h"

#define DEG (3.14159265358979323846 / 180.0)

/* WGS84 */
#define WGS84_A 6378137.0
#define WGS84_F (1.0 / 298.257223563)

void rw_intrinsics_from_hfov(rw_intrinsics *in, int width, int height, double hfov_deg)
{
    in->width = width;
    in->height = height;
    in->fx = in->fy = (width / 2.0) / tan(hfov_deg * DEG / 2.0);
    in->cx = (width - 1) / 2.0;
    in->cy = (height - 1) / 2.0;
    in->k1 = in->k2 = in->p1 = in->p2 = in->k3 = 0;
}

double rw_earth_radius(double lat_deg)
{
    double e2 = WGS84_F * (2 - WGS84_F);
    double s = sin(lat_deg * DEG), w = 1 - e2 * s * s;
    double M = WGS84_A * (1 - e2) / (w * sqrt(w)); /* meridian */
    double N = WGS84_A / sqrt(w);                  /* prime vertical */
    return sqrt(M * N);
}

int rw_camera_init(rw_camera *c, const rw_intrinsics *in, const rw_pose *pose)
{
    if (!(in->fx > 0) || !(in->fy > 0) || !isfinite(in->cx) || !isfinite(in->cy) ||
        !(pose->height_m > 0) || !isfinite(pose->yaw_deg) || !isfinite(pose->pitch_deg) ||
        !isfinite(pose->roll_deg) || !(fabs(pose->lat_deg) <= 90) || !(fabs(pose->lon_deg) <= 360))
        return RW_EINVAL;
    c->in = *in;
    c->pose = *pose;
    c->R = rw_earth_radius(pose->lat_deg);
    double y = pose->yaw_deg * DEG, p = pose->pitch_deg * DEG, r = pose->roll_deg * DEG;
    /* Unrolled axes in ENU: forward f, right r0, camera-up u0. */
    double f[3] = {sin(y) * cos(p), cos(y) * cos(p), sin(p)};
    double r0[3] = {cos(y), -sin(y), 0};
    double u0[3] = {-sin(y) * sin(p), -cos(y) * sin(p), cos(p)};
    /* Roll clockwise seen from behind: the right axis tips down. */
    for (int k = 0; k < 3; k++) {
        double right = r0[k] * cos(r) - u0[k] * sin(r);
        double up = u0[k] * cos(r) + r0[k] * sin(r);
        c->rot[k][0] = right;
        c->rot[k][1] = -up; /* camera y points down */
        c->rot[k][2] = f[k];
    }
    return RW_OK;
}

void rw_camera_distort(const rw_intrinsics *in, double x, double y, double *u, double *v)
{
    double r2 = x * x + y * y;
    double radial = 1 + r2 * (in->k1 + r2 * (in->k2 + r2 * in->k3));
    double xd = x * radial + 2 * in->p1 * x * y + in->p2 * (r2 + 2 * x * x);
    double yd = y * radial + in->p1 * (r2 + 2 * y * y) + 2 * in->p2 * x * y;
    *u = in->fx * xd + in->cx;
    *v = in->fy * yd + in->cy;
}

int rw_camera_undistort(const rw_intrinsics *in, double u, double v, double *x, double *y)
{
    double xd = (u - in->cx) / in->fx, yd = (v - in->cy) / in->fy;
    double X = xd, Y = yd;
    for (int it = 0; it < 50; it++) {
        double r2 = X * X + Y * Y;
        double rad = 1 + r2 * (in->k1 + r2 * (in->k2 + r2 * in->k3));
        double drad = in->k1 + r2 * (2 * in->k2 + 3 * r2 * in->k3); /* d rad / d r2 */
        double fx = X * rad + 2 * in->p1 * X * Y + in->p2 * (r2 + 2 * X * X) - xd;
        double fy = Y * rad + in->p1 * (r2 + 2 * Y * Y) + 2 * in->p2 * X * Y - yd;
        /* Jacobian of the distortion */
        double a = rad + 2 * X * X * drad + 2 * in->p1 * Y + 6 * in->p2 * X;
        double b = 2 * X * Y * drad + 2 * in->p1 * X + 2 * in->p2 * Y;
        double cc = 2 * X * Y * drad + 2 * in->p1 * X + 2 * in->p2 * Y;
        double d = rad + 2 * Y * Y * drad + 6 * in->p1 * Y + 2 * in->p2 * X;
        double det = a * d - b * cc;
        if (!isfinite(det) || fabs(det) < 1e-12)
            return RW_ERANGE;
        double dx = (d * fx - b * fy) / det, dy = (a * fy - cc * fx) / det;
        X -= dx;
        Y -= dy;
        if (fabs(dx) < 1e-14 && fabs(dy) < 1e-14) {
            *x = X;
            *y = Y;
            return RW_OK;
        }
    }
    return RW_ERANGE;
}

int rw_camera_ray(const rw_camera *c, double u, double v, double d[3])
{
    double x, y;
    int rc = rw_camera_undistort(&c->in, u, v, &x, &y);
    if (rc != RW_OK)
        return rc;
    double n = sqrt(x * x + y * y + 1);
    double cam[3] = {x / n, y / n, 1 / n};
    for (int k = 0; k < 3; k++)
        d[k] = c->rot[k][0] * cam[0] + c->rot[k][1] * cam[1] + c->rot[k][2] * cam[2];
    return RW_OK;
}

int rw_camera_ground(const rw_camera *c, double u, double v, double hp, double *s, double *az_deg,
                     double *range)
{
    double d[3];
    int rc = rw_camera_ray(c, u, v, d);
    if (rc != RW_OK)
        return rc;
    double R = c->R, h = c->pose.height_m;
    /* |t d + (R + h) z|^2 = (R + hp)^2  ->  t^2 + 2 B t + C = 0 with
     * B = (R + h) d_z and C = (R + h)^2 - (R + hp)^2 = (h - hp)(2R + h + hp). */
    double B = (R + h) * d[2];
    double C = (h - hp) * (2 * R + h + hp);
    double disc = B * B - C;
    if (d[2] >= 0 || disc < 0 || C <= 0)
        return RW_ERANGE; /* above the horizon (or the surface is above the camera) */
    /* near root -B - sqrt(disc), in the cancellation-free form */
    double t = C / (-B + sqrt(disc));
    double P[3] = {t * d[0], t * d[1], t * d[2]};
    double horiz = sqrt(P[0] * P[0] + P[1] * P[1]);
    double theta = atan2(horiz, R + h + P[2]);
    *s = R * theta;
    double az = atan2(P[0], P[1]) / DEG;
    *az_deg = az < 0 ? az + 360 : az;
    if (range)
        *range = t;
    return RW_OK;
}

void rw_camera_ground_enu(const rw_camera *c, double s, double az_deg, double hp, double e[3])
{
    double R = c->R, th = s / R, a = az_deg * DEG, Rp = R + hp;
    e[0] = Rp * sin(th) * sin(a);
    e[1] = Rp * sin(th) * cos(a);
    e[2] = Rp * cos(th) - (R + c->pose.height_m);
}

int rw_camera_project(const rw_camera *c, const double e[3], double *u, double *v)
{
    double cam[3];
    for (int k = 0; k < 3; k++)
        cam[k] = c->rot[0][k] * e[0] + c->rot[1][k] * e[1] + c->rot[2][k] * e[2];
    if (cam[2] <= 1e-9)
        return RW_ERANGE;
    rw_camera_distort(&c->in, cam[0] / cam[2], cam[1] / cam[2], u, v);
    return RW_OK;
}

double rw_camera_dip_deg(const rw_camera *c)
{
    return acos(c->R / (c->R + c->pose.height_m)) / DEG;
}

int rw_camera_gsd(const rw_camera *c, double u, double v, double *gsd_m)
{
    double s[3], az[3], rg;
    const double du[3] = {0, 1, 0}, dv[3] = {0, 0, 1};
    for (int k = 0; k < 3; k++) {
        int rc = rw_camera_ground(c, u + du[k], v + dv[k], 0, &s[k], &az[k], &rg);
        if (rc != RW_OK)
            return rc;
    }
    double best = 0;
    for (int k = 1; k < 3; k++) { /* local plane: east, north of the nadir */
        double a0 = az[0] * 3.14159265358979323846 / 180, a1 = az[k] * 3.14159265358979323846 / 180;
        double de = s[k] * sin(a1) - s[0] * sin(a0), dn = s[k] * cos(a1) - s[0] * cos(a0);
        double d = sqrt(de * de + dn * dn);
        if (d > best)
            best = d;
    }
    *gsd_m = best;
    return RW_OK;
}
