/* rw_picture.c - quiver, drifters and timex pictures (see rw_picture.h). */
#include "rw_picture.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rw_heatmap.h"

static const uint8_t white[3] = {255, 255, 255}, black[3] = {0, 0, 0};

/* The background: the first frame at 55 % brightness. */
static void background(rw_pipeline *p)
{
    size_t n = (size_t)p->in_w * p->in_h * 3;
    for (size_t i = 0; i < n; i++)
        p->pic_rgb[i] = (uint8_t)((p->bg_rgb[i] * 141 + 128) >> 8);
}

static int line_width(const rw_pipeline *p)
{
    int t = p->in_w / 480;
    return t < 1 ? 1 : t;
}

/* Working pixel centre -> input pixel. */
static double to_in_x(const rw_pipeline *p, double x)
{
    return (x + 0.5) * rw_pipeline_sx(p) - 0.5;
}
static double to_in_y(const rw_pipeline *p, double y)
{
    return (y + 0.5) * rw_pipeline_sy(p) - 0.5;
}

/* The mean current of every working pixel into p->vel (px/s, NAN where
 * none); returns the 95th percentile of the speeds, from a histogram. */
static double velocity_field(rw_pipeline *p)
{
    size_t n = (size_t)p->w * p->h;
    float *vx = p->vel, *vy = p->vel + n;
    enum { NB = 512 };
    long hist[NB] = {0}, cnt = 0;
    double vmax_bin = 4.0 * p->fps / (p->cfg.step > 0 ? p->cfg.step : 1); /* px/s */
    for (int y = 0; y < p->h; y++)
        for (int x = 0; x < p->w; x++) {
            double u, v, ev;
            int ok;
            rw_pipeline_mean_current(p, x, y, &u, &v, &ev, &ok);
            size_t i = (size_t)y * p->w + x;
            vx[i] = ok ? (float)u : NAN;
            vy[i] = ok ? (float)v : NAN;
            if (ok) {
                int b = (int)(hypot(u, v) / vmax_bin * NB);
                hist[b < 0 ? 0 : (b >= NB ? NB - 1 : b)]++;
                cnt++;
            }
        }
    long want = (long)(0.95 * cnt), acc = 0;
    for (int b = 0; b < NB; b++) {
        acc += hist[b];
        if (acc >= want && cnt > 0)
            return (b + 1) * vmax_bin / NB;
    }
    return vmax_bin;
}

static void arrow(rw_pipeline *p, double x0, double y0, double dx, double dy, int t,
                  const uint8_t c[3])
{
    double len = hypot(dx, dy);
    rw_draw_line(p->pic_rgb, p->in_w, p->in_h, x0, y0, x0 + dx, y0 + dy, t, c);
    if (len < 3 * t)
        return;
    double hx = dx / len, hy = dy / len, hl = len * 0.35 > 6 * t ? 6 * t : len * 0.35;
    for (int s = -1; s <= 1; s += 2) {
        double ax = -hx * 0.866 - s * hy * 0.5, ay = -hy * 0.866 + s * hx * 0.5;
        rw_draw_line(p->pic_rgb, p->in_w, p->in_h, x0 + dx, y0 + dy, x0 + dx + ax * hl,
                     y0 + dy + ay * hl, t, c);
    }
}

/* The colour of an evidence value: the heatmap's map of the likelihood. */
static void ev_colour(const rw_pipeline *p, double ev, uint8_t c[3])
{
    double l;
    if (p->cfg.fusion_mode == RW_FUSION_CURRENT) {
        double z0 = p->cfg.evidence_z;
        l = ev <= z0 ? ev / (2 * z0) : 1 - z0 / (2 * ev);
    } else {
        l = ev;
    }
    int i = (int)(l * 255 + 0.5);
    rw_colormap(i < 40 ? 40 : (i > 255 ? 255 : i), c);
}

void rw_picture_current(rw_pipeline *p)
{
    background(p);
    double v95 = velocity_field(p);
    size_t n = (size_t)p->w * p->h;
    const float *vx = p->vel, *vy = p->vel + n;
    int grid = p->cfg.fusion_mode == RW_FUSION_CURRENT ? 2 * p->cur.cell : 8;
    if (grid < 4)
        grid = 4;
    double sx = rw_pipeline_sx(p);
    /* the 95th percentile speed draws 1.5 grid cells long */
    double scale = v95 > 0 ? 1.5 * grid * sx / v95 : 0;
    int t = line_width(p);
    for (int y = grid / 2; y < p->h; y += grid)
        for (int x = grid / 2; x < p->w; x += grid) {
            size_t i = (size_t)y * p->w + x;
            if (isnan(vx[i]))
                continue;
            double u, v, ev;
            int ok;
            rw_pipeline_mean_current(p, x, y, &u, &v, &ev, &ok);
            uint8_t c[3];
            ev_colour(p, ev, c);
            arrow(p, to_in_x(p, x), to_in_y(p, y), vx[i] * scale, vy[i] * scale, t, c);
        }
    /* the scale: an arrow of the 95th percentile speed, labelled in px/s
     * of the input (or m/s on the ground: the speed it stands for) */
    int ts = p->in_h >= 540 ? 3 : (p->in_h >= 270 ? 2 : 1);
    double len = v95 * scale;
    double x0 = 6 * ts, y0 = p->in_h - 10 * ts;
    if (len > 0 && len < p->in_w / 2) {
        arrow(p, x0, y0, len, 0, t, white);
        char lab[32];
        snprintf(lab, sizeof lab, "%.2f px/s", v95 * sx);
        rw_draw_text(p->pic_rgb, p->in_w, p->in_h, (int)(x0 + len + 4 * ts), (int)y0 - 2 * ts, ts,
                     lab, white, black);
    }
}

