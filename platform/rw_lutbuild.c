/* rw_lutbuild.c - builds the sphere-embedding lookup table in bounded steps
 * (see rw_lutbuild.h; the mathematics is in docs/embedding.md). */
#include "rw_lutbuild.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_geo.h"

#define DEG (3.14159265358979323846 / 180.0)
#define MAX_SAMPLES 12

enum { P_IDLE, P_GROUND, P_Q0, P_POS, P_JAC, P_CELL, P_PIXCELL, P_DONE };

struct rw_lutbuild {
    int w, h, in_w, in_h;
    rw_lutbuild_params p;
    rw_camera cam;
    rw_lut *l;
    int phase, row;
    double nadir_lat, nadir_lon;
    /* scratch, w*h each */
    double *s, *az, *px, *py;
    uint8_t *ok;
    /* footprint samples for W(q) */
    int ns;
    double slat[MAX_SAMPLES * MAX_SAMPLES], slon[MAX_SAMPLES * MAX_SAMPLES];
    double swt[MAX_SAMPLES * MAX_SAMPLES];
    double *dgeo; /* ns*ns geodesic distances */
    double xmin, xmax, ymin, ymax;
};

int rw_lutbuild_init(rw_lutbuild **out, int w, int h, int in_w, int in_h,
                     const rw_lutbuild_params *p)
{
    *out = NULL;
    if (w < 1 || h < 1 || in_w < w || in_h < h || p->cap_cells < 1 || !(p->max_range_m > 0))
        return RW_EINVAL;
    rw_lutbuild *b = calloc(1, sizeof *b);
    if (!b)
        return RW_ENOMEM;
    size_t n = (size_t)w * h;
    b->w = w;
    b->h = h;
    b->in_w = in_w;
    b->in_h = in_h;
    b->p = *p;
    if (b->p.q0_samples < 3)
        b->p.q0_samples = 3;
    if (b->p.q0_samples > MAX_SAMPLES)
        b->p.q0_samples = MAX_SAMPLES;
    b->s = malloc(n * sizeof *b->s);
    b->az = malloc(n * sizeof *b->az);
    b->px = malloc(n * sizeof *b->px);
    b->py = malloc(n * sizeof *b->py);
    b->ok = malloc(n);
    b->dgeo = malloc(sizeof(double) * MAX_SAMPLES * MAX_SAMPLES * MAX_SAMPLES * MAX_SAMPLES);
    if (!b->s || !b->az || !b->px || !b->py || !b->ok || !b->dgeo) {
        rw_lutbuild_free(b);
        return RW_ENOMEM;
    }
    *out = b;
    return RW_OK;
}

void rw_lutbuild_free(rw_lutbuild *b)
{
    if (!b)
        return;
    free(b->s);
    free(b->az);
    free(b->px);
    free(b->py);
    free(b->ok);
    free(b->dgeo);
    free(b);
}

/* Working-pixel coordinates (x, y) (pixel edges: (0, 0) the top-left
 * corner of working pixel (0, 0)) -> input-pixel coordinates (pixel
 * centres: (0, 0) the centre of input pixel (0, 0)). */
static void edge_to_input(int w, int h, int in_w, int in_h, double x, double y, double *u,
                          double *v)
{
    *u = x * in_w / w - 0.5;
    *v = y * in_h / h - 0.5;
}

/* Input-pixel coordinates of the centre of working pixel (i, j). */
static void work_to_input(const rw_lutbuild *b, int i, int j, double *u, double *v)
{
    edge_to_input(b->w, b->h, b->in_w, b->in_h, i + 0.5, j + 0.5, u, v);
}

int rw_lutbuild_start(rw_lutbuild *b, rw_lut *l, const rw_intrinsics *in, const rw_pose *pose)
{
    if (l->w != b->w || l->h != b->h || in->width != b->in_w || in->height != b->in_h)
        return RW_ESIZE;
    int rc = rw_camera_init(&b->cam, in, pose);
    if (rc != RW_OK)
        return rc;
    b->l = l;
    b->phase = P_GROUND;
    b->row = 0;
    b->nadir_lat = pose->lat_deg;
    b->nadir_lon = pose->lon_deg;
    l->in_w = in->width;
    l->in_h = in->height;
    l->in = *in;
    l->pose = *pose;
    l->R = b->cam.R;
    l->n_ground = 0;
    return RW_OK;
}

