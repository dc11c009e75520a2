/* field.c - ripwatch-synth's per-pixel field: for every camera pixel, what it
 * sees (sky, sand, water, far water, a structure), its ground point, the
 * current there, its colours before the per-frame modulation, the foam
 * amplitudes and swell phase, and the truth masks. Built once per clip. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "synth.h"

/* ---- colour ------------------------------------------------------------ */

static void hsv_to_rgb(double h, double s, double v, float out[3])
{
    h = fmod(h, 360.0);
    if (h < 0)
        h += 360.0;
    double c = v * s, hp = h / 60.0;
    double x = c * (1.0 - fabs(fmod(hp, 2.0) - 1.0));
    double r = 0, g = 0, b = 0;
    if (hp < 1) {
        r = c;
        g = x;
    } else if (hp < 2) {
        r = x;
        g = c;
    } else if (hp < 3) {
        g = c;
        b = x;
    } else if (hp < 4) {
        g = x;
        b = c;
    } else if (hp < 5) {
        r = x;
        b = c;
    } else {
        r = c;
        b = x;
    }
    double m = v - c;
    out[0] = (float)(r + m);
    out[1] = (float)(g + m);
    out[2] = (float)(b + m);
}

/* The colours of a clear and of an overcast day (sy_palette in synth.h says
 * where the overcast one comes from). */
static const sy_palette palette_clear = {
    208.0,    0.10, 0.06,   0.86, 208.0,
    0.12,     0.86, 2500.0, 40.0, 0.36,
    0.08,     0.83, 0.035,  0.32, 176.0,
    16.0,     0.50, 0.14,   0.53, -0.12,
    192.0,    0.64, 0.41,   0.12, {0.92f, 0.94f, 0.93f},
    TEX_GAIN,
};

static const sy_palette palette_overcast = {
    210.0, 0.03,  0.01,  0.80, 210.0,
    0.03,  0.78,  900.0, 36.0, 0.175,
    0.01,  0.63,  0.03,  0.14, 150.0,
    28.0,  0.095, 0.01,  0.47, 0.03,
    195.0, 0.10,  0.55,  0.06, {0.80f, 0.82f, 0.85f},
    0.06f,
};

/* ---- per-pixel precomputation ------------------------------------------ */

static void *xcalloc(size_t n, size_t sz, int *ok)
{
    void *p = calloc(n ? n : 1, sz);
    if (!p)
        *ok = 0;
    return p;
}

int field_alloc(sy_field *F, int w, int h)
{
    int ok = 1;
    size_t n = (size_t)w * (size_t)h;
    F->w = w;
    F->h = h;
    F->n = (int)n;
    F->kind = xcalloc(n, 1, &ok);
    F->gx = xcalloc(n, sizeof(float), &ok);
    F->gy = xcalloc(n, sizeof(float), &ok);
    F->cu = xcalloc(n, sizeof(float), &ok);
    F->cv = xcalloc(n, sizeof(float), &ok);
    for (int k = 0; k < 4; k++)
        F->ofade[k] = xcalloc(n, sizeof(float), &ok);
    F->base = xcalloc(3 * n, sizeof(float), &ok);
    F->foam_a = xcalloc(n, sizeof(float), &ok);
    F->streak = xcalloc(n, sizeof(float), &ok);
    F->swash = xcalloc(n, sizeof(float), &ok);
    F->wphase = xcalloc(n, sizeof(float), &ok);
    F->front_w = xcalloc(n, sizeof(float), &ok);
    F->truth_rip = xcalloc(n, 1, &ok);
    F->truth_water = xcalloc(n, 1, &ok);
    F->truth_struct = xcalloc(n, 1, &ok);
    F->sid = xcalloc(n, 1, &ok);
    F->rip_frac = xcalloc(n, sizeof(float), &ok);
    return ok ? RW_OK : RW_ENOMEM;
}

void field_free(sy_field *F)
{
    free(F->kind);
    free(F->gx);
    free(F->gy);
    free(F->cu);
    free(F->cv);
    for (int k = 0; k < 4; k++)
        free(F->ofade[k]);
    free(F->base);
    free(F->foam_a);
    free(F->streak);
    free(F->swash);
    free(F->wphase);
    free(F->front_w);
    free(F->truth_rip);
    free(F->truth_water);
    free(F->truth_struct);
    free(F->sid);
    free(F->rip_frac);
}

/* Noise octave spacings (m) of the water texture; the sand uses its own. */
static const float oct_m[4] = {6.0f, 3.0f, 1.5f, 0.75f};

/* Fine octaves fade out where a pixel covers more than ~1/2.5 of a cell. */
static float octave_fade(float cell_m, float foot_m)
{
    return 1.0f - smooth01(0.25f * cell_m, 0.5f * cell_m, foot_m);
}