/* Bilinear velocity at working position (x, y); 0 outside or next to no data. */
static int vel_at(const rw_pipeline *p, double x, double y, double *u, double *v)
{
    size_t n = (size_t)p->w * p->h;
    const float *vx = p->vel, *vy = p->vel + n;
    int x0 = (int)floor(x), y0 = (int)floor(y);
    if (x0 < 0 || y0 < 0 || x0 + 1 >= p->w || y0 + 1 >= p->h)
        return 0;
    double tx = x - x0, ty = y - y0, su = 0, sv = 0;
    for (int j = 0; j < 4; j++) {
        size_t i = (size_t)(y0 + (j >> 1)) * p->w + x0 + (j & 1);
        if (isnan(vx[i]))
            return 0;
        double wgt = ((j & 1) ? tx : 1 - tx) * ((j >> 1) ? ty : 1 - ty);
        su += wgt * vx[i];
        sv += wgt * vy[i];
    }
    *u = su;
    *v = sv;
    return 1;
}

int rw_picture_drifters(rw_pipeline *p, double seconds)
{
    background(p);
    velocity_field(p);
    rw_timex_fraction(&p->timex, (int)(p->fps + 0.5));
    int grid = p->cfg.fusion_mode == RW_FUSION_CURRENT ? 3 * p->cur.cell : 12;
    if (grid < 6)
        grid = 6;
    /* seeds: the surf zone is where foam was seen in at least 3 % of the
     * frames; with too few such seeds (no breaking in view), all the water */
    int drawn = 0, t = line_width(p);
    const double dt = 0.5;
    int steps = (int)(seconds / dt + 0.5);
    for (int pass = 0; pass < 2 && drawn < 10; pass++) {
        drawn = 0;
        if (pass == 1)
            background(p);
        for (int y = grid / 2; y < p->h; y += grid)
            for (int x = grid / 2; x < p->w; x += grid) {
                size_t i = (size_t)y * p->w + x;
                uint16_t f = p->timex.frac[i];
                if (isnan(p->vel[i]) || (pass == 0 && (f == 0xFFFF || f < 8)))
                    continue;
                double px = x, py = y, ev = 0;
                int k = 0;
                for (; k < steps; k++) {
                    double u0, v0, u1, v1;
                    if (!vel_at(p, px, py, &u0, &v0) ||
                        !vel_at(p, px + 0.5 * dt * u0, py + 0.5 * dt * v0, &u1, &v1))
                        break;
                    double nx = px + dt * u1, ny = py + dt * v1;
                    uint8_t c[3];
                    int g = 90 + 120 * k / (steps > 0 ? steps : 1);
                    c[0] = c[1] = c[2] = (uint8_t)g;
                    rw_draw_line(p->pic_rgb, p->in_w, p->in_h, to_in_x(p, px), to_in_y(p, py),
                                 to_in_x(p, nx), to_in_y(p, ny), t, c);
                    px = nx;
                    py = ny;
                }
                double u, v;
                int ok;
                rw_pipeline_mean_current(p, (int)(px + 0.5), (int)(py + 0.5), &u, &v, &ev, &ok);
                uint8_t c[3];
                ev_colour(p, ok ? ev : 0, c);
                double cx = to_in_x(p, px), cy = to_in_y(p, py);
                for (int r = -2 * t; r <= 2 * t; r++)
                    rw_draw_line(p->pic_rgb, p->in_w, p->in_h, cx - 2 * t, cy + r, cx + 2 * t,
                                 cy + r, 1, c);
                drawn++;
            }
    }
    return drawn;
}

void rw_picture_timex(rw_pipeline *p)
{
    background(p);
    rw_pipeline_timex_gap(p);
    rw_timex_fraction(&p->timex, (int)(p->fps + 0.5));
    double ix = 1 / rw_pipeline_sx(p), iy = 1 / rw_pipeline_sy(p);
    for (int Y = 0; Y < p->in_h; Y++) {
        int y = (int)((Y + 0.5) * iy);
        y = y >= p->h ? p->h - 1 : y;
        for (int X = 0; X < p->in_w; X++) {
            int x = (int)((X + 0.5) * ix);
            x = x >= p->w ? p->w - 1 : x;
            size_t i = (size_t)y * p->w + x;
            uint8_t *o = p->pic_rgb + ((size_t)Y * p->in_w + X) * 3;
            uint16_t f = p->timex.frac[i];
            if (f != 0xFFFF) { /* foam share as white, full at a third of the frames */
                int a = 3 * f > 256 ? 256 : 3 * f;
                for (int c = 0; c < 3; c++)
                    o[c] = (uint8_t)((o[c] * (256 - a) + 255 * a) >> 8);
            }
            int g = p->gap[i] * 4 > 256 ? 256 : p->gap[i] * 4; /* a gap of 1/4: full */
            o[0] = (uint8_t)((o[0] * (256 - g) + 230 * g) >> 8);
            o[1] = (uint8_t)((o[1] * (256 - g) + 40 * g) >> 8);
            o[2] = (uint8_t)((o[2] * (256 - g) + 200 * g) >> 8);
        }
    }
}