double rw_lutbuild_distortion(rw_lutbuild *b, double lat, double lon)
{
    double x[MAX_SAMPLES * MAX_SAMPLES], y[MAX_SAMPLES * MAX_SAMPLES];
    for (int k = 0; k < b->ns; k++)
        if (rw_geo_aeqd_forward(lat, lon, b->slat[k], b->slon[k], &x[k], &y[k]) != RW_OK)
            return INFINITY;
    double sum = 0, wsum = 0;
    for (int k = 0; k < b->ns; k++)
        for (int m = k + 1; m < b->ns; m++) {
            double d = hypot(x[k] - x[m], y[k] - y[m]);
            double wt = b->swt[k] * b->swt[m];
            sum += wt * fabs(b->dgeo[k * b->ns + m] - d);
            wsum += wt;
        }
    return wsum > 0 ? sum / wsum : 0;
}

/* Footprint samples on a grid of pixels, weighted by the ground area they
 * stand for, then a compass search for the minimiser of W(q) started at
 * the weighted centroid. */
static int find_q0(rw_lutbuild *b, char *err, size_t errlen)
{
    int k = b->p.q0_samples;
    b->ns = 0;
    double ce = 0, cn = 0, cw = 0;
    for (int a = 0; a < k; a++)
        for (int c = 0; c < k; c++) {
            int i = (int)((a + 0.5) * b->w / k), j = (int)((c + 0.5) * b->h / k);
            size_t idx = (size_t)j * b->w + i;
            if (!b->ok[idx])
                continue;
            /* area of this sample's share: the local Jacobian of the nadir
             * tangent-plane position (east, north) times the sample cell */
            int i2 = i + 1 < b->w ? i + 1 : i - 1, j2 = j + 1 < b->h ? j + 1 : j - 1;
            size_t ix = (size_t)j * b->w + i2, iy = (size_t)j2 * b->w + i;
            if (!b->ok[ix] || !b->ok[iy])
                continue;
            double e0 = b->s[idx] * sin(b->az[idx] * DEG), n0 = b->s[idx] * cos(b->az[idx] * DEG);
            double e1 = b->s[ix] * sin(b->az[ix] * DEG), n1 = b->s[ix] * cos(b->az[ix] * DEG);
            double e2 = b->s[iy] * sin(b->az[iy] * DEG), n2 = b->s[iy] * cos(b->az[iy] * DEG);
            double area = fabs((e1 - e0) * (n2 - n0) - (e2 - e0) * (n1 - n0));
            double lat, lon, azi2;
            if (rw_geo_direct(b->nadir_lat, b->nadir_lon, b->az[idx], b->s[idx], &lat, &lon, &azi2))
                continue;
            b->slat[b->ns] = lat;
            b->slon[b->ns] = lon;
            b->swt[b->ns] = area;
            b->ns++;
            ce += area * e0;
            cn += area * n0;
            cw += area;
        }
    if (b->ns < 2 || !(cw > 0)) {
        snprintf(err, errlen,
                 "the camera sees (almost) no ground within %.0f m: pitch too high "
                 "or max_range_m too small",
                 b->p.max_range_m);
        return RW_ERANGE;
    }
    for (int a = 0; a < b->ns; a++)
        for (int c = 0; c < b->ns; c++) {
            double s12 = 0, a1, a2;
            if (a != c)
                rw_geo_inverse(b->slat[a], b->slon[a], b->slat[c], b->slon[c], &s12, &a1, &a2);
            b->dgeo[a * b->ns + c] = s12;
        }
    ce /= cw;
    cn /= cw;
    double qlat, qlon, azi2;
    rw_geo_direct(b->nadir_lat, b->nadir_lon, atan2(ce, cn) / DEG, hypot(ce, cn), &qlat, &qlon,
                  &azi2);
    double best = rw_lutbuild_distortion(b, qlat, qlon);
    double step = 0;
    for (int a = 0; a < b->ns; a++) {
        double s12, a1, a2;
        rw_geo_inverse(qlat, qlon, b->slat[a], b->slon[a], &s12, &a1, &a2);
        if (s12 > step)
            step = s12;
    }
    step /= 4;
    for (int it = 0; it < 200 && step > 0.05; it++) {
        int moved = 0;
        for (int dir = 0; dir < 4; dir++) {
            double tlat, tlon;
            rw_geo_direct(qlat, qlon, dir * 90.0, step, &tlat, &tlon, &azi2);
            double wv = rw_lutbuild_distortion(b, tlat, tlon);
            if (wv < best) {
                best = wv;
                qlat = tlat;
                qlon = tlon;
                moved = 1;
                break;
            }
        }
        if (!moved)
            step /= 2;
    }
    b->l->q0_lat = qlat;
    b->l->q0_lon = qlon;
    return RW_OK;
}