const sy_palette *scene_palette(const sy_scene *s)
{
    return s->overcast ? &palette_overcast : &palette_clear;
}

/* Colour of structure k at ground (x, y): a concrete jetty (light grey,
 * slab joints across it every 3 m, darker weathered edges) or a rubble-mound
 * breakwater (grey-brown armour stones of 1-2.5 m, darker wet toe). */
static void struct_colour(const sy_scene *s, const sy_struct *t, const sy_noise *nz, double x,
                          double y, float foot, float out[3])
{
    float fx = (float)x + NOISE_BIAS, fy = (float)y + NOISE_BIAS;
    double edge = fmin(fmin(x - t->x0, t->x1 - x), fmin(y - t->y0, t->y1 - y)); /* m inside */
    double dim = s->overcast ? 0.93 : 1.0;
    if (t->type == ST_JETTY) {
        float n =
            0.5f * noise2(nz, fx / 0.9f + 301.0f, fy / 0.9f + 17.0f) * octave_fade(0.9f, foot) +
            0.5f * noise2(nz, fx / 4.0f + 83.0f, fy / 4.0f + 211.0f);
        double j = fmod(y - t->y0, 3.0);
        double joint = (j < 0.12 || j > 2.88) ? 0.88 : 1.0;
        double v =
            (0.66 + 0.05 * n / NOISE_STD) * joint * (1.0 - 0.18 * (1.0 - smoothd(0.0, 0.5, edge)));
        hsv_to_rgb(35.0, 0.05, v * dim, out);
    } else {
        float n = 0.6f * noise2(nz, fx / 2.5f + 57.0f, fy / 2.5f + 401.0f) +
                  0.4f * noise2(nz, fx / 1.2f + 91.0f, fy / 1.2f + 33.0f) * octave_fade(1.2f, foot);
        double v = (0.50 + 0.16 * n / NOISE_STD) * (1.0 - 0.30 * (1.0 - smoothd(0.0, 1.0, edge)));
        hsv_to_rgb(30.0, 0.12, fmax(0.15, v) * dim, out);
    }
}