static int32_t q8(double m)
{
    double v = m * 256.0;
    return (int32_t)(v > 2e9 ? 2e9 : (v < -2e9 ? -2e9 : lround(v)));
}

static int32_t q16(double m)
{
    double v = m * 65536.0;
    return (int32_t)(v > 2e9 ? 2e9 : (v < -2e9 ? -2e9 : lround(v)));
}

/* Jacobian by central differences of the double positions (one-sided next
 * to the border or to sky), the footprint box and the raster. */
static void finish_jacobian(rw_lutbuild *b)
{
    rw_lut *l = b->l;
    int w = b->w, h = b->h;
    long gsd_n = 0;
    /* log2-histogram of the ground sample distance for its median */
    long hist[256] = {0};
    b->xmin = b->ymin = INFINITY;
    b->xmax = b->ymax = -INFINITY;
    long n_ground = 0;
    for (int j = 0; j < h; j++)
        for (int i = 0; i < w; i++) {
            size_t idx = (size_t)j * w + i;
            int32_t *J = l->jac + 4 * idx;
            if (!b->ok[idx]) {
                J[0] = J[1] = J[2] = J[3] = 0;
                l->pos_x[idx] = l->pos_y[idx] = 0;
                continue;
            }
            n_ground++;
            int il = i > 0 && b->ok[idx - 1] ? i - 1 : i;
            int ir = i < w - 1 && b->ok[idx + 1] ? i + 1 : i;
            int ju = j > 0 && b->ok[idx - w] ? j - 1 : j;
            int jd = j < h - 1 && b->ok[idx + w] ? j + 1 : j;
            double dxu = 0, dyu = 0, dxv = 0, dyv = 0;
            if (ir != il) {
                dxu = (b->px[(size_t)j * w + ir] - b->px[(size_t)j * w + il]) / (ir - il);
                dyu = (b->py[(size_t)j * w + ir] - b->py[(size_t)j * w + il]) / (ir - il);
            }
            if (jd != ju) {
                dxv = (b->px[(size_t)jd * w + i] - b->px[(size_t)ju * w + i]) / (jd - ju);
                dyv = (b->py[(size_t)jd * w + i] - b->py[(size_t)ju * w + i]) / (jd - ju);
            }
            J[0] = q16(dxu);
            J[1] = q16(dxv);
            J[2] = q16(dyu);
            J[3] = q16(dyv);
            double gsd = sqrt(fabs(dxu * dyv - dxv * dyu));
            if (gsd > 0) {
                int bin = (int)floor(log2(gsd) * 16) + 128;
                hist[bin < 0 ? 0 : (bin > 255 ? 255 : bin)]++;
                gsd_n++;
            }
            double x = b->px[idx], y = b->py[idx];
            if (x < b->xmin)
                b->xmin = x;
            if (x > b->xmax)
                b->xmax = x;
            if (y < b->ymin)
                b->ymin = y;
            if (y > b->ymax)
                b->ymax = y;
        }
    l->n_ground = n_ground;
    double cell = b->p.cell_m;
    if (!(cell > 0)) {
        long acc = 0;
        cell = 0.1;
        for (int k = 0; k < 256; k++) {
            acc += hist[k];
            if (acc * 2 >= gsd_n) {
                cell = exp2((k - 128 + 0.5) / 16.0);
                break;
            }
        }
    }
    double bw = b->xmax - b->xmin, bh = b->ymax - b->ymin;
    if (n_ground == 0)
        bw = bh = 0;
    for (;;) {
        long gw = (long)(bw / cell) + 2, gh = (long)(bh / cell) + 2;
        if (gw * gh <= l->cap_cells) {
            l->gw = (int)gw;
            l->gh = (int)gh;
            break;
        }
        cell *= 1.05;
    }
    l->cell_m = cell;
    l->gx0 = b->xmin - cell / 2;
    l->gy0 = b->ymax + cell / 2;
}

int rw_lutbuild_step(rw_lutbuild *b, int rows, char *err, size_t errlen)
{
    rw_lut *l = b->l;
    int w = b->w, h = b->h;
    if (rows < 1)
        rows = 1;
    switch (b->phase) {
    case P_GROUND:
        for (int r = 0; r < rows && b->row < h; r++, b->row++) {
            int j = b->row;
            for (int i = 0; i < w; i++) {
                size_t idx = (size_t)j * w + i;
                double u, v, rg;
                work_to_input(b, i, j, &u, &v);
                int rc = rw_camera_ground(&b->cam, u, v, 0, &b->s[idx], &b->az[idx], &rg);
                b->ok[idx] = rc == RW_OK && b->s[idx] <= b->p.max_range_m;
            }
        }
        if (b->row == h) {
            b->phase = P_Q0;
            b->row = 0;
        }
        return 0;
    case P_Q0: {
        int rc = find_q0(b, err, errlen);
        if (rc != RW_OK)
            return rc;
        b->phase = P_POS;
        return 0;
    }
    case P_POS:
        for (int r = 0; r < rows && b->row < h; r++, b->row++) {
            int j = b->row;
            for (int i = 0; i < w; i++) {
                size_t idx = (size_t)j * w + i;
                if (!b->ok[idx])
                    continue;
                double lat, lon, azi2;
                if (rw_geo_direct(b->nadir_lat, b->nadir_lon, b->az[idx], b->s[idx], &lat, &lon,
                                  &azi2) != RW_OK ||
                    rw_geo_aeqd_forward(l->q0_lat, l->q0_lon, lat, lon, &b->px[idx], &b->py[idx]) !=
                        RW_OK) {
                    b->ok[idx] = 0;
                    continue;
                }
                l->pos_x[idx] = q8(b->px[idx]);
                l->pos_y[idx] = q8(b->py[idx]);
            }
        }
        if (b->row == h) {
            b->phase = P_JAC;
            b->row = 0;
        }
        return 0;
    case P_JAC:
        finish_jacobian(b);
        b->phase = P_CELL;
        b->row = 0;
        return 0;
    case P_CELL:
        for (int r = 0; r < rows * 2 && b->row < l->gh; r++, b->row++) {
            int j = b->row;
            for (int i = 0; i < l->gw; i++) {
                int32_t *cp = &l->cell_pix[(size_t)j * l->gw + i];
                *cp = -1;
                double x = l->gx0 + i * l->cell_m, y = l->gy0 - j * l->cell_m;
                double lat, lon, s12, a1, a2, u, v;
                if (rw_geo_aeqd_reverse(l->q0_lat, l->q0_lon, x, y, &lat, &lon) != RW_OK ||
                    rw_geo_inverse(b->nadir_lat, b->nadir_lon, lat, lon, &s12, &a1, &a2) != RW_OK)
                    continue;
                if (s12 > b->p.max_range_m)
                    continue;
                double e[3];
                rw_camera_ground_enu(&b->cam, s12, a1, 0, e);
                if (rw_camera_project(&b->cam, e, &u, &v) != RW_OK)
                    continue;
                int pi = (int)floor((u + 0.5) * w / b->in_w),
                    pj = (int)floor((v + 0.5) * h / b->in_h);
                if (pi < 0 || pj < 0 || pi >= w || pj >= h)
                    continue;
                size_t pidx = (size_t)pj * w + pi;
                if (b->ok[pidx])
                    *cp = (int32_t)pidx;
            }
        }
        if (b->row >= l->gh) {
            b->phase = P_PIXCELL;
            b->row = 0;
        }
        return 0;
    case P_PIXCELL:
        for (size_t idx = 0; idx < (size_t)w * h; idx++) {
            l->cell[idx] = -1;
            if (!b->ok[idx])
                continue;
            long ci = lround((b->px[idx] - l->gx0) / l->cell_m);
            long cj = lround((l->gy0 - b->py[idx]) / l->cell_m);
            if (ci >= 0 && cj >= 0 && ci < l->gw && cj < l->gh)
                l->cell[idx] = (int32_t)(cj * l->gw + ci);
        }
        b->phase = P_DONE;
        return 1;
    case P_DONE:
        return 1;
    default:
        snprintf(err, errlen, "lookup-table build not started");
        return RW_EINVAL;
    }
}