void field_build(sy_field *F, const sy_scene *s, const sy_camera *c, const sy_noise *nz)
{
    const sy_palette *P = scene_palette(s);
    const double dir = s->wave_dir_deg * SY_PI / 180.0;
    const double dx = sin(dir), dy = -cos(dir); /* propagation: onshore (+ alongshore) */
    float sky[3];
    for (int v = 0; v < F->h; v++) {
        for (int u = 0; u < F->w; u++) {
            int i = v * F->w + u;
            double cu_ = u + F->ox, cv_ = v + F->oy; /* camera pixel */
            double x, y, rg;
            if (pixel_to_ground(c, cu_, cv_, &x, &y, &rg)) {
                F->kind[i] = PX_SKY;
                hsv_to_rgb(P->sky_h, P->sky_s + P->sky_ds * (v + F->oy) / (double)s->height,
                           P->sky_v, sky);
                memcpy(F->base + 3 * i, sky, sizeof sky);
                continue;
            }
            /* footprint: ground distance to the neighbouring pixels */
            double xa, ya, xb, yb;
            int du = u + 1 < F->w ? 1 : -1, dv = v + 1 < F->h ? 1 : -1;
            double foot = 1e3;
            if (!pixel_to_ground(c, cu_ + du, cv_, &xa, &ya, NULL) &&
                !pixel_to_ground(c, cu_, cv_ + dv, &xb, &yb, NULL))
                foot = fmax(hypot(xa - x, ya - y), hypot(xb - x, yb - y));
            F->gx[i] = (float)x;
            F->gy[i] = (float)y;
            for (int k = 0; k < 4; k++)
                F->ofade[k][i] = octave_fade(oct_m[k], (float)foot);
            float haze = (float)(1.0 - exp(-rg / P->haze_range));
            hsv_to_rgb(P->haze_h, P->haze_s, P->haze_v, sky);
            float *b = F->base + 3 * i;
            float fx = (float)x + NOISE_BIAS, fy = (float)y + NOISE_BIAS;
            /* shore-following coordinates: sx alongshore, sy offshore (the
             * ground x, y for a straight shore) */
            double th, sy;
            shore_coords(s, x, y, &th, &sy);
            double sx = s->shore_r > 0.0 ? s->shore_r * th : x;
            float fsx = (float)sx + NOISE_BIAS;
            int sk = s->n_struct ? struct_at(s, x, y) : -1;
            if (sk >= 0) {
                F->kind[i] = PX_STRUCT;
                F->truth_struct[i] = 255;
                F->sid[i] = (uint8_t)(sk + 1);
                struct_colour(s, &s->st[sk], nz, x, y, (float)foot, b);
            } else if (sy < 0.0) {
                /* sand: static texture, darker wet band at the water line */
                F->kind[i] = PX_SAND;
                float t = 0.0f;
                t += 0.50f * noise2(nz, fx / 5.0f + 11.0f, fy / 5.0f + 3.0f);
                t += 0.50f * noise2(nz, fx / 1.2f + 37.0f, fy / 1.2f + 71.0f) *
                     octave_fade(1.2f, (float)foot);
                t += 0.45f * noise2(nz, fx / 0.6f + 5.0f, fy / 0.6f + 91.0f) *
                     octave_fade(0.6f, (float)foot);
                t += 0.35f * noise2(nz, fx / 0.3f + 53.0f, fy / 0.3f + 13.0f) *
                     octave_fade(0.3f, (float)foot);
                t /= 0.9f * NOISE_STD * 1.8f;
                /* wet band: darkest at the water, a fairly sharp edge ~3.5 m up
                 * the beach where the last swash reached */
                double wet =
                    (1.0 - smoothd(3.0, 3.8, -sy)) * (0.75 + 0.25 * (1.0 - smoothd(0.0, 3.5, -sy)));
                double hue = P->sand_h + 3.0 * noise2(nz, fx / 23.0f + 7.0f, fy / 23.0f + 7.0f) /
                                             NOISE_STD * 0.3;
                double sat = P->sand_s + P->sand_wet_s * wet;
                double val = (P->sand_v + P->sand_tex * t) * (1.0 - P->sand_wet_dark * wet);
                hsv_to_rgb(hue, sat, val, b);
            } else if (foot > 0.4 * s->wave_len || rg > 3000.0) {
                F->kind[i] = PX_FAR;
                F->truth_water[i] = 255;
                hsv_to_rgb(P->far_h, P->far_s, P->far_v, b);
            } else {
                F->kind[i] = PX_WATER;
                F->truth_water[i] = 255;
                double cu, cv, rf, gap;
                current_at(s, x, y, &cu, &cv, &rf, &gap);
                F->cu[i] = (float)cu;
                F->cv[i] = (float)cv;
                F->rip_frac[i] = (float)rf;
                if (rf >= RIP_TRUTH_FRACTION)
                    F->truth_rip[i] = 255;
                /* depth proxy: greener and lighter in the shallows */
                double deep = smoothd(0.0, 60.0, sy);
                double hue = P->water_h + P->water_dh * deep;
                double sat = P->water_s + P->water_ds * deep;
                double val = P->water_v + P->water_dv * deep;
                val *= 1.0 - P->channel_dark * rf *
                                 (1.0 - smoothd(s->y_break, s->y_break + 15.0, sy)); /* channel */
                hsv_to_rgb(hue, sat, val, b);
                /* swell phase: crests move along (dx, dy); on a curved shore
                 * they follow the shoreline (refracted: shore-normal everywhere) */
                /* crests wander a little alongshore and lag over the rip (wave-current
                 * interaction), so bores are not ruler-straight */
                double lin = s->shore_r > 0.0 ? -sy : dx * x + dy * y;
                F->wphase[i] =
                    (float)(-(lin) / s->wave_len + s->wave_phase +
                            0.035 * noise2(nz, fx / 45.0f + 61.0f, fy / 45.0f + 5.0f) / NOISE_STD +
                            0.04 * rf);
                /* breaking: inside the (wiggly) breaker line, less in rip channels */
                double yb = s->y_break + s->break_wiggle * noise2(nz, fsx / 40.0f + 3.0f, 19.5f) /
                                             (2.0 * NOISE_STD);
                double brk = smoothd(yb + 1.0, yb - 6.0, sy);
                brk *= 0.70 + 0.30 * smoothd(0.0, yb, sy);
                brk *= 0.75 + 0.25 * (0.5 + noise2(nz, fx / 15.0f + 29.0f, fy / 15.0f + 31.0f) /
                                                (2.0 * NOISE_STD));
                brk *= 1.0 - 0.85 * gap;
                F->foam_a[i] = (float)fmax(0.0, brk);
                /* foam streaks drifting out with the jet, from the breakers to the head */
                F->streak[i] = (float)(0.35 * rf * smoothd(0.4 * s->y_break, s->y_break, sy));
                F->swash[i] = (float)(0.55 * (1.0 - smoothd(0.2, 1.6, sy)));
                /* white water where the swell washes against a structure */
                for (int k = 0; k < s->n_struct; k++) {
                    double d = struct_dist(&s->st[k], x, y);
                    if (d < 2.0)
                        F->swash[i] = (float)fmax(F->swash[i], 0.45 * (1.0 - smoothd(0.2, 1.8, d)));
                }
                F->front_w[i] = (float)fmax(0.12, 1.5 * foot / s->wave_c);
            }
            for (int k = 0; k < 3; k++)
                b[k] = b[k] * (1.0f - haze) + sky[k] * haze;
        }
    }
}