int rw_lutbuild_run(rw_lutbuild *b, rw_lut *l, const rw_intrinsics *in, const rw_pose *pose,
                    char *err, size_t errlen)
{
    int rc = rw_lutbuild_start(b, l, in, pose);
    if (rc != RW_OK) {
        snprintf(err, errlen, "%s",
                 rc == RW_ESIZE ? "camera size does not match the frame size"
                                : "invalid camera or pose");
        return rc;
    }
    while ((rc = rw_lutbuild_step(b, 1 << 20, err, errlen)) == 0)
        ;
    return rc < 0 ? rc : RW_OK;
}

int rw_pixel_to_geo(const rw_camera *c, double u, double v, double hp, double *lat, double *lon,
                    double *dist_m)
{
    double s, az, rg, azi2;
    int rc = rw_camera_ground(c, u, v, hp, &s, &az, &rg);
    if (rc != RW_OK)
        return rc;
    *dist_m = s;
    return rw_geo_direct(c->pose.lat_deg, c->pose.lon_deg, az, s, lat, lon, &azi2);
}

int rw_geo_to_pixel(const rw_camera *c, double lat, double lon, double hp, double *u, double *v)
{
    double s, a1, a2, e[3];
    int rc = rw_geo_inverse(c->pose.lat_deg, c->pose.lon_deg, lat, lon, &s, &a1, &a2);
    if (rc != RW_OK)
        return rc;
    rw_camera_ground_enu(c, s, a1, hp, e);
    /* Visible only if the sphere does not hide it: the ray's first hit of
     * the surface at height hp is the point itself. */
    double n = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
    double R = c->R, h = c->pose.height_m;
    double B = (R + h) * e[2] / n, C = (h - hp) * (2 * R + h + hp), disc = B * B - C;
    if (C > 0 && disc >= 0 && B < 0) {
        double t = C / (-B + sqrt(disc));
        if (t < n - 1e-3 * n - 0.01)
            return RW_ERANGE; /* behind the curve of the Earth */
    }
    rc = rw_camera_project(c, e, u, v);
    if (rc != RW_OK)
        return rc;
    if (*u < -0.5 || *v < -0.5 || *u > c->in.width - 0.5 || *v > c->in.height - 0.5)
        return RW_ERANGE;
    return RW_OK;
}

int rw_lut_work_to_geo(const rw_lut *l, const rw_camera *cam, double x, double y, double *lat,
                       double *lon)
{
    if (!(x >= 0 && y >= 0 && x <= l->w && y <= l->h))
        return RW_ERANGE;
    int i = (int)x < l->w ? (int)x : l->w - 1, j = (int)y < l->h ? (int)y : l->h - 1;
    if (l->cell[(size_t)j * l->w + i] < 0)
        return RW_ERANGE;
    double u, v, s;
    edge_to_input(l->w, l->h, l->in_w, l->in_h, x, y, &u, &v);
    return rw_pixel_to_geo(cam, u, v, 0, lat, lon, &s);
}
